"""Scenarios: a YAML-loadable dataclass tree describing one simulation, and its realization.

A :class:`Scenario` is loaded with :func:`load_scenario` (``pydrake.common.yaml.yaml_load_typed``:
unknown keys are errors, missing keys keep their defaults) and checked by
:meth:`Scenario.validate`, whose ``ValueError`` messages name the key path, e.g.
``graph.kind: 'rnd' is not one of [...]``. :func:`realize` draws everything random from
``scenario.seed`` with **independent** streams (``np.random.SeedSequence(seed).spawn``) for the
graph, the initial conditions, the formation, the measurement noise and the initial velocities,
so changing the law (or the noise) leaves the initial conditions and the graph unchanged: the
paper's Fig. 1 compares laws (9) and (10) from the same initial conditions.

Conventions (docs/conventions.md): poses ``G_i = X_WBi`` are 4x4 homogeneous matrices, the
formation ``G_i*`` enters through ``G~_i = G_i G_i*^-1``; twists are body-frame ``[omega; v]``;
SI units (s, rad, m).

The integrator block is the project's own :class:`Integrator` (mapped to Drake's
``SimulatorConfig`` by :meth:`Integrator.to_simulator_config`): ``SimulatorConfig`` itself is not
part of the schema because drake 1.51 dumps ``publish_every_time_step``, which 1.58 rejects.
"""

import dataclasses
import math
import os
import pathlib
import typing
import warnings

import numpy as np
import yaml as _pyyaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from . import graphs
from ._checks import check_poses
from .dynamic_laws import DynamicLawSpec
from .laws import LawSpec
from .lie import make_pose, random_rotations, so3_angle, so3_log
from .representations import get_representation

__all__ = [
    "FORMS",
    "LEVELS",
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
]

LEVELS = ("kinematic", "dynamic")
FORMS = ("per_agent", "swarm")
ROTATION_KINDS = ("haar", "ball", "identity", "explicit")
TRANSLATION_KINDS = ("unit_cube", "zero", "explicit")
FRAMES = ("poses", "formation_coordinates")
VELOCITY_KINDS = ("zero", "gaussian", "explicit")
FORMATION_KINDS = ("none", "random", "explicit")
GRAPH_KINDS = (
    "fixed",
    "complete",
    "cycle",
    "path",
    "star",
    "random",
    "switching_random",
    "schedule",
)
NOISE_KINDS = ("none", "additive", "on_manifold")
PLANTS = ("rigid_body", "multibody")
STREAMS = ("graph", "initial", "formation", "noise", "velocities")
"""Order of the independent child seeds spawned from ``scenario.seed`` (never reorder)."""


class ScenarioWarning(UserWarning):
    """A scenario is valid but leaves the region where a proposition of the paper applies."""


