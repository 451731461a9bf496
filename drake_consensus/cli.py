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
- ``montecarlo SCENARIO.yaml [--runs N] [--workers K] [--output DIR] ...``: a Monte Carlo
  campaign (:func:`drake_consensus.montecarlo.run_campaign`) with its store in
  ``DIR/campaign.jsonl`` (resumed when run again), a table on stdout, ``summary.json`` and
  ``histograms.png`` in DIR; exit 130 when interrupted (finished runs are kept);
  ``--scheduler tcp://HOST:PORT`` runs it on a Dask cluster, ``--path single`` one simulation
  per run (default: the vectorized ensemble when the scenario allows it);
- ``linearize SCENARIO.yaml [--at initial|final|consensus] [--angle THETA] [--json]``: Drake's
  linearization of the closed loop on the scenario's fixed graph
  (:func:`drake_consensus.analysis.linearize_scenario`): the disagreement spectrum with the
  consensus directions projected out, the rate it predicts and a verdict (stable / unstable /
  marginal); ``--json`` prints exactly ``{"eigenvalues": [[re, im], ...], "rate": r,
  "verdict": "..."}``;
- ``reproduce [--output DIR] [--quick] [--workers K] [--only NAME ...]``: the paper's experiments
  (:func:`drake_consensus.experiments.reproduce`); exit 130 when interrupted (campaign stores
  resume).

All argument parsing of the project is here; the library functions raise ``ValueError``, which
becomes a one-line message. Exit codes: 0 success, 1 simulation/drawing failure, 2 bad input
(invalid scenario or argument, missing tool), 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import pathlib
import sys
import textwrap
import warnings

from . import analysis, drawing, plotting
from .build import build_diagram
from .experiments import EXPERIMENTS, QUICK_RUNS, reproduce
from .guards import NonFiniteError, RunBudgetExceeded
from .montecarlo import (
    CHUNK_SIZE,
    INTERVAL_METHODS,
    PATHS,
    CampaignInterrupted,
    SuccessCriterion,
    run_campaign,
)
from .scenario import dump_scenario, load_scenario
from .simulation import simulate
from .visualization import animate_result

__all__ = ["build_parser", "main"]


class _UsageError(Exception):
    """Bad input from the user: printed without a traceback, exit code 2."""


class _RunFailure(Exception):
    """A simulation stopped by its guard (non-finite state, budget): one line, exit code 1."""


