"""The offline Meshcat page: opens at t = 0 and plays, framed, with a clock and a legend, quiet.

The page itself is checked in headless Chromium by scripts/check_meshcat_page.py (clock, frames,
framing); here: what the page is made of and that the command prints no server line.
"""

import os
import pathlib
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
from pydrake.geometry import MeshcatAnimation, SceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_consensus import visualization
from drake_consensus.build import add_multibody_loop
from drake_consensus.scenario import load_scenario, realize
from drake_consensus.simulation import simulate

DIAGRAMS = pathlib.Path(__file__).resolve().parents[1] / "diagrams"
FIG1 = DIAGRAMS / "fig1_first_absolute.yaml"


@pytest.fixture(scope="module")
def result():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(load_scenario(FIG1, {"horizon": 1.0}))


def test_the_page_plays_from_the_start_in_a_loop_with_clock_and_legend(result):
    meshcat = visualization.default_meshcat()
    html = visualization.animate_result(result, meshcat=meshcat)
    recording = meshcat.get_mutable_recording()
    assert recording.autoplay()
    assert recording.loop_mode() == MeshcatAnimation.LoopMode.kLoopRepeat
    assert re.search(r'id="drake-consensus-clock"[^>]*>t = 0\.00 s<', html)
    assert "viewer.animator.time" in html
    for i in range(1, result.num_agents + 1):
        assert f"agent {i}</span>" in html
    assert html.index("drake-consensus-overlay") < html.rindex("</body>")


@pytest.mark.slow
def test_run_with_meshcat_prints_no_server_line(tmp_path):
    page = tmp_path / "anim.html"
    argv = ["run", str(FIG1), "-o", str(tmp_path), "--horizon", "0.5", "--no-plots"]
    completed = subprocess.run(
        [sys.executable, "-m", "drake_consensus.cli", *argv, "--meshcat", str(page)],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ),
    )
    assert completed.returncode == 0, completed.stderr
    assert "listening" not in (completed.stdout + completed.stderr).lower()
    assert page.read_text().startswith("<!DOCTYPE html>") or "<html" in page.read_text()[:500]


def _multibody_state(with_scene_graph: bool):
    scenario = load_scenario(DIAGRAMS / "dynamic_multibody_plant.yaml")
    realization = realize(scenario, warn=False)
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph()) if with_scene_graph else None
    agents = add_multibody_loop(builder, scenario, realization, scene_graph=scene_graph)["agents"]
    simulator = Simulator(builder.Build())
    agents.SetInitialState(simulator.get_mutable_context())
    simulator.AdvanceTo(0.5)
    state = simulator.get_context().get_continuous_state_vector().CopyToVector()
    return state, agents.plant, scene_graph


def test_multibody_agents_with_a_scene_graph_have_visual_geometry_and_the_same_dynamics():
    plain, _, _ = _multibody_state(False)
    drawn, plant, scene_graph = _multibody_state(True)
    np.testing.assert_array_equal(plain, drawn)
    inspector = scene_graph.model_inspector()
    agents = plant.num_bodies() - 1  # the world body has no geometry
    assert inspector.num_geometries() == 4 * agents  # three triad cylinders and a sphere each
    assert plant.num_collision_geometries() == 0
