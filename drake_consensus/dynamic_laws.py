"""Control on the dynamic level for rigid bodies in space (the paper's Section 7).

Agent i is a rigid body with the dynamics (16) (body-frame twist ``xi_i = [omega_i; v_i]``,
body-frame wrench ``[tau_i; f_i]``, see docs/conventions.md)::

    dR_i/dt = R_i omega_i^,      J_i domega_i/dt = -omega_i^ J_i omega_i + tau_i,
    dT_i/dt = R_i v_i,           dv_i/dt         = f_i / m_i - omega_i^ v_i.

Every law is written as a *commanded body acceleration* ``(domega_i/dt, dv_i/dt)`` followed by
the inverse dynamics of (16)::

    tau_i = J_i domega_i/dt + omega_i^ J_i omega_i,       f_i = m_i (dv_i/dt + omega_i^ v_i).

Consensus accelerations (``d_i = sum_j a_ij`` includes the self-loop ``a_ii``):

* (18), absolute rotations and neighbours' angular velocities, ``x_i = so3_log(R_i)``::

      omega-bar_i  = omega_i - sum_j a_ij (x_j - x_i)
      domega_i/dt  = -x_i + sum_j a_ij (L_{x_j} omega_j - L_{x_i} omega_i - omega-bar_i)

  so that ``d omega-bar_i/dt = -x_i - d_i omega-bar_i`` (``dx_i/dt = L_{x_i} omega_i``, (3)).
* (19), relative rotations ``R_ij = R_i^T R_j``, relative angular velocities
  ``omega_ij = R_ij omega_j - omega_i`` and the own ``omega_i``; ``y_ij = f(R_ij)`` in any local
  representation, ``dy_ij/dt = L_{-y_ij} omega_ij``::

      omega-bar'_i = omega_i - sum_j a_ij y_ij
      domega_i/dt  = -k_i omega-bar'_i + sum_j a_ij L_{-y_ij} omega_ij

  so that ``d omega-bar'_i/dt = -k_i omega-bar'_i``.
* (20), translations, ``T_ij = R_i^T (T_j - T_i)``::

      v-bar_i  = v_i - sum_j a_ij T_ij
      dv_i/dt  = -k_i v-bar_i + sum_j a_ij R_i^T (R_j v_j - R_i v_i)
                 - sum_j a_ij omega_i^ R_i^T (T_j - T_i)

  so that ``d v-bar_i/dt = -k_i v-bar_i`` (``dT_ij/dt = -omega_i^ T_ij + R_ij v_j - v_i``).
  Note ``R_i^T (R_j v_j - R_i v_i) = R_ij v_j - v_i``: (20) needs relative information only.

Inserted into the inverse dynamics these are exactly (18), (19) and (20).

Formation on the dynamic level
------------------------------
With desired poses ``G_i* = [[R_i*, T_i*], [0, 1]]`` (constant) the formation coordinates are
``G~_i = G_i G_i*^-1``, i.e. ``R~_i = R_i R_i*^T`` and ``T~_i = T_i - R~_i T_i*``, and their body
twist is ``xi~_i = G_i* xi_i G_i*^-1``::

    omega~_i = R_i* omega_i,        v~_i = R_i* v_i - omega~_i^ T_i*,

with ``dG~_i/dt = G~_i xi~_i`` (Section "Formation"). Inverting and differentiating (``G_i*`` is
constant)::

    omega_i = R_i*^T omega~_i,                  v_i = R_i*^T (omega~_i^ T_i* + v~_i),
    domega_i/dt = R_i*^T domega~_i/dt,          dv_i/dt = R_i*^T (dv~_i/dt + (domega~_i/dt)^ T_i*).

The formation law evaluates the *consensus* accelerations above on the tilde variables
``(R~, T~, omega~, v~)``, maps them back with the last line and applies the inverse dynamics.
This is exactly the paper's list of substitutions in (18)-(20):

* torque: ``tau_i = J_i R_i*^T (domega~_i/dt) + omega_i^ J_i omega_i`` and
  ``omega_i^ J_i omega_i = (R_i*^T omega~_i^ R_i*) J_i R_i*^T omega~_i`` (since
  ``(R^T a)^ = R^T a^ R``): "J_i(" becomes "J_i R_i*^T(" and ``omega^ J omega`` becomes
  ``(R*^T omega~^ R*) J R*^T omega~``;
* force: ``f_i = m_i R_i*^T (dv~_i/dt + (domega~_i/dt)^ T_i*) + m_i omega_i^ v_i`` and
  ``omega_i^ v_i = R_i*^T omega~_i^ (omega~_i^ T_i* + v~_i)``, so
  ``f_i = m_i R_i*^T (dv~_i/dt + omega~_i^ (omega~_i^ T_i* + v~_i) + (domega~_i/dt)^ T_i*)``:
  "m_i(" becomes "m_i R_i*^T(" and ``omega^ v`` becomes
  ``omega~^ (omega~^ T* + v~) + (domega~/dt)^ T*``.

Conversely, under (16) the tilde variables obey ``dR~/dt = R~ omega~^``, ``dT~/dt = R~ v~``,
``domega~/dt = R* domega/dt`` and ``dv~/dt = R* dv/dt - (domega~/dt)^ T*`` (the paper's (17)),
so with this law they receive exactly the commanded consensus accelerations: the tilde closed
loop *is* the consensus closed loop, and every error identity above holds for the tilde
variables. Consensus in ``G~`` is the formation ``G_i^-1 G_j -> G_i*^-1 G_j*``.

Graphs are fixed on the dynamic level (the paper's Section 7). Laws take an
:class:`~drake_consensus.edges.EdgeList` or a dense adjacency matrix ``A`` (which must carry the
self-loops ``a_ii > 0``, docs/conventions.md). Rows of agents that receive no edge are zero.
Per-agent computations (logarithms, Jacobians, formation maps) touch only the agents that appear
in the edge list, so a controller that passes its own row costs O(deg_i).
"""

