"""Bounded work and finite states: the work budget of a scenario and the guard of every run.

Two rules make every accepted input finish, fail clearly or be refused:

- **Work budget** (:func:`check_work`, called by the scenario's validation): before anything is
  built, the work a scenario asks for is counted from its keys, and a count beyond the budget
  is a ``ValueError`` naming the key, the count and how to raise the budget. Counts over the
  horizon ``T`` [s]: ``log_points = T / log_period`` (per logged signal), ``samples =
  T / measurement.sampling_period``, ``switches = T / graph.switching_period`` (periodic
  switching), ``graphs`` to draw before the run (``switching_random``: one per switch),
  ``events`` (their sum: every one stops the integrator) and ``steps``, the integrator steps
  the integrator settings imply at least: ``T / h`` with ``h = max_step`` for fixed steps (and
  ``runge_kutta2``, which has no error control) and ``h = min(max_step, accuracy^(1/p))`` with
  the scheme's order ``p`` for error-controlled ones (a lower bound for dynamics of unit rate;
  faster dynamics take smaller steps).
- **Run guard** (:class:`RunGuard`, installed by ``simulation.simulate`` and the Monte Carlo
  ensemble through ``Simulator.set_monitor``): a run that exceeds its wall-clock budget
  (``wall_time`` [s]) or its step budget (``run_steps`` simulator steps) ends with
  :class:`RunBudgetExceeded`; a run whose state becomes non-finite ends at the first such step
  with :class:`NonFiniteError` naming the time, the block and the agent. The monitor returns
  ``EventStatus.ReachedTermination`` (never ``Failed``, which pydrake cannot recover from) and
  the error is raised after ``AdvanceTo`` returns. Campaigns store such runs with the classes
  ``timeout`` and ``diverged`` and go on.

The budget (:data:`DEFAULT_BUDGET`) is raised with the environment variable
``DRAKE_CONSENSUS_BUDGET``, a comma-separated list of ``key=value`` (e.g.
``DRAKE_CONSENSUS_BUDGET="steps=1e9,wall_time=7200"``), read when a check runs, or with the
``budget=`` argument of :func:`check_work` and :class:`RunGuard`.
"""

from __future__ import annotations

import math
import os
import re
import time

import numpy as np
from pydrake.systems.analysis import SimulatorStatus
from pydrake.systems.framework import EventStatus

__all__ = [
    "BUDGET_ENV_VAR",
    "DEFAULT_BUDGET",
    "INTEGRATOR_ORDERS",
    "NonFiniteError",
    "RunBudgetExceeded",
    "RunGuard",
    "check_finite_output",
    "check_work",
    "resolve_budget",
    "system_label",
    "work_estimate",
]

BUDGET_ENV_VAR = "DRAKE_CONSENSUS_BUDGET"
"""Environment variable raising (or lowering) entries of :data:`DEFAULT_BUDGET`."""

DEFAULT_BUDGET = {
    "log_points": 2_000_000,
    "samples": 2_000_000,
    "switches": 2_000_000,
    "graphs": 200_000,
    "events": 5_000_000,
    "steps": 20_000_000,
    "run_steps": 50_000_000,
    "wall_time": 3600.0,
}
"""Budget per run. Counts (dimensionless) for the work estimate; ``run_steps`` simulator steps
and ``wall_time`` seconds per run (an ensemble of R runs gets R times the wall time)."""

INTEGRATOR_ORDERS = {
    "bogacki_shampine3": 3,
    "cenic": 1,
    "explicit_euler": 1,
    "implicit_euler": 1,
    "radau1": 1,
    "radau3": 3,
    "runge_kutta2": 2,
    "runge_kutta3": 3,
    "runge_kutta5": 5,
    "semi_explicit_euler": 1,
    "velocity_implicit_euler": 1,
}
"""Order of each of Drake's integration schemes (for the step estimate of :func:`work_estimate`)."""

_FIXED_STEP_SCHEMES = ("runge_kutta2",)
"""Schemes without error estimation: Drake integrates them with steps of ``max_step``."""

