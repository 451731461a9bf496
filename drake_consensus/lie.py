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

from ._checks import as_float_array, check_poses, check_rotations, check_trailing_shape

__all__ = [
    "hat",
    "vee",
    "so3_exp",
    "so3_log",
    "so3_angle",
    "rotation_to_quaternion",
    "quaternion_to_rotation",
    "quaternion_multiply",
    "twist_hat",
    "twist_vee",
    "se3_exp",
    "se3_log",
    "se3_inverse",
    "make_pose",
    "project_to_rotation",
    "random_rotations",
    "random_unit_vectors",
]

_SMALL = 1e-6  # below this angle the closed forms switch to Taylor series


def hat(p) -> np.ndarray:
    """The skew-symmetric matrix of the paper's (1): ``hat(p) @ q == cross(p, q)``.

    ``p``: ``(..., 3)``; returns ``(..., 3, 3)``.
    """
    p = np.asarray(p, dtype=float)
    check_trailing_shape(p, (3,), "p")
    out = np.zeros(p.shape + (3,))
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
    """(1 - cos x)/x^2."""
    small = np.abs(x) < 1e-4
    safe = np.where(small, 1.0, x)
    return np.where(small, 0.5 - x * x / 24.0, (1.0 - np.cos(safe)) / (safe * safe))


def _x_minus_sin_over_cube(x):
    """(x - sin x)/x^3."""
    small = np.abs(x) < 1e-3
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0 / 6.0 - x * x / 120.0, (safe - np.sin(safe)) / safe**3)


def so3_exp(x) -> np.ndarray:
    """Rotation matrix ``exp(hat(x))`` of rotation vectors ``x`` ``(..., 3)``."""
    x = as_float_array(x, "x")
    check_trailing_shape(x, (3,), "x")
    theta = np.linalg.norm(x, axis=-1)[..., None, None]
    K = hat(x)
    return np.eye(3) + _sinc(theta) * K + _one_minus_cos_over_sq(theta) * (K @ K)


def rotation_to_quaternion(R, *, check: bool = True) -> np.ndarray:
    """Unit quaternions ``[w, x, y, z]`` with ``w >= 0`` of rotations ``R`` ``(..., 3, 3)``.

    Shepperd's method: the largest of ``w, |x|, |y|, |z|`` is computed from the diagonal and the
    others from off-diagonal sums, so every angle is accurate to rounding error.
    """
    R = check_rotations(R) if check else np.asarray(R, dtype=float)
    r00, r11, r22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    trace = r00 + r11 + r22
    # 4 * (w^2, x^2, y^2, z^2) = 1 + (trace, 2 r00 - trace, ...)
    candidates = np.stack([trace, r00, r11, r22], axis=-1)
    case = np.argmax(candidates, axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    d21, d02, d10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    s01, s02, s12 = R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        # case 0: w largest
        w0 = 0.5 * np.sqrt(np.maximum(1.0 + trace, 0.0))
        c0 = np.stack([w0, d21 / (4 * w0), d02 / (4 * w0), d10 / (4 * w0)], axis=-1)
        x1 = 0.5 * np.sqrt(np.maximum(1.0 + r00 - r11 - r22, 0.0))
        c1 = np.stack([d21 / (4 * x1), x1, s01 / (4 * x1), s02 / (4 * x1)], axis=-1)
        y2 = 0.5 * np.sqrt(np.maximum(1.0 - r00 + r11 - r22, 0.0))
        c2 = np.stack([d02 / (4 * y2), s01 / (4 * y2), y2, s12 / (4 * y2)], axis=-1)
        z3 = 0.5 * np.sqrt(np.maximum(1.0 - r00 - r11 + r22, 0.0))
        c3 = np.stack([d10 / (4 * z3), s02 / (4 * z3), s12 / (4 * z3), z3], axis=-1)
    c = case[..., None]
    q = np.where(c == 0, c0, np.where(c == 1, c1, np.where(c == 2, c2, c3)))
    q = np.where(q[..., :1] < 0, -q, q)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quaternion_to_rotation(q) -> np.ndarray:
    """Rotation matrices of quaternions ``[w, x, y, z]`` ``(..., 4)``; ``q`` is normalized first."""
    q = as_float_array(q, "q")
    check_trailing_shape(q, (4,), "q")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("q must be non-zero quaternions [w, x, y, z], got a zero quaternion")
    w, x, y, z = np.moveaxis(q / norm, -1, 0)
    out = np.empty(q.shape[:-1] + (3, 3))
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
    s = np.linalg.norm(v, axis=-1)
    small = s < 1e-12
    # theta / s = 2 atan2(s, w) / s, with its series for tiny s (w ~ 1 there).
    factor = np.where(small, 2.0 / w, 2.0 * np.arctan2(s, w) / np.where(small, 1.0, s))
    return factor[..., None] * v


def so3_angle(R, *, check: bool = True) -> np.ndarray:
    """Geodesic distance ``theta = d(I, R) in [0, pi]`` of rotations ``R`` ``(..., 3, 3)``."""
    q = rotation_to_quaternion(R, check=check)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), q[..., 0])


