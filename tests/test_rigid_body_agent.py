"""Tests of RigidBodyAgent: the rigid-body dynamics (16) with a quaternion state.

Independent references: a Drake MultibodyPlant free body (set up here directly with
pydrake, not through drake_consensus.systems.multibody_agents), the conservation laws of the
free rigid body, and the stability of spin about the major and minor principal axes.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput
from scalar_conversion import AutoDiffXd, check_scalar_conversion

from drake_consensus.lie import hat, make_pose, quaternion_to_rotation, so3_angle, so3_exp
from drake_consensus.systems.rigid_body_agent import RigidBodyAgent, RigidBodyAgent_

J_TEST = np.array([[2.0, 0.1, -0.2], [0.1, 3.0, 0.3], [-0.2, 0.3, 4.0]])
M_TEST = 1.7


def _tau(t):
    return np.array([0.3 * np.sin(t), 0.2 * np.cos(2.0 * t), 0.1 + 0.05 * t])


def _f(t):
    return np.array([np.cos(t), 0.5 * np.sin(3.0 * t), -0.2])


class _TimeWrench(LeafSystem):
    """Outputs the body wrench [tau(t); f(t)] (a function of time only)."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort(
            "wrench",
            6,
            lambda c, o: o.SetFromVector(np.concatenate([_tau(c.get_time()), _f(c.get_time())])),
            prerequisites_of_calc={self.time_ticket()},
        )


class _WorldWrench(LeafSystem):
    """The same body wrench, rotated to the world frame for a MultibodyPlant body (oracle)."""

    def __init__(self, body_index):
        super().__init__()
        self._b = body_index
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self.DeclareAbstractOutputPort(
            "forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._Calc
        )

    def _Calc(self, context, output):
        R = self._poses.Eval(context)[int(self._b)].rotation().matrix()
        t = context.get_time()
        F = ExternallyAppliedSpatialForce()
        F.body_index = self._b
        F.p_BoBq_B = np.zeros(3)
        F.F_Bq_W = SpatialForce(tau=R @ _tau(t), f=R @ _f(t))
        output.set_value([F])


def _accurate(simulator, accuracy=1e-12):
    """RK5 with error control (the oracle comparison's error scales linearly with accuracy:
    1e-11 -> 6e-9, 1e-12 -> 7e-10, 1e-13 -> 8e-11 after 10 s)."""
    config = SimulatorConfig(
        integration_scheme="runge_kutta5", accuracy=accuracy, max_step_size=0.1
    )
    ApplySimulatorConfig(config, simulator)


def _initial():
    R0 = so3_exp([0.4, -1.1, 0.7])
    return make_pose(R0, [0.5, -0.2, 1.0]), np.array([0.3, -0.5, 0.9, 0.2, 0.1, -0.4])


