"""drake_consensus.analysis: Drake's linearization of the closed loop against finite differences of
the project's own law functions and against the paper's closed forms."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
from pydrake.systems.framework import (
    DiagramBuilder,
    InputPortSelection,
    LeafSystem,
    OutputPortSelection,
)
from pydrake.systems.primitives import FirstOrderTaylorApproximation

from drake_consensus import analysis, experiments, graphs, laws, lie
from drake_consensus.build import build_diagram
from drake_consensus.cli import main
from drake_consensus.edges import EdgeList
from drake_consensus.montecarlo import derive_seed
from drake_consensus.representations import REPRESENTATIONS
from drake_consensus.scenario import ScenarioWarning, load_scenario, realize
from drake_consensus.systems import KinematicAgent
from drake_consensus.systems.kinematic_agent import (
    kinematic_state_derivative,
    poses_from_kinematic_state,
)

REPS = sorted(REPRESENTATIONS)
N = 5
CYCLE = np.eye(N) + np.roll(np.eye(N), 1, axis=1) + np.roll(np.eye(N), -1, axis=1)
"""The undirected 5-cycle with self-loops."""


def assert_same_spectrum(actual, expected, atol):
    """The two multisets of eigenvalues agree to ``atol`` (each matched to its nearest)."""
    actual, remaining = list(np.asarray(actual)), list(np.asarray(expected))
    assert len(actual) == len(remaining), (len(actual), len(remaining))
    for z in actual:
        k = int(np.argmin(np.abs(np.asarray(remaining) - z)))
        assert abs(remaining[k] - z) <= atol, (z, remaining[k])
        remaining.pop(k)


_SCENARIO = """
name: linearization_test
num_agents: 5
seed: 3
level: kinematic
form: {form}
horizon: 1.0
initial: {{rotations: ball, max_angle: 0.8, translations: unit_cube}}
formation: {{kind: {formation}, max_angle: 0.5}}
graph: {{kind: random, density: 0.5}}
"""


def _scenario(form="swarm", formation="none", law=None, graph=None, **overrides):
    scenario = load_scenario(_SCENARIO.format(form=form, formation=formation), overrides)
    if law is not None:
        scenario.law = law
    if graph is not None:
        scenario.graph.kind = "fixed"
        scenario.graph.adjacency = np.asarray(graph, dtype=float).tolist()
    return scenario


def _law_cases():
    cases = [laws.LawSpec(kind="first_absolute"), laws.LawSpec(kind="first_relative")]
    for k, rep in enumerate(REPS):
        for rotation in ("absolute", "relative", "feedback_linearized"):
            translation = ("relative", "absolute")[k % 2]
            cases.append(
                laws.LawSpec(
                    kind="second",
                    rotation=rotation,
                    translation=translation,
                    representation=rep,
                    rotation_gain=1.5,
                    translation_gain=0.5,
                )
            )
    return cases


LAW_CASES = _law_cases()


def _law_id(spec):
    if spec.kind != "second":
        return spec.kind
    return f"{spec.rotation}-{spec.translation}-{spec.representation}"


def _state_derivative(spec, x, indices, edges, G_star):
    """The closed loop's ``dx/dt`` from the project's functions, in the diagram's state order."""
    X = x[indices]  # (n, 7)
    poses = poses_from_kinematic_state(X)
    twists = laws.evaluate_law_packed(spec, poses, edges, G_star)
    f = np.empty_like(x)
    f[indices] = kinematic_state_derivative(X, twists, 1.0)
    return f


