"""The drake-consensus command: run and draw into tmp_path, errors with exit code 2."""

import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from drake_consensus import cli, drawing
from drake_consensus.results import SimulationResult

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
FIG1 = DIAGRAMS / "fig1_first_absolute.yaml"


@pytest.mark.slow
def test_run_writes_result_plots_and_scenario(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["run", str(FIG1), "--output", str(out), "--horizon", "0.5", "--seed", "4"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "max geodesic disagreement" in printed and "fig1_first_absolute" in printed
    for name in (
        "result.npz",
        "scenario.yaml",
        "formation_vs_consensus.png",
        "rotation_errors.png",
        "translations.png",
        "disagreement.png",
    ):
        assert (out / name).is_file(), name
    result = SimulationResult.load(out / "result.npz")
    assert result.times[-1] == pytest.approx(0.5)
    assert "seed: 4" in (out / "scenario.yaml").read_text()
    assert "horizon: 0.5" in result.scenario_yaml
    assert (out / "formation_vs_consensus.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_run_sampled_writes_sampled_plot(tmp_path):
    out = tmp_path / "s"
    path = DIAGRAMS / "sampled_noisy_switching_first_absolute.yaml"
    assert cli.main(["run", str(path), "-o", str(out), "--horizon", "0.3"]) == 0
    assert (out / "sampled.png").is_file()
    result = SimulationResult.load(out / "result.npz")
    np.testing.assert_allclose(result.sample_times, [0.0, 0.1, 0.2, 0.3])
    assert result.measured_poses is not None


def test_draw_svg_and_dot(tmp_path):
    assert shutil.which("dot"), (
        "graphviz's dot is required (run.sh installs it: apt-get install graphviz)"
    )
    svg = tmp_path / "d.svg"
    assert cli.main(["draw", str(FIG1), "--output", str(svg)]) == 0
    assert "<svg" in svg.read_text() and "agent_0" in svg.read_text()
    dot = tmp_path / "d.dot"
    assert cli.main(["draw", str(FIG1), "-o", str(dot), "--max-depth", "2"]) == 0
    assert dot.read_text().startswith("digraph")


def test_draw_without_dot_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(drawing.shutil, "which", lambda name: None)
    assert cli.main(["draw", str(FIG1), "-o", str(tmp_path / "x.svg")]) == 2
    assert "Graphviz 'dot' was not found" in capsys.readouterr().err


def test_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("graph: {kind: rnd}\n")
    assert cli.main(["run", str(bad), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drake-consensus run: error: ") and err.count("\n") == 1
    assert "graph.kind" in err and "'rnd'" in err and "switching_random" in err
    assert cli.main(["run", str(tmp_path / "missing.yaml")]) == 2
    assert "scenario file not found" in capsys.readouterr().err
    assert cli.main(["draw", str(FIG1), "-o", str(tmp_path / "x.gif")]) == 2
    assert "unsupported format" in capsys.readouterr().err


def test_every_subcommand_is_registered_with_its_arguments(capsys):
    for name in ("run", "draw", "montecarlo", "reproduce"):
        with pytest.raises(SystemExit) as exit_info:
            cli.main([name, "--help"])
        assert exit_info.value.code == 0
        assert f"usage: drake-consensus {name}" in capsys.readouterr().out
    parser = cli.build_parser()
    args = parser.parse_args(["montecarlo", "s.yaml"])
    assert (args.runs, args.workers, args.output, args.store) == (
        100,
        cli.DEFAULT_WORKERS,
        "montecarlo",
        None,
    )
    assert (args.rotation_tolerance, args.translation_tolerance) == (1e-3, 1e-3)
    assert (args.interval, args.on_error, args.confidence) == ("clopper-pearson", "raise", 0.95)
    with pytest.raises(SystemExit):
        parser.parse_args(["montecarlo", "s.yaml", "--interval", "bayes"])
    with pytest.raises(SystemExit):  # unknown options are argparse errors, not ignored
        cli.main(["montecarlo", "s.yaml", "--anything"])
    assert "unrecognized arguments: --anything" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_help():
    exe = pathlib.Path(sys.executable).with_name("drake-consensus")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "drake_consensus.cli"]
    completed = subprocess.run([*command, "--help"], capture_output=True, text=True, check=False)
    assert completed.returncode == 0
    for name in ("run", "draw", "montecarlo", "reproduce"):
        assert name in completed.stdout
