"""The dynamic level for users: diagrams/dynamic_*.yaml, the Section 7 figure, the CLI, bad input.

* every dynamic scenario file builds and runs, logs body velocities and starts from its
  realization; the consensus pair and the MultibodyPlant file share graph and initial
  conditions, and the formation file's G~(0) are the consensus file's G(0);
* (19)+(20) reaches consensus within its horizon, with the closed forms
  ``omega-bar'(t) = omega-bar'(0) e^{-kt}`` and ``v-bar(t) = v-bar(0) e^{-kt}`` along the run;
  (18)+(20) on the paper's quasi-strongly connected (not strongly connected) graph converges to
  x = 0 at the rate of the slowest eigenvalue of its linearization, as its file documents;
* the MultibodyPlant plant gives the rigid_body trajectory (tight integration, non-zero initial
  velocities);
* the metrics of the figure against scipy's rotation vectors; the figure's lines are the metrics;
* ``drake-consensus run`` on a dynamic file writes the figure, the velocities plot and an .npz
  with velocities;
* bad dynamic input raises ValueError naming the key; region warnings of Propositions 24 and 26.
"""

from __future__ import annotations

import pathlib
import re
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_consensus import cli, graphs, plotting
from drake_consensus import dynamic_laws as dl
from drake_consensus.build import build_diagram
from drake_consensus.dynamic_laws import DynamicLawSpec
from drake_consensus.results import SimulationResult
from drake_consensus.scenario import ScenarioWarning, load_scenario, realize, region_warnings
from drake_consensus.simulation import simulate

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
DYNAMIC = sorted(DIAGRAMS.glob("dynamic_*.yaml"))
ABSOLUTE = DIAGRAMS / "dynamic_torque_absolute_force.yaml"
RELATIVE = DIAGRAMS / "dynamic_torque_relative_force.yaml"
FORMATION = DIAGRAMS / "dynamic_formation.yaml"
MULTIBODY = DIAGRAMS / "dynamic_multibody_plant.yaml"


def _quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        return function(*args, **kwargs)


@pytest.fixture(scope="module")
def relative_run():
    """The full (19)+(20) run of its file (about 2 s)."""
    return _quiet(simulate, load_scenario(RELATIVE))


@pytest.fixture(scope="module")
def short_runs():
    """(18)+(20) and the formation over 1 s (for the plotting tests)."""
    return [
        _quiet(simulate, load_scenario(path, {"horizon": 1.0})) for path in (ABSOLUTE, FORMATION)
    ]


def test_the_folder_has_the_dynamic_scenarios():
    names = {p.stem for p in DYNAMIC}
    assert names >= {
        "dynamic_torque_absolute_force",
        "dynamic_torque_relative_force",
        "dynamic_formation",
        "dynamic_multibody_plant",
    }
    for path in DYNAMIC:
        assert path.with_suffix(".svg").is_file(), f"drake-consensus draw {path}"


@pytest.mark.parametrize("path", DYNAMIC, ids=[p.stem for p in DYNAMIC])
def test_dynamic_file_builds_and_runs(path):
    scenario = load_scenario(path)
    assert scenario.level == "dynamic" and scenario.num_agents == 5
    assert scenario.dynamic.law.translation == "force"
    assert scenario.dynamic.law.rotation_gain == scenario.dynamic.law.translation_gain == 3.0
    realization = _quiet(realize, scenario)
    assert graphs.is_quasi_strongly_connected(realization.initial_adjacency)
    assert set(np.unique(realization.initial_adjacency)) <= {0.0, 1.0, 2.0}
    built = _quiet(build_diagram, scenario, realization=realization)
    assert set(built.loggers) == {"poses", "velocities"}
    result = simulate(built, horizon=0.2)
    m = result.num_samples
    assert result.velocities.shape == (m, 5, 6) and np.all(np.isfinite(result.velocities))
    np.testing.assert_allclose(result.poses[0], realization.initial_poses, atol=1e-12)
    np.testing.assert_allclose(result.velocities[0], realization.initial_velocities, atol=1e-12)
    assert result.metadata["level"] == "dynamic"
    assert result.metadata["law"].startswith("laws (1")


