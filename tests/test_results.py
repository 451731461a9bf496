"""SimulationResult: metrics against direct (looped, scipy) formulas, save/load with numpy only."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_consensus.lie import make_pose, random_rotations, se3_inverse
from drake_consensus.results import SimulationResult


def _random_result(m=7, n=4, seed=0, formation=True):
    rng = np.random.default_rng(seed)
    R = random_rotations(m * n, rng).reshape(m, n, 3, 3)
    T = rng.normal(size=(m, n, 3))
    G = make_pose(R, T)
    G_star = make_pose(random_rotations(n, rng), rng.uniform(size=(n, 3))) if formation else None
    return SimulationResult(
        times=np.linspace(0.0, 1.0, m),
        poses=G,
        velocities=rng.normal(size=(m, n, 6)),
        formation=G_star,
        adjacency=np.eye(n) + 1.0,
        switching_times=np.array([0.25, 0.5]),
        adjacencies=np.stack([np.eye(n), 2 * np.eye(n)]),
        sample_times=np.linspace(0.0, 1.0, 3),
        scenario_name="test",
        scenario_yaml="num_agents: 4\n",
        metadata={"law": "law (9)", "seed": 3},
    )


@pytest.mark.parametrize("formation", [True, False])
def test_metrics_match_direct_formulas(formation):
    r = _random_result(formation=formation)
    m, n = r.poses.shape[:2]
    G_star = r.formation if formation else np.tile(np.eye(4), (n, 1, 1))
    Gt = np.array([[r.poses[k, i] @ np.linalg.inv(G_star[i]) for i in range(n)] for k in range(m)])
    np.testing.assert_allclose(r.formation_coordinates(), Gt, atol=1e-12)
    consensus = np.array(
        [[np.linalg.norm(Gt[k, i] - Gt[k, 0]) for i in range(n)] for k in range(m)]
    )
    np.testing.assert_allclose(r.consensus_error(), consensus, atol=1e-12)
    pose = np.array(
        [[np.linalg.norm(r.poses[k, i] - r.poses[k, 0]) for i in range(n)] for k in range(m)]
    )
    np.testing.assert_allclose(r.pose_error(), pose, atol=1e-12)
    rot = np.array(
        [[np.linalg.norm(Gt[k, i, :3, :3] - Gt[k, 0, :3, :3]) for i in range(n)] for k in range(m)]
    )
    np.testing.assert_allclose(r.rotation_error(), rot, atol=1e-12)
    geodesic = np.array(
        [
            max(
                Rotation.from_matrix(Gt[k, i, :3, :3].T @ Gt[k, j, :3, :3]).magnitude()
                for i in range(n)
                for j in range(n)
            )
            for k in range(m)
        ]
    )
    np.testing.assert_allclose(r.max_geodesic_disagreement(), geodesic, atol=1e-9)
    angle = np.array(
        [
            max(Rotation.from_matrix(Gt[k, i, :3, :3]).magnitude() for i in range(n))
            for k in range(m)
        ]
    )
    np.testing.assert_allclose(r.max_angle(), angle, atol=1e-9)
    translation = np.array(
        [
            max(
                np.linalg.norm(Gt[k, i, :3, 3] - Gt[k, j, :3, 3])
                for i in range(n)
                for j in range(n)
            )
            for k in range(m)
        ]
    )
    np.testing.assert_allclose(r.translation_disagreement(), translation, atol=1e-12)
    formation_error = np.array(
        [
            max(
                np.linalg.norm(
                    np.linalg.inv(r.poses[k, i]) @ r.poses[k, j]
                    - np.linalg.inv(G_star[i]) @ G_star[j]
                )
                for i in range(n)
                for j in range(n)
            )
            for k in range(m)
        ]
    )
    np.testing.assert_allclose(r.formation_error(), formation_error, atol=1e-10)


def test_formation_error_vanishes_exactly_in_formation():
    """G_i = Q G_i* for a common Q: formation error 0, consensus error of G~ = Q 0."""
    rng = np.random.default_rng(1)
    n = 5
    G_star = make_pose(random_rotations(n, rng), rng.uniform(size=(n, 3)))
    Q = make_pose(random_rotations(3, rng), rng.normal(size=(3, 3)))  # three times
    poses = Q[:, None] @ G_star[None]
    r = SimulationResult(times=np.arange(3.0), poses=poses, formation=G_star)
    assert r.formation_error().max() < 1e-12
    assert r.consensus_error().max() < 1e-12
    assert r.max_geodesic_disagreement().max() < 1e-6
    assert r.pose_error().min(axis=0)[1:].min() > 1e-3  # the poses themselves differ


def test_chunked_pairs_equal_unchunked(monkeypatch):
    from drake_consensus import results

    r = _random_result(m=11, n=6)
    full = (r.max_geodesic_disagreement(), r.translation_disagreement(), r.formation_error())
    monkeypatch.setattr(results, "_CHUNK_ENTRIES", 50)
    chunked = (r.max_geodesic_disagreement(), r.translation_disagreement(), r.formation_error())
    for a, b in zip(full, chunked, strict=True):
        np.testing.assert_array_equal(a, b)


def test_save_load_round_trip_plain_numpy(tmp_path):
    r = _random_result()
    path = r.save(tmp_path / "out")  # suffix added
    assert path.suffix == ".npz"
    with np.load(path, allow_pickle=False) as data:  # plain numpy, no pickle
        np.testing.assert_array_equal(data["poses"], r.poses)
        assert str(data["scenario_yaml"]) == "num_agents: 4\n"
        assert "metadata_json" in data.files
    back = SimulationResult.load(path)
    for key in (
        "times",
        "poses",
        "velocities",
        "formation",
        "adjacency",
        "switching_times",
        "adjacencies",
        "sample_times",
    ):
        np.testing.assert_array_equal(getattr(back, key), getattr(r, key))
    assert back.measured_poses is None
    assert back.scenario_name == "test" and back.metadata == r.metadata


def test_load_without_optional_arrays(tmp_path):
    r = _random_result(formation=False)
    r.velocities = None
    back = SimulationResult.load(r.save(tmp_path / "x.npz"))
    assert back.formation is None and back.velocities is None


def test_adjacency_at_is_right_continuous():
    r = _random_result()
    np.testing.assert_array_equal(r.adjacency_at(0.0), r.adjacency)
    np.testing.assert_array_equal(r.adjacency_at(0.25), np.eye(4))
    np.testing.assert_array_equal(r.adjacency_at(0.75), 2 * np.eye(4))


def test_bad_shapes_and_files(tmp_path):
    with pytest.raises(ValueError, match=r"poses must have shape \(len\(times\), n, 4, 4\)"):
        SimulationResult(times=np.arange(3.0), poses=np.zeros((2, 4, 4, 4)))
    with pytest.raises(ValueError, match="velocities must have shape"):
        SimulationResult(
            times=np.arange(2.0), poses=np.zeros((2, 3, 4, 4)), velocities=np.zeros((2, 3, 3))
        )
    with pytest.raises(ValueError, match="formation must have shape"):
        SimulationResult(
            times=np.arange(2.0), poses=np.zeros((2, 3, 4, 4)), formation=np.zeros((2, 4, 4))
        )
    with pytest.raises(ValueError, match="result file not found"):
        SimulationResult.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(2))
    with pytest.raises(ValueError, match="not a SimulationResult file"):
        SimulationResult.load(tmp_path / "other.npz")


def test_a_result_without_agents_is_a_clear_error():
    with pytest.raises(ValueError, match="at least one agent"):
        SimulationResult(times=np.zeros(3), poses=np.zeros((3, 0, 4, 4)))


def test_pairwise_metrics_of_a_single_agent_are_zero():
    r = _random_result(m=5, n=1)
    for metric in (r.max_geodesic_disagreement, r.translation_disagreement, r.formation_error):
        np.testing.assert_array_equal(metric(), np.zeros(5))


def test_pairwise_metrics_pick_the_worst_pair():
    """Three agents on the x axis at 0, 1 and 3 m, rotated about z by 0, 0.2 and -0.5 rad."""
    angles, xs = np.array([0.0, 0.2, -0.5]), np.array([0.0, 1.0, 3.0])
    R = Rotation.from_rotvec(np.outer(angles, [0.0, 0.0, 1.0])).as_matrix()
    G = make_pose(R, np.stack([xs, np.zeros(3), np.zeros(3)], axis=1))[None]
    r = SimulationResult(times=np.zeros(1), poses=G)
    np.testing.assert_allclose(r.max_geodesic_disagreement(), [0.7], atol=1e-12)
    np.testing.assert_allclose(r.translation_disagreement(), [3.0], atol=1e-12)
    worst = max(
        np.linalg.norm(np.linalg.inv(G[0, i]) @ G[0, j] - np.eye(4))
        for i in range(3)
        for j in range(3)
    )
    np.testing.assert_allclose(r.formation_error(), [worst], atol=1e-12)


def test_formation_coordinates_use_the_se3_inverse():
    """G~ = G G*^-1 with lie.se3_inverse's maths, to rounding."""
    r = _random_result()
    np.testing.assert_allclose(
        r.formation_coordinates(), r.poses @ se3_inverse(r.formation), rtol=0, atol=1e-14
    )