@pytest.mark.parametrize("form", ["swarm", "per_agent"])
@pytest.mark.parametrize("formation", ["none", "random"])
@pytest.mark.parametrize("spec", LAW_CASES, ids=_law_id)
def test_drake_linearization_matches_central_differences_of_the_laws(spec, formation, form):
    """Drake's A (AutoDiffXd through every leaf system) at a generic, non-equilibrium state vs
    central differences of laws.evaluate_law + the kinematics, to 1e-7."""
    scenario = _scenario(form=form, formation=formation, law=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        loop = analysis.build_closed_loop(scenario)
        realization = realize(scenario, warn=False)
    context = loop.diagram.CreateDefaultContext()
    loop.set_state(context, realization.initial_poses)
    x0 = context.get_continuous_state_vector().CopyToVector()
    selection = dict(
        input_port_index=InputPortSelection.kNoInput,
        output_port_index=OutputPortSelection.kNoOutput,
    )
    affine = FirstOrderTaylorApproximation(loop.diagram, context, **selection)
    indices = loop.state_indices()
    edges = EdgeList.from_adjacency(realization.initial_adjacency)
    G_star = realization.formation
    f0 = _state_derivative(spec, x0, indices, edges, G_star)
    # the affine system is dx/dt = A x + f0_drake, so f(x0) = A x0 + f0_drake
    np.testing.assert_allclose(affine.A() @ x0 + affine.f0(), f0, rtol=0, atol=1e-12)
    assert np.abs(f0).max() > 1e-2, "the test point should not be an equilibrium"
    h = 1e-5
    fd = np.empty((x0.size, x0.size))
    for k in range(x0.size):
        dx = np.zeros_like(x0)
        dx[k] = h
        fd[:, k] = (
            _state_derivative(spec, x0 + dx, indices, edges, G_star)
            - _state_derivative(spec, x0 - dx, indices, edges, G_star)
        ) / (2 * h)
    scale = max(1.0, np.abs(fd).max())
    assert np.abs(affine.A() - fd).max() <= 1e-7 * scale


def _tangent_fd(spec, G0, A, G_star, h=1e-5):
    """Central differences of the law's twists under G_i -> G_i exp(delta_i^), (6n, 6n)."""
    n = G0.shape[0]
    out = np.empty((6 * n, 6 * n))
    for c in range(6 * n):
        delta = np.zeros((n, 6))
        delta.flat[c] = h
        plus = laws.evaluate_law(spec, G0 @ lie.se3_exp(delta), A, G_star)
        minus = laws.evaluate_law(spec, G0 @ lie.se3_exp(-delta), A, G_star)
        out[:, c] = ((plus - minus) / (2 * h)).ravel()
    return out


@pytest.mark.parametrize("form", ["swarm", "per_agent"])
@pytest.mark.parametrize("formation", ["none", "random"])
@pytest.mark.parametrize("spec", LAW_CASES, ids=_law_id)
def test_tangent_matrix_at_consensus_matches_the_laws(spec, formation, form):
    """At a consensus point (an equilibrium: Drake's Linearize), the tangent matrix is the
    derivative of the law's body twists along G_i exp(delta_i^); the six common directions
    (of G~ with a formation) are its kernel and are projected out."""
    scenario = _scenario(form=form, formation=formation, law=spec)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        lin = analysis.linearize_scenario(scenario, "consensus")
        realization = realize(scenario, warn=False)
    assert lin.method == "Linearize"
    expected = _tangent_fd(spec, lin.poses, realization.initial_adjacency, realization.formation)
    assert np.abs(lin.A - expected).max() <= 1e-7 * max(1.0, np.abs(expected).max())
    assert lin.consensus_basis.shape == (6 * N, 6)
    assert np.abs(lin.A @ lin.consensus_basis).max() < 1e-9
    # the disagreement spectrum is A's spectrum without the six consensus zeros
    full = np.linalg.eigvals(lin.A)
    zeros = np.sort(np.abs(full))[:6]
    assert zeros.max() < 1e-7
    assert lin.eigenvalues.size == 6 * N - 6
    assert lin.verdict in analysis.VERDICTS


@pytest.mark.parametrize("representation", REPS)
@pytest.mark.parametrize("form", ["swarm", "per_agent"])
def test_law_12_rate_is_g_prime_0_times_the_smallest_nonzero_laplacian_real_part(
    representation, form
):
    """Law (12) at consensus: rate = k g'(0) min Re lambda(L) \\ {0} (a weighted digraph)."""
    rng = np.random.default_rng(4)
    A = graphs.random_quasi_strongly_connected(N, rng) * rng.uniform(0.5, 2.0, size=(N, N))
    A = graphs.with_self_loops(A)
    gain = 1.7
    spec = laws.LawSpec(
        kind="second",
        rotation="relative",
        translation="none",
        representation=representation,
        rotation_gain=gain,
    )
    lin = analysis.linearize_scenario(_scenario(form=form, law=spec, graph=A), "consensus")
    real = np.sort(np.linalg.eigvals(graphs.laplacian(A)).real)
    g0 = float(REPRESENTATIONS[representation].g_prime(np.array(0.0)))
    expected = gain * g0 * real[real > 1e-9][0]
    assert lin.verdict == "stable"
    assert lin.rate == pytest.approx(expected, rel=1e-9)
    # the whole rotation spectrum is -k g'(0) lambda(L) (x3), the translations are constant
    lam = np.linalg.eigvals(graphs.laplacian(A))
    lam = lam[np.abs(lam) > 1e-9]
    predicted = np.sort_complex(np.repeat(-gain * g0 * lam, 3))
    assert_same_spectrum(lin.eigenvalues, predicted, 1e-9)


def _law_9_cycle_spectrum(theta):
    """Closed form at a consensus of law (9) on the undirected cycle: rotations -lambda_k mu with
    mu in {2 cos theta, 1 + cos theta +- i sin theta} (tr(R_c) I - R_c^T), translations
    -lambda_k nu with nu in {2, 1 + cos theta +- i sin theta} (I + R_c)."""
    lam = np.linalg.eigvalsh(graphs.laplacian(CYCLE))
    lam = lam[lam > 1e-9]
    plane = 1 + np.cos(theta) + 1j * np.sin(theta)
    mus = [2 * np.cos(theta), plane, plane.conjugate(), 2.0, plane, plane.conjugate()]
    return np.sort_complex(np.array([-lk * mu for lk in lam for mu in mus]))


@pytest.mark.parametrize(
    "theta, max_real", [(0.5, -2.4256), (1.4, -0.4698), (1.7, 0.9323), (2.5, 5.7971)]
)
def test_law_9_consensus_beyond_pi_over_2_is_unstable(theta, max_real):
    """The issue's numbers: real part -2.4 at theta = 0.5, +0.93 at 1.7 and +5.8 at 2.5."""
    scenario = _scenario(law=laws.LawSpec(kind="first_absolute"), graph=CYCLE)
    lin = analysis.linearize_scenario(scenario, "consensus", angle=theta)
    assert lin.method == "Linearize"
    assert float(lin.eigenvalues.real.max()) == pytest.approx(max_real, abs=1e-4)
    # rotations and translations share the eigenvalues -lambda_k (1 + e^{+-i theta}) and the
    # translations depend on the rotations: Jordan blocks, accurate to ~sqrt(eps) only
    assert_same_spectrum(lin.eigenvalues, _law_9_cycle_spectrum(theta), 1e-6)
    assert lin.verdict == ("stable" if theta < np.pi / 2 else "unstable")


def test_law_9_at_pi_over_2_is_marginal_and_the_crossing_is_there():
    scenario = _scenario(law=laws.LawSpec(kind="first_absolute"), graph=CYCLE)
    assert analysis.linearize_scenario(scenario, "consensus", angle=np.pi / 2).verdict == (
        "marginal"
    )
    below = analysis.linearize_scenario(scenario, "consensus", angle=np.pi / 2 - 1e-3)
    above = analysis.linearize_scenario(scenario, "consensus", angle=np.pi / 2 + 1e-3)
    assert below.verdict == "stable" and above.verdict == "unstable"


def _paper_dynamic_closed_loop(A, rotation, k_rot, k_tr, g0):
    """The paper's Section 7 closed loop linearized at consensus, coordinates per agent
    [phi, rho, omega, v]: (19): d omega-bar'/dt = -k omega-bar', omega-bar' = omega + g'(0) L phi;
    (18): d omega-bar/dt = -phi - D omega-bar, omega-bar = omega + L phi (at R = I);
    (20): d v-bar/dt = -k v-bar, v-bar = v + L rho; and dphi/dt = omega, drho/dt = v."""
    n = A.shape[0]
    L = graphs.laplacian(A)
    D = np.diag(A.sum(axis=1))
    I3 = np.eye(3)
    M = np.zeros((12 * n, 12 * n))

    def block(row, col, matrix):  # row/col: 0 phi, 1 rho, 2 omega, 3 v
        for i in range(n):
            for j in range(n):
                M[
                    12 * i + 3 * row : 12 * i + 3 * row + 3, 12 * j + 3 * col : 12 * j + 3 * col + 3
                ] += matrix[i, j] * I3

    eye = np.eye(n)
    block(0, 2, eye)
    block(1, 3, eye)
    if rotation == "relative":
        block(2, 0, -k_rot * g0 * L)
        block(2, 2, -k_rot * eye - g0 * L)
    else:
        block(2, 0, -eye - D @ L)
        block(2, 2, -L - D)
    block(3, 1, -k_tr * L)
    block(3, 3, -k_tr * eye - L)
    return M


@pytest.mark.parametrize("representation", ["sin", "axis_angle", "modified_rodrigues"])
@pytest.mark.parametrize("rotation", ["absolute", "relative"])
def test_dynamic_level_at_consensus_is_the_papers_closed_loop(rotation, representation):
    """(18)+(20) and (19)+(20), rigid bodies: Drake's tangent matrix at consensus equals the
    closed loop the paper derives (the error variables' dynamics), entry by entry."""
    path = f"diagrams/dynamic_torque_{rotation}_force.yaml"
    scenario = load_scenario(path, {"dynamic.law.representation": representation})
    law = scenario.dynamic.law
    realization = realize(scenario, warn=False)
    lin = analysis.linearize_scenario(scenario, "consensus", realization=realization)
    assert lin.method == "Linearize"
    g0 = float(REPRESENTATIONS[representation].g_prime(np.array(0.0)))
    expected = _paper_dynamic_closed_loop(
        realization.initial_adjacency, rotation, law.rotation_gain, law.translation_gain, g0
    )
    assert np.abs(lin.A - expected).max() < 1e-8
    assert lin.verdict == "stable"
    # (18) steers to R = I: only the 3 translation directions are consensus directions there
    assert lin.consensus_basis.shape[1] == (3 if rotation == "absolute" else 6)
    if rotation == "relative":  # spectrum {-g'(0) lambda(L)} u {-k} u {-lambda(L)} u {-k}
        lam = np.linalg.eigvals(graphs.laplacian(realization.initial_adjacency)).real
        lam2 = lam[lam > 1e-9].min()
        expected = min(law.rotation_gain, law.translation_gain, g0 * lam2, lam2)
        # (coinciding eigenvalues, e.g. k = g'(0) lambda, form Jordan blocks: ~sqrt(eps))
        assert lin.rate == pytest.approx(expected, rel=1e-6)


def test_dynamic_formation_spectrum_is_the_consensus_spectrum():
    """With a formation, the tilde variables obey the consensus closed loop: same spectrum."""
    base = load_scenario("diagrams/dynamic_torque_relative_force.yaml")
    formed = load_scenario(
        "diagrams/dynamic_torque_relative_force.yaml", {"formation": {"kind": "random"}}
    )
    a = analysis.linearize_scenario(base, "consensus")
    b = analysis.linearize_scenario(formed, "consensus")
    assert_same_spectrum(a.eigenvalues, b.eigenvalues, 1e-6)  # Jordan blocks at -2: ~sqrt(eps)


def test_final_state_of_a_converged_run_is_a_stable_equilibrium():
    scenario = _scenario(law=laws.LawSpec(kind="first_relative"), horizon=20.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        lin = analysis.linearize_scenario(scenario, "final")
    assert lin.verdict == "stable"
    assert np.abs(lin.f0).max() < 1e-3


def test_initial_state_uses_the_taylor_approximation():
    lin = analysis.linearize_scenario(_scenario(law=laws.LawSpec(kind="first_relative")), "initial")
    assert lin.method == "FirstOrderTaylorApproximation"
    assert not lin.at_equilibrium
    assert np.abs(lin.f0).max() > 1e-2


def test_to_json_shape_and_slowest_mode():
    lin = analysis.linearize_scenario(_scenario(law=laws.LawSpec(kind="first_absolute")))
    payload = json.loads(json.dumps(lin.to_json()))
    assert set(payload) == {"eigenvalues", "rate", "verdict"}
    assert all(len(pair) == 2 for pair in payload["eigenvalues"])
    assert payload["rate"] == pytest.approx(-max(re for re, _ in payload["eigenvalues"]))
    value, left, right = lin.slowest_mode()
    assert value.real == pytest.approx(-lin.rate)
    assert left @ right == pytest.approx(1.0)
    # an eigenvector of the disagreement dynamics: A right = value right + consensus directions
    Q = lin.basis
    np.testing.assert_allclose(Q.T @ lin.A @ right, value * (Q.T @ right), atol=1e-9)
    assert np.abs(left @ lin.consensus_basis).max() < 1e-12


def test_switching_graph_is_a_clear_error_naming_the_block():
    scenario = _scenario(graph=None)
    scenario.graph.kind = "switching_random"
    scenario.graph.switching_period = 0.5
    with pytest.raises(
        ValueError,
        match=r"topology \(SwitchingTopology\) has [a-z ]+ state: linearize needs a fixed graph",
    ):
        analysis.linearize_scenario(scenario)


def test_sampled_measurement_is_a_clear_error_naming_the_block():
    scenario = load_scenario("diagrams/sampled_noisy_switching_first_absolute.yaml")
    scenario.graph.kind = "random"
    with pytest.raises(ValueError, match=r"agent_0 \(SampledKinematicAgent\) has discrete state"):
        analysis.linearize_scenario(scenario)
    scenario.measurement.exact_sampled_agents = False
    with pytest.raises(ValueError, match=r"measurement \(NoisyPoseSampler\) has discrete state"):
        analysis.linearize_scenario(scenario)


def test_check_linearizable_on_a_diagram_with_abstract_state():
    scenario = _scenario()
    built = build_diagram(scenario)
    with pytest.raises(
        ValueError,
        match=r"topology \(SwitchingTopology\) has (discrete|abstract|discrete and abstract) state",
    ):
        analysis.check_linearizable(built.diagram)


def test_bad_arguments():
    scenario = _scenario()
    with pytest.raises(ValueError, match="at must be one of"):
        analysis.linearize_scenario(scenario, "middle")
    with pytest.raises(ValueError, match=r"angle must be in \[0, pi\]"):
        analysis.linearize_scenario(scenario, "consensus", angle=4.0)
    with pytest.raises(ValueError, match="angle is for at='consensus' only"):
        analysis.linearize_scenario(scenario, "initial", angle=1.0)


@pytest.mark.slow
def test_cli_linearize_json_and_switching_error_in_a_subprocess():
    """The CLI prints exactly the JSON object; a switching graph exits with a message, never an
    abort (Drake's Linearize is never reached)."""
    code = "from drake_consensus.cli import main; import sys; sys.exit(main(sys.argv[1:]))"
    ok = subprocess.run(
        [sys.executable, "-c", code, "linearize", "diagrams/fig1_first_relative.yaml", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert ok.returncode == 0, ok.stderr
    payload = json.loads(ok.stdout)
    assert list(payload) == ["eigenvalues", "rate", "verdict"]
    assert payload["verdict"] == "stable"
    bad = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "linearize",
            "diagrams/sampled_noisy_switching_first_absolute.yaml",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2, (bad.returncode, bad.stderr)
    assert "(SampledKinematicAgent) has discrete state" in bad.stderr


def test_stalled_law_9_run_rests_at_a_stable_non_consensus_equilibrium():
    """Run 1 of the Haar campaign of law (9) stalls: its end state is an equilibrium (f0 ~ 0)
    with no unstable direction, and zero eigenvalues along the set of equilibria it lies on."""
    scenario = load_scenario("diagrams/montecarlo_haar_first_absolute.yaml")
    seed = derive_seed(scenario.seed, 1)
    poses = analysis.end_states(scenario, [seed])
    R = poses[0, :, :3, :3]
    assert max(lie.so3_angle(R[0].T @ Rj) for Rj in R) > 1.0, "run 1 should not converge"
    (result,) = analysis.classify_end_states(scenario, [seed], poses)
    assert result["seed"] == seed
    assert result["residual"] < 1e-4  # near an equilibrium, to the integrator accuracy
    assert result["equilibrium"] == "stable"
    assert result["verdict"] == "marginal"
    assert abs(result["max_real_part"]) < 1e-6


def test_consensus_of_law_9_beyond_pi_over_2_is_classified_a_saddle():
    scenario = load_scenario("diagrams/montecarlo_haar_first_absolute.yaml")
    realization = realize(scenario, warn=False)
    poses = analysis.consensus_poses(realization, 2.5)
    (result,) = analysis.classify_end_states(scenario, [scenario.seed], poses[None])
    assert result["equilibrium"] == "saddle" and result["verdict"] == "unstable"
    assert result["max_real_part"] > 1.0
    assert result["residual"] < 1e-12


@pytest.mark.slow
def test_linearization_experiment_finds_the_zero_crossing_at_pi_over_2(tmp_path):
    report = experiments.run_linearization(tmp_path, quick=True)
    assert (tmp_path / "linearization" / "law9_angle_sweep.png").is_file()
    assert len(report.rows) == 3
    for record in report.details["cases"]:
        assert record["zero_crossing"] == pytest.approx(np.pi / 2, abs=1e-8)
        values = list(record["max_real_part_at"].values())
        assert values[0] < 0 < values[1] < values[2]


@pytest.mark.slow
def test_cli_linearize_text_output_dynamic_level_and_angle(capsys):
    assert main(["linearize", "diagrams/dynamic_torque_relative_force.yaml"]) == 0
    out = capsys.readouterr().out
    assert "linearized at a consensus point with Drake's Linearize" in out
    assert "verdict: stable" in out and "6 consensus directions projected out" in out
    assert main(["linearize", "diagrams/fig2_second_relative_sin.yaml", "--at", "final"]) == 0
    out = capsys.readouterr().out
    assert "the state at the horizon" in out
    argv = ["linearize", "diagrams/fig1_first_absolute.yaml", "--angle", "2.5", "--json"]
    assert main(argv) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["verdict"] == "unstable" and payload["rate"] < 0
    assert main(["linearize", "diagrams/fig1_first_absolute.yaml", "--angle", "4"]) == 2
    assert "angle must be in [0, pi]" in capsys.readouterr().err


def _half_law_10(G, edges):
    """A custom law written with the project's unchecked law functions (object arrays work)."""
    return 0.5 * laws.first_law_relative(G, edges, check=False)


@pytest.mark.parametrize("form", ["swarm", "per_agent"])
def test_custom_law_linearizes_like_the_built_in_law_it_scales(form):
    """A custom law that accepts AutoDiffXd arrays linearizes too: half law (10) has half its
    tangent matrix (and half its rate) at the same consensus point."""
    laws.register_law("half_law_10_for_analysis", _half_law_10)
    custom = _scenario(
        form=form, law=laws.LawSpec(kind="custom", function="half_law_10_for_analysis")
    )
    built_in = _scenario(form=form, law=laws.LawSpec(kind="first_relative"))
    a = analysis.linearize_scenario(custom, "consensus")
    b = analysis.linearize_scenario(built_in, "consensus")
    np.testing.assert_allclose(a.A, 0.5 * b.A, atol=1e-12)
    assert a.rate == pytest.approx(0.5 * b.rate, rel=1e-9)


class _ZeroTwist(LeafSystem):
    """A plain (float-only) LeafSystem: no scalar conversion."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort(
            "twist", 6, lambda context, output: output.SetFromVector(np.zeros(6))
        )


def test_a_block_without_scalar_conversion_is_named():
    builder = DiagramBuilder()
    agent = builder.AddSystem(KinematicAgent())
    agent.set_name("agent_0")
    zero = builder.AddSystem(_ZeroTwist())
    zero.set_name("zero")
    builder.Connect(zero.get_output_port(0), agent.get_twist_input_port())
    loop = analysis.ClosedLoop(
        builder.Build(), "kinematic", [agent], np.ones((1, 1)), None, laws.LawSpec()
    )
    with pytest.raises(ValueError, match=r"zero \(_ZeroTwist\) does not convert to AutoDiffXd"):
        analysis.linearize_closed_loop(loop, np.eye(4)[None])