def test_same_seed_same_graph_and_initial_conditions():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        scenarios = [load_scenario(p) for p in (ABSOLUTE, RELATIVE, MULTIBODY, FORMATION)]
        r = [realize(s) for s in scenarios]
    assert scenarios[0].dynamic.law.rotation == "absolute"
    assert scenarios[1].dynamic.law.rotation == "relative"
    assert scenarios[2].dynamic.plant == "multibody" and scenarios[1].dynamic.plant == "rigid_body"
    for other in r[1:]:
        np.testing.assert_array_equal(other.initial_adjacency, r[0].initial_adjacency)
    for other in r[1:3]:
        np.testing.assert_array_equal(other.initial_poses, r[0].initial_poses)
        np.testing.assert_array_equal(other.initial_velocities, r[0].initial_velocities)
    # The formation file draws G~(0) with the same stream: they are the consensus file's G(0).
    assert r[3].formation is not None
    np.testing.assert_allclose(r[3].formation_coordinates(), r[0].initial_poses, atol=1e-12)
    # The paper's example graph: QSC, not strongly connected (no Proposition 24).
    assert not graphs.is_strongly_connected(r[0].initial_adjacency)


@pytest.mark.slow
def test_relative_law_reaches_consensus_within_its_horizon(relative_run):
    result = relative_run
    scenario = load_scenario(RELATIVE)
    assert result.times[-1] == pytest.approx(scenario.horizon)
    assert result.axis_angle_error()[-1].max() < 1e-9
    assert result.translation_error()[-1].max() < 1e-9
    assert result.max_geodesic_disagreement()[-1] < 1e-9
    omega_speed, v_speed = result.speeds()
    assert omega_speed[-1].max() < 1e-9 and v_speed[-1].max() < 1e-9
    # relative law: a common rotation, not the identity
    assert result.rotation_vectors()[-1, 0] @ result.rotation_vectors()[-1, 0] > 1e-4
    # the closed forms of the error variables along the logged run
    A = result.adjacency
    k = scenario.dynamic.law.rotation_gain
    early = result.times <= 3.0
    t = result.times[early]
    w_bar = np.array(
        [
            dl.omega_bar_relative(G, xi[:, :3], A, "sin")
            for G, xi in zip(result.poses[early], result.velocities[early], strict=True)
        ]
    )
    v_bar = np.array(
        [
            dl.v_bar(G, xi[:, 3:], A)
            for G, xi in zip(result.poses[early], result.velocities[early], strict=True)
        ]
    )
    decay = np.exp(-k * t)[:, None, None]
    assert np.abs(w_bar - w_bar[0] * decay).max() < 1e-5 * np.abs(w_bar[0]).max()
    assert np.abs(v_bar - v_bar[0] * decay).max() < 1e-5 * np.abs(v_bar[0]).max()


@pytest.mark.slow
def test_absolute_law_on_the_papers_qsc_graph_converges_at_the_linearized_rate():
    """Proposition 24 needs a strongly connected graph; on this QSC graph (18) still converges."""
    result = _quiet(simulate, load_scenario(ABSOLUTE))
    x = np.linalg.norm(result.rotation_vectors(), axis=-1).max(axis=1)
    assert x[-1] < 1e-4 * x[0]  # max_i |x_i| = 1.1e-5 rad at t = 20 s from 0.195
    assert result.translation_error()[-1].max() < 1e-9
    A = result.adjacency
    n = A.shape[0]
    L, D = graphs.laplacian(A), np.diag(A.sum(axis=1))
    slowest = np.linalg.eigvals(np.block([[-L, np.eye(n)], [-np.eye(n), -D]])).real.max()
    assert -0.6 < slowest < -0.4  # the file's comment: -0.49
    tail = (result.times >= 10.0) & (result.times <= 20.0)
    rate = np.polyfit(result.times[tail], np.log(x[tail]), 1)[0]
    assert rate == pytest.approx(slowest, rel=0.05)


@pytest.mark.slow
def test_multibody_plant_gives_the_rigid_body_trajectory():
    tight = {
        "horizon": 2.0,
        "log_period": 0.1,
        "integrator.scheme": "runge_kutta5",
        "integrator.accuracy": 1e-10,
        "integrator.max_step": 0.05,
        "initial.angular_velocities": "gaussian",
        "initial.linear_velocities": "gaussian",
    }
    rigid = _quiet(simulate, load_scenario(RELATIVE, tight))
    plant = _quiet(simulate, load_scenario(MULTIBODY, tight))
    np.testing.assert_array_equal(rigid.times, plant.times)
    assert np.abs(rigid.velocities[0]).max() > 0.01  # the velocities path is exercised
    np.testing.assert_allclose(plant.poses, rigid.poses, rtol=0, atol=1e-7)
    np.testing.assert_allclose(plant.velocities, rigid.velocities, rtol=0, atol=1e-7)