def _add_parser(subparsers, name, *, help, description, examples):
    """A subcommand parser with a description and an examples section in its ``--help``."""
    parser = subparsers.add_parser(
        name,
        help=help,
        description=textwrap.fill(description, 88),
        epilog="examples:\n" + "\n".join(f"  {line}" for line in examples),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(subparser=parser)  # errors after parsing print this usage
    return parser


def _add_scenario(parser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario YAML file (see diagrams/)")


def _add_output(parser, default: str, what: str) -> None:
    parser.add_argument(
        "--output", "-o", default=default, metavar="DIR", help=f"output folder for {what}"
    )


def _add_horizon_seed(parser, seed_help: str) -> None:
    parser.add_argument(
        "--horizon",
        type=float,
        default=None,
        metavar="SECONDS",
        help="override the scenario's horizon [s]",
    )
    parser.add_argument("--seed", type=int, default=None, metavar="SEED", help=seed_help)


def _add_run(subparsers):
    p = _add_parser(
        subparsers,
        "run",
        help="simulate a scenario and save result, plots, scenario",
        description=(
            "Simulate a scenario with Drake's Simulator and write result.npz, the resolved "
            "scenario.yaml and the plots (PNG) into DIR; print the final disagreement. A run "
            "that becomes non-finite or exceeds its budget (DRAKE_CONSENSUS_BUDGET) stops with "
            "one line and exit code 1."
        ),
        examples=[
            "drake-consensus run diagrams/fig1_first_absolute.yaml -o out/fig1",
            "drake-consensus run diagrams/fig1_first_relative.yaml --horizon 5 --seed 3",
            "drake-consensus run diagrams/fig1_first_absolute.yaml --meshcat out/fig1.html",
        ],
    )
    _add_scenario(p)
    _add_output(p, None, "the result and plots (default: ./<scenario name>)")
    _add_horizon_seed(p, "override the scenario's seed")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument(
        "--meshcat",
        metavar="FILE",
        default=None,
        help="also write a 3-D Meshcat animation of the agents (self-contained .html)",
    )
    p.set_defaults(func=_run_command)


def _add_draw(subparsers):
    p = _add_parser(
        subparsers,
        "draw",
        help="draw the scenario's block diagram with Graphviz",
        description=(
            "Draw the block diagram of a scenario with Graphviz's dot (short class names, "
            "deterministic: the same scenario always gives the same file). Writes "
            "<scenario>.svg into the current folder, or into DIR, or to FILE when -o ends in "
            ".svg, .png, .pdf or .dot (the Graphviz text)."
        ),
        examples=[
            "drake-consensus draw diagrams/sampled_noisy_switching_first_absolute.yaml",
            "drake-consensus draw diagrams/fig1_first_absolute.yaml -o out/",
            "drake-consensus draw diagrams/dynamic_multibody_plant.yaml -o plant.png",
        ],
    )
    _add_scenario(p)
    p.add_argument(
        "--output",
        "-o",
        default=None,
        metavar="PATH",
        help="output folder, or file ending in .svg, .png, .pdf or .dot (default: ./)",
    )
    p.add_argument(
        "--max-depth",
        type=int,
        default=1,
        metavar="N",
        help="levels of nested diagrams drawn (default 1)",
    )
    p.set_defaults(func=_draw_command)


DEFAULT_WORKERS = 2
"""Worker processes of ``montecarlo`` and ``reproduce`` unless ``--workers`` is given (the
records do not depend on it)."""


def _add_workers(parser) -> None:
    parser.add_argument(
        "--workers",
        type=int,
        default=DEFAULT_WORKERS,
        metavar="K",
        help=f"worker processes (default {DEFAULT_WORKERS}; a warning above the CPU count)",
    )


def _add_montecarlo(subparsers):
    p = _add_parser(
        subparsers,
        "montecarlo",
        help="Monte Carlo campaigns over seeds (success rates, resumable store)",
        description=(
            "Run N simulations of a scenario with seeds derived from the campaign seed, judge "
            "each (consensus within the tolerances at the horizon, else a failure class), and "
            "write the store DIR/campaign.jsonl (resumed when run again), summary.json and "
            "histograms.png into DIR; print the success rate with its confidence interval. "
            "Exit 130 when interrupted (finished runs are kept)."
        ),
        examples=[
            "drake-consensus montecarlo diagrams/montecarlo_haar_first_absolute.yaml --runs 1000",
            "drake-consensus montecarlo diagrams/montecarlo_ball_first_relative.yaml -o out/ball "
            "--workers 1",
            "drake-consensus montecarlo SCENARIO --scheduler tcp://127.0.0.1:8786",
        ],
    )
    _add_scenario(p)
    p.add_argument(
        "--runs", type=int, default=100, metavar="N", help="number of runs (default 100)"
    )
    _add_workers(p)
    _add_output(
        p, "montecarlo", "the store, summary.json and histograms.png (default ./montecarlo)"
    )
    p.add_argument(
        "--store",
        default=None,
        metavar="FILE",
        help="JSON Lines store to append to / resume from (default DIR/campaign.jsonl)",
    )
    _add_horizon_seed(p, "campaign seed (default: the scenario's seed)")
    defaults = SuccessCriterion()
    for what, metavar, unit, signal in (
        ("rotation", "RAD", "rad", "max geodesic disagreement"),
        ("translation", "M", "m", "translation disagreement"),
    ):
        default = getattr(defaults, f"{what}_tolerance")
        p.add_argument(
            f"--{what}-tolerance",
            type=float,
            default=default,
            metavar=metavar,
            help=f"consensus tolerance on the {signal} (default {default:g} {unit})",
        )
    p.add_argument(
        "--confidence",
        type=float,
        default=0.95,
        metavar="LEVEL",
        help="confidence level of the success-rate interval, in (0, 1) (default 0.95)",
    )
    p.add_argument(
        "--interval",
        choices=INTERVAL_METHODS,
        default="clopper-pearson",
        metavar="METHOD",
        help=f"interval method, one of {', '.join(INTERVAL_METHODS)} (default clopper-pearson)",
    )
    p.add_argument(
        "--on-error",
        choices=("raise", "record"),
        default="raise",
        metavar="raise|record",
        help="a run that raises stops the campaign (raise) or is stored as class 'error' (record)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run the chunks on the workers of this running Dask scheduler (needs the "
        "'distributed' package; --workers is then ignored)",
    )
    p.add_argument(
        "--path",
        choices=PATHS,
        default="auto",
        metavar="|".join(PATHS),
        help="auto (default): many runs in one vectorized simulation when the scenario allows "
        "it (kinematic, continuous measurement, fixed graph); single: one simulation per run",
    )
    p.add_argument(
        "--no-early-stop",
        action="store_true",
        help="integrate every run to the horizon (default: law (10) runs stop once decided)",
    )
    p.add_argument(
        "--chunk-size",
        type=int,
        default=None,
        metavar="N",
        help=f"runs per vectorized block (default {CHUNK_SIZE}; the records depend on it)",
    )
    p.set_defaults(func=_montecarlo_command)


def _add_reproduce(subparsers):
    p = _add_parser(
        subparsers,
        "reproduce",
        help="reproduce the paper's experiments and figures",
        description=(
            "Run the paper's experiments from the scenario files in diagrams/ (or "
            "DRAKE_CONSENSUS_DIAGRAMS) at the paper's sizes and write figures (PNG), raw data "
            "and results.md / results.json (ours next to the paper's) into DIR. Exit 130 when "
            "interrupted (the Monte Carlo stores resume)."
        ),
        examples=[
            "drake-consensus reproduce",
            "drake-consensus reproduce --quick -o out/quick",
            "drake-consensus reproduce --only fig1 counterexample --workers 1",
        ],
    )
    _add_output(p, "results", "figures, data and the results table (default ./results)")
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"reduced sizes ({QUICK_RUNS} Monte Carlo runs instead of 1000, 10 instead of 100)",
    )
    _add_workers(p)
    p.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        choices=list(EXPERIMENTS),
        default=None,
        help=f"run only these experiments (of {', '.join(EXPERIMENTS)})",
    )
    p.set_defaults(func=_reproduce_command)


