"""The ensemble form (systems/ensemble.py, montecarlo.simulate_ensemble) and the early stop."""

import dataclasses
import math

import numpy as np
import pytest
from campaign_scenarios import haar_campaign
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_consensus import builders, laws, lie
from drake_consensus.edges import EdgeList
from drake_consensus.graphs import random_quasi_strongly_connected
from drake_consensus.montecarlo import (
    DisagreementTrace,
    SuccessCriterion,
    classify_run,
    derive_seed,
    ensemble_supported,
    run_campaign,
    simulate_ensemble,
    stop_rule_for,
)
from drake_consensus.scenario import load_scenario
from drake_consensus.simulation import simulate
from drake_consensus.stopping import StopRule, ensemble_disagreements, max_off_diagonal_degree
from drake_consensus.systems.ensemble import KinematicEnsemble, block_diagonal_edges
from drake_consensus.systems.kinematic_agent import (
    STATE_SIZE,
    kinematic_state_derivative,
    poses_from_kinematic_state,
)

HAAR = haar_campaign(name="ensemble_test", seed=3, horizon=20.0)


def _scenario(text=HAAR, **changes):
    return dataclasses.replace(load_scenario(text), **changes)


def _runs(scenario, count, campaign_seed=0):
    return [dataclasses.replace(scenario, seed=derive_seed(campaign_seed, k)) for k in range(count)]


def _random_runs(R, n, rng):
    poses = np.stack(
        [lie.make_pose(lie.random_rotations(n, rng), rng.uniform(size=(n, 3))) for _ in range(R)]
    )
    edges = [EdgeList.from_adjacency(random_quasi_strongly_connected(n, rng)) for _ in range(R)]
    return poses, edges


# -- block-diagonal edges ---------------------------------------------------------------------


def test_block_diagonal_edges_sum_each_run_alone():
    rng = np.random.default_rng(1)
    _, edges = _random_runs(3, 4, rng)
    block = block_diagonal_edges(edges)
    assert block.num_agents == 12
    assert block.num_edges == sum(e.num_edges for e in edges)
    dense = block.to_adjacency()
    for k, e in enumerate(edges):
        np.testing.assert_array_equal(dense[4 * k : 4 * k + 4, 4 * k : 4 * k + 4], e.to_adjacency())
    assert np.count_nonzero(dense) == block.num_edges  # nothing off the diagonal blocks
    values = rng.normal(size=(block.num_edges, 3))
    summed = block.sum_by_receiver(values)
    start = 0
    for k, e in enumerate(edges):
        alone = e.sum_by_receiver(values[start : start + e.num_edges])
        np.testing.assert_array_equal(summed[4 * k : 4 * k + 4], alone)
        start += e.num_edges


def test_block_diagonal_edges_rejects_bad_input():
    with pytest.raises(ValueError, match="non-empty sequence of EdgeList"):
        block_diagonal_edges([])
    with pytest.raises(ValueError, match="non-empty sequence of EdgeList"):
        block_diagonal_edges([np.eye(3)])
    with pytest.raises(ValueError, match="same num_agents"):
        block_diagonal_edges(
            [EdgeList.from_adjacency(np.eye(3)), EdgeList.from_adjacency(np.eye(4))]
        )


# -- the leaf system --------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["first_absolute", "first_relative"])
def test_ensemble_derivative_is_each_runs_swarm_derivative_bit_for_bit(kind):
    rng = np.random.default_rng(2)
    R, n = 4, 5
    poses, edges = _random_runs(R, n, rng)
    law = laws.LawSpec(kind=kind)
    ensemble = KinematicEnsemble(law=law, initial_poses=poses, edge_lists=edges, horizon=1.0)
    context = ensemble.CreateDefaultContext()
    derivatives = ensemble.AllocateTimeDerivatives()
    ensemble.CalcTimeDerivatives(context, derivatives)
    x_dot = derivatives.CopyToVector().reshape(R, n, STATE_SIZE)
    x = context.get_continuous_state_vector().CopyToVector().reshape(R, n, STATE_SIZE)
    for k in range(R):
        rows = poses_from_kinematic_state(x[k])
        xi = laws.evaluate_law_packed(law, rows, edges[k])
        np.testing.assert_array_equal(x_dot[k], kinematic_state_derivative(x[k], xi, 1.0, rows))


