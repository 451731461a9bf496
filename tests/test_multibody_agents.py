"""Tests of the MultibodyPlant form of the agents and its bus adapters."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput

from drake_consensus.build import build_diagram
from drake_consensus.builders import (
    AddMultibodyAgents,
    AddPoseBus,
    AddRigidBodyAgents,
    AddVelocityBus,
)
from drake_consensus.layout import pack_poses, unpack_poses
from drake_consensus.lie import make_pose, random_rotations, so3_angle
from drake_consensus.scenario import ScenarioWarning, load_scenario
from drake_consensus.simulation import simulate
from drake_consensus.systems.multibody_agents import (
    BodyWrenchToSpatialForces,
    check_physical_inertia,
)

N = 3


def _agents_data(seed=0):
    rng = np.random.default_rng(seed)
    # physical inertias: rotated diagonal matrices satisfying the triangle inequality
    R = random_rotations(N, rng)
    d = rng.uniform(1.0, 2.0, (N, 3))
    J = R @ (d[:, :, None] * np.eye(3)) @ np.swapaxes(R, 1, 2)
    m = rng.uniform(0.5, 2.0, N)
    G0 = make_pose(random_rotations(N, rng), rng.uniform(-1, 1, (N, 3)))
    xi0 = rng.standard_normal((N, 6))
    return J, m, G0, xi0


class _TimeWrenches(LeafSystem):
    """A time-varying body-wrench bus (6 N), different for every agent."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort(
            "wrenches", 6 * N, self._Calc, prerequisites_of_calc={self.time_ticket()}
        )

    def _Calc(self, context, output):
        t = context.get_time()
        k = np.arange(1, N + 1)[:, None]
        w = np.concatenate(
            [0.3 * np.sin(k * t + np.arange(3)), 0.5 * np.cos(0.7 * k * t + np.arange(3))], axis=1
        )
        output.SetFromVector(w.ravel())


def _accurate(simulator, accuracy=1e-12):
    config = SimulatorConfig(
        integration_scheme="runge_kutta5", accuracy=accuracy, max_step_size=0.1
    )
    ApplySimulatorConfig(config, simulator)


