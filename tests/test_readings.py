"""docs/readings: law (10) read in the spatial frame (docs/paper_notes.md, "the paper's 910")."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from drake_consensus import graphs, laws, lie
from drake_consensus.edges import EdgeList
from drake_consensus.scenario import load_scenario

READINGS = Path(__file__).resolve().parents[1] / "docs" / "readings"
sys.path.insert(0, str(READINGS))

import law10_spatial  # noqa: E402


def test_the_spatial_reading_moves_each_pose_by_the_twist_on_the_left():
    rng = np.random.default_rng(4)
    n = 5
    G = lie.make_pose(lie.random_rotations(n, rng), rng.normal(size=(n, 3)))
    edges = EdgeList.from_adjacency(graphs.random_quasi_strongly_connected(n, rng))
    body = law10_spatial.law10_spatial(G, edges)
    xi = laws.evaluate_law(laws.LawSpec(kind="first_relative"), G, edges)
    # G xi_body^ = xi^ G: the body twist reproduces dG/dt = xi^ G
    np.testing.assert_allclose(G @ lie.twist_hat(body), lie.twist_hat(xi) @ G, atol=1e-12)


@pytest.mark.parametrize("region", ["haar", "ball"])
def test_the_reading_scenarios_load_and_keep_translations_at_zero(region):
    scenario = load_scenario(READINGS / f"law10_spatial_{region}.yaml")
    assert scenario.law.kind == "custom" and scenario.initial.translations == "zero"
