"""One figure style (drake_consensus.style) in every figure: plotting's, reproduce's, run's."""

import ast
import pathlib
import re
import warnings

import numpy as np
import pytest
from matplotlib.figure import Figure

import drake_consensus
from drake_consensus import experiments, plotting, style
from drake_consensus.scenario import load_scenario
from drake_consensus.simulation import simulate

PACKAGE = pathlib.Path(drake_consensus.__file__).parent
DIAGRAMS = PACKAGE.parent / "diagrams"
ASCII_FORMULAS = re.compile(r"\^vee|\^T\b|lambda_|exp\(-|\b[GRT]~|\bi = \d")
OLD_UNITS = re.compile(r"\((s|rad|m|rad/s|m/s|1/s)\)")


@pytest.fixture(scope="module")
def results():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kinematic = simulate(load_scenario(DIAGRAMS / "fig1_first_absolute.yaml", {"horizon": 1}))
        sampled = simulate(
            load_scenario(
                DIAGRAMS / "sampled_noisy_switching_first_relative.yaml", {"horizon": 1.0}
            )
        )
        dynamic = simulate(
            load_scenario(DIAGRAMS / "dynamic_torque_absolute_force.yaml", {"horizon": 1.0})
        )
    return kinematic, sampled, dynamic


def _every_figure(results):
    kinematic, sampled, dynamic = results
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 11)
    yield plotting.plot_formation_vs_consensus(kinematic)
    yield plotting.plot_rotation_errors([kinematic, sampled], ["law (9)", "law (10)"])
    yield plotting.plot_sampled(sampled)
    yield plotting.plot_translations(kinematic)
    yield plotting.plot_disagreement(kinematic)
    yield plotting.plot_dynamic_consensus([dynamic], log=False)
    yield plotting.plot_velocities(dynamic)
    yield plotting.plot_campaign_histograms(
        {"consensus": 10.0 ** rng.uniform(-14, -6, 30), "stalled": [2.0, 2.5]},
        rng.uniform(1, 9, 30),
        tolerance=1e-3,
        title="30/32",
    )
    yield plotting.plot_campaign_evolution(
        {"law (9)": (t, rng.uniform(0, 1, (5, 11)), rng.uniform(0, 1, (5, 11)))}, 1e-3
    )
    yield plotting.plot_counterexample([kinematic, sampled], ["law (13)", "law (14)"])
    yield plotting.plot_exponential_rate({"sin": [("complete, n = 5", t, np.exp(-2 * t), 2.0)]})
    yield plotting.plot_spectrum([-1 + 1j, -1 - 1j, -2.0])
    yield plotting.plot_angle_sweep(
        np.linspace(0, 3, 7), {"complete": -np.cos(np.linspace(0, 3, 7))}
    )


def _texts(fig: Figure) -> list[str]:
    texts = [fig.get_suptitle()] if fig.get_suptitle() else []
    for ax in fig.axes:
        texts += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        texts += [line.get_label() for line in ax.get_lines()]
    for legend in fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]:
        texts += [text.get_text() for text in legend.get_texts()]
    return [text for text in texts if text and not text.startswith("_")]


def test_every_plotting_figure_follows_the_style(results):
    figures = list(_every_figure(results))
    public = [name for name in plotting.__all__ if name.startswith("plot_")]
    assert len(figures) == len(public), "a plot_* function is not covered by this test"
    for fig in figures:
        assert style.uses_style(fig), fig.axes[0].get_title()
        texts = _texts(fig)
        assert not [t for t in texts if OLD_UNITS.search(t)], texts
        plain = [re.sub(r"\$[^$]*\$", "", t) for t in texts]  # mathtext is fine
        assert not [t for t in plain if ASCII_FORMULAS.search(t)], texts
        for ax in fig.axes:
            if ax.get_xlabel().startswith("time"):
                assert ax.get_xlabel() == style.TIME_LABEL
            if ax.get_yscale() == "log":  # agent 1's zero disagreement is not drawn
                assert style.agent_label(0) not in [line.get_label() for line in ax.get_lines()]
        agents = [t for t in texts if t.startswith("agent ")]
        assert all(re.fullmatch(r"agent \d+", a) for a in agents), agents


def test_agent_colours_are_the_same_in_every_figure(results):
    colours = {}
    for fig in _every_figure(results):
        for ax in fig.axes:
            for line in ax.get_lines():
                if line.get_label().startswith("agent "):
                    colour = colours.setdefault(line.get_label(), line.get_color())
                    assert colour == line.get_color(), line.get_label()
    assert colours["agent 2"] == style.agent_color(1, 5)


def test_histograms_have_integer_counts_and_the_legend_outside_the_bars(results):
    fig = plotting.plot_campaign_histograms(
        {"consensus": [1e-10] * 3, "stalled": [2.0]}, [1.0, 2.0, 2.5], tolerance=1e-3
    )
    left, right = fig.axes
    for ax in (left, right):
        ticks = ax.yaxis.get_major_locator().tick_values(0, 3)
        assert np.allclose(ticks, np.round(ticks))
    legend = left.get_legend()
    assert legend.get_bbox_to_anchor().x0 >= left.get_window_extent().x1 - 1
    assert any("tolerance" in text.get_text() for text in legend.get_texts())


def test_reference_lines_of_the_exponential_rate_are_in_the_legend():
    t = np.linspace(0, 2, 21)
    fig = plotting.plot_exponential_rate({"sin": [("complete", t, np.exp(-3 * t), 3.0)]})
    (ax,) = fig.axes
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert len(labels) == 2 and "e^{-3" in labels[1]
    assert ax.get_lines()[1].get_linewidth() >= 1.2


@pytest.mark.slow
def test_the_dynamic_figure_on_a_linear_axis_shows_the_transient(results):
    dynamic = results[2]
    long = simulate(load_scenario(DIAGRAMS / "dynamic_torque_relative_force.yaml", {"horizon": 12}))
    fig = plotting.plot_dynamic_consensus([long], log=False)
    end = fig.axes[0].get_xlim()[1]
    assert end < 0.6 * long.times[-1], end
    fig = plotting.plot_dynamic_consensus([dynamic], log=True)
    assert fig.axes[0].get_xlim()[1] == pytest.approx(dynamic.times[-1])


def test_the_experiments_draw_only_through_plotting():
    """reproduce's figures: the modules that make them build no Figure of their own."""
    for name in ("experiments.py", "_single_experiments.py", "_experiment_support.py", "cli.py"):
        tree = ast.parse((PACKAGE / name).read_text())
        imported = {
            alias.name if isinstance(node, ast.Import) else node.module or ""
            for node in ast.walk(tree)
            if isinstance(node, ast.Import | ast.ImportFrom)
            for alias in node.names
        }
        assert not [module for module in imported if module.startswith("matplotlib")], name
    statistics = (PACKAGE / "montecarlo" / "_statistics.py").read_text()
    assert "plot_campaign_histograms(" in statistics and "Figure(" not in statistics


@pytest.mark.slow
def test_every_figure_of_reproduce_uses_the_style(tmp_path, monkeypatch):
    saved = []
    original = Figure.savefig

    def record(fig, *args, **kwargs):
        saved.append(fig)
        return original(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    experiments.reproduce(tmp_path, quick=True, workers=1, echo=False)
    assert len(saved) >= 10
    assert all(style.uses_style(fig) for fig in saved), [
        fig.axes[0].get_title() for fig in saved if not style.uses_style(fig)
    ]
