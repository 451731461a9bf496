"""Ensemble vs single runs on the paper's four campaigns: same class for every run?

For each of ``montecarlo_haar_first_absolute``, ``montecarlo_haar_first_relative``,
``montecarlo_ball_first_absolute`` and ``montecarlo_ball_first_relative`` (``diagrams/``,
1000 runs, horizon 100 s) this script reads a store written on the single path (one
``Simulator`` per run: ``drake-consensus montecarlo diagrams/NAME.yaml --runs 1000 --workers 1
--path single --output DIR/NAME``, which it runs itself when the store is missing) and runs the
same campaign on the ensemble path to the horizon (``early_stop=False``) and with the early
stop (the default), then compares run by run:

- the class (``success``, ``failure_class``): must be equal for every run;
- ``final_rotation_disagreement`` [rad] and ``final_translation_disagreement`` [m] of the
  full-horizon ensemble against the single run: max absolute difference, to compare with the
  integrator accuracy (1e-6, relative for entries above 1, absolute below);
- ``convergence_time`` [s]: max absolute difference (full horizon and early stop).

Usage: ``python benchmarks/compare_paths.py --single-dir DIR [--workers 2] [--runs 1000]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from _common import machine_info, table

from drake_consensus.montecarlo import load_campaign, run_campaign

CAMPAIGNS = (
    "montecarlo_haar_first_absolute",
    "montecarlo_haar_first_relative",
    "montecarlo_ball_first_absolute",
    "montecarlo_ball_first_relative",
)
DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"


def _single_store(name: str, folder: Path, runs: int) -> Path:
    """``folder/NAME.jsonl`` or ``folder/NAME/campaign.jsonl``; runs the campaign if neither."""
    if (folder / f"{name}.jsonl").is_file():
        return folder / f"{name}.jsonl"
    store = folder / name / "campaign.jsonl"
    if not store.is_file():
        subprocess.run(
            [
                str(Path(sys.executable).parent / "drake-consensus"),
                "montecarlo",
                str(DIAGRAMS / f"{name}.yaml"),
                "--runs",
                str(runs),
                "--workers",
                "1",
                "--path",
                "single",
                "--no-progress",
                "--output",
                str(folder / name),
            ],
            check=True,
        )
    return store


def _max_difference(pairs) -> float:
    values = [abs(a - b) for a, b in pairs if a is not None and b is not None]
    return max(values) if values else 0.0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--single-dir", type=Path, required=True)
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", nargs="+", default=list(CAMPAIGNS), choices=CAMPAIGNS)
    args = parser.parse_args(argv)
    print(machine_info())
    rows = []
    for name in args.only:
        store = _single_store(name, args.single_dir, args.runs)
        single = {r.run_index: r for r in load_campaign(store).records if r.run_index < args.runs}
        scenario = DIAGRAMS / f"{name}.yaml"
        start = time.perf_counter()
        full = run_campaign(
            scenario, runs=args.runs, workers=args.workers, progress=False, early_stop=False
        )
        t_full = time.perf_counter() - start
        start = time.perf_counter()
        early = run_campaign(scenario, runs=args.runs, workers=args.workers, progress=False)
        t_early = time.perf_counter() - start
        full_by = {r.run_index: r for r in full.records}
        early_by = {r.run_index: r for r in early.records}
        indices = sorted(single)
        same_full = sum(
            (single[k].success, single[k].failure_class)
            == (full_by[k].success, full_by[k].failure_class)
            for k in indices
        )
        same_early = sum(
            (single[k].success, single[k].failure_class)
            == (early_by[k].success, early_by[k].failure_class)
            for k in indices
        )
        stopped = sum(r.final_time < full_by[r.run_index].final_time for r in early.records)
        d_rot = _max_difference(
            (single[k].final_rotation_disagreement, full_by[k].final_rotation_disagreement)
            for k in indices
        )
        d_tra = _max_difference(
            (single[k].final_translation_disagreement, full_by[k].final_translation_disagreement)
            for k in indices
        )
        d_conv = _max_difference(
            (single[k].convergence_time, full_by[k].convergence_time) for k in indices
        )
        d_conv_early = _max_difference(
            (single[k].convergence_time, early_by[k].convergence_time) for k in indices
        )
        rows.append(
            [
                name,
                f"{sum(single[k].success for k in indices)}/{len(indices)}",
                f"{full.num_successes}/{full.num_runs}",
                f"{early.num_successes}/{early.num_runs}",
                f"{same_full}/{len(indices)}",
                f"{same_early}/{len(indices)}",
                str(stopped),
                f"{d_rot:.1e}",
                f"{d_tra:.1e}",
                f"{d_conv:.1e}",
                f"{d_conv_early:.1e}",
                f"{t_full:.1f}",
                f"{t_early:.1f}",
            ]
        )
        print(" | ".join(rows[-1]), flush=True)
    print()
    print(
        table(
            [
                "campaign",
                "single",
                "ensemble",
                "early stop",
                "same class (ensemble)",
                "same class (early stop)",
                "runs stopped early",
                "max |d final rot| [rad]",
                "max |d final tra| [m]",
                "max |d conv. time| [s]",
                "same, early stop [s]",
                "ensemble wall [s]",
                "early stop wall [s]",
            ],
            rows,
        )
    )


if __name__ == "__main__":
    main()
