"""SO(3) and SE(3): hat/vee, exponential and logarithm, quaternions, random rotations.

Numpy only, batched over any leading axes. Conventions (docs/conventions.md): body twists
``xi = [omega; v]`` with ``dG/dt = G xi^``; quaternions ``[w, x, y, z]``; rotation vectors
``x = theta u`` with ``theta in [0, pi]``.

The logarithm goes through a quaternion computed with Shepperd's method, so it is accurate at
every angle, including 0, 1e-12, pi - 1e-12 and pi (the textbook ``theta / (2 sin theta)``
formula loses eight digits near pi).
"""

from __future__ import annotations

import numpy as np

from ._checks import (
    as_float_array,
    check_count,
    check_poses,
    check_rotations,
    check_trailing_shape,
)
from .scalars import (
    OBJECT_DTYPE,
    as_scalar_array,
    empty_like_scalars,
    is_object_array,
    vector_norm,
    zeros_like_scalars,
)

__all__ = [
    "cross",
    "hat",
    "make_pose",
    "matvec",
    "project_to_rotation",
    "quaternion_multiply",
    "quaternion_to_rotation",
    "random_rotations",
    "random_unit_vectors",
    "rotation_to_quaternion",
    "se3_exp",
    "se3_inverse",
    "se3_log",
    "so3_angle",
    "so3_exp",
    "so3_log",
    "twist_hat",
    "twist_vee",
    "vee",
]

_SMALL = 1e-6  # below this angle the closed forms switch to Taylor series


def hat(p) -> np.ndarray:
    """The skew-symmetric matrix of the paper's (1): ``hat(p) @ q == cross(p, q)``.

    ``p``: ``(..., 3)``; returns ``(..., 3, 3)``. Object (AutoDiffXd) arrays are kept as such.
    """
    p = as_scalar_array(p)
    check_trailing_shape(p, (3,), "p")
    out = zeros_like_scalars((*p.shape, 3), p)
    out[..., 0, 1] = -p[..., 2]
    out[..., 0, 2] = p[..., 1]
    out[..., 1, 0] = p[..., 2]
    out[..., 1, 2] = -p[..., 0]
    out[..., 2, 0] = -p[..., 1]
    out[..., 2, 1] = p[..., 0]
    return out


def vee(M) -> np.ndarray:
    """Inverse of :func:`hat`, applied to the skew-symmetric part of ``M``.

    ``vee(hat(p)) == p``, and ``vee(R - R.T) == [r32 - r23, r13 - r31, r21 - r12]``.
    ``M``: ``(..., 3, 3)``; returns ``(..., 3)``.
    """
    M = np.asarray(M, dtype=float)
    check_trailing_shape(M, (3, 3), "M")
    return 0.5 * np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )


def _sinc(x):
    """sin(x)/x, exact at 0 and accurate near it."""
    small = np.abs(x) < _SMALL
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 - x * x / 6.0, np.sin(safe) / safe)


def _one_minus_cos_over_sq(x):
    """(1 - cos x)/x^2, as (1/2) sinc(x/2)^2: accurate to rounding error at every x.

    (The direct quotient loses ``eps / x^2`` relative accuracy, 2e-9 at x = 1e-4.)
    """
    s = _sinc(0.5 * np.asarray(x, dtype=float))
    return 0.5 * s * s


def _x_minus_sin_over_cube(x):
    """(x - sin x)/x^3."""
    small = np.abs(x) < 1e-3
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 / 6.0 - x * x / 120.0, (safe - np.sin(safe)) / safe**3)


