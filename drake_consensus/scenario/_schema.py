"""The scenario schema: the dataclass tree that ``yaml_load_typed`` fills from a YAML file.

Every block is a dataclass whose fields are the YAML keys (defaults for missing keys); the
allowed values of the string keys are the kind tuples of ``_kinds``. The law blocks are the maths
layer's own :class:`~drake_consensus.laws.LawSpec` and
:class:`~drake_consensus.dynamic_laws.DynamicLawSpec`. This module must not use
``from __future__ import annotations``: yaml_load_typed needs real field types.

Conventions (docs/conventions.md): poses ``G_i = X_WBi`` are 4x4 homogeneous matrices, twists
body-frame ``[omega; v]``, SI units (s, rad, m, kg, kg m^2).
"""

import dataclasses
import math

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.systems.analysis import SimulatorConfig

from ..dynamic_laws import DynamicLawSpec
from ..laws import LawSpec
from ._validation import validate_scenario


@dataclasses.dataclass
class Integrator:
    """Drake integrator settings (``SimulatorConfig`` fields under the project's own names)."""

    scheme: str = "runge_kutta3"
    """One of ``pydrake.systems.analysis.GetIntegrationSchemes()``."""
    accuracy: float = 1e-6
    """Target accuracy of error-controlled integrators."""
    max_step: float = 0.1
    """Largest step [s]; the step of fixed-step integration."""
    fixed_step: bool = False
    """Integrate with fixed steps of ``max_step`` (no error control)."""

    def to_simulator_config(self):
        """The equivalent ``pydrake.systems.analysis.SimulatorConfig``."""
        return SimulatorConfig(
            integration_scheme=self.scheme,
            max_step_size=float(self.max_step),
            accuracy=float(self.accuracy),
            use_error_control=not self.fixed_step,
        )


@dataclasses.dataclass
class Initial:
    """Initial poses (and, on the dynamic level, body velocities) of the agents."""

    rotations: str = "ball"
    """haar (uniform on SO(3)) | ball (uniform on B_max_angle(I)) | identity | explicit."""
    max_angle: float = math.pi / 2
    """Radius [rad] of the ball for ``rotations: ball``."""
    translations: str = "unit_cube"
    """unit_cube (uniform on [0, 1]^3) | zero | explicit."""
    frame: str = "poses"
    """poses: the draws are G_i(0); formation_coordinates: they are G~_i(0), and
    G_i(0) = G~_i(0) G_i* (without a formation G_i* = I: both frames are the same)."""
    poses: list[np.ndarray] = dataclasses.field(default_factory=list)
    """Explicit 4x4 poses, one per agent (used by the ``explicit`` options)."""
    angular_velocities: str = "zero"
    """Dynamic level: zero | gaussian (N(0, angular_velocity_scale^2) per entry) | explicit."""
    angular_velocity_scale: float = 0.1
    linear_velocities: str = "zero"
    """Dynamic level: zero | gaussian | explicit."""
    linear_velocity_scale: float = 0.1
    velocities: list[np.ndarray] = dataclasses.field(default_factory=list)
    """Explicit body twists [omega; v] (6 entries, body frame), one per agent."""


@dataclasses.dataclass
class Formation:
    """Desired formation G_i* (consensus of G~_i = G_i G_i*^-1 is the formation)."""

    kind: str = "none"
    """none | random (rotations uniform on B_max_angle(I), translations uniform on [0, 1]^3)
    | explicit."""
    max_angle: float = math.pi / 2
    poses: list[np.ndarray] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class AgentSignal:
    """One agent's neighbourhood signal sigma^i(t).

    Row ``rows[k]`` of A (this agent's weights) holds on ``[times[k], times[k+1])``.
    """

    times: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1))
    """(K,) increasing switching times [s], the first one 0."""
    rows: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((1, 0)))
    """(K, n) weights a_ij of this agent i for each interval (a_ii > 0)."""


