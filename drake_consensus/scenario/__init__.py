"""Scenarios: a YAML-loadable dataclass tree describing one simulation, and its realization.

A :class:`Scenario` is loaded with :func:`load_scenario` (``pydrake.common.yaml.yaml_load_typed``:
unknown keys are errors, missing keys keep their defaults) and checked by
:meth:`Scenario.validate`, whose ``ValueError`` messages name the key path, e.g.
``graph.kind must be one of [...], got 'rnd'``. :func:`realize` draws everything random from
``scenario.seed`` with **independent** streams (``np.random.SeedSequence(seed).spawn``) for the
graph, the initial conditions, the formation, the measurement noise and the initial velocities,
so changing the law (or the noise) leaves the initial conditions and the graph unchanged: the
paper's Fig. 1 compares laws (9) and (10) from the same initial conditions. :func:`realize` warns
(:class:`ScenarioWarning`, :func:`region_warnings`) when a realization leaves the assumptions of
the paper's proposition for the chosen law.

Conventions (docs/conventions.md): poses ``G_i = X_WBi`` are 4x4 homogeneous matrices, the
formation ``G_i*`` enters through ``G~_i = G_i G_i*^-1``; twists are body-frame ``[omega; v]``;
SI units (s, rad, m).

The integrator block is the project's own :class:`Integrator` (mapped to Drake's
``SimulatorConfig`` by :meth:`Integrator.to_simulator_config`): ``SimulatorConfig`` itself is not
part of the schema because drake 1.51 dumps ``publish_every_time_step``, which 1.58 rejects.

Modules (private): ``_kinds`` (allowed values of the string keys), ``_schema`` (the dataclasses),
``_validation`` (one check per block), ``_io`` (load and dump), ``_realization`` (the draws),
``_regions`` (the propositions' warnings).
"""

from ._io import dump_scenario, load_scenario
from ._kinds import (
    FIXED_GRAPH_KINDS,
    FORMATION_KINDS,
    FORMS,
    FRAMES,
    GRAPH_KINDS,
    LEVELS,
    NOISE_KINDS,
    PLANTS,
    ROTATION_KINDS,
    STREAMS,
    TRANSLATION_KINDS,
    VELOCITY_KINDS,
)
from ._realization import Realization, realize
from ._regions import ScenarioWarning, region_warnings
from ._schema import (
    AgentSignal,
    Dynamic,
    Formation,
    Graph,
    Initial,
    Integrator,
    Measurement,
    Scenario,
)

__all__ = [
    "FIXED_GRAPH_KINDS",
    "FORMATION_KINDS",
    "FORMS",
    "FRAMES",
    "GRAPH_KINDS",
    "LEVELS",
    "NOISE_KINDS",
    "PLANTS",
    "ROTATION_KINDS",
    "STREAMS",
    "TRANSLATION_KINDS",
    "VELOCITY_KINDS",
    "AgentSignal",
    "Dynamic",
    "Formation",
    "Graph",
    "Initial",
    "Integrator",
    "Measurement",
    "Realization",
    "Scenario",
    "ScenarioWarning",
    "dump_scenario",
    "load_scenario",
    "realize",
    "region_warnings",
]
