"""Closed-loop behaviour of the dynamic level (the paper's Section 7) along simulated runs.

Every run is the Drake diagram that ``build.build_diagram`` makes of a dynamic scenario with
explicit data (RigidBodyAgents, per-agent TorqueForceControllers, fixed graph), run by
``simulation.simulate``; the checks use the logged poses and body velocities only:

* error identities: with (18) ``d omega-bar_i/dt = -x_i - d_i omega-bar_i`` (5-point finite
  differences of the logged omega-bar); with (19) and (20) the closed forms
  ``omega-bar'(t) = omega-bar'(0) e^{-kt}`` and ``v-bar(t) = v-bar(0) e^{-kt}``; the same
  identities for the tilde variables along formation runs;
* Proposition 24 (strongly connected graph, law (18)): the paper writes
  ``max_i x_i^T x_i + omega-bar_i^T omega-bar_i <= q < pi`` and calls it the ball
  ``B-bar_{q,6}``. We test the ball reading ``max_i |(x_i, omega-bar_i)| <= q`` (radius q, the
  larger set when q > 1) and the stronger statement the Lyapunov argument gives:
  ``max_i V_i = max_i |(x_i, omega-bar_i)|^2 / 2`` is non-increasing, so every ball (either
  reading) is invariant; then x -> 0 (the remark after the proof) and omega -> 0;
* Proposition 26 (quasi-strongly connected graph, law (19)): balls ``B_r`` read as norm
  balls ``|x_i| <= r``. The proof's gain bound ``k >= q r2 / (r2 - r1)`` is NOT sufficient for
  this reading (nor for the squared one): identical agents give exactly
  ``|x(t)| = r1 + q (1 - e^{-kt}) / k``, which leaves ``B_{r2}`` when ``r2 < 1``. The correct
  sufficient (and, by that example, necessary) bound is ``k >= q / (r2 - r1)``; we test that
  bound (it is above the paper's for r2 < 1) and the counterexample;
* translations reach consensus with (20); formations are reached.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from drake_consensus import dynamic_laws as dl
from drake_consensus.graphs import (
    centres,
    cycle_graph,
    is_quasi_strongly_connected,
    is_strongly_connected,
    random_quasi_strongly_connected,
)
from drake_consensus.lie import (
    make_pose,
    random_rotations,
    random_unit_vectors,
    se3_inverse,
    so3_angle,
    so3_exp,
    so3_log,
)
from drake_consensus.scenario import (
    Dynamic,
    Formation,
    Graph,
    Initial,
    Integrator,
    Scenario,
    ScenarioWarning,
)
from drake_consensus.simulation import simulate

J_AGENTS = np.array(
    [np.diag([1.0, 2.0, 3.0]), np.diag([2.0, 2.5, 1.5]), np.eye(3), np.diag([1.0, 1.2, 2.0])]
)
M_AGENTS = np.array([1.5, 0.8, 1.0, 2.0])
N = 4


def _simulate(A, law, G0, xi0, T, *, period=0.1, accuracy=1e-8, formation=None):
    """``(t, G, xi)`` logged every ``period`` of the closed loop (18)-(20) on the fixed A."""
    scenario = Scenario(
        num_agents=N,
        level="dynamic",
        horizon=T,
        log_period=period,
        initial=Initial(
            rotations="explicit",
            translations="explicit",
            poses=list(G0),
            angular_velocities="explicit",
            linear_velocities="explicit",
            velocities=list(xi0),
        ),
        formation=Formation()
        if formation is None
        else Formation("explicit", poses=list(formation)),
        graph=Graph(kind="fixed", adjacency=A),
        integrator=Integrator(scheme="runge_kutta5", accuracy=accuracy, max_step=0.1),
        dynamic=Dynamic(law=law, inertias=list(J_AGENTS), masses=list(M_AGENTS)),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)  # runs may leave Props. 24/26 regions
        result = simulate(scenario)
    return result.times, result.poses, result.velocities


def _strongly_connected():
    A = cycle_graph(N)
    A[0, 2] = 2.0
    A[3, 1] = 1.0
    assert is_strongly_connected(A)
    return A


def _random_state(rng, max_angle=1.0, speed=0.5):
    G = make_pose(random_rotations(N, rng, max_angle=max_angle), rng.uniform(-1, 1, (N, 3)))
    return G, speed * rng.standard_normal((N, 6))


def _five_point_derivative(y, h):
    """Central 5-point derivative of samples ``y (k, ...)`` at the interior samples 2..k-3."""
    return (-y[4:] + 8 * y[3:-1] - 8 * y[1:-3] + y[:-4]) / (12 * h)


def _per_sample(fun, *arrays):
    return np.array([fun(*(a[k] for a in arrays)) for k in range(len(arrays[0]))])


# -- error identities along trajectories ------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize(
    "formation",
    [False, pytest.param(True, marks=pytest.mark.slow)],
    ids=["consensus", "formation"],
)
def test_law_18_error_identity_along_the_trajectory(formation):
    """d omega-bar_i/dt = -x_i - sum_j a_ij omega-bar_i (tilde variables for a formation)."""
    rng = np.random.default_rng(1)
    A = _strongly_connected()
    G0, xi0 = _random_state(rng)
    G_star = None
    if formation:
        G_star = make_pose(random_rotations(N, rng, max_angle=0.5), rng.uniform(-1, 1, (N, 3)))
        G0[:, :3, :3] = G0[:, :3, :3] @ G_star[:, :3, :3]  # R~(0) = the random rotation
    h = 0.02
    _, G, xi = _simulate(
        A,
        dl.DynamicLawSpec(rotation="absolute"),
        G0,
        xi0,
        2.0,
        period=h,
        accuracy=1e-10,
        formation=G_star,
    )
    omega, v = xi[..., :3], xi[..., 3:]
    if formation:
        G, omega, v = dl.formation_coordinates(G, omega, v, G_star)
    w_bar = _per_sample(lambda G, w: dl.omega_bar(G, w, A), G, omega)
    x = so3_log(G[..., :3, :3])
    rhs = -x - A.sum(axis=1)[None, :, None] * w_bar
    lhs = _five_point_derivative(w_bar, h)
    np.testing.assert_allclose(lhs, rhs[2:-2], atol=2e-5)  # 5-point FD error ~ h^4 |y^(5)|
    assert np.abs(rhs).max() > 0.1  # a non-trivial identity


@pytest.mark.slow
@pytest.mark.parametrize(
    ("representation", "formation"),
    [("sin", False), ("sin", True), ("rodrigues", True), ("quaternion_vector", False)],
)
def test_laws_19_and_20_error_variables_decay_exactly_exponentially(representation, formation):
    """omega-bar'(t) = omega-bar'(0) e^{-k t} and v-bar(t) = v-bar(0) e^{-k t}."""
    rng = np.random.default_rng(2)
    A = random_quasi_strongly_connected(N, rng)
    G0, xi0 = _random_state(rng, max_angle=0.6)
    G_star = make_pose(random_rotations(N, rng), rng.uniform(-2, 2, (N, 3))) if formation else None
    if formation:
        G0[:, :3, :3] = G0[:, :3, :3] @ G_star[:, :3, :3]
    law = dl.DynamicLawSpec(
        rotation="relative",
        representation=representation,
        rotation_gain=1.5,
        translation_gain=0.8,
    )
    t, G, xi = _simulate(A, law, G0, xi0, 2.0, period=0.25, accuracy=1e-9, formation=G_star)
    omega, v = xi[..., :3], xi[..., 3:]
    if formation:
        G, omega, v = dl.formation_coordinates(G, omega, v, G_star)
    w_bar = _per_sample(lambda G, w: dl.omega_bar_relative(G, w, A, representation), G, omega)
    v_bar = _per_sample(lambda G, v: dl.v_bar(G, v, A), G, v)
    decay = np.exp(-t)[:, None, None]
    np.testing.assert_allclose(w_bar, w_bar[0] * decay**1.5, atol=1e-7)
    np.testing.assert_allclose(v_bar, v_bar[0] * decay**0.8, atol=1e-7)
    assert np.abs(w_bar[0]).max() > 0.1 and np.abs(v_bar[0]).max() > 0.1


# -- Proposition 24 ------------------------------------------------------------------------


@pytest.mark.slow
def test_proposition_4_ball_invariance_and_convergence_to_the_identity():
    rng = np.random.default_rng(0)
    A = _strongly_connected()
    q = 2.5  # < pi, ball reading |(x_i, omega-bar_i)| <= q
    x0 = random_unit_vectors(N, rng) * rng.uniform(0.5, 1.5, (N, 1))
    w_bar0 = random_unit_vectors(N, rng) * rng.uniform(0.2, 1.0, (N, 1))
    scale = q / np.linalg.norm(np.concatenate([x0, w_bar0], axis=1), axis=1).max()
    x0, w_bar0 = scale * x0, scale * w_bar0
    omega0 = w_bar0 + A @ x0 - A.sum(axis=1)[:, None] * x0  # omega-bar(0) = w_bar0
    G0 = make_pose(so3_exp(x0), rng.uniform(-1, 1, (N, 3)))
    xi0 = np.concatenate([omega0, 0.3 * rng.standard_normal((N, 3))], axis=1)
    _, G, xi = _simulate(A, dl.DynamicLawSpec(rotation="absolute"), G0, xi0, 15.0, accuracy=1e-8)
    x = so3_log(G[..., :3, :3])
    w_bar = _per_sample(lambda G, w: dl.omega_bar(G, w, A), G, xi[..., :3])
    np.testing.assert_allclose(x[0], x0, atol=1e-12)
    np.testing.assert_allclose(w_bar[0], w_bar0, atol=1e-12)
    radius = np.linalg.norm(np.concatenate([x, w_bar], axis=-1), axis=-1).max(axis=1)
    assert radius[0] == pytest.approx(q)
    assert radius.max() <= q + 1e-9
    assert np.diff(radius).max() <= 1e-9, "max_i V_i must be non-increasing"
    assert radius[-1] < 1e-2 * q  # strictly contracting towards 0
    assert np.abs(x[-1]).max() < 1e-2, "consensus at x = 0 (the remark after Proposition 24)"
    assert np.abs(xi[-1, :, :3]).max() < 1e-2, "omega -> 0"


# -- Proposition 26 ------------------------------------------------------------------------

R1, R2, Q = 0.4, 0.7, 1.0  # r1 < r2 < r/2 = pi/4 for the "sin" representation
PAPER_GAIN = Q * R2 / (R2 - R1)  # 2.33: the proof's bound
SUFFICIENT_GAIN = Q / (R2 - R1)  # 3.33: |x_i(t)| <= r1 + q (1 - e^{-kt}) / k <= r2


@pytest.mark.slow
def test_proposition_5_ball_invariance_and_consensus():
    rng = np.random.default_rng(5)
    A = random_quasi_strongly_connected(N, rng)
    c = int(centres(A)[0])
    A[c] = 0.0
    A[c, c] = 1.0  # the centre listens to nobody: quasi-strongly but not strongly connected
    assert is_quasi_strongly_connected(A) and not is_strongly_connected(A)
    x0 = random_unit_vectors(N, rng) * rng.uniform(0.5, 1.0, (N, 1)) * R1
    x0[0] *= R1 / np.linalg.norm(x0[0])  # one agent on the boundary of B_r1
    R0 = so3_exp(x0)
    w_bar0 = random_unit_vectors(N, rng) * Q
    y = dl.omega_bar_relative(R0, np.zeros((N, 3)), A)  # = -sum_j a_ij y_ij
    omega0 = w_bar0 - y
    G0 = make_pose(R0, rng.uniform(-1, 1, (N, 3)))
    xi0 = np.concatenate([omega0, 0.3 * rng.standard_normal((N, 3))], axis=1)
    k = max(SUFFICIENT_GAIN, PAPER_GAIN)
    law = dl.DynamicLawSpec(rotation="relative", representation="sin", rotation_gain=k)
    _, G, xi = _simulate(A, law, G0, xi0, 12.0, period=0.05, accuracy=1e-8)
    x = so3_log(G[..., :3, :3])
    w_bar = _per_sample(lambda G, w: dl.omega_bar_relative(G, w, A), G, xi[..., :3])
    assert np.linalg.norm(x, axis=-1).max() <= R2
    assert np.linalg.norm(w_bar, axis=-1).max() <= Q + 1e-9
    R = G[..., :3, :3]
    disagreement = so3_angle(np.swapaxes(R[:, :, None], -1, -2) @ R[:, None], check=False).max(
        axis=(1, 2)
    )
    assert disagreement[-1] < 1e-2 * disagreement[0], disagreement[[0, -1]]
    assert np.abs(xi[-1, :, :3]).max() < 1e-2
    T = G[..., :3, 3]
    spread = np.abs(T - T[:, :1]).max(axis=(1, 2))
    assert spread[-1] < 0.05 * spread[0], "translations reach consensus with (20)"


@pytest.mark.slow
def test_proposition_5_gain_bound_of_the_proof_is_not_sufficient():
    """Identical agents: |x(t)| = r1 + q (1 - e^{-kt}) / k exactly; with the proof's k it
    leaves B_{r2}, with k = q / (r2 - r1) it stays inside."""
    u = np.array([0.0, 0.6, 0.8])
    G0 = np.tile(make_pose(so3_exp(R1 * u), np.zeros(3)), (N, 1, 1))
    xi0 = np.tile(np.concatenate([Q * u, np.zeros(3)]), (N, 1))
    A = random_quasi_strongly_connected(N, np.random.default_rng(6))
    peaks = {}
    for name, k in [("paper", PAPER_GAIN), ("sufficient", SUFFICIENT_GAIN)]:
        law = dl.DynamicLawSpec(rotation="relative", rotation_gain=k, translation="none")
        t, G, _ = _simulate(A, law, G0, xi0, 2.5, period=0.25, accuracy=1e-10)
        radius = np.linalg.norm(so3_log(G[..., :3, :3]), axis=-1)
        np.testing.assert_allclose(
            radius, np.tile(R1 + Q * (1 - np.exp(-k * t)) / k, (N, 1)).T, atol=1e-8
        )
        peaks[name] = radius.max()
    assert peaks["paper"] > R2 + 0.05  # the bound k >= q r2 / (r2 - r1) is violated
    assert peaks["sufficient"] <= R2


# -- formation --------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("rotation", ["absolute", "relative"])
def test_formation_is_reached(rotation):
    rng = np.random.default_rng(7)
    A = random_quasi_strongly_connected(N, rng) if rotation == "relative" else _strongly_connected()
    G_star = make_pose(random_rotations(N, rng), rng.uniform(-2, 2, (N, 3)))
    G_t0, xi0 = _random_state(rng, max_angle=0.5)
    G0 = G_t0 @ G_star  # G~(0) = G_t0
    _, G, xi = _simulate(
        A, dl.DynamicLawSpec(rotation=rotation), G0, xi0, 12.0, accuracy=1e-8, formation=G_star
    )
    relative = se3_inverse(G[-1])[:, None] @ G[-1][None]
    desired = se3_inverse(G_star)[:, None] @ G_star[None]
    start = se3_inverse(G[0])[:, None] @ G[0][None]
    assert np.abs(start - desired).max() > 0.5
    np.testing.assert_allclose(relative, desired, atol=1e-3)
    np.testing.assert_allclose(xi[-1], 0.0, atol=1e-3)
