"""Custom kinematic laws for tests/test_custom_law.py (references "custom_laws_for_tests:...").

Each is a function ``f(G, edges) -> twists`` (drake_consensus.custom_laws): ``G (n, 4, 4)`` the
poses (formation coordinates when a formation is set), ``edges`` an EdgeList, the result the
``(n, 6)`` body twists ``[omega; v]``.
"""

from __future__ import annotations

import numpy as np

from drake_consensus import lie


def geodesic_law(G, edges):
    """``omega_i = sum_j a_ij log(R_i^T R_j)^vee`` and ``v_i = sum_j a_ij R_i^T (T_j - T_i)``.

    Written as a user would, from ``lie`` and the EdgeList only, as a sum over the edges. Its
    maths is that of (12) with the axis-angle representation plus (14), which the tests use as
    an independent oracle.
    """
    R, T = G[:, :3, :3], G[:, :3, 3]
    r, s = edges.receivers, edges.senders
    Rt_i = np.swapaxes(R[r], -1, -2)
    values = np.empty((edges.num_edges, 6))
    values[:, :3] = lie.so3_log(Rt_i @ R[s], check=False)
    values[:, 3:] = lie.matvec(Rt_i, T[s] - T[r])
    return edges.weighted_sum(values)


def saturated_law(G, edges):
    """A law not in the paper: each neighbour's pull is saturated at 1 rad/s and 1 m/s.

    ``omega_i = sum_j a_ij x_ij / max(1, |x_ij|)`` with ``x_ij = log(R_i^T R_j)^vee`` and
    ``v_i = sum_j a_ij T_ij / (1 + |T_ij|)`` with ``T_ij = R_i^T (T_j - T_i)``. In the world
    frame the translations obey ``dT_i/dt = sum_j a_ij (T_j - T_i) / (1 + |T_j - T_i|)``, a
    consensus with positive state-dependent weights.
    """
    R, T = G[:, :3, :3], G[:, :3, 3]
    r, s = edges.receivers, edges.senders
    Rt_i = np.swapaxes(R[r], -1, -2)
    x = lie.so3_log(Rt_i @ R[s], check=False)
    T_ij = lie.matvec(Rt_i, T[s] - T[r])
    values = np.empty((edges.num_edges, 6))
    values[:, :3] = x / np.maximum(1.0, np.linalg.norm(x, axis=1))[:, None]
    values[:, 3:] = T_ij / (1.0 + np.linalg.norm(T_ij, axis=1))[:, None]
    return edges.weighted_sum(values)


def wrong_shape(G, edges):
    """Returns ``(n, 3)``: angular velocities only."""
    return np.zeros((len(G), 3))


def not_an_array(G, edges):
    return "twists"


def nan_for_agent_2(G, edges):
    """The geodesic law with a NaN in agent 2's row."""
    xi = geodesic_law(G, edges)
    xi[2, 4] = np.nan
    return xi


def raises(G, edges):
    raise RuntimeError("the law's own failure")


NOT_CALLABLE = 3.0


def fails_for_far_agents(G, edges):
    """The saturated law, raising when some agent starts farther than 0.9 m from the origin.

    In a campaign from the unit cube this fails for some runs and not for others (it is
    evaluated at t = 0 first), so it exercises a campaign whose law raises in some runs only.
    """
    if np.linalg.norm(G[:, :3, 3], axis=1).max() > 1.45:
        raise RuntimeError("an agent is too far from the origin")
    return saturated_law(G, edges)