def _add_linearize(subparsers):
    p = _add_parser(
        subparsers,
        "linearize",
        help="spectrum, rate and stability of the closed loop linearized with Drake",
        examples=[
            "drake-consensus linearize diagrams/fig1_first_relative.yaml",
            "drake-consensus linearize diagrams/fig1_first_absolute.yaml --at consensus "
            "--angle 3.0 --json",
        ],
        description=(
            "Linearize the scenario's closed loop (fixed graph, continuous measurements) with "
            "Drake in the agents' body tangent coordinates and print the spectrum of the "
            "disagreement dynamics (consensus directions projected out), the rate -max Re "
            "lambda and the verdict. At 'consensus' (default) every agent sits at agent 1's "
            "(index 0) initial formation coordinate G~_0(0) (with --angle: a rotation of that "
            "angle about its axis); 'initial' and 'final' (after simulating the horizon) are "
            "generally not equilibria: there the first-order Taylor approximation is used, and "
            "said."
        ),
    )
    _add_scenario(p)
    p.add_argument(
        "--at",
        choices=list(analysis.LINEARIZATION_POINTS),
        metavar="|".join(analysis.LINEARIZATION_POINTS),
        default="consensus",
        help="where to linearize (default consensus)",
    )
    p.add_argument(
        "--angle",
        type=float,
        default=None,
        metavar="THETA",
        help="with --at consensus: angle of the common rotation (rad, in [0, pi])",
    )
    p.add_argument(
        "--horizon",
        type=float,
        default=None,
        metavar="SECONDS",
        help="override the scenario's horizon [s]",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help='print only {"eigenvalues": [[re, im], ...], "rate": r, "verdict": "..."}',
    )
    p.set_defaults(func=_linearize_command)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``drake-consensus``."""
    parser = argparse.ArgumentParser(
        prog="drake-consensus",
        description="Consensus and formation control on SE(3) as Drake block diagrams.",
        epilog="run 'drake-consensus COMMAND --help' for a command's options and examples",
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"%(prog)s {_package_version()} (drake {_package_version('drake')})",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    _add_run(subparsers)
    _add_draw(subparsers)
    _add_montecarlo(subparsers)
    _add_reproduce(subparsers)
    _add_linearize(subparsers)
    return parser


def _package_version(name: str = "drake_consensus") -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover (not installed)
        return "unknown"


def _check_output_dir(path, flag: str) -> pathlib.Path:
    """``path`` can be created as a folder and written to (checked before any run)."""
    path = pathlib.Path(path)
    if path.exists() and not path.is_dir():
        raise _UsageError(f"{flag} {path}: {path} is a file, not a folder")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise _UsageError(f"{flag} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise _UsageError(f"{flag} {path}: {existing} is not writable")
    return path


def _check_output_file(path, flag: str, suffixes=None) -> pathlib.Path:
    """``path`` can be written as a file (its folder checked as :func:`_check_output_dir`)."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise _UsageError(f"{flag} {path}: is a folder, expected a file")
    if suffixes and path.suffix.lower() not in suffixes:
        raise _UsageError(f"{flag} {path}: expected a file ending in {' or '.join(suffixes)}")
    if path.exists() and not os.access(path, os.W_OK):
        raise _UsageError(f"{flag} {path}: is not writable")
    _check_output_dir(path.parent, flag)
    return path


