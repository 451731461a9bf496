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
- :func:`save_figure`: write a PNG and close the figure.

Agents are numbered 1..n in legends, as in the paper (index 0 in the arrays is agent 1).
Every function returns the ``matplotlib.figure.Figure``; nothing is shown.
"""

from __future__ import annotations

import pathlib

import numpy as np

from .results import SimulationResult

__all__ = [
    "plot_disagreement",
    "plot_dynamic_consensus",
    "plot_formation_vs_consensus",
    "plot_rotation_errors",
    "plot_sampled",
    "plot_translations",
    "plot_velocities",
    "save_figure",
]

_LINE_STYLES = ("-", "--", "-.", ":")
"""Per-agent line styles where curves of different agents may coincide."""

_LOG_FLOOR = 1e-16
"""Values below this are clipped before a log-scale plot (exact zeros, e.g. agent 1 itself)."""


def _figure(nrows, ncols, *, width=10.0, height=None):
    from matplotlib.figure import Figure

    height = height if height is not None else 2.8 * nrows + 0.6
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _check_result(result, name="result") -> SimulationResult:
    if not isinstance(result, SimulationResult):
        raise ValueError(f"{name} must be a SimulationResult, got {type(result).__name__}")
    return result


def _agent_lines(ax, t, values, *, first: int = 0, log: bool = False, **kwargs):
    """One line per agent (columns of ``values (m, n)``), labelled ``agent k`` (1-based)."""
    n = values.shape[1]
    for i in range(first, n):
        y = np.maximum(values[:, i], _LOG_FLOOR) if log else values[:, i]
        ax.plot(t, y, label=f"agent {i + 1}", color=_agent_color(i, n), **kwargs)
    if log:
        ax.set_yscale("log")


def _agent_color(i: int, n: int):
    """The same colour for agent i in every panel (tab10, or viridis beyond 10 agents)."""
    if n <= 10:
        return f"C{i}"
    from matplotlib import colormaps

    return colormaps["viridis"](i / max(1, n - 1))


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
        ax.set_xlabel("time t [s]")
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
    if isinstance(results, SimulationResult):
        results = [results]
    results = [_check_result(r, f"results[{k}]") for k, r in enumerate(results)]
    if not results:
        raise ValueError("results must hold at least one SimulationResult")
    if titles is None:
        titles = [r.metadata.get("law", r.scenario_name) for r in results]
    titles = list(titles)
    if len(titles) != len(results):
        raise ValueError(
            f"titles must have {len(results)} entries (one per result), got {len(titles)}"
        )
    fig, axes = _figure(1, len(results), width=5.0 * len(results) + 0.5, height=3.8)
    for ax, result, title in zip(axes[0], results, titles, strict=True):
        _agent_lines(ax, result.times, result.rotation_error(), first=1, log=log)
        ax.set_xlabel("time t [s]")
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
        ax.set_xlabel("time t [s]")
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
        ax.set_xlabel("time t [s]")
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
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("disagreement")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    fig.suptitle(title if title is not None else _title(result))
    return fig


def _results_and_titles(results, titles):
    if isinstance(results, SimulationResult):
        results = [results]
    results = [_check_result(r, f"results[{k}]") for k, r in enumerate(results)]
    if not results:
        raise ValueError("results must hold at least one SimulationResult")
    if titles is None:
        titles = [_title(r, f"result {k + 1}") for k, r in enumerate(results)]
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
    from matplotlib.figure import Figure

    results, titles = _results_and_titles(results, titles)
    rows = len(results)
    fig = Figure(figsize=(10.5, 3.0 * rows + 0.8), layout="constrained")
    axes = fig.subplots(rows, 2, squeeze=False, sharex=True, sharey="col")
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
                    label=f"agent {i + 1}",
                    color=_agent_color(i, n),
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
        ax.set_xlabel("time t [s]")
    _legend(fig, max(r.num_agents for r in results))
    if suptitle:
        fig.suptitle(suptitle)
    return fig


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
        ax.set_xlabel("time t [s]")
        ax.grid(True, alpha=0.3)
    _legend(fig, result.num_agents)
    fig.suptitle(title if title is not None else _title(result))
    return fig


def save_figure(fig, path, *, dpi: int = 120) -> pathlib.Path:
    """Write ``fig`` as an image (format from the suffix, PNG by default) and return the path."""
    path = pathlib.Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
