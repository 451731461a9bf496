"""Tests of drake_consensus.montecarlo: seeds, store/resume, workers, intervals, classifier.

No ``from __future__ import annotations`` here: the toy scenario must keep real field types so
that pydrake's ``yaml_dump_typed`` can write it into the store's header, like a ``Scenario``.
"""

import dataclasses
import fcntl
import json
import math
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.integrate import solve_ivp

from drake_consensus import cli, graphs, lie
from drake_consensus import montecarlo as mc
from drake_consensus.montecarlo import (
    CampaignInterrupted,
    DisagreementTrace,
    SuccessCriterion,
    classify_run,
    clopper_pearson_interval,
    convergence_time,
    derive_seed,
    load_campaign,
    replay_run,
    run_campaign,
    wilson_interval,
)


@dataclasses.dataclass
class ToyScenario:
    """The scenario fields a campaign touches (seed, horizon) plus what the toy runs need."""

    num_agents: int = 5
    seed: int = 0
    horizon: float = 2.0
    max_angle: float = 0.0  # 0: Haar over SO(3)
    delay: float = 0.0


def synthetic_run(scenario: ToyScenario) -> DisagreementTrace:
    """A cheap, seed-determined trace: exponential decay, or a stall near pi (30 %)."""
    rng = np.random.default_rng(scenario.seed)
    t = np.linspace(0.0, scenario.horizon, 41)
    rate = rng.uniform(0.5, 8.0)
    rotation = rng.uniform(0.5, 3.0) * np.exp(-rate * t)
    if rng.random() < 0.3:
        rotation = np.full_like(t, math.pi - 0.01)
    translation = rng.uniform(0.5, 1.5) * np.exp(-rate * t)
    if scenario.delay:
        time.sleep(scenario.delay)
    return DisagreementTrace(t, rotation, translation)


FAILING_SEEDS: set[int] = set()


def flaky_run(scenario: ToyScenario) -> DisagreementTrace:
    """``synthetic_run``, but raises for the seeds in FAILING_SEEDS (an interrupted campaign)."""
    if scenario.seed in FAILING_SEEDS:
        raise RuntimeError(f"simulated crash for seed {scenario.seed}")
    return synthetic_run(scenario)


INTERRUPT_SEEDS: set[int] = set()


def interrupting_run(scenario: ToyScenario) -> DisagreementTrace:
    if scenario.seed in INTERRUPT_SEEDS:
        raise KeyboardInterrupt
    return synthetic_run(scenario)


def _pairwise_max(values, distance):
    i, j = np.triu_indices(values.shape[1], 1)
    return distance(values[:, i], values[:, j]).max(axis=1)


def law9_run(scenario: ToyScenario) -> DisagreementTrace:
    """Law (9) integrated with scipy (independent of the package's laws and Drake).

    The rotation block of (G_j - G_i) + (G_i^-1 - G_j^-1) is S_j - S_i with S = R - R^T, the
    translation block P_j - P_i with P = T + R^T T; so omega^ = -L S, v = -L P,
    dR/dt = R omega^, dT/dt = R v. The graph is the paper's random quasi-strongly connected one.
    """
    rng = np.random.default_rng(scenario.seed)
    n = scenario.num_agents
    L = graphs.laplacian(graphs.random_quasi_strongly_connected(n, rng))
    R0 = lie.random_rotations(n, rng, max_angle=scenario.max_angle or None)
    T0 = rng.uniform(size=(n, 3))

    def f(_, y):
        R, T = y[: 9 * n].reshape(n, 3, 3), y[9 * n :].reshape(n, 3)
        omega_hat = -np.einsum("ij,jab->iab", L, R - np.swapaxes(R, 1, 2))
        v = -L @ (T + np.einsum("iba,ib->ia", R, T))
        return np.concatenate([(R @ omega_hat).ravel(), np.einsum("iab,ib->ia", R, v).ravel()])

    t = np.linspace(0.0, scenario.horizon, 41)
    y0 = np.concatenate([R0.ravel(), T0.ravel()])
    sol = solve_ivp(f, (0.0, scenario.horizon), y0, t_eval=t, rtol=1e-9, atol=1e-12)
    R = lie.project_to_rotation(sol.y[: 9 * n].T.reshape(-1, n, 3, 3))
    T = sol.y[9 * n :].T.reshape(-1, n, 3)
    rotation = _pairwise_max(R, lambda a, b: lie.so3_angle(np.swapaxes(a, -1, -2) @ b, check=False))
    translation = _pairwise_max(T, lambda a, b: np.linalg.norm(a - b, axis=-1))
    return DisagreementTrace(sol.t, rotation, translation)