def _simulate_agent(T_final, G0, xi0, wrench=True, period=0.5, accuracy=1e-12):
    builder = DiagramBuilder()
    agent = builder.AddSystem(
        RigidBodyAgent(inertia=J_TEST, mass=M_TEST, initial_pose=G0, initial_velocity=xi0)
    )
    if wrench:
        source = builder.AddSystem(_TimeWrench())
        builder.Connect(source.get_output_port(0), agent.get_wrench_input_port())
    pose_log = LogVectorOutput(agent.get_pose_output_port(), builder, publish_period=period)
    vel_log = LogVectorOutput(agent.get_velocity_output_port(), builder, publish_period=period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    if not wrench:
        agent.get_wrench_input_port().FixValue(
            agent.GetMyMutableContextFromRoot(context), np.zeros(6)
        )
    simulator = Simulator(diagram, context)
    _accurate(simulator, accuracy)
    simulator.AdvanceTo(T_final + 1e-9)
    poses = pose_log.FindLog(context).data().T.copy()
    velocities = vel_log.FindLog(context).data().T.copy()
    return poses, velocities


def _simulate_plant(T_final, G0, xi0, period=0.5, accuracy=1e-12):
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    J = J_TEST
    inertia = RotationalInertia(J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])
    body = plant.AddRigidBody(
        "body", SpatialInertia.MakeFromCentralInertia(M_TEST, np.zeros(3), inertia)
    )
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    wrench = builder.AddSystem(_WorldWrench(body.index()))
    builder.Connect(plant.get_body_poses_output_port(), wrench.get_input_port(0))
    builder.Connect(wrench.get_output_port(0), plant.get_applied_spatial_force_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, publish_period=period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    R0 = G0[:3, :3]
    plant.SetFreeBodyPose(pc, body, RigidTransform(RotationMatrix(R0), G0[:3, 3]))
    plant.SetFreeBodySpatialVelocity(pc, body, SpatialVelocity(w=R0 @ xi0[:3], v=R0 @ xi0[3:]))
    simulator = Simulator(diagram, context)
    _accurate(simulator, accuracy)
    simulator.AdvanceTo(T_final + 1e-9)
    x = state_log.FindLog(context).data().T.copy()  # [qw qx qy qz px py pz | w_W v_W]
    q = x[:, :4] / np.linalg.norm(x[:, :4], axis=1, keepdims=True)
    R = np.array([RotationMatrix(_quat(qk)).matrix() for qk in q])
    w_B = np.einsum("kji,kj->ki", R, x[:, 7:10])
    v_B = np.einsum("kji,kj->ki", R, x[:, 10:13])
    return R, x[:, 4:7], np.concatenate([w_B, v_B], axis=1)


def _quat(q):
    return Quaternion(q)


@pytest.mark.slow
def test_agrees_with_multibody_plant_free_body_over_10_s():
    """Same time-varying body wrench: poses and body velocities agree to 1e-9 over 10 s."""
    G0, xi0 = _initial()
    poses, velocities = _simulate_agent(10.0, G0, xi0, accuracy=1e-13)
    R_ref, T_ref, xi_ref = _simulate_plant(10.0, G0, xi0, accuracy=1e-13)
    assert poses.shape[0] == R_ref.shape[0] == 21
    R = poses[:, :9].reshape(-1, 3, 3)
    rotation_error = so3_angle(np.swapaxes(R, 1, 2) @ R_ref, check=False)
    assert rotation_error.max() < 1e-9, rotation_error.max()
    np.testing.assert_allclose(poses[:, 9:], T_ref, atol=1e-9, rtol=0)
    np.testing.assert_allclose(velocities, xi_ref, atol=1e-9, rtol=0)
    # the motion is non-trivial: the body turned and moved substantially
    assert so3_angle(R[0].T @ R).max() > 1.0 and np.linalg.norm(T_ref[-1] - T_ref[0]) > 1.0


def _energy_momentum(poses, velocities):
    R = poses[:, :9].reshape(-1, 3, 3)
    omega, v = velocities[:, :3], velocities[:, 3:]
    J_omega = omega @ J_TEST.T
    energy = 0.5 * np.einsum("ki,ki->k", omega, J_omega) + 0.5 * M_TEST * np.einsum(
        "ki,ki->k", v, v
    )
    angular_momentum_W = np.einsum("kij,kj->ki", R, J_omega)
    linear_momentum_W = M_TEST * np.einsum("kij,kj->ki", R, v)
    return energy, angular_momentum_W, linear_momentum_W, np.linalg.norm(J_omega, axis=1)


def test_zero_input_conserves_energy_and_momenta():
    G0, xi0 = _initial()
    poses, velocities = _simulate_agent(10.0, G0, xi0, wrench=False)
    energy, H_W, p_W, H_norm = _energy_momentum(poses, velocities)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-10)
    np.testing.assert_allclose(H_W, np.tile(H_W[0], (len(H_W), 1)), atol=1e-10)
    np.testing.assert_allclose(p_W, np.tile(p_W[0], (len(p_W), 1)), atol=1e-10)
    np.testing.assert_allclose(H_norm, H_norm[0], rtol=1e-10)  # Euler: |J omega| constant
    # the centre of mass moves on a straight line with the world velocity R0 v0
    t = 0.5 * np.arange(len(poses))
    expected = G0[:3, 3] + np.outer(t, G0[:3, :3] @ xi0[3:])
    np.testing.assert_allclose(poses[:, 9:], expected, atol=1e-9)
    # and the body really tumbles (omega is not constant in the body frame)
    assert np.ptp(velocities[:, :3], axis=0).max() > 0.1


