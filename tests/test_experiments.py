"""Tests of drake_consensus.experiments: each experiment on tiny sizes, the table, reproduce."""

import json
import pickle

import numpy as np
import pytest

from drake_consensus import cli, experiments
from drake_consensus.experiments import (
    EXPERIMENTS,
    PAPER,
    TraceRecordingRun,
    counts_at,
    diagram_path,
    measure_decay_rate,
    reproduce,
)
from drake_consensus.montecarlo import SuccessCriterion
from drake_consensus.results import SimulationResult
from drake_consensus.scenario import load_scenario


def _is_png(path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- helpers ------------------------------------------------------------------------------------


def test_measure_decay_rate_recovers_rate_and_growth():
    t = np.linspace(0.0, 5.0, 501)
    assert measure_decay_rate(t, 2.0 * np.exp(-3.0 * t)) == pytest.approx(3.0, rel=1e-9)
    # a sum of two modes: the fit lies between them, nearer the slow one at small values
    rate = measure_decay_rate(t, np.exp(-3.0 * t) + np.exp(-4.0 * t), upper=1e-3, lower=1e-6)
    assert 3.0 < rate < 3.1
    growth = measure_decay_rate(t, 1e-9 * np.exp(2.0 * t), upper=1e-3, lower=1e-9)
    assert growth == pytest.approx(-2.0, rel=1e-9)


def test_measure_decay_rate_rejects_bad_input():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ValueError, match="only 0 samples in the window"):
        measure_decay_rate(t, np.ones_like(t))
    with pytest.raises(ValueError, match="equal shape"):
        measure_decay_rate(t, np.ones(3))
    with pytest.raises(ValueError, match="0 < lower < upper"):
        measure_decay_rate(t, np.ones_like(t), upper=1e-6, lower=1e-3)


def test_diagram_path_finds_the_scenarios_and_names_missing_ones(tmp_path):
    for key in PAPER:
        assert diagram_path(key).is_file()
    with pytest.raises(ValueError, match=r"no_such_scenario\.yaml"):
        diagram_path("no_such_scenario")
    with pytest.raises(ValueError, match="not found"):
        diagram_path("fig1_first_absolute", diagrams_dir=tmp_path)


def test_montecarlo_scenarios_match_the_paper_setup():
    for kind, rotations in (("haar", "haar"), ("ball", "ball")):
        for law in ("first_absolute", "first_relative"):
            s = load_scenario(diagram_path(f"montecarlo_{kind}_{law}"))
            assert (s.num_agents, s.law.kind, s.initial.rotations) == (5, law, rotations)
            assert s.initial.translations == "unit_cube"
            assert s.graph.kind == "random" and s.graph.density == 0.5
            if kind == "ball":
                assert s.initial.max_angle == pytest.approx(np.pi / 2)


def test_counts_at_reads_the_traces_at_another_horizon():
    times = np.linspace(0.0, 30.0, 301)
    fast = np.where(times < 5.0, 1.0, 1e-6)
    slow = np.where(times < 20.0, 1.0, 1e-6)
    stalled = np.full_like(times, 2.0)
    rotation = np.stack([fast, slow, stalled])
    criterion = SuccessCriterion()
    assert counts_at(times, rotation, rotation, criterion, 15.0) == 1
    assert counts_at(times, rotation, rotation, criterion, 30.0) == 2


def test_trace_recording_run_is_picklable_with_a_stable_repr(tmp_path):
    run = TraceRecordingRun(str(tmp_path / "a"))
    assert pickle.loads(pickle.dumps(run)) == run
    assert repr(run) == repr(TraceRecordingRun(str(tmp_path / "b")))


def test_reproduce_rejects_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match=r"unknown experiment\(s\) \['fig9'\]"):
        reproduce(tmp_path, only=["fig9"], echo=False)
    with pytest.raises(ValueError, match="workers must be an integer >= 1, got 0"):
        reproduce(tmp_path, workers=0, echo=False)
    with pytest.raises(ValueError, match=r"workers must be an integer >= 1, got 1\.5"):
        reproduce(tmp_path, workers=1.5, echo=False)


