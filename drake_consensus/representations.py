"""Local representations of SO(3): ``y = f(R) = g(theta) u`` (the paper's Section 2.2).

``REPRESENTATIONS[name]`` gives a :class:`Representation` with

* ``from_rotation(R)``: ``g(theta) u``, evaluated wherever the formula is defined, also outside
  the injectivity region (the laws are used there too);
* ``to_rotation(y)``: the inverse, raising ``ValueError`` where ``f`` cannot be inverted
  (``|y| > r'``);
* ``g``, ``g_inverse``, ``injectivity_radius`` (r) and ``image_radius`` (r');
* ``jacobian(y)``: ``L_y`` with ``dy/dt = L_y omega`` for the body angular velocity ``omega``
  (``dR/dt = R hat(omega)``); raises outside the open image ball, where ``f`` is not a chart;
* ``contains(R, radius=None)``: whether rotations lie in ``B_r(I)`` (or a smaller ball), so
  scenarios can warn when initial conditions leave the region a proposition needs.

Names: ``"axis_angle"`` (g = theta), ``"rodrigues"`` (tan(theta/2)), ``"modified_rodrigues"``
(tan(theta/4)), ``"sin"`` (``(R - R^T)^vee = 2 sin(theta) u``: we take g = 2 sin(theta), see
docs/conventions.md) and ``"quaternion_vector"`` (sin(theta/2)).

The Jacobian of every representation follows from the axis-angle one (the paper's (4)):
``L_y = g'(theta) u u^T + (g(theta)/2) cot(theta/2) (I - u u^T) + (g(theta)/2) hat(u)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ._checks import as_float_array, check_rotations, check_trailing_shape
from .lie import hat, rotation_to_quaternion, so3_angle, so3_exp, so3_log
from .scalars import (
    as_scalar_array,
    is_object_array,
    value_array,
    vector_norm,
    where_elementwise,
)

__all__ = ["REPRESENTATIONS", "Representation", "get_representation"]


@dataclasses.dataclass(frozen=True)
class Representation:
    """A local representation ``f(R) = g(theta) u`` of SO(3) around the identity."""

    name: str
    description: str
    g: Callable[[np.ndarray], np.ndarray]
    """g(theta): odd, analytic, strictly increasing on (-r, r)."""
    g_inverse: Callable[[np.ndarray], np.ndarray]
    """theta = g^-1(s) for 0 <= s <= r'."""
    g_prime: Callable[[np.ndarray], np.ndarray]
    g_over_theta: Callable[[np.ndarray], np.ndarray]
    """g(theta)/theta, accurate at theta = 0."""
    half_g_cot_half: Callable[[np.ndarray], np.ndarray]
    """(g(theta)/2) cot(theta/2), accurate at theta = 0 and at theta = pi."""
    injectivity_radius: float
    """r: f is a diffeomorphism from the open ball B_r(I) onto B_{r'}(0)."""
    image_radius: float
    """r' = sup_{s < r} g(s) (inf for the Rodrigues parameters)."""
    direct: Callable[[np.ndarray], np.ndarray] | None = dataclasses.field(default=None, repr=False)
    """Optional closed form of ``f(R)`` for a (validated) ``R (..., 3, 3)``, e.g. from the
    quaternion, used by :meth:`from_rotation` instead of ``(g(theta)/theta) Log(R)^vee``."""

    def __repr__(self) -> str:
        return f"REPRESENTATIONS[{self.name!r}]"

    # -- maps ---------------------------------------------------------------------------------

    def from_rotation(self, R, *, check: bool = True) -> np.ndarray:
        """``y = g(theta) u`` of rotations ``R (..., 3, 3)``; returns ``(..., 3)``.

        Defined on all of SO(3) except where g itself is infinite (Rodrigues at theta = pi),
        also outside the injectivity ball (there ``f`` is not injective; e.g. ``"sin"`` is
        ``(R - R^T)^vee`` for every R). ``check=False`` skips the validation of ``R``; ``R`` may
        then be an object (AutoDiffXd) array.
        """
        if check:
            R = check_rotations(R)
        if self.direct is not None:
            return self.direct(R)
        x = so3_log(R, check=False)
        theta = vector_norm(x)
        return self.g_over_theta(theta)[..., None] * x

    def to_rotation(self, y) -> np.ndarray:
        """The rotation ``R`` with ``f(R) = y`` for ``y (..., 3)`` with ``|y| <= r'``."""
        y = self._check_vectors(y, closed=True)
        s = np.linalg.norm(y, axis=-1)
        theta = self.g_inverse(s)
        # x = theta y/|y|; not y / (g(theta)/theta), which recomputes g near the boundary
        # (tan(theta/2) near pi loses 1e-13 for the Rodrigues parameters).
        positive = s > 0
        factor = np.where(positive, theta / np.where(positive, s, 1.0), 1.0 / self.g_prime(0.0))
        return so3_exp(factor[..., None] * y)

    def jacobian(self, y) -> np.ndarray:
        """``L_y (..., 3, 3)`` with ``dy/dt = L_y omega`` for ``|y| < r'``.

        ``omega`` is the body angular velocity (``dR/dt = R hat(omega)``). ``y`` may be an
        object (AutoDiffXd) array (checked on its values).
        """
        if is_object_array(y):
            self._check_vectors(value_array(y), closed=False)
        else:
            y = self._check_vectors(y, closed=False)
        theta = self.g_inverse(vector_norm(y))
        return self._jacobian_at(theta, y)

    def jacobian_at_rotation_vector(self, x) -> np.ndarray:
        """``(y, L_y)`` at rotation vectors ``x = theta u (..., 3)``, ``theta = |x| < pi``.

        The Jacobian is evaluated at the true angle ``theta`` (not recovered from ``y``), so it
        is the derivative of ``y = f(R)`` wherever ``f`` is smooth, also outside the image ball
        where :meth:`jacobian` cannot invert ``g`` (e.g. ``"sin"`` beyond ``theta = pi/2``).
        No validation (hot path); ``x`` may be an object (AutoDiffXd) array.
        """
        x = as_scalar_array(x)
        theta = vector_norm(x)
        y = self.g_over_theta(theta)[..., None] * x
        return y, self._jacobian_at(theta, y)

    def jacobian_inverse(self, y) -> np.ndarray:
        """``L_y^-1 (..., 3, 3)`` for ``|y| < r'`` (closed form).

        ``L_y = a u u^T + b (I - u u^T) + c hat(u)`` with ``a = g'``, ``b = (g/2) cot(theta/2)``,
        ``c = g/2`` acts on the plane orthogonal to ``u`` as ``b + c J`` with ``J^2 = -1``, so
        ``L_y^-1 = u u^T / a + (b (I - u u^T) - c hat(u)) / (b^2 + c^2)``.
        """
        y = self._check_vectors(y, closed=False)
        theta = self.g_inverse(np.linalg.norm(y, axis=-1))
        a = self.g_prime(theta)
        b = self.half_g_cot_half(theta)
        uuT, u_hat_c = self._axis_terms(theta, y)
        a, b = a[..., None, None], b[..., None, None]
        # c hat(u) = hat(y)/2, so c^2 = |y|^2 / 4
        c2 = (0.25 * np.einsum("...i,...i->...", y, y))[..., None, None]
        return uuT / a + (b * (np.eye(3) - uuT) - u_hat_c) / (b * b + c2)

    def _axis_terms(self, theta, y):
        """``u u^T`` (0 where theta < 1e-8, where its coefficients cancel) and ``hat(y)/2``."""
        s2 = np.einsum("...i,...i->...", y, y)
        small = theta < 1e-8
        safe = np.where(small, 1.0, s2)
        uuT = np.where(
            small[..., None, None], 0.0, y[..., :, None] * y[..., None, :] / safe[..., None, None]
        )
        return uuT, 0.5 * hat(y)

    def _jacobian_at(self, theta, y):
        """L_y from theta = |x| and y = g(theta) u (no checks)."""
        a = self.g_prime(theta)  # coefficient of u u^T
        b = self.half_g_cot_half(theta)  # coefficient of (I - u u^T)
        uuT, half_hat_y = self._axis_terms(theta, y)
        return b[..., None, None] * np.eye(3) + (a - b)[..., None, None] * uuT + half_hat_y

    # -- membership ---------------------------------------------------------------------------

    def contains(self, R, radius: float | None = None) -> np.ndarray:
        """Boolean ``(...)``: rotation angle ``theta < radius``.

        The default radius is ``r``, the injectivity radius (the chart's domain).
        """
        R = check_rotations(R)
        try:
            bound = self.injectivity_radius if radius is None else float(radius)
        except (TypeError, ValueError):
            bound = float("nan")
        if not (0.0 < bound <= np.pi):
            raise ValueError(f"radius must be in (0, pi], got {radius!r}")
        return so3_angle(R, check=False) < bound

    def _check_vectors(self, y, *, closed: bool) -> np.ndarray:
        y = as_float_array(y, "y")
        check_trailing_shape(y, (3,), "y")
        s = np.linalg.norm(y, axis=-1)
        bound = self.image_radius
        bad = (s > bound * (1 + 1e-12)) if closed else (s >= bound)
        if np.any(bad):
            region = "closed" if closed else "open"
            raise ValueError(
                f"{self.name}: |y| = {float(s[bad].max() if s.ndim else s):.6g} is outside the "
                f"{region} image ball of radius r' = {bound:.6g}; the representation is not "
                "invertible there"
            )
        return y


