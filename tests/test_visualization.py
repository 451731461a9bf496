"""Meshcat animations: the HTML page is self-contained and its decoded payload holds the poses.

The page embeds the scene as base64 msgpack messages (``set_object``, ``set_transform``,
``set_animation``). A small msgpack decoder below reads them back (msgpack is not a dependency),
so the tests compare what a browser would play with the result, frame by frame, against scipy's
quaternions and ``lie.se3_exp``.
"""

import base64
import pathlib
import re
import struct
import types

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from scipy.spatial.transform import Rotation

from drake_consensus import builders, cli, lie, visualization
from drake_consensus.layout import pack_poses
from drake_consensus.results import SimulationResult

FIG1 = str(pathlib.Path(__file__).resolve().parents[1] / "diagrams" / "fig1_first_absolute.yaml")


# -- a minimal msgpack decoder (the subset Meshcat writes) ------------------------------------

_FIXED = {0xCA: ">f", 0xCB: ">d", 0xCC: ">B", 0xCD: ">H", 0xCE: ">I", 0xCF: ">Q"}
_FIXED.update({0xD0: ">b", 0xD1: ">h", 0xD2: ">i", 0xD3: ">q"})
_SIZED = {0xD9: ">B", 0xDA: ">H", 0xDB: ">I", 0xC4: ">B", 0xC5: ">H", 0xC6: ">I"}
_SIZED.update({0xDC: ">H", 0xDD: ">I", 0xDE: ">H", 0xDF: ">I", 0xC7: ">B", 0xC8: ">H", 0xC9: ">I"})


def _decode(b, i):
    c = b[i]
    i += 1
    if c <= 0x7F or c >= 0xE0:
        return (c if c <= 0x7F else c - 0x100), i
    if c in (0xC0, 0xC2, 0xC3):
        return {0xC0: None, 0xC2: False, 0xC3: True}[c], i
    if c in _FIXED:
        return struct.unpack_from(_FIXED[c], b, i)[0], i + struct.calcsize(_FIXED[c])
    if 0x80 <= c <= 0x9F:
        kind, n = ("map" if c < 0x90 else "array"), c & 0x0F
    elif 0xA0 <= c <= 0xBF:
        kind, n = "str", c & 0x1F
    elif c in _SIZED:
        n = struct.unpack_from(_SIZED[c], b, i)[0]
        i += struct.calcsize(_SIZED[c])
        kind = {0xD9: "str", 0xDA: "str", 0xDB: "str", 0xDC: "array", 0xDD: "array"}.get(c)
        kind = kind or {0xDE: "map", 0xDF: "map", 0xC7: "ext", 0xC8: "ext", 0xC9: "ext"}.get(c)
        kind = kind or "bin"
    elif c in (0xD4, 0xD5, 0xD6, 0xD7, 0xD8):
        kind, n = "ext", {0xD4: 1, 0xD5: 2, 0xD6: 4, 0xD7: 8, 0xD8: 16}[c]
    else:
        raise AssertionError(f"unsupported msgpack byte 0x{c:02x}")
    if kind == "str":
        return b[i : i + n].decode(), i + n
    if kind == "bin":
        return bytes(b[i : i + n]), i + n
    if kind == "ext":  # (type code, payload): Meshcat's typed arrays
        return (b[i], bytes(b[i + 1 : i + 1 + n])), i + 1 + n
    out = [] if kind == "array" else {}
    for _ in range(n):
        if kind == "array":
            value, i = _decode(b, i)
            out.append(value)
        else:
            key, i = _decode(b, i)
            out[key], i = _decode(b, i)
    return out, i


def messages(html: str) -> list[dict]:
    """The Meshcat messages embedded in a StaticHtml page."""
    out = []
    for chunk in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        data = base64.b64decode(chunk)
        message, end = _decode(data, 0)
        assert end == len(data)
        out.append(message)
    return out


def animation_tracks(html: str) -> dict:
    """``{path: {track name: [(frame, value), ...]}}`` of the page's one set_animation."""
    animations = [m for m in messages(html) if m["type"] == "set_animation"]
    assert len(animations) == 1, f"expected one set_animation message, got {len(animations)}"
    return {
        a["path"]: {
            t["name"]: [(k["time"], k["value"]) for k in t["keys"]] for t in a["clip"]["tracks"]
        }
        for a in animations[0]["animations"]
    }


# -- helpers -----------------------------------------------------------------------------------