_WHAT = {
    "log_points": "log points (horizon / log_period)",
    "samples": "measurement samples (horizon / measurement.sampling_period)",
    "switches": "graph switches (horizon / graph.switching_period)",
    "graphs": "graphs to draw before the run (horizon / graph.switching_period)",
    "events": "discrete events (log points + samples + switches)",
    "steps": "integrator steps (horizon / step, the step from integrator.max_step and "
    "integrator.accuracy)",
}

_KEYS = {
    "log_points": "log_period",
    "samples": "measurement.sampling_period",
    "switches": "graph.switching_period",
    "graphs": "graph.switching_period",
    "events": "horizon",
    "steps": "integrator.max_step / integrator.accuracy",
}


class RunBudgetExceeded(RuntimeError):
    """A run exceeded its wall-clock or step budget (campaign class ``timeout``)."""


class NonFiniteError(RuntimeError):
    """A state, input or output became non-finite (campaign class ``diverged``)."""


def resolve_budget(budget: dict | None = None) -> dict:
    """:data:`DEFAULT_BUDGET`, updated by ``DRAKE_CONSENSUS_BUDGET`` and then by ``budget``."""
    resolved = dict(DEFAULT_BUDGET)
    text = os.environ.get(BUDGET_ENV_VAR, "").strip()
    if text:
        for item in text.split(","):
            key, sep, value = item.partition("=")
            key = key.strip()
            resolved[_budget_key(key, BUDGET_ENV_VAR)] = _budget_value(
                value if sep else "", f"{BUDGET_ENV_VAR} entry {item.strip()!r}"
            )
    for key, value in (budget or {}).items():
        resolved[_budget_key(key, "budget")] = _budget_value(value, f"budget[{key!r}]")
    return resolved


def _budget_key(key: str, source: str) -> str:
    if key not in DEFAULT_BUDGET:
        raise ValueError(
            f"{source}: unknown budget key {key!r}; expected one of {sorted(DEFAULT_BUDGET)}"
        )
    return key


