"""Scenario schema: YAML round trip, every error with its key path, independent random streams."""

import dataclasses
import math
import re
import warnings

import numpy as np
import pytest

from drake_consensus import graphs
from drake_consensus.dynamic_laws import INERTIA_SYMMETRY_TOLERANCE
from drake_consensus.laws import LawSpec
from drake_consensus.lie import make_pose, so3_angle
from drake_consensus.scenario import (
    AgentSignal,
    Graph,
    Initial,
    Scenario,
    ScenarioWarning,
    dump_scenario,
    load_scenario,
    realize,
)
from drake_consensus.simulation import simulate


def _quiet_realize(s):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return realize(s)


def test_defaults_validate_and_round_trip():
    s = Scenario()
    assert s.validate() is s
    text = dump_scenario(s)
    assert "publish_every_time_step" not in text  # portable between drake 1.51 and 1.58
    assert dump_scenario(load_scenario(text)) == text


def test_round_trip_with_arrays_and_signals(tmp_path):
    n = 3
    poses = [make_pose(np.eye(3), [i, 0.0, 0.0]) for i in range(n)]
    A = graphs.path_graph(n)
    s = Scenario(
        name="rt",
        num_agents=n,
        seed=7,
        initial=Initial(rotations="explicit", translations="explicit", poses=poses),
        graph=Graph(
            kind="schedule",
            signals=[
                AgentSignal(times=np.array([0.0, 0.5]), rows=np.stack([A[i], np.eye(n)[i]]))
                for i in range(n)
            ],
        ),
    )
    path = tmp_path / "s.yaml"
    dump_scenario(s, path)
    back = load_scenario(path)
    assert dump_scenario(back) == dump_scenario(s)
    np.testing.assert_array_equal(back.initial.poses[2], poses[2])
    r = realize(back)
    np.testing.assert_array_equal(r.initial_poses, np.stack(poses))
    np.testing.assert_array_equal(r.schedule.adjacency_at(0.0), A)
    np.testing.assert_array_equal(r.schedule.adjacency_at(0.5), np.eye(n))


def test_overrides_dotted_and_yaml():
    s = load_scenario(
        "seed: 1", overrides={"seed": 4, "law.kind": "first_relative", "graph.density": 0.25}
    )
    assert (s.seed, s.law.kind, s.graph.density) == (4, "first_relative", 0.25)
    s = load_scenario("seed: 1", overrides="horizon: 3.5")
    assert s.horizon == 3.5
    with pytest.raises(ValueError, match=r"overrides.*unknown key 'law.knd'"):
        load_scenario("seed: 1", overrides={"law.knd": "x"})


