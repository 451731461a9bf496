"""Every scenario in diagrams/ loads, builds and runs a short horizon; the drawings exist."""

import pathlib
import warnings

import numpy as np
import pytest

from drake_consensus.build import build_diagram
from drake_consensus.scenario import ScenarioWarning, load_scenario
from drake_consensus.simulation import simulate

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
SCENARIOS = sorted(DIAGRAMS.glob("*.yaml"))
PAPER = [
    "fig1_first_absolute",
    "fig1_first_relative",
    "sampled_noisy_switching_first_absolute",
    "sampled_noisy_switching_first_relative",
    "fig2_second_absolute_sin",
    "fig2_second_relative_sin",
    "counterexample_translation_absolute",
    "counterexample_translation_relative",
]
DYNAMIC = [
    "dynamic_torque_absolute_force",
    "dynamic_torque_relative_force",
    "dynamic_formation",
    "dynamic_multibody_plant",
]


def test_folder_has_the_paper_scenarios():
    names = {p.stem for p in SCENARIOS}
    assert set(PAPER) <= names
    assert set(DYNAMIC) <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_builds_and_runs(path):
    scenario = load_scenario(path)
    assert scenario.name == path.stem, "the scenario's name should match its file name"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        built = build_diagram(scenario)
        result = simulate(built, horizon=min(0.3, scenario.horizon))
    assert built.diagram.get_name() == scenario.name
    assert np.all(np.isfinite(result.poses))
    horizon = min(0.3, scenario.horizon)
    assert result.times[0] == 0.0
    assert horizon - scenario.log_period < result.times[-1] <= horizon * (1 + 1e-9)


@pytest.mark.parametrize("name", PAPER + DYNAMIC)
def test_drawing_exists(name):
    svg = DIAGRAMS / f"{name}.svg"
    assert svg.is_file(), f"render it with: drake-consensus draw diagrams/{name}.yaml"
    text = svg.read_text()
    assert "<svg" in text and "controller_0" in text
    if name in DYNAMIC:  # fixed graphs: no topology block; agents or the MultibodyPlant
        assert "velocit" in text and ("agent_0" in text or "multibody_agents" in text)
    else:
        assert "topology" in text


def test_same_seed_pairs_share_initial_conditions():
    """Pairs that compare laws (Fig. 1, 2, 3, counterexample, Section 7) differ in the law only."""
    from drake_consensus.scenario import realize

    pairs = [
        ("fig1_first_absolute", "fig1_first_relative"),
        ("sampled_noisy_switching_first_absolute", "sampled_noisy_switching_first_relative"),
        ("fig2_second_absolute_sin", "fig2_second_relative_sin"),
        ("counterexample_translation_absolute", "counterexample_translation_relative"),
        ("dynamic_torque_absolute_force", "dynamic_torque_relative_force"),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        for a, b in pairs:
            sa, sb = load_scenario(DIAGRAMS / f"{a}.yaml"), load_scenario(DIAGRAMS / f"{b}.yaml")
            assert sa.level == sb.level
            if sa.level == "kinematic":
                assert sa.law != sb.law
            else:
                assert sa.dynamic.law != sb.dynamic.law
            ra, rb = realize(sa), realize(sb)
            np.testing.assert_array_equal(ra.initial_poses, rb.initial_poses)
            np.testing.assert_array_equal(ra.initial_adjacency, rb.initial_adjacency)
            if ra.formation is not None:
                np.testing.assert_array_equal(ra.formation, rb.formation)