def _budget_value(value, source: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (number > 0):
        raise ValueError(f"{source}: expected a positive number, got {value!r}")
    return number


def _count(horizon: float, period: float) -> float:
    """Number of periods in the horizon (inf for a period that underflows)."""
    with np.errstate(over="ignore", divide="ignore"):
        return float(np.float64(horizon) / np.float64(period)) + 1.0


def work_estimate(scenario, *, horizon: float | None = None) -> dict[str, float]:
    """The work counts of a scenario (keys of :data:`DEFAULT_BUDGET` but the per-run ones).

    Reads the scenario's fields only (``horizon``, ``log_period``, ``measurement``, ``graph``,
    ``integrator``); they must be valid numbers (the validation checks them first).
    """
    T = float(scenario.horizon if horizon is None else horizon)
    counts = {"log_points": _count(T, scenario.log_period), "samples": 0.0, "switches": 0.0}
    counts["graphs"] = 1.0
    h = float(scenario.measurement.sampling_period)
    if h > 0:
        counts["samples"] = _count(T, h)
    graph = scenario.graph
    if graph.kind == "switching_random" or (graph.kind == "schedule" and graph.adjacencies):
        counts["switches"] = _count(T, graph.switching_period)
        if graph.kind == "switching_random":
            counts["graphs"] = counts["switches"]
    elif graph.kind == "schedule":
        counts["switches"] = float(sum(np.size(s.times) for s in graph.signals))
    counts["events"] = counts["log_points"] + counts["samples"] + counts["switches"]
    integrator = scenario.integrator
    step = float(integrator.max_step)
    if not integrator.fixed_step and integrator.scheme not in _FIXED_STEP_SCHEMES:
        order = INTEGRATOR_ORDERS.get(integrator.scheme, 1)
        step = min(step, float(integrator.accuracy) ** (1.0 / order))
    counts["steps"] = max(_count(T, step), counts["events"])
    return counts


def check_work(scenario, *, horizon: float | None = None, budget: dict | None = None) -> dict:
    """Refuse a scenario whose :func:`work_estimate` exceeds the budget; return the counts.

    Raises:
        ValueError: naming the count, the key that sets it and how to raise the budget.
    """
    limits = resolve_budget(budget)
    counts = work_estimate(scenario, horizon=horizon)
    T = float(scenario.horizon if horizon is None else horizon)
    for name, count in counts.items():
        if count > limits[name]:
            key = _KEYS[name]
            if name == "steps":
                fixed = scenario.integrator.fixed_step or scenario.integrator.scheme in (
                    _FIXED_STEP_SCHEMES
                )
                by_step = fixed or float(scenario.integrator.max_step) <= float(
                    scenario.integrator.accuracy
                ) ** (1.0 / INTEGRATOR_ORDERS.get(scenario.integrator.scheme, 1))
                key = "integrator.max_step" if by_step else "integrator.accuracy"
            if math.isfinite(count):
                how = f", or raise the budget with {BUDGET_ENV_VAR}='{name}={_suggest(count)}'"
            else:
                how = " (the count is infinite: no budget covers it)"
            raise ValueError(
                f"{key}: the scenario asks for {count:.3g} {_WHAT[name]} over the "
                f"horizon {T:g} s, beyond the budget of {limits[name]:.3g}; change {key}{how}"
            )
    return counts


def _suggest(count: float) -> str:
    return f"{10 ** math.ceil(math.log10(count)):.0e}".replace("+0", "").replace("+", "")


def check_finite_output(values, *, block: str, time_s: float, inputs=None, agents=None):
    """Raise :class:`NonFiniteError` if the float array ``values`` has a non-finite entry.

    For the controllers' outputs: ``block`` names the system (:func:`system_label`), ``time_s``
    is the context's time [s] (a float or an AutoDiffXd, read on failure only),
    ``agents`` maps entry rows to agent indices (``values`` is ``(rows, k)``), ``inputs`` is
    ``(n, m)`` per-agent input rows (or a function returning them, called on failure only)
    searched for the non-finite input that caused it. Object (AutoDiffXd) arrays pass.
    """
    values = np.asarray(values)
    if values.dtype == object or np.isfinite(values).all():
        return
    time_s = getattr(time_s, "value", lambda: time_s)()  # an AutoDiffXd time: its value
    rows = np.atleast_2d(values)
    row = int(np.flatnonzero(~np.isfinite(rows).all(axis=1))[0])
    agent = row if agents is None else int(np.asarray(agents).reshape(-1)[row])
    cause = ""
    if inputs is not None:
        inputs = inputs() if callable(inputs) else inputs
        bad = np.flatnonzero(~np.isfinite(np.atleast_2d(inputs)).all(axis=1))
        if bad.size:
            cause = f" (the input pose of agent {int(bad[0])} is not finite)"
    raise NonFiniteError(
        f"non-finite output of block {block} for agent {agent} at t = {time_s:.6g} s{cause}"
    )


_AGENT_SUFFIX = re.compile(r"(\d+)$")


class RunGuard:
    """A ``Simulator`` monitor: the wall-clock and step budget and the finite-state check.

    Args:
        system: the simulated ``Diagram`` (or leaf system).
        num_agents: agents in the state (an ensemble: all runs' agents), to name the agent.
        budget: entries overriding :func:`resolve_budget` (``wall_time``, ``run_steps``).
        runs: runs integrated together (multiplies the wall-time budget).
        check_finite: stop at the first non-finite state.
        inner: an extra monitor ``f(root_context) -> EventStatus`` called after the checks.
    """

    def __init__(
        self, system, *, num_agents: int, budget=None, runs=1, check_finite=True, inner=None
    ):
        limits = resolve_budget(budget)
        self.system = system
        self.num_agents = int(num_agents)
        self.wall_time = limits["wall_time"] * max(int(runs), 1)
        self.max_steps = limits["run_steps"]
        self.check_finite = check_finite
        self.inner = inner
        self.steps = 0
        self.reason: str | None = None
        self.error_type: type | None = None
        self._deadline = math.inf

    def install(self, simulator) -> RunGuard:
        """Set :meth:`monitor` as the simulator's monitor; return self."""
        simulator.set_monitor(self.monitor)
        return self

    def monitor(self, root_context):
        """The monitor: terminates (never fails) when a budget is spent or a state non-finite."""
        self.steps += 1
        if self.steps == 1:
            self._deadline = time.perf_counter() + self.wall_time
        t = root_context.get_time()
        if self.check_finite:
            message = self._non_finite(root_context)
            if message is not None:
                return self._stop(NonFiniteError, message)
        if self.steps > self.max_steps:
            return self._stop(
                RunBudgetExceeded,
                f"the run took more than {self.max_steps:.3g} simulator steps (reached t = "
                f"{t:.6g} s); raise the budget with {BUDGET_ENV_VAR}='run_steps=...' or relax "
                "the integrator settings, gains or noise",
            )
        if time.perf_counter() > self._deadline:
            return self._stop(
                RunBudgetExceeded,
                f"the run exceeded its wall-clock budget of {self.wall_time:g} s at t = {t:.6g} "
                f"s ({self.steps} steps); raise it with {BUDGET_ENV_VAR}='wall_time=...' or "
                "relax the integrator settings, gains or noise",
            )
        if self.inner is not None:
            return self.inner(root_context)
        return EventStatus.Succeeded()

    def _stop(self, error_type, message):
        self.reason, self.error_type = message, error_type
        return EventStatus.ReachedTermination(self.system, message)

    def _non_finite(self, root_context) -> str | None:
        if _all_finite(root_context):
            return None
        t = root_context.get_time()
        systems = self.system.GetSystems() if hasattr(self.system, "GetSystems") else []
        for sub in systems or [self.system]:
            context = sub.GetMyContextFromRoot(root_context) if systems else root_context
            entry = _first_non_finite(context)
            if entry is None:
                continue
            kind, index, size = entry
            match = _AGENT_SUFFIX.search(sub.get_name())
            if match and size < 2 * 13:
                agent = int(match.group(1))
            elif self.num_agents and size % self.num_agents == 0:
                agent = index // (size // self.num_agents)
            else:
                agent = None
            who = f"agent {agent}" if agent is not None else "an unknown agent"
            return (
                f"non-finite {kind} state at t = {t:.6g} s in block {system_label(sub)}, "
                f"{who} (state entry {index} of {size})"
            )
        return f"non-finite state at t = {t:.6g} s"

    def advance(self, simulator, end_time: float):
        """``simulator.AdvanceTo(end_time)``; raise the guard's error if it stopped the run.

        A Drake error raised while the state is non-finite (an integrator that cannot meet
        its accuracy on NaNs) becomes a :class:`NonFiniteError` too.
        """
        try:
            status = simulator.AdvanceTo(end_time)
        except (RuntimeError, ValueError) as error:
            if isinstance(error, NonFiniteError | RunBudgetExceeded):
                raise
            context = simulator.get_context()
            if self.check_finite and not _all_finite(context):
                message = self._non_finite(context)
                raise NonFiniteError(f"{message}; Drake: {error}") from error
            raise
        if (
            self.error_type is not None
            and status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
        ):
            raise self.error_type(self.reason)
        return status


def _class_name(system) -> str:
    """The class name without the template suffix (``KinematicAgent_[float]``: KinematicAgent)."""
    return type(system).__name__.split("_\U0001d4e3")[0]


def system_label(system) -> str:
    """``'name' (Class)`` of a Drake system, for messages (the template suffix dropped)."""
    return f"{system.get_name()!r} ({_class_name(system)})"


def _groups(context):
    if context.num_continuous_states():
        yield "continuous", context.get_continuous_state_vector().CopyToVector()
    if context.num_discrete_state_groups():
        discrete = context.get_discrete_state()
        for k in range(discrete.num_groups()):
            yield "discrete", discrete.get_vector(k).CopyToVector()


def _all_finite(context) -> bool:
    return all(np.isfinite(x).all() for _, x in _groups(context))


def _first_non_finite(context):
    for kind, x in _groups(context):
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            return kind, int(bad[0]), int(x.size)
    return None