@pytest.mark.parametrize(
    "text, match",
    [
        ("sed: 1", r"<text>: unknown key 'sed' \(line 1\); did you mean 'seed'\?"),
        (
            "graph: {kind: rnd}",
            r"graph.kind must be one of \['complete', 'cycle', 'fixed'.*got 'rnd'",
        ),
        ("level: quantum", r"level must be one of \['dynamic', 'kinematic'\], got 'quantum'"),
        ("form: blob", r"form must be one of \['per_agent', 'swarm'\], got 'blob'"),
        ("horizon: -1.0", r"horizon must be a finite positive number, got -1.0"),
        ("horizon: .nan", r"horizon must be a finite positive number, got nan"),
        ("log_period: 0.0", r"log_period must be a finite positive number, got 0.0"),
        ("horizon: 1.0\nlog_period: 2.0", r"log_period must be <= horizon = 1, got 2.0"),
        ("seed: -3", r"seed must be an integer >= 0, got -3"),
        ("seed: abc", r"<text>: invalid scenario: invalid literal for int"),
        ("seed: 1.5", r"<text>: invalid scenario: .*int"),
        ("num_agents: 0", r"num_agents must be an integer >= 1, got 0"),
        (
            "initial: {rotations: ball, max_angle: 4.0}",
            r"initial.max_angle must be <= pi, got 4.0",
        ),
        ("initial: {rotations: explicit}", r"initial.poses must hold 5 poses .*, got 0"),
        (
            "num_agents: 1\ninitial: {rotations: explicit, poses: [[[1, 0], [0, 1]]]}",
            r"initial.poses\[0\] must be a 4x4 homogeneous matrix, got shape \(2, 2\)",
        ),
        (
            "num_agents: 1\ninitial: {translations: explicit, "
            "poses: [[[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]]}",
            r"rotation block of initial.poses\[0\] is not a rotation matrix",
        ),
        (
            "num_agents: 1\ninitial: {poses: [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]]}",
            r"initial.poses: given, but",
        ),
        ("formation: {kind: explicit}", r"formation.poses must hold 5 poses"),
        (
            "formation: {kind: circle}",
            r"formation.kind must be one of \['explicit', 'none', 'random'\], got 'circle'",
        ),
        ("law: {kind: third}", r"law.kind must be one of"),
        (
            "law: {kind: second, representation: euler}",
            r"law.representation: unknown representation 'euler'",
        ),
        ("law: {rotation_gain: 0.0}", r"law.rotation_gain must be a finite positive number"),
        ("graph: {kind: fixed}", r"graph.adjacency: required for graph.kind 'fixed'"),
        (
            "num_agents: 2\ngraph: {kind: fixed, adjacency: [[1, 1], [1, 0]]}",
            r"graph.adjacency must have self-loops a_ii > 0 .* graph.adjacency\[1, 1\] = 0.0",
        ),
        (
            "graph: {kind: fixed, adjacency: [[1, 0], [0, 1]]}",
            r"graph.adjacency must have shape \(5, 5\) for 5 agents, got shape \(2, 2\)",
        ),
        (
            "graph: {kind: random, adjacency: [[1]]}",
            r"graph.adjacency: given, but graph.kind is 'random'",
        ),
        ("graph: {kind: random, density: 1.5}", r"graph.density must be <= 1, got 1.5"),
        (
            "graph: {kind: switching_random, switching_period: 0.0}",
            r"graph.switching_period must be a finite positive number, got 0.0",
        ),
        ("graph: {kind: schedule}", r"graph: kind 'schedule' needs exactly one of"),
        (
            "graph: {kind: cycle, weight: -1.0}",
            r"graph.weight must be a finite positive number, got -1.0",
        ),
        (
            "measurement: {noise: gaussian}",
            r"measurement.noise must be one of \['additive', 'none', 'on_manifold'\]",
        ),
        (
            "measurement: {noise: additive}",
            r"measurement.noise: 'additive' needs sampled measurements",
        ),
        (
            "measurement: {sampling_period: -0.1}",
            r"measurement.sampling_period must be a finite non-negative number, got -0.1",
        ),
        ("measurement: {exact_sampled_agents: true}", r"measurement.exact_sampled_agents: needs"),
        (
            "integrator: {scheme: rk4}",
            r"integrator.scheme must be one of \[.*runge_kutta3.*\], got 'rk4'",
        ),
        (
            "integrator: {max_step: 0.0}",
            r"integrator.max_step must be a finite positive number, got 0.0",
        ),
        ("level: dynamic\nform: swarm", r"form: 'swarm' is only available on the kinematic level"),
        (
            "level: dynamic\ngraph: {kind: switching_random}",
            r"graph.kind: 'switching_random' switches",
        ),
        ("level: dynamic\ndynamic: {mass: -1.0}", r"dynamic.mass must be positive, got -1.0"),
        (
            "level: dynamic\ndynamic: {inertia: [[1, 0], [0, 1]]}",
            r"dynamic.inertia must be a \(3, 3\) inertia matrix .* got shape \(2, 2\)",
        ),
        (
            "level: dynamic\ndynamic: {law: {rotation: spin}}",
            r"dynamic.law.rotation must be one of",
        ),
        (
            "level: dynamic\nmeasurement: {sampling_period: 0.1}",
            r"measurement: sampled or noisy .* kinematic",
        ),
        ("seed: [1", r"<text>: invalid scenario: while parsing"),
    ],
)
def test_errors_name_the_key(text, match):
    with pytest.raises(ValueError, match=match):
        load_scenario(text)


def test_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: abc\n")
    with pytest.raises(ValueError, match=r"bad.yaml: invalid scenario"):
        load_scenario(bad)
    with pytest.raises(ValueError, match=r"missing.yaml: scenario file not found"):
        load_scenario(str(tmp_path / "missing.yaml"))
    with pytest.raises(ValueError, match="path_or_text: expected a path"):
        load_scenario(3)