def _square(x):
    """``x * x``: numpy's ``x ** 2`` for floats, bit for bit; for AutoDiffXd (Drake >= 1.53)
    ``x ** 2`` differentiates through ``pow``, which divides by ``x`` and fails at 0."""
    return x * x


def _series(small, approx, exact_fn, x):
    if is_object_array(x):
        return where_elementwise(small, approx, exact_fn, x)
    safe = np.where(small, 1.0, x)
    with np.errstate(divide="ignore", invalid="ignore"):
        exact = exact_fn(safe)
    return np.where(small, approx, exact)


def _sin_direct(R):
    """(R - R^T)^vee = [r32 - r23, r13 - r31, r21 - r12] (= 2 sin(theta) u), exactly."""
    return np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )


def _quaternion_vector_direct(R):
    """sin(theta/2) u: the vector part of the quaternion with w >= 0."""
    return rotation_to_quaternion(R, check=False)[..., 1:]


_RODRIGUES_MIN_W = 5e-13
"""Rodrigues parameters are refused where cos(theta/2) <= this (theta >= pi - 1e-12)."""


def _rodrigues_direct(R):
    """tan(theta/2) u = q_vec / w."""
    q = rotation_to_quaternion(R, check=False)
    w = q[..., 0]
    if np.any(w <= _RODRIGUES_MIN_W):
        theta = 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), w)
        raise ValueError(
            "the Rodrigues parameters tan(theta/2) u are infinite at theta = pi; "
            f"got a rotation with theta = {float(theta.max()):.15g} (>= pi - 1e-12)"
        )
    return q[..., 1:] / w[..., None]