# No ``from __future__ import annotations``: pydrake's yaml_load_typed reads the dataclass field
# types of DynamicLawSpec and does not resolve string annotations.
import dataclasses

import numpy as np

from ._checks import as_float_array, check_pose_stack, check_rotation_stack, check_shape
from .edges import EdgeList
from .graphs import check_adjacency
from .laws import (
    check_formation,
    check_law_fields,
    formation_twist_from_twist,
    to_formation_coordinates,
    twist_from_formation_twist,
)
from .lie import cross, matvec, so3_log
from .representations import REPRESENTATIONS, get_representation
from .scalars import as_scalar_array, is_object_array, solve3, vector_norm, zeros_like_scalars

__all__ = [
    "ROTATION_LAWS",
    "TRANSLATION_LAWS",
    "DynamicLawSpec",
    "accelerations_from_formation",
    "check_gains",
    "check_inertia",
    "check_masses",
    "consensus_accelerations",
    "dynamic_wrench",
    "force_law",
    "formation_coordinates",
    "formation_wrench",
    "forward_dynamics",
    "inverse_dynamics",
    "omega_bar",
    "omega_bar_relative",
    "relative_angular_velocity",
    "rotation_acceleration_absolute",
    "rotation_acceleration_from_relative",
    "rotation_acceleration_relative",
    "torque_law_absolute",
    "torque_law_relative",
    "translation_acceleration",
    "translation_acceleration_from_relative",
    "v_bar",
]

ROTATION_LAWS = ("absolute", "relative", "none")
"""``"absolute"``: torque law (18); ``"relative"``: torque law (19); ``"none"``: zero torque."""

TRANSLATION_LAWS = ("force", "none")
"""``"force"``: force law (20); ``"none"``: zero force."""

INERTIA_SYMMETRY_TOLERANCE = 1e-9
"""Largest accepted ``max |J - J^T| / max(1, max |J|)`` for an inertia matrix."""