def test_streams_are_independent():
    base = load_scenario(
        "seed: 5\nformation: {kind: random}\nmeasurement: {sampling_period: 0.1, noise: additive}"
    )
    r0 = _quiet_realize(base)
    changes = {
        "law": {"law.kind": "second", "law.rotation": "relative"},
        "noise": {"measurement.magnitude": 0.3, "measurement.noise": "on_manifold"},
        "graph density": {"graph.density": 0.9},
        "formation kind": {"formation.kind": "none"},
    }
    for what, overrides in changes.items():
        r1 = _quiet_realize(load_scenario(dump_scenario(base), overrides))
        np.testing.assert_array_equal(r1.initial_poses, r0.initial_poses, err_msg=what)
        if what != "graph density":
            np.testing.assert_array_equal(r1.initial_adjacency, r0.initial_adjacency, err_msg=what)
        if what != "formation kind":
            np.testing.assert_array_equal(r1.formation, r0.formation, err_msg=what)
        assert r1.noise_seed == r0.noise_seed, what
    other = _quiet_realize(load_scenario(dump_scenario(base), {"seed": 6}))
    assert not np.allclose(other.initial_poses, r0.initial_poses)
    assert other.noise_seed != r0.noise_seed
    again = _quiet_realize(load_scenario(dump_scenario(base)))
    np.testing.assert_array_equal(again.initial_poses, r0.initial_poses)


def test_formation_coordinates_frame():
    """frame: formation_coordinates draws G~(0) like frame: poses draws G(0) (same stream)."""
    text = "seed: 2\nformation: {kind: random}\ninitial: {max_angle: 0.5}"
    r_poses = _quiet_realize(load_scenario(text))
    r_tilde = _quiet_realize(load_scenario(text, {"initial.frame": "formation_coordinates"}))
    np.testing.assert_allclose(r_tilde.formation_coordinates(), r_poses.initial_poses, atol=1e-12)
    np.testing.assert_allclose(
        r_tilde.initial_poses, r_poses.initial_poses @ r_poses.formation, atol=1e-12
    )
    assert so3_angle(r_tilde.formation_coordinates()[:, :3, :3]).max() < 0.5


def test_draws_follow_the_options():
    r = _quiet_realize(
        load_scenario(
            "num_agents: 50\ninitial: {max_angle: 0.3}\nformation: {kind: random, max_angle: 0.2}"
        )
    )
    assert so3_angle(r.initial_poses[:, :3, :3]).max() < 0.3
    assert so3_angle(r.formation[:, :3, :3]).max() < 0.2
    T = r.initial_poses[:, :3, 3]
    assert T.min() >= 0 and T.max() <= 1
    r = realize(
        load_scenario("initial: {rotations: identity, translations: zero}\ngraph: {kind: star}")
    )
    np.testing.assert_array_equal(r.initial_poses, np.tile(np.eye(4), (5, 1, 1)))
    np.testing.assert_array_equal(r.initial_adjacency, graphs.star_graph(5))
    r = realize(load_scenario("graph: {kind: random}"))
    A = r.initial_adjacency
    assert graphs.is_quasi_strongly_connected(A) and set(np.unique(A)) <= {0.0, 1.0, 2.0}
    r = realize(load_scenario("graph: {kind: cycle, undirected: true}"))
    np.testing.assert_array_equal(r.initial_adjacency, r.initial_adjacency.T)
    r = realize(
        load_scenario(
            "horizon: 1.0\ngraph: {kind: switching_random, switching_period: 0.1, undirected: true}"
        )
    )
    assert r.schedule.num_switches == 9
    np.testing.assert_array_equal(r.schedule.adjacencies, np.swapaxes(r.schedule.adjacencies, 1, 2))


def test_dynamic_velocities():
    s = load_scenario(
        "level: dynamic\ninitial: {angular_velocities: gaussian, angular_velocity_scale: 0.2}"
    )
    with pytest.warns(ScenarioWarning, match="Proposition 24"):  # ball rotations, q >= pi
        r = realize(s)
    assert r.initial_velocities.shape == (5, 6)
    assert np.all(r.initial_velocities[:, 3:] == 0) and np.any(r.initial_velocities[:, :3] != 0)
    assert realize(load_scenario("seed: 0")).initial_velocities is None