def _modified_rodrigues_direct(R):
    """tan(theta/4) u = q_vec / (1 + w), |y| <= 1."""
    q = rotation_to_quaternion(R, check=False)
    return q[..., 1:] / (1.0 + q[..., :1])


def _on_scalar_arrays(f):
    """``f`` applied to ``as_scalar_array(t)`` (floats, arrays or AutoDiffXd object arrays)."""
    return lambda t: f(as_scalar_array(t))


def _near_zero(c0: float, c2: float, exact):
    """``t -> c0 + t^2 / c2`` (the Taylor series) where ``|t| < 1e-4``, ``exact(t)`` elsewhere."""
    return lambda t: _series(np.abs(t) < 1e-4, c0 + t * t / c2, exact, t)


def _make() -> dict[str, Representation]:
    reps = {}

    def add(name, description, *, injectivity_radius, image_radius, direct=None, **functions):
        """Register ``REPRESENTATIONS[name]``; its ``functions`` of theta (rad) or of s = |y|
        accept floats, arrays and AutoDiffXd object arrays (:func:`_on_scalar_arrays`)."""
        reps[name] = Representation(
            name=name,
            description=description,
            injectivity_radius=injectivity_radius,
            image_radius=image_radius,
            direct=direct,
            **{key: _on_scalar_arrays(f) for key, f in functions.items()},
        )

    # axis-angle: g = theta; (g/2) cot(theta/2) = (theta/2) cot(theta/2)
    add(
        "axis_angle",
        "axis-angle x = theta u (g = theta)",
        g=lambda t: t,
        g_inverse=lambda s: np.clip(s, 0.0, np.pi),
        g_prime=np.ones_like,
        g_over_theta=np.ones_like,
        half_g_cot_half=_near_zero(1.0, -12.0, lambda a: (a / 2) / np.tan(a / 2)),
        injectivity_radius=np.pi,
        image_radius=np.pi,
    )
    # Rodrigues: g = tan(theta/2); (g/2) cot(theta/2) = 1/2
    add(
        "rodrigues",
        "Rodrigues parameters (Gibbs vector) tan(theta/2) u",
        g=lambda t: np.tan(t / 2),
        g_inverse=lambda s: 2 * np.arctan(s),
        g_prime=lambda t: 0.5 / _square(np.cos(t / 2)),
        g_over_theta=_near_zero(0.5, 24.0, lambda a: np.tan(a / 2) / a),
        half_g_cot_half=lambda t: 0.5 * np.ones_like(t),
        injectivity_radius=np.pi,
        image_radius=np.inf,
        direct=_rodrigues_direct,
    )
    # modified Rodrigues: g = tan(theta/4); (g/2) cot(theta/2) = (1 - g^2)/4
    add(
        "modified_rodrigues",
        "modified Rodrigues parameters tan(theta/4) u",
        g=lambda t: np.tan(t / 4),
        g_inverse=lambda s: 4 * np.arctan(np.clip(s, 0.0, 1.0)),
        g_prime=lambda t: 0.25 / _square(np.cos(t / 4)),
        g_over_theta=_near_zero(0.25, 192.0, lambda a: np.tan(a / 4) / a),
        half_g_cot_half=lambda t: 0.25 * (1.0 - _square(np.tan(t / 4))),
        injectivity_radius=np.pi,
        image_radius=1.0,
        direct=_modified_rodrigues_direct,
    )
    # (R - R^T)^vee = 2 sin(theta) u; (g/2) cot(theta/2) = 1 + cos(theta)
    add(
        "sin",
        "(R - R^T)^vee = 2 sin(theta) u (g = 2 sin theta)",
        g=lambda t: 2 * np.sin(t),
        g_inverse=lambda s: np.arcsin(np.clip(s / 2, 0.0, 1.0)),
        g_prime=lambda t: 2 * np.cos(t),
        g_over_theta=_near_zero(2.0, -3.0, lambda a: 2 * np.sin(a) / a),
        half_g_cot_half=lambda t: 1.0 + np.cos(t),
        injectivity_radius=np.pi / 2,
        image_radius=2.0,
        direct=_sin_direct,
    )
    # quaternion vector part: g = sin(theta/2); (g/2) cot(theta/2) = cos(theta/2)/2
    add(
        "quaternion_vector",
        "vector part of the unit quaternion sin(theta/2) u",
        g=lambda t: np.sin(t / 2),
        g_inverse=lambda s: 2 * np.arcsin(np.clip(s, 0.0, 1.0)),
        g_prime=lambda t: 0.5 * np.cos(t / 2),
        g_over_theta=_near_zero(0.5, -48.0, lambda a: np.sin(a / 2) / a),
        half_g_cot_half=lambda t: 0.5 * np.cos(t / 2),
        injectivity_radius=np.pi,
        image_radius=1.0,
        direct=_quaternion_vector_direct,
    )
    return reps


REPRESENTATIONS: dict[str, Representation] = _make()


def get_representation(name, *, key: str | None = None) -> Representation:
    """``REPRESENTATIONS[name]`` (``name`` itself if it is a Representation), else ValueError.

    ``key`` (e.g. ``"law.representation"``) prefixes the message with the key path of the
    setting that holds ``name``.
    """
    if isinstance(name, Representation):
        return name
    try:
        return REPRESENTATIONS[name]
    except (KeyError, TypeError):
        where = "" if key is None else f"{key}: "
        raise ValueError(
            f"{where}unknown representation {name!r}; expected one of {sorted(REPRESENTATIONS)}"
        ) from None