@dataclasses.dataclass
class DynamicLawSpec:
    """Which torque and force laws to use (also the scenario's dynamic ``law:`` block).

    Attributes:
        rotation: ``"absolute"`` (18), ``"relative"`` (19) or ``"none"`` (zero torque).
        translation: ``"force"`` (20) or ``"none"`` (zero force).
        representation: the local representation of ``y_ij`` in (19), a name in
            ``representations.REPRESENTATIONS``.
        rotation_gain: ``k_i > 0`` of (19) (unused by (18)).
        translation_gain: ``k_i > 0`` of (20).
    """

    rotation: str = "absolute"
    translation: str = "force"
    representation: str = "sin"
    rotation_gain: float = 3.0
    translation_gain: float = 3.0

    def validate(self, path: str = "DynamicLawSpec") -> "DynamicLawSpec":
        """Raise ValueError on an unknown law or representation or a non-positive gain; return
        ``self``.

        Messages start with the field's key path ``f"{path}.{field}"`` (a scenario passes
        ``path="dynamic.law"``).
        """
        check_law_fields(self, path, rotations=ROTATION_LAWS, translations=TRANSLATION_LAWS)
        return self

    def describe(self) -> str:
        """A short label: ``"laws (19)+(20), sin, k = 3"``.

        (18) has no gain; the gains ``k_i`` of (19) and (20) are shown once when every law has
        the same one, else per law (``"laws (18)+(20), k = 3 in (20)"``).
        """
        parts, gains = [], []
        if self.rotation == "absolute":
            parts.append("(18)")
        elif self.rotation == "relative":
            parts.append("(19)")
            gains.append(("(19)", self.rotation_gain))
        if self.translation == "force":
            parts.append("(20)")
            gains.append(("(20)", self.translation_gain))
        if not parts:
            return "no torque or force"
        text = ("laws " if len(parts) > 1 else "law ") + "+".join(parts)
        if self.rotation == "relative":
            text += f", {self.representation}"
        if gains and len(gains) == len(parts) and len({k for _, k in gains}) == 1:
            text += f", k = {gains[0][1]:g}"
        elif gains:
            text += ", " + ", ".join(f"k = {k:g} in {equation}" for equation, k in gains)
        return text


# -- validation -------------------------------------------------------------------------------


def check_inertia(inertia, num_agents: int, name: str = "inertia") -> np.ndarray:
    """Inertia matrices ``J_i`` as ``(n, 3, 3)`` (a single ``(3, 3)`` is shared by all agents).

    Each ``J_i`` must be symmetric and positive definite (kg m^2, body frame, about the body
    origin, which is the centre of mass).
    """
    J = as_float_array(inertia, name)
    shared = J.shape == (3, 3)  # one matrix for all agents: messages name it without an index
    if shared:
        J = np.broadcast_to(J, (num_agents, 3, 3))
    if J.shape != (num_agents, 3, 3):
        raise ValueError(
            f"{name} must have shape (3, 3) or ({num_agents}, 3, 3) (one inertia matrix per "
            f"agent), got shape {J.shape}"
        )
    asymmetry = np.abs(J - np.swapaxes(J, -1, -2)).max(axis=(-1, -2))
    scale = np.maximum(1.0, np.abs(J).max(axis=(-1, -2)))
    bad = np.flatnonzero(asymmetry > INERTIA_SYMMETRY_TOLERANCE * scale)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name if shared else f'{name}[{i}]'} must be a symmetric matrix, got max "
            f"|J - J^T| = {asymmetry[i]:.3g}: "
            f"{J[i].tolist()}"
        )
    eig = np.linalg.eigvalsh(0.5 * (J + np.swapaxes(J, -1, -2)))
    bad = np.flatnonzero(eig[:, 0] <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name if shared else f'{name}[{i}]'} must be positive definite, got eigenvalues "
            f"{eig[i].tolist()}"
        )
    return np.ascontiguousarray(J)


def check_masses(mass, num_agents: int, name: str = "mass") -> np.ndarray:
    """Masses ``m_i > 0`` (kg) as ``(n,)`` (a scalar is shared by all agents)."""
    return _check_positive_per_agent(mass, num_agents, name)


def check_gains(gain, num_agents: int, name: str = "gain") -> np.ndarray:
    """Gains ``k_i > 0`` as ``(n,)`` (a scalar is shared by all agents)."""
    return _check_positive_per_agent(gain, num_agents, name)


def _check_positive_per_agent(value, num_agents, name):
    m = as_float_array(value, name)
    shared = m.ndim == 0  # one value for all agents: messages name it without an index
    if shared:
        m = np.full(num_agents, float(m))
    if m.shape != (num_agents,):
        raise ValueError(
            f"{name} must be a scalar or have shape ({num_agents},) (one per agent), "
            f"got shape {m.shape}"
        )
    bad = np.flatnonzero(m <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name if shared else f'{name}[{i}]'} must be positive, got {float(m[i])!r}"
        )
    return m


