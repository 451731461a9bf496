"""Disagreement traces, the success criterion, the failure classifier and the run record."""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np

from .._checks import check_positive

FAILURE_CLASSES = (
    "stalled_antipodal",
    "stalled",
    "slow",
    "diverged",
    "timeout",
    "other",
    "error",
)
"""Where non-converging runs end up; see :func:`classify_run` (``"error"``: the run raised;
``"timeout"``: it exceeded its wall-clock or step budget, ``guards.RunBudgetExceeded``;
a run stopped by ``guards.NonFiniteError`` is ``"diverged"``)."""


@dataclasses.dataclass(frozen=True)
class DisagreementTrace:
    """Disagreement time series of one run; has the metric interface of ``SimulationResult``.

    Attributes:
        times: ``(m,)`` sample times in seconds, non-decreasing.
        rotation: ``(m,)`` max geodesic disagreement ``max_ij d(R~_i, R~_j)`` in radians.
        translation: ``(m,)`` translation disagreement in metres.
    """

    times: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self):
        times = np.asarray(self.times, dtype=float).reshape(-1)
        rotation = np.asarray(self.rotation, dtype=float).reshape(-1)
        translation = np.asarray(self.translation, dtype=float).reshape(-1)
        if times.size == 0:
            raise ValueError("a disagreement trace needs at least one sample, got times of size 0")
        if rotation.shape != times.shape or translation.shape != times.shape:
            raise ValueError(
                f"trace arrays must all have shape {times.shape} (one value per time), got "
                f"rotation {rotation.shape} and translation {translation.shape}"
            )
        if not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
            raise ValueError("trace times must be finite and non-decreasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "translation", translation)

    def max_geodesic_disagreement(self) -> np.ndarray:
        return self.rotation

    def translation_disagreement(self) -> np.ndarray:
        return self.translation


def trace_from_result(result) -> DisagreementTrace:
    """The :class:`DisagreementTrace` of a run function's result (a ``SimulationResult``)."""
    if isinstance(result, DisagreementTrace):
        return result
    missing = [
        name
        for name in ("times", "max_geodesic_disagreement", "translation_disagreement")
        if not hasattr(result, name)
    ]
    if missing:
        raise ValueError(
            f"a run function must return a result with .times, .max_geodesic_disagreement() and "
            f".translation_disagreement(); {type(result).__name__} lacks {missing}"
        )
    return DisagreementTrace(
        result.times, result.max_geodesic_disagreement(), result.translation_disagreement()
    )


def convergence_time(times, values, tolerance: float) -> float | None:
    """First time after which ``values`` stays below ``tolerance``; None if the last is not.

    The crossing between the last sample at or above the tolerance and the next one is
    interpolated linearly; ``times[0]`` if every sample is below.
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    above = ~(values < tolerance)  # NaN counts as above
    if above[-1]:
        return None
    if not above.any():
        return float(times[0])
    k = int(np.flatnonzero(above)[-1])
    if not np.isfinite(values[k]):
        return float(times[k + 1])
    fraction = (values[k] - tolerance) / (values[k] - values[k + 1])
    return float(times[k] + fraction * (times[k + 1] - times[k]))


@dataclasses.dataclass(frozen=True)
class SuccessCriterion:
    """When a run counts as consensus, and how failures are classified (:func:`classify_run`).

    A run succeeds if, at the horizon, the max geodesic disagreement of the rotations of the
    ``G~_i`` is below ``rotation_tolerance`` **and** the translation disagreement below
    ``translation_tolerance``. Its convergence time is the first time after which both stay
    below their tolerances (:func:`convergence_time`, the later of the two).

    Default tolerances 1e-3 rad and 1e-3 m: three orders of magnitude below the initial
    disagreement (O(1) rad and m for rotations in B_{pi/2} and translations in the unit cube)
    and far from every non-consensus equilibrium (O(1) rad apart), yet well above the error of
    the integrator (accuracy 1e-6), so the count does not hinge on the tolerance when the
    horizon is long enough for the exponential convergence. With **noisy** measurements the
    disagreement settles at a noise floor instead of zero: raise the tolerances above it. For
    the paper's noisy experiment (additive noise of magnitude 0.1, sampling and switching at
    10 Hz, 5 agents) we measured a floor of about 0.2 rad and 0.3 m, so e.g. 0.5 rad and 0.5 m.

    Attributes:
        rotation_tolerance: radians, > 0.
        translation_tolerance: metres, > 0.
        tail_fraction: the last part of the time span used to judge trends, in (0, 1].
        progress_ratio: in (0, 1). Over the tail, a disagreement that ends below
            ``progress_ratio`` times its value at the start of the tail is still decreasing;
            one that ends above that value divided by ``progress_ratio`` is growing.
        antipodal_margin: radians in (0, pi); a final max geodesic disagreement above
            ``pi - antipodal_margin`` means some pair of agents is nearly antipodal.
    """

    rotation_tolerance: float = 1e-3
    translation_tolerance: float = 1e-3
    tail_fraction: float = 0.2
    progress_ratio: float = 0.9
    antipodal_margin: float = 0.1

    def __post_init__(self):
        check_positive(self.rotation_tolerance, "rotation_tolerance")
        check_positive(self.translation_tolerance, "translation_tolerance")
        for name, low, high in (
            ("tail_fraction", 0.0, 1.0),
            ("progress_ratio", 0.0, 1.0 - 1e-12),
            ("antipodal_margin", 0.0, math.pi - 1e-12),
        ):
            value = check_positive(getattr(self, name), name)
            if not low < value <= high:
                raise ValueError(f"{name} must be in ({low:g}, {high:g}], got {value!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "rotation_tolerance", float(self.rotation_tolerance))
        object.__setattr__(self, "translation_tolerance", float(self.translation_tolerance))

    def to_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def _trend(times, values, tail_fraction, ratio) -> str:
    """``"decreasing"``, ``"growing"`` or ``"flat"`` over the tail window of the time span."""
    if len(values) < 2:
        return "flat"
    start_time = times[-1] - tail_fraction * (times[-1] - times[0])
    start = min(int(np.searchsorted(times, start_time, side="left")), len(times) - 2)
    first, last = values[start], values[-1]
    if first <= 0:
        return "flat" if last <= first else "growing"
    if last < ratio * first:
        return "decreasing"
    if last > first / ratio:
        return "growing"
    return "flat"


def classify_run(trace, criterion: SuccessCriterion | None = None) -> tuple[bool, str | None]:
    """``(success, failure_class)`` of one run from its disagreement trace.

    Rules, in order (``r``: max geodesic disagreement of the rotations, ``d``: translation
    disagreement, trends over the last ``tail_fraction`` of the time span, see
    :class:`SuccessCriterion`):

    1. a non-finite ``r`` or ``d`` anywhere: ``"diverged"``;
    2. ``r < rotation_tolerance`` and ``d < translation_tolerance`` at the end: success;
    3. rotations not at consensus (the root cause, translations follow them):
       ``r`` still decreasing: ``"slow"``; else ``r > pi - antipodal_margin``:
       ``"stalled_antipodal"`` (some pair nearly antipodal: the ``(R - R^T)^vee`` terms of laws
       (9)/(10) vanish there, so such configurations are equilibria); else ``r`` flat:
       ``"stalled"`` (another non-consensus equilibrium, e.g. of law (9) agents whose skew
       parts ``R_i - R_i^T`` agree, angles theta and pi - theta about one axis); else ``"other"``
       (growing or oscillating);
    4. rotations at consensus, translations not: ``d`` growing: ``"diverged"``; ``d``
       decreasing: ``"slow"``; else ``"other"``.
    """
    criterion = SuccessCriterion() if criterion is None else criterion
    trace = trace_from_result(trace)
    times, r, d = trace.times, trace.rotation, trace.translation
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(d))):
        return False, "diverged"
    rotation_done = r[-1] < criterion.rotation_tolerance
    translation_done = d[-1] < criterion.translation_tolerance
    if rotation_done and translation_done:
        return True, None
    fraction, ratio = criterion.tail_fraction, criterion.progress_ratio
    if not rotation_done:
        trend = _trend(times, r, fraction, ratio)
        if trend == "decreasing":
            return False, "slow"
        if r[-1] > math.pi - criterion.antipodal_margin:
            return False, "stalled_antipodal"
        return False, "stalled" if trend == "flat" else "other"
    trend = _trend(times, d, fraction, ratio)
    return False, {"growing": "diverged", "decreasing": "slow"}.get(trend, "other")


# --------------------------------------------------------------------------------------------
# Records


def _finite_or_none(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


MAX_RUN_WARNINGS = 5
"""At most this many distinct warning messages are kept per run, each cut to 300 characters."""


def run_warnings(caught) -> tuple[str, ...]:
    """The distinct ``UserWarning`` messages of a run (``warnings.catch_warnings(record=True)``).

    Warnings of other categories are not the run's: they are passed on (re-emitted) unchanged.
    """
    messages = []
    for caught_warning in caught:
        if not issubclass(caught_warning.category, UserWarning):
            warnings.warn_explicit(
                caught_warning.message,
                caught_warning.category,
                caught_warning.filename,
                caught_warning.lineno,
            )
            continue
        message = f"{caught_warning.category.__name__}: {caught_warning.message}"[:300]
        if message not in messages and len(messages) < MAX_RUN_WARNINGS:
            messages.append(message)
    return tuple(messages)


@dataclasses.dataclass(frozen=True)
class RunRecord:
    """The stored outcome of one run (one ``"run"`` line of the store).

    Disagreements in radians (rotation) and metres (translation), times in seconds; None where
    a value is not finite or does not exist (convergence time of a failed run). ``wall_time`` is
    the run's elapsed time in its worker (the only field that differs between replays).
    ``warnings`` holds the distinct ``UserWarning`` messages the run emitted (e.g. the
    scenario's warning that the initial rotations leave the region of the law's proposition),
    at most 5, each cut to 300 characters.
    """

    run_index: int
    seed: int
    success: bool
    failure_class: str | None
    convergence_time: float | None
    final_time: float | None
    initial_rotation_disagreement: float | None
    final_rotation_disagreement: float | None
    initial_translation_disagreement: float | None
    final_translation_disagreement: float | None
    wall_time: float
    error: str | None = None
    warnings: tuple[str, ...] = ()

    @classmethod
    def from_trace(cls, run_index, seed, trace, criterion, wall_time, warnings=()) -> RunRecord:
        """Judge ``trace`` with ``criterion`` and record the result."""
        success, failure_class = classify_run(trace, criterion)
        t_rot = convergence_time(trace.times, trace.rotation, criterion.rotation_tolerance)
        t_tra = convergence_time(trace.times, trace.translation, criterion.translation_tolerance)
        return cls(
            run_index=int(run_index),
            seed=int(seed),
            success=bool(success),
            failure_class=failure_class,
            convergence_time=max(t_rot, t_tra) if success else None,
            final_time=_finite_or_none(trace.times[-1]),
            initial_rotation_disagreement=_finite_or_none(trace.rotation[0]),
            final_rotation_disagreement=_finite_or_none(trace.rotation[-1]),
            initial_translation_disagreement=_finite_or_none(trace.translation[0]),
            final_translation_disagreement=_finite_or_none(trace.translation[-1]),
            wall_time=float(wall_time),
            warnings=tuple(warnings),
        )

    def to_json(self) -> dict[str, Any]:
        return {"type": "run", **dataclasses.asdict(self)}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunRecord:
        names = {field.name for field in dataclasses.fields(cls)}
        missing = names - set(data) - {"error", "warnings"}
        if missing:
            raise ValueError(f"run record lacks the fields {sorted(missing)}: {data!r}")
        values = {name: data.get(name) for name in names}
        values["warnings"] = tuple(data.get("warnings") or ())
        return cls(**values)