@pytest.mark.parametrize(
    "law, max_angle, warns",
    [
        ({"law.kind": "first_absolute"}, 1.5, False),
        ({"law.kind": "first_relative"}, 0.7, False),
        ({"law.kind": "first_relative"}, 1.5, True),  # q < pi/4 needed (Proposition 9)
        (
            {"law.kind": "second", "law.rotation": "absolute", "law.representation": "sin"},
            1.5,
            False,
        ),
        (
            {"law.kind": "second", "law.rotation": "relative", "law.representation": "sin"},
            1.5,
            True,
        ),
        (
            {"law.kind": "second", "law.rotation": "relative", "law.representation": "axis_angle"},
            1.5,
            False,
        ),
        ({"law.kind": "second", "law.rotation": "none", "law.translation": "relative"}, 3.0, False),
    ],
)
def test_region_warnings(law, max_angle, warns):
    s = load_scenario("num_agents: 20\nseed: 1", {**law, "initial.max_angle": max_angle})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        realize(s)
    messages = [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)]
    assert bool(messages) == warns, messages
    if warns:
        assert "convergence is not guaranteed" in messages[0]


def test_haar_rotations_warn_for_law_9():
    with pytest.warns(ScenarioWarning, match=r"Proposition 8 \(law \(9\)\) needs B_\{pi/2\}"):
        realize(load_scenario("num_agents: 20\ninitial: {rotations: haar}"))


def test_absolute_translation_law_warns():
    with pytest.warns(ScenarioWarning, match=r"law \(13\)"):
        realize(load_scenario("law: {kind: second, rotation: none, translation: absolute}"))


def test_integrator_maps_to_simulator_config():
    s = load_scenario(
        "integrator: {scheme: runge_kutta5, accuracy: 1.0e-8, max_step: 0.01, fixed_step: true}"
    )
    config = s.integrator.to_simulator_config()
    assert config.integration_scheme == "runge_kutta5"
    assert (config.accuracy, config.max_step_size, config.use_error_control) == (1e-8, 0.01, False)


def test_scenario_law_is_a_lawspec():
    s = load_scenario("law: {kind: second, rotation: relative, representation: rodrigues}")
    assert isinstance(s.law, LawSpec)
    assert dataclasses.asdict(s.law)["representation"] == "rodrigues"
    assert math.isclose(load_scenario("").initial.max_angle, math.pi / 2)