@pytest.mark.slow
@pytest.mark.parametrize(
    ("axis", "stable"), [(0, True), (2, True), (1, False)], ids=["minor", "major", "intermediate"]
)
def test_torque_free_spin_about_principal_axes(axis, stable):
    """Spin about the minor/major axis stays close to it; about the intermediate it flips."""
    global J_TEST
    saved = J_TEST
    J_TEST = np.diag([1.0, 2.0, 3.0])
    try:
        omega0 = np.full(3, 1e-3)
        omega0[axis] = 2.0
        poses, velocities = _simulate_agent(
            20.0, np.eye(4), np.concatenate([omega0, np.zeros(3)]), wrench=False, period=0.1
        )
        energy, _, _, H_norm = _energy_momentum(poses, velocities)
        np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
        np.testing.assert_allclose(H_norm, H_norm[0], rtol=1e-9)
        deviation = np.abs(velocities[:, axis] - 2.0).max()
        if stable:
            assert deviation < 1e-2, deviation
        else:
            assert velocities[:, axis].min() < -1.0, velocities[:, axis].min()  # it flipped
    finally:
        J_TEST = saved


def test_ports_feedthrough_and_derivatives():
    G0, xi0 = _initial()
    dut = RigidBodyAgent(inertia=J_TEST, mass=M_TEST, initial_pose=G0, initial_velocity=xi0)
    assert dut.num_input_ports() == 1 and dut.num_output_ports() == 2
    assert dut.get_input_port(0).get_name() == "wrench" and dut.get_input_port(0).size() == 6
    assert [dut.get_output_port(k).get_name() for k in range(2)] == ["pose", "velocity"]
    assert [dut.get_output_port(k).size() for k in range(2)] == [12, 6]
    assert not dut.HasDirectFeedthrough(0, 0) and not dut.HasDirectFeedthrough(0, 1)
    context = dut.CreateDefaultContext()
    wrench = np.array([0.2, -0.1, 0.4, 1.0, 2.0, -0.5])
    dut.get_wrench_input_port().FixValue(context, wrench)
    pose = dut.get_pose_output_port().Eval(context)
    np.testing.assert_allclose(pose[:9].reshape(3, 3), G0[:3, :3], atol=1e-15)
    np.testing.assert_allclose(pose[9:], G0[:3, 3])
    np.testing.assert_allclose(dut.get_velocity_output_port().Eval(context), xi0)
    xdot = dut.EvalTimeDerivatives(context).CopyToVector()
    omega, v = xi0[:3], xi0[3:]
    np.testing.assert_allclose(
        J_TEST @ xdot[4:7], -np.cross(omega, J_TEST @ omega) + wrench[:3], atol=1e-14
    )
    np.testing.assert_allclose(xdot[7:10], G0[:3, :3] @ v, atol=1e-15)
    np.testing.assert_allclose(xdot[10:13], wrench[3:] / M_TEST - np.cross(omega, v), atol=1e-15)
    # dR/dt = R omega^ through the quaternion: compare with a finite step of the quaternion
    h = 1e-7
    q = context.get_continuous_state_vector().CopyToVector()[:4]
    R_dot = (
        quaternion_to_rotation(q + h * xdot[:4]) - quaternion_to_rotation(q - h * xdot[:4])
    ) / (2 * h)
    np.testing.assert_allclose(R_dot, G0[:3, :3] @ hat(omega), atol=1e-7)