def random_result(rng, *, n=3, horizon=1.0, dt=0.1, formation=None) -> SimulationResult:
    """A smooth trajectory G_i(t) = G_i(0) exp(t xi_i) sampled every dt."""
    times = np.arange(round(horizon / dt) + 1) * dt
    G0 = lie.make_pose(lie.random_rotations(n, rng), rng.uniform(-1, 1, size=(n, 3)))
    xi = rng.normal(size=(n, 6))
    poses = G0[None] @ lie.se3_exp(times[:, None, None] * xi[None])
    return SimulationResult(times=times, poses=poses, formation=formation)


def agent(i, live=False):
    return f"/drake/drake_consensus/{'live/' if live else ''}agents/{i}"


def assert_poses_recorded(track, frames, G):
    """Recorded positions and quaternions (three.js [x, y, z, w]) equal G at those frames."""
    recorded_frames = [k for k, _ in track[".position"]]
    assert recorded_frames == list(frames)
    position = np.array([v for _, v in track[".position"]])
    np.testing.assert_allclose(position, G[:, :3, 3], atol=1e-12)
    quaternion = np.array([v for _, v in track[".quaternion"]])
    expected = Rotation.from_matrix(G[:, :3, :3]).as_quat()  # [x, y, z, w]
    sign = np.sign(np.sum(quaternion * expected, axis=1, keepdims=True))
    np.testing.assert_allclose(sign * quaternion, expected, atol=1e-9)


# -- animate_result ----------------------------------------------------------------------------


def test_html_is_self_contained_and_records_every_agent_at_every_frame(tmp_path):
    rng = np.random.default_rng(0)
    result = random_result(rng, n=3, horizon=1.0, dt=0.1)
    path = tmp_path / "sub" / "anim.html"
    html = visualization.animate_result(result, path, frames_per_second=10)
    assert path.read_text(encoding="utf-8") == html
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:200]
    assert not re.findall(r"<script[^>]*\bsrc=", html), "external <script src> in the page"
    tracks = animation_tracks(html)
    assert set(tracks) == {agent(i) for i in range(3)}
    # Frames 0..10 sit exactly on the samples: the recorded poses are the result's poses.
    for i in range(3):
        assert_poses_recorded(tracks[agent(i)], range(11), result.poses[:, i])
    paths = {m.get("path") for m in messages(html)}
    for i in range(3):
        for part in ("body", "triad/x", "triad/y", "triad/z"):
            assert f"{agent(i)}/{part}" in paths
        assert f"/drake/drake_consensus/trails/{i}" in paths


@pytest.mark.parametrize(
    ("horizon", "fps", "frames"),
    [(1.0, 10, 11), (1.05, 10, 11), (4.2, 30, 127), (0.5, 24, 13)],
)
def test_number_of_frames_is_floor_of_horizon_times_fps_plus_one(horizon, fps, frames):
    # 4.2 s at 30 fps passes k = 123, where floor(123 / 30 * 30) = 122 would overwrite a frame.
    rng = np.random.default_rng(1)
    times = np.linspace(0.0, horizon, 8)
    G = lie.make_pose(lie.random_rotations(2, rng), rng.normal(size=(2, 3)))
    result = SimulationResult(times=times, poses=np.repeat(G[None], times.size, axis=0))
    tracks = animation_tracks(visualization.animate_result(result, frames_per_second=fps))
    for track in tracks.values():
        assert [k for k, _ in track[".position"]] == list(range(frames))
        assert [k for k, _ in track[".quaternion"]] == list(range(frames))


def test_frames_between_samples_are_geodesic_interpolations():
    rng = np.random.default_rng(2)
    times = np.array([0.0, 0.4, 0.4, 1.0])  # a repeated sample time (an event in a log)
    R = lie.random_rotations(8, rng).reshape(4, 2, 3, 3)
    poses = lie.make_pose(R, rng.normal(size=(4, 2, 3)))
    frame_times, frames = visualization.frame_poses(times, poses, 10)
    np.testing.assert_allclose(frame_times, np.arange(11) / 10, atol=1e-15)
    np.testing.assert_allclose(frames[0], poses[0], atol=1e-12)
    np.testing.assert_allclose(frames[4], poses[2], atol=1e-12)  # the later sample wins
    np.testing.assert_allclose(frames[10], poses[3], atol=1e-12)
    # Frame 2 (t = 0.2) is the midpoint of samples 0 and 1: equal geodesic distances to both,
    # half the distance between them, and the mean of the translations.
    Ra, Rm, Rb = poses[0, :, :3, :3], frames[2, :, :3, :3], poses[1, :, :3, :3]
    d = lie.so3_angle(np.swapaxes(Ra, -1, -2) @ Rb)
    np.testing.assert_allclose(lie.so3_angle(np.swapaxes(Ra, -1, -2) @ Rm), d / 2, atol=1e-12)
    np.testing.assert_allclose(lie.so3_angle(np.swapaxes(Rm, -1, -2) @ Rb), d / 2, atol=1e-12)
    np.testing.assert_allclose(frames[2, :, :3, 3], poses[:2, :, :3, 3].mean(axis=0), atol=1e-12)