def _edges(A, num_agents: int) -> EdgeList:
    """An EdgeList from an EdgeList or a dense adjacency matrix with self-loops."""
    if isinstance(A, EdgeList):
        if A.num_agents != num_agents:
            raise ValueError(
                f"the edge list is for {A.num_agents} agents, but the states are for "
                f"{num_agents} agents"
            )
        return A
    A = check_adjacency(A, num_agents)
    return EdgeList.from_adjacency(A)


def _vectors(value, num_agents, name):
    x = as_float_array(value, name)
    check_shape(x, (num_agents, 3), name)
    return x


def _checked_states(G, omega, v, A):
    """``(G (n, 4, 4), omega (n, 3), v (n, 3), EdgeList)``, validated, n from ``G``."""
    G = check_pose_stack(G, "G")
    n = G.shape[0]
    return G, _vectors(omega, n, "omega"), _vectors(v, n, "v"), _edges(A, n)


def _rotations_of(G_or_R, name):
    """Rotations ``(n, 3, 3)`` from poses ``(n, 4, 4)`` or rotations ``(n, 3, 3)``."""
    M = as_float_array(G_or_R, name)
    if M.ndim != 3 or M.shape[1:] not in ((3, 3), (4, 4)):
        raise ValueError(
            f"{name} must be rotations (n, 3, 3) or poses (n, 4, 4), got shape {M.shape}"
        )
    if M.shape[1:] == (4, 4):
        return check_pose_stack(M, name)[:, :3, :3]
    return check_rotation_stack(M, name)


# -- small helpers ----------------------------------------------------------------------------


def _active(edges: EdgeList) -> np.ndarray:
    """Boolean ``(n,)``: agents that receive at least one edge."""
    return edges.row_starts[1:] > edges.row_starts[:-1]


def _jacobian_of_log(representation, x):
    """``(y, L_y)`` of the representation at rotation vectors ``x (m, 3)`` (theta < pi).

    The Jacobian is evaluated at the true angle ``theta = |x|`` (not recovered from ``y``), so
    it is the derivative of ``y = f(R)`` wherever ``f`` is smooth, also outside the image ball
    on which ``Representation.jacobian(y)`` can invert ``g``.
    """
    return representation.jacobian_at_rotation_vector(x)


def _relative_rotations(R, edges):
    return np.swapaxes(R[edges.receivers], -1, -2) @ R[edges.senders]


def _absolute_logs(R, edges):
    """``x_i = so3_log(R_i)`` for the agents in the edge list (zeros elsewhere)."""
    idx = edges.agents()
    x = zeros_like_scalars((R.shape[0], 3), R)
    if idx.size:
        x[idx] = so3_log(R[idx], check=False)
    return x, idx


# -- error variables --------------------------------------------------------------------------


def omega_bar(R, omega, A) -> np.ndarray:
    """``omega-bar_i = omega_i - sum_j a_ij (x_j - x_i)`` of (18), ``x_i = so3_log(R_i)``.

    ``R``: rotations ``(n, 3, 3)`` or poses ``(n, 4, 4)``; ``omega``: body angular velocities
    ``(n, 3)`` (rad/s); ``A``: adjacency ``(n, n)`` or EdgeList. Returns ``(n, 3)``.
    """
    R = _rotations_of(R, "R")
    n = R.shape[0]
    omega = _vectors(omega, n, "omega")
    edges = _edges(A, n)
    return _omega_bar(R, omega, edges)[0]


def _omega_bar(R, omega, edges):
    x, idx = _absolute_logs(R, edges)
    r, s = edges.receivers, edges.senders
    return omega - edges.weighted_sum(x[s] - x[r]), x, idx


def omega_bar_relative(R, omega, A, representation="sin") -> np.ndarray:
    """``omega-bar'_i = omega_i - sum_j a_ij y_ij`` of (19), ``y_ij = f(R_i^T R_j)``.

    Returns ``(n, 3)``; ``representation`` is a name in ``REPRESENTATIONS``.
    """
    R = _rotations_of(R, "R")
    n = R.shape[0]
    omega = _vectors(omega, n, "omega")
    edges = _edges(A, n)
    rep = get_representation(representation)
    y = rep.from_rotation(_relative_rotations(R, edges), check=False)
    return omega - edges.weighted_sum(y)