def _check_workers(workers: int) -> None:
    if workers < 1:
        raise _UsageError(f"--workers must be an integer >= 1, got {workers}")
    cpus = os.cpu_count() or 1
    if workers > cpus:
        print(
            f"warning: --workers {workers} is more than the {cpus} CPUs of this machine; the "
            "runs share them (same results, no faster)",
            file=sys.stderr,
        )


def _load(path, overrides=None):
    if not pathlib.Path(path).is_file():
        raise _UsageError(f"{path}: scenario file not found")
    try:
        return load_scenario(pathlib.Path(path), overrides=overrides)
    except ValueError as error:
        raise _UsageError(str(error)) from None


def _run_command(args) -> int:
    overrides = {}
    if args.horizon is not None:
        overrides["horizon"] = float(args.horizon)
    if args.seed is not None:
        overrides["seed"] = int(args.seed)
    scenario = _load(args.scenario, overrides)
    output = _check_output_dir(args.output if args.output is not None else scenario.name, "-o")
    if args.meshcat is not None:
        _check_output_file(args.meshcat, "--meshcat", (".html",))
    output.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = simulate(scenario)
        except (NonFiniteError, RunBudgetExceeded) as error:
            failure = error
        else:
            failure = None
    for w in caught:
        if not issubclass(w.category, RuntimeWarning):  # numpy's overflow before a NaN
            print(f"warning: {w.message}", file=sys.stderr)
    if failure is not None:
        raise _RunFailure(str(failure))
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


def _draw_command(args) -> int:
    scenario = _load(args.scenario)
    if args.max_depth < 0:
        raise _UsageError(f"--max-depth must be >= 0, got {args.max_depth}")
    name = pathlib.Path(args.scenario).with_suffix(".svg").name
    if args.output is None:
        output = pathlib.Path(name)
    elif pathlib.Path(args.output).suffix:
        output = pathlib.Path(args.output)
        if output.suffix.lstrip(".").lower() not in drawing.FORMATS:
            raise _UsageError(
                f"-o: unsupported format {output.suffix!r}; use .svg, .png, .pdf or .dot"
            )
    else:
        output = _check_output_dir(args.output, "-o") / name
    _check_output_file(output, "-o")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        built = build_diagram(scenario)
    dot_text = drawing.diagram_dot(built.diagram, max_depth=args.max_depth)
    output.parent.mkdir(parents=True, exist_ok=True)
    try:
        drawing.render(dot_text, output)
    except ValueError as error:
        if "not found on PATH" in str(error):
            raise _UsageError(str(error)) from None
        print(f"drake-consensus draw: error: {error}", file=sys.stderr)
        return 1
    print(f"wrote {output}")
    return 0