@pytest.mark.slow
def test_figure_metrics_against_scipy(short_runs):
    for result in short_runs:
        Rt = result.formation_coordinates()[..., :3, :3]
        x = Rotation.from_matrix(Rt.reshape(-1, 3, 3)).as_rotvec().reshape(*Rt.shape[:2], 3)
        np.testing.assert_allclose(result.rotation_vectors(), x, atol=1e-10)
        np.testing.assert_allclose(
            result.axis_angle_error(), np.linalg.norm(x - x[:, :1], axis=-1), atol=1e-10
        )
        T = result.formation_coordinates()[..., :3, 3]
        np.testing.assert_allclose(
            result.translation_error(), np.linalg.norm(T - T[:, :1], axis=-1), atol=1e-12
        )
        assert np.all(result.axis_angle_error()[:, 0] == 0)


@pytest.mark.slow
def test_plot_dynamic_consensus_layout_and_data(short_runs, tmp_path):
    titles = ["(18) + (20)", "formation, (19) + (20)"]
    fig = plotting.plot_dynamic_consensus(short_runs, titles)
    axes = np.array(fig.axes).reshape(2, 2)
    for row, (result, title) in enumerate(zip(short_runs, titles, strict=True)):
        left, right = axes[row]
        assert title in left.get_title() and title in right.get_title()
        assert [line.get_label() for line in left.get_lines()] == [
            f"agent {i}" for i in range(2, 6)
        ]
        for column, metric in (
            (left, result.axis_angle_error()),
            (right, result.translation_error()),
        ):
            for i, line in enumerate(column.get_lines(), start=1):
                np.testing.assert_allclose(line.get_ydata(), np.maximum(metric[:, i], 1e-16))
    assert "tilde" in axes[1, 0].get_ylabel() and "tilde" not in axes[0, 0].get_ylabel()
    # columns share their y range, so the rows compare
    assert axes[0, 0].get_ylim() == axes[1, 0].get_ylim()
    assert plotting.save_figure(fig, tmp_path / "fig").read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="titles must have 2 entries"):
        plotting.plot_dynamic_consensus(short_runs, ["only one"])
    with pytest.raises(ValueError, match=r"results\[1\] must be a SimulationResult"):
        plotting.plot_dynamic_consensus([short_runs[0], "x"], ["a", "b"])
    fig = plotting.plot_velocities(short_runs[0])
    omega, _ = short_runs[0].speeds()
    np.testing.assert_allclose(fig.axes[0].get_lines()[2].get_ydata(), omega[:, 2])
    bare = SimulationResult(times=short_runs[0].times, poses=short_runs[0].poses)
    with pytest.raises(ValueError, match="velocities: this result has none"):
        plotting.plot_velocities(bare)


