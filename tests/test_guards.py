"""Bounded work and finite states (drake_consensus.guards): refused, stopped, classified.

Inputs that could hang or abort run in a subprocess with a timeout.
"""

import json
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

from drake_consensus import guards, layout, montecarlo
from drake_consensus.build import build_diagram
from drake_consensus.dynamic_laws import DynamicLawSpec
from drake_consensus.laws import LawSpec
from drake_consensus.scenario import dump_scenario, load_scenario
from drake_consensus.simulation import simulate
from drake_consensus.systems import (
    ConsensusController,
    SwarmConsensusController,
    TorqueForceController,
)

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
FIG1 = DIAGRAMS / "fig1_first_absolute.yaml"
BLOW_UP = {
    "law.rotation_gain": 1e3,
    "law.translation_gain": 1e3,
    "integrator.scheme": "explicit_euler",
    "integrator.fixed_step": True,
    "integrator.max_step": 0.01,
    "horizon": 1.0,
}
"""Large gains with fixed-step Euler: the state overflows to inf/NaN within 0.1 s."""


def _cli(args, env=None, timeout=180):
    environment = dict(os.environ, **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "drake_consensus.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=environment,
    )


REFUSED = [
    ({"horizon": 1e300}, "log_period", "log points"),
    ({"log_period": 5e-324}, "log_period", "log points"),
    ({"integrator.accuracy": 1e-300}, "integrator.accuracy", "integrator steps"),
    ({"integrator.max_step": 1e-300}, "integrator.max_step", "integrator steps"),
    (
        {"integrator.fixed_step": True, "integrator.max_step": 1e-9},
        "integrator.max_step",
        "integrator steps",
    ),
    (
        {"graph.kind": "switching_random", "graph.switching_period": 1e-9},
        "graph.switching_period",
        "graph switches",
    ),
    (
        {"measurement.sampling_period": 1e-12, "measurement.noise": "additive"},
        "measurement.sampling_period",
        "measurement samples",
    ),
]
"""Inputs that were accepted and never finished: each is refused before anything is built."""

