"""Tests of TorqueForceController: a thin adapter over dynamic_laws.dynamic_wrench."""

from __future__ import annotations

import numpy as np
import pytest
from scalar_conversion import AutoDiffXd, check_scalar_conversion

from drake_consensus.dynamic_laws import DynamicLawSpec, dynamic_wrench
from drake_consensus.graphs import random_quasi_strongly_connected
from drake_consensus.layout import pack_poses
from drake_consensus.lie import make_pose, random_rotations
from drake_consensus.systems.torque_force_controller import (
    TorqueForceController,
    TorqueForceController_,
)


def _data(n=5, seed=0):
    rng = np.random.default_rng(seed)
    A = random_quasi_strongly_connected(n, rng)
    G = make_pose(random_rotations(n, rng, max_angle=1.2), rng.uniform(-1, 1, (n, 3)))
    xi = rng.standard_normal((n, 6))
    M = rng.standard_normal((n, 3, 3))
    J = M @ np.swapaxes(M, 1, 2) + np.eye(3)
    m = rng.uniform(0.5, 2.0, n)
    G_star = make_pose(random_rotations(n, rng), rng.uniform(-2, 2, (n, 3)))
    return A, G, xi, J, m, G_star, rng


def _eval(dut, G, xi):
    context = dut.CreateDefaultContext()
    dut.get_input_port(0).FixValue(context, pack_poses(G))
    dut.get_input_port(1).FixValue(context, xi.ravel())
    return dut.get_output_port(0).Eval(context)


@pytest.mark.parametrize("formation", [False, True])
@pytest.mark.parametrize(
    "law",
    [
        DynamicLawSpec(),
        DynamicLawSpec(rotation="relative", representation="sin", rotation_gain=2.0),
        DynamicLawSpec(rotation="relative", representation="modified_rodrigues"),
        DynamicLawSpec(rotation="none", translation="force", translation_gain=0.5),
        DynamicLawSpec(rotation="absolute", translation="none"),
    ],
    ids=["18+20", "19sin+20", "19mrp+20", "none+20", "18+none"],
)
def test_output_is_the_own_row_of_dynamic_wrench(law, formation):
    A, G, xi, J, m, G_star, _ = _data()
    G_star = G_star if formation else None
    expected = dynamic_wrench(law, G, xi[:, :3], xi[:, 3:], A, J, m, G_star)
    for i in range(5):
        dut = TorqueForceController(
            agent_index=i,
            num_agents=5,
            law=law,
            inertia=J,
            mass=m,
            adjacency=A,
            formation=G_star,
        )
        np.testing.assert_allclose(_eval(dut, G, xi), expected[i], atol=1e-12)


def test_reads_only_its_neighbours():
    A, G, xi, J, m, G_star, rng = _data(n=6, seed=1)
    A[0] = 0.0
    A[0, [0, 2]] = [1.0, 2.0]  # agent 0 listens to agent 2 only
    for formation in [None, G_star]:
        dut = TorqueForceController(
            agent_index=0,
            num_agents=6,
            law=DynamicLawSpec(rotation="absolute"),
            inertia=J[0],
            mass=m[0],
            adjacency=A,
            formation=formation,
        )
        np.testing.assert_array_equal(dut.neighbours, [0, 2])
        before = _eval(dut, G, xi)
        G2, xi2 = G.copy(), xi.copy()
        others = [1, 3, 4, 5]
        G2[others] = make_pose(random_rotations(4, rng), rng.standard_normal((4, 3)))
        xi2[others] = rng.standard_normal((4, 6))
        np.testing.assert_array_equal(_eval(dut, G2, xi2), before)
        xi2[2, 0] += 0.1
        assert np.abs(_eval(dut, G2, xi2) - before).max() > 1e-3


def test_ports_and_feedthrough():
    A, *_ = _data(n=3)
    dut = TorqueForceController(
        agent_index=1, num_agents=3, law=DynamicLawSpec(), inertia=np.eye(3), mass=1.0, adjacency=A
    )
    assert [dut.get_input_port(k).get_name() for k in range(2)] == ["poses", "velocities"]
    assert [dut.get_input_port(k).size() for k in range(2)] == [36, 18]
    assert dut.get_output_port(0).get_name() == "wrench" and dut.get_output_port(0).size() == 6
    assert dut.HasDirectFeedthrough(0, 0) and dut.HasDirectFeedthrough(1, 0)


