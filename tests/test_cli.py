"""The drake-consensus command: run and draw into tmp_path, errors with exit code 2."""

import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from drake_consensus import cli
from drake_consensus.results import SimulationResult

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
FIG1 = DIAGRAMS / "fig1_first_absolute.yaml"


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
    monkeypatch.setattr(cli.shutil, "which", lambda name: None)
    assert cli.main(["draw", str(FIG1), "-o", str(tmp_path / "x.svg")]) == 2
    assert "Graphviz 'dot' was not found" in capsys.readouterr().err


def test_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("graph: {kind: rnd}\n")
    assert cli.main(["run", str(bad), "-o", str(tmp_path / "o")]) == 2
    assert "graph.kind: 'rnd' is not one of" in capsys.readouterr().err
    assert cli.main(["run", str(tmp_path / "missing.yaml")]) == 2
    assert "scenario file not found" in capsys.readouterr().err
    assert cli.main(["draw", str(FIG1), "-o", str(tmp_path / "x.gif")]) == 2
    assert "unsupported format" in capsys.readouterr().err


def test_unavailable_subcommand_exits_2(monkeypatch, capsys):
    monkeypatch.setitem(
        cli._LAZY_COMMANDS, "montecarlo", ("drake_consensus._no_such_module", "add", "cmd", "help")
    )
    assert cli.main(["montecarlo", "--anything"]) == 2
    assert "'montecarlo' is not available yet" in capsys.readouterr().err


def test_lazy_subcommands_are_registered():
    parser = cli.build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert {"run", "draw", "montecarlo", "reproduce"} <= set(choices)


def test_console_script_help():
    exe = pathlib.Path(sys.executable).with_name("drake-consensus")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "drake_consensus.cli"]
    completed = subprocess.run([*command, "--help"], capture_output=True, text=True, check=False)
    assert completed.returncode == 0
    assert "run" in completed.stdout and "draw" in completed.stdout