_REFUSE_SCRIPT = """
import json, sys
from drake_consensus.scenario import load_scenario
from drake_consensus.simulation import simulate
out = []
for overrides in json.loads(sys.argv[2]):
    try:
        simulate(load_scenario(sys.argv[1], overrides))
        out.append("finished")
    except ValueError as error:
        out.append(str(error))
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def refusals():
    """The messages of :data:`REFUSED`, from one subprocess with a timeout (a regression
    would hang, not fail)."""
    cases = json.dumps([overrides for overrides, _, _ in REFUSED])
    completed = subprocess.run(
        [sys.executable, "-c", _REFUSE_SCRIPT, str(FIG1), cases],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert completed.returncode == 0, completed.stderr
    return json.loads(completed.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("case", range(len(REFUSED)))
def test_work_beyond_the_budget_is_refused_naming_key_count_and_budget(refusals, case):
    _, key, count_name = REFUSED[case]
    message = refusals[case]
    assert message.startswith(f"{key}:"), message
    assert count_name in message and "beyond the budget" in message
    assert guards.BUDGET_ENV_VAR in message or "infinite" in message


def test_the_budget_is_raised_with_the_environment_variable(monkeypatch):
    overrides = {"graph.kind": "switching_random", "graph.switching_period": 1e-5}
    with pytest.raises(ValueError, match="DRAKE_CONSENSUS_BUDGET='graphs=1e7'"):
        load_scenario(FIG1, overrides)
    monkeypatch.setenv(guards.BUDGET_ENV_VAR, "switches=1e7, graphs=1e7, events=1e7")
    scenario = load_scenario(FIG1, overrides, validate=False)
    counts = guards.check_work(scenario)
    assert counts["switches"] == pytest.approx(1e6 + 1)
    monkeypatch.setenv(guards.BUDGET_ENV_VAR, "switchez=1e7")
    with pytest.raises(ValueError, match="unknown budget key 'switchez'"):
        guards.resolve_budget()
    monkeypatch.setenv(guards.BUDGET_ENV_VAR, "steps=-3")
    with pytest.raises(ValueError, match="expected a positive number, got '-3'"):
        guards.resolve_budget()


def test_work_estimate_of_the_paper_scenarios_is_within_the_default_budget():
    for path in sorted(DIAGRAMS.glob("*.yaml")):
        counts = guards.check_work(load_scenario(path, validate=False))
        assert counts["steps"] >= counts["events"] >= counts["log_points"] > 1, path.name


def test_the_horizon_argument_of_simulate_is_budgeted():
    scenario = load_scenario(FIG1)
    with pytest.raises(ValueError, match="log points"):
        simulate(scenario, horizon=1e12)


def test_a_scheme_drake_rejects_is_refused_by_validation():
    with pytest.raises(ValueError, match=r"integrator\.scheme: 'cenic' needs a MultibodyPlant"):
        load_scenario(FIG1, {"integrator.scheme": "cenic"})


@pytest.mark.parametrize("form", ["per_agent", "swarm"])
def test_a_blown_up_run_stops_at_the_first_non_finite_value(form):
    scenario = load_scenario(FIG1, {**BLOW_UP, "form": form})
    with np.errstate(all="ignore"), pytest.raises(guards.NonFiniteError) as raised:
        simulate(scenario)
    message = str(raised.value)
    assert "non-finite" in message and "agent " in message and "t = 0.0" in message
    # the first non-finite value is named by its block: a controller's output or an agent's state
    assert re.search(r"'(controller(_\d+)?|agent_\d+|agents?)' \(", message), message


@pytest.mark.parametrize("form", ["per_agent", "swarm"])
def test_a_nan_pose_on_a_controller_input_is_an_error_naming_agent_and_block(form):
    n = 3
    G = np.tile(np.eye(4), (n, 1, 1))
    G[1, 0, 1] = np.nan
    if form == "per_agent":
        controller = ConsensusController(agent_index=0, num_agents=n, law=LawSpec())
    else:
        controller = SwarmConsensusController(num_agents=n, law=LawSpec())
    controller.set_name("ctrl")
    context = controller.CreateDefaultContext()
    context.SetTime(2.5)
    controller.get_input_port(0).FixValue(context, layout.pack_poses(G))
    controller.get_input_port(1).FixValue(context, layout.pack_adjacency(np.ones((n, n))))
    with pytest.raises(guards.NonFiniteError) as raised:
        controller.get_output_port(0).Eval(context)
    message = str(raised.value)
    assert "'ctrl'" in message and "t = 2.5 s" in message
    assert "input pose of agent 1 is not finite" in message


def test_the_guard_names_the_block_and_agent_of_a_non_finite_state():
    scenario = load_scenario(FIG1, {"horizon": 0.2})
    built = build_diagram(scenario)
    guard = guards.RunGuard(built.diagram, num_agents=5)
    context = built.diagram.CreateDefaultContext()
    agent = built.handles["agents"][3]
    agent.GetMyMutableContextFromRoot(context).get_mutable_continuous_state_vector().SetAtIndex(
        4, np.inf
    )
    status = guard.monitor(context)
    assert guard.error_type is guards.NonFiniteError
    assert "block 'agent_3' (KinematicAgent), agent 3 (state entry 4 of 7)" in guard.reason
    assert status is not None


@pytest.mark.slow
def test_run_exits_non_zero_on_a_blown_up_run(tmp_path):
    blown = tmp_path / "blown.yaml"
    dump_scenario(load_scenario(FIG1, BLOW_UP), blown)
    completed = _cli(["run", str(blown), "-o", str(tmp_path / "blown")])
    assert completed.returncode == 1, completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert lines[-1].startswith("drake-consensus run: error: non-finite"), completed.stderr
    assert "Traceback" not in completed.stderr
    assert not (tmp_path / "blown" / "result.npz").exists()


@pytest.mark.slow
def test_a_run_beyond_its_wall_clock_budget_ends_with_a_clear_error(tmp_path):
    completed = _cli(
        ["run", str(FIG1), "-o", str(tmp_path / "out"), "--horizon", "1000", "--no-plots"],
        env={guards.BUDGET_ENV_VAR: "wall_time=1"},
        timeout=120,
    )
    assert completed.returncode == 1, completed.stderr
    last = completed.stderr.strip().splitlines()[-1]
    assert "wall-clock budget of 1 s" in last and "DRAKE_CONSENSUS_BUDGET" in last, last


CRAWL = """num_agents: 5
horizon: 10.0
law: {kind: first_absolute, rotation_gain: 1.0e+6, translation_gain: 1.0e+6}
graph: {kind: complete}
measurement: {sampling_period: 0.1, noise: additive, magnitude: 1.0e+3}
"""
"""Gains and noise so large that the error-controlled integrator crawls (t ~ 1e-8 s after
seconds of wall time): accepted (no count is large), ended by the wall-clock budget."""


@pytest.mark.slow
def test_a_crawling_run_and_campaign_end_by_the_wall_clock_budget(tmp_path):
    scenario = tmp_path / "crawl.yaml"
    scenario.write_text(CRAWL)
    budget = {guards.BUDGET_ENV_VAR: "wall_time=1"}
    completed = _cli(["run", str(scenario), "-o", str(tmp_path / "run")], env=budget, timeout=90)
    assert completed.returncode == 1, completed.stderr
    assert "wall-clock budget of 1 s" in completed.stderr.strip().splitlines()[-1]
    args = ["montecarlo", str(scenario), "-o", str(tmp_path / "mc"), "--runs", "2"]
    completed = _cli([*args, "--workers", "2", "--no-progress"], env=budget, timeout=120)
    assert completed.returncode == 0, completed.stderr
    summary = json.loads((tmp_path / "mc" / "summary.json").read_text())
    assert summary["failure_counts"]["timeout"] == 2, summary["failure_counts"]


def test_a_campaign_stores_timeouts_and_divergences_and_goes_on(tmp_path, monkeypatch):
    scenario = load_scenario(FIG1, {"horizon": 0.5})
    monkeypatch.setenv(guards.BUDGET_ENV_VAR, "run_steps=3")
    store = tmp_path / "timeouts.jsonl"
    summary = montecarlo.run_campaign(
        scenario, runs=2, store=store, progress=False, path="single", on_error="raise"
    )
    assert [r.failure_class for r in summary.records] == ["timeout", "timeout"]
    assert all("simulator steps" in r.error for r in summary.records)
    lines = [json.loads(line) for line in store.read_text().splitlines()]
    assert [line["failure_class"] for line in lines if line["type"] == "run"] == ["timeout"] * 2
    # The ensemble path falls back to single runs, each with its own budget and class.
    summary = montecarlo.run_campaign(scenario, runs=2, progress=False, path="ensemble")
    assert [r.failure_class for r in summary.records] == ["timeout", "timeout"]
    monkeypatch.delenv(guards.BUDGET_ENV_VAR)
    blown = load_scenario(FIG1, BLOW_UP)
    with np.errstate(all="ignore"):
        summary = montecarlo.run_campaign(
            blown, runs=2, progress=False, path="single", on_error="raise"
        )
    assert [r.failure_class for r in summary.records] == ["diverged", "diverged"]
    assert all("non-finite" in r.error for r in summary.records)
    assert "timeout" in montecarlo.FAILURE_CLASSES


def test_a_nan_pose_on_a_torque_force_controller_is_an_error_naming_agent_and_block():
    n = 3
    G = np.tile(np.eye(4), (n, 1, 1))
    G[2, 1, 1] = np.nan
    controller = TorqueForceController(
        agent_index=1,
        num_agents=n,
        law=DynamicLawSpec(),
        inertia=np.eye(3),
        mass=1.0,
        adjacency=np.ones((n, n)),
    )
    controller.set_name("tf")
    context = controller.CreateDefaultContext()
    controller.get_input_port(0).FixValue(context, layout.pack_poses(G))
    controller.get_input_port(1).FixValue(context, np.zeros(6 * n))
    with pytest.raises(guards.NonFiniteError) as raised:
        controller.get_output_port(0).Eval(context)
    message = str(raised.value)
    assert "'tf' (TorqueForceController)" in message and "for agent 1" in message
    assert "input pose of agent 2 is not finite" in message
