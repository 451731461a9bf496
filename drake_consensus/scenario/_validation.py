"""Scenario validation: one function per block, each naming the YAML key path of a bad entry.

Each block is checked once, here, by the maths layer's own checks called with the key path as
the name (``_checks.check_count``, ``graphs.check_adjacency``, ``dynamic_laws.check_inertia``,
``LawSpec.validate``, ...), so a scenario that validates is one the builders accept: the same
rule, the same tolerance. The rules that join blocks ("form: swarm only on the kinematic
level", "the dynamic level supports fixed graphs only", sampled measurements only on the
kinematic level) are checked here and nowhere else.

The functions read the blocks' fields only (duck typing): this module does not import the
dataclasses of ``_schema``, which call :func:`validate_scenario`.
"""

import math

import numpy as np
from pydrake.systems.analysis import GetIntegrationSchemes

from .. import graphs
from .._checks import (
    as_float_array,
    check_choice,
    check_count,
    check_nonnegative,
    check_pose_stack,
    check_positive,
    check_weights,
)
from ..dynamic_laws import check_inertia, check_masses
from ..guards import check_work
from ..layout import TWIST_SIZE
from ..systems.multibody_agents import check_physical_inertia
from ._kinds import (
    FAMILY_GRAPH_KINDS,
    FIXED_GRAPH_KINDS,
    FORMATION_KINDS,
    FORMS,
    FRAMES,
    GRAPH_KINDS,
    LEVELS,
    NOISE_KINDS,
    PLANTS,
    ROTATION_KINDS,
    SWITCHING_GRAPH_KINDS,
    TRANSLATION_KINDS,
    VELOCITY_KINDS,
)

UNSUPPORTED_SCHEMES = {
    "cenic": "needs a MultibodyPlant subsystem named 'plant' at the diagram's top level, which "
    "no scenario diagram has (Drake's CenicIntegrator)",
}
"""Schemes of ``GetIntegrationSchemes()`` that Drake rejects for every scenario diagram."""


def validate_scenario(s) -> None:
    """Validate a whole ``Scenario``: its own keys, the rules joining blocks, then each block."""
    n = check_count(s.num_agents, "num_agents")
    check_count(s.seed, "seed", minimum=0)
    check_choice(s.level, LEVELS, "level")
    check_choice(s.form, FORMS, "form")
    if s.level == "dynamic" and s.form == "swarm":
        raise ValueError(
            "form: 'swarm' is only available on the kinematic level, got level: dynamic"
        )
    if s.level == "dynamic" and s.graph.kind in SWITCHING_GRAPH_KINDS:
        raise ValueError(
            f"graph.kind: {s.graph.kind!r} switches, but the dynamic level supports fixed graphs "
            f"only (one of {list(FIXED_GRAPH_KINDS)})"
        )
    horizon = check_positive(s.horizon, "horizon")
    _at_most(
        check_positive(s.log_period, "log_period"), horizon, "log_period", f"horizon = {horizon:g}"
    )
    validate_initial(s.initial, num_agents=n)
    validate_formation(s.formation, num_agents=n)
    if s.level == "kinematic":
        validate_law(s.law)
    validate_graph(s.graph, num_agents=n)
    validate_measurement(s.measurement, level=s.level)
    validate_integrator(s.integrator)
    if s.level == "dynamic":
        validate_dynamic(s.dynamic, num_agents=n)
    check_work(s)  # the work budget (drake_consensus.guards), once every number is valid


# -- blocks -------------------------------------------------------------------------------------


def validate_integrator(integrator, path: str = "integrator") -> None:
    """``scheme`` one of Drake's integration schemes, ``accuracy`` and ``max_step`` positive."""
    schemes = [name for name in GetIntegrationSchemes() if name not in UNSUPPORTED_SCHEMES]
    if integrator.scheme in UNSUPPORTED_SCHEMES:
        raise ValueError(
            f"{path}.scheme: {integrator.scheme!r} {UNSUPPORTED_SCHEMES[integrator.scheme]}; "
            f"use one of {schemes}"
        )
    check_choice(integrator.scheme, schemes, f"{path}.scheme")
    check_positive(integrator.accuracy, f"{path}.accuracy")
    check_positive(integrator.max_step, f"{path}.max_step")


def validate_initial(initial, *, num_agents: int, path: str = "initial") -> None:
    """Kinds of the draws, the ball radius in (0, pi], explicit poses and twists when used."""
    check_choice(initial.rotations, ROTATION_KINDS, f"{path}.rotations")
    check_choice(initial.translations, TRANSLATION_KINDS, f"{path}.translations")
    check_choice(initial.frame, FRAMES, f"{path}.frame")
    if initial.rotations == "ball":
        _angle(initial.max_angle, f"{path}.max_angle")
    _explicit(initial, path, ("rotations", "translations"), "poses", _pose_list, num_agents)
    check_choice(initial.angular_velocities, VELOCITY_KINDS, f"{path}.angular_velocities")
    check_choice(initial.linear_velocities, VELOCITY_KINDS, f"{path}.linear_velocities")
    check_nonnegative(initial.angular_velocity_scale, f"{path}.angular_velocity_scale")
    check_nonnegative(initial.linear_velocity_scale, f"{path}.linear_velocity_scale")
    kinds = ("angular_velocities", "linear_velocities")
    _explicit(initial, path, kinds, "velocities", _twist_list, num_agents)