def test_triads_scale_with_the_scene_and_trails_hold_the_positions():
    rng = np.random.default_rng(3)
    result = random_result(rng, n=2)
    result.poses[..., :3, 3] *= 50.0  # a large scene
    html = visualization.animate_result(result, triad_length=0.1)
    positions = result.poses[..., :3, 3].reshape(-1, 3)
    size = np.linalg.norm(positions.max(axis=0) - positions.min(axis=0))
    objects = {m["path"]: m["object"] for m in messages(html) if m["type"] == "set_object"}
    for axis in "xyz":
        cylinder = objects[f"{agent(1)}/triad/{axis}"]["geometries"][0]
        assert cylinder["type"] == "CylinderGeometry"
        assert cylinder["height"] == pytest.approx(0.1 * size)
    attribute = objects["/drake/drake_consensus/trails/1"]["geometries"][0]["data"]["attributes"]
    _, payload = attribute["position"]["array"]
    trail = np.frombuffer(payload, dtype="<f4").reshape(-1, 3)
    np.testing.assert_allclose(trail, result.poses[:, 1, :3, 3], rtol=1e-6, atol=1e-5)


def test_formation_coordinates_are_drawn_on_request():
    rng = np.random.default_rng(4)
    formation = lie.make_pose(lie.random_rotations(2, rng), rng.normal(size=(2, 3)))
    result = random_result(rng, n=2, formation=formation)
    html = visualization.animate_result(
        result, frames_per_second=10, show_formation_coordinates=True
    )
    tracks = animation_tracks(html)
    Gt = result.formation_coordinates()  # G~_i = G_i G_i*^-1, results' own implementation
    for i in range(2):
        assert_poses_recorded(tracks[agent(i)], range(11), Gt[:, i])


def test_repeated_calls_share_one_server_and_replace_the_scene():
    rng = np.random.default_rng(5)
    first = visualization.animate_result(random_result(rng, n=4))
    meshcat = visualization.default_meshcat()
    second = visualization.animate_result(random_result(rng, n=2, horizon=0.5))
    assert visualization.default_meshcat() is meshcat
    assert agent(3) in animation_tracks(first)
    assert set(animation_tracks(second)) == {agent(0), agent(1)}
    assert not meshcat.HasPath(agent(3)), "agents of the previous call were not deleted"


def test_single_sample_gives_one_frame():
    rng = np.random.default_rng(6)
    G = lie.make_pose(lie.random_rotations(1, rng), np.zeros((1, 3)))
    tracks = animation_tracks(visualization.animate_result(SimulationResult([0.0], G[None])))
    assert [k for k, _ in tracks[agent(0)][".position"]] == [0]


def test_bad_input_raises_value_error_naming_the_problem():
    rng = np.random.default_rng(7)
    result = random_result(rng, n=3)
    noisy = SimulationResult(result.times, result.poses.copy())
    noisy.poses[4, 2, :3, :3] += 0.05 * rng.normal(size=(3, 3))
    with pytest.raises(ValueError, match=r"result.poses\[4, 2\] is not a rotation.*true poses"):
        visualization.animate_result(noisy)
    reflected = SimulationResult(result.times, result.poses.copy())
    reflected.poses[0, 0, :3, 0] *= -1.0
    with pytest.raises(ValueError, match=r"reflection"):
        visualization.animate_result(reflected)
    empty = types.SimpleNamespace(times=np.zeros(0), poses=np.zeros((0, 3, 4, 4)))
    with pytest.raises(ValueError, match="result is empty"):
        visualization.animate_result(empty)
    with pytest.raises(ValueError, match=r"no agents"):
        no_agents = types.SimpleNamespace(times=np.array([0.0, 1.0]), poses=np.zeros((2, 0, 4, 4)))
        visualization.animate_result(no_agents)
    backwards = types.SimpleNamespace(times=result.times[::-1], poses=result.poses)
    with pytest.raises(ValueError, match=r"non-decreasing"):
        visualization.animate_result(backwards)
    with pytest.raises(ValueError, match="SimulationResult"):
        visualization.animate_result(result.poses)
    with pytest.raises(ValueError, match="frames_per_second"):
        visualization.animate_result(result, frames_per_second=0)
    with pytest.raises(ValueError, match="triad_length"):
        visualization.animate_result(result, triad_length=-1.0)


