"""The command line as argparse users expect it, and every argument checked before a run."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

from drake_consensus import cli
from drake_consensus.montecarlo import load_campaign

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
FIG1 = DIAGRAMS / "fig1_first_absolute.yaml"
COMMANDS = ("run", "draw", "montecarlo", "reproduce", "linearize")


def _error(capsys) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("warning:")]
    assert len(lines) == 1, err
    return lines[0]


def test_version_and_every_help_has_a_description_and_examples(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["--version"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("drake-consensus 0.") and "(drake 1." in out
    for name in COMMANDS:
        with pytest.raises(SystemExit):
            cli.main([name, "--help"])
        text = capsys.readouterr().out
        usage, _, rest = text.partition("\n\n")
        assert usage.startswith(f"usage: drake-consensus {name}")
        description = rest.split("\n\n")[0]
        assert len(description) > 80 and not description.startswith(("positional", "options"))
        assert "\nexamples:\n  drake-consensus " + name in text
        assert "SCENARIO" in usage or name == "reproduce"
        for flag in ("--output", "--horizon", "--workers"):
            for line in text.splitlines():
                if line.strip().startswith(flag + " "):
                    metavar = line.split()[1].rstrip(",")
                    expected = {"--output": ("DIR", "PATH"), "--horizon": ("SECONDS",)}
                    assert metavar in expected.get(flag, ("K",)), (name, line)


def test_a_bad_flag_prints_the_subcommand_usage(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["montecarlo", str(FIG1), "--runz", "3"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: drake-consensus montecarlo ")
    assert "drake-consensus montecarlo: error: unrecognized arguments: --runz 3" in err


def test_one_default_worker_count():
    parser = cli.build_parser()
    montecarlo = parser.parse_args(["montecarlo", "s.yaml"])
    reproduce = parser.parse_args(["reproduce"])
    assert montecarlo.workers == reproduce.workers == cli.DEFAULT_WORKERS
    assert parser.parse_args(["montecarlo", "s.yaml", "-o", "d"]).output == "d"
    assert parser.parse_args(["reproduce", "-o", "d"]).output == "d"


def test_draw_writes_into_the_current_folder_by_default(tmp_path, monkeypatch):
    before = (DIAGRAMS / "fig1_first_absolute.svg").stat().st_mtime_ns
    monkeypatch.chdir(tmp_path)
    assert cli.main(["draw", str(FIG1)]) == 0
    assert (tmp_path / "fig1_first_absolute.svg").read_text().startswith("<?xml")
    assert (DIAGRAMS / "fig1_first_absolute.svg").stat().st_mtime_ns == before
    assert cli.main(["draw", str(FIG1), "-o", "sub"]) == 0  # a folder
    assert (tmp_path / "sub" / "fig1_first_absolute.svg").is_file()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", str(FIG1), "-o", "{file}/out"], "is a file, not a folder"),
        (["run", str(FIG1), "-o", "{file}"], "a_file is a file, not a folder"),
        (["run", str(FIG1), "-o", "{tmp}/o", "--meshcat", "{tmp}"], "is a folder, expected a file"),
        (["run", str(FIG1), "-o", "{tmp}/o", "--meshcat", "{tmp}/m.txt"], "ending in .html"),
        (["montecarlo", str(FIG1), "-o", "{file}/mc"], "is a file, not a folder"),
        (["montecarlo", str(FIG1), "-o", "{tmp}/mc", "--store", "{tmp}"], "is a folder"),
        (["montecarlo", str(FIG1), "-o", "{tmp}/mc", "--confidence", "1.5"], "(0, 1), got 1.5"),
        (
            ["montecarlo", str(FIG1), "-o", "{tmp}/mc", "--workers", "0"],
            "--workers must be an integer >= 1",
        ),
        (["reproduce", "-o", "{file}/r"], "is a file, not a folder"),
        (["draw", str(FIG1), "-o", "{file}/d.svg"], "is a file, not a folder"),
        (["draw", str(FIG1), "-o", "{tmp}/d.gif"], "unsupported format '.gif'"),
    ],
)
def test_file_system_and_argument_errors_are_one_line_exit_2_before_any_run(
    tmp_path, capsys, argv, message
):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    argv = [arg.format(file=a_file, tmp=tmp_path) for arg in argv]
    assert cli.main(argv) == 2
    line = _error(capsys)
    assert line.startswith(f"drake-consensus {argv[0]}: error: ") and message in line, line
    assert not (tmp_path / "mc").exists() and not (tmp_path / "o").exists()


def test_an_unwritable_output_folder_is_refused_before_the_campaign(tmp_path, monkeypatch, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(
        cli.os, "access", lambda path, mode: path != locked and real_access(path, mode)
    )
    assert cli.main(["montecarlo", str(FIG1), "-o", str(locked / "mc"), "--runs", "1"]) == 2
    assert f"{locked} is not writable" in _error(capsys)
    assert list(locked.iterdir()) == []


def test_workers_above_the_cpu_count_warn(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli.os, "cpu_count", lambda: 2)
    argv = ["montecarlo", str(FIG1), "-o", str(tmp_path), "--runs", "1", "--workers", "3"]
    code = cli.main([*argv, "--horizon", "0.2", "--no-progress"])
    assert code == 0
    err = capsys.readouterr().err
    assert "warning: --workers 3 is more than the 2 CPUs of this machine" in err


def test_a_store_line_with_a_non_integer_run_index_is_a_clear_error(tmp_path, capsys):
    argv = ["montecarlo", str(FIG1), "-o", str(tmp_path), "--runs", "1", "--workers", "1"]
    assert cli.main([*argv, "--horizon", "0.2", "--no-progress"]) == 0
    store = tmp_path / "campaign.jsonl"
    lines = store.read_text().splitlines()
    run = json.loads(lines[-1])
    assert run["type"] == "run"
    run["run_index"] = "0"
    lines[-1] = json.dumps(run)
    store.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"has run_index '0', expected an integer >= 0"):
        load_campaign(store)
    capsys.readouterr()
    assert cli.main([*argv, "--horizon", "0.2", "--no-progress"]) == 2  # resuming: one line
    assert "has run_index '0'" in _error(capsys)


@pytest.mark.slow
def test_the_installed_command_prints_its_version():
    exe = pathlib.Path(sys.executable).with_name("drake-consensus")
    command = [str(exe)] if exe.exists() else [sys.executable, "-m", "drake_consensus.cli"]
    completed = subprocess.run([*command, "--version"], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0 and completed.stdout.startswith("drake-consensus ")