def so3_exp(x) -> np.ndarray:
    """Rotation matrix ``exp(hat(x))`` of rotation vectors ``x`` ``(..., 3)``.

    Rodrigues' formula ``cos(t) I + sinc(t) hat(x) + ((1 - cos t)/t^2) x x^T`` with
    ``t = |x|``, accurate to rounding error at every angle.
    """
    x = as_float_array(x, "x")
    check_trailing_shape(x, (3,), "x")
    theta = np.sqrt(np.einsum("...i,...i->...", x, x))
    a = _sinc(theta)
    b = _one_minus_cos_over_sq(theta)
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    bx0, bx1, bx2 = b * x0, b * x1, b * x2
    ax0, ax1, ax2 = a * x0, a * x1, a * x2
    c = np.cos(theta)
    out = np.empty((*x.shape[:-1], 3, 3))
    out[..., 0, 0] = c + bx0 * x0
    out[..., 1, 1] = c + bx1 * x1
    out[..., 2, 2] = c + bx2 * x2
    out[..., 0, 1] = bx0 * x1 - ax2
    out[..., 1, 0] = bx0 * x1 + ax2
    out[..., 0, 2] = bx0 * x2 + ax1
    out[..., 2, 0] = bx0 * x2 - ax1
    out[..., 1, 2] = bx1 * x2 - ax0
    out[..., 2, 1] = bx1 * x2 + ax0
    return out


def rotation_to_quaternion(R, *, check: bool = True) -> np.ndarray:
    """Unit quaternions ``[w, x, y, z]`` with ``w >= 0`` of rotations ``R`` ``(..., 3, 3)``.

    Shepperd's method: the symmetric matrix ``K = 4 q q^T`` is formed from sums and differences
    of the entries of ``R``; its column ``k`` with the largest diagonal entry
    ``4 q_k^2 >= 1`` is ``4 q_k q``, so normalizing it gives ``+-q`` with an absolute error of a
    few ulps at every angle (0, 1e-12, pi - 1e-12, pi). Only that column is computed. With
    ``check=False`` (no validation), a matrix that is not a rotation still gives a unit
    quaternion, close to that of the nearest rotation when ``R`` is close to SO(3); ``R`` may
    then be an object (AutoDiffXd) array (the case and the sign are chosen on the values).
    """
    R = check_rotations(R) if check else as_scalar_array(R)
    r00, r01, r02 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    r10, r11, r12 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    r20, r21, r22 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    trace = r00 + r11 + r22
    # K = [[1 + tr, d21, d02, d10], [d21, 1 + 2 r00 - tr, s01, s02],
    #      [d02, s01, 1 + 2 r11 - tr, s12], [d10, s02, s12, 1 + 2 r22 - tr]], 4 q_k^2 = K_kk:
    # the largest K_kk is that of the largest of (trace, r00, r11, r22).
    case = np.argmax(np.stack([trace, r00, r11, r22], axis=-1), axis=-1)
    d21, d02, d10 = r21 - r12, r02 - r20, r10 - r01
    s01, s02, s12 = r01 + r10, r02 + r20, r12 + r21
    q = empty_like_scalars((*R.shape[:-2], 4), R)
    c0, c1, c2 = case == 0, case == 1, case == 2  # else case 3
    q[..., 0] = np.where(c0, 1.0 + trace, np.where(c1, d21, np.where(c2, d02, d10)))
    q[..., 1] = np.where(c0, d21, np.where(c1, 1.0 + 2.0 * r00 - trace, np.where(c2, s01, s02)))
    q[..., 2] = np.where(c0, d02, np.where(c1, s01, np.where(c2, 1.0 + 2.0 * r11 - trace, s12)))
    q[..., 3] = np.where(c0, d10, np.where(c1, s02, np.where(c2, s12, 1.0 + 2.0 * r22 - trace)))
    # |column| = 4 |q_k| >= 2 for a rotation; the sign makes w >= 0.
    if is_object_array(q):  # np.copysign has no object loop; w < 0 only off the case w
        sign = np.where(q[..., 0] < 0, -1.0, 1.0)
        return q * (sign / np.sqrt(np.einsum("...i,...i->...", q, q)))[..., None]
    scale = np.copysign(1.0 / np.sqrt(np.einsum("...i,...i->...", q, q)), q[..., 0])
    return q * scale[..., None]