def v_bar(G, v, A) -> np.ndarray:
    """``v-bar_i = v_i - sum_j a_ij T_ij`` of (20), ``T_ij = R_i^T (T_j - T_i)``.

    ``G``: poses ``(n, 4, 4)``; ``v``: body linear velocities ``(n, 3)`` (m/s). Returns ``(n, 3)``.
    """
    G = check_pose_stack(G, "G")
    n = G.shape[0]
    v = _vectors(v, n, "v")
    edges = _edges(A, n)
    R, T = G[:, :3, :3], G[:, :3, 3]
    r, s = edges.receivers, edges.senders
    T_rel = matvec(np.swapaxes(R[r], -1, -2), T[s] - T[r])
    return v - edges.weighted_sum(T_rel)


def relative_angular_velocity(R, omega, edges) -> np.ndarray:
    """Per edge ``(i, j)``: ``omega_ij = R_ij omega_j - omega_i`` (frame i), shape ``(m, 3)``.

    ``edges`` is an EdgeList (or a dense adjacency, then in its receiver-sorted edge order).
    """
    R = _rotations_of(R, "R")
    n = R.shape[0]
    omega = _vectors(omega, n, "omega")
    edges = _edges(edges, n)
    return matvec(_relative_rotations(R, edges), omega[edges.senders]) - omega[edges.receivers]


# -- commanded accelerations ------------------------------------------------------------------


def rotation_acceleration_absolute(R, omega, edges: EdgeList) -> np.ndarray:
    """Commanded ``domega_i/dt`` of (18) (rad/s^2), ``(n, 3)``; no validation (fast path).

    ``domega_i/dt = -x_i + sum_j a_ij (L_{x_j} omega_j - L_{x_i} omega_i - omega-bar_i)``.
    Uses the neighbours' absolute rotations and angular velocities.
    """
    w_bar, x, idx = _omega_bar(R, omega, edges)
    Lw = np.zeros_like(omega)
    if idx.size:
        _, L = _jacobian_of_log(REPRESENTATIONS["axis_angle"], x[idx])
        Lw[idx] = matvec(L, omega[idx])
    r, s = edges.receivers, edges.senders
    acc = -x + edges.weighted_sum(Lw[s] - Lw[r] - w_bar[r])
    acc[~_active(edges)] = 0.0
    return acc


def rotation_acceleration_from_relative(
    R_rel, omega_rel, omega, edges: EdgeList, gain, representation="sin"
) -> np.ndarray:
    """Commanded ``domega_i/dt`` of (19) from relative measurements only; no validation.

    Args:
        R_rel: per edge ``(i, j)`` the relative rotation ``R_ij = R_i^T R_j``, ``(m, 3, 3)``.
        omega_rel: per edge ``omega_ij = R_ij omega_j - omega_i``, ``(m, 3)``.
        omega: own body angular velocities ``(n, 3)`` (only receivers' rows are used).
        edges: the edges, in the order of ``R_rel`` and ``omega_rel``.
        gain: ``k_i``, scalar or ``(n,)``.
        representation: the local representation of ``y_ij = f(R_ij)``.

    Returns ``-k_i omega-bar'_i + sum_j a_ij L_{-y_ij} omega_ij`` as ``(n, 3)``.
    """
    rep = get_representation(representation)
    x = so3_log(R_rel, check=False)
    if rep.name == "rodrigues" and np.any(vector_norm(x) >= np.pi - 1e-12):
        rep.from_rotation(R_rel, check=False)  # raises the representation's own error
    y, _ = _jacobian_of_log(rep, x)
    _, L_minus = _jacobian_of_log(rep, -x)  # L_{-y_ij}: f(R_ij^T) = -y_ij
    w_bar = omega - edges.weighted_sum(y)
    k = np.asarray(gain, dtype=float)
    k = k[:, None] if k.ndim else k
    acc = -k * w_bar + edges.weighted_sum(matvec(L_minus, omega_rel))
    acc[~_active(edges)] = 0.0
    return acc


