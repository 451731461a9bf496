"""Instants: which nominal time a floating-point event time stands for (numpy only).

Drake computes the times of a periodic event as ``offset + k * period`` in floating point
(``LeafSystem`` periodic events), so nominally equal instants of different blocks come out a
few ulps apart, in either order: ``3 * 0.1 = 0.30000000000000004`` while ``0.3``,
``2 * 0.15`` and ``0.1 + 2 * 0.1`` are ``0.29999999999999998`` or ``0.30000000000000004``.
This module is the project's one notion of "the same instant" (docs/conventions.md,
"Simultaneous events"):

- two times are **the same instant** when they differ by at most
  ``INSTANT_TOLERANCE * max(|t|, |t'|)`` (relative; rounding is ~1e-16 relative);
- :func:`instant_index` is the index ``k`` of the instant ``offset + k period`` in force at
  ``t`` (right-continuous, up to that tolerance); :func:`switch_index` is the number of
  switching times at or before ``t`` (the graph index of a right-continuous switching signal);
- blocks that **hold** a value from an instant on (the switching graph, a measurement sample)
  update it at the instant's **opening** (:func:`opening_time`, :func:`opening_period`), a
  time ``OPENING_LEAD`` (relative) before it: strictly before every floating-point
  representation of the instant, so every block that reads at the instant, whatever Drake's
  rounding of its own event time, sees the new value.
"""

from __future__ import annotations

import math

import numpy as np

from ._checks import as_float_array, check_nonnegative, check_positive

__all__ = [
    "INSTANT_TOLERANCE",
    "OPENING_LEAD",
    "instant_index",
    "instant_time",
    "opening_period",
    "opening_time",
    "same_instant",
    "switch_index",
]

INSTANT_TOLERANCE = 1e-9
"""Relative tolerance of "the same instant": ``|t - t'| <= INSTANT_TOLERANCE max(|t|, |t'|)``."""

OPENING_LEAD = 1e-12
"""Relative lead of an instant's opening: holders update at ``t (1 - OPENING_LEAD)``.

Far above the rounding of ``offset + k period`` (a few 1e-16, relative) and far below
:data:`INSTANT_TOLERANCE`, so the opening is recognised as the instant itself."""


def _check_time(t, name: str) -> float:
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"{name} must be a finite time [s], got {t!r}")
    return t


def same_instant(t, u) -> bool:
    """True when the times ``t`` and ``u`` [s] are the same instant (relative tolerance)."""
    t, u = _check_time(t, "t"), _check_time(u, "u")
    return abs(t - u) <= INSTANT_TOLERANCE * max(abs(t), abs(u))


def instant_time(k, period: float, offset: float = 0.0):
    """The time ``offset + k period`` [s] of instant ``k`` (Drake's formula, float or array)."""
    if np.ndim(k) == 0:
        return offset + int(k) * period
    return offset + np.asarray(k, dtype=float) * period


def instant_index(t, period: float, offset: float = 0.0):
    """The index ``k`` of the instant ``offset + k period`` in force at time ``t`` [s].

    The largest integer ``k`` with ``offset + k period <= t``, where a time within
    :data:`INSTANT_TOLERANCE` (relative) of an instant counts as that instant: both
    ``0.30000000000000004`` and ``0.29999999999999998`` are instant 3 of period 0.1 and
    instant 2 of period 0.15. Negative before ``offset`` (-1 on ``[offset - period, offset)``).
    ``t`` may be an array (then an int array of its shape).

    Args:
        t: time(s) [s].
        period: the spacing ``> 0`` [s] of the instants.
        offset: the time of instant 0 [s], ``>= 0``.
    """
    period = check_positive(period, "period")
    offset = check_nonnegative(offset, "offset")
    if np.ndim(t) == 0:
        t = _check_time(t, "t")
        k = math.floor((t - offset) / period)
        following = offset + (k + 1) * period
        if abs(following - t) <= INSTANT_TOLERANCE * max(abs(t), abs(following)):
            k += 1
        return k
    t = as_float_array(t, "t")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"t must hold finite times [s], got {t!r}")
    k = np.floor((t - offset) / period)
    following = offset + (k + 1) * period
    k = k + (np.abs(following - t) <= INSTANT_TOLERANCE * np.maximum(np.abs(t), np.abs(following)))
    return k.astype(int)


def switch_index(switching_times, t):
    """The number of ``switching_times`` at or before ``t`` [s], up to the instant tolerance.

    The index of the graph in force at ``t`` of a right-continuous switching signal (0: the
    initial graph, ``k + 1``: the graph from ``switching_times[k]`` on), with a switching
    time within :data:`INSTANT_TOLERANCE` of ``t`` counted as reached. ``switching_times``
    must be sorted. Int for a scalar ``t``, int array for an array.
    """
    times = np.asarray(switching_times, dtype=float)
    if np.ndim(t) == 0:
        t = _check_time(t, "t")
        return int(np.searchsorted(times, t + INSTANT_TOLERANCE * abs(t), side="right"))
    t = as_float_array(t, "t")
    return np.searchsorted(times, t + INSTANT_TOLERANCE * np.abs(t), side="right").astype(int)


def opening_time(t: float) -> float:
    """The opening ``t (1 - OPENING_LEAD)`` [s] of the instant ``t``: before all its roundings."""
    t = _check_time(t, "t")
    return t - OPENING_LEAD * abs(t)


def opening_period(period: float, offset: float = 0.0) -> tuple[float, float]:
    """``(period', offset')`` of a Drake periodic event that fires at the openings of the
    instants ``offset + k period``: ``offset' + k period' = (offset + k period)(1 - OPENING_LEAD)``
    up to rounding, for every k (the lead is relative, so it holds at every time scale)."""
    period = check_positive(period, "period")
    offset = check_nonnegative(offset, "offset")
    return period * (1.0 - OPENING_LEAD), offset * (1.0 - OPENING_LEAD)
