"""Input validation shared by the maths core and the leaf systems.

Every check raises ``ValueError`` with a message that names the argument, what was received
and what was expected (see docs/conventions.md, "Errors").
"""

from __future__ import annotations

import numpy as np

ROTATION_TOLERANCE = 1e-6
"""Largest accepted ``max |R^T R - I|`` entry for a matrix to count as a rotation."""


def as_float_array(value, name: str) -> np.ndarray:
    """``value`` as a float64 array; raises if it is not numeric or not finite."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a numeric array, got {value!r}") from error
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise ValueError(
            f"{name} must be finite, but entry {tuple(int(k) for k in bad)} is "
            f"{array[tuple(bad)]!r}"
        )
    return array


def check_trailing_shape(array: np.ndarray, shape: tuple[int, ...], name: str) -> None:
    """Raise unless ``array.shape`` ends with ``shape``."""
    if array.ndim < len(shape) or array.shape[array.ndim - len(shape) :] != shape:
        expected = "(..., " + ", ".join(str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {expected}, got shape {array.shape}")


def check_shape(array: np.ndarray, shape: tuple[int, ...], name: str) -> None:
    """Raise unless ``array.shape == shape``."""
    if array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got shape {array.shape}")


def check_rotations(value, name: str = "R", tolerance: float = ROTATION_TOLERANCE) -> np.ndarray:
    """Validate a batch of rotation matrices ``(..., 3, 3)`` and return it as float64.

    Rejects NaN/inf, wrong shapes, non-orthogonal matrices and reflections (det = -1).
    """
    R = as_float_array(value, name)
    check_trailing_shape(R, (3, 3), name)
    Rt_R = np.swapaxes(R, -1, -2) @ R
    error = np.abs(Rt_R - np.eye(3)).max(axis=(-1, -2)) if R.size else np.zeros(R.shape[:-2])
    if np.any(error > tolerance):
        index = np.unravel_index(int(np.argmax(error)), error.shape) if error.ndim else ()
        raise ValueError(
            f"{name}{list(index) if index else ''} is not a rotation matrix: "
            f"max |R^T R - I| = {float(np.max(error)):.3g} > {tolerance:g}"
        )
    det = np.linalg.det(R) if R.size else np.ones(R.shape[:-2])
    if np.any(det < 0):
        index = np.unravel_index(int(np.argmin(det)), det.shape) if det.ndim else ()
        raise ValueError(
            f"{name}{list(index) if index else ''} is a reflection (det = {float(np.min(det)):.3g}),"
            " expected a rotation with det = +1"
        )
    return R


def check_poses(value, name: str = "G", tolerance: float = ROTATION_TOLERANCE) -> np.ndarray:
    """Validate a batch of homogeneous transforms ``(..., 4, 4)`` in SE(3)."""
    G = as_float_array(value, name)
    check_trailing_shape(G, (4, 4), name)
    bottom = G[..., 3, :]
    if np.any(np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])) > tolerance):
        raise ValueError(
            f"{name} must have bottom row [0, 0, 0, 1] (an element of SE(3)), got "
            f"{bottom.reshape(-1, 4)[np.argmax(np.abs(bottom - [0, 0, 0, 1]).reshape(-1, 4).max(1))]}"
        )
    check_rotations(G[..., :3, :3], f"rotation block of {name}", tolerance)
    return G


def check_agents(array: np.ndarray, num_agents: int, name: str) -> None:
    """Raise unless the leading (agent) axis has length ``num_agents``."""
    if array.ndim == 0 or array.shape[0] != num_agents:
        raise ValueError(
            f"{name} must have one entry per agent on its leading axis ({num_agents} agents), "
            f"got shape {array.shape}"
        )


def check_positive(value, name: str) -> float:
    """A finite, strictly positive float."""
    try:
        x = float(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a positive number, got {value!r}") from error
    if not np.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return x


def check_nonnegative(value, name: str) -> float:
    """A finite float >= 0."""
    try:
        x = float(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a non-negative number, got {value!r}") from error
    if not np.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be a finite non-negative number, got {value!r}")
    return x


def check_choice(value, choices, name: str) -> str:
    """``value`` if it is one of ``choices``, else a ValueError listing them."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {sorted(choices)}, got {value!r}")
    return value