def _montecarlo_command(args) -> int:
    """Run the campaign, print its table, write summary.json and histograms.png.

    Returns 0 on completion, 130 when interrupted (the finished runs are kept in the store).
    """
    output = _check_output_dir(args.output, "-o")
    store = _check_output_file(args.store if args.store else output / "campaign.jsonl", "--store")
    if not 0.0 < args.confidence < 1.0:
        raise _UsageError(f"--confidence must be in (0, 1), got {args.confidence:g}")
    _check_workers(args.workers)
    scenario = _load(args.scenario)
    try:
        criterion = SuccessCriterion(
            rotation_tolerance=args.rotation_tolerance,
            translation_tolerance=args.translation_tolerance,
        )
        summary = run_campaign(
            scenario,
            runs=args.runs,
            workers=args.workers,
            store=store,
            campaign_seed=args.seed,
            horizon=args.horizon,
            progress=not args.no_progress,
            criterion=criterion,
            on_error=args.on_error,
            confidence=args.confidence,
            interval_method=args.interval,
            scheduler=args.scheduler,
            path=args.path,
            early_stop=False if args.no_early_stop else "auto",
            chunk_size=args.chunk_size,
        )
        status = 0
    except CampaignInterrupted as interrupted:
        print(f"montecarlo: {interrupted}", file=sys.stderr)
        summary, status = interrupted.summary, 130
    except ValueError as error:
        raise _UsageError(str(error)) from None
    print(summary.to_table())
    output.mkdir(parents=True, exist_ok=True)
    (output / "summary.json").write_text(json.dumps(summary.to_dict(), indent=2) + "\n")
    summary.plot(output / "histograms.png")
    print(
        f"store: {store}\nsummary: {output / 'summary.json'}\n"
        f"histograms: {output / 'histograms.png'}"
    )
    return status


def _linearize_command(args) -> int:
    overrides = {} if args.horizon is None else {"horizon": float(args.horizon)}
    scenario = _load(args.scenario, overrides)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            lin = analysis.linearize_scenario(scenario, args.at, angle=args.angle)
        except ValueError as error:
            raise _UsageError(str(error)) from None
    if args.json:
        print(json.dumps(lin.to_json()))
        return 0
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    point = {"consensus": "a consensus point", "initial": "the initial state"}.get(
        args.at, f"the state at the horizon t = {scenario.horizon:g} s"
    )
    if args.at == "consensus" and args.angle is not None:
        point += f" (common rotation angle {args.angle:g} rad)"
    print(f"{scenario.name}: linearized at {point} with Drake's {lin.method}")
    if not lin.at_equilibrium:
        print(
            f"  not an equilibrium (max |f0| = {abs(lin.f0).max():.3g}): first-order Taylor "
            "approximation, the spectrum describes the local flow only"
        )
    print(
        f"  {lin.A.shape[0]} tangent coordinates, {lin.consensus_basis.shape[1]} consensus "
        f"directions projected out, {lin.eigenvalues.size} disagreement eigenvalues"
    )
    print(f"  verdict: {lin.verdict}; rate -max Re lambda = {lin.rate:.6g} 1/s")
    shown = lin.eigenvalues[:12]
    text = ", ".join(f"{z.real:.6g}{z.imag:+.6g}i" for z in shown)
    more = f", ... ({lin.eigenvalues.size - shown.size} more)" if lin.eigenvalues.size > 12 else ""
    print(f"  eigenvalues (largest real part first): {text}{more}")
    return 0


def _reproduce_command(args) -> int:
    _check_output_dir(args.output, "-o")
    _check_workers(args.workers)
    try:
        reproduce(args.output, quick=args.quick, workers=args.workers, only=args.only)
    except KeyboardInterrupt:
        print(
            "reproduce: interrupted; finished Monte Carlo runs are kept in the stores, run the "
            "same command again to resume",
            file=sys.stderr,
        )
        return 130
    except ValueError as error:
        raise _UsageError(str(error)) from None
    return 0


def main(argv=None) -> int:
    """Entry point of ``drake-consensus``; returns the exit code."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # the subcommand's usage, not the top-level one
        args.subparser.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        code = args.func(args)
    except _UsageError as error:
        print(f"drake-consensus {args.command}: error: {error}", file=sys.stderr)
        return 2
    except _RunFailure as error:
        print(f"drake-consensus {args.command}: error: {error}", file=sys.stderr)
        return 1
    return 0 if code is None else int(code)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