def validate_formation(formation, *, num_agents: int, path: str = "formation") -> None:
    """The formation kind, the radius of random formations, explicit poses G_i*."""
    check_choice(formation.kind, FORMATION_KINDS, f"{path}.kind")
    if formation.kind == "random":
        _angle(formation.max_angle, f"{path}.max_angle")
    _explicit(formation, path, ("kind",), "poses", _pose_list, num_agents)


def validate_law(law, path: str = "law") -> None:
    """The kinematic law (a ``laws.LawSpec``), by its own ``validate``."""
    law.validate(path=path)


def validate_graph(graph, *, num_agents: int, path: str = "graph") -> None:
    """The graph kind and the keys it uses; every adjacency matrix and agent signal."""
    kind = check_choice(graph.kind, GRAPH_KINDS, f"{path}.kind")
    if kind == "fixed":
        if graph.adjacency is None:
            raise ValueError(
                f"{path}.adjacency: required for {path}.kind 'fixed' (an (n, n) matrix)"
            )
        graphs.check_adjacency(graph.adjacency, num_agents, name=f"{path}.adjacency")
    elif graph.adjacency is not None:
        raise ValueError(f"{path}.adjacency: given, but {path}.kind is {kind!r}, not 'fixed'")
    if kind in ("random", "switching_random"):
        _at_most(check_nonnegative(graph.density, f"{path}.density"), 1.0, f"{path}.density", "1")
    if kind in FAMILY_GRAPH_KINDS:
        check_positive(graph.weight, f"{path}.weight")
    if kind == "switching_random" or (kind == "schedule" and graph.adjacencies):
        check_positive(graph.switching_period, f"{path}.switching_period")
    if kind != "schedule":
        for key in ("adjacencies", "signals"):
            if getattr(graph, key):
                raise ValueError(f"{path}.{key}: given, but {path}.kind is not 'schedule'")
        return
    if bool(graph.adjacencies) == bool(graph.signals):
        raise ValueError(
            f"{path}: kind 'schedule' needs exactly one of {path}.adjacencies (periodic "
            f"switching) and {path}.signals (one neighbourhood signal per agent)"
        )
    for k, A in enumerate(graph.adjacencies):
        graphs.check_adjacency(A, num_agents, name=f"{path}.adjacencies[{k}]")
    if graph.signals:
        if len(graph.signals) != num_agents:
            raise ValueError(
                f"{path}.signals must hold {num_agents} signals (one per agent), "
                f"got {len(graph.signals)}"
            )
        for i, signal in enumerate(graph.signals):
            validate_signal(signal, agent=i, num_agents=num_agents, path=f"{path}.signals[{i}]")
        if graph.undirected:
            raise ValueError(f"{path}.undirected: not supported with {path}.signals")


def validate_signal(signal, *, agent: int, num_agents: int, path: str) -> None:
    """One agent's signal: times from 0, strictly increasing; one row of A per time, a_ii > 0."""
    times = as_float_array(signal.times, f"{path}.times").reshape(-1)
    rows = as_float_array(signal.rows, f"{path}.rows")
    if rows.ndim == 1:
        rows = rows[None, :]
    if times.size == 0 or times[0] != 0.0:
        raise ValueError(f"{path}.times must start at 0, got {times.tolist()}")
    if np.any(np.diff(times) <= 0):
        raise ValueError(f"{path}.times must be strictly increasing, got {times.tolist()}")
    if rows.shape != (times.size, num_agents):
        raise ValueError(
            f"{path}.rows must have shape ({times.size}, {num_agents}) (one row of A per "
            f"switching time), got shape {rows.shape}"
        )
    check_weights(rows, f"{path}.rows")
    if np.any(rows[:, agent] <= 0):
        k = int(np.flatnonzero(rows[:, agent] <= 0)[0])
        raise ValueError(
            f"{path}.rows[{k}] must have the self-loop a_{agent}{agent} > 0, "
            f"got {float(rows[k, agent])!r}"
        )


def validate_measurement(measurement, *, level: str, path: str = "measurement") -> None:
    """Sampling period >= 0, the noise model and its magnitudes; what each level supports."""
    period = check_nonnegative(measurement.sampling_period, f"{path}.sampling_period")
    check_choice(measurement.noise, NOISE_KINDS, f"{path}.noise")
    check_nonnegative(measurement.magnitude, f"{path}.magnitude")
    check_nonnegative(measurement.translation_magnitude, f"{path}.translation_magnitude")
    if measurement.noise != "none" and period == 0:
        raise ValueError(
            f"{path}.noise: {measurement.noise!r} needs sampled measurements "
            f"({path}.sampling_period > 0)"
        )
    if measurement.exact_sampled_agents:
        if period == 0:
            raise ValueError(f"{path}.exact_sampled_agents: needs {path}.sampling_period > 0")
        if level != "kinematic":
            raise ValueError(f"{path}.exact_sampled_agents: only on the kinematic level")
    if level == "dynamic" and (period > 0 or measurement.noise != "none"):
        raise ValueError(
            f"{path}: sampled or noisy measurements are only supported on the kinematic level"
        )


