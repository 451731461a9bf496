"""Events at the same instant (docs/conventions.md, "Simultaneous events").

Samples, switches, noise draws and log samples fall on nominally equal instants that Drake
rounds differently (``offset + k period``). Every sample of long runs is replayed here against a
plain numpy reference of the paper's sampled system, independent of the package's event code:

    meas_k = G_k + noise(seed, k)          (the measurement of G(t_k), one draw per sample)
    xi_k   = law(meas_k, A(t_k))           (A right-continuous: the graph from t_k on)
    G(t)   = G_k expm(xi_k^ (t - t_k))     on [t_k, t_{k+1}),  G_{k+1} = G_k expm(xi_k^ h)

(scipy's ``expm``), for both forms, both kinds of sampled agents (exact ``G <- G exp(xi h)``
and continuous agents behind a sample-and-hold, whose held twist integrates to the same
``G_k expm(xi_k^ s)``), periods that are not binary fractions, switching every sample and every
third, logs at other periods and per-agent switching signals whose times coincide with samples.
Every logged quantity at a log time ``t`` is the value in force on ``[t, t + dt)``.
"""

import pathlib
from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_consensus import graphs, instants, laws, lie, simulation
from drake_consensus.edges import EdgeList
from drake_consensus.results import SimulationResult
from drake_consensus.scenario import load_scenario, realize
from drake_consensus.systems import SampledKinematicAgent
from drake_consensus.systems.measurement import measurement_noise

PAPER = (
    pathlib.Path(__file__).parents[1] / "diagrams" / "sampled_noisy_switching_first_absolute.yaml"
)
TOL = 1e-9


def _rational(x: float) -> Fraction:
    """The decimal a period or time was typed as (0.1 -> 1/10)."""
    return Fraction(repr(float(x))).limit_denominator(10**9)


