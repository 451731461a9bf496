"""Shared helpers of the benchmark scripts: machine info, building and timing scenarios.

Not part of the package and not tests: each ``bench_*.py`` script prints a table of ratios
measured side by side in one run (see benchmarks/README.md).
"""

from __future__ import annotations

import dataclasses
import datetime
import os
import platform
import time
from importlib.metadata import PackageNotFoundError, version

import numpy as np
import scipy

from drake_consensus.build import build_diagram
from drake_consensus.layout import unpack_poses
from drake_consensus.simulation import make_simulator


def machine_info() -> str:
    """Date, nproc, CPU model, Python, numpy, scipy and Drake versions (one line each)."""
    model = "?"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        drake_version = version("drake")
    except PackageNotFoundError:  # pragma: no cover
        drake_version = "?"
    load = os.getloadavg()
    return "\n".join(
        [
            f"date: {datetime.datetime.now().isoformat(timespec='seconds')}",
            f"machine: nproc={os.cpu_count()}, CPU: {model}, load average "
            f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
            f"python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {scipy.__version__}, drake {drake_version}",
        ]
    )


def build(scenario):
    """``build.build_diagram(scenario)`` (both kinematic forms, validated first)."""
    return build_diagram(scenario)


def with_form(scenario, form: str):
    """A copy of ``scenario`` with ``form`` replaced."""
    return dataclasses.replace(scenario, form=form)


@dataclasses.dataclass
class Timing:
    build: float
    """Wall seconds to build the diagram."""
    simulate: float
    """Wall seconds of ``Simulator.Initialize`` + ``AdvanceTo(horizon)``."""
    steps: int
    derivative_evaluations: int
    final_poses: np.ndarray


def time_simulation(scenario, horizon: float | None = None) -> Timing:
    """Build the scenario's diagram, then simulate it to ``horizon``; wall times of each."""
    horizon = scenario.horizon if horizon is None else horizon
    start = time.perf_counter()
    built = build(scenario)
    built_time = time.perf_counter() - start
    simulator = make_simulator(built, scenario)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(horizon)
    simulate_time = time.perf_counter() - start
    integrator = simulator.get_integrator()
    context = simulator.get_context()
    bus = built.handles["pose_bus"].get_output_port(0)
    poses = unpack_poses(bus.Eval(bus.get_system().GetMyContextFromRoot(context)))
    return Timing(
        built_time,
        simulate_time,
        integrator.get_num_steps_taken(),
        integrator.get_num_derivative_evaluations(),
        poses,
    )


def table(headers, rows) -> str:
    """A GitHub-markdown table."""
    text = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[k]) for r in text) for k in range(len(headers))]
    lines = [
        "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |" for r in text
    ]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


# -- the plain numpy + scipy reference of the closed loop ---------------------------------


def rotations_of_quaternions(q):
    """``R(q / |q|)`` of quaternions ``q (n, 4)`` (wxyz) and ``|q|^2``."""
    norm2 = np.einsum("ij,ij->i", q, q)
    w, a, b, c = (q / np.sqrt(norm2)[:, None]).T
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (b * b + c * c)
    R[:, 0, 1] = 2 * (a * b - w * c)
    R[:, 0, 2] = 2 * (a * c + w * b)
    R[:, 1, 0] = 2 * (a * b + w * c)
    R[:, 1, 1] = 1 - 2 * (a * a + c * c)
    R[:, 1, 2] = 2 * (b * c - w * a)
    R[:, 2, 0] = 2 * (a * c - w * b)
    R[:, 2, 1] = 2 * (b * c + w * a)
    R[:, 2, 2] = 1 - 2 * (a * a + b * b)
    return R, norm2


def _vee_skew(M):
    """``(M - M^T)^vee`` of ``M (..., 3, 3)``."""
    return np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )


def plain_rhs(t, y, A, degrees, relative, edges, lam=1.0):
    """Law (9) or (10) in closed loop with the quaternion kinematics, numpy only.

    ``edges = (i, j, a)``: the receivers, senders and weights of ``A``'s off-diagonal entries
    (law (10) is summed over them; law (9) uses ``A`` and its row sums ``degrees``).
    """
    n = A.shape[0]
    x = y.reshape(n, 7)
    q, T = x[:, :4], x[:, 4:]
    R, norm2 = rotations_of_quaternions(q)
    if relative:  # (10): xi_i = sum_j a_ij (G_ij - G_ij^-1), G_ij = G_i^-1 G_j
        i, j, a = edges
        Rt = np.swapaxes(R, 1, 2)
        R_ij = Rt[i] @ R[j]
        dT = (T[j] - T[i])[:, :, None]
        per_edge = np.empty((i.size, 6))
        per_edge[:, :3] = _vee_skew(R_ij)
        per_edge[:, 3:] = (Rt[i] @ dT + Rt[j] @ dT)[:, :, 0]
        xi = np.zeros((n, 6))
        np.add.at(xi, i, a[:, None] * per_edge)
    else:  # (9): xi_i = sum_j a_ij (phi_j - phi_i), phi = [(R - R^T)^vee, T + R^T T]
        phi = np.empty((n, 6))
        phi[:, :3] = _vee_skew(R)
        phi[:, 3:] = T + np.einsum("nji,nj->ni", R, T)
        xi = A @ phi - degrees[:, None] * phi
    ox, oy, oz = xi[:, 0], xi[:, 1], xi[:, 2]
    w, a, b, c = q.T
    s = lam * (1.0 - norm2)
    dx = np.empty((n, 7))
    dx[:, 0] = 0.5 * (-a * ox - b * oy - c * oz) + s * w
    dx[:, 1] = 0.5 * (w * ox + b * oz - c * oy) + s * a
    dx[:, 2] = 0.5 * (w * oy - a * oz + c * ox) + s * b
    dx[:, 3] = 0.5 * (w * oz + a * oy - b * ox) + s * c
    dx[:, 4:] = (R @ xi[:, 3:, None])[:, :, 0]
    return dx.ravel()