def test_ensemble_disagreements_match_the_results_metrics():
    rng = np.random.default_rng(4)
    poses, edges = _random_runs(3, 5, rng)
    G_star = np.stack([lie.make_pose(lie.random_rotations(5, rng), np.zeros((5, 3)))] * 3)
    ensemble = KinematicEnsemble(
        law=laws.LawSpec(kind="first_absolute"),
        initial_poses=poses,
        edge_lists=edges,
        formation=G_star,
        horizon=1.0,
    )
    context = ensemble.CreateDefaultContext()
    out = ensemble.get_disagreements_output_port().Eval(context)
    for k in range(3):
        G_tilde = poses[k] @ lie.se3_inverse(G_star[k])
        R_t = G_tilde[:, :3, :3]
        expected = max(lie.so3_angle(R_t[i].T @ R_t[j]) for i in range(5) for j in range(i + 1, 5))
        spread = max(
            np.linalg.norm(G_tilde[i, :3, 3] - G_tilde[j, :3, 3])
            for i in range(5)
            for j in range(i + 1, 5)
        )
        assert out[k] == pytest.approx(expected, abs=1e-12)
        assert out[3 + k] == pytest.approx(spread, abs=1e-12)
    np.testing.assert_allclose(ensemble.GetPoses(context), poses, atol=1e-15)


def test_ensemble_rejects_bad_arguments():
    rng = np.random.default_rng(5)
    poses, edges = _random_runs(2, 3, rng)
    law = laws.LawSpec(kind="first_absolute")
    with pytest.raises(ValueError, match=r"law must be a laws\.LawSpec"):
        KinematicEnsemble(law="first", initial_poses=poses, edge_lists=edges, horizon=1.0)
    with pytest.raises(ValueError, match=r"\(R, n, 4, 4\)"):
        KinematicEnsemble(law=law, initial_poses=poses[0], edge_lists=edges, horizon=1.0)
    with pytest.raises(ValueError, match="one EdgeList of 3 agents per run"):
        KinematicEnsemble(law=law, initial_poses=poses, edge_lists=edges[:1], horizon=1.0)
    with pytest.raises(ValueError, match="horizon"):
        KinematicEnsemble(law=law, initial_poses=poses, edge_lists=edges, horizon=-1.0)
    with pytest.raises(ValueError, match="formation must have the shape"):
        KinematicEnsemble(
            law=law, initial_poses=poses, edge_lists=edges, horizon=1.0, formation=poses[0]
        )
    rule = StopRule(1e-3, 1e-3, 1.0)
    with pytest.raises(ValueError, match="degrees must be 2 finite non-negative"):
        KinematicEnsemble(
            law=law, initial_poses=poses, edge_lists=edges, horizon=1.0, stop_rule=rule
        )
    with pytest.raises(ValueError, match="stop_rule must be"):
        KinematicEnsemble(
            law=law, initial_poses=poses, edge_lists=edges, horizon=1.0, stop_rule="early"
        )


def test_add_kinematic_ensemble_in_a_diagram():
    rng = np.random.default_rng(6)
    poses, edges = _random_runs(2, 3, rng)
    builder = DiagramBuilder()
    ensemble = builders.AddKinematicEnsemble(
        builder=builder,
        law=laws.LawSpec(kind="first_relative"),
        initial_poses=poses,
        edge_lists=edges,
        horizon=2.0,
    )
    assert ensemble.get_name() == "ensemble"
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(2.0 + 1e-9)  # Drake handles the update events at t = 2 after it
    context = ensemble.GetMyContextFromRoot(simulator.get_context())
    times, rotation, translation = ensemble.log(context)
    np.testing.assert_allclose(times, np.arange(5) * 0.5)
    assert rotation.shape == translation.shape == (2, 5)
    assert np.all(rotation[:, -1] < rotation[:, 0])
    with pytest.raises(ValueError, match="builder must be a pydrake DiagramBuilder"):
        builders.AddKinematicEnsemble(
            builder=None,
            law=laws.LawSpec(kind="first_relative"),
            initial_poses=poses,
            edge_lists=edges,
            horizon=2.0,
        )


# -- against single runs ----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["first_absolute", "first_relative"])
def test_ensemble_matches_single_runs_to_the_integrator_accuracy(kind):
    scenario = _scenario(law=laws.LawSpec(kind=kind))
    scenarios = _runs(scenario, 6)
    runs = simulate_ensemble(scenarios)
    criterion = SuccessCriterion()
    for s, run in zip(scenarios, runs, strict=True):
        single = simulate(s)
        np.testing.assert_array_equal(run.times, single.times)  # the same log samples
        rotation, translation = (
            single.max_geodesic_disagreement(),
            single.translation_disagreement(),
        )
        assert run.rotation[0] == rotation[0] and run.translation[0] == translation[0]
        # Accuracy 1e-6 per step (relative to O(1) states): agree to a few times that.
        np.testing.assert_allclose(run.rotation, rotation, rtol=0, atol=2e-5)
        np.testing.assert_allclose(run.translation, translation, rtol=0, atol=2e-5)
        assert run.decision_time is None
        alone = classify_run(single, criterion)
        assert (
            classify_run(DisagreementTrace(run.times, run.rotation, run.translation), criterion)
            == alone
        )


