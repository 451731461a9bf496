"""Check the offline Meshcat page of ``drake-consensus run --meshcat`` in headless Chromium.

Usage (Debian: ``apt-get install -y chromium``)::

    python scripts/check_meshcat_page.py [--output DIR]

It simulates Fig. 1's scenario for 10 s, writes the page with
:func:`drake_consensus.visualization.animate_result`, and opens it in headless Chromium
(``--headless --no-sandbox --disable-gpu --disable-background-networking``, software WebGL):

1. the DOM after a short and a longer (virtual) time: the page's clock starts near t = 0 and
   advances (the animation plays from the start), and the legend names every agent;
2. two screenshots (``DIR/meshcat_early.png``, ``DIR/meshcat_late.png``): the agents are drawn
   (saturated triad and sphere pixels), their bounding box covers at least 30 % of the view,
   and the two frames differ.

Exit 0 when every check passes, 1 otherwise (each failure printed on one line).
"""

from __future__ import annotations

import argparse
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import warnings

import numpy as np
from matplotlib.image import imread

from drake_consensus.scenario import load_scenario
from drake_consensus.simulation import simulate
from drake_consensus.visualization import animate_result

ROOT = pathlib.Path(__file__).resolve().parents[1]
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-dev-shm-usage",
    "--use-gl=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--window-size=1000,700",
]


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise SystemExit("headless Chromium not found (apt-get install -y chromium)")


def _clock(browser: str, page: pathlib.Path, budget_ms: int) -> float:
    dom = subprocess.run(
        [browser, *FLAGS, f"--virtual-time-budget={budget_ms}", "--dump-dom", page.as_uri()],
        capture_output=True,
        text=True,
        timeout=120,
    ).stdout
    match = re.search(r'id="drake-consensus-clock"[^>]*>t = ([-\d.]+) s<', dom)
    return float(match.group(1)) if match else float("nan")


def _screenshot(browser: str, page: pathlib.Path, budget_ms: int, path: pathlib.Path):
    budget = f"--virtual-time-budget={budget_ms}"
    subprocess.run(
        [browser, *FLAGS, budget, f"--screenshot={path}", page.as_uri()],
        capture_output=True,
        timeout=120,
    )
    return imread(path)[..., :3]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", "-o", default=None, metavar="DIR", help="screenshots here")
    args = parser.parse_args(argv)
    out = pathlib.Path(args.output or tempfile.mkdtemp(prefix="meshcat_check_"))
    out.mkdir(parents=True, exist_ok=True)
    browser = _chromium()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(load_scenario(ROOT / "diagrams" / "fig1_first_absolute.yaml"))
    page = out / "meshcat.html"
    html = animate_result(result, page)
    failures = []
    for i in range(result.num_agents):
        if f"agent {i + 1}</span>" not in html:
            failures.append(f"the legend does not name agent {i + 1}")
    early, late = _clock(browser, page, 300), _clock(browser, page, 4000)
    print(f"clock after 0.3 s: t = {early:.2f} s; after 4 s: t = {late:.2f} s")
    if not early < 0.5:
        failures.append(f"the page does not open near t = 0 (clock {early})")
    if not late > early:
        failures.append(f"the animation does not play (clock {early} -> {late})")
    first = _screenshot(browser, page, 300, out / "meshcat_early.png")
    second = _screenshot(browser, page, 4000, out / "meshcat_late.png")
    # The triads and spheres are the saturated pixels (the background and grid are grey).
    drawn = (first.max(axis=-1) - first.min(axis=-1)) > 0.4
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    extent = (np.ptp(rows) / first.shape[0]) * (np.ptp(cols) / first.shape[1]) if rows.size else 0
    print(f"screenshots in {out}: agents on {drawn.mean():.1%} of the pixels, box {extent:.0%}")
    if drawn.mean() < 0.01:
        failures.append("no agent is drawn (no saturated pixels)")
    if extent < 0.3:
        failures.append(f"the agents fill only {extent:.0%} of the view")
    if np.abs(first - second).max() < 0.05:
        failures.append("the early and late frames are the same")
    for failure in failures:
        print(f"FAIL: {failure}", file=sys.stderr)
    print("ok" if not failures else f"{len(failures)} check(s) failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
