"""Matplotlib figures in the paper's layout (Agg-safe: no display needed).

- :func:`plot_formation_vs_consensus`: the four panels of Fig. 1 (``||G~_i - G~_1||_F``, the
  upper-left entry of ``G~_i``, ``||G_i - G_1||_F``, the upper-left entry of ``G_i``);
- :func:`plot_rotation_errors`: Fig. 2 (``||R~_i - R~_1||_F`` for i = 2..n, one panel per law);
- :func:`plot_sampled`: Fig. 3 style (values at the sample times joined by straight lines,
  markers at the samples, switching times as light vertical lines);
- :func:`plot_translations`: the translations ``T~_i`` and their disagreement;
- :func:`plot_disagreement`: max geodesic and translation disagreement, log scale;
- :func:`plot_dynamic_consensus`: the Section 7 figure "Convergence to consensus" (one row per
  law pair: ``|x_i - x_1|`` left, ``|T_i - T_1|`` right, i = 2..n);
- :func:`plot_velocities`: ``|omega_i(t)|`` and ``|v_i(t)|`` of the body twists;
- :func:`plot_campaign_histograms`: a Monte Carlo campaign's final disagreements by outcome and
  its convergence times;
- :func:`plot_campaign_evolution`: fraction of a campaign's runs at consensus over time and
  quantiles of their disagreement;
- :func:`plot_counterexample`: the translation disagreement of Sec. 6.2's laws (13), (14);
- :func:`plot_exponential_rate`: disagreements on a log scale against ``exp(-rate t)``;
- :func:`plot_spectrum`, :func:`plot_angle_sweep`: a linearization's disagreement spectrum in the
  complex plane, and its largest real part against the consensus angle
  (:mod:`drake_consensus.analysis`);
- :func:`save_figure`: write an image (PNG by default) at :data:`DPI`.

Agents are numbered 1..n in legends, as in the paper (index 0 in the arrays is agent 1).
Every function returns the ``matplotlib.figure.Figure``; nothing is shown. Every figure is
made by :func:`drake_consensus.style.new_figure` and follows its rules (``time t [s]``, units in
brackets, ``agent k`` in one colour everywhere, mathtext, reference lines in the legend).
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

from .results import SimulationResult
from .style import (
    LOG_FLOOR,
    REFERENCE,
    TIME_LABEL,
    agent_color,
    agent_label,
    integer_ticks,
    legend_outside,
    new_figure,
)

__all__ = [
    "DPI",
    "plot_angle_sweep",
    "plot_campaign_evolution",
    "plot_campaign_histograms",
    "plot_counterexample",
    "plot_disagreement",
    "plot_dynamic_consensus",
    "plot_exponential_rate",
    "plot_formation_vs_consensus",
    "plot_rotation_errors",
    "plot_sampled",
    "plot_spectrum",
    "plot_translations",
    "plot_velocities",
    "save_figure",
]

_LINE_STYLES = ("-", "--", "-.", ":")
"""Per-agent line styles where curves of different agents may coincide."""

_LOG_FLOOR = LOG_FLOOR
"""Values below this are clipped before a log-scale plot (:data:`style.LOG_FLOOR`)."""

DPI = 120
"""Resolution of the images :func:`save_figure` writes (dots per inch)."""

OUTCOME_COLORS = {
    "consensus": "tab:green",
    "stalled_antipodal": "tab:red",
    "stalled": "tab:orange",
    "slow": "tab:olive",
    "diverged": "tab:purple",
    "timeout": "tab:brown",
    "other": "tab:gray",
    "error": "k",
}
"""Colour of each Monte Carlo outcome (consensus, then the failure classes) in histograms."""


def _figure(nrows, ncols, *, width=10.0, height=None, **subplots):
    return new_figure(nrows, ncols, width=width, height=height, **subplots)


def _check_result(result, name="result") -> SimulationResult:
    if not isinstance(result, SimulationResult):
        raise ValueError(f"{name} must be a SimulationResult, got {type(result).__name__}")
    return result


def _agent_lines(ax, t, values, *, first: int = 0, log: bool = False, **kwargs):
    """One line per agent (columns of ``values (m, n)``), labelled ``agent k`` (1-based)."""
    n = values.shape[1]
    for i in range(first, n):
        y = np.maximum(values[:, i], _LOG_FLOOR) if log else values[:, i]
        style = dict(kwargs)
        if log and first:  # disagreements of agents whose curves may coincide: line styles
            style.setdefault("linestyle", _LINE_STYLES[(i - first) % len(_LINE_STYLES)])
        ax.plot(t, y, label=agent_label(i), color=agent_color(i, n), **style)
    if log:
        ax.set_yscale("log")


def _legend(fig, n):
    """One legend for the figure (agent k in the same colour in every panel), up to 10 agents."""
    if n > 10:
        return
    handles, labels = [], []
    for a in fig.axes:
        for h, label in zip(*a.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(h)
                labels.append(label)
    order = sorted(range(len(labels)), key=lambda k: (not labels[k].startswith("agent"), labels[k]))
    fig.legend(
        [handles[k] for k in order],
        [labels[k] for k in order],
        loc="outside right center",
        fontsize="small",
    )


def _title(result: SimulationResult, fallback: str = "") -> str:
    law = result.metadata.get("law", "")
    name = result.scenario_name or fallback
    return f"{name}: {law}" if law else name


def plot_formation_vs_consensus(result: SimulationResult, *, log: bool = True, title=None):
    """The four panels of the paper's Fig. 1 for one law.

    Top left ``||G~_i(t) - G~_1(t)||_F`` (consensus of the formation coordinates, log scale
    with ``log``), top right the upper-left entry ``(G~_i)_11`` (a rotation entry), bottom left
    ``||G_i(t) - G_1(t)||_F`` (it converges to ``||G_i* - G_1*||``-like constants in formation,
    not to zero), bottom right ``(G_i)_11``.
    """
    result = _check_result(result)
    t = result.times
    n = result.num_agents
    Gt = result.formation_coordinates()
    fig, axes = _figure(2, 2)
    ax = axes[0, 0]
    _agent_lines(ax, t, result.consensus_error(), first=1, log=log)
    ax.set_ylabel(r"$\|\tilde G_i - \tilde G_1\|_F$")
    ax.set_title("consensus of the formation coordinates")
    ax = axes[0, 1]
    _agent_lines(ax, t, Gt[:, :, 0, 0])
    ax.set_ylabel(r"$(\tilde G_i)_{11}$")
    ax.set_title(r"upper-left entry of $\tilde G_i = G_i G_i^{*-1}$")
    ax = axes[1, 0]
    _agent_lines(ax, t, result.pose_error(), first=1)
    ax.set_ylabel(r"$\|G_i - G_1\|_F$")
    ax.set_title("difference of the poses (formation: non-zero limit)")
    ax = axes[1, 1]
    _agent_lines(ax, t, result.poses[:, :, 0, 0])
    ax.set_ylabel(r"$(G_i)_{11}$")
    ax.set_title(r"upper-left entry of $G_i$")
    for ax in axes[1]:
        ax.set_xlabel(TIME_LABEL)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    _legend(fig, n)
    fig.suptitle(title if title is not None else _title(result))
    return fig


def plot_rotation_errors(results, titles=None, *, log: bool = True, suptitle=None):
    """Fig. 2: ``||R~_i(t) - R~_1(t)||_F`` for i = 2..n, one panel per result (law).

    ``results`` is a SimulationResult or a sequence of them; ``titles`` one title per panel
    (default: each result's law). Panels share the y axis, so the laws compare at a glance.
    """
    results, titles = _results_and_titles(
        results, titles, default=lambda r, k: r.metadata.get("law", r.scenario_name)
    )
    fig, axes = _figure(1, len(results), width=5.0 * len(results) + 0.5, height=3.8)
    for ax, result, title in zip(axes[0], results, titles, strict=True):
        _agent_lines(ax, result.times, result.rotation_error(), first=1, log=log)
        ax.set_xlabel(TIME_LABEL)
        ax.set_ylabel(r"$\|\tilde R_i - \tilde R_1\|_F$")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
    if len(results) > 1:
        for ax in axes[0][1:]:
            ax.sharey(axes[0][0])
    _legend(fig, max(r.num_agents for r in results))
    if suptitle:
        fig.suptitle(suptitle)
    return fig


def _at_samples(result: SimulationResult, values: np.ndarray):
    """``(sample_times, values at them)``: the logged rows at the sample times (or interpolated)."""
    s = result.sample_times
    t = result.times
    if s.size == 0:
        return t, values
    s = s[(s >= t[0] - 1e-9) & (s <= t[-1] + 1e-9)]
    index = np.clip(np.searchsorted(t, s), 0, t.size - 1)
    previous = np.clip(index - 1, 0, t.size - 1)
    closer = np.where(np.abs(t[previous] - s) < np.abs(t[index] - s), previous, index)
    if np.all(np.abs(t[closer] - s) <= 1e-9 * max(1.0, abs(t[-1]))):
        return s, values[closer]
    flat = values.reshape(values.shape[0], -1)
    interp = np.stack([np.interp(s, t, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return s, interp.reshape((s.size, *values.shape[1:]))


def plot_sampled(result: SimulationResult, *, log: bool = True, title=None):
    """The sampled, noisy, switching experiment (Fig. 3 style).

    Values of the true ``G~_i`` at the measurement sample times are joined by straight lines
    (the paper does not show the exact solution between samples), with markers at the samples;
    switching times of the graph are light vertical lines. Left: ``||G~_i - G~_1||_F`` (log
    scale with ``log``); right: the upper-left entry ``(G~_i)_11``.
    """
    result = _check_result(result)
    n = result.num_agents
    Gt = result.formation_coordinates()
    s, err = _at_samples(result, result.consensus_error())
    _, entry = _at_samples(result, Gt[:, :, 0, 0])
    fig, axes = _figure(1, 2, height=4.0)
    marker = dict(marker=".", markersize=4, linewidth=0.9)
    _agent_lines(axes[0, 0], s, err, first=1, log=log, **marker)
    axes[0, 0].set_ylabel(r"$\|\tilde G_i - \tilde G_1\|_F$ at the samples")
    _agent_lines(axes[0, 1], s, entry, **marker)
    axes[0, 1].set_ylabel(r"$(\tilde G_i)_{11}$ at the samples")
    horizon = result.times[-1]
    switches = result.switching_times[result.switching_times <= horizon]
    for ax in axes[0]:
        for k, tk in enumerate(switches):
            ax.axvline(
                tk, color="0.6", alpha=0.25, linewidth=0.6, label="graph switch" if k == 0 else None
            )
        ax.set_xlabel(TIME_LABEL)
        ax.grid(True, alpha=0.3)
    h = np.diff(result.sample_times[:2])
    period = f", sampled every {h[0]:g} s" if h.size else ""
    _legend(fig, n)
    fig.suptitle(title if title is not None else _title(result) + period)
    return fig


def plot_translations(result: SimulationResult, *, log: bool = True, title=None):
    """Translations ``T~_i(t)`` (x, y, z panels) and ``max_{i,j} ||T~_i - T~_j||`` [m]."""
    result = _check_result(result)
    n = result.num_agents
    T = result.formation_coordinates()[..., :3, 3]
    t = result.times
    fig, axes = _figure(2, 2)
    for k, (ax, axis) in enumerate(zip(axes.ravel()[:3], "xyz", strict=True)):
        _agent_lines(ax, t, T[:, :, k])
        ax.set_ylabel(rf"$\tilde T_{{i,{axis}}}$ [m]")
        ax.set_title(f"{axis} coordinate of the translations")
    ax = axes[1, 1]
    d = np.maximum(result.translation_disagreement(), _LOG_FLOOR)
    ax.plot(t, d, color="k")
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(r"$\max_{i,j} \|\tilde T_i - \tilde T_j\|$ [m]")
    ax.set_title("translation disagreement")
    _legend(fig, n)
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel(TIME_LABEL)
    fig.suptitle(title if title is not None else _title(result))
    return fig


def plot_disagreement(result: SimulationResult, *, title=None):
    """Max geodesic disagreement [rad], translation disagreement [m] and formation error, log y."""
    result = _check_result(result)
    t = result.times
    fig, axes = _figure(1, 1, width=7.0, height=4.0)
    ax = axes[0, 0]
    ax.plot(
        t,
        np.maximum(result.max_geodesic_disagreement(), _LOG_FLOOR),
        label=r"$\max_{i,j} d(\tilde R_i, \tilde R_j)$ [rad]",
    )
    ax.plot(
        t,
        np.maximum(result.translation_disagreement(), _LOG_FLOOR),
        label=r"$\max_{i,j} \|\tilde T_i - \tilde T_j\|$ [m]",
    )
    ax.plot(
        t,
        np.maximum(result.formation_error(), _LOG_FLOOR),
        "--",
        label=r"$\max_{i,j} \|G_i^{-1}G_j - G_i^{*-1}G_j^*\|_F$",
    )
    ax.set_yscale("log")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("disagreement")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.suptitle(title if title is not None else _title(result))
    return fig


def _default_title(result: SimulationResult, k: int) -> str:
    return _title(result, f"result {k + 1}")


def _results_and_titles(results, titles, default=_default_title):
    """``results`` as a checked list and one title per result (``default(result, k)``)."""
    if isinstance(results, SimulationResult):
        results = [results]
    results = [_check_result(r, f"results[{k}]") for k, r in enumerate(results)]
    if not results:
        raise ValueError("results must hold at least one SimulationResult")
    if titles is None:
        titles = [default(r, k) for k, r in enumerate(results)]
    elif isinstance(titles, str):
        titles = [titles]
    titles = list(titles)
    if len(titles) != len(results):
        raise ValueError(
            f"titles must have {len(results)} entries (one per result), got {len(titles)}"
        )
    return results, titles


def plot_dynamic_consensus(results, titles=None, *, log: bool = True, suptitle=None):
    """The paper's Section 7 figure "Convergence to consensus": one row per law pair.

    Row k shows ``results[k]``: left the Euclidean distance ``|x_i(t) - x_1(t)|`` [rad] of the
    axis-angle vectors ``x_i = so3_log(R_i)`` (not the geodesic distance), right
    ``|T_i(t) - T_1(t)|`` [m], for i = 2..n (agent 1 is the reference). With a formation the
    formation coordinates ``x~_i``, ``T~_i`` are used (their consensus is the formation).
    Columns share their y axis across rows, so the law pairs compare at a glance; log scale
    with ``log`` (values below 1e-16 are clipped).

    Args:
        results: a SimulationResult or a sequence of them (e.g. (18)+(20), then (19)+(20)).
        titles: one title per row (default: each result's scenario name and law).
        log: log-scale y axes.
        suptitle: optional title of the whole figure.
    """
    results, titles = _results_and_titles(results, titles)
    rows = len(results)
    fig, axes = _figure(rows, 2, width=10.5, height=3.0 * rows + 0.8, sharex=True, sharey="col")
    for (left, right), result, title in zip(axes, results, titles, strict=True):
        tilde = result.formation is not None
        x_label = r"$|\tilde x_i - \tilde x_1|$ [rad]" if tilde else r"$|x_i - x_1|$ [rad]"
        T_label = r"$|\tilde T_i - \tilde T_1|$ [m]" if tilde else r"$|T_i - T_1|$ [m]"
        n = result.num_agents
        for ax, values in ((left, result.axis_angle_error()), (right, result.translation_error())):
            for i in range(1, n):  # line styles tell apart agents whose curves coincide
                ax.plot(
                    result.times,
                    np.maximum(values[:, i], _LOG_FLOOR) if log else values[:, i],
                    label=agent_label(i),
                    color=agent_color(i, n),
                    linestyle=_LINE_STYLES[(i - 1) % len(_LINE_STYLES)],
                )
            if log:
                ax.set_yscale("log")
        left.set_ylabel(x_label)
        right.set_ylabel(T_label)
        left.set_title(f"{title}\nrotations (axis-angle vectors)", fontsize="medium")
        right.set_title(f"{title}\ntranslations", fontsize="medium")
        for ax in (left, right):
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(TIME_LABEL)
        ax.set_xlim(0.0, _settled_time(results, log))
    _legend(fig, max(r.num_agents for r in results))
    if suptitle:
        fig.suptitle(suptitle)
    return fig


def _settled_time(results, log: bool) -> float:
    """The time axis' end: the horizon on log axes; on linear axes the time after which every
    drawn disagreement stays below 1 % of its largest value (plus 20 %), so the panels show the
    transient, not the flat tail."""
    horizon = max(float(r.times[-1]) for r in results)
    if log:
        return horizon
    settled = 0.0
    for r in results:
        for values in (r.axis_angle_error()[:, 1:], r.translation_error()[:, 1:]):
            peak = float(np.nanmax(values)) if values.size else 0.0
            above = np.flatnonzero((values > 0.01 * peak).any(axis=1)) if peak > 0 else []
            if len(above):
                settled = max(settled, float(r.times[min(above[-1] + 1, r.times.size - 1)]))
    return min(horizon, 1.2 * settled) if settled > 0 else horizon


def plot_velocities(result: SimulationResult, *, log: bool = False, title=None):
    """Body speeds ``|omega_i(t)|`` [rad/s] (left) and ``|v_i(t)|`` [m/s] (right), i = 1..n.

    On the dynamic level these are the agents' states (the closed loops of Section 7 end at
    rest: they go to zero); on the kinematic level the commanded twists. Raises
    ``ValueError`` when ``result`` has no velocities.
    """
    result = _check_result(result)
    omega, v = result.speeds()
    fig, axes = _figure(1, 2, height=3.8)
    _agent_lines(axes[0, 0], result.times, omega, log=log)
    axes[0, 0].set_ylabel(r"$|\omega_i|$ [rad/s]")
    axes[0, 0].set_title("body angular velocity")
    _agent_lines(axes[0, 1], result.times, v, log=log)
    axes[0, 1].set_ylabel(r"$|v_i|$ [m/s]")
    axes[0, 1].set_title("body linear velocity")
    for ax in axes[0]:
        ax.set_xlabel(TIME_LABEL)
        ax.grid(True, alpha=0.3)
    _legend(fig, result.num_agents)
    fig.suptitle(title if title is not None else _title(result))
    return fig


def plot_campaign_histograms(
    final_disagreements: Mapping[str, Sequence[float]],
    convergence_times: Sequence[float],
    *,
    tolerance: float | None = None,
    title: str | None = None,
):
    """Histograms of a Monte Carlo campaign (:meth:`montecarlo.CampaignSummary.plot` draws it).

    Left: ``log10`` of the final max geodesic disagreement of the ``R~_i`` [rad] of every run,
    one stacked histogram on common bins with a colour per outcome (:data:`OUTCOME_COLORS`;
    values below 1e-16 clipped), and the rotation ``tolerance`` [rad] as a dashed line. Right:
    convergence times [s] of the runs that reached consensus.

    Args:
        final_disagreements: outcome (``"consensus"`` or a failure class) -> final
            disagreements [rad] of its runs; outcomes without runs may be left out.
        convergence_times: seconds, one per successful run.
        tolerance: the criterion's rotation tolerance [rad], or None.
        title: the figure's title.
    """
    groups = {
        name: np.log10(np.maximum(np.asarray(values, dtype=float), _LOG_FLOOR))
        for name, values in final_disagreements.items()
        if len(values)
    }
    fig, axes = _figure(1, 2, width=10.0, height=4.0)
    left, right = axes[0]
    if groups:
        everything = np.concatenate(list(groups.values()))
        bins = np.linspace(min(everything.min(), -16.0), max(everything.max(), 1.0), 41)
        left.hist(
            list(groups.values()),
            bins=bins,
            stacked=True,
            color=[OUTCOME_COLORS.get(name, "tab:gray") for name in groups],
            label=[f"{name} ({values.size})" for name, values in groups.items()],
        )
    if tolerance:
        left.axvline(math.log10(tolerance), **REFERENCE, label=f"tolerance {tolerance:g} rad")
    left.set_xlabel(r"$\log_{10}$ of the final $\max_{i,j} d(\tilde R_i, \tilde R_j)$ [rad]")
    left.set_ylabel("runs")
    if left.get_legend_handles_labels()[0]:
        legend_outside(left)
    times = np.asarray(convergence_times, dtype=float)
    if times.size:
        right.hist(times, bins=30, color=OUTCOME_COLORS["consensus"])
    right.set_xlabel("convergence time of the runs at consensus [s]")
    right.set_ylabel("runs")
    for ax in (left, right):
        integer_ticks(ax.yaxis)
    if title:
        fig.suptitle(title)
    return fig


def plot_campaign_evolution(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    tolerance: float,
    *,
    title: str | None = None,
):
    """Monte Carlo campaigns over time, one colour per campaign (e.g. per law).

    Left: the fraction of runs whose rotation [rad] and translation [m] disagreements are both
    below ``tolerance``; right: the 50, 90 and 99 % quantiles over the runs of the max geodesic
    disagreement of the ``R~_i`` [rad], log scale.

    Args:
        curves: label -> ``(times (m,), rotation (N, m), translation (N, m))``, the stored
            traces of N runs on a common time grid [s]; campaigns without runs are skipped.
        tolerance: the consensus tolerance (rad and m).
        title: the figure's title.
    """
    fig, axes = _figure(1, 2, width=12.0, height=4.2)
    left, right = axes[0]
    for k, (label, (times, rotation, translation)) in enumerate(curves.items()):
        if rotation.size == 0:
            continue
        color = f"C{k}"
        converged = (rotation < tolerance) & (translation < tolerance)
        left.plot(times, converged.mean(axis=0), color=color, label=label)
        for q, style in ((50, "-"), (90, "--"), (99, ":")):
            right.semilogy(
                times,
                np.maximum(np.percentile(rotation, q, axis=0), _LOG_FLOOR),
                style,
                color=color,
                label=f"{label}, {q} % quantile",
            )
    if left.lines:
        right.axhline(tolerance, **REFERENCE, label=f"tolerance {tolerance:g} rad")
    left.set_ylabel(f"fraction of runs with both disagreements < {tolerance:g}")
    right.set_ylabel(r"$\max_{i,j} d(\tilde R_i, \tilde R_j)$ [rad]")
    for ax, fontsize in ((left, 8), (right, 7)):
        if ax.lines:
            ax.legend(fontsize=fontsize)
        ax.set_xlabel(TIME_LABEL)
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def plot_counterexample(results, labels, *, title=None):
    """Sec. 6.2: the translation disagreement ``max_ij |T_i - T_j|`` [m] of each result, log y.

    ``results``: SimulationResults (law (13), then law (14) on the same data); ``labels`` one
    legend entry per result.
    """
    results, labels = _results_and_titles(results, labels)
    fig, axes = _figure(1, 1, width=7.0, height=4.2)
    ax = axes[0, 0]
    for result, label in zip(results, labels, strict=True):
        ax.semilogy(result.times, result.translation_disagreement(), label=label)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(r"$\max_{i,j} \|T_i - T_j\|$ [m]")
    ax.set_title(
        title
        if title is not None
        else r"$R_i = \mathrm{diag}(-1, -1, 1)$, planar translations, directed cycle"
    )
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


def plot_exponential_rate(
    panels: Mapping[str, Sequence[tuple[str, np.ndarray, np.ndarray, float]]],
    *,
    ylim: tuple[float, float] = (1e-12, 4.0),
):
    """Exponential decay of disagreements against a predicted rate, one panel per key.

    Each curve ``(label, times (m,) [s], values (m,), rate [1/s])`` is drawn on a log scale
    (values below 1e-16 clipped) with ``values[0] exp(-rate t)`` dotted in the same colour. For
    the Proposition "exponential" experiment the keys are representations of law (12), the
    values max geodesic disagreements [rad] and the rates ``g'(0) lambda_2(L)``.
    """
    if not panels:
        raise ValueError("panels must hold at least one panel, got none")
    fig, axes = _figure(1, len(panels), width=6.0 * len(panels), height=4.2)
    for ax, (name, curves) in zip(axes[0], panels.items(), strict=True):
        for label, times, values, rate in curves:
            times = np.asarray(times, dtype=float)
            values = np.asarray(values, dtype=float)
            (line,) = ax.semilogy(times, np.maximum(values, _LOG_FLOOR), label=label)
            ax.semilogy(
                times,
                values[0] * np.exp(-rate * times),
                linestyle=REFERENCE["linestyle"],
                linewidth=REFERENCE["linewidth"],
                color=line.get_color(),
                alpha=0.8,
                label=rf"{label}: $e^{{-{rate:.3g}\,t}}$",
            )
        ax.set_ylim(*ylim)
        ax.set_xlabel(TIME_LABEL)
        ax.set_ylabel(r"$\max_{i,j} d(R_i, R_j)$ [rad]")
        ax.set_title(rf"law (12), {name}: dashed $e^{{-g'(0)\,\lambda_2 t}}$")
        ax.grid(True, alpha=0.3)
        if curves:
            ax.legend(fontsize=7)
    return fig


def _finish_single_axes(fig, ax, xlabel: str, ylabel: str, title: str):
    """Labels, title, grid and legend of a one-panel figure; returns the figure."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_spectrum(eigenvalues, *, title: str = "disagreement spectrum", tolerance=None):
    """The eigenvalues ``lambda`` (complex, 1/s) in the complex plane, the imaginary axis drawn.

    For :mod:`drake_consensus.analysis`: the spectrum of the linearized disagreement dynamics;
    with ``tolerance`` the band ``|Re lambda| <= tolerance`` of a "marginal" verdict is shaded.
    """
    z = np.asarray(eigenvalues, dtype=complex).ravel()
    fig, axes = _figure(1, 1, width=6.0, height=4.2)
    ax = axes[0, 0]
    ax.axvline(0.0, color="k", linewidth=0.8)
    ax.axhline(0.0, color="k", linewidth=0.5, alpha=0.5)
    if tolerance is not None:
        ax.axvspan(-tolerance, tolerance, color="tab:gray", alpha=0.2)
    unstable = z.real > 0
    ax.plot(
        z.real[~unstable], z.imag[~unstable], "o", color="tab:blue", label=r"$\mathrm{Re} \leq 0$"
    )
    if unstable.any():
        ax.plot(
            z.real[unstable], z.imag[unstable], "o", color="tab:red", label=r"$\mathrm{Re} > 0$"
        )
    return _finish_single_axes(
        fig, ax, r"$\mathrm{Re}\,\lambda$ [1/s]", r"$\mathrm{Im}\,\lambda$ [1/s]", title
    )


def plot_angle_sweep(
    angles, curves: Mapping[str, np.ndarray], *, title: str = "", critical: float | None = None
):
    """The largest real part of a disagreement spectrum (1/s) against the consensus angle.

    ``angles (m,)`` [rad]; ``curves`` maps a label to its ``(m,)`` values (e.g.
    ``analysis.consensus_angle_sweep`` of law (9) on several graphs); ``critical`` draws a
    vertical line (e.g. ``pi / 2``, where law (9)'s consensus points turn unstable).
    """
    if not curves:
        raise ValueError("curves must hold at least one curve, got none")
    angles = np.asarray(angles, dtype=float)
    fig, axes = _figure(1, 1, width=7.0, height=4.2)
    ax = axes[0, 0]
    ax.axhline(0.0, color="k", linewidth=0.8)
    if critical is not None:
        ax.axvline(critical, **REFERENCE, label=rf"$\theta = {critical:.4g}$")
    styles = _LINE_STYLES * len(curves)
    for (label, values), style in zip(curves.items(), styles[: len(curves)], strict=True):
        ax.plot(angles, np.asarray(values, dtype=float), style, label=label)
    return _finish_single_axes(
        fig,
        ax,
        r"consensus angle $\theta$ [rad]",
        r"$\max\,\mathrm{Re}\,\lambda$ of the disagreement spectrum [1/s]",
        title,
    )


def save_figure(fig, path, *, dpi: int = DPI) -> pathlib.Path:
    """Write ``fig`` as an image (format from the suffix, PNG by default) and return the path."""
    path = pathlib.Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
