"""NoisyPoseSampler alone and in a small diagram: holding, reproducibility, noise magnitude."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Multiplexer

from drake_consensus import instants, layout, lie
from drake_consensus.systems import KinematicAgent, NoisyPoseSampler
from drake_consensus.systems.measurement import apply_measurement_noise, measurement_noise

N = 3


def random_poses(rng, n=N):
    return lie.make_pose(lie.random_rotations(n, rng), rng.standard_normal((n, 3)))


def sample_once(dut, G, sample=0):
    """The periodic sample event at the instant ``sample`` applied to true poses G."""
    context = dut.CreateDefaultContext()
    dut.get_poses_input_port().FixValue(context, layout.pack_poses(G))
    context.SetTime(sample * dut.period)
    values = dut.EvalUniquePeriodicDiscreteUpdate(context)
    assert values.get_vector(1).GetAtIndex(0) == sample  # the index of the held sample
    return layout.unpack_poses(values.get_vector(0).CopyToVector(), dut_n(dut)), values


def dut_n(dut):
    return dut.get_poses_input_port().size() // 12


def test_ports_and_no_direct_feedthrough():
    dut = NoisyPoseSampler(num_agents=N, period=0.1)
    assert dut.get_input_port(0).get_name() == "poses"
    assert dut.get_input_port(0).size() == 12 * N
    assert dut.get_output_port(0).get_name() == "measured_poses"
    assert dut.get_output_port(0).size() == 12 * N
    assert not dut.HasDirectFeedthrough(0, 0)


def test_default_measurement_is_identity_poses():
    dut = NoisyPoseSampler(num_agents=N, period=0.1)
    context = dut.CreateDefaultContext()
    measured = layout.unpack_poses(dut.get_output_port().Eval(context), N)
    np.testing.assert_array_equal(measured, np.broadcast_to(np.eye(4), (N, 4, 4)))
    assert dut.GetSampleCount(context) == 0
    assert dut.GetSampleIndex(context) == -1


def test_plain_sampler_copies_the_poses():
    G = random_poses(np.random.default_rng(0))
    dut = NoisyPoseSampler(num_agents=N, period=0.1, noise="none")
    measured, _ = sample_once(dut, G, sample=3)
    np.testing.assert_allclose(measured, G, atol=0)


@pytest.mark.parametrize("magnitude", [0.1, 0.7])
def test_additive_noise_magnitude(magnitude):
    G = random_poses(np.random.default_rng(1))
    dut = NoisyPoseSampler(num_agents=N, period=0.1, noise="additive", magnitude=magnitude)
    measured, _ = sample_once(dut, G, sample=5)
    E = measured[:, :3, :3] - G[:, :3, :3]
    np.testing.assert_allclose(E, -np.swapaxes(E, 1, 2), atol=1e-15)  # skew
    np.testing.assert_allclose(np.linalg.norm(E, ord=2, axis=(1, 2)), magnitude, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(E, axis=(1, 2)), np.sqrt(2) * magnitude, rtol=1e-12)
    np.testing.assert_array_equal(measured[:, :3, 3], G[:, :3, 3])  # no translation noise
    # Not rotations any more (the paper's additive model).
    assert np.all(np.abs(np.linalg.det(measured[:, :3, :3]) - 1) > 1e-4)
    # The documented draw: default_rng([seed, k]), unit-sphere directions.
    eta, _ = measurement_noise(
        seed=0, sample=5, num_agents=N, magnitude=magnitude, translation_magnitude=0.0
    )
    expected_u = lie.random_unit_vectors(N, np.random.default_rng([0, 5]))
    np.testing.assert_allclose(eta, magnitude * expected_u, atol=0)
    np.testing.assert_allclose(E, lie.hat(eta), atol=1e-15)


def test_on_manifold_noise_is_a_rotation_at_distance_magnitude():
    G = random_poses(np.random.default_rng(2))
    dut = NoisyPoseSampler(num_agents=N, period=0.1, noise="on_manifold", magnitude=0.3)
    measured, _ = sample_once(dut, G)
    R_meas = measured[:, :3, :3]
    lie.make_pose(R_meas, measured[:, :3, 3])  # raises unless rotations
    np.testing.assert_allclose(
        lie.so3_angle(np.swapaxes(G[:, :3, :3], 1, 2) @ R_meas), 0.3, rtol=1e-12
    )


def test_translation_noise_magnitude():
    G = random_poses(np.random.default_rng(3))
    dut = NoisyPoseSampler(
        num_agents=N, period=0.1, noise="none", translation_magnitude=0.05, seed=11
    )
    measured, _ = sample_once(dut, G, sample=2)
    np.testing.assert_allclose(
        np.linalg.norm(measured[:, :3, 3] - G[:, :3, 3], axis=1), 0.05, rtol=1e-12
    )
    np.testing.assert_array_equal(measured[:, :3, :3], G[:, :3, :3])
    # Translation noise does not depend on the rotation noise model.
    noisy = NoisyPoseSampler(
        num_agents=N, period=0.1, noise="additive", translation_magnitude=0.05, seed=11
    )
    measured_noisy, _ = sample_once(noisy, G, sample=2)
    np.testing.assert_array_equal(measured_noisy[:, :3, 3], measured[:, :3, 3])


def test_apply_measurement_noise_models():
    rng = np.random.default_rng(4)
    G = random_poses(rng)
    eta, delta = rng.standard_normal((N, 3)), rng.standard_normal((N, 3))
    additive = apply_measurement_noise(G, eta, delta, "additive")
    np.testing.assert_allclose(additive[:, :3, :3], G[:, :3, :3] + lie.hat(eta), atol=0)
    manifold = apply_measurement_noise(G, eta, delta, "on_manifold")
    np.testing.assert_allclose(manifold[:, :3, :3], G[:, :3, :3] @ lie.so3_exp(eta), atol=0)
    for measured in (additive, manifold, apply_measurement_noise(G, eta, delta, "none")):
        np.testing.assert_allclose(measured[:, :3, 3], G[:, :3, 3] + delta, atol=0)
    with pytest.raises(ValueError, match="noise must be one of"):
        apply_measurement_noise(G, eta, delta, "gaussian")


def test_same_seed_same_noise_different_seed_different_noise():
    G = random_poses(np.random.default_rng(5))
    a, _ = sample_once(NoisyPoseSampler(num_agents=N, period=0.1, seed=7), G, sample=3)
    b, _ = sample_once(NoisyPoseSampler(num_agents=N, period=0.1, seed=7), G, sample=3)
    c, _ = sample_once(NoisyPoseSampler(num_agents=N, period=0.1, seed=8), G, sample=3)
    d, _ = sample_once(NoisyPoseSampler(num_agents=N, period=0.1, seed=7), G, sample=4)
    np.testing.assert_array_equal(a, b)  # bitwise
    assert np.abs(a - c).max() > 1e-3
    assert np.abs(a - d).max() > 1e-3  # a new draw per sample


def simulate(*, seed=0, offset=0.0, horizon=1.0, noise="additive"):
    """Two moving KinematicAgents -> sampler (period 0.25); per-step log of the measurement."""
    builder = DiagramBuilder()
    twists = [np.array([0.3, -0.2, 0.5, 1.0, 0.0, 0.0]), np.array([0.0, 0.4, 0.0, 0.0, 1.0, 0.0])]
    rng = np.random.default_rng(6)
    G0 = random_poses(rng, 2)
    agents = []
    mux = builder.AddSystem(Multiplexer([12, 12]))
    for k in range(2):
        agent = builder.AddSystem(KinematicAgent(initial_pose=G0[k]))
        source = builder.AddSystem(ConstantVectorSource(twists[k]))
        builder.Connect(source.get_output_port(), agent.get_twist_input_port())
        builder.Connect(agent.get_pose_output_port(), mux.get_input_port(k))
        agents.append(agent)
    sampler = builder.AddSystem(
        NoisyPoseSampler(num_agents=2, period=0.25, noise=noise, seed=seed, offset=offset)
    )
    builder.Connect(mux.get_output_port(), sampler.get_poses_input_port())
    measured_log = LogVectorOutput(sampler.get_measured_poses_output_port(), builder)
    true_log = LogVectorOutput(mux.get_output_port(), builder)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(horizon)
    context = simulator.get_context()
    measured = measured_log.FindLog(context)
    true = true_log.FindLog(context)
    return (
        measured.sample_times().copy(),
        measured.data().T.copy(),
        true.data().T.copy(),
        G0,
        sampler.GetSampleCount(sampler.GetMyContextFromRoot(context)),
    )


def test_held_between_samples_and_sampled_at_the_sample_times():
    t, measured, true, G0, count = simulate(noise="none")
    assert count == 5  # samples 0, 0.25, 0.5, 0.75 and 1.0 (taken at its opening, before 1.0)
    # From t = 0 on (even the Initialize-time log sample) the controller sees G(0), not zeros.
    np.testing.assert_allclose(measured[0], layout.pack_poses(G0), atol=1e-15)
    for k, t_k in enumerate([0.25, 0.5, 0.75, 1.0]):
        # Sample k is taken at the opening t_k (1 - 1e-12): a step ends there, showing the
        # previous sample (the left limit); every later log sample shows sample k ...
        opening = instants.opening_time(t_k)
        at = np.flatnonzero(np.abs(t - opening) <= 1e-13 * t_k)
        assert at.size >= 1, f"no integrator step ends at the opening of {t_k}"
        inside = (t > t[at[-1]]) & (t <= instants.opening_time(t_k + 0.25))
        assert inside.sum() >= 1
        assert np.all(measured[inside] == measured[inside][0]), f"not held after t_{k}"
        assert not np.array_equal(measured[inside][0], measured[at[-1]])
        # ... the true bus at the instant (1e-12 t_k before it: moved by 1e-12 |v| at most).
        np.testing.assert_allclose(measured[inside][0], true[at[-1]], atol=1e-15)
        if t_k < 1.0:
            on_time = np.flatnonzero(t == t_k)  # a log at t_k itself sees sample k
            assert on_time.size == 0 or np.array_equal(measured[on_time[0]], measured[inside][0])


def test_reproducible_runs():
    t1, m1, *_ = simulate(seed=3)
    t2, m2, *_ = simulate(seed=3)
    _, m3, *_ = simulate(seed=4)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(m1, m2)
    assert np.abs(m1[-1] - m3[-1]).max() > 1e-3


def test_initial_measurement_with_offset():
    t, measured, true, G0, count = simulate(noise="additive", offset=0.1, horizon=0.4)
    assert count == 2  # samples at 0.1 and 0.35
    before = t < instants.opening_time(0.1)
    # Before the first sample: the true initial poses, without noise.
    np.testing.assert_allclose(
        measured[before], np.broadcast_to(layout.pack_poses(G0), measured[before].shape)
    )
    after = (t > instants.opening_time(0.1)) & (t <= instants.opening_time(0.35))
    assert np.abs(measured[after][0] - true[after][0]).max() > 1e-3  # sample 0's noise


def test_measurements_at_nominally_equal_instants_are_the_instants_samples():
    """Log samples at 0.3 and 3 * 0.1 (rounded either side of the sample event) see sample k."""
    builder = DiagramBuilder()
    G0 = random_poses(np.random.default_rng(12), 2)
    mux = builder.AddSystem(Multiplexer([12, 12]))
    for k in range(2):
        agent = builder.AddSystem(KinematicAgent(initial_pose=G0[k]))
        source = builder.AddSystem(ConstantVectorSource(np.full(6, 0.5 * (k + 1))))
        builder.Connect(source.get_output_port(), agent.get_twist_input_port())
        builder.Connect(agent.get_pose_output_port(), mux.get_input_port(k))
    sampler = builder.AddSystem(NoisyPoseSampler(num_agents=2, period=0.15, seed=2))
    builder.Connect(mux.get_output_port(), sampler.get_poses_input_port())
    logs = {
        period: LogVectorOutput(sampler.get_measured_poses_output_port(), builder, period)
        for period in (0.05, 0.1, 0.3)
    }
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(3.0)
    context = simulator.get_context()
    for period, log in logs.items():
        data = log.FindLog(context)
        for t, value in zip(data.sample_times(), data.data().T, strict=True):
            k = instants.instant_index(t, 0.15)
            G = layout.unpack_poses(value, 2)
            # The noise of sample k, on the poses at t_k: which sample the log shows.
            eta, _ = measurement_noise(
                seed=2, sample=k, num_agents=2, magnitude=0.1, translation_magnitude=0.0
            )
            R = G[:, :3, :3] - lie.hat(eta)
            np.testing.assert_allclose(
                np.swapaxes(R, 1, 2) @ R,
                np.broadcast_to(np.eye(3), (2, 3, 3)),
                atol=1e-12,
                err_msg=f"log period {period}, t = {t!r}: not sample {k}",
            )


def test_bad_arguments():
    with pytest.raises(ValueError, match="period must be a finite positive number"):
        NoisyPoseSampler(num_agents=2, period=-0.1)
    with pytest.raises(ValueError, match="period must be a finite positive number"):
        NoisyPoseSampler(num_agents=2, period=0.0)
    with pytest.raises(ValueError, match=r"noise must be one of \['additive', 'none', 'on_"):
        NoisyPoseSampler(num_agents=2, period=0.1, noise="gaussian")
    with pytest.raises(ValueError, match="magnitude must be a finite non-negative"):
        NoisyPoseSampler(num_agents=2, period=0.1, magnitude=-0.1)
    with pytest.raises(ValueError, match="translation_magnitude"):
        NoisyPoseSampler(num_agents=2, period=0.1, translation_magnitude=np.nan)
    with pytest.raises(ValueError, match="num_agents must be an integer >= 1, got 0"):
        NoisyPoseSampler(num_agents=0, period=0.1)
    with pytest.raises(ValueError, match="num_agents must be an integer"):
        NoisyPoseSampler(num_agents=2.5, period=0.1)
    with pytest.raises(ValueError, match="seed must be an integer >= 0, got -1"):
        NoisyPoseSampler(num_agents=2, period=0.1, seed=-1)
    with pytest.raises(ValueError, match="offset"):
        NoisyPoseSampler(num_agents=2, period=0.1, offset=-0.5)