def twist_hat(xi) -> np.ndarray:
    """The 4x4 matrix ``[[hat(omega), v], [0, 0]]`` of body twists ``xi = [omega; v]``."""
    xi = np.asarray(xi, dtype=float)
    check_trailing_shape(xi, (6,), "xi")
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = hat(xi[..., :3])
    out[..., :3, 3] = xi[..., 3:]
    return out


def twist_vee(M) -> np.ndarray:
    """Inverse of :func:`twist_hat`: ``[vee(M[:3, :3]); M[:3, 3]]`` (skew part of the rotation block)."""
    M = np.asarray(M, dtype=float)
    check_trailing_shape(M, (4, 4), "M")
    return np.concatenate([vee(M[..., :3, :3]), M[..., :3, 3]], axis=-1)


def _left_jacobian(omega):
    """V(omega) = I + (1-cos t)/t^2 K + (t - sin t)/t^3 K^2, the translation part of exp."""
    theta = np.linalg.norm(omega, axis=-1)[..., None, None]
    K = hat(omega)
    return np.eye(3) + _one_minus_cos_over_sq(theta) * K + _x_minus_sin_over_cube(theta) * (K @ K)


def se3_exp(xi) -> np.ndarray:
    """``expm(twist_hat(xi))`` for body twists ``xi = [omega; v]`` ``(..., 6)``: ``(..., 4, 4)``.

    ``G(t + h) = G(t) @ se3_exp(xi * h)`` is the exact solution of ``dG/dt = G xi^`` for a
    constant twist.
    """
    xi = as_float_array(xi, "xi")
    check_trailing_shape(xi, (6,), "xi")
    omega, v = xi[..., :3], xi[..., 3:]
    out = np.zeros(xi.shape[:-1] + (4, 4))
    out[..., :3, :3] = so3_exp(omega)
    out[..., :3, 3] = (_left_jacobian(omega) @ v[..., None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def se3_log(G, *, check: bool = True) -> np.ndarray:
    """Body twists ``xi (..., 6)`` with ``se3_exp(xi) == G``, rotation angle in ``[0, pi]``."""
    G = check_poses(G) if check else np.asarray(G, dtype=float)
    omega = so3_log(G[..., :3, :3], check=False)
    theta = np.linalg.norm(omega, axis=-1)[..., None, None]
    K = hat(omega)
    # V^-1 = I - K/2 + (1/t^2) (1 - t sin t / (2 (1 - cos t))) K^2
    small = theta < 1e-3
    t = np.where(small, 1.0, theta)
    coefficient = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        (1.0 - t * np.sin(t) / (2.0 * (1.0 - np.cos(t)))) / (t * t),
    )
    V_inv = np.eye(3) - 0.5 * K + coefficient * (K @ K)
    v = (V_inv @ G[..., :3, 3][..., None])[..., 0]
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
    """Homogeneous poses ``[[R, T], [0, 1]]`` from rotations ``(..., 3, 3)`` and translations ``(..., 3)``."""
    R = check_rotations(R)
    T = as_float_array(T, "T")
    check_trailing_shape(T, (3,), "T")
    batch = np.broadcast_shapes(R.shape[:-2], T.shape[:-1])
    out = np.zeros(batch + (4, 4))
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


def random_unit_vectors(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` independent directions uniform on the unit sphere S^2, shape ``(n, 3)``."""
    v = rng.standard_normal((n, 3))
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    while np.any(norm < 1e-12):  # probability zero, but never divide by it
        bad = norm[:, 0] < 1e-12
        v[bad] = rng.standard_normal((int(bad.sum()), 3))
        norm = np.linalg.norm(v, axis=1, keepdims=True)
    return v / norm


def _angle_cdf_inverse(p, max_angle):
    """theta with (theta - sin theta) = p (max_angle - sin max_angle), by Newton's method."""
    target = p * (max_angle - np.sin(max_angle))
    theta = np.cbrt(6.0 * target)  # theta - sin theta ~ theta^3 / 6
    theta = np.minimum(theta, max_angle)
    for _ in range(50):
        f = theta - np.sin(theta) - target
        df = np.maximum(1.0 - np.cos(theta), 1e-300)
        step = f / df
        theta = np.clip(theta - step, 0.0, max_angle)
        if np.all(np.abs(step) < 1e-15 * np.maximum(theta, 1e-300)):
            break
    return theta


def random_rotations(n: int, rng: np.random.Generator, max_angle: float | None = None) -> np.ndarray:
    """``n`` Haar-uniform rotations ``(n, 3, 3)``, optionally conditioned on ``theta < max_angle``.

    Haar samples come from normalized Gaussian quaternions. With ``max_angle`` (0 < max_angle
    <= pi) the samples are Haar restricted to the open ball ``B_max_angle(I)``: drawn by exact
    rejection from Haar samples while the acceptance probability
    ``(r - sin r) / pi`` is at least 1e-3 (r >= 0.57 rad), otherwise by the exact inverse of the
    restricted angle distribution (density proportional to ``1 - cos theta``) with a uniform axis.
    """
    if int(n) != n or n < 0:
        raise ValueError(f"n must be a non-negative integer, got {n!r}")
    n = int(n)
    if max_angle is None:
        return quaternion_to_rotation(_haar_quaternions(n, rng))
    r = float(max_angle)
    if not (0.0 < r <= np.pi):
        raise ValueError(f"max_angle must be in (0, pi], got {max_angle!r}")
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