def _outcomes(summary):
    """The records without wall_time (the only field allowed to differ between replays)."""
    return [dataclasses.replace(r, wall_time=0.0) for r in summary.records]


def _run_lines(store: Path):
    """The run records of ``store``; a line still being written (no newline yet) is not one."""
    text = store.read_text()
    complete = text[: text.rfind("\n") + 1]
    return [json.loads(line) for line in complete.splitlines() if '"run"' in line]


# ------------------------------------------------------------------------------------------
# Seeds and replay


def test_derive_seed_deterministic_distinct_and_in_range():
    seeds = [derive_seed(7, k) for k in range(20000)]
    assert seeds == [derive_seed(7, k) for k in range(20000)]
    assert len(set(seeds)) == len(seeds)  # fmix32 is a bijection: no collisions
    assert all(0 <= s < 2**32 for s in seeds)
    other = {derive_seed(8, k) for k in range(20000)}
    assert len(other & set(seeds)) < 5  # unrelated seed sets for another campaign
    assert derive_seed(2**40, 3) != derive_seed(2**40 + 1, 3)


@pytest.mark.parametrize(
    ("campaign_seed", "run_index", "match"),
    [(-1, 0, "campaign_seed"), (0, -3, "run_index"), (0, 2**32, "run_index"), (0.5, 0, "campa")],
)
def test_derive_seed_rejects_bad_input(campaign_seed, run_index, match):
    with pytest.raises(ValueError, match=match):
        derive_seed(campaign_seed, run_index)


@pytest.mark.slow
def test_replay_equals_the_run_inside_a_two_worker_campaign(tmp_path):
    scenario = ToyScenario(seed=11, horizon=3.0, max_angle=math.pi / 2)
    summary = run_campaign(
        scenario,
        runs=3,
        workers=2,
        store=tmp_path / "s.jsonl",
        run_function=law9_run,
        progress=False,
    )
    criterion = SuccessCriterion()
    for record in summary.records:
        assert record.seed == derive_seed(11, record.run_index)
        trace = replay_run(scenario, 11, record.run_index, run_function=law9_run)
        replayed = mc.RunRecord.from_trace(record.run_index, record.seed, trace, criterion, 0.0)
        assert replayed == dataclasses.replace(record, wall_time=0.0)


# ------------------------------------------------------------------------------------------
# Store: resume, truncation, header


def test_resume_after_a_crash_leaves_no_gap_and_no_duplicate(tmp_path):
    store = tmp_path / "c.jsonl"
    scenario = ToyScenario(seed=3)
    FAILING_SEEDS.clear()
    FAILING_SEEDS.add(derive_seed(3, 4))
    try:
        with pytest.raises(RuntimeError, match="simulated crash") as info:
            run_campaign(scenario, runs=8, store=store, run_function=flaky_run, progress=False)
        assert any("run 4" in note for note in info.value.__notes__)
    finally:
        FAILING_SEEDS.clear()
    assert [r["run_index"] for r in _run_lines(store)] == [0, 1, 2, 3]
    resumed = run_campaign(scenario, runs=8, store=store, run_function=flaky_run, progress=False)
    indices = [r["run_index"] for r in _run_lines(store)]
    assert sorted(indices) == list(range(8)) and len(indices) == 8
    fresh = run_campaign(
        scenario, runs=8, store=tmp_path / "f.jsonl", run_function=flaky_run, progress=False
    )
    assert _outcomes(resumed) == _outcomes(fresh)
    # Running again does nothing, and a larger campaign only adds the new indices.
    assert _outcomes(
        run_campaign(scenario, runs=8, store=store, run_function=flaky_run, progress=False)
    ) == _outcomes(fresh)
    run_campaign(scenario, runs=10, store=store, run_function=flaky_run, progress=False)
    assert sorted(r["run_index"] for r in _run_lines(store)) == list(range(10))