def rotation_acceleration_relative(R, omega, edges: EdgeList, gain, representation="sin"):
    """Commanded ``domega_i/dt`` of (19) from absolute states (forms ``R_ij``, ``omega_ij``)."""
    R_rel = _relative_rotations(R, edges)
    omega_rel = matvec(R_rel, omega[edges.senders]) - omega[edges.receivers]
    return rotation_acceleration_from_relative(R_rel, omega_rel, omega, edges, gain, representation)


def translation_acceleration_from_relative(
    T_rel, v_rel, omega, v, edges: EdgeList, gain
) -> np.ndarray:
    """Commanded ``dv_i/dt`` of (20) from relative measurements only; no validation.

    Args:
        T_rel: per edge ``T_ij = R_i^T (T_j - T_i)``, ``(m, 3)``.
        v_rel: per edge ``R_i^T (R_j v_j - R_i v_i) = R_ij v_j - v_i``, ``(m, 3)``.
        omega, v: own body velocities ``(n, 3)``.
        edges, gain: as in :func:`rotation_acceleration_from_relative`.

    Returns ``-k_i v-bar_i + sum_j a_ij v_ij - omega_i^ sum_j a_ij T_ij`` as ``(n, 3)``.
    """
    sum_T = edges.weighted_sum(T_rel)
    k = np.asarray(gain, dtype=float)
    k = k[:, None] if k.ndim else k
    acc = -k * (v - sum_T) + edges.weighted_sum(v_rel) - cross(omega, sum_T)
    acc[~_active(edges)] = 0.0
    return acc


def translation_acceleration(G, omega, v, edges: EdgeList, gain) -> np.ndarray:
    """Commanded ``dv_i/dt`` of (20) from absolute states (forms ``T_ij``, ``v_ij``)."""
    R, T = G[:, :3, :3], G[:, :3, 3]
    r, s = edges.receivers, edges.senders
    Rt_r = np.swapaxes(R[r], -1, -2)
    T_rel = matvec(Rt_r, T[s] - T[r])
    v_rel = matvec(Rt_r @ R[s], v[s]) - v[r]
    return translation_acceleration_from_relative(T_rel, v_rel, omega, v, edges, gain)


# -- dynamics ---------------------------------------------------------------------------------


def inverse_dynamics(omega, v, omega_dot, v_dot, inertia, mass) -> np.ndarray:
    """The body wrench ``[tau; f]`` ``(n, 6)`` that produces the given body accelerations in (16).

    ``tau = J omega_dot + omega^ J omega``, ``f = m (v_dot + omega^ v)``. No validation:
    ``inertia (n, 3, 3)``, ``mass (n,)``.
    """
    return np.concatenate(
        [_torque(inertia, omega, omega_dot), _force(mass, omega, v, v_dot)], axis=-1
    )


def _torque(inertia, omega, omega_dot):
    return matvec(inertia, omega_dot) + cross(omega, matvec(inertia, omega))


def _force(mass, omega, v, v_dot):
    return np.asarray(mass)[..., None] * (v_dot + cross(omega, v))


def forward_dynamics(omega, v, wrench, inertia, mass):
    """Body accelerations ``(omega_dot, v_dot)`` of (16) under the body wrench ``[tau; f]``.

    ``J omega_dot = -omega^ J omega + tau``, ``v_dot = f/m - omega^ v``. No validation.
    """
    wrench = as_scalar_array(wrench)
    tau, f = wrench[..., :3], wrench[..., 3:]
    rhs = tau - cross(omega, matvec(inertia, omega))
    if is_object_array(rhs):  # AutoDiffXd: np.linalg.solve has no object loop
        omega_dot = solve3(np.broadcast_to(inertia, (*rhs.shape, 3)), rhs)
    else:
        omega_dot = np.linalg.solve(inertia, rhs[..., None])[..., 0]
    v_dot = f / np.asarray(mass)[..., None] - cross(omega, v)
    return omega_dot, v_dot


# -- formation --------------------------------------------------------------------------------


