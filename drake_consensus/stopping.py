"""When a run's success class provably cannot change before the horizon (numpy, Drake-free).

A Monte Carlo run succeeds when, at the horizon ``H``, the max geodesic disagreement ``r`` of
the rotations of the ``G~_i`` is below ``tol_r`` and the translation disagreement ``d`` below
``tol_d`` (``montecarlo.SuccessCriterion``). A run may stop early at a log sample ``t_s`` only if
these two inequalities then hold at every later sample up to ``H``; the argument, law by law,
is in docs/early_stop.md. In short, for law (10) (``kind: first_relative``) on any graph:

* rotations: the angular part of (10) is law (12) with ``y = (R - R^T)^vee`` (injectivity
  radius ``r = pi / 2``), whose Rodrigues parameters about any rotation ``Q`` with all ``R~_i``
  in ``B_q(Q)``, ``q < r / 2 = pi / 4``, move inward into the convex hull of the neighbours'
  (the paper's Theorem 16); the hull, hence the max pairwise geodesic distance, is
  non-increasing: ``r(t) <= r(t_s)`` for ``t >= t_s`` once ``r(t_s) < pi / 4``;
* translations: ``dT_i/dt = k_v sum_j a_ij (I + R_i R_j^T)(T_j - T_i)`` gives
  ``D+ d <= 2 k_v Delta r d`` (``Delta`` the largest weighted in-degree without the self-loop),
  so ``d(H) <= d(t_s) exp(2 k_v Delta r(t_s) (H - t_s))``.

A run of law (10) is *decided* at ``t_s`` when ``r(t_s) < min(tol_r, pi / 4)`` and that bound on
``d(H)`` is below ``tol_d``. No other law stops early (no such bound is known for them).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._checks import check_nonnegative, check_positive
from .lie import so3_angle
from .representations import REPRESENTATIONS

__all__ = [
    "STOPPING_LAWS",
    "StopRule",
    "ensemble_disagreements",
    "max_off_diagonal_degree",
]

STOPPING_LAWS = ("first_relative",)
"""Law kinds (``LawSpec.kind``) with a proof that a decided run keeps its class."""

_HULL_RADIUS = REPRESENTATIONS["sin"].injectivity_radius / 2
"""The rotations' convex-hull argument (Theorem 16) needs them in a ball of radius
q < r / 2 = pi / 4, with r = pi / 2 the injectivity radius of ``(R - R^T)^vee``."""


def max_off_diagonal_degree(A) -> float:
    """``Delta = max_i sum_{j != i} a_ij`` of an adjacency matrix ``A (n, n)`` (rows: receivers)."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be a square (n, n) adjacency matrix, got shape {A.shape}")
    return float((A.sum(axis=1) - np.diag(A)).max())


@dataclasses.dataclass(frozen=True)
class StopRule:
    """The early-stop test of law (10) (see the module docstring and docs/early_stop.md).

    Attributes:
        rotation_tolerance: ``tol_r`` [rad] of the success criterion, > 0.
        translation_tolerance: ``tol_d`` [m], > 0.
        horizon: ``H`` [s], > 0.
        translation_gain: ``k_v`` of the law (``LawSpec.translation_gain``), > 0.
    """

    rotation_tolerance: float
    translation_tolerance: float
    horizon: float
    translation_gain: float = 1.0

    def __post_init__(self):
        for name in ("rotation_tolerance", "translation_tolerance", "horizon", "translation_gain"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))

    def decided(self, time: float, rotation, translation, degrees) -> np.ndarray:
        """Which runs are decided (success at ``H`` guaranteed) at log sample ``time`` [s].

        Args:
            time: the sample time ``t_s`` [s], >= 0.
            rotation: ``(R,)`` max geodesic disagreements ``r(t_s)`` [rad] of R runs.
            translation: ``(R,)`` translation disagreements ``d(t_s)`` [m].
            degrees: ``(R,)`` ``Delta`` of each run's graph (:func:`max_off_diagonal_degree`).

        Returns:
            ``(R,)`` bool. A NaN disagreement is never decided.
        """
        time = check_nonnegative(time, "time")
        r = np.asarray(rotation, dtype=float)
        d = np.asarray(translation, dtype=float)
        delta = np.asarray(degrees, dtype=float)
        remaining = max(self.horizon - time, 0.0)
        with np.errstate(over="ignore", invalid="ignore"):
            bound = d * np.exp(2.0 * self.translation_gain * delta * r * remaining)
        rotation_ok = r < min(self.rotation_tolerance, _HULL_RADIUS)
        return rotation_ok & (bound < self.translation_tolerance)


def ensemble_disagreements(rows: np.ndarray, num_runs: int, formation_inverse=None):
    """Max geodesic and translation disagreements of R runs of n agents each.

    Args:
        rows: ``(R n, 12)`` pose rows ``[R_i.ravel(), T_i]`` (layout.py), run 0's agents first.
        num_runs: R >= 1.
        formation_inverse: optional ``(R n, 4, 4)`` ``G_i*^-1``; the disagreements are then those
            of the formation coordinates ``G~_i = G_i G_i*^-1`` (docs/conventions.md).

    Returns:
        ``(rotation (R,), translation (R,))``: ``max_ij d(R~_i, R~_j)`` [rad] and
        ``max_ij |T~_i - T~_j|`` [m] over the agent pairs of each run, as
        ``results.SimulationResult.max_geodesic_disagreement`` and ``translation_disagreement``.
    """
    rows = np.asarray(rows, dtype=float)
    R_all = rows[:, :9].reshape(-1, 3, 3)
    T_all = rows[:, 9:]
    if formation_inverse is not None:
        Si = np.asarray(formation_inverse, dtype=float)
        T_all = np.einsum("kab,kb->ka", R_all, Si[:, :3, 3]) + T_all
        R_all = R_all @ Si[:, :3, :3]
    n = R_all.shape[0] // num_runs
    R_runs = R_all.reshape(num_runs, n, 3, 3)
    T_runs = T_all.reshape(num_runs, n, 3)
    if n < 2:
        return np.zeros(num_runs), np.zeros(num_runs)
    i, j = np.triu_indices(n, k=1)
    relative = np.swapaxes(R_runs[:, i], -1, -2) @ R_runs[:, j]
    rotation = so3_angle(relative, check=False).max(axis=1)
    translation = np.linalg.norm(T_runs[:, i] - T_runs[:, j], axis=-1).max(axis=1)
    return rotation, translation