def test_realization_carries_inertias_and_masses():
    s = load_scenario(
        "level: dynamic\nnum_agents: 3\ninitial: {rotations: identity}\n"
        "dynamic: {inertias: [[[1, 0, 0], [0, 2, 0], [0, 0, 3]], [[2, 0, 0], [0, 2, 0], [0, 0, 2]],"
        " [[1, 0.1, 0], [0.1, 1, 0], [0, 0, 1]]], masses: [1.0, 2.0, 3.5]}"
    )
    r = realize(s)
    assert r.inertias.shape == (3, 3, 3) and r.masses.shape == (3,)
    np.testing.assert_array_equal(r.inertias[0], np.diag([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(r.masses, [1.0, 2.0, 3.5])
    shared = realize(load_scenario("level: dynamic\nnum_agents: 2\ninitial: {rotations: identity}"))
    np.testing.assert_array_equal(shared.inertias, np.stack([np.eye(3)] * 2))
    np.testing.assert_array_equal(shared.masses, [1.0, 1.0])
    kinematic = realize(load_scenario("seed: 0"))
    assert kinematic.inertias is None and kinematic.masses is None


def test_counts_accept_numpy_integers_and_reject_bools_and_floats():
    s = Scenario(num_agents=np.int64(3), seed=np.int64(4))
    assert s.validate() is s
    r = _quiet_realize(s)
    plain = _quiet_realize(Scenario(num_agents=3, seed=4))
    np.testing.assert_array_equal(r.initial_poses, plain.initial_poses)
    np.testing.assert_array_equal(r.initial_adjacency, plain.initial_adjacency)
    with pytest.raises(ValueError, match=r"num_agents must be an integer >= 1, got True"):
        Scenario(num_agents=True).validate()
    with pytest.raises(ValueError, match=r"num_agents must be an integer >= 1, got 3.0"):
        Scenario(num_agents=3.0).validate()
    with pytest.raises(ValueError, match=r"seed must be an integer >= 0, got (np\.int64\()?-1"):
        Scenario(seed=np.int64(-1)).validate()


_EYE4 = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]"
_ROW = "[[1, 0, 0], [0, 1, 0], [0, 0, 1]]"


@pytest.mark.parametrize(
    "text, match",
    [
        # integrator
        ("integrator: {accuracy: -1.0}", r"^integrator.accuracy must be a finite positive number"),
        # initial
        ("initial: {frame: world}", r"^initial.frame must be one of .*got 'world'"),
        ("initial: {rotations: uniform}", r"^initial.rotations must be one of .*got 'uniform'"),
        ("initial: {translations: sphere}", r"^initial.translations must be one of"),
        ("initial: {angular_velocities: big}", r"^initial.angular_velocities must be one of"),
        (
            "initial: {linear_velocity_scale: -0.5}",
            r"^initial.linear_velocity_scale must be a finite non-negative number, got -0.5",
        ),
        (
            "num_agents: 2\ninitial: {angular_velocities: explicit, velocities: [[0, 0, 0]]}",
            r"^initial.velocities must hold 2 twists .*got 1",
        ),
        (
            "num_agents: 1\ninitial: {linear_velocities: explicit, velocities: [[0, 0, 0]]}",
            r"^initial.velocities\[0\] must have 6 entries \[omega; v\], got shape \(3,\)",
        ),
        (
            "num_agents: 1\ninitial: {velocities: [[0, 0, 0, 0, 0, 0]]}",
            r"^initial.velocities: given, but neither initial.angular_velocities nor",
        ),
        (
            "num_agents: 1\ninitial: {rotations: explicit, poses: [[[1, 0, 0, 0], [0, 1, 0, 0], "
            "[0, 0, 1, 0], [0, 0, 1, 1]]]}",
            r"^initial.poses\[0\] must have bottom row \[0, 0, 0, 1\]",
        ),
        # formation
        (
            "formation: {kind: random, max_angle: 0.0}",
            r"^formation.max_angle must be a finite positive number, got 0.0",
        ),
        (
            f"num_agents: 1\nformation: {{poses: [{_EYE4}]}}",
            r"^formation.poses: given, but formation.kind is not 'explicit'",
        ),
        # law
        ("law: {kind: third}", r"^law.kind must be one of .*got 'third'"),
        ("law: {kind: second, translation: sideways}", r"^law.translation must be one of"),
        # graph (+ agent signals)
        (
            f"num_agents: 3\ngraph: {{kind: schedule, adjacencies: [{_ROW}, [[1, 0], [0, 1]]]}}",
            r"^graph.adjacencies\[1\] must have shape \(3, 3\) for 3 agents",
        ),
        (
            f"num_agents: 3\ngraph: {{kind: schedule, adjacencies: [{_ROW}], signals: "
            "[{times: [0.0], rows: [[1, 0, 0]]}]}",
            r"^graph: kind 'schedule' needs exactly one of",
        ),
        (
            "num_agents: 2\ngraph: {kind: schedule, signals: [{times: [0.0], rows: [[1, 0]]}]}",
            r"^graph.signals must hold 2 signals \(one per agent\), got 1",
        ),
        (
            "num_agents: 2\ngraph: {kind: schedule, signals: [{times: [0.0], rows: [[1, 0]]}, "
            "{times: [0.5], rows: [[0, 1]]}]}",
            r"^graph.signals\[1\].times must start at 0, got \[0.5\]",
        ),
        (
            "num_agents: 2\ngraph: {kind: schedule, signals: [{times: [0.0, 0.5, 0.5], "
            "rows: [[1, 0], [1, 1], [1, 0]]}, {times: [0.0], rows: [[0, 1]]}]}",
            r"^graph.signals\[0\].times must be strictly increasing",
        ),
        (
            "num_agents: 2\ngraph: {kind: schedule, signals: [{times: [0.0, 1.0], "
            "rows: [[1, 0]]}, {times: [0.0], rows: [[0, 1]]}]}",
            r"^graph.signals\[0\].rows must have shape \(2, 2\)",
        ),
        (
            "num_agents: 2\ngraph: {kind: schedule, signals: [{times: [0.0], rows: [[1, -1]]}, "
            "{times: [0.0], rows: [[0, 1]]}]}",
            r"^graph.signals\[0\].rows must have non-negative weights",
        ),
        (
            "num_agents: 2\ngraph: {kind: schedule, signals: [{times: [0.0], rows: [[1, 0]]}, "
            "{times: [0.0, 1.0], rows: [[0, 1], [1, 0]]}]}",
            r"^graph.signals\[1\].rows\[1\] must have the self-loop a_11 > 0, got 0.0",
        ),
        (
            "num_agents: 1\ngraph: {kind: schedule, undirected: true, "
            "signals: [{times: [0.0], rows: [[1]]}]}",
            r"^graph.undirected: not supported with graph.signals",
        ),
        (
            "num_agents: 1\ngraph: {kind: random, signals: [{times: [0.0], rows: [[1]]}]}",
            r"^graph.signals: given, but graph.kind is not 'schedule'",
        ),
        # measurement
        ("measurement: {magnitude: -0.1}", r"^measurement.magnitude must be a finite non-neg"),
        (
            "measurement: {translation_magnitude: .inf}",
            r"^measurement.translation_magnitude must be a finite non-negative number",
        ),
        (
            "level: dynamic\nmeasurement: {sampling_period: 0.1, exact_sampled_agents: true}",
            r"^measurement.exact_sampled_agents: only on the kinematic level",
        ),
        # dynamic (+ the rules joining blocks)
        ("level: dynamic\ndynamic: {plant: mujoco}", r"^dynamic.plant must be one of"),
        (
            "level: dynamic\ndynamic: {law: {rotation_gain: -2.0}}",
            r"^dynamic.law.rotation_gain must be a finite positive number, got -2.0",
        ),
        (
            "level: dynamic\nnum_agents: 3\ndynamic: {inertias: "
            f"[{_ROW}, {_ROW}, [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]]}}",
            r"^dynamic.inertias\[2\] must be a symmetric matrix",
        ),
        (
            f"level: dynamic\nnum_agents: 2\ndynamic: {{inertias: [{_ROW}, [[1, 0], [0, 1]]]}}",
            r"^dynamic.inertias\[1\] must be a \(3, 3\) inertia matrix, got shape \(2, 2\)",
        ),
        (
            "level: dynamic\ndynamic: {inertia: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}",
            r"^dynamic.inertia must be positive definite",
        ),
        (
            "level: dynamic\nnum_agents: 2\ndynamic: {masses: [1.0, 2.0, 3.0]}",
            r"^dynamic.masses must hold 2 masses \(one per agent\), got 3",
        ),
        ("level: dynamic\nnum_agents: 2\ndynamic: {masses: [1.0, 0.0]}", r"^dynamic.masses\[1\]"),
        ("level: dynamic\nform: swarm", r"^form: 'swarm' is only available on the kinematic"),
        (
            f"level: dynamic\nnum_agents: 3\ngraph: {{kind: schedule, adjacencies: [{_ROW}]}}",
            r"^graph.kind: 'schedule' switches, but the dynamic level supports fixed graphs only",
        ),
    ],
)
def test_each_block_names_its_key_path(text, match):
    with pytest.raises(ValueError, match=match):
        load_scenario(text)


def test_blocks_edited_after_loading_are_validated_again():
    s = load_scenario("num_agents: 3\ngraph: {kind: cycle}")
    s.graph = Graph(kind="fixed", adjacency=np.ones((3, 3)) - np.eye(3))
    with pytest.raises(ValueError, match=r"^graph.adjacency must have self-loops"):
        s.validate()
    s = load_scenario("num_agents: 3")
    s.law = LawSpec(kind="second", representation="quaternion_like")
    with pytest.raises(ValueError, match=r"^law.representation"):
        realize(s)
    s = load_scenario("num_agents: 3")
    s.initial = Initial(rotations="ball", max_angle=math.pi + 1e-9)
    with pytest.raises(ValueError, match=r"^initial.max_angle must be <= pi"):
        s.validate()


def _asymmetric_inertia(relative_asymmetry):
    """A rigid body's inertia (max entry 3) with J[0, 1] - J[1, 0] = ``relative_asymmetry``
    times the symmetry tolerance of ``dynamic_laws.check_inertia`` (relative to max |J|)."""
    J = np.diag([2.0, 2.5, 3.0]) + 0.1 * (np.ones((3, 3)) - np.eye(3))
    J[0, 1] += relative_asymmetry * INERTIA_SYMMETRY_TOLERANCE * 3.0
    return J


@pytest.mark.parametrize("plant", ["rigid_body", "multibody"])
def test_a_scenario_that_validates_builds_at_the_symmetry_tolerance(plant):
    """One symmetry tolerance: what validation accepts, the rigid-body systems accept."""
    inside = _asymmetric_inertia(0.9)
    assert not np.array_equal(inside, inside.T)
    s = load_scenario(
        f"level: dynamic\nnum_agents: 2\nhorizon: 0.05\ndynamic: {{plant: {plant}}}\n"
        "initial: {rotations: identity}\ngraph: {kind: complete}",
        {"dynamic.inertias": [np.diag([1.0, 1.0, 1.0]), inside]},
    )
    np.testing.assert_array_equal(realize(s).inertias[1], inside)
    result = simulate(s)
    assert np.all(np.isfinite(result.poses)) and result.times[-1] == pytest.approx(0.05)
    outside = _asymmetric_inertia(1.1)
    with pytest.raises(ValueError, match=r"^dynamic.inertias\[1\] must be a symmetric matrix"):
        load_scenario(s.to_yaml(), {"dynamic.inertias": [np.eye(3), outside]})
    with pytest.raises(ValueError, match=r"^dynamic.inertia must be a symmetric matrix"):
        load_scenario(s.to_yaml(), {"dynamic.inertias": [], "dynamic.inertia": outside})


def test_the_multibody_plant_needs_the_inertia_of_a_rigid_body():
    """Drake's RotationalInertia needs J_1 + J_2 >= J_3: checked by validation for that plant."""
    text = "level: dynamic\nnum_agents: 2\ninitial: {rotations: identity}"
    flat = {"dynamic.inertias": [np.eye(3), np.diag([1.0, 1.0, 3.0])]}
    assert realize(load_scenario(text, flat)).inertias[1][2, 2] == 3.0  # rigid_body: accepted
    with pytest.raises(
        ValueError,
        match=r"^dynamic.inertias\[1\] is not the inertia of a rigid body: .* triangle inequality",
    ):
        load_scenario(text, {**flat, "dynamic.plant": "multibody"})
    with pytest.raises(ValueError, match=r"^dynamic.inertia is not the inertia of a rigid body"):
        load_scenario(text, {"dynamic.plant": "multibody", "dynamic.inertia": np.diag([1, 1, 3])})


def _warnings_of(text, overrides=None):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        realize(load_scenario(text, overrides))
    return [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)]


_SECOND = {"law.kind": "second", "law.representation": "axis_angle"}


@pytest.mark.parametrize(
    "law, expected",
    [
        ({"law.kind": "first_absolute"}, "Proposition 8 (law (9)) needs a strongly connected"),
        ({"law.kind": "first_relative"}, "Proposition 9 (law (10)) needs a quasi-strongly"),
        (
            {**_SECOND, "law.rotation": "absolute"},
            "Proposition 11 (law (11), representation 'axis_angle') needs a strongly connected",
        ),
        (
            {**_SECOND, "law.rotation": "relative"},
            "Proposition 14 (law (12), representation 'axis_angle') needs a quasi-strongly",
        ),
        (
            {**_SECOND, "law.rotation": "none", "law.translation": "relative"},
            "Proposition 23 (law (14)) needs a quasi-strongly connected graph",
        ),
    ],
)
def test_fixed_kinematic_graph_without_a_centre_warns(law, expected):
    """Two agents that listen to nobody else: no centre, no consensus (any law of the paper)."""
    text = "num_agents: 2\ninitial: {rotations: identity}\ngraph: {kind: fixed}"
    no_centre = {**law, "graph.adjacency": np.eye(2)}
    (message,) = _warnings_of(text, no_centre)
    assert message.startswith(expected)
    assert "this one is not quasi-strongly connected: convergence is not guaranteed" in message
    centre = {**law, "graph.adjacency": graphs.path_graph(2)}  # QSC, not strongly connected
    assert _warnings_of(text, centre) == []


def test_switching_graphs_get_no_fixed_graph_warning():
    text = "num_agents: 2\ninitial: {rotations: identity}\nhorizon: 1.0"
    schedule = {"graph.kind": "schedule", "graph.adjacencies": [np.eye(2), np.ones((2, 2))]}
    assert _warnings_of(text, schedule) == []
    assert _warnings_of(text, {"graph.kind": "fixed", "graph.adjacency": np.eye(2)})


def test_dynamic_and_kinematic_graph_warnings_read_the_same():
    """One helper writes both levels' connectivity warnings."""
    graph = {"graph.kind": "fixed", "graph.adjacency": np.eye(2)}
    kinematic = _warnings_of("num_agents: 2\ninitial: {rotations: identity}", graph)
    dynamic = _warnings_of("level: dynamic\nnum_agents: 2\ninitial: {rotations: identity}", graph)
    assert dynamic[0].startswith("Proposition 24 (torque law (18)) needs a strongly connected")
    assert dynamic[-1].startswith("Proposition 27 (force law (20)) needs a quasi-strongly")
    tail = "this one is not quasi-strongly connected: convergence is not guaranteed by the paper"
    assert all(m.endswith(tail) for m in [*kinematic, dynamic[0], dynamic[-1]])


@pytest.mark.parametrize(
    "law, expected",
    [
        ({"law.kind": "first_absolute"}, r"Proposition 8 \(law \(9\)\) needs B_\{pi/2\}\(I\)"),
        ({"law.kind": "first_relative"}, r"Proposition 9 \(law \(10\)\) needs q < pi/4"),
        (
            {**_SECOND, "law.rotation": "absolute", "law.representation": "sin"},
            r"Proposition 11 \(law \(11\), representation 'sin'\) needs q < r = 1.571",
        ),
        (
            {**_SECOND, "law.rotation": "feedback_linearized", "law.representation": "sin"},
            r"Proposition 11 \(law \(11\), representation 'sin'\) needs q < r",
        ),
        (
            {**_SECOND, "law.rotation": "relative", "law.representation": "sin"},
            r"Proposition 14 \(law \(12\), representation 'sin'\) needs q < r/2 = 0.7854",
        ),
    ],
)
def test_region_warnings_cite_the_propositions_by_number(law, expected):
    (message,) = _warnings_of("num_agents: 30\nseed: 3\ninitial: {rotations: haar}", law)
    assert re.search(r"^initial rotations \(of G~ = G G\*\^-1\) reach [0-9.]+ rad", message)
    assert re.search(expected, message), message


_CUSTOM_LAW = '''
from drake_consensus.laws import LawSpec, evaluate_law


def relative_first_law(G, edges):
    """Law (10), as a researcher would call it from their own file."""
    return evaluate_law(LawSpec(kind="first_relative"), G, edges)
'''


@pytest.fixture
def custom_law_file(tmp_path):
    path = tmp_path / "my_law.py"
    path.write_text(_CUSTOM_LAW)
    return f"{path}:relative_first_law"


def test_custom_law_round_trips_and_runs(custom_law_file):
    text = f"num_agents: 3\nhorizon: 0.2\nlaw: {{kind: custom, function: '{custom_law_file}'}}"
    s = load_scenario(text)
    assert (s.law.kind, s.law.function) == ("custom", custom_law_file)
    back = load_scenario(dump_scenario(s))
    assert back.law == s.law and dump_scenario(back) == dump_scenario(s)
    builtin = load_scenario(text, {"law.kind": "first_relative", "law.function": ""})
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScenarioWarning)  # no proposition for a custom law
        custom = simulate(s)
    with pytest.warns(ScenarioWarning, match=r"Proposition 9 \(law \(10\)\) needs q < pi/4"):
        paper = simulate(builtin)
    np.testing.assert_array_equal(custom.poses, paper.poses)