def _twist_hat(xi: np.ndarray) -> np.ndarray:
    out = np.zeros((4, 4))
    w, v = xi[:3], xi[3:]
    out[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    out[:3, 3] = v
    return out


def _expm_twists(G: np.ndarray, xi: np.ndarray, s: float) -> np.ndarray:
    return np.stack([G[i] @ scipy.linalg.expm(_twist_hat(xi[i]) * s) for i in range(len(G))])


def reference(scenario, realization, horizon):
    """The plain sampled system: per sample k the poses, measurements and twists."""
    m = scenario.measurement
    h = _rational(m.sampling_period)
    schedule = realization.schedule
    switch_times = [_rational(t) for t in schedule.switching_times]
    G = np.array(realization.initial_poses)
    n = G.shape[0]
    K = int(Fraction(repr(horizon)) / h)
    poses, measured, twists = [], [], []
    for k in range(K + 1):
        t_k = k * h
        index = sum(1 for t in switch_times if t <= t_k)  # right-continuous, exact rationals
        A = schedule.initial_adjacency if index == 0 else schedule.adjacencies[index - 1]
        rng = np.random.default_rng([realization.noise_seed, k])
        u, w = lie.random_unit_vectors(n, rng), lie.random_unit_vectors(n, rng)
        meas = G.copy()
        if m.noise == "additive":
            meas[:, :3, :3] += lie.hat(m.magnitude * u)
        meas[:, :3, 3] += m.translation_magnitude * w
        xi = laws.evaluate_law(
            scenario.law, meas, EdgeList.from_adjacency(A), realization.formation
        )
        poses.append(G)
        measured.append(meas)
        twists.append(xi)
        G = _expm_twists(G, xi, float(h))
    return h, np.array(poses), np.array(measured), np.array(twists)


def reference_logs(h, poses, measured, twists, times):
    """The reference's values in force at each log time (right limits)."""
    out_poses, out_measured, out_twists = [], [], []
    for t in times:
        k = int(_rational(t) / h)  # log times are typed decimals: k exactly
        s = t - k * float(h)
        out_poses.append(_expm_twists(poses[k], twists[k], s) if abs(s) > 1e-12 else poses[k])
        out_measured.append(measured[k])
        out_twists.append(twists[k])
    return np.array(out_poses), np.array(out_measured), np.array(out_twists)


def paper_scenario(**overrides):
    base = {"horizon": 10.0}
    base.update(overrides)
    return load_scenario(PAPER, base)


def check_replay(scenario, *, pose_tol=TOL):
    """Simulate ``scenario`` and compare every log sample with the reference."""
    realization = realize(scenario, warn=False)
    result = simulation.simulate(scenario)
    h, poses, measured, twists = reference(scenario, realization, scenario.horizon)
    L = _rational(scenario.log_period)
    expected_times = [float(m * L) for m in range(int(Fraction(repr(scenario.horizon)) / L) + 1)]
    np.testing.assert_allclose(result.times, expected_times, rtol=1e-12, atol=0)
    P, M, X = reference_logs(h, poses, measured, twists, result.times)
    np.testing.assert_allclose(result.poses, P, atol=pose_tol, rtol=0)
    np.testing.assert_allclose(result.measured_poses, M, atol=pose_tol, rtol=0)
    np.testing.assert_allclose(result.velocities, X, atol=pose_tol, rtol=0)
    # The logged twists pair with the right-continuous graph of the result at every log time.
    for i in range(0, result.num_samples, 7):
        A = result.adjacency_at(result.times[i])
        xi = laws.evaluate_law(
            scenario.law, result.measured_poses[i], EdgeList.from_adjacency(A), result.formation
        )
        np.testing.assert_allclose(result.velocities[i], xi, atol=pose_tol, rtol=0)
    return result, realization


def coinciding(times, other_period) -> int:
    """How many of ``times`` are (nominally) multiples of ``other_period``."""
    p = _rational(other_period)
    return sum(1 for t in times if (_rational(t) / p).denominator == 1)


# -- the instant index -----------------------------------------------------------------------


def test_instant_index_is_the_nominal_instant_whatever_the_rounding():
    for t in (0.30000000000000004, 0.29999999999999998, 3 * 0.1, 0.1 + 2 * 0.1, 2 * 0.15):
        assert instants.instant_index(t, 0.1) == 3
        assert instants.instant_index(t, 0.15) == 2
        assert instants.instant_index(t, 0.3) == 1
    assert instants.instant_index(0.29, 0.1) == 2
    assert instants.instant_index(0.0, 0.1) == 0
    assert instants.instant_index(0.05, 0.1, offset=0.1) == -1
    k = np.arange(100_000)
    np.testing.assert_array_equal(instants.instant_index(k * 0.1, 0.1), k)
    np.testing.assert_array_equal(instants.instant_index(k * 0.1 * (1 - 1e-12), 0.1), k)
    np.testing.assert_array_equal(instants.instant_index(k * 0.1 + 0.05, 0.1), k)
    # Openings lie strictly before every rounding of the instant and are still the instant.
    period, offset = instants.opening_period(0.1)
    openings = offset + k[1:] * period
    assert np.all(openings < k[1:] * 0.1) and np.all(openings < k[1:] * (0.1 * (1 - 4e-16)))
    np.testing.assert_array_equal(instants.instant_index(openings, 0.1), k[1:])
    # Switching times: right-continuous, tolerant.
    times = [0.1, 0.30000000000000004, 0.7]
    assert instants.switch_index(times, 0.29999999999999998) == 2
    assert instants.switch_index(times, 0.2999) == 1
    assert instants.switch_index(times, 0.0) == 0
    assert instants.same_instant(0.3, 3 * 0.1) and not instants.same_instant(0.3, 0.3001)
    with pytest.raises(ValueError, match="period must be a finite positive number"):
        instants.instant_index(0.1, 0.0)
    with pytest.raises(ValueError, match="t must be a finite time"):
        instants.instant_index(float("nan"), 0.1)


# -- replays of long runs against the plain reference ----------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("form", ["per_agent", "swarm"])
def test_paper_configuration_replays_every_sample(form):
    """h = 0.1, switching every sample, logs every 0.05: 100 coinciding instants, both forms."""
    scenario = paper_scenario(form=form)
    result, _ = check_replay(scenario)
    assert coinciding(result.times, 0.1) == 101


@pytest.mark.slow
@pytest.mark.parametrize("exact", [True, False])
def test_period_015_switching_every_third_sample_logs_every_005(exact):
    """Samples at 0.15, switches at 0.45, logs at 0.05; exact agents and sample-and-hold."""
    scenario = paper_scenario(
        horizon=10.5,
        **{
            "measurement.sampling_period": 0.15,
            "measurement.exact_sampled_agents": exact,
            "graph.switching_period": 0.45,
            "integrator.accuracy": 1e-13,
            "integrator.scheme": "runge_kutta5",
        },
    )
    result, realization = check_replay(scenario)
    assert coinciding(result.times, 0.15) == 71
    assert realization.schedule.num_switches == 23


def test_period_03_switching_every_sample_logs_every_01_swarm():
    scenario = paper_scenario(
        horizon=30.0,
        form="swarm",
        log_period=0.1,
        # Gains 0.3: with gain 1 the sampled loop diverges at h = 0.3 (translations to 1e3 m).
        **{
            "law.rotation_gain": 0.3,
            "law.translation_gain": 0.3,
            "measurement.sampling_period": 0.3,
            "graph.switching_period": 0.3,
        },
    )
    result, _ = check_replay(scenario)
    assert coinciding(result.times, 0.3) == 101
    assert np.abs(result.poses).max() < 10.0


@pytest.mark.slow
@pytest.mark.parametrize("form", ["per_agent", "swarm"])
@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize(
    "h, switching, log_period, horizon",
    [(0.1, 0.1, 0.05, 30.0), (0.1, 0.3, 0.05, 30.0), (0.15, 0.15, 0.05, 45.0), (0.3, 0.9, 0.1, 90)],
)
def test_long_replays(form, exact, h, switching, log_period, horizon):
    """300 instants per run; sample-and-hold integrated with a tight RK5."""
    scenario = paper_scenario(
        horizon=horizon,
        form=form,
        log_period=log_period,
        **{
            "law.rotation_gain": 0.3 if h > 0.2 else 1.0,
            "law.translation_gain": 0.3 if h > 0.2 else 1.0,
            "measurement.sampling_period": h,
            "measurement.exact_sampled_agents": exact,
            "graph.switching_period": switching,
            "integrator.accuracy": 1e-13,
            "integrator.scheme": "runge_kutta5",
        },
    )
    check_replay(scenario)


def _agent_signals(n, times, rng):
    """Per-agent signals switching at ``times`` (typed decimals): rows with self-loops."""
    signals = []
    for i in range(n):
        rows = (rng.uniform(size=(len(times) + 1, n)) < 0.5).astype(float)
        rows[:, i] = 1.0
        signals.append({"times": [0.0, *times], "rows": rows.tolist()})
    return signals


@pytest.mark.slow
@pytest.mark.parametrize("form", ["per_agent", "swarm"])
def test_per_agent_signals_at_sample_times(form):
    """Each agent switches at its own instants, all on the samples (0.3 = 3 * 0.1 nominally)."""
    rng = np.random.default_rng(11)
    base = [0.3, 0.7, 1.1, 2.0, 2.9, 3.3, 4.4, 5.0, 6.1, 7.7, 8.8, 9.9]
    times = [sorted(rng.choice(base, size=6, replace=False).tolist()) for _ in range(5)]
    # Nominally equal times rounded either way: 3 * 0.1 = 0.30000000000000004 and 0.3.
    times[0] = sorted({*times[0], 3 * 0.1} - {0.3})
    times[1] = sorted({*times[1], 0.3})
    signals = [
        _agent_signals(5, times[i], np.random.default_rng(i))[i] for i in range(5)
    ]  # agent i's own row and times
    scenario = paper_scenario(form=form, **{"graph.kind": "schedule", "graph.signals": signals})
    result, realization = check_replay(scenario)
    # Nominally equal times of different agents are one instant of the topology.
    assert {0.3, 3 * 0.1} <= set(realization.schedule.switching_times.tolist())
    assert coinciding(result.switching_times, 0.1) == result.switching_times.size


# -- noise draws, t = 0 and the horizon -------------------------------------------------------


def test_noise_draws_are_fresh_per_sample_and_agent():
    scenario = paper_scenario(horizon=3.0)
    result = simulation.simulate(scenario)
    at_samples = np.flatnonzero(np.isclose(result.times / 0.1, np.round(result.times / 0.1)))
    noise = result.measured_poses[at_samples, :, :3, :3] - result.poses[at_samples, :, :3, :3]
    eta = lie.vee(noise).reshape(-1, 3)  # (samples * agents, 3)
    np.testing.assert_allclose(np.linalg.norm(eta, axis=1), 0.1, rtol=1e-9)
    distances = np.linalg.norm(eta[:, None] - eta[None], axis=-1)
    np.fill_diagonal(distances, np.inf)
    assert distances.min() > 1e-3, "one noise draw used twice"
    # The documented draw of sample k (t_0 and t_1 differ: no draw is reused at the start).
    realization = realize(scenario, warn=False)
    for k in (0, 1, 2):
        expected, _ = measurement_noise(
            seed=realization.noise_seed,
            sample=k,
            num_agents=5,
            magnitude=0.1,
            translation_magnitude=0.0,
        )
        np.testing.assert_allclose(eta.reshape(-1, 5, 3)[k], expected, atol=1e-12)


@pytest.mark.parametrize("exact", [True, False])
def test_logs_at_zero_are_the_real_initial_values(exact):
    scenario = paper_scenario(
        horizon=0.5,
        **{"measurement.noise": "none", "measurement.exact_sampled_agents": exact},
    )
    realization = realize(scenario, warn=False)
    result = simulation.simulate(scenario)
    G0 = realization.initial_poses
    np.testing.assert_allclose(result.poses[0], G0, atol=1e-15)
    np.testing.assert_array_equal(result.measured_poses[0], result.poses[0])
    xi0 = laws.evaluate_law(
        scenario.law,
        G0,
        EdgeList.from_adjacency(realization.initial_adjacency),
        realization.formation,
    )
    assert np.abs(xi0).max() > 0.1
    np.testing.assert_allclose(result.velocities[0], xi0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("exact", [True, False])
def test_the_horizon_sample_is_the_value_in_force_at_the_horizon(exact):
    """The horizon 2.1 = 21 * 0.1 is a sample instant: its log is sample 21, not sample 20."""
    scenario = paper_scenario(
        horizon=2.1,
        **{
            "measurement.exact_sampled_agents": exact,
            "graph.switching_period": 0.3,
            "integrator.accuracy": 1e-13,
            "integrator.scheme": "runge_kutta5",
        },
    )
    realization = realize(scenario, warn=False)
    assert realization.schedule.switching_times[-1] == pytest.approx(1.8)
    result = simulation.simulate(scenario)
    assert result.times[-1] == pytest.approx(2.1, abs=1e-12)
    assert result.num_samples == 43
    _, poses, measured, twists = reference(scenario, realization, 2.1)
    np.testing.assert_allclose(result.poses[-1], poses[21], atol=TOL)
    np.testing.assert_allclose(result.measured_poses[-1], measured[21], atol=TOL)
    np.testing.assert_allclose(result.velocities[-1], twists[21], atol=TOL)
    assert abs(result.max_geodesic_disagreement()[-1]) < np.pi


def test_adjacency_at_is_tolerant_at_switching_instants():
    A0, A1 = np.eye(2), np.ones((2, 2))
    schedule = graphs.SwitchingSchedule(A0, [3 * 0.1], A1[None])  # 0.30000000000000004
    result = SimulationResult(
        times=[0.0, 0.3],
        poses=np.broadcast_to(np.eye(4), (2, 2, 4, 4)),
        adjacency=A0,
        switching_times=schedule.switching_times,
        adjacencies=schedule.adjacencies,
    )
    np.testing.assert_array_equal(result.adjacency_at(0.3), A1)  # 0.29999999999999998
    np.testing.assert_array_equal(result.adjacency_at(0.2999), A0)
    np.testing.assert_array_equal(result.adjacency_at(np.array([0.0, 0.3])), [A0, A1])


def test_sampled_agent_holds_the_twist_of_each_instant():
    """The held twist is the input at the last sample; the pose the exact flow with it."""
    G0 = lie.make_pose(lie.random_rotations(1, np.random.default_rng(3)), np.zeros((1, 3)))[0]
    builder = DiagramBuilder()
    agent = builder.AddSystem(SampledKinematicAgent(period=0.1, initial_pose=G0, offset=0.2))
    clock = builder.AddSystem(ConstantVectorSource(np.array([0.1, 0.2, 0.3, 1.0, 0.0, 0.5])))
    builder.Connect(clock.get_output_port(), agent.get_twist_input_port())
    simulator = Simulator(builder.Build())
    context = agent.GetMyContextFromRoot(simulator.get_mutable_context())
    simulator.AdvanceTo(0.15)  # before the first sample: nothing held, the initial pose
    np.testing.assert_array_equal(agent.get_held_twist_output_port().Eval(context), np.zeros(6))
    np.testing.assert_array_equal(agent.GetPose(context), G0)
    simulator.AdvanceTo(0.45)
    xi = np.array([0.1, 0.2, 0.3, 1.0, 0.0, 0.5])
    np.testing.assert_array_equal(agent.get_held_twist_output_port().Eval(context), xi)
    np.testing.assert_allclose(agent.GetPose(context), G0 @ lie.se3_exp(0.25 * xi), atol=1e-14)
