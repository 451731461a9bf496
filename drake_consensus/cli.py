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
import json
import pathlib
import re
import shutil
import subprocess
import sys
import warnings

from . import analysis, plotting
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


def _add_workers(parser, default: int) -> None:
    parser.add_argument(
        "--workers",
        type=int,
        default=default,
        metavar="K",
        help=f"worker processes (default {default})",
    )


def _add_montecarlo(subparsers):
    p = subparsers.add_parser(
        "montecarlo", help="Monte Carlo campaigns over seeds (success rates, resumable store)"
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario YAML file")
    p.add_argument(
        "--runs", type=int, default=100, metavar="N", help="number of runs (default 100)"
    )
    _add_workers(p, default=1)
    p.add_argument(
        "--output",
        default="montecarlo",
        metavar="DIR",
        help="output directory for summary.json and histograms.png (default ./montecarlo)",
    )
    p.add_argument(
        "--store",
        default=None,
        metavar="PATH",
        help="JSON Lines store to append to / resume from (default DIR/campaign.jsonl)",
    )
    p.add_argument(
        "--seed", type=int, default=None, help="campaign seed (default: the scenario's seed)"
    )
    p.add_argument(
        "--horizon",
        type=float,
        default=None,
        metavar="SECONDS",
        help="override the scenario's horizon",
    )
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
        help="confidence level of the success-rate interval (default 0.95)",
    )
    p.add_argument(
        "--interval",
        choices=INTERVAL_METHODS,
        default="clopper-pearson",
        help="default interval method (default clopper-pearson)",
    )
    p.add_argument(
        "--on-error",
        choices=("raise", "record"),
        default="raise",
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
    p = subparsers.add_parser("reproduce", help="reproduce the paper's experiments and figures")
    p.add_argument(
        "--output", default="results", metavar="DIR", help="output folder (default results/)"
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"reduced sizes ({QUICK_RUNS} Monte Carlo runs instead of 1000, 10 instead of 100)",
    )
    _add_workers(p, default=2)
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
    p = subparsers.add_parser(
        "linearize",
        help="spectrum, rate and stability of the closed loop linearized with Drake",
        description=(
            "Linearize the scenario's closed loop (fixed graph, continuous measurements) with "
            "Drake in the agents' body tangent coordinates and print the spectrum of the "
            "disagreement dynamics (consensus directions projected out), the rate -max Re "
            "lambda and the verdict. At 'consensus' (default) every agent sits at agent 0's "
            "initial formation coordinate G~_0(0) (with --angle: a rotation of that angle about "
            "its axis); 'initial' and 'final' (after simulating the horizon) are generally not "
            "equilibria: there the first-order Taylor approximation is used, and said."
        ),
    )
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument(
        "--at",
        choices=list(analysis.LINEARIZATION_POINTS),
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
    p.add_argument("--horizon", type=float, default=None, help="override the horizon (s)")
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
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    _add_run(subparsers)
    _add_draw(subparsers)
    _add_montecarlo(subparsers)
    _add_reproduce(subparsers)
    _add_linearize(subparsers)
    return parser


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
    output = pathlib.Path(args.output if args.output is not None else scenario.name)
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


def _short_class_names(dot_text: str) -> str:
    """Drop the module path of Python leaf systems in Graphviz labels (``a.b.Class`` -> ``Class``).

    Drake labels a Python system with its fully qualified class name, which makes the boxes of
    the drawing several times wider than their ports; the system names (``agent_0``, ...) stay.
    """
    return re.sub(r"<B>(?:[A-Za-z_]\w*\.)+([A-Za-z_]\w*)</B>", r"<B>\1</B>", dot_text)


def _draw_command(args) -> int:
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


def _montecarlo_command(args) -> int:
    """Run the campaign, print its table, write summary.json and histograms.png.

    Returns 0 on completion, 130 when interrupted (the finished runs are kept in the store).
    """
    output = pathlib.Path(args.output)
    store = pathlib.Path(args.store) if args.store else output / "campaign.jsonl"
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
    args = build_parser().parse_args(argv)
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