# -- the live drawer ---------------------------------------------------------------------------


def _constant_twist_diagram(G0, xi, publish_period):
    builder = DiagramBuilder()
    agents = builders.AddKinematicAgents(builder=builder, initial_poses=G0)
    for a, twist in zip(agents, xi, strict=True):
        source = builder.AddSystem(ConstantVectorSource(twist))
        builder.Connect(source.get_output_port(), a.get_input_port())
    bus = builders.AddPoseBus(builder=builder, agents=agents)
    meshcat = visualization.default_meshcat()
    drawer = visualization.AddMeshcatTriads(
        builder=builder,
        pose_port=bus.get_output_port(),
        num_agents=len(G0),
        meshcat=meshcat,
        publish_period=publish_period,
    )
    return builder.Build(), drawer, meshcat


@pytest.mark.parametrize(("period", "frames"), [(0.1, range(11)), (0.2, range(0, 11, 2))])
def test_live_drawer_publishes_the_pose_bus_at_its_period(period, frames):
    rng = np.random.default_rng(8)
    G0 = lie.make_pose(lie.random_rotations(2, rng), rng.normal(size=(2, 3)))
    xi = rng.normal(size=(2, 6))
    diagram, drawer, meshcat = _constant_twist_diagram(G0, xi, period)
    assert drawer.get_input_port().size() == 24 and drawer.get_name() == "meshcat_triads"
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    meshcat.DeleteRecording()
    meshcat.StartRecording(frames_per_second=10.0, set_visualizations_while_recording=False)
    simulator.AdvanceTo(1.0)
    meshcat.StopRecording()
    meshcat.PublishRecording()
    tracks = animation_tracks(meshcat.StaticHtml())
    frames = np.array(list(frames))
    for i in range(2):
        # One keyframe per publish, at t_k = k h, holding G_i(0) exp(t_k xi_i) (constant twist).
        expected = G0[i] @ lie.se3_exp(frames[:, None] / 10.0 * xi[i])
        track = tracks[agent(i, live=True)]
        assert [k for k, _ in track[".position"]] == list(frames)
        position = np.array([v for _, v in track[".position"]])
        np.testing.assert_allclose(position, expected[:, :3, 3], atol=1e-6)


def test_live_drawer_rejects_a_bus_that_is_not_a_pose_bus():
    builder = DiagramBuilder()
    G = np.repeat(np.eye(4)[None], 2, axis=0)
    G[1, :3, :3] *= 1.1  # not a rotation
    source = builder.AddSystem(ConstantVectorSource(pack_poses(G)))
    meshcat = visualization.default_meshcat()
    with pytest.raises(ValueError, match=r"pose bus of 3 agents \(36 entries\).*size 24"):
        visualization.AddMeshcatTriads(
            builder=builder, pose_port=source.get_output_port(), num_agents=3, meshcat=meshcat
        )
    with pytest.raises(ValueError, match="publish_period"):
        visualization.MeshcatTriads(num_agents=2, meshcat=meshcat, publish_period=0.0)
    with pytest.raises(ValueError, match="num_agents"):
        visualization.MeshcatTriads(num_agents=True, meshcat=meshcat)
    visualization.AddMeshcatTriads(
        builder=builder, pose_port=source.get_output_port(), num_agents=2, meshcat=meshcat
    )
    simulator = Simulator(builder.Build())
    with pytest.raises(ValueError, match=r"poses\[1\] is not a rotation.*true pose bus"):
        simulator.AdvanceTo(0.1)


# -- CLI ---------------------------------------------------------------------------------------


def test_cli_run_meshcat_writes_the_animation(tmp_path, capsys):
    out = tmp_path / "run"
    html_path = tmp_path / "anim.html"
    argv = ["run", FIG1, "-o", str(out), "--horizon", "0.3", "--no-plots"]
    assert cli.main([*argv, "--meshcat", str(html_path)]) == 0
    assert str(html_path) in capsys.readouterr().out
    result = SimulationResult.load(out / "result.npz")
    tracks = animation_tracks(html_path.read_text(encoding="utf-8"))
    assert set(tracks) == {agent(i) for i in range(result.num_agents)}
    assert [k for k, _ in tracks[agent(0)][".position"]] == list(range(10))  # 0.3 s at 30 fps
