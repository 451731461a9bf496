"""KinematicAgent and SampledKinematicAgent alone: derivatives, outputs, exact propagation."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from scalar_conversion import AutoDiffXd, check_scalar_conversion
from scipy.spatial.transform import Rotation

from drake_consensus import layout, lie
from drake_consensus.systems import KinematicAgent, SampledKinematicAgent
from drake_consensus.systems.kinematic_agent import (
    KinematicAgent_,
    kinematic_state_derivative,
    poses_from_kinematic_state,
)


def random_pose(rng):
    return lie.make_pose(lie.random_rotations(1, rng)[0], rng.standard_normal(3))


def closed_loop(agent, twist):
    """``agent`` driven by a constant twist; returns (diagram, simulator)."""
    builder = DiagramBuilder()
    builder.AddSystem(agent)
    source = builder.AddSystem(ConstantVectorSource(np.asarray(twist, float)))
    builder.Connect(source.get_output_port(), agent.get_twist_input_port())
    diagram = builder.Build()
    return diagram, Simulator(diagram)


# --- KinematicAgent -----------------------------------------------------------------------


def test_ports_and_no_direct_feedthrough():
    dut = KinematicAgent()
    assert dut.num_input_ports() == 1 and dut.num_output_ports() == 1
    assert dut.get_input_port(0).get_name() == "twist"
    assert dut.get_input_port(0).size() == 6
    assert dut.get_output_port(0).get_name() == "pose"
    assert dut.get_output_port(0).size() == 12
    assert dut.num_continuous_states() == 7
    assert not dut.HasDirectFeedthrough(0, 0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_state_and_pose_output(seed):
    rng = np.random.default_rng(seed)
    G0 = random_pose(rng)
    dut = KinematicAgent(initial_pose=G0)
    context = dut.CreateDefaultContext()
    x = context.get_continuous_state_vector().CopyToVector()
    # Quaternion state in Drake's wxyz order (Drake's own conversion as the oracle, up to sign).
    q_drake = RotationMatrix(G0[:3, :3]).ToQuaternion().wxyz()
    assert np.allclose(x[:4], q_drake, atol=1e-12) or np.allclose(x[:4], -q_drake, atol=1e-12)
    np.testing.assert_allclose(x[4:], G0[:3, 3], atol=0)
    pose = dut.get_pose_output_port().Eval(context)
    np.testing.assert_allclose(pose, layout.pack_poses(G0), atol=1e-14)
    np.testing.assert_allclose(dut.GetPose(context), G0, atol=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_derivatives_equal_quaternion_and_translation_kinematics(seed):
    rng = np.random.default_rng(seed)
    G0 = random_pose(rng)
    xi = rng.standard_normal(6)
    dut = KinematicAgent(initial_pose=G0)
    context = dut.CreateDefaultContext()
    dut.get_twist_input_port().FixValue(context, xi)
    derivatives = dut.EvalTimeDerivatives(context).CopyToVector()
    q = context.get_continuous_state_vector().CopyToVector()[:4]
    # 1/2 q (x) [0, omega], written out with scipy's scalar-last convention as an oracle.
    w, v = q[0], q[1:]
    omega = xi[:3]
    expected_q_dot = 0.5 * np.concatenate([[-v @ omega], w * omega + np.cross(v, omega)])
    np.testing.assert_allclose(derivatives[:4], expected_q_dot, atol=1e-14)
    np.testing.assert_allclose(derivatives[4:], G0[:3, :3] @ xi[3:], atol=1e-14)
    # The quaternion rate maps to dR/dt = R hat(omega) (chain rule through R(q), by differences).
    h = 1e-7
    R_plus = lie.quaternion_to_rotation(q + h * derivatives[:4])
    R_minus = lie.quaternion_to_rotation(q - h * derivatives[:4])
    np.testing.assert_allclose((R_plus - R_minus) / (2 * h), G0[:3, :3] @ lie.hat(omega), atol=1e-7)


def test_norm_stabilisation_term():
    dut = KinematicAgent(norm_stabilization=2.0)
    context = dut.CreateDefaultContext()
    dut.get_twist_input_port().FixValue(context, np.zeros(6))
    q = np.array([1.1, 0.2, -0.3, 0.1])
    context.SetContinuousState(np.concatenate([q, np.zeros(3)]))
    q_dot = dut.EvalTimeDerivatives(context).CopyToVector()[:4]
    np.testing.assert_allclose(q_dot, 2.0 * (1 - q @ q) * q, atol=1e-15)
    # The output uses q / |q|: an exact rotation even off the unit sphere.
    R = layout.unpack_poses(dut.get_pose_output_port().Eval(context), 1)[0, :3, :3]
    np.testing.assert_allclose(R, Rotation.from_quat(np.roll(q, -1)).as_matrix(), atol=1e-14)


def test_set_and_get_pose():
    rng = np.random.default_rng(3)
    G = random_pose(rng)
    dut = KinematicAgent()
    context = dut.CreateDefaultContext()
    dut.SetPose(context, G)
    np.testing.assert_allclose(dut.GetPose(context), G, atol=1e-14)


def test_constant_twist_matches_se3_exp():
    rng = np.random.default_rng(4)
    G0 = random_pose(rng)
    xi = np.array([0.3, -0.2, 0.5, 1.0, 0.4, -0.7])
    agent = KinematicAgent(initial_pose=G0)
    _diagram, simulator = closed_loop(agent, xi)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    simulator.AdvanceTo(5.0)
    G = agent.GetPose(agent.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_allclose(G, G0 @ lie.se3_exp(5.0 * xi), atol=1e-7)


@pytest.mark.slow
def test_rotation_stays_orthogonal_for_1000_seconds():
    agent = KinematicAgent(initial_pose=random_pose(np.random.default_rng(5)))
    _, simulator = closed_loop(agent, [0.3, -0.2, 0.5, 1.0, 0.0, 0.0])
    simulator.get_mutable_integrator().set_target_accuracy(1e-6)  # default RK3
    simulator.AdvanceTo(1000.0)
    context = agent.GetMyContextFromRoot(simulator.get_context())
    R = layout.unpack_poses(agent.get_pose_output_port().Eval(context), 1)[0, :3, :3]
    assert np.linalg.norm(R.T @ R - np.eye(3)) < 1e-9
    assert np.linalg.det(R) > 0
    q = context.get_continuous_state_vector().CopyToVector()[:4]
    assert abs(np.linalg.norm(q) - 1.0) < 1e-5, "the norm drift is not damped"


def test_bad_arguments():
    with pytest.raises(ValueError, match="initial_pose must have shape"):
        KinematicAgent(initial_pose=np.eye(3))
    with pytest.raises(ValueError, match="not a rotation matrix"):
        KinematicAgent(initial_pose=np.diag([1.0, 2.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match=r"initial_pose must have shape \(4, 4\)"):
        KinematicAgent(initial_pose=np.stack([np.eye(4)] * 2))
    with pytest.raises(ValueError, match="norm_stabilization"):
        KinematicAgent(norm_stabilization=-1.0)
    dut = KinematicAgent()
    with pytest.raises(ValueError, match="reflection"):
        dut.SetPose(dut.CreateDefaultContext(), np.diag([1.0, 1.0, -1.0, 1.0]))


# --- SampledKinematicAgent ----------------------------------------------------------------


def test_sampled_ports_and_no_direct_feedthrough():
    dut = SampledKinematicAgent(period=0.1)
    assert dut.get_input_port(0).get_name() == "twist"
    assert dut.get_output_port(0).get_name() == "pose"
    assert dut.get_output_port(0).size() == 12
    assert not dut.HasDirectFeedthrough(0, 0)
    assert dut.period == 0.1


def test_sampled_update_is_se3_exp():
    rng = np.random.default_rng(6)
    G0 = random_pose(rng)
    xi = rng.standard_normal(6)
    dut = SampledKinematicAgent(period=0.25, initial_pose=G0)
    context = dut.CreateDefaultContext()
    dut.get_twist_input_port().FixValue(context, xi)
    # The update at t = 0 latches the twist; the pose is G0 there.
    values = dut.EvalUniquePeriodicDiscreteUpdate(context)
    np.testing.assert_array_equal(values.get_vector(0).CopyToVector(), layout.pack_poses(G0))
    np.testing.assert_array_equal(values.get_vector(1).CopyToVector(), xi)
    context.SetDiscreteState(values)
    # The pose output is the exact flow of the held twist, G[1] = G0 exp(xi h) at t = h.
    for t in (0.1, 0.25):
        context.SetTime(t)
        np.testing.assert_allclose(dut.GetPose(context), G0 @ lie.se3_exp(t * xi), atol=1e-14)
    xi_next = rng.standard_normal(6)
    dut.get_twist_input_port().FixValue(context, xi_next)
    values = dut.EvalUniquePeriodicDiscreteUpdate(context)  # the update at t = h
    np.testing.assert_allclose(
        values.get_vector(0).CopyToVector(),
        layout.pack_poses(G0 @ lie.se3_exp(0.25 * xi)),
        atol=1e-14,
    )
    np.testing.assert_array_equal(values.get_vector(1).CopyToVector(), xi_next)


def test_sampled_propagation_in_a_simulation():
    rng = np.random.default_rng(7)
    G0 = random_pose(rng)
    xi = np.array([0.3, -0.2, 0.5, 1.0, 0.4, -0.7])
    h = 0.125  # exact in binary, so the sample times are exact
    agent = SampledKinematicAgent(period=h, initial_pose=G0)
    _, simulator = closed_loop(agent, xi)
    simulator.AdvanceTo(100 * h - 1e-9)  # samples at 0, h, ..., 99 h
    G = agent.GetPose(agent.GetMyContextFromRoot(simulator.get_context()))
    # For a constant twist the exact flow: G0 exp(xi t) at t = 100 h.
    np.testing.assert_allclose(G, G0 @ lie.se3_exp(100 * h * xi), atol=1e-11)
    R = G[:3, :3]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-14


def test_sampled_offset_holds_the_initial_pose():
    G0 = random_pose(np.random.default_rng(8))
    agent = SampledKinematicAgent(period=0.5, initial_pose=G0, offset=1.0)
    _, simulator = closed_loop(agent, np.ones(6))
    simulator.AdvanceTo(0.99)
    context = agent.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_array_equal(
        agent.GetPose(context), layout.unpack_poses(layout.pack_poses(G0), 1)[0]
    )
    simulator.AdvanceTo(1.01)  # the twist latched at t = 1.0 moves it from G0 on
    np.testing.assert_allclose(
        agent.GetPose(context), G0 @ lie.se3_exp(0.01 * np.ones(6)), atol=1e-14
    )


def test_sampled_set_and_get_pose():
    G = random_pose(np.random.default_rng(9))
    dut = SampledKinematicAgent(period=0.1)
    context = dut.CreateDefaultContext()
    dut.SetPose(context, G)
    np.testing.assert_allclose(dut.GetPose(context), G, atol=0)


@pytest.mark.parametrize("period", [0.0, -0.1, np.inf, np.nan, "fast"])
def test_sampled_bad_period(period):
    with pytest.raises(ValueError, match="period must be"):
        SampledKinematicAgent(period=period)


def test_sampled_bad_arguments():
    with pytest.raises(ValueError, match="offset"):
        SampledKinematicAgent(period=0.1, offset=-1.0)
    with pytest.raises(ValueError, match="initial_pose"):
        SampledKinematicAgent(period=0.1, initial_pose=np.zeros((4, 4)))


# --- the shared batched kinematics ------------------------------------------------------------


def test_batched_kinematics_rows_do_not_depend_on_the_batch_bit_for_bit():
    """Row i of a batch of n is the single-agent result to the last bit (so the per-agent and
    the swarm forms integrate the same ODE exactly), for quaternions off the unit sphere too."""
    rng = np.random.default_rng(7)
    for n in (2, 5, 17, 64):
        x = rng.standard_normal((n, 7))
        xi = rng.standard_normal((n, 6))
        poses = poses_from_kinematic_state(x)
        dx = kinematic_state_derivative(x, xi, 0.8, poses)
        for i in range(n):
            one = poses_from_kinematic_state(x[i : i + 1])
            np.testing.assert_array_equal(one[0], poses[i])
            np.testing.assert_array_equal(
                kinematic_state_derivative(x[i : i + 1], xi[i : i + 1], 0.8, one)[0], dx[i]
            )
        # Without the cached poses, the same numbers.
        np.testing.assert_array_equal(kinematic_state_derivative(x, xi, 0.8), dx)


def test_batched_kinematics_against_lie_and_scipy():
    rng = np.random.default_rng(8)
    n = 50
    x = rng.standard_normal((n, 7))  # |q| != 1: R(q / |q|)
    xi = rng.standard_normal((n, 6))
    poses = poses_from_kinematic_state(x)
    R = lie.quaternion_to_rotation(x[:, :4])
    np.testing.assert_allclose(poses[:, :9].reshape(n, 3, 3), R, rtol=0, atol=2e-15)
    scipy_R = Rotation.from_quat(np.roll(x[:, :4], -1, axis=1)).as_matrix()
    np.testing.assert_allclose(poses[:, :9].reshape(n, 3, 3), scipy_R, rtol=0, atol=2e-15)
    np.testing.assert_array_equal(poses[:, 9:], x[:, 4:])
    dx = kinematic_state_derivative(x, xi, 0.5)
    q = x[:, :4]
    omega = np.concatenate([np.zeros((n, 1)), xi[:, :3]], axis=1)
    expected_q_dot = (
        0.5 * lie.quaternion_multiply(q, omega)
        + 0.5 * (1.0 - (q * q).sum(axis=1, keepdims=True)) * q
    )
    np.testing.assert_allclose(dx[:, :4], expected_q_dot, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dx[:, 4:], (R @ xi[:, 3:, None])[..., 0], rtol=0, atol=1e-14)
    # norm_stabilization = 0 drops exactly the radial term
    dx0 = kinematic_state_derivative(x, xi, 0.0)
    np.testing.assert_allclose(dx0[:, :4], 0.5 * lie.quaternion_multiply(q, omega), atol=1e-14)


def test_agent_uses_the_shared_kinematics():
    """The block's derivative and pose are the shared functions' (bit for bit)."""
    rng = np.random.default_rng(9)
    dut = KinematicAgent(norm_stabilization=0.7)
    context = dut.CreateDefaultContext()
    x = rng.standard_normal(7)
    xi = rng.standard_normal(6)
    context.SetContinuousState(x)
    dut.get_twist_input_port().FixValue(context, xi)
    pose = poses_from_kinematic_state(x[None])
    np.testing.assert_array_equal(dut.get_pose_output_port().Eval(context), pose[0])
    np.testing.assert_array_equal(
        dut.EvalTimeDerivatives(context).CopyToVector(),
        kinematic_state_derivative(x[None], xi[None], 0.7)[0],
    )
    np.testing.assert_array_equal(dut.GetPose(context), layout.unpack_poses(pose[0], 1)[0])


def test_scalar_conversion_to_autodiff_matches_the_float_agent():
    """KinematicAgent is a TemplateSystem: ToAutoDiffXd gives KinematicAgent_[AutoDiffXd] with
    the float values bit for bit and derivatives equal to central differences."""
    rng = np.random.default_rng(7)
    agent = KinematicAgent(initial_pose=random_pose(rng), norm_stabilization=0.5)
    assert isinstance(agent, KinematicAgent_[float])
    ad = check_scalar_conversion(agent, [rng.standard_normal(6)])
    assert isinstance(ad, KinematicAgent_[AutoDiffXd])
    assert ad.get_input_port(0).get_name() == "twist"