# -- experiments on tiny sizes ------------------------------------------------------------------


@pytest.mark.slow
def test_counterexample_rates_match_the_laplacian(tmp_path):
    report = experiments.run_counterexample(tmp_path, quick=True)
    assert _is_png(tmp_path / "counterexample" / "counterexample.png")
    absolute, relative = (row["values"] for row in report.rows)
    # law (13): dT/dt = +(L kron I) T (unstable); law (14): dT/dt = -(L kron I) T
    assert absolute["closed_form_error"] < 1e-4 and relative["closed_form_error"] < 1e-4
    assert absolute["final"] > 10 * absolute["initial"]
    assert relative["final"] < 0.1 * relative["initial"]
    # the fitted rates are positive and approach the extreme real parts of eig(L) from below
    assert 0 < absolute["rate"] <= absolute["predicted_rate"] * 1.001
    assert 0 < relative["rate"]
    assert relative["rate"] == pytest.approx(relative["predicted_rate"], rel=0.05)


@pytest.mark.slow
def test_exponential_rate_matches_the_linearisation_and_the_bound(tmp_path):
    report = experiments.run_exponential_rate(tmp_path, quick=True)
    assert _is_png(tmp_path / "exponential_rate" / "exponential_rate.png")
    records = json.loads((tmp_path / "exponential_rate" / "rates.json").read_text())
    assert len(records) == len(report.rows) == 4
    for rec in records:
        # the proposition: at least exponential with rate alpha k / 2 (for the distance)
        assert rec["average_rate"] >= rec["bound_rate"]
        assert rec["measured_rate"] >= rec["bound_rate"]
        # the linearisation -g'(0) (L kron I) predicts the tail of the simulated disagreement
        assert rec["linear_prediction_error"] < 1e-4
        lower = rec["g_prime_0"] * rec["lambda_2"]
        upper = rec["g_prime_0"] * rec["lambda_max"]
        assert 0.999 * lower <= rec["measured_rate"] <= 1.001 * upper
        # the slowest mode of Drake's linearization: measured to 1e-6 on every graph, weighted
        # ones included, and the linearization's rate is the closed form g'(0) lambda_2
        assert rec["relative_difference"] < 1e-6
        assert rec["linearisation_rate"] == pytest.approx(rec["closed_form_rate"], rel=1e-9)
        assert rec["linearisation_verdict"] == "stable"
        if rec["graph"] == 0:  # unweighted complete graph: L = n I - 1 1^T, rate g'(0) n
            assert rec["measured_rate"] == pytest.approx(rec["g_prime_0"] * 5, rel=1e-4)


@pytest.mark.slow
def test_fig1_and_fig2_write_figures_and_data(tmp_path):
    fig1 = experiments.run_fig1(tmp_path)
    fig2 = experiments.run_fig2(tmp_path)
    for name in ("fig1/fig1_first_absolute.png", "fig1/fig1_first_relative.png", "fig2/fig2.png"):
        assert _is_png(tmp_path / name)
    for report in (fig1, fig2):
        assert all(path.is_file() for path in report.files)
        assert len(report.rows) == 2
    for row in fig1.rows:  # consensus of G~ is the formation of G
        assert row["values"]["consensus_error"] < 1e-6
        assert row["values"]["formation_error"] < 1e-6
    for row in fig2.rows:
        assert row["values"]["final_disagreement"] < 1e-6
    result = SimulationResult.load(tmp_path / "fig1" / "fig1_first_absolute.npz")
    assert result.formation is not None and result.num_agents == 5


