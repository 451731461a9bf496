"""Simulation results: logged poses and the paper's error measures, saved as plain ``.npz``.

A :class:`SimulationResult` holds time series with time first (docs/conventions.md):
``poses (m, n, 4, 4)`` (true ``G_i = X_WBi``), optional ``velocities (m, n, 6)`` (body twists
``[omega; v]``, body frame) and ``measured_poses (m, n, 4, 4)`` (what the controllers saw),
the formation ``G_i*`` (or None), the graph signal (initial adjacency, switching times and the
adjacency after each switch), the sample times of the measurement, the scenario (name and YAML
text) and free-form metadata.

Metrics (all vectorised over time and agent pairs; chunked over time to bound memory):

- :meth:`~SimulationResult.formation_coordinates`: ``G~_i = G_i G_i*^-1`` (the poses without a
  formation);
- :meth:`~SimulationResult.consensus_error`: ``||G~_i - G~_1||_F`` (m, n) (Fig. 1, first panel);
- :meth:`~SimulationResult.pose_error`: ``||G_i - G_1||_F`` (m, n) (Fig. 1, third panel);
- :meth:`~SimulationResult.rotation_error`: ``||R~_i - R~_1||_F`` (m, n) (Fig. 2);
- :meth:`~SimulationResult.max_geodesic_disagreement`: ``max_{i,j} d(R~_i, R~_j)`` (m,), the
  exact geodesic distance ``|so3_log(R~_i^T R~_j)|`` in rad;
- :meth:`~SimulationResult.max_angle`: ``max_i d(I, R~_i)`` (m,), the radius q of the smallest
  ball ``B_q(I)`` holding all rotations;
- :meth:`~SimulationResult.translation_disagreement`: ``max_{i,j} ||T~_i - T~_j||`` (m,) [m];
- :meth:`~SimulationResult.formation_error`: ``max_{i,j} ||G_i^-1 G_j - G_i*^-1 G_j*||_F`` (m,);
- :meth:`~SimulationResult.rotation_vectors`: the axis-angle vectors ``x~_i = so3_log(R~_i)``
  (m, n, 3) [rad];
- :meth:`~SimulationResult.axis_angle_error`: ``|x~_i - x~_1|`` (m, n) [rad] and
  :meth:`~SimulationResult.translation_error`: ``|T~_i - T~_1|`` (m, n) [m], the two columns of
  the paper's Figure "Convergence to consensus" (Section 7);
- :meth:`~SimulationResult.speeds`: ``|omega_i|`` [rad/s] and ``|v_i|`` [m/s] (m, n) each.

Agent "1" of the paper is index 0 here. Logged values are right limits (the values in force
from the log time on), so metrics at a log time read the poses, measurements and twists of that
instant, and :meth:`~SimulationResult.adjacency_at` (right-continuous) pairs with them.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np

from .instants import switch_index
from .lie import so3_angle, so3_log

__all__ = ["SimulationResult"]

_CHUNK_ENTRIES = 4_000_000
"""Largest number of float64 entries of a temporary pairwise array (32 MB)."""


def _inverse(G: np.ndarray) -> np.ndarray:
    """Inverse of homogeneous matrices ``(..., 4, 4)`` as ``[[R^T, -R^T T], [0, 1]]``.

    The maths of ``lie.se3_inverse(G, check=False)``, kept as the metrics' batched path:
    ``lie``'s matmul took 25 % longer on the ``(m, n (n - 1))`` stacks of
    :meth:`SimulationResult.formation_error` (m = 2001 samples, n = 5 agents: 2.25 ms against
    1.78 ms) and rounds differently in the last bit, so with this einsum the published metrics
    (disagreements down to 1e-16) stay exactly as they were.
    """
    R = G[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros_like(G)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, G[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _chunks(m: int, per_step: int):
    step = max(1, _CHUNK_ENTRIES // max(1, per_step))
    for start in range(0, m, step):
        yield slice(start, min(m, start + step))


def _max_over_pairs(values: np.ndarray, i, j, entries: int, distance) -> np.ndarray:
    """``max_k distance(values[t, i[k]], values[t, j[k]])`` for each time t, ``(m,)``.

    ``values`` is a time series ``(m, n, ...)``; ``distance(a, b)`` maps two ``(steps, P, ...)``
    stacks of the pairs to ``(steps, P)``; ``entries`` is the number of floats per pair of one
    temporary, to chunk over time. Zero without pairs (one agent).
    """
    m = values.shape[0]
    if len(i) == 0:
        return np.zeros(m)
    out = np.empty(m)
    for sl in _chunks(m, entries * len(i)):
        chunk = values[sl]
        out[sl] = distance(chunk[:, i], chunk[:, j]).max(axis=1)
    return out


@dataclasses.dataclass(eq=False)
class SimulationResult:
    """Logged trajectories of one simulation and the paper's error measures.

    Attributes:
        times: ``(m,)`` log times [s]. Every logged value at ``times[i]`` is the value in force
            on ``[times[i], times[i] + dt)`` (the right limit: after the switches, samples and
            noise draws of that instant; docs/conventions.md, "Simultaneous events"), also at
            ``t = 0`` and at the horizon.
        poses: ``(m, n, 4, 4)`` true poses ``G_i(t)``.
        velocities: ``(m, n, 6)`` body twists ``[omega; v]`` (commanded on the kinematic level,
            the state on the dynamic level) or None.
        measured_poses: ``(m, n, 4, 4)`` measured poses (sampled, possibly noisy) or None.
        formation: ``(n, 4, 4)`` desired poses ``G_i*`` or None (consensus).
        adjacency: ``(n, n)`` the graph at t = 0.
        switching_times: ``(K,)`` times [s] at which the graph switches.
        adjacencies: ``(K, n, n)`` the graph from ``switching_times[k]`` on.
        sample_times: ``(S,)`` measurement sample times [s] (empty: continuous measurement).
        scenario_name: the scenario's name.
        scenario_yaml: the resolved scenario as YAML text ("" when built by hand).
        metadata: JSON-serialisable extras (law, drake version, wall time, ...).
    """

    times: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray | None = None
    measured_poses: np.ndarray | None = None
    formation: np.ndarray | None = None
    adjacency: np.ndarray | None = None
    switching_times: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    adjacencies: np.ndarray | None = None
    sample_times: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    scenario_name: str = ""
    scenario_yaml: str = ""
    metadata: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float).reshape(-1)
        self.poses = np.asarray(self.poses, dtype=float)
        m = self.times.size
        if self.poses.ndim != 4 or self.poses.shape[0] != m or self.poses.shape[2:] != (4, 4):
            raise ValueError(
                f"poses must have shape (len(times), n, 4, 4) = ({m}, n, 4, 4), "
                f"got {self.poses.shape}"
            )
        n = self.poses.shape[1]
        if n == 0:
            raise ValueError(f"poses must hold at least one agent, got shape {self.poses.shape}")
        if self.velocities is not None:
            self.velocities = np.asarray(self.velocities, dtype=float)
            if self.velocities.shape != (m, n, 6):
                raise ValueError(
                    f"velocities must have shape ({m}, {n}, 6), got {self.velocities.shape}"
                )
        if self.measured_poses is not None:
            self.measured_poses = np.asarray(self.measured_poses, dtype=float)
            if self.measured_poses.shape != self.poses.shape:
                raise ValueError(
                    f"measured_poses must have shape {self.poses.shape}, "
                    f"got {self.measured_poses.shape}"
                )
        if self.formation is not None:
            self.formation = np.asarray(self.formation, dtype=float)
            if self.formation.shape != (n, 4, 4):
                raise ValueError(
                    f"formation must have shape ({n}, 4, 4), got {self.formation.shape}"
                )
        if self.adjacency is None:
            self.adjacency = np.ones((n, n))
        self.adjacency = np.asarray(self.adjacency, dtype=float)
        self.switching_times = np.asarray(self.switching_times, dtype=float).reshape(-1)
        if self.adjacencies is None:
            self.adjacencies = np.zeros((self.switching_times.size, n, n))
        self.adjacencies = np.asarray(self.adjacencies, dtype=float).reshape(-1, n, n)
        if self.adjacencies.shape[0] != self.switching_times.size:
            raise ValueError(
                f"adjacencies must have one (n, n) matrix per switching time "
                f"({self.switching_times.size}), got shape {self.adjacencies.shape}"
            )
        self.sample_times = np.asarray(self.sample_times, dtype=float).reshape(-1)
        self.metadata = dict(self.metadata)

    # -- shapes ----------------------------------------------------------------------------------

    @property
    def num_agents(self) -> int:
        return int(self.poses.shape[1])

    @property
    def num_samples(self) -> int:
        return int(self.times.size)

    def adjacency_at(self, t) -> np.ndarray:
        """The graph in force at ``t`` [s]: ``(n, n)`` or ``(*t.shape, n, n)``.

        Right-continuous, with a switching time within the instant tolerance of ``t``
        (:func:`drake_consensus.instants.switch_index`) counted as reached, so
        ``adjacency_at(times[i])`` is the graph the logged twists ``velocities[i]`` were
        computed with (logs are right limits, docs/conventions.md, "Simultaneous events").
        """
        index = np.asarray(switch_index(self.switching_times, t))
        table = np.concatenate([self.adjacency[None], self.adjacencies])
        return table[index]

    # -- metrics ---------------------------------------------------------------------------------

    def formation_coordinates(self) -> np.ndarray:
        """``G~_i(t) = G_i(t) G_i*^-1`` ``(m, n, 4, 4)`` (a copy of the poses without formation)."""
        if self.formation is None:
            return self.poses.copy()
        return self.poses @ _inverse(self.formation)

    def consensus_error(self) -> np.ndarray:
        """``||G~_i - G~_1||_F`` ``(m, n)``: the first panel of the paper's Fig. 1."""
        Gt = self.formation_coordinates()
        return np.linalg.norm(Gt - Gt[:, :1], axis=(-2, -1))

    def pose_error(self) -> np.ndarray:
        """``||G_i - G_1||_F`` ``(m, n)``: the third panel of Fig. 1 (non-zero in formation)."""
        return np.linalg.norm(self.poses - self.poses[:, :1], axis=(-2, -1))

    def rotation_error(self) -> np.ndarray:
        """``||R~_i - R~_1||_F`` ``(m, n)``: the Frobenius errors of Fig. 2."""
        R = self.formation_coordinates()[..., :3, :3]
        return np.linalg.norm(R - R[:, :1], axis=(-2, -1))

    def max_angle(self) -> np.ndarray:
        """``max_i d(I, R~_i)`` ``(m,)`` [rad]: the smallest q with all ``R~_i`` in ``B_q(I)``."""
        R = self.formation_coordinates()[..., :3, :3]
        return so3_angle(R, check=False).max(axis=1)

    def max_geodesic_disagreement(self) -> np.ndarray:
        """``max_{i,j} d(R~_i, R~_j)`` ``(m,)`` [rad], exact over all pairs ``i < j``."""
        R = self.formation_coordinates()[..., :3, :3]
        i, j = np.triu_indices(self.num_agents, k=1)
        return _max_over_pairs(
            R, i, j, 9, lambda Ri, Rj: so3_angle(np.swapaxes(Ri, -1, -2) @ Rj, check=False)
        )

    def translation_disagreement(self) -> np.ndarray:
        """``max_{i,j} ||T~_i - T~_j||`` ``(m,)`` [m] (formation coordinates)."""
        T = self.formation_coordinates()[..., :3, 3]
        i, j = np.triu_indices(self.num_agents, k=1)
        return _max_over_pairs(T, i, j, 3, lambda Ti, Tj: np.linalg.norm(Ti - Tj, axis=-1))

    def formation_error(self) -> np.ndarray:
        """``max_{i,j} ||G_i^-1 G_j - G_i*^-1 G_j*||_F`` ``(m,)`` (consensus: ``G* = I``)."""
        n = self.num_agents
        G_star = np.broadcast_to(np.eye(4), (n, 4, 4)) if self.formation is None else self.formation
        i, j = np.nonzero(~np.eye(n, dtype=bool))
        desired = _inverse(G_star)[i] @ G_star[j]  # (P, 4, 4)
        return _max_over_pairs(
            self.poses,
            i,
            j,
            16,
            lambda Gi, Gj: np.linalg.norm(_inverse(Gi) @ Gj - desired, axis=(-2, -1)),
        )

    def rotation_vectors(self) -> np.ndarray:
        """Axis-angle vectors ``x~_i(t) = so3_log(R~_i(t))`` ``(m, n, 3)`` [rad], ``|x~_i| <= pi``.

        The paper's ``x_i`` of Section 7 (formation coordinates ``R~_i = R_i R_i*^T``; the
        rotations themselves without a formation). At angle pi the sign of the axis is arbitrary.
        """
        R = self.formation_coordinates()[..., :3, :3]
        return so3_log(R, check=False)

    def axis_angle_error(self) -> np.ndarray:
        """``|x~_i(t) - x~_1(t)|`` ``(m, n)`` [rad]: left column of the Section 7 figure.

        The Euclidean distance of the axis-angle vectors (not the geodesic distance
        ``d(R~_i, R~_1)``, see :meth:`max_geodesic_disagreement`); column 0 (agent 1) is zero.
        """
        x = self.rotation_vectors()
        return np.linalg.norm(x - x[:, :1], axis=-1)

    def translation_error(self) -> np.ndarray:
        """``|T~_i(t) - T~_1(t)|`` ``(m, n)`` [m]: right column of the Section 7 figure."""
        T = self.formation_coordinates()[..., :3, 3]
        return np.linalg.norm(T - T[:, :1], axis=-1)

    def speeds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(|omega_i(t)|, |v_i(t)|)``, each ``(m, n)``, of the body twists (rad/s, m/s).

        Raises ``ValueError`` when the result has no velocities.
        """
        if self.velocities is None:
            raise ValueError(
                "velocities: this result has none (simulate a scenario, or pass velocities "
                "of shape (m, n, 6))"
            )
        xi = self.velocities
        return np.linalg.norm(xi[..., :3], axis=-1), np.linalg.norm(xi[..., 3:], axis=-1)

    def final_summary(self) -> dict:
        """The last sample's disagreements (rad, m) and formation error, as plain floats."""
        return {
            "time": float(self.times[-1]),
            "max_geodesic_disagreement": float(self.max_geodesic_disagreement()[-1]),
            "translation_disagreement": float(self.translation_disagreement()[-1]),
            "formation_error": float(self.formation_error()[-1]),
            "max_consensus_error": float(self.consensus_error()[-1].max()),
        }

    # -- persistence -----------------------------------------------------------------------------

    def save(self, path) -> pathlib.Path:
        """Write an ``.npz`` readable with plain ``np.load(path, allow_pickle=False)``.

        Keys: ``times, poses, adjacency, switching_times, adjacencies, sample_times`` always;
        ``velocities, measured_poses, formation`` when present; ``scenario_name``,
        ``scenario_yaml`` and ``metadata_json`` as 0-d unicode string arrays.
        """
        path = pathlib.Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        arrays = {
            "times": self.times,
            "poses": self.poses,
            "adjacency": self.adjacency,
            "switching_times": self.switching_times,
            "adjacencies": self.adjacencies,
            "sample_times": self.sample_times,
            "scenario_name": np.array(self.scenario_name, dtype=np.str_),
            "scenario_yaml": np.array(self.scenario_yaml, dtype=np.str_),
            "metadata_json": np.array(json.dumps(self.metadata, sort_keys=True), dtype=np.str_),
        }
        for key in ("velocities", "measured_poses", "formation"):
            value = getattr(self, key)
            if value is not None:
                arrays[key] = value
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **arrays)
        return path

    @classmethod
    def load(cls, path) -> SimulationResult:
        """Read a file written by :meth:`save`."""
        path = pathlib.Path(path)
        if not path.is_file():
            raise ValueError(f"{path}: result file not found")
        with np.load(path, allow_pickle=False) as data:
            missing = {"times", "poses"} - set(data.files)
            if missing:
                raise ValueError(f"{path}: not a SimulationResult file (missing {sorted(missing)})")

            def get(key):
                return data[key] if key in data.files else None

            def text(key):
                return str(data[key]) if key in data.files else ""

            return cls(
                times=data["times"],
                poses=data["poses"],
                velocities=get("velocities"),
                measured_poses=get("measured_poses"),
                formation=get("formation"),
                adjacency=get("adjacency"),
                switching_times=get("switching_times")
                if "switching_times" in data.files
                else np.zeros(0),
                adjacencies=get("adjacencies"),
                sample_times=get("sample_times") if "sample_times" in data.files else np.zeros(0),
                scenario_name=text("scenario_name"),
                scenario_yaml=text("scenario_yaml"),
                metadata=json.loads(text("metadata_json") or "{}"),
            )
