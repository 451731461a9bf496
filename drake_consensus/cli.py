"""The ``drake-consensus`` console command.

Subcommands:

- ``run SCENARIO.yaml [--output DIR] [--horizon T] [--seed S] [--meshcat FILE.html]``: simulate,
  write ``result.npz``, the plots (PNG) and the resolved ``scenario.yaml`` into DIR, print a summary
  with the final disagreement. Plots: ``formation_vs_consensus``, ``translations``,
  ``disagreement`` always; ``rotation_errors`` (Fig. 2) on the kinematic level;
  ``dynamic_consensus`` (the Section 7 figure) and ``velocities`` on the dynamic level;
  ``sampled`` with sampled measurements; with ``--meshcat`` also a 3-D animation of the agents
  (:func:`drake_consensus.visualization.animate_result`, self-contained HTML);
- ``draw SCENARIO.yaml [--output FILE.svg] [--max-depth N]``: the block diagram through
  Graphviz's ``dot`` (``.svg``, ``.png``, ``.pdf`` or ``.dot`` for the raw text);
- ``montecarlo ...`` (:mod:`drake_consensus.montecarlo`) and ``reproduce ...``
  (:mod:`drake_consensus.experiments`), imported lazily.

Exit codes: 0 success, 1 simulation/drawing failure, 2 bad input (invalid scenario, missing
tool, unavailable subcommand).
"""

from __future__ import annotations

import argparse
import importlib
import pathlib
import re
import shutil
import subprocess
import sys
import warnings

__all__ = ["build_parser", "main"]

_LAZY_COMMANDS = {
    "montecarlo": (
        "drake_consensus.montecarlo",
        "add_montecarlo_arguments",
        "montecarlo_command",
        "Monte Carlo campaigns over seeds (success rates, resumable store)",
    ),
    "reproduce": (
        "drake_consensus.experiments",
        "add_reproduce_arguments",
        "reproduce_command",
        "reproduce the paper's experiments and figures",
    ),
}


class _UsageError(Exception):
    """Bad input from the user: printed without a traceback, exit code 2."""


def _add_run(subparsers):
    p = subparsers.add_parser("run", help="simulate a scenario and save result, plots, scenario")
    p.add_argument("scenario", help="scenario YAML file (see diagrams/)")
    p.add_argument("--output", "-o", default=None, help="output directory (default: ./<name>)")
    p.add_argument("--horizon", type=float, default=None, help="override the horizon [s]")
    p.add_argument("--seed", type=int, default=None, help="override the seed")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument(
        "--meshcat",
        metavar="FILE.html",
        default=None,
        help="also write a 3-D Meshcat animation of the agents (self-contained HTML)",
    )
    p.set_defaults(func=_run_command)


def _add_draw(subparsers):
    p = subparsers.add_parser("draw", help="draw the scenario's block diagram with Graphviz")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument(
        "--output",
        "-o",
        default=None,
        help="output file (.svg, .png, .pdf or .dot; default: <scenario>.svg)",
    )
    p.add_argument("--max-depth", type=int, default=1, help="Graphviz depth of nested diagrams")
    p.set_defaults(func=_draw_command)


def _add_lazy(subparsers, name):
    module_name, add_name, command_name, help_text = _LAZY_COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
        add = getattr(module, add_name)
        command = getattr(module, command_name)
    except (ImportError, AttributeError) as error:
        reason = f"{module_name}.{add_name}/{command_name}: {error}"
        p = subparsers.add_parser(name, help=f"{help_text} (not available yet)", add_help=False)
        p.set_defaults(
            func=lambda args, reason=reason, name=name: _unavailable(name, reason), placeholder=True
        )
        return
    p = subparsers.add_parser(name, help=help_text)
    add(p)
    p.set_defaults(func=command)