def quaternion_to_rotation(q) -> np.ndarray:
    """Rotation matrices of quaternions ``[w, x, y, z]`` ``(..., 4)``; ``q`` is normalized first."""
    q = as_float_array(q, "q")
    check_trailing_shape(q, (4,), "q")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("q must be non-zero quaternions [w, x, y, z], got a zero quaternion")
    w, x, y, z = np.moveaxis(q / norm, -1, 0)
    out = np.empty((*q.shape[:-1], 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def quaternion_multiply(p, q) -> np.ndarray:
    """Hamilton product ``p * q`` of quaternions ``[w, x, y, z]`` (``R(p q) = R(p) R(q)``)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    check_trailing_shape(p, (4,), "p")
    check_trailing_shape(q, (4,), "q")
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def so3_log(R, *, check: bool = True) -> np.ndarray:
    """Rotation vectors ``x = theta u`` (``theta in [0, pi]``) with ``so3_exp(x) == R``.

    ``R``: ``(..., 3, 3)``; returns ``(..., 3)``. At ``theta = pi`` the sign of ``u`` is
    arbitrary (both are logarithms).
    """
    q = rotation_to_quaternion(R, check=check)
    w = q[..., 0]
    v = q[..., 1:]
    s = vector_norm(v)  # np.linalg.norm for floats; no infinite derivative at 0 for AutoDiffXd
    small = s < 1e-12
    # theta / s = 2 atan2(s, w) / s, with its series for tiny s (w ~ 1 there).
    factor = np.where(
        small, 2.0 / np.where(small, w, 1.0), 2.0 * np.arctan2(s, w) / np.where(small, 1.0, s)
    )
    return factor[..., None] * v


def so3_angle(R, *, check: bool = True) -> np.ndarray:
    """Geodesic distance ``theta = d(I, R) in [0, pi]`` of rotations ``R`` ``(..., 3, 3)``."""
    q = rotation_to_quaternion(R, check=check)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), q[..., 0])


def twist_hat(xi) -> np.ndarray:
    """The 4x4 matrix ``[[hat(omega), v], [0, 0]]`` of body twists ``xi = [omega; v]``."""
    xi = np.asarray(xi, dtype=float)
    check_trailing_shape(xi, (6,), "xi")
    out = np.zeros((*xi.shape[:-1], 4, 4))
    out[..., :3, :3] = hat(xi[..., :3])
    out[..., :3, 3] = xi[..., 3:]
    return out


def twist_vee(M) -> np.ndarray:
    """Inverse of :func:`twist_hat`: ``[vee(M[:3, :3]); M[:3, 3]]``.

    ``vee`` takes the skew-symmetric part of the rotation block.
    """
    M = np.asarray(M, dtype=float)
    check_trailing_shape(M, (4, 4), "M")
    return np.concatenate([vee(M[..., :3, :3]), M[..., :3, 3]], axis=-1)


def cross(a, b) -> np.ndarray:
    """The cross product ``a x b = hat(a) b`` over the last axis of ``(..., 3)`` batches.

    Batch shapes broadcast. Component ``k`` is ``a_{k+1} b_{k+2} - a_{k+2} b_{k+1}`` (indices
    mod 3), evaluated elementwise, so row ``i`` of a batch does not depend on the other rows, bit
    for bit (and it is faster than ``np.cross`` for small batches). No finiteness check (hot
    path of the laws and the rigid-body dynamics). Object (AutoDiffXd) arrays are kept as such.
    """
    a = as_scalar_array(a)
    b = as_scalar_array(b)
    check_trailing_shape(a, (3,), "a")
    check_trailing_shape(b, (3,), "b")
    ad = a.dtype is OBJECT_DTYPE or b.dtype is OBJECT_DTYPE
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=object if ad else float)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def matvec(M, x) -> np.ndarray:
    """Matrix-vector products ``M @ x`` batched over leading axes: ``(..., m, k)``, ``(..., k)``
    -> ``(..., m)``.

    Batch shapes broadcast (one ``(3, 3)`` matrix times ``(n, 3)`` vectors, or ``(n, 3, 3)``
    times ``(3,)``). Computed as numpy's ``matmul`` of ``M`` and ``x`` as a column, whose
    rounding does not depend on the batch size. No finiteness check (hot path). Object
    (AutoDiffXd) arrays are kept as such.
    """
    M = as_scalar_array(M)
    x = as_scalar_array(x)
    if M.ndim < 2 or x.ndim < 1 or M.shape[-1] != x.shape[-1]:
        raise ValueError(
            f"matvec needs M of shape (..., m, k) and x of shape (..., k) with the same k, got "
            f"M of shape {M.shape} and x of shape {x.shape}"
        )
    return (M @ x[..., None])[..., 0]


def _left_jacobian_times(omega, v):
    """V(omega) v with V = I + ((1-cos t)/t^2) K + ((t - sin t)/t^3) K^2, K = hat(omega).

    The translation part of exp; ``K^2 v = omega (omega . v) - t^2 v`` avoids 3x3 products.
    """
    theta2 = np.einsum("...i,...i->...", omega, omega)
    theta = np.sqrt(theta2)
    c1 = _one_minus_cos_over_sq(theta)[..., None]
    c2 = _x_minus_sin_over_cube(theta)[..., None]
    wv = np.einsum("...i,...i->...", omega, v)[..., None]
    return v + c1 * cross(omega, v) + c2 * (omega * wv - theta2[..., None] * v)


def se3_exp(xi) -> np.ndarray:
    """``expm(twist_hat(xi))`` for body twists ``xi = [omega; v]`` ``(..., 6)``: ``(..., 4, 4)``.

    ``G(t + h) = G(t) @ se3_exp(xi * h)`` is the exact solution of ``dG/dt = G xi^`` for a
    constant twist.
    """
    xi = as_float_array(xi, "xi")
    check_trailing_shape(xi, (6,), "xi")
    omega, v = xi[..., :3], xi[..., 3:]
    out = np.zeros((*xi.shape[:-1], 4, 4))
    out[..., :3, :3] = so3_exp(omega)
    out[..., :3, 3] = _left_jacobian_times(omega, v)
    out[..., 3, 3] = 1.0
    return out


def se3_log(G, *, check: bool = True) -> np.ndarray:
    """Body twists ``xi (..., 6)`` with ``se3_exp(xi) == G``, rotation angle in ``[0, pi]``."""
    G = check_poses(G) if check else np.asarray(G, dtype=float)
    omega = so3_log(G[..., :3, :3], check=False)
    T = G[..., :3, 3]
    theta2 = np.einsum("...i,...i->...", omega, omega)
    theta = np.sqrt(theta2)
    # V^-1 = I - K/2 + c K^2 with c = (1 - (t/2) cot(t/2)) / t^2 (its series below 1e-3; the
    # half-angle form keeps c accurate above it, where t sin t / (2 (1 - cos t)) loses 1e-10).
    small = theta < 1e-3
    h = 0.5 * np.where(small, 1.0, theta)
    c = np.where(small, 1.0 / 12.0 + theta2 / 720.0, (1.0 - h / np.tan(h)) / (4.0 * h * h))
    wT = np.einsum("...i,...i->...", omega, T)[..., None]
    v = T - 0.5 * cross(omega, T) + c[..., None] * (omega * wT - theta2[..., None] * T)
    return np.concatenate([omega, v], axis=-1)


def se3_inverse(G, *, check: bool = True) -> np.ndarray:
    """``G^-1 = [[R^T, -R^T T], [0, 1]]`` of poses ``(..., 4, 4)``."""
    G = check_poses(G) if check else np.asarray(G, dtype=float)
    Rt = np.swapaxes(G[..., :3, :3], -1, -2)
    out = np.zeros(G.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ G[..., :3, 3][..., None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def make_pose(R, T) -> np.ndarray:
    """Homogeneous poses ``[[R, T], [0, 1]]`` ``(..., 4, 4)``.

    ``R``: rotations ``(..., 3, 3)``; ``T``: translations ``(..., 3)``; batch shapes broadcast.
    """
    R = check_rotations(R)
    T = as_float_array(T, "T")
    check_trailing_shape(T, (3,), "T")
    batch = np.broadcast_shapes(R.shape[:-2], T.shape[:-1])
    out = np.zeros((*batch, 4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = T
    out[..., 3, 3] = 1.0
    return out


def project_to_rotation(M) -> np.ndarray:
    """The rotation nearest to each ``M (..., 3, 3)`` in the Frobenius norm (SVD polar factor)."""
    M = as_float_array(M, "M")
    check_trailing_shape(M, (3, 3), "M")
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def _check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(
            f"rng must be a numpy.random.Generator (e.g. np.random.default_rng(seed)), got {rng!r}"
        )
    return rng


def random_unit_vectors(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` independent directions uniform on the unit sphere S^2, shape ``(n, 3)``."""
    n = check_count(n, "n", minimum=0)
    rng = _check_rng(rng)
    v = rng.standard_normal((n, 3))
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    while np.any(norm < 1e-12):  # probability zero, but never divide by it
        bad = norm[:, 0] < 1e-12
        v[bad] = rng.standard_normal((int(bad.sum()), 3))
        norm = np.linalg.norm(v, axis=1, keepdims=True)
    return v / norm


# 1/(2k+3)! (-1)^k, k = 0..7: theta - sin theta = theta^3 sum_k c_k theta^(2k), exact to rounding
# for theta <= 1 (the first omitted term is below 1e-16 of the sum there).
_X_MINUS_SIN_SERIES = tuple((-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 4))) for k in range(8))


