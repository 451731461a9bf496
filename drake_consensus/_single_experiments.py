"""The experiments that simulate a few scenarios each, without a campaign.

Fig. 1, Fig. 2, the counterexample (Sec. 6.2), the exponential rate (Proposition
"exponential") and the dynamic level (Sec. 7); :mod:`drake_consensus.experiments` re-exports
them (see its docstring) and runs them in :func:`drake_consensus.experiments.reproduce`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.linalg import expm

from . import analysis
from ._experiment_support import (
    LAW_LABEL,
    ExperimentReport,
    fmt,
    load_experiment_scenario,
    simulate_quietly,
)
from .graphs import laplacian
from .lie import so3_log
from .plotting import (
    plot_angle_sweep,
    plot_counterexample,
    plot_dynamic_consensus,
    plot_exponential_rate,
    plot_formation_vs_consensus,
    plot_rotation_errors,
    save_figure,
)
from .representations import get_representation
from .scenario import load_scenario, realize


def measure_decay_rate(times, values, upper: float = 1e-2, lower: float = 1e-7) -> float:
    """Exponential rate ``-d log(values)/dt``, least squares where ``lower < values < upper``.

    Used for the asymptotic rate of a disagreement that decays like ``c exp(-rate t)``; a
    negative result is a growth rate. Raises ``ValueError`` when fewer than 3 samples fall in
    the window (widen it or lengthen the horizon).
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.shape != values.shape or times.ndim != 1:
        raise ValueError(
            f"times and values must be 1-D of equal shape, got {times.shape} and {values.shape}"
        )
    if not 0 < lower < upper:
        raise ValueError(f"need 0 < lower < upper, got lower={lower!r}, upper={upper!r}")
    mask = np.isfinite(values) & (values > lower) & (values < upper)
    if mask.sum() < 3:
        raise ValueError(
            f"only {int(mask.sum())} samples in the window ({lower:g}, {upper:g}); values span "
            f"[{np.nanmin(values):.3g}, {np.nanmax(values):.3g}]"
        )
    slope = np.polyfit(times[mask], np.log(values[mask]), 1)[0]
    return float(-slope)


def _with_main_figure(report: ExperimentReport, figure, path: Path) -> ExperimentReport:
    """``report`` with ``figure`` saved at ``path`` (PNG) as its first file, the main figure."""
    report.files.insert(0, save_figure(figure, path))
    return report


# --------------------------------------------------------------------------------------------
# Fig. 1


def run_fig1(output_dir, *, quick: bool = False, workers: int = 1, diagrams_dir=None):
    """Fig. 1: laws (9) and (10) from the same initial conditions, formation vs consensus.

    Writes ``fig1/fig1_first_absolute.png`` (the paper's four upper panels) and
    ``fig1/fig1_first_relative.png`` (the four lower ones), drawn by
    :func:`plotting.plot_formation_vs_consensus`, and the two results as ``.npz``.
    """
    del quick, workers  # two short simulations either way
    folder = Path(output_dir) / "fig1"
    report = ExperimentReport("fig1", "Fig. 1: formation under the first laws (9), (10)")
    for law in ("first_absolute", "first_relative"):
        scenario = load_experiment_scenario(f"fig1_{law}", diagrams_dir=diagrams_dir)
        result = simulate_quietly(scenario)
        figure = plot_formation_vs_consensus(
            result,
            title=rf"Fig. 1, {LAW_LABEL[law]}: consensus of $\tilde G$ is the formation of $G$",
        )
        report.files.append(save_figure(figure, folder / f"fig1_{law}.png"))
        report.files.append(result.save(folder / f"fig1_{law}.npz"))
        final_consensus = float(result.consensus_error()[-1].max())
        final_formation = float(result.formation_error()[-1])
        final_pose_gap = float(result.pose_error()[-1].max())
        report.add_row(
            f"{LAW_LABEL[law]}: max ||G~_i - G~_1||_F at t = {result.times[-1]:g} s",
            fmt(final_consensus),
            "-> 0 (converges)",
            note=(
                f"formation error max ||G_i^-1 G_j - G_i*^-1 G_j*||_F = {fmt(final_formation)}; "
                f"||G_i - G_1||_F stays O(1) (max {fmt(final_pose_gap)})"
            ),
            consensus_error=final_consensus,
            formation_error=final_formation,
        )
    return report


# --------------------------------------------------------------------------------------------
# Fig. 2