def test_truncated_last_line_is_removed_and_redone(tmp_path):
    store = tmp_path / "c.jsonl"
    scenario = ToyScenario(seed=5)
    full = run_campaign(scenario, runs=5, store=store, run_function=synthetic_run, progress=False)
    data = store.read_bytes()
    store.write_bytes(data[:-17])  # a kill in the middle of writing the last record
    with pytest.warns(UserWarning, match="ignored a truncated last line"):
        assert load_campaign(store).num_runs == 4
    with pytest.warns(UserWarning, match="removed a truncated last line"):
        resumed = run_campaign(
            scenario, runs=5, store=store, run_function=synthetic_run, progress=False
        )
    assert _outcomes(resumed) == _outcomes(full)
    assert sorted(r["run_index"] for r in _run_lines(store)) == list(range(5))
    assert store.read_bytes().endswith(b"\n")
    assert _outcomes(load_campaign(store)) == _outcomes(full)


def test_corrupt_line_in_the_middle_is_an_error(tmp_path):
    store = tmp_path / "c.jsonl"
    run_campaign(ToyScenario(), runs=3, store=store, run_function=synthetic_run, progress=False)
    lines = store.read_text().splitlines(keepends=True)
    lines[2] = "garbage\n"
    store.write_text("".join(lines))
    with pytest.raises(ValueError, match="corrupt: line 3"):
        load_campaign(store)
    with pytest.raises(ValueError, match="not a Monte Carlo store"):
        (tmp_path / "x.jsonl").write_text('{"hello": 1}\n')
        run_campaign(ToyScenario(), runs=1, store=tmp_path / "x.jsonl", run_function=synthetic_run)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"campaign_seed": 1}, "campaign_seed: store has 0, this campaign 1"),
        ({"criterion": SuccessCriterion(rotation_tolerance=1e-2)}, "criterion"),
        ({"horizon": 3.0}, "horizon"),
        ({"scenario_or_path": ToyScenario(num_agents=4)}, "scenario_sha256"),
        ({"run_function": law9_run}, "run_function"),
    ],
)
def test_header_mismatch_is_refused(tmp_path, change, match):
    store = tmp_path / "c.jsonl"
    base = {"scenario_or_path": ToyScenario(), "run_function": synthetic_run}
    run_campaign(**base, runs=2, store=store, progress=False)
    before = store.read_bytes()
    with pytest.raises(ValueError, match=f"different campaign.*{match}"):
        run_campaign(**{**base, **change}, runs=2, store=store, progress=False)
    assert store.read_bytes() == before


def test_scenario_seed_only_sets_the_default_campaign_seed(tmp_path):
    store = tmp_path / "c.jsonl"
    a = run_campaign(
        ToyScenario(seed=4), runs=3, store=store, run_function=synthetic_run, progress=False
    )
    b = run_campaign(
        ToyScenario(seed=9),
        runs=3,
        store=store,
        campaign_seed=4,
        run_function=synthetic_run,
        progress=False,
    )  # same campaign: accepted
    assert _outcomes(a) == _outcomes(b)
    assert a.header["campaign_seed"] == 4


def test_a_store_in_use_is_locked(tmp_path):
    with open(tmp_path / "c.jsonl", "a+b") as other:  # another campaign holding the store
        fcntl.flock(other.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ValueError, match="in use by another running campaign"):
            run_campaign(
                ToyScenario(), runs=1, store=tmp_path / "c.jsonl", run_function=synthetic_run
            )
    run_campaign(
        ToyScenario(),
        runs=1,
        store=tmp_path / "c.jsonl",
        run_function=synthetic_run,
        progress=False,
    )