def _unavailable(name, reason):
    raise _UsageError(f"'{name}' is not available yet ({reason})")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``drake-consensus``."""
    parser = argparse.ArgumentParser(
        prog="drake-consensus",
        description="Consensus and formation control on SE(3) as Drake block diagrams.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    _add_run(subparsers)
    _add_draw(subparsers)
    for name in _LAZY_COMMANDS:
        _add_lazy(subparsers, name)
    return parser


def _load(path, overrides=None):
    from .scenario import load_scenario

    if not pathlib.Path(path).is_file():
        raise _UsageError(f"{path}: scenario file not found")
    try:
        return load_scenario(pathlib.Path(path), overrides=overrides)
    except ValueError as error:
        raise _UsageError(str(error)) from None


def _run_command(args) -> int:
    from . import plotting
    from .scenario import dump_scenario
    from .simulation import simulate

    overrides = {}
    if args.horizon is not None:
        overrides["horizon"] = float(args.horizon)
    if args.seed is not None:
        overrides["seed"] = int(args.seed)
    scenario = _load(args.scenario, overrides)
    output = pathlib.Path(args.output if args.output is not None else scenario.name)
    output.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = simulate(scenario)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    dump_scenario(scenario, output / "scenario.yaml")
    npz = result.save(output / "result.npz")
    written = [npz, output / "scenario.yaml"]
    if not args.no_plots:
        if scenario.level == "dynamic":
            figures = {
                "dynamic_consensus": plotting.plot_dynamic_consensus([result]),
                "velocities": plotting.plot_velocities(result),
            }
        else:
            figures = {"rotation_errors": plotting.plot_rotation_errors(result)}
        figures.update(
            formation_vs_consensus=plotting.plot_formation_vs_consensus(result),
            translations=plotting.plot_translations(result),
            disagreement=plotting.plot_disagreement(result),
        )
        if result.sample_times.size:
            figures["sampled"] = plotting.plot_sampled(result)
        for name, fig in figures.items():
            written.append(plotting.save_figure(fig, output / f"{name}.png"))
    if args.meshcat is not None:
        from .visualization import animate_result

        animate_result(result, args.meshcat)
        written.append(pathlib.Path(args.meshcat))
        print(f"wrote the Meshcat animation to {args.meshcat}")
    summary = result.final_summary()
    law = result.metadata.get("law", "")
    wall = result.metadata.get("wall_time_s", float("nan"))
    print(f"scenario {scenario.name}: {law}, {scenario.num_agents} agents, seed {scenario.seed}")
    print(
        f"t = {summary['time']:g} s: "
        f"max geodesic disagreement {summary['max_geodesic_disagreement']:.3e} rad, "
        f"translation disagreement {summary['translation_disagreement']:.3e} m, "
        f"formation error {summary['formation_error']:.3e}"
    )
    print(f"simulated in {wall:.2f} s; wrote {len(written)} files to {output}")
    return 0


def _short_class_names(dot_text: str) -> str:
    """Drop the module path of Python leaf systems in Graphviz labels (``a.b.Class`` -> ``Class``).

    Drake labels a Python system with its fully qualified class name, which makes the boxes of
    the drawing several times wider than their ports; the system names (``agent_0``, ...) stay.
    """
    return re.sub(r"<B>(?:[A-Za-z_]\w*\.)+([A-Za-z_]\w*)</B>", r"<B>\1</B>", dot_text)


def _draw_command(args) -> int:
    from .builders import build_diagram

    scenario = _load(args.scenario)
    if args.max_depth < 0:
        raise _UsageError(f"--max-depth must be >= 0, got {args.max_depth}")
    output = (
        pathlib.Path(args.output)
        if args.output
        else pathlib.Path(args.scenario).with_suffix(".svg")
    )
    fmt = output.suffix.lstrip(".").lower() or "svg"
    if fmt not in ("svg", "png", "pdf", "dot"):
        raise _UsageError(
            f"--output: unsupported format {output.suffix!r}; use .svg, .png, .pdf or .dot"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        built = build_diagram(scenario)
    dot_text = _short_class_names(built.diagram.GetGraphvizString(max_depth=args.max_depth))
    output.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "dot":
        output.write_text(dot_text)
    else:
        dot = shutil.which("dot")
        if dot is None:
            raise _UsageError(
                "Graphviz 'dot' was not found on PATH (install graphviz, e.g. apt-get install "
                "graphviz); use --output FILE.dot to write the Graphviz text instead"
            )
        completed = subprocess.run(
            [dot, f"-T{fmt}", "-o", str(output)],
            input=dot_text.encode(),
            capture_output=True,
            check=False,
        )
        if completed.returncode != 0:
            print(f"dot failed: {completed.stderr.decode(errors='replace')}", file=sys.stderr)
            return 1
    print(f"wrote {output}")
    return 0


def main(argv=None) -> int:
    """Entry point of ``drake-consensus``; returns the exit code."""
    parser = build_parser()
    args, unknown = parser.parse_known_args(argv)
    if unknown and not getattr(args, "placeholder", False):
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    try:
        code = args.func(args)
    except _UsageError as error:
        print(f"drake-consensus {args.command}: error: {error}", file=sys.stderr)
        return 2
    return 0 if code is None else int(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