def validate_dynamic(dynamic, *, num_agents: int, path: str = "dynamic") -> None:
    """The dynamic law (``DynamicLawSpec.validate``), the plant, the inertias and masses."""
    dynamic.law.validate(path=f"{path}.law")
    check_choice(dynamic.plant, PLANTS, f"{path}.plant")
    dynamic_parameters(dynamic, num_agents, path)


def dynamic_parameters(dynamic, num_agents: int, path: str = "dynamic") -> tuple:
    """``(inertias (n, 3, 3) [kg m^2], masses (n,) [kg])`` of a ``Dynamic`` block, checked.

    Per-agent lists (``inertias``, ``masses``) override the shared values (``inertia``,
    ``mass``). The checks are the ones the plant's systems apply (``dynamic_laws.check_inertia``,
    for ``plant: multibody`` ``check_physical_inertia`` with the triangle inequality Drake needs,
    and ``check_masses``): one tolerance each, so a block that passes here builds.
    """
    n = num_agents
    check = check_physical_inertia if dynamic.plant == "multibody" else check_inertia
    if dynamic.inertias:
        name = f"{path}.inertias"
        _count(dynamic.inertias, n, name, "(3, 3) inertia matrices")
        stack = []
        for k, J in enumerate(dynamic.inertias):
            if np.shape(J) != (3, 3):
                raise ValueError(
                    f"{name}[{k}] must be a (3, 3) inertia matrix, got shape {np.shape(J)}"
                )
            stack.append(as_float_array(J, f"{name}[{k}]"))
        inertias = check(np.stack(stack), n, name)
    else:
        name = f"{path}.inertia"
        if np.shape(dynamic.inertia) != (3, 3):
            raise ValueError(
                f"{name} must be a (3, 3) inertia matrix shared by all agents (per-agent ones "
                f"go in {path}.inertias), got shape {np.shape(dynamic.inertia)}"
            )
        inertias = check(dynamic.inertia, n, name)
    if dynamic.masses:
        name = f"{path}.masses"
        _count(dynamic.masses, n, name, "masses")
        masses = check_masses(dynamic.masses, n, name)
    else:
        masses = check_masses(dynamic.mass, n, f"{path}.mass")
    return inertias, masses


# -- helpers ------------------------------------------------------------------------------------


def _at_most(value: float, upper: float, path: str, upper_text: str) -> float:
    if value > upper:
        raise ValueError(f"{path} must be <= {upper_text}, got {value!r}")
    return value


def _angle(value, path: str) -> float:
    """A radius [rad] in (0, pi]."""
    return _at_most(check_positive(value, path), math.pi, path, "pi")


def _count(items, n: int, path: str, what: str) -> None:
    if len(items) != n:
        raise ValueError(f"{path} must hold {n} {what} (one per agent), got {len(items)}")


def _explicit(block, path: str, kinds: tuple, key: str, check, n: int) -> None:
    """``block.<key>`` (a list, one entry per agent) is checked when one of the ``kinds`` keys
    is ``'explicit'``, and must be empty otherwise."""
    if any(getattr(block, kind) == "explicit" for kind in kinds):
        check(getattr(block, key), n, f"{path}.{key}")
    elif getattr(block, key):
        names = [f"{path}.{kind}" for kind in kinds]
        which = f"{names[0]} is not" if len(names) == 1 else f"neither {' nor '.join(names)} is"
        raise ValueError(
            f"{path}.{key}: given, but {which} 'explicit' (set "
            f"{'it' if len(names) == 1 else 'one of them'} to 'explicit' or remove the {key})"
        )


def _pose_list(poses, n: int, path: str) -> np.ndarray:
    """A list of n 4x4 poses in SE(3) as ``(n, 4, 4)``."""
    _count(poses, n, path, "poses (4x4 homogeneous matrices)")
    for k, G in enumerate(poses):
        if np.shape(G) != (4, 4):
            raise ValueError(
                f"{path}[{k}] must be a 4x4 homogeneous matrix, got shape {np.shape(G)}"
            )
    return check_pose_stack(
        np.stack([as_float_array(G, f"{path}[{k}]") for k, G in enumerate(poses)]), path
    )


def _twist_list(twists, n: int, path: str) -> np.ndarray:
    """A list of n body twists ``[omega; v]`` as ``(n, 6)``."""
    _count(twists, n, path, f"twists ({TWIST_SIZE} entries [omega; v])")
    for k, xi in enumerate(twists):
        if np.shape(xi) != (TWIST_SIZE,):
            raise ValueError(
                f"{path}[{k}] must have {TWIST_SIZE} entries [omega; v], got shape {np.shape(xi)}"
            )
    return np.stack([as_float_array(xi, f"{path}[{k}]") for k, xi in enumerate(twists)])