def formation_coordinates(G, omega, v, G_star):
    """``(G~, omega~, v~)``: ``G~_i = G_i G_i*^-1``, ``xi~_i = G_i* xi_i G_i*^-1``.

    ``R~ = R R*^T``, ``T~ = T - R~ T*``, ``omega~ = R* omega``, ``v~ = R* v - omega~^ T*``:
    the kinematic level's maps (``laws.to_formation_coordinates``,
    ``laws.formation_twist_from_twist``) applied to the poses and the body velocities.
    No validation; batched over any leading axes.
    """
    G_star_b = np.broadcast_to(G_star, np.shape(G))  # G may be a time series of the agents
    G_t = to_formation_coordinates(G, G_star_b, check=False)
    xi_t = formation_twist_from_twist(np.concatenate([omega, v], axis=-1), G_star, check=False)
    return G_t, xi_t[..., :3], xi_t[..., 3:]


def accelerations_from_formation(omega_t_dot, v_t_dot, G_star):
    """Body accelerations from formation-coordinate accelerations (``G_i*`` constant).

    ``omega_dot = R*^T omega~_dot``, ``v_dot = R*^T (v~_dot + omega~_dot^ T*)``: the map
    ``xi = G*^-1 xi~ G*`` of the twists (``laws.twist_from_formation_twist``), which is linear
    with constant coefficients, applied to their derivatives.
    """
    xi_dot = twist_from_formation_twist(
        np.concatenate([omega_t_dot, v_t_dot], axis=-1), G_star, check=False
    )
    return xi_dot[..., :3], xi_dot[..., 3:]


# -- validated per-law entry points -----------------------------------------------------------


def torque_law_absolute(R, omega, A, inertia) -> np.ndarray:
    """Torque law (18), body frame (N m), ``(n, 3)``.

    ``tau_i = J_i(-x_i + sum_j a_ij (L_{x_j} omega_j - L_{x_i} omega_i - omega-bar_i))
    + omega_i^ J_i omega_i``. ``R``: ``(n, 3, 3)`` or poses ``(n, 4, 4)``.
    """
    R = _rotations_of(R, "R")
    n = R.shape[0]
    omega = _vectors(omega, n, "omega")
    J = check_inertia(inertia, n)
    edges = _edges(A, n)
    tau = _torque(J, omega, rotation_acceleration_absolute(R, omega, edges))
    tau[~_active(edges)] = 0.0
    return tau


def torque_law_relative(R, omega, A, inertia, gain, representation="sin") -> np.ndarray:
    """Torque law (19), body frame (N m), ``(n, 3)``.

    ``tau_i = J_i(-k_i omega-bar'_i + sum_j a_ij L_{-y_ij} omega_ij) + omega_i^ J_i omega_i``.
    """
    R = _rotations_of(R, "R")
    n = R.shape[0]
    omega = _vectors(omega, n, "omega")
    J = check_inertia(inertia, n)
    k = check_gains(gain, n)
    rep = get_representation(representation)
    edges = _edges(A, n)
    tau = _torque(J, omega, rotation_acceleration_relative(R, omega, edges, k, rep))
    tau[~_active(edges)] = 0.0
    return tau


def force_law(G, omega, v, A, mass, gain) -> np.ndarray:
    """Force law (20), body frame (N), ``(n, 3)``.

    ``f_i = m_i(-k_i v-bar_i + sum_j a_ij R_i^T (R_j v_j - R_i v_i)
    - sum_j a_ij omega_i^ R_i^T (T_j - T_i) + omega_i^ v_i)``.
    """
    G, omega, v, edges = _checked_states(G, omega, v, A)
    n = G.shape[0]
    m = check_masses(mass, n)
    k = check_gains(gain, n)
    f = _force(m, omega, v, translation_acceleration(G, omega, v, edges, k))
    f[~_active(edges)] = 0.0
    return f


# -- combined entry point ---------------------------------------------------------------------


def consensus_accelerations(spec: DynamicLawSpec, G, omega, v, edges: EdgeList) -> np.ndarray:
    """Commanded body accelerations ``[domega/dt; dv/dt]`` ``(n, 6)`` of ``spec``; no validation.

    A law set to ``"none"`` commands nothing: its three columns are zero (and
    :func:`dynamic_wrench` applies no torque or force for it).
    """
    n = G.shape[0]
    out = zeros_like_scalars((n, 6), G, omega, v)
    if spec.rotation == "absolute":
        out[:, :3] = rotation_acceleration_absolute(G[:, :3, :3], omega, edges)
    elif spec.rotation == "relative":
        out[:, :3] = rotation_acceleration_relative(
            G[:, :3, :3], omega, edges, spec.rotation_gain, spec.representation
        )
    if spec.translation == "force":
        out[:, 3:] = translation_acceleration(G, omega, v, edges, spec.translation_gain)
    return out