@pytest.mark.slow
def test_montecarlo_tiny_campaign_table_and_resume(tmp_path):
    report = experiments.run_montecarlo_ball(tmp_path, runs=3, workers=1)
    folder = tmp_path / "montecarlo_ball"
    assert _is_png(folder / "montecarlo_ball_evolution.png")
    assert [row["paper"] for row in report.rows] == ["1000/1000", "1000/1000"]
    for row, law in zip(report.rows, ("first_absolute", "first_relative"), strict=True):
        values = row["values"]
        assert row["ours"] == f"{values['successes']}/3"
        assert values["paper_successes"] == 1000 and values["runs"] == 3
        assert 0.0 <= values["clopper_pearson"][0] <= values["clopper_pearson"][1] <= 1.0
        assert values["successes_early_horizon"] <= values["successes"]
        # every stalled run's end state is linearized and counted (none stall from the ball)
        equilibria = values["stalled_equilibria"]
        assert equilibria["stable_equilibria"] + equilibria["saddles"] == equilibria["stalled_runs"]
        assert (folder / f"montecarlo_ball_{law}_equilibria.json").is_file()
        traces = np.load(folder / f"montecarlo_ball_{law}_traces.npz")
        assert traces["rotation"].shape[0] == 3
        assert traces["times"][-1] == pytest.approx(experiments.MONTE_CARLO_HORIZON)
    # resuming the same campaign runs nothing new and gives the same counts
    again = experiments.run_montecarlo_ball(tmp_path, runs=3, workers=1)
    assert [row["ours"] for row in again.rows] == [row["ours"] for row in report.rows]


@pytest.mark.slow
def test_sampled_noisy_switching_with_two_workers(tmp_path):
    report = experiments.run_sampled_noisy_switching(tmp_path, runs=2, workers=2)
    folder = tmp_path / "sampled_noisy_switching"
    assert _is_png(folder / "sampled_noisy_switching_first_relative.png")
    assert [row["ours"] for row in report.rows] == ["2/2", "2/2"]
    assert [row["paper"] for row in report.rows] == ["100/100", "100/100"]
    tolerance = experiments.NOISY_TOLERANCE_FACTOR * 0.1
    assert report.details["sampled_noisy_switching_first_absolute_criterion"][
        "rotation_tolerance"
    ] == pytest.approx(tolerance)


@pytest.mark.slow
def test_dynamic_level_converges(tmp_path):
    report = experiments.run_dynamic(tmp_path, quick=True)
    assert _is_png(tmp_path / "dynamic" / "dynamic.png")
    for row in report.rows:
        # quick mode: 8 s of the 15 s horizon
        assert row["values"]["rotation"] < 1e-2 and row["values"]["translation"] < 1e-2


# -- reproduce end to end -----------------------------------------------------------------------


@pytest.mark.slow
def test_reproduce_command_quick_only(tmp_path, capsys):
    argv = ["--output", str(tmp_path), "--quick", "--workers", "1"]
    assert cli.main(["reproduce", *argv, "--only", "counterexample", "fig2"]) == 0
    table = capsys.readouterr().out
    assert "| counterexample |" in table and "| fig2 |" in table
    markdown = (tmp_path / "results.md").read_text()
    assert "## Timings" in markdown and "| total |" in markdown
    payload = json.loads((tmp_path / "results.json").read_text())
    assert payload["mode"] == "quick"
    assert [e["name"] for e in payload["experiments"]] == ["fig2", "counterexample"]
    assert set(payload["timings_s"]) == {"fig2", "counterexample"}
    assert all(e["rows"] and e["files"] for e in payload["experiments"])


def test_reproduce_arguments_defaults_and_choices(capsys):
    parser = cli.build_parser()
    args = parser.parse_args(["reproduce"])
    assert (args.output, args.quick, args.workers, args.only) == ("results", False, 2, None)
    assert set(EXPERIMENTS) >= {"fig1", "montecarlo_haar", "montecarlo_ball", "fig2"}
    with pytest.raises(SystemExit):
        parser.parse_args(["reproduce", "--only", "fig9"])
    assert "invalid choice: 'fig9'" in capsys.readouterr().err


def test_reproduce_command_exit_codes(tmp_path, monkeypatch, capsys):
    assert cli.main(["reproduce", "--output", str(tmp_path), "--workers", "0"]) == 2
    assert "workers must be an integer >= 1, got 0" in capsys.readouterr().err

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "reproduce", interrupted)
    assert cli.main(["reproduce", "--output", str(tmp_path)]) == 130
    assert "run the same command again to resume" in capsys.readouterr().err
