"""Compare two ``results.json`` files of ``drake-consensus reproduce`` value by value.

    python benchmarks/compare_results.py BEFORE.json AFTER.json [--rtol 0]

Prints every value that differs (numbers beyond ``--rtol``, and texts), ignoring what is not a
result: timings, versions, file paths and the worker count. Rows are matched by experiment name
and quantity, so experiments or rows present in only one file are listed as such. Exits 1 when
anything differs, 0 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

IGNORED = {"timings_s", "total_s", "versions", "seconds", "files", "workers", "wall_time"}


def _rows(results: dict) -> dict:
    rows = {}
    for experiment in results["experiments"]:
        for row in experiment.get("rows", []):
            rows[(experiment["name"], row["quantity"])] = row
    return rows


def _walk(value, path=""):
    if isinstance(value, dict):
        for key, item in value.items():
            if key not in IGNORED:
                yield from _walk(item, f"{path}/{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _walk(item, f"{path}[{i}]")
    else:
        yield path, value


def _same(a, b, rtol: float) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, int | float):
        return a == b
    if not isinstance(b, int | float):
        return False
    if math.isnan(a) and math.isnan(b):
        return True
    return a == b or abs(a - b) <= rtol * max(abs(a), abs(b))


def compare(before: dict, after: dict, rtol: float = 0.0) -> list[str]:
    """The differences between two results as readable lines (empty when they agree)."""
    lines = []
    rows_before, rows_after = _rows(before), _rows(after)
    for key in sorted(set(rows_before) | set(rows_after)):
        if key not in rows_after:
            lines.append(f"only before: {key}")
            continue
        if key not in rows_before:
            lines.append(f"only after: {key}")
            continue
        a, b = dict(_walk(rows_before[key])), dict(_walk(rows_after[key]))
        for path in sorted(set(a) | set(b)):
            if path not in a or path not in b or not _same(a[path], b[path], rtol):
                lines.append(f"{key[0]} | {key[1]} | {path}: {a.get(path)!r} -> {b.get(path)!r}")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--rtol", type=float, default=0.0, help="relative tolerance (default 0)")
    args = parser.parse_args(argv)
    with open(args.before) as a, open(args.after) as b:
        lines = compare(json.load(a), json.load(b), args.rtol)
    print("\n".join(lines) if lines else "no differences")
    print(f"{len(lines)} differences", file=sys.stderr)
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
