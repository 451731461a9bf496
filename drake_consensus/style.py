"""The one figure style of the project: labels, units, agent colours, reference lines, legends.

Every figure of :mod:`drake_consensus.plotting` (and so of ``reproduce``, ``run`` and the
notebooks) is created by :func:`new_figure` and follows these rules:

- the time axis is :data:`TIME_LABEL` (``time t [s]``); units are written ``[unit]``;
- agents are ``agent k`` with k = 1..n (:func:`agent_label`; index 0 in the arrays is agent 1)
  and keep one colour in every figure (:func:`agent_color`);
- titles and axis labels use mathtext (``$\\lambda_2$``), not ASCII formulas;
- on log axes the disagreement of agent 1 with itself (identically 0) is not drawn, nor listed;
- reference lines (tolerances, predicted rates, critical angles) are :data:`REFERENCE` lines,
  drawn visibly and listed in the legend;
- counts (runs) get integer ticks (:func:`integer_ticks`); legends sit outside the data
  (:func:`legend_outside`).

:func:`uses_style` tells whether a figure was made this way (the test of ``reproduce``'s
figures checks it).
"""

from __future__ import annotations

from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = [
    "LOG_FLOOR",
    "REFERENCE",
    "STYLE_NAME",
    "TIME_LABEL",
    "agent_color",
    "agent_label",
    "integer_ticks",
    "legend_outside",
    "new_figure",
    "uses_style",
]

STYLE_NAME = "drake_consensus"
"""The label :func:`new_figure` gives its figures (``Figure.get_label()``)."""

TIME_LABEL = r"time $t$ [s]"
"""The label of every time axis."""

LOG_FLOOR = 1e-16
"""Values below this are clipped before a log-scale plot."""

REFERENCE = dict(color="0.15", linestyle="--", linewidth=1.4, alpha=0.9)
"""Line properties of reference lines (tolerances, predictions, critical values)."""

GRID = dict(alpha=0.3)
"""Grid of every panel."""


def agent_label(i: int) -> str:
    """The legend label of agent index ``i`` (0-based): ``agent i+1``."""
    return f"agent {int(i) + 1}"


def agent_color(i: int, n: int):
    """Agent ``i``'s colour, the same in every figure: tab10 up to 10 agents, else viridis."""
    if n <= 10:
        return f"C{int(i)}"
    return colormaps["viridis"](i / max(1, n - 1))


def new_figure(nrows: int = 1, ncols: int = 1, *, width=10.0, height=None, **subplots):
    """``(figure, axes (nrows, ncols))``: a constrained-layout Figure in the project's style.

    The panels get the style's grid; ``subplots`` go to ``Figure.subplots`` (``sharex``, ...).
    """
    height = height if height is not None else 2.8 * nrows + 0.6
    fig = Figure(figsize=(width, height), layout="constrained")
    fig.set_label(STYLE_NAME)
    axes = fig.subplots(nrows, ncols, squeeze=False, **subplots)
    for ax in axes.ravel():
        ax.grid(True, **GRID)
    return fig, axes


def uses_style(fig) -> bool:
    """Whether ``fig`` was made by :func:`new_figure`."""
    return isinstance(fig, Figure) and fig.get_label() == STYLE_NAME


def integer_ticks(axis) -> None:
    """Integer ticks only on ``axis`` (an ``ax.yaxis``/``ax.xaxis`` of counts)."""
    axis.set_major_locator(MaxNLocator(integer=True))


def legend_outside(ax, **kwargs):
    """A legend to the right of the panel, outside the data."""
    kwargs.setdefault("fontsize", "small")
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kwargs)
