"""Ensemble form: R independent kinematic runs of n agents each in ONE leaf system.

A Monte Carlo campaign of the kinematic level with continuous measurement and a fixed graph
per run integrates R copies of the swarm ODE (``systems/swarm.py``) that do not interact. Here
they are one ODE of ``R n`` agents over the block-diagonal graph of the R runs' graphs: run
``k``'s agents are ``k n .. k n + n - 1`` and its edges are its own edges shifted by ``k n``
(one :class:`~edges.EdgeList`, :func:`block_diagonal_edges`; no dense ``(R n)^2`` adjacency).
The derivative is the swarm form's, row for row: ``laws.evaluate_law_packed`` followed by
``kinematic_agent.kinematic_state_derivative``.

Accuracy: Drake's error-controlled integrators accept a step when the weighted infinity norm of
the error estimate, ``max_i |E_ii e_i|`` with per-component weights that depend only on that
component (Drake's ``IntegratorBase``, "weighting state errors"), is at most the accuracy; over
the ensemble this is the largest of the runs' norms, so every accepted step meets every run's
own error test (see docs/early_stop.md, "Ensemble accuracy").

Early stop (optional ``stop_rule``, a :class:`~drake_consensus.stopping.StopRule`): at every
log sample a discrete update evaluates the runs' disagreements; a run that is *decided* (its
class provably fixed until the horizon, docs/early_stop.md) is frozen (its derivative is zero
from then on, and it is left out of the law's evaluation: a cache entry keeps the rows and the
edge list of the runs still integrated) and its decision time is kept in the discrete state.
``all_decided`` tells a ``Simulator`` monitor when to return ``EventStatus.ReachedTermination``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from .. import laws
from .._checks import check_nonnegative, check_poses, check_positive
from ..edges import EdgeList
from ..layout import POSE_SIZE
from ..lie import rotation_to_quaternion, se3_inverse
from ..stopping import StopRule, ensemble_disagreements
from .kinematic_agent import STATE_SIZE, kinematic_state_derivative, poses_from_kinematic_state

__all__ = ["KinematicEnsemble", "block_diagonal_edges"]


def block_diagonal_edges(edge_lists: Sequence[EdgeList]) -> EdgeList:
    """One :class:`EdgeList` of ``R n`` agents: run k's edges shifted by ``k n``.

    All R edge lists must have the same number of agents n. Receivers stay sorted (run k's
    receivers are in ``[k n, (k + 1) n)``), so per-receiver sums are those of each run alone.
    """
    edge_lists = list(edge_lists)
    if not edge_lists or not all(isinstance(e, EdgeList) for e in edge_lists):
        raise ValueError(
            f"edge_lists must be a non-empty sequence of EdgeList, got {edge_lists!r:.200}"
        )
    n = edge_lists[0].num_agents
    sizes = {e.num_agents for e in edge_lists}
    if sizes != {n}:
        raise ValueError(f"every run's edge list must have the same num_agents, got {sizes}")
    receivers, senders, weights, row_starts = [], [], [], [np.zeros(1, dtype=int)]
    offset_edges = 0
    for k, e in enumerate(edge_lists):
        receivers.append(e.receivers + k * n)
        senders.append(e.senders + k * n)
        weights.append(e.weights)
        row_starts.append(e.row_starts[1:] + offset_edges)
        offset_edges += e.num_edges
    return EdgeList(
        len(edge_lists) * n,
        np.concatenate(receivers),
        np.concatenate(senders),
        np.concatenate(weights),
        np.concatenate(row_starts),
    )


class KinematicEnsemble(LeafSystem):
    """R independent closed-loop kinematic swarms (plant and law) in one block.

    .. pydrake_system::

        name: KinematicEnsemble
        output_ports:
        - poses
        - disagreements

    Continuous state ``7 R n``: per agent ``[q_wxyz, T]`` (as ``KinematicSwarm``), run 0's
    agents first. Discrete state: group 0, ``2 R``: ``[active (1 or 0), decision_time (s, NaN
    while undecided)]`` per run; group 1, the log: ``[count, times (M), rotation (M R),
    translation (M R)]`` with ``M`` samples up to the horizon, written by a periodic discrete
    update at every ``t_k`` (which also takes the early-stop decisions). The block is meant to be
    simulated alone (``Simulator(ensemble)``): a ``Diagram`` around it and a ``VectorLogSink``
    would multiply the integrator's cost per state entry (measured 4x to 8x, benchmarks/).
    Outputs ``poses`` (``12 R n``, ``[R_i.ravel(), T_i]``, world frame,
    m) and ``disagreements`` (``2 R``: the max geodesic disagreements [rad] of the R runs, then
    their translation disagreements [m], of the formation coordinates ``G~_i``).

    Args:
        law: a ``laws.LawSpec``.
        initial_poses: ``(R, n, 4, 4)`` poses ``G_i(0)`` of every run.
        edge_lists: R :class:`EdgeList` of n agents (each run's fixed graph).
        formation: optional ``(R, n, 4, 4)`` desired poses ``G_i*``.
        norm_stabilization: ``lambda`` (1/s) >= 0, as in ``KinematicAgent``.
        horizon: the campaign's horizon ``H`` [s] (sizes the log), > 0.
        log_period: period [s] of the log samples ``t_k = k log_period`` (the scenario's
            ``log_period``), > 0.
        stop_rule: optional :class:`StopRule`; without it no run is ever frozen.
        degrees: ``(R,)`` the ``Delta`` of each run's graph (required with ``stop_rule``).
    """

    def __init__(
        self,
        *,
        law,
        initial_poses,
        edge_lists: Sequence[EdgeList],
        formation=None,
        norm_stabilization: float = 1.0,
        horizon: float,
        log_period: float = 0.5,
        stop_rule: StopRule | None = None,
        degrees=None,
    ):
        super().__init__()
        if not isinstance(law, laws.LawSpec):
            raise ValueError(f"law must be a laws.LawSpec, got {type(law).__name__}: {law!r}")
        self._law = dataclasses.replace(law).validate()
        G0 = check_poses(initial_poses, "initial_poses")
        if G0.ndim != 4 or G0.shape[0] < 1 or G0.shape[1] < 1:
            raise ValueError(
                f"initial_poses must be an (R, n, 4, 4) array of R >= 1 runs, got {G0.shape}"
            )
        self.num_runs, self.num_agents = R, n = G0.shape[:2]
        edge_lists = list(edge_lists)
        if len(edge_lists) != R or any(e.num_agents != n for e in edge_lists):
            raise ValueError(
                f"edge_lists must hold one EdgeList of {n} agents per run ({R} runs), got "
                f"{len(edge_lists)} lists"
            )
        self._edge_lists = tuple(edge_lists)
        self._edges = block_diagonal_edges(edge_lists)
        if formation is None:
            self._G_star = self._G_star_inverse = None
        else:
            G_star = check_poses(formation, "formation")
            if G_star.shape != G0.shape:
                raise ValueError(
                    f"formation must have the shape of initial_poses {G0.shape}, got {G_star.shape}"
                )
            self._G_star = G_star.reshape(R * n, 4, 4).copy()
            self._G_star_inverse = se3_inverse(self._G_star)
        self._lambda = check_nonnegative(norm_stabilization, "norm_stabilization")
        self._log_period = check_positive(log_period, "log_period")
        horizon = check_positive(horizon, "horizon")
        if stop_rule is not None and not isinstance(stop_rule, StopRule):
            raise ValueError(f"stop_rule must be a stopping.StopRule or None, got {stop_rule!r}")
        self._stop_rule = stop_rule
        if stop_rule is not None:
            degrees = np.asarray(degrees, dtype=float).reshape(-1)
            if degrees.shape != (R,) or not np.all(np.isfinite(degrees)) or np.any(degrees < 0):
                raise ValueError(
                    f"degrees must be {R} finite non-negative values (one per run) with a "
                    f"stop_rule, got {degrees!r:.200}"
                )
        self._degrees = degrees
        flat = G0.reshape(R * n, 4, 4)
        q = rotation_to_quaternion(flat[:, :3, :3], check=False)
        self.DeclareContinuousState(
            BasicVector(np.concatenate([q, flat[:, :3, 3]], axis=1).ravel())
        )
        self._decisions = self.DeclareDiscreteState(
            np.concatenate([np.ones(R), np.full(R, np.nan)])
        )
        self._num_samples = num_samples = int(np.floor(horizon / self._log_period * (1 + 1e-9))) + 1
        self._log = self.DeclareDiscreteState(np.full(1 + num_samples * (1 + 2 * R), np.nan))
        self._poses = self.DeclareVectorOutputPort(
            name="poses",
            size=POSE_SIZE * R * n,
            calc=self._CalcPoses,
            prerequisites_of_calc={self.xc_ticket()},
        )
        self._disagreements = self.DeclareVectorOutputPort(
            name="disagreements",
            size=2 * R,
            calc=self._CalcDisagreements,
            prerequisites_of_calc={self.xc_ticket()},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._log_period, offset_sec=0.0, update=self._Sample
        )
        if stop_rule is not None:
            self._active = self.DeclareCacheEntry(
                description="agent rows, edge list and formation of the runs still integrated",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make((None, self._edges, self._G_star)),
                    calc=self._CalcActive,
                ),
                prerequisites_of_calc={self.discrete_state_ticket(self._decisions)},
            )

    @property
    def edges(self) -> EdgeList:
        """The block-diagonal :class:`EdgeList` of all ``R n`` agents."""
        return self._edges

    def get_poses_output_port(self):
        """The ``poses`` output port (12 R n)."""
        return self._poses

    def get_disagreements_output_port(self):
        """The ``disagreements`` output port (2 R: rotations [rad], then translations [m])."""
        return self._disagreements

    def GetPoses(self, context) -> np.ndarray:
        """The poses ``(R, n, 4, 4)`` in this system's ``context``."""
        rows = self._poses.Eval(context).reshape(-1, POSE_SIZE)
        G = np.zeros((rows.shape[0], 4, 4))
        G[:, :3, :3] = rows[:, :9].reshape(-1, 3, 3)
        G[:, :3, 3] = rows[:, 9:]
        G[:, 3, 3] = 1.0
        return G.reshape(self.num_runs, self.num_agents, 4, 4)

    def decision_times(self, context) -> np.ndarray:
        """``(R,)`` the time [s] each run was decided (NaN: integrated on)."""
        return context.get_discrete_state(self._decisions).value()[self.num_runs :].copy()

    def all_decided(self, context) -> bool:
        """True when every run is decided (frozen); False without a stop rule."""
        if self._stop_rule is None:
            return False
        return not context.get_discrete_state(self._decisions).value()[: self.num_runs].any()

    def _CalcPoses(self, context, output) -> None:
        x = context.get_continuous_state_vector().CopyToVector()
        output.SetFromVector(poses_from_kinematic_state(x.reshape(-1, STATE_SIZE)).ravel())

    def _CalcDisagreements(self, context, output) -> None:
        rows = self._poses.Eval(context).reshape(-1, POSE_SIZE)
        rotation, translation = ensemble_disagreements(rows, self.num_runs, self._G_star_inverse)
        output.SetFromVector(np.concatenate([rotation, translation]))

    def log(self, context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The logged samples: ``times (m,)`` [s], ``rotation (R, m)`` [rad], ``translation
        (R, m)`` [m] (all runs, frozen ones keep their last value)."""
        R, M = self.num_runs, self._num_samples
        log = context.get_discrete_state(self._log).value()
        m = int(log[0]) if np.isfinite(log[0]) else 0
        times = log[1 : 1 + M][:m].copy()
        rotation = log[1 + M : 1 + M + M * R].reshape(M, R)[:m].T.copy()
        translation = log[1 + M + M * R :].reshape(M, R)[:m].T.copy()
        return times, rotation, translation

    def _Sample(self, context, discrete_state) -> None:
        R, M = self.num_runs, self._num_samples
        t = context.get_time()
        disagreements = self._disagreements.Eval(context)
        log = context.get_discrete_state(self._log).value().copy()
        m = int(log[0]) if np.isfinite(log[0]) else 0
        if m < M:
            log[0] = m + 1
            log[1 + m] = t
            log[1 + M + m * R : 1 + M + (m + 1) * R] = disagreements[:R]
            log[1 + M + M * R + m * R : 1 + M + M * R + (m + 1) * R] = disagreements[R:]
            discrete_state.set_value(int(self._log), log)
        if self._stop_rule is None:
            return
        value = context.get_discrete_state(self._decisions).value().copy()
        active = value[:R] > 0
        if not active.any():
            return
        decided = self._stop_rule.decided(t, disagreements[:R], disagreements[R:], self._degrees)
        newly = active & decided
        if newly.any():
            value[:R][newly] = 0.0
            value[R:][newly] = t
            discrete_state.set_value(int(self._decisions), value)

    def _CalcActive(self, context, value) -> None:
        R, n = self.num_runs, self.num_agents
        active = context.get_discrete_state(self._decisions).value()[:R] > 0
        if active.all():
            value.set_value((None, self._edges, self._G_star))
            return
        runs = np.flatnonzero(active)
        rows = (runs[:, None] * n + np.arange(n)).ravel()
        edges = block_diagonal_edges([self._edge_lists[k] for k in runs]) if runs.size else None
        G_star = None if self._G_star is None else self._G_star[rows]
        value.set_value((rows, edges, G_star))

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        x = context.get_continuous_state_vector().CopyToVector().reshape(-1, STATE_SIZE)
        if self._stop_rule is None:
            rows, edges, G_star = None, self._edges, self._G_star
        else:  # only the runs still integrated (a cache entry, re-derived when one is decided)
            rows, edges, G_star = self._active.Eval(context)
        if rows is None:
            poses = self._poses.Eval(context).reshape(-1, POSE_SIZE)
            xi = laws.evaluate_law_packed(self._law, poses, edges, G_star)
            x_dot = kinematic_state_derivative(x, xi, self._lambda, poses)
        else:  # the frozen runs' rows stay zero; the others are computed as before, row for row
            x_dot = np.zeros_like(x)
            if rows.size:
                x_active = x[rows]
                poses = poses_from_kinematic_state(x_active)
                xi = laws.evaluate_law_packed(self._law, poses, edges, G_star)
                x_dot[rows] = kinematic_state_derivative(x_active, xi, self._lambda, poses)
        derivatives.get_mutable_vector().SetFromVector(x_dot.ravel())