def test_bad_input_raises():
    A, *_ = _data(n=3)
    ok = dict(
        agent_index=0, num_agents=3, law=DynamicLawSpec(), inertia=np.eye(3), mass=1.0, adjacency=A
    )
    cases = [
        (dict(agent_index=3), r"agent_index must be an integer in \[0, 3\), got 3"),
        (dict(agent_index=1.0), r"agent_index must be an integer in \[0, 3\), got 1.0"),
        (dict(agent_index=True), r"agent_index must be an integer in \[0, 3\), got True"),
        (dict(num_agents=0), "num_agents must be an integer >= 1, got 0"),
        (dict(law="absolute"), r"law must be a dynamic_laws\.DynamicLawSpec, got str"),
        (dict(law=DynamicLawSpec(rotation_gain=0.0)), r"DynamicLawSpec\.rotation_gain must be"),
        (dict(inertia=-np.eye(3)), "must be positive definite"),
        (dict(inertia=np.eye(4)), r"inertia must have shape \(3, 3\) or \(3, 3, 3\)"),
        (dict(mass=0.0), "must be positive, got 0.0"),
        (dict(adjacency=np.ones((4, 4))), r"must have shape \(3, 3\) for 3 agents"),
        (dict(adjacency=np.ones((3, 3)) - np.eye(3)), "self-loops"),
        (
            dict(formation=np.tile(np.eye(4), (2, 1, 1))),
            r"formation must have shape \(num_agents, 4, 4\) = \(3, 4, 4\)",
        ),
    ]
    for change, match in cases:
        with pytest.raises(ValueError, match=match):
            TorqueForceController(**{**ok, **change})


def test_port_accessors_and_documented_ports():
    A, _, _, J, m, _, _ = _data(n=4)
    dut = TorqueForceController(
        agent_index=2, num_agents=4, law=DynamicLawSpec(), inertia=J, mass=m, adjacency=A
    )
    assert dut.get_poses_input_port().get_name() == "poses"
    assert dut.get_poses_input_port().size() == 12 * 4
    assert dut.get_velocities_input_port().get_name() == "velocities"
    assert dut.get_velocities_input_port().size() == 6 * 4
    assert dut.get_wrench_output_port().get_name() == "wrench"
    assert dut.get_wrench_output_port().size() == 6
    assert dut.agent_index == 2 and dut.num_agents == 4 and dut.law == DynamicLawSpec()
    np.testing.assert_array_equal(dut.neighbours, np.flatnonzero(A[2]))
    # the ports the docstring's pydrake_system block lists are the declared ones, in order
    block = TorqueForceController.__doc__.split(".. pydrake_system::")[1].split("\n\n")[1]
    documented = [line.strip()[2:] for line in block.splitlines() if line.strip().startswith("- ")]
    declared = [dut.get_input_port(k).get_name() for k in range(dut.num_input_ports())]
    declared += [dut.get_output_port(k).get_name() for k in range(dut.num_output_ports())]
    assert documented == declared


def test_reads_only_the_neighbours():
    A, G, xi, J, m, G_star, _ = _data(n=5, seed=3)
    A = np.eye(5)
    A[1, [0, 3]] = [0.5, 2.0]  # agent 1 listens to 0 and 3 only
    law = DynamicLawSpec(rotation="relative")
    expected = dynamic_wrench(law, G, xi[:, :3], xi[:, 3:], A, J, m, G_star)[1]
    dut = TorqueForceController(
        agent_index=1, num_agents=5, law=law, inertia=J, mass=m, adjacency=A, formation=G_star
    )
    bus = pack_poses(G).reshape(5, 12)
    bus[[2, 4]] = np.nan  # non-neighbours: never read
    velocities = xi.copy()
    velocities[[2, 4]] = np.nan
    context = dut.CreateDefaultContext()
    dut.get_poses_input_port().FixValue(context, bus.ravel())
    dut.get_velocities_input_port().FixValue(context, velocities.ravel())
    np.testing.assert_array_equal(dut.get_wrench_output_port().Eval(context), expected)


@pytest.mark.parametrize(
    "law",
    [
        DynamicLawSpec(rotation="absolute"),
        DynamicLawSpec(rotation="relative", representation="axis_angle"),
        DynamicLawSpec(rotation="relative", representation="modified_rodrigues"),
    ],
    ids=lambda spec: spec.describe(),
)
@pytest.mark.parametrize("formation", [False, True])
def test_scalar_conversion_to_autodiff_matches_the_float_controller(law, formation):
    """TorqueForceController_[AutoDiffXd]: the float wrench, and d wrench / d velocities equal to
    central differences (the pose bus entries are rotation matrices: the laws take their
    logarithms, so their derivatives are checked along the agents' states, test_analysis)."""
    A, G, xi, J, m, G_star, _ = _data(n=4, seed=2)
    dut = TorqueForceController(
        agent_index=1,
        num_agents=4,
        law=law,
        inertia=J,
        mass=m,
        adjacency=A,
        formation=G_star if formation else None,
    )
    ad = check_scalar_conversion(dut, [pack_poses(G), xi.ravel()], ports=[1])
    assert isinstance(ad, TorqueForceController_[AutoDiffXd])
    assert ad.agent_index == 1 and np.array_equal(ad.neighbours, dut.neighbours)
