"""Realizing a scenario: every random draw (graph, initial conditions, formation, noise seed,
initial velocities) from ``scenario.seed``, in independent streams.

``np.random.SeedSequence(seed).spawn(len(STREAMS))`` gives one child seed per stream, in the
fixed order of ``STREAMS``, so changing the law (or the noise) leaves the initial conditions and
the graph unchanged: the paper's Fig. 1 compares laws (9) and (10) from the same initial
conditions.
"""

import dataclasses
import typing
import warnings

import numpy as np

from .. import graphs
from ..lie import make_pose, random_rotations, se3_inverse
from ._kinds import FAMILY_GRAPH_KINDS, STREAMS
from ._regions import ScenarioWarning, region_warnings
from ._schema import Scenario
from ._validation import dynamic_parameters


@dataclasses.dataclass
class Realization:
    """Everything random of a scenario, drawn from its seed, and its rigid-body parameters.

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
        return self.initial_poses @ se3_inverse(self.formation, check=False)


def realize(scenario: Scenario, *, warn: bool = True) -> Realization:
    """Draw the graph, initial conditions, formation and noise seed of ``scenario``.

    Each of them has its own stream spawned from ``scenario.seed`` (``STREAMS``), so e.g. the
    initial conditions do not depend on the law, the graph kind or the noise. On the dynamic
    level the realization also carries the checked inertias and masses. With ``warn``, emits a
    :class:`ScenarioWarning` for each reason why the paper's proposition for the chosen law may
    not apply (``region_warnings``).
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
    G0 = drawn @ G_star if ini.frame == "formation_coordinates" and G_star is not None else drawn

    velocities = inertias = masses = None
    if s.level == "dynamic":
        inertias, masses = dynamic_parameters(s.dynamic, n)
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


# -- draws --------------------------------------------------------------------------------------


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


def _draw_vectors(n, rng, kind, scale, explicit, offset):
    if kind == "zero":
        return np.zeros((n, 3))
    if kind == "gaussian":
        return scale * rng.standard_normal((n, 3))
    return explicit[:, offset : offset + 3]


def _symmetrize(A):
    return np.maximum(A, A.T)


def _schedule(s: Scenario, rng: np.random.Generator) -> graphs.SwitchingSchedule:
    """The graph signal of ``s.graph`` (random kinds draw from ``rng``, the graph stream)."""
    g = s.graph
    n = s.num_agents
    if g.kind == "fixed":
        A = np.asarray(g.adjacency, dtype=float)
        return graphs.SwitchingSchedule.fixed(_symmetrize(A) if g.undirected else A)
    if g.kind in FAMILY_GRAPH_KINDS:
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