@dataclasses.dataclass
class Graph:
    """Communication graph (rows are receivers: a_ij > 0 iff agent i listens to j)."""

    kind: str = "random"
    """fixed | complete | cycle | path | star | random | switching_random | schedule."""
    adjacency: np.ndarray | None = None
    """(n, n) adjacency matrix for ``kind: fixed``."""
    density: float = 0.5
    """Probability of each extra edge of the random graphs (the paper's uniform {0, 1}: 0.5)."""
    weight: float = 1.0
    """Edge weight of the families complete | cycle | path | star."""
    undirected: bool = False
    """Families: the undirected variant; other kinds: a_ij = a_ji = max(a_ij, a_ji)."""
    switching_period: float = 0.1
    """Period [s] of ``switching_random`` and of a ``schedule`` given by ``adjacencies``."""
    adjacencies: list[np.ndarray] = dataclasses.field(default_factory=list)
    """``schedule``: cycle through these (n, n) matrices every ``switching_period``."""
    signals: list[AgentSignal] = dataclasses.field(default_factory=list)
    """``schedule``: one neighbourhood signal per agent (individual switching times)."""


@dataclasses.dataclass
class Measurement:
    """How the controllers see the poses."""

    sampling_period: float = 0.0
    """0: continuous measurement; > 0: poses sampled and held every sampling_period [s]."""
    noise: str = "none"
    """none | additive (random skew-symmetric matrices added to R) | on_manifold (R exp(w^))."""
    magnitude: float = 0.1
    """|eta| [rad] of the rotation noise: the spectral norm of the skew matrix hat(eta) added to R
    (its Frobenius norm is sqrt(2) |eta|), or the angle of exp(hat(eta)) for on_manifold."""
    translation_magnitude: float = 0.0
    """Norm [m] of the translation noise."""
    exact_sampled_agents: bool = False
    """Sampled: use SampledKinematicAgent (the twist of each sample held, exact
    G(t) = G_k exp(xi_k (t - t_k))) instead of continuous agents behind the sample-and-hold."""


@dataclasses.dataclass
class Dynamic:
    """Rigid-body (dynamic level) parameters; used when ``level: dynamic``."""

    law: DynamicLawSpec = dataclasses.field(default_factory=DynamicLawSpec)
    inertia: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    """(3, 3) body-frame inertia [kg m^2] shared by all agents."""
    inertias: list[np.ndarray] = dataclasses.field(default_factory=list)
    """Per-agent (3, 3) inertias (overrides ``inertia``)."""
    mass: float = 1.0
    """Mass [kg] shared by all agents."""
    masses: list[float] = dataclasses.field(default_factory=list)
    plant: str = "rigid_body"
    """rigid_body (the project's RigidBodyAgent) | multibody (Drake's MultibodyPlant)."""


@dataclasses.dataclass
class Scenario:
    """One simulation: agents, initial conditions, formation, law, graph, measurement, ..."""

    name: str = "scenario"
    description: str = ""
    num_agents: int = 5
    seed: int = 0
    """Seed of every random draw (``realize`` spawns independent streams from it)."""
    level: str = "kinematic"
    """kinematic | dynamic (``_kinds.LEVELS``)."""
    form: str = "per_agent"
    """per_agent | swarm (``_kinds.FORMS``; swarm only on the kinematic level)."""
    horizon: float = 20.0
    """Simulated time [s]."""
    log_period: float = 0.05
    """Period [s] of the logged samples."""
    initial: Initial = dataclasses.field(default_factory=Initial)
    formation: Formation = dataclasses.field(default_factory=Formation)
    law: LawSpec = dataclasses.field(default_factory=LawSpec)
    graph: Graph = dataclasses.field(default_factory=Graph)
    measurement: Measurement = dataclasses.field(default_factory=Measurement)
    integrator: Integrator = dataclasses.field(default_factory=Integrator)
    dynamic: Dynamic = dataclasses.field(default_factory=Dynamic)

    def validate(self) -> "Scenario":
        """Raise ``ValueError`` naming the key path of the first invalid entry; return self."""
        validate_scenario(self)
        return self

    def to_yaml(self) -> str:
        """The scenario as YAML text (loadable with ``load_scenario``)."""
        return yaml_dump_typed(self, schema=Scenario)