def test_replay_from_the_store_needs_the_run_function(tmp_path):
    store = tmp_path / "c.jsonl"
    run_campaign(
        ToyScenario(seed=3), runs=2, store=store, run_function=synthetic_run, progress=False
    )
    with pytest.raises(ValueError, match="test_montecarlo:synthetic_run"):
        load_campaign(store).replay(1)


@pytest.mark.slow
def test_one_and_two_workers_give_identical_records(tmp_path):
    kwargs = {"runs": 7, "run_function": synthetic_run, "progress": False}
    one = run_campaign(ToyScenario(seed=2), workers=1, store=tmp_path / "1.jsonl", **kwargs)
    two = run_campaign(ToyScenario(seed=2), workers=2, store=tmp_path / "2.jsonl", **kwargs)
    assert [r.run_index for r in two.records] == list(range(7))
    assert _outcomes(one) == _outcomes(two)
    assert 0 < one.num_successes < 7  # the synthetic runs include stalls


def test_lambda_with_workers_is_rejected():
    with pytest.raises(ValueError, match="picklable"):
        run_campaign(ToyScenario(), runs=2, workers=2, run_function=lambda s: synthetic_run(s))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"runs": 0}, "runs must be an integer >= 1, got 0"),
        ({"runs": 2.0}, "runs must be an integer >= 1, got 2.0"),
        ({"runs": 2, "workers": 0}, "workers must be an integer >= 1, got 0"),
        ({"runs": 2, "workers": True}, "workers must be an integer >= 1, got True"),
        ({"runs": 2, "on_error": "ignore"}, "on_error"),
        ({"runs": 2, "horizon": -1.0}, "horizon"),
    ],
)
def test_run_campaign_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        run_campaign(ToyScenario(), run_function=synthetic_run, progress=False, **kwargs)


def test_scenario_without_seed_is_rejected():
    @dataclasses.dataclass
    class NoSeed:
        horizon: float = 1.0

    with pytest.raises(ValueError, match="no field 'seed'"):
        run_campaign(NoSeed(), runs=1, run_function=synthetic_run)


def test_scenario_that_yaml_cannot_write_is_a_clear_error():
    @dataclasses.dataclass
    class StringAnnotations:  # what ``from __future__ import annotations`` makes of fields
        seed: "int" = 0
        horizon: "float" = 1.0

    with pytest.raises(ValueError, match="StringAnnotations cannot be written as YAML"):
        run_campaign(StringAnnotations(), runs=1, run_function=synthetic_run, progress=False)


def test_on_error_record_stores_the_error_class(tmp_path):
    FAILING_SEEDS.add(derive_seed(0, 1))
    try:
        summary = run_campaign(
            ToyScenario(),
            runs=3,
            store=tmp_path / "c.jsonl",
            run_function=flaky_run,
            on_error="record",
            progress=False,
        )
    finally:
        FAILING_SEEDS.clear()
    failed = summary.records[1]
    assert (failed.success, failed.failure_class) == (False, "error")
    assert "simulated crash" in failed.error
    assert summary.failure_counts.get("error") == 1


# ------------------------------------------------------------------------------------------
# Interruption


def test_keyboard_interrupt_keeps_finished_runs_and_resumes(tmp_path):
    store = tmp_path / "c.jsonl"
    INTERRUPT_SEEDS.add(derive_seed(0, 3))
    try:
        with pytest.raises(CampaignInterrupted) as info:
            run_campaign(
                ToyScenario(), runs=6, store=store, run_function=interrupting_run, progress=False
            )
    finally:
        INTERRUPT_SEEDS.clear()
    assert [r.run_index for r in info.value.summary.records] == [0, 1, 2]
    assert "resume" in str(info.value)
    summary = run_campaign(
        ToyScenario(), runs=6, store=store, run_function=interrupting_run, progress=False
    )
    assert [r.run_index for r in summary.records] == list(range(6))
    assert sorted(r["run_index"] for r in _run_lines(store)) == list(range(6))