def test_quaternion_norm_drift_is_damped_without_changing_the_rotation():
    G0, xi0 = _initial()
    runs = []
    for scale in [1.0, 1.2]:
        dut = RigidBodyAgent(inertia=J_TEST, mass=M_TEST, initial_pose=G0, initial_velocity=xi0)
        context = dut.CreateDefaultContext()
        dut.get_wrench_input_port().FixValue(context, np.zeros(6))
        x = context.get_continuous_state_vector().CopyToVector()
        x[:4] *= scale
        context.SetContinuousState(x)
        simulator = Simulator(dut, context)
        _accurate(simulator)
        simulator.AdvanceTo(8.0)
        runs.append(
            (
                np.linalg.norm(context.get_continuous_state_vector().CopyToVector()[:4]),
                dut.GetPose(context),
                dut.GetVelocity(context),
            )
        )
    assert abs(runs[0][0] - 1.0) < 1e-10
    assert abs(runs[1][0] - 1.0) < 1e-5  # 0.2 -> 1e-5 at rate ~2 lambda
    np.testing.assert_allclose(runs[1][1], runs[0][1], atol=1e-8)
    np.testing.assert_allclose(runs[1][2], runs[0][2], atol=1e-8)
    R = runs[1][1][:3, :3]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-14


def test_set_pose_and_velocity():
    dut = RigidBodyAgent(inertia=np.eye(3), mass=1.0)
    context = dut.CreateDefaultContext()
    G0, xi0 = _initial()
    dut.SetPoseAndVelocity(context, G0, xi0)
    np.testing.assert_allclose(dut.GetPose(context), G0, atol=1e-15)
    np.testing.assert_allclose(dut.GetVelocity(context), xi0)


def test_bad_input_raises():
    with pytest.raises(ValueError, match=r"inertia must be positive definite"):
        RigidBodyAgent(inertia=np.diag([1.0, 0.0, 1.0]), mass=1.0)
    with pytest.raises(ValueError, match=r"inertia must be a symmetric matrix"):
        RigidBodyAgent(inertia=[[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], mass=1.0)
    with pytest.raises(ValueError, match=r"inertia must have shape \(3, 3\)"):
        RigidBodyAgent(inertia=np.eye(2), mass=1.0)
    with pytest.raises(ValueError, match=r"mass must be positive, got -1.0"):
        RigidBodyAgent(inertia=np.eye(3), mass=-1.0)
    with pytest.raises(ValueError, match=r"initial_pose must have shape \(4, 4\)"):
        RigidBodyAgent(inertia=np.eye(3), mass=1.0, initial_pose=np.tile(np.eye(4), (2, 1, 1)))
    with pytest.raises(ValueError, match="not a rotation matrix"):
        RigidBodyAgent(inertia=np.eye(3), mass=1.0, initial_pose=np.diag([1.1, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match=r"initial_velocity must have shape \(6,\)"):
        RigidBodyAgent(inertia=np.eye(3), mass=1.0, initial_velocity=np.zeros(3))
    with pytest.raises(ValueError, match="norm_stabilization must be a finite non-negative"):
        RigidBodyAgent(inertia=np.eye(3), mass=1.0, norm_stabilization=-1.0)


def test_scalar_conversion_to_autodiff_matches_the_float_body():
    """RigidBodyAgent_[AutoDiffXd]: the float derivatives, and d/dx, d/dwrench of (16) equal to
    central differences (at a non-trivial state, both outputs)."""
    rng = np.random.default_rng(3)
    M = rng.standard_normal((3, 3))
    body = RigidBodyAgent(
        inertia=M @ M.T + np.eye(3),
        mass=1.7,
        initial_pose=make_pose(so3_exp(rng.standard_normal(3)), rng.standard_normal(3)),
        initial_velocity=rng.standard_normal(6),
    )
    wrench = [rng.standard_normal(6)]
    ad = check_scalar_conversion(body, wrench, output_index=0)
    check_scalar_conversion(body, wrench, output_index=1)
    assert isinstance(ad, RigidBodyAgent_[AutoDiffXd])
    assert ad.mass == body.mass and np.array_equal(ad.inertia, body.inertia)
