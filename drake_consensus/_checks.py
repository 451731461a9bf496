"""Input validation shared by the maths core and the leaf systems.

Every check raises ``ValueError`` with a message that names the argument, what was received
and what was expected (see docs/conventions.md, "Errors").
"""

from __future__ import annotations

import operator

import numpy as np

ROTATION_TOLERANCE = 1e-6
"""Largest accepted ``max |R^T R - I|`` entry for a matrix to count as a rotation."""


def as_float_array(value, name: str) -> np.ndarray:
    """``value`` as a float64 array; raises if it is not numeric or not finite."""
    if value is None:
        raise ValueError(f"{name} must be a numeric array, got None")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a numeric array, got {value!r}") from error
    finite = np.isfinite(array)
    if not finite.all():
        if array.ndim == 0:
            raise ValueError(f"{name} must be finite, got {float(array)!r}")
        bad = tuple(int(k) for k in np.argwhere(~finite)[0])
        raise ValueError(f"{name} must be finite, but entry {bad} is {float(array[bad])!r}")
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
    error, det = _orthogonality_error_and_det(R)
    if np.any(error > tolerance):
        raise ValueError(
            f"{name}{_index_text(np.argmax(error), error.shape)} is not a rotation matrix: "
            f"max |R^T R - I| = {float(np.max(error)):.3g} > {tolerance:g}"
        )
    if np.any(det < 0):
        raise ValueError(
            f"{name}{_index_text(np.argmin(det), det.shape)} is a reflection "
            f"(det = {float(np.min(det)):.3g}), expected a rotation with det = +1"
        )
    return R


def _index_text(flat_index, shape) -> str:
    """``"[i, j]"`` for the batch index of a flat position (``""`` for a single matrix)."""
    if not shape:
        return ""
    return str([int(k) for k in np.unravel_index(int(flat_index), shape)])


_BATCHED_MATMUL_LIMIT = 64
"""Below this many matrices numpy's batched matmul/det are fastest, above it elementwise sums."""


def _orthogonality_error_and_det(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max |R^T R - I|`` and ``det R`` of each matrix of ``R (..., 3, 3)``."""
    batch = R.shape[:-2]
    count = R.size // 9
    if count == 0:
        return np.zeros(batch), np.ones(batch)
    if count <= _BATCHED_MATMUL_LIMIT:
        error = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
        return error, np.linalg.det(R)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R.reshape(-1, 9).T
    gram = np.stack(
        [
            r00 * r00 + r10 * r10 + r20 * r20 - 1.0,
            r01 * r01 + r11 * r11 + r21 * r21 - 1.0,
            r02 * r02 + r12 * r12 + r22 * r22 - 1.0,
            r00 * r01 + r10 * r11 + r20 * r21,
            r00 * r02 + r10 * r12 + r20 * r22,
            r01 * r02 + r11 * r12 + r21 * r22,
        ]
    )
    error = np.abs(gram).max(axis=0)
    det = (
        r00 * (r11 * r22 - r12 * r21)
        - r01 * (r10 * r22 - r12 * r20)
        + r02 * (r10 * r21 - r11 * r20)
    )
    return error.reshape(batch), det.reshape(batch)


def check_poses(value, name: str = "G", tolerance: float = ROTATION_TOLERANCE) -> np.ndarray:
    """Validate a batch of homogeneous transforms ``(..., 4, 4)`` in SE(3)."""
    G = as_float_array(value, name)
    check_trailing_shape(G, (4, 4), name)
    deviation = np.abs(G[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
    if np.any(deviation > tolerance):
        flat = int(np.argmax(deviation))
        row = G.reshape(-1, 4, 4)[flat, 3]
        raise ValueError(
            f"{name}{_index_text(flat, deviation.shape)} must have bottom row [0, 0, 0, 1] "
            f"(an element of SE(3)), got {row.tolist()}"
        )
    check_rotations(G[..., :3, :3], f"rotation block of {name}", tolerance)
    return G


def check_pose_stack(value, name: str = "G") -> np.ndarray:
    """A stack of agents' poses ``(n, 4, 4)`` in SE(3), as float64."""
    G = check_poses(value, name)
    if G.ndim != 3:
        raise ValueError(f"{name} must be a stack of poses of shape (n, 4, 4), got {G.shape}")
    return G


def check_rotation_stack(value, name: str = "R") -> np.ndarray:
    """A stack of agents' rotations ``(n, 3, 3)``, as float64."""
    R = check_rotations(value, name)
    if R.ndim != 3:
        raise ValueError(f"{name} must be a stack of rotations of shape (n, 3, 3), got {R.shape}")
    return R


def check_agents(array: np.ndarray, num_agents: int, name: str) -> None:
    """Raise unless the leading (agent) axis has length ``num_agents``."""
    if array.ndim == 0 or array.shape[0] != num_agents:
        raise ValueError(
            f"{name} must have one entry per agent on its leading axis ({num_agents} agents), "
            f"got shape {array.shape}"
        )


def check_count(value, name: str, *, minimum: int = 1, upper: int | None = None) -> int:
    """An integer count (Python or numpy integer, not a bool) with ``minimum <= value``
    (and ``value < upper`` when given), returned as a Python ``int``."""
    bound = f">= {minimum}" if upper is None else f"in [{minimum}, {upper})"
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    try:
        k = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}") from None
    if k < minimum or (upper is not None and k >= upper):
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")
    return int(k)


def check_instance(value, cls: type, name: str):
    """``value`` if it is an instance of ``cls``, else a ValueError naming the type expected.

    The type is named as ``module.Class`` with the last part of its module
    (``laws.LawSpec``), as users import it.
    """
    if not isinstance(value, cls):
        expected = f"{cls.__module__.rpartition('.')[2]}.{cls.__qualname__}"
        raise ValueError(f"{name} must be a {expected}, got {type(value).__name__}: {value!r}")
    return value


def check_positive(value, name: str) -> float:
    """A finite, strictly positive float."""
    return _check_number(value, name, "positive")


def check_nonnegative(value, name: str) -> float:
    """A finite float >= 0."""
    return _check_number(value, name, "non-negative")


def _check_number(value, name: str, sign: str) -> float:
    """``value`` as a finite float that is ``"positive"`` (> 0) or ``"non-negative"`` (>= 0)."""
    try:
        x = float(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a {sign} number, got {value!r}") from error
    if not np.isfinite(x) or x < 0 or (x == 0 and sign == "positive"):
        raise ValueError(f"{name} must be a finite {sign} number, got {value!r}")
    return x


def check_choice(value, choices, name: str) -> str:
    """``value`` if it is one of ``choices``, else a ValueError listing them."""
    try:
        valid = value in choices
    except TypeError:  # unhashable value and a set/dict of choices
        valid = False
    if not valid:
        raise ValueError(f"{name} must be one of {sorted(choices)}, got {value!r}")
    return value


def check_weights(A: np.ndarray, name: str) -> np.ndarray:
    """Raise unless every entry of ``A`` is finite and ``>= 0`` (one pass on the fast path).

    For adjacency matrices arriving on an input port during a simulation.
    """
    if not ((A >= 0.0) & (A < np.inf)).all():  # NaN fails both comparisons
        A = as_float_array(A, name)  # raises for a non-finite entry
        index = tuple(int(k) for k in np.argwhere(A < 0)[0])
        raise ValueError(
            f"{name} must have non-negative weights a_ij >= 0, but {name}{list(index)} = "
            f"{float(A[index])!r}"
        )
    return A