def test_ensemble_warnings_are_those_of_the_single_run():
    runs = simulate_ensemble(_runs(_scenario(), 3))
    for run in runs:  # Haar rotations leave the region of law (9)'s proposition
        assert run.warnings and all(w.startswith("ScenarioWarning") for w in run.warnings)
    quiet = simulate_ensemble(_runs(_scenario(), 3), quiet_warnings=(UserWarning,))
    assert all(run.warnings == () for run in quiet)


def test_simulate_ensemble_rejects_what_it_cannot_integrate():
    scenario = _scenario()
    with pytest.raises(ValueError, match="at least one run"):
        simulate_ensemble([])
    with pytest.raises(ValueError, match="differ in their seed only"):
        simulate_ensemble([scenario, dataclasses.replace(scenario, horizon=5.0)])
    sampled = dataclasses.replace(
        scenario, measurement=dataclasses.replace(scenario.measurement, sampling_period=0.1)
    )
    with pytest.raises(ValueError, match="cannot run as an ensemble: sampled or noisy"):
        simulate_ensemble([sampled])


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({"level": "dynamic"}, "level 'dynamic'"),
        ({"measurement": {"sampling_period": 0.1}}, "sampled or noisy"),
        ({"measurement": {"noise": "additive", "magnitude": 0.1}}, "sampled or noisy"),
        ({"graph": {"kind": "switching_random"}}, "switching graph"),
    ],
)
def test_ensemble_supported_names_the_reason(change, reason):
    scenario = _scenario()
    assert ensemble_supported(scenario) == (True, "")
    key, value = next(iter(change.items()))
    if isinstance(value, dict):
        value = dataclasses.replace(getattr(scenario, key), **value)
    ok, why = ensemble_supported(dataclasses.replace(scenario, **{key: value}))
    assert not ok and reason in why


# -- the early stop ---------------------------------------------------------------------------


def test_stop_rule_decides_with_the_translation_bound():
    rule = StopRule(rotation_tolerance=1e-3, translation_tolerance=1e-3, horizon=100.0)
    degrees = np.array([2.0, 2.0, 2.0, 2.0, 2.0])
    r = np.array([5e-4, 5e-4, 2e-3, 5e-4, np.nan])
    d = np.array([5e-4, 9e-4, 1e-4, 1e-4, 1e-4])
    # run 0: d e^{2 * 2 * 5e-4 * 90} = 5e-4 e^{0.18} < 1e-3; run 1: 9e-4 e^{0.18} > 1e-3;
    # run 2: rotation above its tolerance; run 3 decided; run 4: NaN never decided.
    np.testing.assert_array_equal(
        rule.decided(10.0, r, d, degrees), [True, False, False, True, False]
    )
    assert rule.decided(100.0, r, d, degrees)[1]  # no time left: no growth
    # The bound is d (H) = d e^{2 k Delta r (H - t)}: decided just below the tolerance it
    # predicts, not just above it.
    bound = 9e-4 * math.exp(2 * 2.0 * 5e-4 * 90.0)
    for tolerance, decided in ((bound * (1 + 1e-9), True), (bound * (1 - 1e-9), False)):
        rule_at = StopRule(1e-3, tolerance, 100.0)
        assert rule_at.decided(10.0, r, d, degrees)[1] == decided, (tolerance, decided)
    # gain 5: 5e-4 e^{0.9} = 1.2e-3 > 1e-3
    assert not StopRule(1e-3, 1e-3, 100.0, translation_gain=5.0).decided(10.0, r, d, degrees)[0]
    # Rotations must also be inside the hull argument's ball (pi / 4), whatever the tolerance.
    wide = StopRule(rotation_tolerance=1.0, translation_tolerance=1.0, horizon=1.0)
    assert not wide.decided(0.0, [0.9], [0.0], [1.0])[0]
    assert wide.decided(0.0, [0.7], [0.0], [1.0])[0]