def _run_open_loop(plant, T=5.0):
    J, m, G0, xi0 = _agents_data()
    builder = DiagramBuilder()
    source = builder.AddSystem(_TimeWrenches())
    if plant == "multibody":
        agents = AddMultibodyAgents(
            builder=builder, inertias=J, masses=m, initial_poses=G0, initial_velocities=xi0
        )
        builder.Connect(source.get_output_port(0), agents.get_wrenches_input_port())
        poses, velocities = agents.get_poses_output_port(), agents.get_velocities_output_port()
    else:
        bodies = AddRigidBodyAgents(
            builder=builder, inertias=J, masses=m, initial_poses=G0, initial_velocities=xi0
        )
        demux = builder.AddSystem(Demultiplexer([6] * N))
        builder.Connect(source.get_output_port(0), demux.get_input_port(0))
        for i, body in enumerate(bodies):
            builder.Connect(demux.get_output_port(i), body.get_wrench_input_port())
        poses = AddPoseBus(builder=builder, agents=bodies).get_output_port(0)
        velocities = AddVelocityBus(builder=builder, agents=bodies).get_output_port(0)
    pose_log = LogVectorOutput(poses, builder, publish_period=0.5)
    vel_log = LogVectorOutput(velocities, builder, publish_period=0.5)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    if plant == "multibody":
        agents.SetInitialState(context)
    simulator = Simulator(diagram, context)
    _accurate(simulator)
    simulator.AdvanceTo(T + 1e-9)
    P = pose_log.FindLog(context).data().T.copy()
    V = vel_log.FindLog(context).data().T.copy()
    return unpack_poses(P.ravel(), P.size // 12).reshape(-1, N, 4, 4), V.reshape(-1, N, 6)


@pytest.mark.slow
def test_multibody_agents_match_rigid_body_agents_under_time_varying_wrenches():
    G_mb, xi_mb = _run_open_loop("multibody")
    G_rb, xi_rb = _run_open_loop("rigid_body")
    _, _, G0, xi0 = _agents_data()
    np.testing.assert_allclose(G_mb[0], G0, atol=1e-12)
    np.testing.assert_allclose(xi_mb[0], xi0, atol=1e-12)
    R_err = so3_angle(np.swapaxes(G_mb[..., :3, :3], -1, -2) @ G_rb[..., :3, :3], check=False)
    assert R_err.max() < 1e-9, R_err.max()
    np.testing.assert_allclose(G_mb[..., :3, 3], G_rb[..., :3, 3], atol=1e-9, rtol=0)
    np.testing.assert_allclose(xi_mb, xi_rb, atol=1e-9, rtol=0)


def test_state_adapter_and_initial_state():
    J, m, G0, xi0 = _agents_data(1)
    builder = DiagramBuilder()
    agents = AddMultibodyAgents(
        builder=builder, inertias=J, masses=m, initial_poses=G0, initial_velocities=xi0
    )
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    poses = agents.get_poses_output_port()
    velocities = agents.get_velocities_output_port()
    agents.get_wrenches_input_port().FixValue(
        agents.wrench_converter.GetMyMutableContextFromRoot(context), np.zeros(6 * N)
    )
    # default context: the default poses, zero velocities (a plant has no default velocities)
    np.testing.assert_allclose(
        poses.Eval(agents.state_adapter.GetMyContextFromRoot(context)), pack_poses(G0), atol=1e-12
    )
    agents.SetInitialState(context)
    adapter_context = agents.state_adapter.GetMyContextFromRoot(context)
    np.testing.assert_allclose(poses.Eval(adapter_context), pack_poses(G0), atol=1e-12)
    np.testing.assert_allclose(velocities.Eval(adapter_context), xi0.ravel(), atol=1e-12)
    # the plant's own world-frame spatial velocity is R_i [omega_i; v_i]
    plant_context = agents.plant.GetMyContextFromRoot(context)
    for i, body in enumerate(agents.bodies):
        V = agents.plant.EvalBodySpatialVelocityInWorld(plant_context, body)
        np.testing.assert_allclose(V.rotational(), G0[i, :3, :3] @ xi0[i, :3], atol=1e-12)
        np.testing.assert_allclose(V.translational(), G0[i, :3, :3] @ xi0[i, 3:], atol=1e-12)


def test_wrench_converter_rotates_to_the_world_frame():
    rng = np.random.default_rng(2)
    G = make_pose(random_rotations(N, rng), rng.standard_normal((N, 3)))
    wrench = rng.standard_normal((N, 6))
    dut = BodyWrenchToSpatialForces(body_indices=[5, 7, 9])
    context = dut.CreateDefaultContext()
    dut.get_wrenches_input_port().FixValue(context, wrench.ravel())
    dut.get_poses_input_port().FixValue(context, pack_poses(G))
    forces = dut.get_spatial_forces_output_port().Eval(context)
    assert [int(F.body_index) for F in forces] == [5, 7, 9]
    for i, F in enumerate(forces):
        np.testing.assert_allclose(F.p_BoBq_B, 0.0)
        np.testing.assert_allclose(F.F_Bq_W.rotational(), G[i, :3, :3] @ wrench[i, :3], atol=1e-14)
        np.testing.assert_allclose(
            F.F_Bq_W.translational(), G[i, :3, :3] @ wrench[i, 3:], atol=1e-14
        )


@pytest.mark.slow
@pytest.mark.parametrize("rotation", [pytest.param("absolute", marks=pytest.mark.slow), "relative"])
def test_closed_loop_is_the_same_on_both_plants(rotation):
    """build_diagram's two dynamic plants: same closed loop (Haar rotations, per-agent physical
    non-diagonal inertias and masses, Gaussian initial velocities)."""
    J, m, _, _ = _agents_data(3)
    out = {}
    for plant in ["rigid_body", "multibody"]:
        overrides = {
            "num_agents": N,
            "level": "dynamic",
            "seed": 3,
            "horizon": 3.0,
            "log_period": 0.25,
            "initial.rotations": "haar",
            "initial.translations": "unit_cube",
            "initial.angular_velocities": "gaussian",
            "initial.linear_velocities": "gaussian",
            "initial.angular_velocity_scale": 0.3,
            "initial.linear_velocity_scale": 0.3,
            "integrator.scheme": "runge_kutta5",
            "integrator.accuracy": 1e-9,
            "dynamic.law.rotation": rotation,
            "dynamic.inertias": J,
            "dynamic.masses": m,
            "dynamic.plant": plant,
        }
        with warnings.catch_warnings():
            # Haar rotations: outside the region of Proposition 26
            warnings.simplefilter("ignore", ScenarioWarning)
            built = build_diagram(load_scenario("", overrides))
        assert isinstance(built.handles["agents"], list) == (plant == "rigid_body")
        out[plant] = simulate(built)
    rigid_body, multibody = out["rigid_body"], out["multibody"]
    assert len(rigid_body.times) == 13
    assert np.abs(rigid_body.velocities[0]).max() > 0.1  # the velocity path is exercised
    np.testing.assert_allclose(multibody.poses, rigid_body.poses, atol=1e-6)
    np.testing.assert_allclose(multibody.velocities, rigid_body.velocities, atol=1e-6)
    assert np.abs(rigid_body.poses[-1] - rigid_body.poses[0]).max() > 0.1  # it moved


def test_bad_input_raises():
    J, m, G0, xi0 = _agents_data()
    with pytest.raises(ValueError, match=r"inertias\[1\] is not the inertia of a rigid body"):
        check_physical_inertia(np.stack([np.eye(3), np.diag([1.0, 1.0, 3.0])]), 2)
    builder = DiagramBuilder()
    bad = J.copy()
    bad[2] = np.diag([1.0, 1.0, 2.5])
    with pytest.raises(ValueError, match="triangle inequality"):
        AddMultibodyAgents(builder=builder, inertias=bad, masses=m, initial_poses=G0)
    bad[2] = -np.eye(3)
    with pytest.raises(ValueError, match=r"inertias\[2\] must be positive definite"):
        AddMultibodyAgents(builder=builder, inertias=bad, masses=m, initial_poses=G0)
    with pytest.raises(ValueError, match=r"masses\[0\] must be positive"):
        AddMultibodyAgents(builder=builder, inertias=J, masses=-m, initial_poses=G0)
    with pytest.raises(ValueError, match=r"initial_velocities must have shape \(3, 6\)"):
        AddMultibodyAgents(
            builder=builder, inertias=J, masses=m, initial_poses=G0, initial_velocities=xi0[:2]
        )
    with pytest.raises(ValueError, match="cannot infer the number of agents"):
        AddMultibodyAgents(builder=builder, inertias=np.eye(3), masses=1.0)
