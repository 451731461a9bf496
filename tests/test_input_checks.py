"""Smaller input classes: duplicate and misspelt YAML keys, empty documents, numpy integers,
a fixed kinematic graph without a centre."""

import pathlib
import warnings

import numpy as np
import pytest

from drake_consensus import montecarlo
from drake_consensus.scenario import Scenario, ScenarioWarning, load_scenario, realize
from drake_consensus.simulation import simulate

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"


def test_a_duplicate_key_is_an_error_naming_key_and_lines(tmp_path):
    with pytest.raises(ValueError, match=r"duplicate key 'num_agents' \(lines 1 and 3\)"):
        load_scenario("num_agents: 3\nseed: 1\nnum_agents: 4\n")
    path = tmp_path / "dup.yaml"
    path.write_text("law:\n  kind: first_absolute\n  kind: first_relative\n")
    with pytest.raises(ValueError, match=rf"{path}: duplicate key 'law.kind' \(lines 2 and 3\)"):
        load_scenario(path)


@pytest.mark.parametrize(
    ("text", "key", "suggestion"),
    [
        ("num_agent: 3", "num_agent", "num_agents"),
        ("law: {knd: second}", "law.knd", "kind"),
        ("integrator: {max_stp: 1.0}", "integrator.max_stp", "max_step"),
        (
            "graph: {kind: schedule, signals: [{times: [0], rowz: [1]}]}",
            "graph.signals[0].rowz",
            "rows",
        ),
    ],
)
def test_an_unknown_key_gets_its_path_and_a_did_you_mean(text, key, suggestion):
    with pytest.raises(ValueError) as raised:
        load_scenario(text)
    message = str(raised.value)
    assert f"unknown key {key!r}" in message and f"did you mean {suggestion!r}?" in message


def test_an_empty_document_is_the_default_scenario_as_text_or_file(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    comments = tmp_path / "comments.yaml"
    comments.write_text("# nothing here\n")
    defaults = Scenario()
    loaded = [load_scenario("").to_yaml(), load_scenario(empty).to_yaml()]
    assert loaded == [load_scenario(comments).to_yaml(), defaults.to_yaml()]
    assert load_scenario(empty, {"seed": 3}).seed == 3


def test_numpy_integers_are_accepted_where_python_ints_are():
    s = load_scenario("", {"num_agents": np.int64(3), "seed": np.int64(2), "horizon": 0.1})
    assert (s.num_agents, s.seed) == (3, 2)
    result = simulate(Scenario(num_agents=np.int64(3), horizon=0.1))
    assert result.poses.shape[1] == 3
    summary = montecarlo.run_campaign(s, runs=np.int64(1), workers=np.int64(1), progress=False)
    assert summary.num_runs == 1


def test_a_fixed_kinematic_graph_without_a_centre_warns_by_proposition_number():
    A = np.eye(3)
    A[1, 0] = 1.0  # agent 2 hears nobody, agent 1 hears 0: two roots
    s = load_scenario(f"num_agents: 3\ngraph: {{kind: fixed, adjacency: {A.tolist()}}}\n")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        realize(s)
    messages = [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)]
    assert any(
        "Proposition 8 (law (9))" in m and "not quasi-strongly connected" in m for m in messages
    ), messages
    assert not any("\\label" in m or "prop:" in m for m in messages)