def test_stop_rule_rejects_bad_values():
    with pytest.raises(ValueError, match="horizon"):
        StopRule(1e-3, 1e-3, 0.0)
    with pytest.raises(ValueError, match="rotation_tolerance"):
        StopRule(-1.0, 1e-3, 1.0)
    with pytest.raises(ValueError, match="time"):
        StopRule(1e-3, 1e-3, 1.0).decided(-1.0, [0.0], [0.0], [1.0])
    with pytest.raises(ValueError, match="square"):
        max_off_diagonal_degree(np.ones(3))
    assert max_off_diagonal_degree(np.array([[1.0, 2.0], [0.5, 1.0]])) == 2.0


def test_stop_rule_for_covers_law_10_only():
    criterion = SuccessCriterion()
    assert stop_rule_for(_scenario(), criterion) is None  # law (9)
    rule = stop_rule_for(_scenario(law=laws.LawSpec(kind="first_relative")), criterion)
    assert rule == StopRule(1e-3, 1e-3, 20.0, 1.0)


@pytest.mark.slow
def test_early_stop_keeps_every_class_and_ends_the_chunk():
    scenario = _scenario(law=laws.LawSpec(kind="first_relative"), horizon=60.0)
    scenarios = _runs(scenario, 20)
    criterion = SuccessCriterion()
    full = simulate_ensemble(scenarios)
    early = simulate_ensemble(scenarios, stop_rule=stop_rule_for(scenario, criterion))
    assert all(run.decision_time is not None for run in early)  # law (10): all converge
    for a, b in zip(full, early, strict=True):
        assert b.times[-1] == b.decision_time < 60.0
        n = b.times.size  # the stopped trace is the full one up to the decision
        np.testing.assert_array_equal(b.times, a.times[:n])
        np.testing.assert_array_equal(b.rotation, a.rotation[:n])
        np.testing.assert_array_equal(b.translation, a.translation[:n])
        # ... and the full run indeed stays below the tolerances after it
        assert np.all(a.rotation[n - 1 :] < criterion.rotation_tolerance)
        assert np.all(a.translation[n - 1 :] < criterion.translation_tolerance)
        assert classify_run(DisagreementTrace(a.times, a.rotation, a.translation), criterion) == (
            True,
            None,
        )
        assert classify_run(DisagreementTrace(b.times, b.rotation, b.translation), criterion) == (
            True,
            None,
        )


@pytest.mark.slow
def test_early_stop_through_run_campaign_gives_the_same_records_up_to_the_tail():
    text = HAAR.replace("first_absolute", "first_relative")
    full = run_campaign(text, runs=12, progress=False, early_stop=False)
    early = run_campaign(text, runs=12, progress=False)  # default: stop decided runs
    assert [r.success for r in early.records] == [r.success for r in full.records]
    for a, b in zip(full.records, early.records, strict=True):
        assert a.final_time == 20.0 and b.final_time < 20.0
        assert a.convergence_time == b.convergence_time  # same samples up to the decision
        assert b.final_rotation_disagreement < 1e-3 and b.final_translation_disagreement < 1e-3
    with pytest.raises(ValueError, match="early_stop must be True, False or 'auto'"):
        run_campaign(text, runs=1, progress=False, early_stop="yes")


def test_ensemble_disagreements_of_a_single_agent_are_zero():
    rows = np.tile(np.concatenate([np.eye(3).ravel(), np.zeros(3)]), (2, 1))
    rotation, translation = ensemble_disagreements(rows, 2)
    np.testing.assert_array_equal(rotation, [0.0, 0.0])
    np.testing.assert_array_equal(translation, [0.0, 0.0])


@pytest.mark.slow
def test_ensemble_runs_are_as_accurate_as_single_runs_against_a_tight_reference():
    # Every accepted ensemble step passes every run's own error test (docs/early_stop.md):
    # against a reference at accuracy 1e-9, the ensemble's error stays at the size of the
    # accuracy (1e-6), like the single runs'.
    scenario = _scenario(horizon=4.0)
    scenarios = _runs(scenario, 2)
    worst_ensemble = worst_single = 0.0
    for s, run in zip(scenarios, simulate_ensemble(scenarios), strict=True):
        tight = dataclasses.replace(s, integrator=dataclasses.replace(s.integrator, accuracy=1e-9))
        reference = simulate(tight).max_geodesic_disagreement()
        single = simulate(s).max_geodesic_disagreement()
        worst_ensemble = max(worst_ensemble, np.abs(run.rotation - reference).max())
        worst_single = max(worst_single, np.abs(single - reference).max())
    print(f"max error: ensemble {worst_ensemble:.2e} rad, single runs {worst_single:.2e} rad")
    assert worst_ensemble < 1e-5 and worst_single < 1e-5
    assert worst_ensemble <= 3 * worst_single