@pytest.mark.parametrize(
    "function, match",
    [
        ("", r"^law.function must name the custom law"),
        ("no_such_module_xyz:f", r"^law.function: cannot import the module 'no_such_module_xyz'"),
        ("/no/such/file.py:f", r"^law.function: cannot load the file '/no/such/file.py'"),
        ("math:no_such_law", r"^law.function: 'math' has no attribute 'no_such_law'"),
    ],
)
def test_custom_law_errors_are_at_law_function(function, match):
    with pytest.raises(ValueError, match=match):
        load_scenario("law: {kind: custom}", {"law.function": function})


def test_a_function_without_kind_custom_is_an_error_at_law_function():
    with pytest.raises(ValueError, match=r"^law.function is 'a:b', but law.kind is 'second'"):
        load_scenario("law: {kind: second, function: 'a:b'}")


def test_custom_laws_get_no_paper_warning(custom_law_file):
    """No proposition covers a researcher's own law: neither the region nor the graph warns."""
    text = "num_agents: 3\ninitial: {rotations: haar}\ngraph: {kind: fixed}"
    outside = {"graph.adjacency": np.eye(3), "law.kind": "custom", "law.function": custom_law_file}
    assert _warnings_of(text, outside) == []
    paper = _warnings_of(text, {**outside, "law.kind": "first_absolute", "law.function": ""})
    assert any("Proposition 8" in m for m in paper)