def run_fig2(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Fig. 2: laws (11) (left) and (12) (right) with "sin", ``||R_i - R_1||_F`` over time.

    Same initial rotations and graph for both; drawn by :func:`plotting.plot_rotation_errors`.
    """
    del quick, workers
    folder = Path(output_dir) / "fig2"
    report = ExperimentReport("fig2", "Fig. 2: laws (11), (12) with y = (R - R^T)^vee")
    results, titles = [], []
    for name, label in (
        ("fig2_second_absolute_sin", "law (11)"),
        ("fig2_second_relative_sin", "law (12)"),
    ):
        result = simulate_quietly(load_experiment_scenario(name, diagrams_dir=diagrams_dir))
        report.files.append(result.save(folder / f"{name}.npz"))
        results.append(result)
        titles.append(rf"{label}, $y = (R - R^\top)^\vee$")
        final = float(result.max_geodesic_disagreement()[-1])
        initial_radius = float(result.max_angle()[0])
        report.add_row(
            f"{label}: max geodesic disagreement at t = {result.times[-1]:g} s (rad)",
            fmt(final),
            "-> 0 (converges)",
            note=f"initial rotations within {initial_radius:.3g} rad of I",
            final_disagreement=final,
        )
    figure = plot_rotation_errors(
        results, titles, suptitle="Fig. 2: convergence to consensus, same initial rotations"
    )
    return _with_main_figure(report, figure, folder / "fig2.png")


# --------------------------------------------------------------------------------------------
# Counterexample (Sec. 6.2)


def _laplacian_real_parts(A) -> np.ndarray:
    return np.sort(np.linalg.eigvals(laplacian(A)).real)


def run_counterexample(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Sec. 6.2: on the counterexample's data law (13) diverges and law (14) converges.

    With ``R_i = diag(-1, -1, 1)`` constant and planar translations the closed loops are linear:
    ``dT/dt = +(L kron I) T`` under (13) and ``-(L kron I) T`` under (14). Each simulation is
    compared with that closed form ``T(t) = expm(+-L t) T(0)`` (largest error relative to
    ``max |T(t)|``), and the growth/decay rate fitted over the second half of the horizon is
    reported next to ``max Re eig(L)`` / the smallest non-zero ``Re eig(L)`` (the asymptotic
    rates; a finite window mixes in the other modes).
    """
    del quick, workers
    folder = Path(output_dir) / "counterexample"
    report = ExperimentReport("counterexample", "Sec. 6.2: translation law (13) vs (14)")
    results, labels = [], []
    for name, label, sign in (
        ("counterexample_translation_absolute", "law (13)", +1.0),
        ("counterexample_translation_relative", "law (14)", -1.0),
    ):
        result = simulate_quietly(load_experiment_scenario(name, diagrams_dir=diagrams_dir))
        report.files.append(result.save(folder / f"{name}.npz"))
        results.append(result)
        labels.append(label)
        d = result.translation_disagreement()
        t = result.times
        L = laplacian(result.adjacency)
        T = result.poses[:, :, :3, 3]
        exact = np.stack([expm(sign * L * tk) @ T[0] for tk in t])
        scale = np.linalg.norm(exact, axis=-1).max(axis=1)
        closed_form_error = float((np.linalg.norm(T - exact, axis=-1).max(axis=1) / scale).max())
        real = _laplacian_real_parts(result.adjacency)
        tail = t >= 0.5 * t[-1]
        rate = sign * float(np.polyfit(t[tail], np.log(d[tail]), 1)[0])
        if sign > 0:
            predicted = float(real[-1])
            text = "diverges; growth rate over the 2nd half {} (asymptotically max Re eig(L) = {})"
            paper = "unstable: dT/dt = +(L kron I) T"
        else:
            predicted = float(real[real > 1e-9][0])
            text = "converges; decay rate over the 2nd half {} (asymptotically lambda_2 = {})"
            paper = "converges: dT/dt = -(L kron I) T"
        report.add_row(
            f"{label}: translation disagreement at t = {t[-1]:g} s (m)",
            fmt(float(d[-1])),
            paper,
            note=text.format(fmt(rate, 4), fmt(predicted, 4))
            + f"; matches expm({'+' if sign > 0 else '-'}L t) T(0) to {closed_form_error:.1e}",
            initial=float(d[0]),
            final=float(d[-1]),
            rate=rate,
            predicted_rate=predicted,
            closed_form_error=closed_form_error,
        )
    return _with_main_figure(
        report, plot_counterexample(results, labels), folder / "counterexample.png"
    )


# --------------------------------------------------------------------------------------------
# Exponential rate (Proposition "exponential")

_RATE_SCENARIO = """
name: exponential_rate
description: "law (12) on a complete graph: measured rate vs -g'(0) (L kron I) and alpha k"
num_agents: 5
seed: 0
form: swarm
horizon: 4.0
log_period: 0.01
initial: {rotations: ball, max_angle: 0.7, translations: zero}
law: {kind: second, rotation: relative, translation: none, representation: sin}
graph: {kind: fixed}
integrator: {scheme: runge_kutta5, accuracy: 1.0e-12, max_step: 0.01}
"""


def _linear_prediction_error(result, A, g0: float, start: float, stop: float) -> float:
    """Largest relative error of the linearisation ``x' = -g'(0) (L kron I) x`` at consensus.

    From the first sample where the max geodesic disagreement is below ``start``, the
    tangent vectors ``x_i = Log(R_1^T R_i)`` are propagated with ``expm(-g'(0) L t)`` and their
    max pairwise distance compared with the simulated max geodesic disagreement at every later
    sample down to ``stop``.
    """
    d = result.max_geodesic_disagreement()
    t = result.times
    first = int(np.flatnonzero(d < start)[0])
    R = result.formation_coordinates()[first, :, :3, :3]
    x = so3_log(np.swapaxes(R[:1], -1, -2) @ R, check=False)  # (n, 3)
    L = laplacian(A)
    i, j = np.triu_indices(A.shape[0], k=1)
    errors = []
    for k in range(first, t.size):
        if d[k] < stop:
            break
        xk = expm(-g0 * L * (t[k] - t[first])) @ x
        predicted = np.linalg.norm(xk[i] - xk[j], axis=-1).max()
        errors.append(abs(predicted - d[k]) / d[k])
    return float(max(errors))


def run_exponential_rate(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Proposition "exponential": law (12) on complete graphs (every pair linked).

    For random complete graphs (weights uniform in [1, 2], self-loops 1) and initial rotations
    in ``B_{0.7}(I)`` (``q < r/2 = pi/4`` for "sin" and axis-angle), measures the asymptotic
    exponential rate by projecting the disagreement on the slowest eigenvectors of Drake's
    linearization at the consensus point the run reaches (``analysis.measure_mode_rate``: the
    tangent coordinates about it, on the left eigenvectors, fit where the amplitude is in
    (1e-10, 1e-4)) and compares it with that linearization (``analysis.linearize_closed_loop``,
    whose rate must be the closed form ``g'(0) min Re lambda(L) \\ {0}`` of
    ``d x/dt = -g'(0) (L kron I) x``) and with the proof's bound:
    ``D+ V <= -alpha k V`` for ``V = max |x_kl|^2``, i.e. the disagreement decays at least at
    ``alpha k / 2`` with ``alpha = min a_kl`` and ``k = min g(theta)/theta`` over the angles met.
    """
    del workers, diagrams_dir
    folder = Path(output_dir) / "exponential_rate"
    report = ExperimentReport(
        "exponential_rate", "Proposition (exponential rate): law (12) on complete graphs"
    )
    rng = np.random.default_rng(12)
    cases = []
    graphs_per_rep = 2 if quick else 4
    panels = {}
    records = []
    for representation in ("sin", "axis_angle"):
        rep = get_representation(representation)
        curves = panels.setdefault(representation, [])
        for k in range(graphs_per_rep):
            n = 5
            A = rng.uniform(1.0, 2.0, size=(n, n))
            np.fill_diagonal(A, 1.0)
            if k == 0:
                A = np.ones((n, n))  # the unweighted complete graph: L = n I - 1 1^T
            scenario = load_scenario(
                _RATE_SCENARIO,
                {
                    "seed": 100 + k,
                    "graph.adjacency": A,
                    "law.representation": representation,
                    "name": f"exponential_rate_{representation}_{k}",
                },
            )
            result = simulate_quietly(scenario)
            d = result.max_geodesic_disagreement()
            t = result.times
            fitted = measure_decay_rate(t, d, upper=1e-3, lower=1e-8)
            loop = analysis.build_closed_loop(scenario)
            center = analysis.consensus_point_of(result.poses[-1], result.formation)
            lin = analysis.linearize_closed_loop(loop, center)
            measured, _ = analysis.measure_mode_rate(lin, t, result.poses, upper=1e-4, lower=1e-10)
            real = _laplacian_real_parts(A)
            lam2 = float(real[real > 1e-9][0])
            g0 = float(rep.g_prime(np.array(0.0)))
            linear = g0 * lam2
            prediction_error = _linear_prediction_error(result, A, g0, start=1e-3, stop=1e-8)
            alpha = float(A[~np.eye(n, dtype=bool)].min())
            theta0 = float(d[0])
            k_bound = float(rep.g_over_theta(np.array(theta0)))
            bound = alpha * k_bound / 2
            # average rate from t = 0 to the first time below 1e-6: must respect the bound
            below = np.flatnonzero(d < 1e-6)
            average = float(np.log(d[0] / d[below[0]]) / t[below[0]]) if below.size else math.nan
            records.append(
                dict(
                    representation=representation,
                    graph=k,
                    measured_rate=measured,
                    linearisation_rate=lin.rate,
                    linearisation_verdict=lin.verdict,
                    closed_form_rate=linear,
                    closed_form_difference=abs(lin.rate - linear) / linear,
                    relative_difference=abs(measured - lin.rate) / lin.rate,
                    disagreement_fit_rate=fitted,
                    average_rate=average,
                    bound_rate=bound,
                    alpha=alpha,
                    k=k_bound,
                    g_prime_0=g0,
                    lambda_2=lam2,
                    lambda_max=float(real[-1]),
                    linear_prediction_error=prediction_error,
                    initial_disagreement=theta0,
                )
            )
            report.files.append(result.save(folder / f"{scenario.name}.npz"))
            curves.append((f"graph {k}: rate {measured:.3g}", t, d, linear))
            cases.append(scenario.name)
    _with_main_figure(report, plot_exponential_rate(panels), folder / "exponential_rate.png")
    report.details["cases"] = records
    (folder / "rates.json").write_text(json.dumps(records, indent=2) + "\n")
    report.files.append(folder / "rates.json")
    for rec in records:
        report.add_row(
            f"law (12), {rec['representation']}, complete graph {rec['graph']}: "
            "asymptotic rate (1/s)",
            fmt(rec["measured_rate"], 4),
            f">= alpha k / 2 = {fmt(rec['bound_rate'], 3)}",
            note=(
                f"slowest mode of Drake's linearization, rate {fmt(rec['linearisation_rate'], 4)} "
                f"(rel. diff. {rec['relative_difference']:.1e}; closed form g'(0) lambda_2 to "
                f"{rec['closed_form_difference']:.0e}; nonzero Re eig(L) in "
                f"[{fmt(rec['lambda_2'], 4)}, {fmt(rec['lambda_max'], 4)}]); "
                "exp(-g'(0) (L kron I) t) from the state at 1e-3 predicts the disagreement to "
                f"{rec['linear_prediction_error']:.1e} (rel.); average rate from t = 0 "
                f"{fmt(rec['average_rate'], 3)}"
            ),
            **rec,
        )
    return report


# --------------------------------------------------------------------------------------------
# Dynamic level (Sec. 7, Fig. 5)


def run_dynamic(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Sec. 7 (Fig. 5): five rigid bodies, a random QSC graph, (18)+(20) and (19)+(20).

    Scenarios ``diagrams/dynamic_torque_absolute_force.yaml`` and
    ``dynamic_torque_relative_force.yaml`` (same graph and initial conditions): ``k_i = 3`` in
    (19) and (20), ``y_ij = (R_ij - R_ij^T)^vee``. Left panels ``|x_i - x_1|``
    (``x_i = Log(R_i)^vee``, rad), right ``|T_i - T_1|`` (m). Quick mode: 8 s instead of 20 s.
    """
    del workers
    folder = Path(output_dir) / "dynamic"
    report = ExperimentReport("dynamic", "Sec. 7: torque laws (18), (19) with force law (20)")
    results, titles = [], []
    overrides = {"horizon": 8.0} if quick else None
    for rotation, label in (("absolute", "(18)+(20)"), ("relative", "(19)+(20)")):
        scenario = load_experiment_scenario(
            f"dynamic_torque_{rotation}_force", overrides, diagrams_dir
        )
        result = simulate_quietly(scenario)
        report.files.append(result.save(folder / f"{scenario.name}.npz"))
        results.append(result)
        titles.append(f"laws {label}")
        dx = result.axis_angle_error()  # |x~_i - x~_1|, x~_i = Log(R~_i)^vee
        dT = result.translation_error()
        report.add_row(
            f"laws {label}: max |x_i - x_1|, max |T_i - T_1| at t = {result.times[-1]:g} s",
            f"{fmt(float(dx[-1].max()))} rad, {fmt(float(dT[-1].max()))} m",
            "-> 0 (converges)",
            note=f"simulated in {result.metadata.get('wall_time_s', math.nan):.1f} s",
            rotation=float(dx[-1].max()),
            translation=float(dT[-1].max()),
        )
    figure = plot_dynamic_consensus(
        results, titles, suptitle="Dynamic level: rotations (left) and translations (right)"
    )
    return _with_main_figure(report, figure, folder / "dynamic.png")


# --------------------------------------------------------------------------------------------
# Linearization of law (9) at its consensus points (not in the paper; docs/paper_notes.md)

_LAW9_SCENARIO = """
name: linearization_law_9
description: "law (9) linearized at consensus points of common rotation angle theta"
num_agents: 5
seed: 1
form: swarm
horizon: 1.0
initial: {rotations: ball, max_angle: 1.0, translations: unit_cube}
law: {kind: first_absolute}
graph: {kind: fixed}
"""


def _undirected_cycle(n: int) -> np.ndarray:
    return np.eye(n) + np.roll(np.eye(n), 1, axis=1) + np.roll(np.eye(n), -1, axis=1)


def run_linearization(output_dir, *, quick=False, workers=1, diagrams_dir=None):
    """Law (9) linearized with Drake at consensus points of common rotation angle theta.

    On the undirected 5-cycle, the complete graph and Fig. 1's random graph (its
    ``diagrams/fig1_first_absolute.yaml`` draw, without formation): the largest real part of the
    disagreement spectrum (:func:`drake_consensus.analysis.consensus_angle_sweep`) against
    theta, and its zero crossing (bisection): consensus points outside ``B_{pi/2}(I)`` are
    unstable (the linearization of ``(R - R^T)^vee`` at ``R_c`` is ``tr(R_c) I - R_c^T``, whose
    eigenvalue on the axis is ``2 cos theta``). Quick mode: 31 angles instead of 61.
    """
    del workers
    folder = Path(output_dir) / "linearization"
    report = ExperimentReport(
        "linearization", "law (9) linearized at consensus: stability against the angle theta"
    )
    n = 5
    graphs_ = {
        "undirected cycle": _undirected_cycle(n),
        "complete graph": np.ones((n, n)),
    }
    angles = np.linspace(0.0, np.pi - 1e-3, 31 if quick else 61)
    curves, records = {}, []
    scenarios = {
        label: load_scenario(_LAW9_SCENARIO, {"graph.adjacency": A, "name": f"law9_{k}"})
        for k, (label, A) in enumerate(graphs_.items())
    }
    fig1 = load_experiment_scenario("fig1_first_absolute", diagrams_dir=diagrams_dir)
    fig1.formation.kind = "none"
    scenarios["Fig. 1's random graph"] = fig1
    for label, scenario in scenarios.items():
        realization = realize(scenario, warn=False)
        loop = analysis.build_closed_loop(scenario, realization)

        def sweep(thetas, scenario=scenario, realization=realization, loop=loop):
            return analysis.consensus_angle_sweep(
                scenario, thetas, realization=realization, loop=loop
            )

        values = sweep(angles)
        curves[label] = values
        sign = np.sign(values)
        k = int(np.flatnonzero(sign[1:] > sign[:-1])[0]) if np.any(sign[1:] > sign[:-1]) else -1
        crossing = math.nan
        if k >= 0:
            lo, hi = float(angles[k]), float(angles[k + 1])
            while hi - lo > 1e-10:  # bisection on the sign of max Re lambda
                mid = 0.5 * (lo + hi)
                if sweep([mid])[0] > 0:
                    hi = mid
                else:
                    lo = mid
            crossing = 0.5 * (lo + hi)
        record = dict(
            graph=label,
            zero_crossing=crossing,
            max_real_part_at={
                f"{a:g}": float(v)
                for a, v in zip(
                    (0.5, 1.7, 2.5),
                    sweep([0.5, 1.7, 2.5]),
                    strict=True,
                )
            },
        )
        records.append(record)
        report.add_row(
            f"law (9), {label}: consensus angle where max Re lambda crosses 0 (rad)",
            fmt(crossing, 7),
            "(not in the paper)",
            note=(
                "Drake's linearization at consensus; max Re lambda at theta = 0.5, 1.7, 2.5: "
                + ", ".join(f"{v:.3g}" for v in record["max_real_part_at"].values())
                + "; unstable beyond pi/2 = 1.5707963"
            ),
            **record,
        )
    figure = plot_angle_sweep(
        angles,
        curves,
        title="law (9) at consensus: largest real part of the disagreement spectrum",
        critical=np.pi / 2,
    )
    _with_main_figure(report, figure, folder / "law9_angle_sweep.png")
    report.details["cases"] = records
    (folder / "law9_angle_sweep.json").write_text(
        json.dumps(
            dict(angles=angles.tolist(), curves={k: v.tolist() for k, v in curves.items()}),
            indent=2,
        )
        + "\n"
    )
    report.files.append(folder / "law9_angle_sweep.json")
    return report
