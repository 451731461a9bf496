"""Packing of the Drake port vectors (docs/conventions.md, "Array layouts").

No validation here: measured poses may be noisy matrices that are not in SE(3).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "POSE_SIZE",
    "TWIST_SIZE",
    "WRENCH_SIZE",
    "pack_adjacency",
    "pack_poses",
    "unpack_adjacency",
    "unpack_poses",
]

POSE_SIZE = 12
"""Entries per agent on a pose port: ``[R.ravel() (row-major), T]``."""

TWIST_SIZE = 6
"""Entries per agent on a twist port: the body twist ``[omega; v]`` (rad/s, m/s, body frame)."""

WRENCH_SIZE = 6
"""Entries per agent on a wrench port: the body wrench ``[tau; f]`` (N m, N, body frame)."""


def pack_poses(G) -> np.ndarray:
    """``(n, 4, 4)`` (or ``(4, 4)``) poses -> the ``(12 n,)`` pose bus."""
    G = np.asarray(G, dtype=float)
    if G.ndim not in (2, 3) or G.shape[-2:] != (4, 4):
        raise ValueError(f"G must have shape (n, 4, 4) or (4, 4), got shape {G.shape}")
    G = G.reshape((-1, 4, 4))
    return np.concatenate([G[:, :3, :3].reshape(-1, 9), G[:, :3, 3]], axis=1).ravel()


def unpack_poses(vector, num_agents: int | None = None) -> np.ndarray:
    """The ``(12 n,)`` pose bus -> ``(n, 4, 4)`` homogeneous matrices."""
    v = np.asarray(vector, dtype=float)
    if num_agents is None:
        if v.size % POSE_SIZE:
            raise ValueError(
                f"a pose bus has {POSE_SIZE} entries per agent, got {v.size} entries "
                f"(not a multiple of {POSE_SIZE})"
            )
        n = v.size // POSE_SIZE
    else:
        n = int(num_agents)
    if v.size != POSE_SIZE * n:
        raise ValueError(f"a pose bus of {n} agents has {POSE_SIZE * n} entries, got {v.size}")
    v = v.reshape(n, POSE_SIZE)
    G = np.zeros((n, 4, 4))
    G[:, :3, :3] = v[:, :9].reshape(n, 3, 3)
    G[:, :3, 3] = v[:, 9:]
    G[:, 3, 3] = 1.0
    return G


def pack_adjacency(A) -> np.ndarray:
    """``(n, n)`` -> ``(n * n,)``, row-major."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be a square (n, n) matrix, got shape {A.shape}")
    return A.ravel()


def unpack_adjacency(vector, num_agents: int | None = None) -> np.ndarray:
    """``(n * n,)`` -> ``(n, n)``."""
    v = np.asarray(vector, dtype=float)
    n = round(np.sqrt(v.size)) if num_agents is None else int(num_agents)
    if v.size != n * n:
        if num_agents is None:
            raise ValueError(
                f"an adjacency vector has n * n entries, got {v.size} (not a perfect square)"
            )
        raise ValueError(f"an adjacency vector of {n} agents has {n * n} entries, got {v.size}")
    return v.reshape(n, n)
