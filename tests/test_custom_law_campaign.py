"""Custom laws in scenario files and in Monte Carlo campaigns with several worker processes.

The workers are spawned processes: they import the law from its module reference
(``custom_laws_for_tests:...``, importable because the workers inherit this process's
``sys.path``), never from a registration made in this process.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from drake_consensus import montecarlo
from drake_consensus.scenario import load_scenario
from drake_consensus.simulation import simulate

SCENARIO = """
name: custom_saturated
num_agents: 4
seed: 3
form: {form}
horizon: 12.0
log_period: 0.5
initial: {{rotations: ball, max_angle: 1.2, translations: unit_cube}}
law: {{kind: custom, function: "custom_laws_for_tests:{law}"}}
graph: {{kind: random, density: 0.5}}
integrator: {{scheme: runge_kutta3, accuracy: 1.0e-6, max_step: 0.5}}
"""


def scenario(law="saturated_law", form="swarm"):
    return load_scenario(SCENARIO.format(law=law, form=form))


def test_a_scenario_file_runs_a_custom_law_in_both_forms():
    results = [simulate(scenario(form=form)) for form in ("per_agent", "swarm")]
    np.testing.assert_array_equal(results[0].poses, results[1].poses)
    final = results[0].max_geodesic_disagreement()[-1]
    assert final < 1e-3, f"the saturated law should reach consensus from B_1.2(I), got {final}"


@pytest.mark.slow
def test_a_two_worker_campaign_of_a_custom_law_matches_one_worker(tmp_path):
    summaries = {}
    for workers in (1, 2):
        store = tmp_path / f"w{workers}.jsonl"
        summaries[workers] = montecarlo.run_campaign(
            scenario(), runs=8, workers=workers, store=store, progress=False
        )
    one, two = (montecarlo.load_campaign(tmp_path / f"w{w}.jsonl").records for w in (1, 2))
    assert [r.run_index for r in one] == list(range(8)) == [r.run_index for r in two]
    for a, b in zip(one, two, strict=True):
        assert a.final_rotation_disagreement == b.final_rotation_disagreement
        assert a.success == b.success
    assert summaries[2].num_successes == 8, "every run of the saturated law from B_1.2(I) converges"


@pytest.mark.slow
def test_a_campaign_whose_custom_law_raises_keeps_every_finished_run(tmp_path):
    store = tmp_path / "failing.jsonl"
    summary = montecarlo.run_campaign(
        scenario(law="fails_for_far_agents"),
        runs=10,
        workers=2,
        store=store,
        progress=False,
        on_error="record",
    )
    records = montecarlo.load_campaign(store).records
    assert [r.run_index for r in records] == list(range(10)), "every run is in the store, once"
    errors = [r for r in records if r.failure_class == "error"]
    finished = [r for r in records if r.failure_class != "error"]
    assert errors and finished, "the law fails in some runs only (far agents), not all"
    for record in errors:
        assert "custom_laws_for_tests:fails_for_far_agents" in record.error
        assert "too far from the origin" in record.error
    assert all(r.success for r in finished)
    assert summary.num_runs == 10
    lines = [json.loads(line) for line in store.read_text().splitlines() if line.strip()]
    assert sum(line.get("type") == "run" for line in lines) == 10
