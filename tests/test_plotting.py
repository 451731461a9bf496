"""The figures of drake_consensus.plotting that the experiments and campaigns draw."""

import numpy as np
import pytest
from matplotlib.figure import Figure

from drake_consensus import lie, plotting
from drake_consensus.results import SimulationResult


def _result(n=3, m=21, name="toy"):
    """Agents closing in on the identity at rate 1 (translations along x, rotations about z)."""
    t = np.linspace(0.0, 2.0, m)
    decay = np.exp(-t)[:, None] * np.arange(1, n + 1)  # (m, n)
    R = lie.so3_exp(decay[..., None] * np.array([0.0, 0.0, 0.3]))
    T = decay[..., None] * np.array([1.0, 0.0, 0.0])
    return SimulationResult(t, lie.make_pose(R, T), scenario_name=name)


def _saved(figure, tmp_path, name):
    path = plotting.save_figure(figure, tmp_path / name)
    assert path.suffix == ".png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    return path


def test_campaign_histograms_stack_outcomes_in_their_colours(tmp_path):
    figure = plotting.plot_campaign_histograms(
        {"consensus": [1e-9, 1e-10, 0.0], "stalled_antipodal": [3.0], "slow": []},
        [4.0, 5.5, 6.0],
        tolerance=1e-3,
        title="3/4 runs",
    )
    assert isinstance(figure, Figure)
    left, right = figure.axes
    labels = left.get_legend_handles_labels()[1]
    # the empty "slow" outcome is left out
    assert labels == ["consensus (3)", "stalled_antipodal (1)", "tolerance 0.001 rad"]
    assert left.lines[0].get_xdata()[0] == pytest.approx(-3.0)  # log10 of the tolerance
    assert sum(patch.get_height() for patch in right.patches) == 3  # one count per success
    assert figure.get_suptitle() == "3/4 runs"
    _saved(figure, tmp_path, "histograms")


def test_campaign_evolution_fraction_at_consensus(tmp_path):
    times = np.linspace(0.0, 10.0, 11)
    converging = np.where(times < 5.0, 1.0, 1e-6)
    stalled = np.full_like(times, 2.0)
    rotation = np.stack([converging, stalled])
    curves = {"law (9)": (times, rotation, rotation), "law (10)": (times, np.zeros((0, 0)), None)}
    figure = plotting.plot_campaign_evolution(curves, 1e-3, title="evolution")
    left, right = figure.axes
    (fraction,) = left.lines  # the empty campaign draws nothing
    np.testing.assert_array_equal(fraction.get_ydata(), np.where(times < 5.0, 0.0, 0.5))
    assert len(right.lines) == 4  # the 50, 90 and 99 % quantiles and the tolerance
    _saved(figure, tmp_path, "evolution.png")


@pytest.mark.slow
def test_counterexample_and_exponential_rate_figures(tmp_path):
    a, b = _result(name="a"), _result(n=4, name="b")
    figure = plotting.plot_counterexample([a, b], ["law (13)", "law (14)"])
    (ax,) = figure.axes
    assert [line.get_label() for line in ax.lines] == ["law (13)", "law (14)"]
    np.testing.assert_allclose(ax.lines[1].get_ydata(), b.translation_disagreement())
    _saved(figure, tmp_path, "counterexample")
    with pytest.raises(ValueError, match="titles must have 2 entries"):
        plotting.plot_counterexample([a, b], ["only one"])

    t = np.linspace(0.0, 4.0, 41)
    panels = {"sin": [("graph 0", t, 2 * np.exp(-3 * t), 3.0)], "axis_angle": []}
    figure = plotting.plot_exponential_rate(panels)
    left, right = figure.axes
    measured, predicted = left.lines
    np.testing.assert_allclose(predicted.get_ydata(), measured.get_ydata())  # exact exponential
    assert predicted.get_color() == measured.get_color() and predicted.get_linestyle() == "--"
    assert "axis_angle" in right.get_title() and not right.lines
    _saved(figure, tmp_path, "rates")
    with pytest.raises(ValueError, match="at least one panel"):
        plotting.plot_exponential_rate({})


def test_rotation_errors_checks_results_and_titles():
    a = _result()
    figure = plotting.plot_rotation_errors(a)
    assert len(figure.axes) == 1 and figure.axes[0].get_title() == "toy"
    with pytest.raises(ValueError, match=r"results\[1\] must be a SimulationResult"):
        plotting.plot_rotation_errors([a, "x"])
    with pytest.raises(ValueError, match="titles must have 1 entries"):
        plotting.plot_rotation_errors([a], ["one", "two"])
    with pytest.raises(ValueError, match="at least one SimulationResult"):
        plotting.plot_rotation_errors([])


def test_save_figure_uses_one_resolution(tmp_path):
    figure = plotting.plot_disagreement(_result())
    path = _saved(figure, tmp_path, "d.png")
    width = int.from_bytes(path.read_bytes()[16:20], "big")  # the PNG header's pixel width
    assert width == round(figure.get_figwidth() * plotting.DPI)