def _x_minus_sin(theta):
    """theta - sin(theta) for theta >= 0 without the cancellation of the direct difference."""
    theta = np.asarray(theta, dtype=float)
    t2 = theta * theta
    series = np.zeros_like(theta)
    for c in reversed(_X_MINUS_SIN_SERIES):
        series = series * t2 + c
    return np.where(theta <= 1.0, theta * t2 * series, theta - np.sin(theta))


def _angle_cdf_inverse(p, max_angle):
    """theta in [0, max_angle] with theta - sin(theta) = p (max_angle - sin max_angle) (Newton)."""
    target = p * _x_minus_sin(max_angle)
    theta = np.minimum(np.cbrt(6.0 * target), max_angle)  # theta - sin theta <= theta^3 / 6
    for _ in range(60):
        f = _x_minus_sin(theta) - target
        df = 2.0 * np.sin(0.5 * theta) ** 2  # 1 - cos(theta)
        step = np.where(df > 0, f / np.where(df > 0, df, 1.0), 0.0)
        theta = np.clip(theta - step, 0.0, max_angle)
        if np.all(np.abs(step) <= 4e-16 * theta):
            break
    return theta


def random_rotations(
    n: int, rng: np.random.Generator, max_angle: float | None = None
) -> np.ndarray:
    """``n`` Haar-uniform rotations ``(n, 3, 3)``, optionally conditioned on ``theta < max_angle``.

    Haar samples come from normalized Gaussian quaternions; their angle has the density
    ``(1 - cos theta) / pi`` on ``[0, pi]``. With ``max_angle`` (0 < max_angle <= pi) the
    samples are Haar restricted to the open ball ``B_max_angle(I)`` (angle CDF
    ``(t - sin t) / (r - sin r)``): drawn by exact rejection from Haar samples while the
    acceptance probability ``(r - sin r) / pi`` is at least 1e-3 (r >= 0.57 rad), otherwise by
    the exact inverse of the restricted angle distribution with a uniform axis.
    """
    n = check_count(n, "n", minimum=0)
    rng = _check_rng(rng)
    if max_angle is None:
        return quaternion_to_rotation(_haar_quaternions(n, rng))
    try:
        r = float(max_angle)
    except (TypeError, ValueError):
        r = float("nan")
    if not (0.0 < r <= np.pi):
        raise ValueError(f"max_angle must be a number in (0, pi], got {max_angle!r}")
    acceptance = (r - np.sin(r)) / np.pi
    if acceptance >= 1e-3:
        accepted = np.empty((0, 4))
        while len(accepted) < n:
            batch = max(64, int(1.3 * (n - len(accepted)) / acceptance))
            q = _haar_quaternions(batch, rng)
            theta = 2.0 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))
            accepted = np.concatenate([accepted, q[theta < r]])
        return quaternion_to_rotation(accepted[:n])
    theta = _angle_cdf_inverse(rng.uniform(size=n), r)
    theta = np.minimum(theta, np.nextafter(r, 0.0))
    return so3_exp(theta[:, None] * random_unit_vectors(n, rng))


def _haar_quaternions(n, rng):
    q = rng.standard_normal((n, 4))
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    while np.any(norm < 1e-12):
        bad = norm[:, 0] < 1e-12
        q[bad] = rng.standard_normal((int(bad.sum()), 4))
        norm = np.linalg.norm(q, axis=1, keepdims=True)
    return q / norm