# -- the schema ---------------------------------------------------------------------------------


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
        from pydrake.systems.analysis import SimulatorConfig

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
    G_i(0) = G~_i(0) G_i*."""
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
    """Norm of the rotation noise (Frobenius norm of the skew matrix, or |w| [rad])."""
    translation_magnitude: float = 0.0
    """Norm [m] of the translation noise."""
    exact_sampled_agents: bool = False
    """Sampled, noise-free: use SampledKinematicAgent (exact G <- G exp(xi h)) instead of
    continuous agents behind a ZeroOrderHold."""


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
    level: str = "kinematic"
    form: str = "per_agent"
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
        _validate(self)
        return self

    def to_yaml(self) -> str:
        """The scenario as YAML text (loadable with :func:`load_scenario`)."""
        return dump_scenario(self)


# -- validation ---------------------------------------------------------------------------------


def _choice(path, value, choices):
    if value not in choices:
        raise ValueError(f"{path}: {value!r} is not one of {list(choices)}")


def _number(path, value, *, positive=False, nonnegative=False, upper=None):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    if positive and x <= 0:
        raise ValueError(f"{path}: expected a positive number, got {value!r}")
    if nonnegative and x < 0:
        raise ValueError(f"{path}: expected a non-negative number, got {value!r}")
    if upper is not None and x > upper:
        raise ValueError(f"{path}: expected a number <= {upper:.17g}, got {value!r}")
    return x


def _pose_list(path, poses, n) -> np.ndarray:
    if len(poses) != n:
        raise ValueError(f"{path}: expected {n} poses (one 4x4 matrix per agent), got {len(poses)}")
    for k, G in enumerate(poses):
        G = np.asarray(G)
        if G.shape != (4, 4):
            raise ValueError(f"{path}[{k}]: expected a 4x4 homogeneous matrix, got shape {G.shape}")
    try:
        return check_poses(np.stack([np.asarray(G, dtype=float) for G in poses]), path)
    except ValueError as error:
        raise ValueError(
            str(error) if str(error).startswith(path) else f"{path}: {error}"
        ) from None


def _vector_list(path, vectors, n, size) -> np.ndarray:
    if len(vectors) != n:
        raise ValueError(f"{path}: expected {n} entries (one per agent), got {len(vectors)}")
    out = []
    for k, v in enumerate(vectors):
        v = np.asarray(v, dtype=float)
        if v.shape != (size,):
            raise ValueError(f"{path}[{k}]: expected {size} entries, got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{path}[{k}]: entries must be finite, got {v}")
        out.append(v)
    return np.stack(out)


def _check_adjacency(path, A, n) -> np.ndarray:
    A = np.asarray(A, dtype=float)
    if A.shape != (n, n):
        raise ValueError(f"{path}: expected an ({n}, {n}) adjacency matrix, got shape {A.shape}")
    try:
        graphs.check_adjacency(A)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    return A


def _validate(s: Scenario) -> None:
    if not isinstance(s.num_agents, int) or isinstance(s.num_agents, bool) or s.num_agents < 1:
        raise ValueError(f"num_agents: expected a positive integer, got {s.num_agents!r}")
    n = s.num_agents
    if not isinstance(s.seed, int) or isinstance(s.seed, bool) or s.seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {s.seed!r}")
    _choice("level", s.level, LEVELS)
    _choice("form", s.form, FORMS)
    if s.level == "dynamic" and s.form == "swarm":
        raise ValueError("form: 'swarm' is only available on the kinematic level")
    horizon = _number("horizon", s.horizon, positive=True)
    _number("log_period", s.log_period, positive=True, upper=horizon)

    # initial conditions
    ini = s.initial
    _choice("initial.rotations", ini.rotations, ROTATION_KINDS)
    _choice("initial.translations", ini.translations, TRANSLATION_KINDS)
    _choice("initial.frame", ini.frame, FRAMES)
    if ini.rotations == "ball":
        _number("initial.max_angle", ini.max_angle, positive=True, upper=math.pi)
    explicit = "explicit" in (ini.rotations, ini.translations)
    if explicit:
        _pose_list("initial.poses", ini.poses, n)
    elif ini.poses:
        raise ValueError(
            "initial.poses: given, but neither initial.rotations nor initial.translations is "
            "'explicit' (set one of them to 'explicit' or remove the poses)"
        )
    if ini.frame == "formation_coordinates" and s.formation.kind == "none":
        pass  # G* = I: formation coordinates are the poses
    _choice("initial.angular_velocities", ini.angular_velocities, VELOCITY_KINDS)
    _choice("initial.linear_velocities", ini.linear_velocities, VELOCITY_KINDS)
    _number("initial.angular_velocity_scale", ini.angular_velocity_scale, nonnegative=True)
    _number("initial.linear_velocity_scale", ini.linear_velocity_scale, nonnegative=True)
    if "explicit" in (ini.angular_velocities, ini.linear_velocities):
        _vector_list("initial.velocities", ini.velocities, n, 6)
    elif ini.velocities:
        raise ValueError(
            "initial.velocities: given, but neither initial.angular_velocities nor "
            "initial.linear_velocities is 'explicit'"
        )

    # formation
    f = s.formation
    _choice("formation.kind", f.kind, FORMATION_KINDS)
    if f.kind == "random":
        _number("formation.max_angle", f.max_angle, positive=True, upper=math.pi)
    if f.kind == "explicit":
        _pose_list("formation.poses", f.poses, n)
    elif f.poses:
        raise ValueError("formation.poses: given, but formation.kind is not 'explicit'")

    # law (kinematic level)
    if s.level == "kinematic":
        try:
            s.law.validate()
        except ValueError as error:
            message = str(error).replace("LawSpec.", "law.")
            raise ValueError(message if message.startswith("law.") else f"law: {message}") from None

    # graph
    g = s.graph
    _choice("graph.kind", g.kind, GRAPH_KINDS)
    if g.kind == "fixed":
        if g.adjacency is None:
            raise ValueError("graph.adjacency: required for graph.kind 'fixed' (an (n, n) matrix)")
        _check_adjacency("graph.adjacency", g.adjacency, n)
    elif g.adjacency is not None:
        raise ValueError(f"graph.adjacency: given, but graph.kind is {g.kind!r}, not 'fixed'")
    if g.kind in ("random", "switching_random"):
        _number("graph.density", g.density, nonnegative=True, upper=1.0)
    if g.kind in ("complete", "cycle", "path", "star"):
        _number("graph.weight", g.weight, positive=True)
    if g.kind == "switching_random" or (g.kind == "schedule" and g.adjacencies):
        _number("graph.switching_period", g.switching_period, positive=True)
    if g.kind == "schedule":
        if bool(g.adjacencies) == bool(g.signals):
            raise ValueError(
                "graph: kind 'schedule' needs exactly one of graph.adjacencies (periodic "
                "switching) and graph.signals (one neighbourhood signal per agent)"
            )
        for k, A in enumerate(g.adjacencies):
            _check_adjacency(f"graph.adjacencies[{k}]", A, n)
        if g.signals:
            if len(g.signals) != n:
                raise ValueError(
                    f"graph.signals: expected {n} signals (one per agent), got {len(g.signals)}"
                )
            for i, sig in enumerate(g.signals):
                _check_signal(f"graph.signals[{i}]", sig, i, n)
            if g.undirected:
                raise ValueError("graph.undirected: not supported with graph.signals")
    else:
        if g.adjacencies:
            raise ValueError("graph.adjacencies: given, but graph.kind is not 'schedule'")
        if g.signals:
            raise ValueError("graph.signals: given, but graph.kind is not 'schedule'")

    # measurement
    m = s.measurement
    period = _number("measurement.sampling_period", m.sampling_period, nonnegative=True)
    _choice("measurement.noise", m.noise, NOISE_KINDS)
    _number("measurement.magnitude", m.magnitude, nonnegative=True)
    _number("measurement.translation_magnitude", m.translation_magnitude, nonnegative=True)
    if m.noise != "none" and period == 0:
        raise ValueError(
            f"measurement.noise: {m.noise!r} needs sampled measurements "
            "(measurement.sampling_period > 0)"
        )
    if m.exact_sampled_agents:
        if period == 0:
            raise ValueError(
                "measurement.exact_sampled_agents: needs measurement.sampling_period > 0"
            )
        if s.level != "kinematic":
            raise ValueError("measurement.exact_sampled_agents: only on the kinematic level")
    if s.level == "dynamic" and (period > 0 or m.noise != "none"):
        raise ValueError(
            "measurement: sampled or noisy measurements are only supported on the kinematic level"
        )

    # integrator
    from pydrake.systems.analysis import GetIntegrationSchemes

    it = s.integrator
    _choice("integrator.scheme", it.scheme, list(GetIntegrationSchemes()))
    _number("integrator.accuracy", it.accuracy, positive=True)
    _number("integrator.max_step", it.max_step, positive=True)

    # dynamic level
    if s.level == "dynamic":
        d = s.dynamic
        try:
            d.law.validate()
        except ValueError as error:
            message = str(error)
            message = (
                f"dynamic.{message}" if message.startswith("law.") else f"dynamic.law: {message}"
            )
            raise ValueError(message) from None
        if s.graph.kind in ("switching_random", "schedule"):
            raise ValueError(
                f"graph.kind: {s.graph.kind!r} switches, but the dynamic level supports fixed "
                "graphs only"
            )
        _choice("dynamic.plant", d.plant, PLANTS)
        _inertias(s)
        _masses(s)


def _check_signal(path, sig: AgentSignal, i: int, n: int) -> None:
    times = np.asarray(sig.times, dtype=float).reshape(-1)
    rows = np.asarray(sig.rows, dtype=float)
    if rows.ndim == 1:
        rows = rows[None, :]
    if times.size == 0 or times[0] != 0.0:
        raise ValueError(f"{path}.times: must start at 0, got {times}")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise ValueError(f"{path}.times: must be finite and strictly increasing, got {times}")
    if rows.shape != (times.size, n):
        raise ValueError(
            f"{path}.rows: expected shape ({times.size}, {n}) (one row of A per switching time), "
            f"got {rows.shape}"
        )
    if not np.all(np.isfinite(rows)) or np.any(rows < 0):
        raise ValueError(f"{path}.rows: weights must be finite and non-negative, got {rows}")
    if np.any(rows[:, i] <= 0):
        raise ValueError(f"{path}.rows: the self-loop a_{i}{i} must be positive in every row")


def _inertias(s: Scenario) -> np.ndarray:
    n = s.num_agents
    d = s.dynamic
    if d.inertias:
        if len(d.inertias) != n:
            raise ValueError(
                f"dynamic.inertias: expected {n} (3, 3) matrices, got {len(d.inertias)}"
            )
        J = [np.asarray(x, dtype=float) for x in d.inertias]
        names = [f"dynamic.inertias[{k}]" for k in range(n)]
    else:
        J = [np.asarray(d.inertia, dtype=float)] * n
        names = ["dynamic.inertia"] * n
    for name, Jk in zip(names, J, strict=True):
        if Jk.shape != (3, 3):
            raise ValueError(f"{name}: expected a (3, 3) inertia matrix, got shape {Jk.shape}")
        if not np.all(np.isfinite(Jk)) or not np.allclose(Jk, Jk.T):
            raise ValueError(f"{name}: expected a finite symmetric matrix, got {Jk.tolist()}")
        if np.linalg.eigvalsh(Jk).min() <= 0:
            raise ValueError(
                f"{name}: must be positive definite, eigenvalues {np.linalg.eigvalsh(Jk)}"
            )
    return np.stack(J)


def _masses(s: Scenario) -> np.ndarray:
    n = s.num_agents
    d = s.dynamic
    if d.masses:
        if len(d.masses) != n:
            raise ValueError(f"dynamic.masses: expected {n} masses, got {len(d.masses)}")
        return np.array(
            [_number(f"dynamic.masses[{k}]", m, positive=True) for k, m in enumerate(d.masses)]
        )
    return np.full(n, _number("dynamic.mass", d.mass, positive=True))


# -- loading and dumping ------------------------------------------------------------------------


def _looks_like_path(value) -> bool:
    if isinstance(value, os.PathLike):
        return True
    if not isinstance(value, str):
        return False
    if "\n" in value:
        return False
    return os.path.isfile(value) or value.endswith((".yaml", ".yml"))


def _nest(overrides: dict) -> dict:
    """``{"a.b": 1, "c": 2}`` -> ``{"a": {"b": 1}, "c": 2}`` with arrays as lists."""
    nested: dict = {}
    for key, value in overrides.items():
        parts = str(key).split(".")
        node = nested
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ValueError(f"overrides: {key!r} conflicts with another override")
        if isinstance(value, np.ndarray):
            value = value.tolist()
        elif isinstance(value, np.generic):
            value = value.item()
        node[parts[-1]] = value
    return nested


def _yaml_load(schema, *, source: str, data=None, filename=None, defaults=None):
    try:
        if filename is not None:
            return yaml_load_typed(schema=schema, filename=filename, defaults=defaults)
        return yaml_load_typed(schema=schema, data=data, defaults=defaults)
    except Exception as error:  # yaml parse errors, RuntimeError (unknown keys, types), ValueError
        message = " ".join(str(error).split())
        raise ValueError(f"{source}: invalid scenario: {message}") from error


def load_scenario(path_or_text, overrides=None, *, validate: bool = True) -> Scenario:
    """Load a :class:`Scenario` from a YAML file (a path) or YAML text, then validate it.

    ``overrides`` is a dict of dotted key paths (``{"seed": 3, "law.kind": "first_relative"}``)
    or YAML text, applied on top of the loaded scenario with the same type checks. Unknown keys,
    wrong types and malformed YAML raise ``ValueError`` naming the file (or ``<text>``).
    """
    if isinstance(path_or_text, Scenario):
        scenario = _copy(path_or_text)
        source = "<scenario>"
    elif _looks_like_path(path_or_text):
        path = pathlib.Path(path_or_text)
        source = str(path)
        if not path.is_file():
            raise ValueError(f"{source}: scenario file not found")
        scenario = _yaml_load(Scenario, source=source, filename=str(path))
    elif isinstance(path_or_text, str):
        source = "<text>"
        if not path_or_text.strip():
            scenario = Scenario()
        else:
            scenario = _yaml_load(Scenario, source=source, data=path_or_text)
    else:
        raise ValueError(
            "path_or_text: expected a path, YAML text or a Scenario, got "
            f"{type(path_or_text).__name__}"
        )
    if overrides:
        if isinstance(overrides, dict):
            text = _pyyaml.safe_dump(_nest(overrides))
        elif isinstance(overrides, str):
            text = overrides
        else:
            raise ValueError(
                f"overrides: expected a dict or YAML text, got {type(overrides).__name__}"
            )
        scenario = _yaml_load(
            Scenario, source=f"{source} (overrides)", data=text, defaults=_copy(scenario)
        )
    if validate:
        scenario.validate()
    return scenario


def _copy(scenario: Scenario) -> Scenario:
    import copy

    return copy.deepcopy(scenario)


def dump_scenario(scenario: Scenario, path=None) -> str:
    """YAML text of ``scenario`` (written to ``path`` too when given)."""
    text = yaml_dump_typed(scenario, schema=Scenario)
    if path is not None:
        pathlib.Path(path).write_text(text)
    return text


# -- realization --------------------------------------------------------------------------------


@dataclasses.dataclass
class Realization:
    """Everything random of a scenario, drawn from its seed.

    Attributes:
        num_agents: n.
        initial_poses: ``(n, 4, 4)`` G_i(0).
        formation: ``(n, 4, 4)`` G_i* or None (no formation: consensus).
        schedule: the graph signal (``graphs.SwitchingSchedule``).
        initial_adjacency: ``(n, n)`` A at t = 0.
        initial_velocities: ``(n, 6)`` body twists [omega; v] at t = 0 (dynamic level) or None.
        noise_seed: integer seed of the measurement noise.
        seeds: the child ``SeedSequence`` of each stream (``STREAMS``).
        inertias: ``(n, 3, 3)`` body-frame inertias J_i [kg m^2] (dynamic level) or None.
        masses: ``(n,)`` masses m_i [kg] (dynamic level) or None.
    """

    num_agents: int
    initial_poses: np.ndarray
    formation: np.ndarray | None
    schedule: typing.Any
    initial_adjacency: np.ndarray
    initial_velocities: np.ndarray | None
    noise_seed: int
    seeds: dict
    inertias: np.ndarray | None = None
    masses: np.ndarray | None = None

    def formation_coordinates(self) -> np.ndarray:
        """``G~_i(0) = G_i(0) G_i*^-1`` (the poses themselves without a formation)."""
        if self.formation is None:
            return self.initial_poses.copy()
        return self.initial_poses @ _inverse(self.formation)


def _inverse(G):
    R = G[..., :3, :3]
    T = G[..., :3, 3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(G)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T)
    out[..., 3, 3] = 1.0
    return out


def _draw_poses(n, rng, rotations, max_angle, translations, explicit):
    if rotations == "haar":
        R = random_rotations(n, rng)
    elif rotations == "ball":
        R = random_rotations(n, rng, max_angle=max_angle)
    elif rotations == "identity":
        R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    else:
        R = explicit[:, :3, :3]
    if translations == "unit_cube":
        T = rng.uniform(0.0, 1.0, size=(n, 3))
    elif translations == "zero":
        T = np.zeros((n, 3))
    else:
        T = explicit[:, :3, 3]
    return make_pose(R, T)


def _symmetrize(A):
    return np.maximum(A, A.T)


def _schedule(s: Scenario, rng: np.random.Generator):
    g = s.graph
    n = s.num_agents
    if g.kind == "fixed":
        A = np.asarray(g.adjacency, dtype=float)
        return graphs.SwitchingSchedule.fixed(_symmetrize(A) if g.undirected else A)
    if g.kind in ("complete", "cycle", "path", "star"):
        A = graphs.GRAPH_FAMILIES[g.kind](n, weight=g.weight, undirected=g.undirected)
        return graphs.SwitchingSchedule.fixed(A)
    if g.kind == "random":
        A = graphs.random_quasi_strongly_connected(n, rng, density=g.density)
        return graphs.SwitchingSchedule.fixed(_symmetrize(A) if g.undirected else A)
    if g.kind == "switching_random":
        schedule = graphs.random_switching_schedule(
            n, rng, period=g.switching_period, horizon=s.horizon, density=g.density
        )
        if g.undirected:
            schedule = graphs.SwitchingSchedule(
                _symmetrize(schedule.initial_adjacency),
                schedule.switching_times,
                np.maximum(schedule.adjacencies, np.swapaxes(schedule.adjacencies, -1, -2)),
                period=schedule.period,
            )
        return schedule
    # schedule
    if g.adjacencies:
        mats = [np.asarray(A, dtype=float) for A in g.adjacencies]
        if g.undirected:
            mats = [_symmetrize(A) for A in mats]
        return graphs.SwitchingSchedule.periodic(mats, g.switching_period)
    signals = []
    for i, sig in enumerate(g.signals):
        times = np.asarray(sig.times, dtype=float).reshape(-1)
        rows = np.asarray(sig.rows, dtype=float).reshape(times.size, n)
        signals.append(
            graphs.AgentSwitchingSignal(
                agent=i, initial_row=rows[0], times=times[1:], rows=rows[1:]
            )
        )
    return graphs.SwitchingSchedule.from_agent_signals(signals)


def realize(scenario: Scenario, *, warn: bool = True) -> Realization:
    """Draw the graph, initial conditions, formation and noise seed of ``scenario``.

    Each of them has its own stream spawned from ``scenario.seed`` (``STREAMS``), so e.g. the
    initial conditions do not depend on the law, the graph kind or the noise. With ``warn``,
    emits a :class:`ScenarioWarning` when the initial (formation-coordinate) rotations leave the
    region that the paper's proposition for the chosen law needs.
    """
    s = scenario.validate()
    n = s.num_agents
    children = np.random.SeedSequence(s.seed).spawn(len(STREAMS))
    seeds = dict(zip(STREAMS, children, strict=True))
    rngs = {name: np.random.default_rng(seq) for name, seq in seeds.items()}

    schedule = _schedule(s, rngs["graph"])
    A0 = np.asarray(schedule.adjacency_at(0.0), dtype=float)

    f = s.formation
    if f.kind == "none":
        G_star = None
    elif f.kind == "random":
        G_star = _draw_poses(n, rngs["formation"], "ball", f.max_angle, "unit_cube", None)
    else:
        G_star = np.stack([np.asarray(G, dtype=float) for G in f.poses])

    ini = s.initial
    explicit = np.stack([np.asarray(G, dtype=float) for G in ini.poses]) if ini.poses else None
    drawn = _draw_poses(
        n, rngs["initial"], ini.rotations, ini.max_angle, ini.translations, explicit
    )
    if ini.frame == "formation_coordinates" and G_star is not None:
        G0 = drawn @ G_star
    else:
        G0 = drawn

    velocities = inertias = masses = None
    if s.level == "dynamic":
        inertias = _inertias(s)
        masses = _masses(s)
        rng = rngs["velocities"]
        explicit_v = (
            np.stack([np.asarray(v, float) for v in ini.velocities]) if ini.velocities else None
        )
        omega = _draw_vectors(
            n, rng, ini.angular_velocities, ini.angular_velocity_scale, explicit_v, 0
        )
        v = _draw_vectors(n, rng, ini.linear_velocities, ini.linear_velocity_scale, explicit_v, 3)
        velocities = np.concatenate([omega, v], axis=1)

    noise_seed = int(rngs["noise"].integers(0, 2**31 - 1))
    realization = Realization(
        num_agents=n,
        initial_poses=G0,
        formation=G_star,
        schedule=schedule,
        initial_adjacency=A0,
        initial_velocities=velocities,
        noise_seed=noise_seed,
        seeds=seeds,
        inertias=inertias,
        masses=masses,
    )
    if warn:
        for message in region_warnings(s, realization):
            warnings.warn(message, ScenarioWarning, stacklevel=2)
    return realization


def _draw_vectors(n, rng, kind, scale, explicit, offset):
    if kind == "zero":
        return np.zeros((n, 3))
    if kind == "gaussian":
        return scale * rng.standard_normal((n, 3))
    return explicit[:, offset : offset + 3]


def _law_region(s: Scenario):
    """(radius, relative, reference) of the ball the proposition for ``s.law`` needs, or None."""
    law = s.law
    if law.kind == "first_absolute":
        return math.pi / 2, False, "proposition:first_control_law:1 (law (9)) needs B_{pi/2}(I)"
    if law.kind == "first_relative":
        return math.pi / 4, True, "proposition:first_control_law:2 (law (10)) needs q < pi/4"
    rotation = getattr(law, "rotation", "none")
    if rotation in ("absolute", "feedback_linearized"):
        r = get_representation(law.representation).injectivity_radius
        return (
            r,
            False,
            (
                f"proposition:thm:1 (law (11), representation {law.representation!r}) "
                f"needs q < r = {r:.4g}"
            ),
        )
    if rotation == "relative":
        r = get_representation(law.representation).injectivity_radius
        return (
            r / 2,
            True,
            (
                f"proposition:thm:2 (law (12), representation {law.representation!r}) "
                f"needs q < r/2 = {r / 2:.4g}"
            ),
        )
    return None


def region_warnings(s: Scenario, realization: Realization) -> list[str]:
    """Human-readable reasons why the paper's guarantees may not apply to this realization."""
    messages = []
    if s.level == "dynamic":
        return _dynamic_region_warnings(s, realization)
    region = _law_region(s)
    if region is not None:
        radius, relative, reference = region
        R = realization.formation_coordinates()[:, :3, :3]
        q = float(np.max(so3_angle(R, check=False)))
        inside = q < radius
        if not inside and relative:
            # relative laws are invariant under a common rotation Q: try Q = R~_k
            pairwise = so3_angle(np.swapaxes(R, -1, -2)[:, None] @ R[None, :], check=False)
            inside = bool(np.min(pairwise.max(axis=1)) < radius)
        if not inside:
            messages.append(
                f"initial rotations (of G~ = G G*^-1) reach {q:.4g} rad from the identity: "
                f"{reference}; convergence is not guaranteed"
            )
    if s.law.kind == "second" and getattr(s.law, "translation", None) == "absolute":
        messages.append(
            "law (13) (translation: absolute) does not guarantee translation consensus in general "
            "(see the paper's counterexample in Section 'Translations')"
        )
    return messages


