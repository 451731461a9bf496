"""Scalar types of the maths core: float64 arrays, or object arrays of Drake's AutoDiffXd.

The maths core (:mod:`~drake_consensus.lie`, :mod:`~drake_consensus.laws`,
:mod:`~drake_consensus.representations`, :mod:`~drake_consensus.dynamic_laws`, ...) runs on
float64 arrays. Its *unchecked* fast paths (the ones the leaf systems call) also accept numpy
object arrays whose entries are ``pydrake.autodiffutils.AutoDiffXd`` scalars, so that the leaf
systems convert to AutoDiffXd (``pydrake.systems.scalar_conversion.TemplateSystem``) and
Drake's ``Linearize`` differentiates the very functions the float simulation integrates.

The helpers here keep the float path exactly as it was: for a float input each returns what
``np.asarray(x, dtype=float)`` / ``np.empty(shape)`` returned before (same dtype, same values,
bit for bit), and they only branch on the dtype. Object entries are duck-typed (anything with
``.value()`` is an AutoDiffXd); numpy only, no Drake import.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "OBJECT_DTYPE",
    "as_scalar_array",
    "empty_like_scalars",
    "is_object_array",
    "solve3",
    "value_array",
    "vector_norm",
    "where_elementwise",
    "zeros_like_scalars",
]

_OBJECT = np.dtype(object)
_FLOAT = np.dtype(float)
OBJECT_DTYPE = _OBJECT
"""``np.dtype(object)``: hot paths allocate with ``dtype=object if a.dtype is OBJECT_DTYPE else
float`` inline (a function call would cost more than the allocation)."""
# Builtin dtypes are singletons, so ``dtype is _OBJECT`` is the fast, exact test (these helpers
# sit on the hot path of every law evaluation: a few tens of nanoseconds each).


def is_object_array(x) -> bool:
    """Whether ``x`` is a numpy array of Python objects (AutoDiffXd entries)."""
    return isinstance(x, np.ndarray) and x.dtype is _OBJECT


def as_scalar_array(x) -> np.ndarray:
    """``x`` as a float64 array, or ``x`` itself if it is an object (AutoDiffXd) array.

    For anything else this is exactly ``np.asarray(x, dtype=float)`` (which returns a float64
    ndarray itself unchanged).
    """
    if type(x) is np.ndarray:
        dtype = x.dtype
        if dtype is _FLOAT or dtype is _OBJECT:
            return x
    elif is_object_array(x):
        return x
    return np.asarray(x, dtype=float)


def empty_like_scalars(shape, *arrays) -> np.ndarray:
    """``np.empty(shape)``: dtype object if any of ``arrays`` is an object array, else float."""
    for a in arrays:
        if isinstance(a, np.ndarray) and a.dtype is _OBJECT:
            return np.empty(shape, dtype=_OBJECT)
    return np.empty(shape)


def zeros_like_scalars(shape, *arrays) -> np.ndarray:
    """``np.zeros(shape)``: dtype object (zeros 0.0) if any of ``arrays`` is one, else float."""
    for a in arrays:
        if isinstance(a, np.ndarray) and a.dtype is _OBJECT:
            out = np.empty(shape, dtype=_OBJECT)
            out.fill(0.0)
            return out
    return np.zeros(shape)


def value_array(x) -> np.ndarray:
    """The float64 values of ``x``: ``a.value()`` of AutoDiffXd entries, ``float`` otherwise.

    For a float array it is ``np.asarray(x, dtype=float)``. Used where a decision (a branch, a
    validation, a graph read from a port) depends on the values only.
    """
    if not is_object_array(x):
        return np.asarray(x, dtype=float)
    flat = [a.value() if hasattr(a, "value") else float(a) for a in x.ravel()]
    return np.array(flat, dtype=float).reshape(x.shape)


def solve3(M, b) -> np.ndarray:
    """``M^-1 b`` for batches of ``(..., 3, 3)`` matrices and ``(..., 3)`` vectors (Cramer).

    For object (AutoDiffXd) arrays, where ``np.linalg.solve`` is not defined; the callers keep
    ``np.linalg.solve`` on their float paths.
    """
    c0 = np.cross(M[..., :, 1], M[..., :, 2])
    c1 = np.cross(M[..., :, 2], M[..., :, 0])
    c2 = np.cross(M[..., :, 0], M[..., :, 1])
    det = np.einsum("...i,...i->...", M[..., :, 0], c0)
    out = np.stack(
        [
            np.einsum("...i,...i->...", c0, b),
            np.einsum("...i,...i->...", c1, b),
            np.einsum("...i,...i->...", c2, b),
        ],
        axis=-1,
    )
    return out / det[..., None]


def vector_norm(x) -> np.ndarray:
    """``|x|`` over the last axis: ``np.linalg.norm(x, axis=-1)`` for float arrays.

    For object (AutoDiffXd) arrays the norm of a zero vector is ``x . x`` itself (value 0,
    derivative 0) instead of ``sqrt(0)``, whose derivative is infinite: the callers use the
    norm only through even functions of the angle (``g'(theta)``, ``g(theta)/theta``, ...), whose
    derivative at ``theta = 0`` is zero, so this gives their exact derivative there.
    """
    if not is_object_array(x):
        return np.linalg.norm(x, axis=-1)
    s2 = np.einsum("...i,...i->...", x, x)
    positive = value_array(s2) > 0.0
    out = np.empty(s2.shape, dtype=_OBJECT)
    out[positive] = np.sqrt(s2[positive])
    out[~positive] = s2[~positive]
    return out


def where_elementwise(condition, approx, exact_function, x) -> np.ndarray:
    """``approx`` where ``condition``, else ``exact_function`` of the entries of ``x``.

    The object-array (AutoDiffXd) form of ``np.where(condition, approx, f(safe x))``: the exact
    branch is evaluated entry by entry, only where it is used, so no placeholder float enters a
    ufunc that has no float method on object arrays (``np.tan`` of a Python float fails there).
    """
    shape = np.shape(x)
    condition = np.broadcast_to(condition, shape)
    approx = np.broadcast_to(np.asarray(approx, dtype=_OBJECT), shape)
    out = np.empty(shape, dtype=_OBJECT)
    for k in np.ndindex(shape):
        out[k] = approx[k] if condition[k] else exact_function(x[k])
    return out