def dynamic_wrench(
    spec: DynamicLawSpec,
    G,
    omega,
    v,
    edges,
    inertia,
    mass,
    G_star=None,
    *,
    check: bool = True,
) -> np.ndarray:
    """Body wrenches ``[tau; f]`` ``(n, 6)`` (N m, N) of the dynamic law ``spec``.

    Args:
        spec: the laws, gains and representation.
        G: poses ``(n, 4, 4)``.
        omega, v: body angular and linear velocities ``(n, 3)``.
        edges: an EdgeList or a dense adjacency ``(n, n)`` with self-loops.
        inertia: ``(3, 3)`` or ``(n, 3, 3)``, symmetric positive definite.
        mass: scalar or ``(n,)``, positive.
        G_star: desired formation poses ``(n, 4, 4)``; ``None`` for consensus. With it, the
            consensus accelerations are evaluated on the formation coordinates and mapped back
            (module docstring), which is the paper's formation version of (18)-(20).
        check: validate the inputs (set False only for inputs already checked; then ``inertia``
            must be ``(n, 3, 3)``, ``mass`` ``(n,)`` and ``edges`` an EdgeList; ``G``, ``omega``
            and ``v`` may then be object arrays of AutoDiffXd, as the leaf systems' AutoDiffXd
            instantiations pass them).

    Rows of agents that receive no edge are zero. With ``rotation="none"`` the torque is zero;
    in formation mode the force law then uses the torque-free angular acceleration.
    """
    if check:
        spec = dataclasses.replace(spec).validate(path="spec")
        G, omega, v, edges = _checked_states(G, omega, v, edges)
        n = G.shape[0]
        inertia = check_inertia(inertia, n)
        mass = check_masses(mass, n)
        G_star = check_formation(G_star, n, "G_star")
    n = G.shape[0]
    if G_star is None:
        acc = consensus_accelerations(spec, G, omega, v, edges)
        omega_dot, v_dot = acc[:, :3], acc[:, 3:]
    else:
        idx = edges.agents()
        if is_object_array(G) or is_object_array(omega) or is_object_array(v):
            G_t = zeros_like_scalars((n, 4, 4), G)
            G_t[:] = np.eye(4)
            omega_t = zeros_like_scalars((n, 3), G)
            v_t = zeros_like_scalars((n, 3), G)
        else:
            G_t = np.tile(np.eye(4), (n, 1, 1))
            omega_t = np.zeros((n, 3))
            v_t = np.zeros((n, 3))
        G_t[idx], omega_t[idx], v_t[idx] = formation_coordinates(
            G[idx], omega[idx], v[idx], G_star[idx]
        )
        acc_t = consensus_accelerations(spec, G_t, omega_t, v_t, edges)
        if spec.rotation == "none":  # the actual (torque-free) angular acceleration
            free, _ = forward_dynamics(omega, v, zeros_like_scalars((n, 6), omega), inertia, mass)
            acc_t[:, :3] = matvec(G_star[:, :3, :3], free)
        omega_dot, v_dot = accelerations_from_formation(acc_t[:, :3], acc_t[:, 3:], G_star)
    wrench = inverse_dynamics(omega, v, omega_dot, v_dot, inertia, mass)
    if spec.rotation == "none":
        wrench[:, :3] = 0.0
    if spec.translation == "none":
        wrench[:, 3:] = 0.0
    wrench[~_active(edges)] = 0.0
    return wrench


def formation_wrench(spec, G, omega, v, edges, inertia, mass, G_star, *, check=True):
    """:func:`dynamic_wrench` in formation mode (``G_star`` required)."""
    if G_star is None:
        raise ValueError("formation_wrench needs the desired poses G_star (n, 4, 4), got None")
    return dynamic_wrench(spec, G, omega, v, edges, inertia, mass, G_star, check=check)