def _dynamic_region_warnings(s: Scenario, realization: Realization) -> list[str]:
    """Why Proposition thm:4 ((18)) or thm:5 ((19)) may not apply to this realization.

    Evaluated on the formation coordinates (``R~_i``, ``omega~_i = R_i* omega_i``; the poses
    and velocities themselves without a formation), with the balls read as norm balls:

    * (18): thm:4 needs a strongly connected graph and ``max_i |(x_i, omega-bar_i)| < pi``;
    * (19): thm:5 needs a quasi-strongly connected graph, ``r1 = max_i |x_i| < r/2`` (``r`` the
      injectivity radius of the representation; the law is invariant under a common rotation,
      so the smallest ``r1`` over re-centrings ``R_k^T R_i`` counts) and a gain above the
      sufficient bound ``k_i > q / (r/2 - r1)``, ``q = max_i |omega-bar'_i|``. The proof's
      ``k >= q r2 / (r2 - r1)`` is not sufficient for r2 < 1 (tests/test_dynamic_closed_loop.py).

    The force law (20) converges for every initial condition on a QSC graph.
    """
    from . import dynamic_laws as dl

    messages = []
    law = s.dynamic.law
    A = realization.initial_adjacency
    G = realization.initial_poses
    xi = realization.initial_velocities
    omega, v = xi[:, :3], xi[:, 3:]
    if realization.formation is not None:
        G, omega, v = dl.formation_coordinates(G, omega, v, realization.formation)
    R = G[:, :3, :3]
    qsc = graphs.is_quasi_strongly_connected(A)
    if law.rotation == "absolute":
        if not graphs.is_strongly_connected(A):
            kind = "quasi-strongly connected" if qsc else "not quasi-strongly connected"
            messages.append(
                "proposition:thm:4 (torque law (18)) needs a strongly connected graph, this one "
                f"is {kind}: convergence is not guaranteed by the paper"
            )
        x = so3_log(R, check=False)
        w_bar = dl.omega_bar(R, omega, A)
        radius = float(np.sqrt((x**2).sum(axis=1) + (w_bar**2).sum(axis=1)).max())
        if radius >= math.pi:
            messages.append(
                f"initial max_i |(x_i, omega-bar_i)| = {radius:.4g} >= pi: proposition:thm:4 "
                "(torque law (18)) needs the ball B_{q,6}, q < pi"
            )
    elif law.rotation == "relative":
        if not qsc:
            messages.append(
                "proposition:thm:5 (torque law (19)) needs a quasi-strongly connected graph: "
                "convergence is not guaranteed"
            )
        half = get_representation(law.representation).injectivity_radius / 2
        centred = np.swapaxes(R, -1, -2)[:, None] @ R[None, :]  # [k, i] = R_k^T R_i
        r1 = min(
            float(so3_angle(R, check=False).max()),
            float(so3_angle(centred, check=False).max(axis=1).min()),
        )
        q = float(
            np.linalg.norm(dl.omega_bar_relative(R, omega, A, law.representation), axis=1).max()
        )
        if r1 >= half:
            messages.append(
                f"initial rotations reach r1 = {r1:.4g} rad (after the best common rotation): "
                f"proposition:thm:5 (torque law (19), representation {law.representation!r}) "
                f"needs r1 < r/2 = {half:.4g}"
            )
        elif law.rotation_gain <= q / (half - r1):
            messages.append(
                f"dynamic.law.rotation_gain = {law.rotation_gain:g} is not above the sufficient "
                f"bound q / (r/2 - r1) = {q / (half - r1):.4g} of proposition:thm:5 (torque law "
                f"(19); q = max_i |omega-bar'_i(0)| = {q:.4g}, r1 = {r1:.4g}, r/2 = {half:.4g}): "
                "the invariance of the ball, hence convergence, is not guaranteed"
            )
    if law.translation == "force" and not qsc:
        messages.append(
            "force law (20) reaches translation consensus on quasi-strongly connected graphs; "
            "this graph is not one"
        )
    return messages
