"""Tests of drake_consensus.layout (the Drake port vectors of docs/conventions.md)."""

from __future__ import annotations

import numpy as np
import pytest

from drake_consensus import layout, lie


def _poses(rng, n):
    return lie.make_pose(lie.random_rotations(n, rng), rng.standard_normal((n, 3)))


@pytest.mark.parametrize("n", [1, 2, 7])
def test_pose_bus_round_trip_and_layout(n, rng):
    G = _poses(rng, n)
    bus = layout.pack_poses(G)
    assert bus.shape == (layout.POSE_SIZE * n,)
    # agent i occupies [12 i, 12 i + 12): R row-major, then T
    for i in range(n):
        block = bus[12 * i : 12 * (i + 1)]
        np.testing.assert_array_equal(block[:9], G[i, :3, :3].ravel())
        np.testing.assert_array_equal(block[:9].reshape(3, 3), G[i, :3, :3])
        np.testing.assert_array_equal(block[9:], G[i, :3, 3])
    np.testing.assert_array_equal(layout.unpack_poses(bus), G)
    np.testing.assert_array_equal(layout.unpack_poses(bus, n), G)
    np.testing.assert_array_equal(layout.pack_poses(layout.unpack_poses(bus)), bus)


def test_single_pose_and_unvalidated_matrices(rng):
    G = _poses(rng, 1)[0]
    np.testing.assert_array_equal(layout.pack_poses(G), layout.pack_poses(G[None]))
    # no validation: a noisy measurement goes through unchanged, the bottom row is restored
    noisy = G + 1e-3 * rng.standard_normal((4, 4))
    back = layout.unpack_poses(layout.pack_poses(noisy))[0]
    np.testing.assert_array_equal(back[:3], noisy[:3])
    np.testing.assert_array_equal(back[3], [0, 0, 0, 1])
    assert layout.unpack_poses(np.zeros(0)).shape == (0, 4, 4)


def test_pose_bus_errors():
    with pytest.raises(ValueError, match=r"a pose bus of 2 agents has 24 entries, got 12"):
        layout.unpack_poses(np.zeros(12), 2)
    with pytest.raises(
        ValueError, match=r"12 entries per agent, got 13 entries \(not a multiple of 12\)"
    ):
        layout.unpack_poses(np.zeros(13))
    with pytest.raises(
        ValueError, match=r"G must have shape \(n, 4, 4\) or \(4, 4\), got shape \(2, 3, 3\)"
    ):
        layout.pack_poses(np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match=r"G must have shape .* got shape \(16,\)"):
        layout.pack_poses(np.zeros(16))


@pytest.mark.parametrize("n", [1, 4])
def test_adjacency_round_trip(n, rng):
    A = rng.uniform(size=(n, n))
    v = layout.pack_adjacency(A)
    assert v.shape == (n * n,)
    np.testing.assert_array_equal(v[:n], A[0])  # row-major: receiver 0 first
    np.testing.assert_array_equal(layout.unpack_adjacency(v), A)
    np.testing.assert_array_equal(layout.unpack_adjacency(v, n), A)


def test_adjacency_errors():
    with pytest.raises(ValueError, match=r"an adjacency vector of 3 agents has 9 entries, got 4"):
        layout.unpack_adjacency(np.zeros(4), 3)
    with pytest.raises(ValueError, match=r"n \* n entries, got 5 \(not a perfect square\)"):
        layout.unpack_adjacency(np.zeros(5))
    with pytest.raises(ValueError, match=r"A must be a square \(n, n\) matrix, got shape \(2, 3\)"):
        layout.pack_adjacency(np.zeros((2, 3)))