@pytest.mark.slow
def test_sigint_terminates_the_pool_and_keeps_what_finished(tmp_path):
    store = tmp_path / "c.jsonl"
    script = tmp_path / "campaign.py"
    script.write_text(
        textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from drake_consensus.montecarlo import CampaignInterrupted, run_campaign
        from test_montecarlo import ToyScenario, synthetic_run
        if __name__ == "__main__":
            try:
                run_campaign(ToyScenario(delay=0.15), runs=200, workers=2, store={str(store)!r},
                             run_function=synthetic_run, progress=False)
            except CampaignInterrupted as error:
                print("kept", error.summary.num_runs)
                sys.exit(3)
    """)
    )
    process = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not store.exists() or len(_run_lines(store)) < 3):
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 3, (out, err)
    kept = int(out.split()[-1])
    lines = _run_lines(store)
    assert 3 <= len(lines) == kept < 200
    assert len({r["run_index"] for r in lines}) == len(lines)
    assert store.read_bytes().endswith(b"\n")


# ------------------------------------------------------------------------------------------
# Confidence intervals


def test_intervals_for_909_of_1000_match_scipy_and_known_values():
    cp = clopper_pearson_interval(909, 1000)
    wilson = wilson_interval(909, 1000)
    reference = stats.binomtest(909, 1000)
    np.testing.assert_allclose(cp, tuple(reference.proportion_ci(0.95, method="exact")), rtol=1e-10)
    np.testing.assert_allclose(
        wilson, tuple(reference.proportion_ci(0.95, method="wilson")), rtol=1e-10
    )
    np.testing.assert_allclose(wilson, (0.88957, 0.92530), atol=1e-5)  # by hand
    # Defining identities: Clopper-Pearson tails are alpha/2 ...
    assert stats.binom.sf(908, 1000, cp[0]) == pytest.approx(0.025, rel=1e-8)
    assert stats.binom.cdf(909, 1000, cp[1]) == pytest.approx(0.025, rel=1e-8)
    # ... and the Wilson bounds solve |k/n - p| = z sqrt(p (1 - p) / n).
    z = stats.norm.ppf(0.975)
    for p in wilson:
        assert abs(0.909 - p) == pytest.approx(z * math.sqrt(p * (1 - p) / 1000), rel=1e-9)
    assert cp[0] < wilson[0] and cp[1] > wilson[1]  # the exact interval is the wider here


@pytest.mark.parametrize("k", [0, 1000])
def test_intervals_at_the_edges(k):
    cp, wilson = clopper_pearson_interval(k, 1000), wilson_interval(k, 1000)
    reference = stats.binomtest(k, 1000)
    np.testing.assert_allclose(cp, tuple(reference.proportion_ci(method="exact")), atol=1e-12)
    np.testing.assert_allclose(wilson, tuple(reference.proportion_ci(method="wilson")), atol=1e-12)
    if k == 1000:  # 1000/1000: the rate is above 99.63 % with 95 % confidence
        assert cp[1] == 1.0 and cp[0] == pytest.approx(0.025 ** (1 / 1000), rel=1e-12)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((1, 0), "n must be an integer >= 1, got 0"),
        ((5, 4), "at most n"),
        ((-1, 4), "successes must be an integer >= 0"),
        ((1, 2, 1.0), "confidence"),
    ],
)
def test_intervals_reject_bad_counts(args, match):
    with pytest.raises(ValueError, match=match):
        wilson_interval(*args)


# ------------------------------------------------------------------------------------------
# Criterion and classifier


def _trace(rotation, translation=None, horizon=10.0):
    t = np.linspace(0.0, horizon, len(rotation))
    translation = np.zeros_like(t) if translation is None else translation
    return DisagreementTrace(t, rotation, translation)


T = np.linspace(0.0, 10.0, 201)


def test_convergence_time_of_an_exponential():
    rate, r0 = 1.5, 2.0
    trace = DisagreementTrace(T, r0 * np.exp(-rate * T), 0.5 * np.exp(-2 * rate * T))
    assert classify_run(trace) == (True, None)
    record = mc.RunRecord.from_trace(0, 1, trace, SuccessCriterion(), 0.0)
    exact = math.log(r0 / 1e-3) / rate  # the translation converges earlier
    assert record.convergence_time == pytest.approx(exact, abs=0.01)  # linear interpolation
    assert convergence_time([0.0, 1.0, 2.0], [3.0, 1.0, 0.0], 0.5) == 1.5
    assert convergence_time([0.0, 1.0], [0.1, 0.0], 0.5) == 0.0
    assert convergence_time([0.0, 1.0], [0.0, 0.6], 0.5) is None
    assert convergence_time([0.0, 1.0, 2.0], [0.0, np.nan, 0.0], 0.5) == 2.0


@pytest.mark.parametrize(
    ("rotation", "translation", "expected"),
    [
        (np.full_like(T, math.pi - 0.02), None, "stalled_antipodal"),
        (math.pi - 0.05 + 0.04 * np.exp(-T), None, "stalled_antipodal"),
        (1.0 + np.exp(-3 * T), None, "stalled"),  # law (9): skew parts agree, not consensus
        (2.0 * np.exp(-0.3 * T), None, "slow"),
        (math.pi - 1e-3 * np.exp(0.7 * T), None, "slow"),  # leaving a saddle at pi
        (0.1 + 0.2 * T, None, "other"),
        (np.exp(-3 * T), np.exp(0.5 * T), "diverged"),
        (np.exp(-3 * T), np.exp(-0.2 * T), "slow"),
        (np.exp(-3 * T), 0.5 + 0.001 * np.sin(T), "other"),
        (np.where(T > 5, np.nan, 1.0), None, "diverged"),
    ],
)
def test_classifier_on_hand_made_trajectories(rotation, translation, expected):
    trace = DisagreementTrace(T, rotation, np.zeros_like(T) if translation is None else translation)
    assert classify_run(trace) == (False, expected)


def test_criterion_tolerances_decide_success():
    trace = DisagreementTrace(T, 0.05 * np.ones_like(T), np.zeros_like(T))  # a noise floor
    assert classify_run(trace)[0] is False
    assert classify_run(trace, SuccessCriterion(rotation_tolerance=0.2)) == (True, None)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rotation_tolerance": 0.0}, "rotation_tolerance"),
        ({"translation_tolerance": -1.0}, "translation_tolerance"),
        ({"tail_fraction": 1.5}, "tail_fraction"),
        ({"progress_ratio": 1.0}, "progress_ratio"),
        ({"antipodal_margin": 4.0}, "antipodal_margin"),
    ],
)
def test_criterion_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SuccessCriterion(**kwargs)


def test_trace_rejects_mismatched_arrays():
    with pytest.raises(ValueError, match="one value per time"):
        DisagreementTrace([0.0, 1.0], [1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="max_geodesic_disagreement"):
        mc.trace_from_result(object())


# ------------------------------------------------------------------------------------------
# Summary, progress, CLI


def test_summary_table_dict_plot_and_load(tmp_path):
    store = tmp_path / "c.jsonl"
    summary = run_campaign(
        ToyScenario(seed=1), runs=12, store=store, run_function=synthetic_run, progress=False
    )
    data = json.loads(json.dumps(summary.to_dict()))
    assert data["num_runs"] == 12 and data["num_successes"] == summary.num_successes
    assert sum(data["failure_counts"].values()) == 12 - summary.num_successes
    assert set(data["failure_counts"]) <= set(mc.FAILURE_CLASSES)
    assert data["intervals"]["clopper-pearson"] == list(
        clopper_pearson_interval(summary.num_successes, 12)
    )
    assert data["missing_runs"] == []
    table = summary.to_table()
    assert f"{summary.num_successes} / 12" in table and "clopper-pearson (default)" in table
    png = summary.plot(tmp_path / "h.png")
    assert png.read_bytes()[:4] == b"\x89PNG"
    loaded = load_campaign(store, interval_method="wilson")
    assert _outcomes(loaded) == _outcomes(summary)
    assert loaded.success_interval() == wilson_interval(summary.num_successes, 12)
    assert loaded.header["versions"]["numpy"] == np.__version__


def test_progress_bar_shows_runs_successes_and_time_left(capsys):
    summary = run_campaign(
        ToyScenario(), runs=6, run_function=synthetic_run, progress=True, progress_label="toy"
    )
    err = capsys.readouterr().err
    assert "toy" in err and "6/6" in err  # tqdm: label, runs done of the total
    successes = [int(x) for x in re.findall(r"successes=(\d+)", err)]
    assert successes and successes[-1] == summary.num_successes < 6
    assert "<00:00" in err  # the estimate of the time left
    run_campaign(ToyScenario(), runs=3, run_function=synthetic_run, progress=False)
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_cli_runs_and_writes_outputs(tmp_path, monkeypatch, capsys):
    def toy_campaign(scenario, **kwargs):  # the CLI's campaign on the toy scenario
        assert scenario.name == "montecarlo_test"  # the CLI loaded the YAML file
        return run_campaign(ToyScenario(seed=6), run_function=synthetic_run, **kwargs)

    monkeypatch.setattr(cli, "run_campaign", toy_campaign)
    path = tmp_path / "scenario.yaml"
    path.write_text(REAL_SCENARIO)
    out = tmp_path / "out"
    argv = ["montecarlo", str(path), "--runs", "4", "--output", str(out), "--no-progress"]
    assert cli.main([*argv, "--horizon", "3"]) == 0
    printed = capsys.readouterr().out
    assert "/ 4" in printed and "clopper-pearson (default)" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["num_runs"] == 4 and summary["horizon"] == 3.0
    assert (out / "histograms.png").read_bytes()[:4] == b"\x89PNG"
    assert len(_run_lines(out / "campaign.jsonl")) == 4
    # same store, another campaign: a clear one-line error and exit status 2
    assert cli.main([*argv, "--horizon", "3", "--seed", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drake-consensus montecarlo: error:") and "different campaign" in err
    assert cli.main([*argv, "--runs", "0"]) == 2
    assert "runs must be an integer >= 1, got 0" in capsys.readouterr().err
    assert cli.main([*argv, "--rotation-tolerance", "-1"]) == 2
    assert "rotation_tolerance" in capsys.readouterr().err


def test_cli_interrupted_campaign_exits_130_and_keeps_the_runs(tmp_path, monkeypatch, capsys):
    path = tmp_path / "scenario.yaml"
    path.write_text(REAL_SCENARIO)
    INTERRUPT_SEEDS.add(derive_seed(0, 2))
    monkeypatch.setattr(
        cli,
        "run_campaign",
        lambda scenario, **kw: run_campaign(ToyScenario(), run_function=interrupting_run, **kw),
    )
    try:
        code = cli.main(
            [
                "montecarlo",
                str(path),
                "--runs",
                "5",
                "--workers",
                "1",  # the interrupting run function must run in this process
                "--output",
                str(tmp_path),
                "--no-progress",
            ]
        )
    finally:
        INTERRUPT_SEEDS.clear()
    assert code == 130
    assert "interrupted after 2 runs" in capsys.readouterr().err
    assert json.loads((tmp_path / "summary.json").read_text())["num_runs"] == 2


# ------------------------------------------------------------------------------------------
# The paper's claim in miniature (numpy reference integration of law (9))


def test_law9_from_the_half_pi_ball_reaches_consensus(tmp_path):
    summary = run_campaign(
        ToyScenario(seed=2024, horizon=20.0, max_angle=math.pi / 2),
        runs=4,
        store=tmp_path / "c.jsonl",
        run_function=law9_run,
        progress=False,
    )
    assert summary.num_successes == 4, summary.to_table()
    assert all(0.0 < r.convergence_time < 20.0 for r in summary.records)


# ------------------------------------------------------------------------------------------
# End to end with the real simulate (Drake)

REAL_SCENARIO = """
name: montecarlo_test
num_agents: 4
seed: 17
horizon: 4.0
log_period: 0.1
initial: {rotations: ball, max_angle: 1.5707963267948966, frame: formation_coordinates}
formation: {kind: random}
law: {kind: first_absolute}
graph: {kind: random}
"""


@pytest.mark.slow
def test_real_campaign_two_workers_end_to_end(tmp_path):
    from drake_consensus.scenario import load_scenario

    store = tmp_path / "real.jsonl"
    summary = run_campaign(
        REAL_SCENARIO, runs=4, workers=2, store=store, progress=False, path="single"
    )
    assert [r.run_index for r in summary.records] == [0, 1, 2, 3]
    assert summary.header["run_function"] == "drake_consensus.montecarlo:default_run_function"
    assert summary.header["campaign_seed"] == 17
    # The paper: from B_{pi/2} every run reaches consensus (of the G~).
    assert summary.num_successes == 4, summary.to_table()
    for record in summary.records:
        assert record.final_time == pytest.approx(4.0)
        assert record.initial_rotation_disagreement > 10 * record.final_rotation_disagreement
    # Replaying run 2 alone with simulate gives the stored record.
    scenario = load_scenario(REAL_SCENARIO)
    result = replay_run(scenario, 17, 2)
    assert result.times[-1] == pytest.approx(4.0)
    replayed = mc.RunRecord.from_trace(
        2,
        derive_seed(17, 2),
        mc.trace_from_result(result),
        SuccessCriterion(),
        0.0,
        warnings=summary.records[2].warnings,
    )
    assert replayed == dataclasses.replace(summary.records[2], wall_time=0.0)
    again = load_campaign(store).replay(2)  # from the stored scenario text
    np.testing.assert_array_equal(again.poses, result.poses)
    # Resuming the finished campaign runs nothing and changes nothing.
    before = store.read_bytes()
    again = run_campaign(load_scenario(REAL_SCENARIO), runs=4, store=store, progress=False)
    assert store.read_bytes() == before and _outcomes(again) == _outcomes(summary)
    # The default (ensemble) path: the same classes; the final disagreements agree to the
    # integrator's accuracy (1e-6, the numbers are O(1) at t = 0).
    ensemble = run_campaign(REAL_SCENARIO, runs=4, workers=2, progress=False)
    classes = [(r.success, r.failure_class) for r in summary.records]
    assert [(r.success, r.failure_class) for r in ensemble.records] == classes
    for a, b in zip(ensemble.records, summary.records, strict=True):
        assert a.final_time == b.final_time
        assert a.initial_rotation_disagreement == b.initial_rotation_disagreement
        assert abs(a.final_rotation_disagreement - b.final_rotation_disagreement) < 1e-5
        assert abs(a.final_translation_disagreement - b.final_translation_disagreement) < 1e-5


@pytest.mark.slow
def test_real_cli_with_a_yaml_file(tmp_path, capsys):
    path = tmp_path / "scenario.yaml"
    path.write_text(REAL_SCENARIO.replace("initial: {rotations: ball", "initial: {rotations: haar"))
    out = tmp_path / "out"
    code = cli.main(
        [
            "montecarlo",
            str(path),
            "--runs",
            "2",
            "--horizon",
            "1.0",
            "--seed",
            "5",
            "--output",
            str(out),
            "--no-progress",
        ]
    )
    assert code == 0
    assert "/ 2" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["num_runs"] == 2 and summary["campaign_seed"] == 5
    assert summary["horizon"] == 1.0
    records = _run_lines(out / "campaign.jsonl")
    assert [r["seed"] for r in records] == [derive_seed(5, 0), derive_seed(5, 1)]
    # Haar initial rotations leave the region of the proposition: the warning is kept per run.
    assert any("ScenarioWarning" in w for r in records for w in r["warnings"])
    assert cli.main(["montecarlo", str(tmp_path / "missing.yaml"), "--output", str(out)]) == 2
    assert "scenario file not found" in capsys.readouterr().err