@pytest.mark.slow
def test_cli_run_on_a_dynamic_file_writes_the_figure(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", str(RELATIVE), "-o", str(out), "--horizon", "0.5"]) == 0
    printed = capsys.readouterr().out
    assert "laws (19)+(20), sin, k = 3" in printed
    for name in ("dynamic_consensus.png", "velocities.png", "translations.png", "disagreement.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name
    with np.load(out / "result.npz", allow_pickle=False) as data:
        assert data["velocities"].shape == (11, 5, 6)
    result = SimulationResult.load(out / "result.npz")
    assert result.metadata["level"] == "dynamic"


def test_cli_run_prints_the_thm4_warning(tmp_path, capsys):
    out = tmp_path / "abs"
    assert cli.main(["run", str(ABSOLUTE), "-o", str(out), "--horizon", "0.1", "--no-plots"]) == 0
    assert "Proposition 24 (torque law (18)) needs a strongly connected graph" in (
        capsys.readouterr().err
    )


def test_describe_dynamic_law():
    """The label of a result's metadata (and of ``drake-consensus run``) is the law's own."""
    assert DynamicLawSpec("absolute", "force").describe() == "laws (18)+(20), k = 3 in (20)"
    assert (
        DynamicLawSpec("relative", "none", "axis_angle", 2.0).describe()
        == "law (19), axis_angle, k = 2"
    )
    spec = DynamicLawSpec("relative", "force", "sin", 2.0, 5.0)
    assert spec.describe() == "laws (19)+(20), sin, k = 2 in (19), k = 5 in (20)"
    assert DynamicLawSpec("none", "none").describe() == "no torque or force"


BAD = [
    (
        {"dynamic.inertia": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]},
        r"dynamic.inertia must be positive definite",
    ),
    (
        {"dynamic.inertia": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
        r"dynamic.inertia must be a symmetric matrix",
    ),
    (
        {"dynamic.inertia": [[1.0, 0.0], [0.0, 1.0]]},
        r"dynamic.inertia must be a \(3, 3\) inertia matrix",
    ),
    (
        {"dynamic.inertias": [np.eye(3).tolist()] * 4 + [np.diag([1.0, 1.0, 0.0]).tolist()]},
        r"dynamic.inertias\[4\] must be positive definite",
    ),
    (
        {"dynamic.inertias": [np.eye(3).tolist()] * 3},
        r"dynamic.inertias must hold 5 \(3, 3\) inertia matrices",
    ),
    ({"dynamic.mass": 0.0}, r"dynamic.mass must be positive, got 0.0"),
    ({"dynamic.mass": -12.0}, r"dynamic.mass must be positive, got -12.0"),
    (
        {"dynamic.masses": [1.0, 2.0, -1.0, 1.0, 1.0]},
        r"dynamic.masses\[2\] must be positive, got -1.0",
    ),
    ({"dynamic.masses": [1.0]}, r"dynamic.masses must hold 5 masses"),
    (
        {"graph.kind": "switching_random"},
        r"graph.kind: 'switching_random' switches, but the dynamic level supports fixed graphs",
    ),
    (
        {
            "graph.kind": "schedule",
            "graph.adjacencies": [np.eye(5).tolist(), np.ones((5, 5)).tolist()],
        },
        r"graph.kind: 'schedule' switches, but the dynamic level supports fixed graphs",
    ),
    ({"dynamic.law.rotation_gain": 0.0}, r"dynamic.law.rotation_gain"),
    ({"dynamic.law.representation": "euler"}, r"dynamic.law.representation"),
    (
        {"dynamic.plant": "mujoco"},
        r"dynamic.plant must be one of \['multibody', 'rigid_body'\], got 'mujoco'",
    ),
    ({"form": "swarm"}, r"form: 'swarm' is only available on the kinematic level"),
]


@pytest.mark.parametrize("overrides, message", BAD, ids=[m for _, m in BAD])
def test_bad_dynamic_input_names_the_key(overrides, message):
    with pytest.raises(ValueError, match=message):
        load_scenario(RELATIVE, overrides)


def test_bad_dynamic_input_is_caught_before_building():
    """A scenario edited after loading is validated again by build_diagram and simulate."""
    scenario = load_scenario(RELATIVE)
    scenario.dynamic.mass = -1.0
    with pytest.raises(ValueError, match=r"dynamic.mass must be positive, got -1.0"):
        build_diagram(scenario)
    scenario = load_scenario(RELATIVE)
    scenario.dynamic.inertia = np.diag([0.13, 0.10, -0.05])
    with pytest.raises(ValueError, match=r"dynamic.inertia must be positive definite"):
        simulate(scenario)
    scenario = load_scenario(RELATIVE)
    scenario.graph.kind = "switching_random"
    with pytest.raises(ValueError, match=r"graph.kind: 'switching_random' switches"):
        build_diagram(scenario)


def test_region_warnings_of_thm4_and_thm5():
    rel = load_scenario(RELATIVE)
    assert region_warnings(rel, realize(rel, warn=False)) == []
    formation = load_scenario(FORMATION)
    assert region_warnings(formation, realize(formation, warn=False)) == []
    absolute = load_scenario(ABSOLUTE)
    (message,) = region_warnings(absolute, realize(absolute, warn=False))
    assert "Proposition 24 (torque law (18)) needs a strongly connected graph" in message
    with pytest.warns(ScenarioWarning, match=r"not above the sufficient bound q / \(r/2 - r1\)"):
        realize(load_scenario(RELATIVE, {"initial.max_angle": 0.5}))
    with pytest.warns(ScenarioWarning, match=r"Proposition 26 \(torque law \(19\).*needs r1 < r/2"):
        realize(load_scenario(RELATIVE, {"initial.max_angle": 1.5}))
    wide_absolute = load_scenario(ABSOLUTE, {"initial.max_angle": 1.5})
    messages = region_warnings(wide_absolute, realize(wide_absolute, warn=False))
    assert len(messages) == 2 and re.search(r"\(x_i, omega-bar_i\)\| = .* >= pi", messages[1])
    # a larger gain satisfies the bound again (q / (r/2 - r1) = 9.3 for max_angle 0.5)
    wide = load_scenario(RELATIVE, {"initial.max_angle": 0.5, "dynamic.law.rotation_gain": 10.0})
    assert region_warnings(wide, realize(wide, warn=False)) == []
