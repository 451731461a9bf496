"""3-D views of the agents in Drake's Meshcat: offline HTML animations and a live drawer.

Each agent ``i`` is drawn as an RGB triad of its body frame ``F_i`` (x red, y green, z blue:
three cylinders, since Meshcat has no triad primitive), a small sphere in the agent's colour at
its origin and, in the offline animation, a thin line trail of its positions ``T_i(t)``. The
triad of agent i is placed at ``X_WBi = G_i = [[R_i, T_i], [0, 1]]`` (docs/conventions.md).

- :func:`animate_result` turns a :class:`~drake_consensus.results.SimulationResult` into a
  self-contained HTML page (``Meshcat.StaticHtml()``: three.js and the recorded animation are
  embedded; it opens in a browser without a server or internet).
- :class:`MeshcatTriads` / :func:`AddMeshcatTriads` draw the pose bus of a running diagram
  (for notebooks; record it with ``meshcat.StartRecording()`` to replay or export it).

Meshcat paths: everything lives under ``/drake/drake_consensus/`` (``agents/<i>`` and
``trails/<i>`` for the animation, ``live/agents/<i>`` for the live drawer).

Recording times. Meshcat maps a ``time_in_recording`` t to the frame ``floor(t * fps)``, and
``floor(k / fps * fps)`` is ``k - 1`` for many k in floating point (k = 123 at 30 fps), which
would overwrite frame k - 1 and leave frame k empty. Both drawers therefore record the pose of
time t at ``t + 0.5 / fps``: the nearest frame, exactly frame k for t = k / fps.
"""

from __future__ import annotations

import html as html_text
import logging
import operator
import pathlib

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, MeshcatAnimation, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from ._checks import as_float_array, check_poses, check_positive
from .layout import POSE_SIZE, unpack_poses
from .lie import so3_exp, so3_log

__all__ = [
    "AGENT_COLOURS",
    "ROOT_PATH",
    "AddMeshcatTriads",
    "MeshcatTriads",
    "animate_result",
    "default_meshcat",
    "frame_poses",
    "quiet_meshcat",
]

ROOT_PATH = "drake_consensus"
"""Meshcat path (relative to ``/drake``) under which this module draws."""

AGENT_COLOURS = (
    (0.122, 0.467, 0.706),
    (1.000, 0.498, 0.055),
    (0.173, 0.627, 0.173),
    (0.839, 0.153, 0.157),
    (0.580, 0.404, 0.741),
    (0.549, 0.337, 0.294),
    (0.890, 0.467, 0.761),
    (0.498, 0.498, 0.498),
    (0.737, 0.741, 0.133),
    (0.090, 0.745, 0.812),
)
"""Colours of the agents' spheres and trails (matplotlib's tab10, cycled), RGB in [0, 1]."""

_AXES = (
    # axis name, rotation taking the cylinder's z axis onto the triad axis, colour
    ("x", RotationMatrix.MakeYRotation(np.pi / 2), (1.0, 0.0, 0.0)),
    ("y", RotationMatrix.MakeXRotation(-np.pi / 2), (0.0, 1.0, 0.0)),
    ("z", RotationMatrix(), (0.0, 0.0, 1.0)),
)

_DEFAULT_MESHCAT: Meshcat | None = None


def default_meshcat() -> Meshcat:
    """The module's shared :class:`pydrake.geometry.Meshcat` instance, created on first use.

    ``Meshcat()`` starts an in-process web server on the first free port from 7000; sharing one
    instance keeps repeated calls (and test suites) from opening a new port each time. The
    server lives as long as the Python process.
    """
    global _DEFAULT_MESHCAT
    if _DEFAULT_MESHCAT is None:
        _DEFAULT_MESHCAT = quiet_meshcat()
    return _DEFAULT_MESHCAT


def quiet_meshcat(*args, **kwargs) -> Meshcat:
    """``Meshcat(*args, **kwargs)`` without its "listening for connections" log line.

    The offline animation needs a Meshcat instance but no browser connection, so the server's
    address is not news; Drake logs through Python's ``logging`` logger ``"drake"``, whose level
    is raised to WARNING for the constructor only.
    """
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(level, logging.WARNING))
    try:
        return Meshcat(*args, **kwargs)
    finally:
        logger.setLevel(level)


def _colour(i: int, alpha: float = 1.0) -> Rgba:
    r, g, b = AGENT_COLOURS[i % len(AGENT_COLOURS)]
    return Rgba(r, g, b, alpha)


def _add_agent_geometry(meshcat, path: str, index: int, length: float) -> None:
    """Triad (cylinders of radius ``length / 20``) and sphere (radius ``length / 8``) at path."""
    radius = length / 20.0
    for axis, R, (r, g, b) in _AXES:
        child = f"{path}/triad/{axis}"
        meshcat.SetObject(child, Cylinder(radius, length), Rgba(r, g, b, 1.0))
        meshcat.SetTransform(child, RigidTransform(R, R.multiply([0.0, 0.0, length / 2.0])))
    meshcat.SetObject(f"{path}/body", Sphere(length / 8.0), _colour(index))


def _rigid_transform(G: np.ndarray) -> RigidTransform:
    """``X_WB`` from a validated homogeneous matrix (RotationMatrix does not validate)."""
    return RigidTransform(RotationMatrix(G[:3, :3]), G[:3, 3])


def _check_fps(frames_per_second) -> float:
    fps = check_positive(frames_per_second, "frames_per_second")
    return fps


def _recording_time(t, fps: float):
    """The ``time_in_recording`` that lands on the frame nearest to ``t`` (module docstring)."""
    return t + 0.5 / fps


def _result_trajectory(result, show_formation_coordinates: bool) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``times (m,)`` and the poses to draw ``(m, n, 4, 4)`` of a result."""
    if not hasattr(result, "times") or not hasattr(result, "poses"):
        raise ValueError(
            f"result must be a drake_consensus.results.SimulationResult (with times and poses), "
            f"got {type(result).__name__}"
        )
    times = as_float_array(result.times, "result.times").reshape(-1)
    poses = np.asarray(result.poses)
    if times.size == 0:
        raise ValueError("result is empty: result.times has no samples, nothing to animate")
    if poses.ndim != 4 or poses.shape[0] != times.size or poses.shape[2:] != (4, 4):
        raise ValueError(
            f"result.poses must have shape (len(times), n, 4, 4) = ({times.size}, n, 4, 4), "
            f"got {poses.shape}"
        )
    if poses.shape[1] == 0:
        raise ValueError("result is empty: result.poses has no agents (n = 0), nothing to animate")
    steps = np.diff(times)
    if np.any(steps < 0):
        k = int(np.argmax(steps < 0))
        raise ValueError(
            f"result.times must be non-decreasing, but times[{k + 1}] = {times[k + 1]!r} < "
            f"times[{k}] = {times[k]!r}"
        )
    try:
        poses = check_poses(poses, "result.poses")
    except ValueError as error:
        raise ValueError(
            f"{error}; only true poses in SE(3) can be animated (noisy measured poses are not "
            f"rotations: pass result.poses, not result.measured_poses)"
        ) from None
    if show_formation_coordinates and getattr(result, "formation", None) is not None:
        formation = check_poses(result.formation, "result.formation")
        # G~_i = G_i G_i*^-1 with G*^-1 = [[R*^T, -R*^T T*], [0, 1]].
        inverse = np.zeros_like(formation)
        Rt = np.swapaxes(formation[:, :3, :3], -1, -2)
        inverse[:, :3, :3] = Rt
        inverse[:, :3, 3] = -np.einsum("nij,nj->ni", Rt, formation[:, :3, 3])
        inverse[:, 3, 3] = 1.0
        poses = poses @ inverse
    return times, poses


def frame_poses(times, poses, frames_per_second: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses at the animation frames ``t_k = times[0] + k / fps``, ``k = 0..floor(D fps)``.

    ``D = times[-1] - times[0]`` is the recorded duration, so there are ``floor(D fps) + 1``
    frames. Between two samples ``a``, ``b`` the pose is interpolated on SE(3) piecewise:
    ``R = R_a exp(s log(R_a^T R_b))`` (the geodesic) and ``T = (1 - s) T_a + s T_b`` with
    ``s = (t - t_a) / (t_b - t_a)``; at a repeated sample time the later sample wins.

    Args:
        times: ``(m,)`` non-decreasing sample times [s].
        poses: ``(m, n, 4, 4)`` poses in SE(3) (not validated here).
        frames_per_second: animation rate [1/s].

    Returns:
        ``frame_times (K,)`` [s] and ``frame_poses (K, n, 4, 4)``.
    """
    fps = _check_fps(frames_per_second)
    times = np.asarray(times, dtype=float)
    poses = np.asarray(poses, dtype=float)
    duration = times[-1] - times[0]
    count = int(np.floor(duration * fps + 1e-9)) + 1
    frame_times = times[0] + np.arange(count) / fps
    if times.size == 1:
        return frame_times, np.repeat(poses[:1], count, axis=0)
    a = np.clip(np.searchsorted(times, frame_times, side="right") - 1, 0, times.size - 2)
    dt = times[a + 1] - times[a]
    s = np.where(dt > 0, (frame_times - times[a]) / np.where(dt > 0, dt, 1.0), 1.0)
    s = np.clip(s, 0.0, 1.0)[:, None]
    Ga, Gb = poses[a], poses[a + 1]
    Ra = Ga[..., :3, :3]
    relative = so3_log(np.swapaxes(Ra, -1, -2) @ Gb[..., :3, :3], check=False)
    out = np.zeros_like(Ga)
    out[..., :3, :3] = Ra @ so3_exp(s[..., None] * relative)
    out[..., :3, 3] = (1.0 - s[..., None]) * Ga[..., :3, 3] + s[..., None] * Gb[..., :3, 3]
    out[..., 3, 3] = 1.0
    return frame_times, out


def _scene_size(positions: np.ndarray) -> float:
    """Diagonal of the bounding box of all positions [m]; 1 m when they are all one point."""
    size = float(np.linalg.norm(positions.max(axis=0) - positions.min(axis=0)))
    return size if size > 1e-9 else 1.0


def animate_result(
    result,
    path=None,
    *,
    meshcat: Meshcat | None = None,
    triad_length: float = 0.2,
    frames_per_second: float = 30,
    show_formation_coordinates: bool = False,
) -> str:
    """Record the agents' motion as a Meshcat animation and return it as self-contained HTML.

    Draws agent i as an RGB triad of ``F_i`` at ``X_WBi = G_i(t)`` with a sphere at its origin
    and a line trail of ``T_i(t)`` over the whole run, records ``floor(D fps) + 1`` frames
    (``D`` the duration of the result, poses interpolated by :func:`frame_poses`; the animation
    clock starts at ``result.times[0]``), publishes the recording and returns
    ``meshcat.StaticHtml()``. The camera looks at the centroid of all positions.

    Args:
        result: a :class:`~drake_consensus.results.SimulationResult`; its true ``poses`` are
            drawn (they must be in SE(3); ``measured_poses`` are never used).
        path: if given, the HTML is also written there (UTF-8); parent folders are created.
        meshcat: the Meshcat to draw into; default :func:`default_meshcat` (one shared server).
            Its ``/drake/drake_consensus`` subtree and its recording are replaced.
        triad_length: axis length as a fraction of the scene size (the diagonal of the
            bounding box of all positions over time; 1 m if all agents sit at one point).
        frames_per_second: animation rate.
        show_formation_coordinates: draw the formation coordinates ``G~_i = G_i G_i*^-1``
            (these reach consensus when the formation is reached) instead of ``G_i``; without
            a formation they are the poses.

    Returns:
        The HTML page as a string.

    Raises:
        ValueError: empty result, non-monotone times, poses that are not in SE(3), a
            non-positive ``triad_length`` or ``frames_per_second``.
    """
    fraction = check_positive(triad_length, "triad_length")
    fps = _check_fps(frames_per_second)
    times, poses = _result_trajectory(result, bool(show_formation_coordinates))
    frame_times, frames = frame_poses(times, poses, fps)
    m, n = poses.shape[:2]
    positions = poses[..., :3, 3]
    size = _scene_size(positions.reshape(-1, 3))
    length = fraction * size

    mc = default_meshcat() if meshcat is None else meshcat
    mc.Delete(ROOT_PATH)
    mc.DeleteRecording()
    agent_paths = [f"{ROOT_PATH}/agents/{i}" for i in range(n)]
    for i, agent in enumerate(agent_paths):
        _add_agent_geometry(mc, agent, i, length)
        mc.SetTransform(agent, _rigid_transform(frames[0, i]))
        if m > 1:
            mc.SetLine(
                f"{ROOT_PATH}/trails/{i}",
                np.asfortranarray(positions[:, i].T),
                2.0,
                _colour(i, 0.7),
            )
    low, high = positions.reshape(-1, 3).min(axis=0), positions.reshape(-1, 3).max(axis=0)
    centre = 0.5 * (low + high)
    # The bounding box of the whole motion fills most of the view (three.js' default 75 degree
    # field of view): the camera at 0.9 box diagonals from its centre, from the front right.
    direction = np.array([0.55, -0.7, 0.45]) / np.linalg.norm([0.55, -0.7, 0.45])
    mc.SetCameraPose(centre + 0.9 * size * direction, centre)

    mc.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    try:
        for k in range(frame_times.size):
            t = _recording_time(k / fps, fps)
            for i, agent in enumerate(agent_paths):
                mc.SetTransform(agent, _rigid_transform(frames[k, i]), time_in_recording=t)
    finally:
        mc.StopRecording()
    recording = mc.get_mutable_recording()
    recording.set_autoplay(True)  # the page opens at t = 0 and plays, again and again
    recording.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
    mc.PublishRecording()
    html = _with_overlay(mc.StaticHtml(), float(times[0]), n)
    if path is not None:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(html, encoding="utf-8")
    return html


_OVERLAY = """
<div id="drake-consensus-overlay" style="position: fixed; left: 12px; top: 12px; z-index: 10;
  font: 14px sans-serif; background: rgba(255, 255, 255, 0.85); padding: 8px 10px;
  border-radius: 4px; pointer-events: none">
  <div id="drake-consensus-clock" style="font-weight: bold">t = {start:.2f} s</div>
  <div style="margin: 4px 0 2px 0">sphere colour: agent; triad x, y, z: red, green, blue</div>
  {legend}
</div>
<script>
  (function () {{
    const clock = document.getElementById("drake-consensus-clock");
    setInterval(function () {{
      const time = (typeof viewer !== "undefined" && viewer.animator) ? viewer.animator.time : 0;
      clock.textContent = "t = " + ({start!r} + time).toFixed(2) + " s";
    }}, 50);
  }})();
</script>
"""


def _with_overlay(page: str, start: float, n: int) -> str:
    """``page`` with a fixed box showing the animation's time and which colour is which agent."""
    items = []
    for i in range(n):
        r, g, b = (round(255 * c) for c in AGENT_COLOURS[i % len(AGENT_COLOURS)])
        items.append(
            f'<span style="white-space: nowrap; margin-right: 8px"><span style="display: '
            f"inline-block; width: 10px; height: 10px; border-radius: 5px; background: "
            f'rgb({r}, {g}, {b})"></span> {html_text.escape(f"agent {i + 1}")}</span>'
        )
    overlay = _OVERLAY.format(start=start, legend=" ".join(items))
    index = page.rfind("</body>")
    return page[:index] + overlay + page[index:] if index >= 0 else page + overlay


class MeshcatTriads(LeafSystem):
    """Draws the pose bus as RGB triads in Meshcat at a fixed period (a publish-only system).

    .. pydrake_system::

        name: MeshcatTriads
        input_ports:
        - poses

    - ``poses`` (12 n): the true pose bus ``[R_i.ravel(), T_i]`` of all agents
      (:func:`drake_consensus.layout.pack_poses` order).

    Every ``publish_period`` seconds (from t = 0) and on forced publishes, agent i's triad and
    sphere at ``/drake/drake_consensus/live/agents/<i>`` are moved to ``X_WBi = G_i``, with
    ``time_in_recording = t + 0.5 / fps`` (the recording's frame nearest to t), so that a
    ``meshcat.StartRecording()`` around the simulation records one frame per publish. A bus
    whose rotation blocks are not rotations (e.g. noisy measured poses) raises ValueError out
    of ``Simulator.AdvanceTo``. The system has no state and no outputs.
    """

    def __init__(
        self,
        *,
        num_agents: int,
        meshcat,
        publish_period: float = 1 / 30,
        triad_length: float = 0.2,
    ):
        """``triad_length`` is the axis length [m]; the sphere has radius ``triad_length / 8``."""
        super().__init__()
        n = _check_num_agents(num_agents)
        period = check_positive(publish_period, "publish_period")
        length = check_positive(triad_length, "triad_length")
        if meshcat is None:
            raise ValueError("meshcat must be a pydrake.geometry.Meshcat, got None")
        self._num_agents = n
        self._meshcat = meshcat
        self._paths = [f"{ROOT_PATH}/live/agents/{i}" for i in range(n)]
        self._poses_port = self.DeclareVectorInputPort(name="poses", size=POSE_SIZE * n)
        meshcat.Delete(f"{ROOT_PATH}/live")
        for i, agent in enumerate(self._paths):
            _add_agent_geometry(meshcat, agent, i, length)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._Draw)
        self.DeclareForcedPublishEvent(self._Draw)

    @property
    def num_agents(self) -> int:
        return self._num_agents

    def _Draw(self, context) -> None:
        G = unpack_poses(self._poses_port.Eval(context), self._num_agents)
        try:
            G = check_poses(G, "poses")
        except ValueError as error:
            raise ValueError(
                f"{self.get_name()}: the {error}; connect the true pose bus (noisy measured "
                f"poses are not rotations)"
            ) from None
        fps = self._meshcat.get_mutable_recording().frames_per_second()
        t = _recording_time(context.get_time(), fps)
        for i, agent in enumerate(self._paths):
            self._meshcat.SetTransform(agent, _rigid_transform(G[i]), time_in_recording=t)


def _check_num_agents(value) -> int:
    """A positive integer (not a bool)."""
    try:
        n = None if isinstance(value, bool | np.bool_) else operator.index(value)
    except TypeError:
        n = None
    if n is None or n < 1:
        raise ValueError(f"num_agents must be a positive integer, got {value!r}")
    return int(n)


def AddMeshcatTriads(
    *,
    builder,
    pose_port,
    num_agents: int,
    meshcat,
    publish_period: float = 1 / 30,
    triad_length: float = 0.2,
    name: str = "meshcat_triads",
) -> MeshcatTriads:
    """Add a :class:`MeshcatTriads` drawer fed by ``pose_port`` (the 12 n pose bus).

    Args:
        builder: the DiagramBuilder.
        pose_port: an output port of size ``12 num_agents`` (e.g. ``builders.AddPoseBus(...)
            .get_output_port()``), the true poses.
        num_agents: n.
        meshcat: the :class:`pydrake.geometry.Meshcat` to draw into (e.g.
            :func:`default_meshcat` or ``pydrake.geometry.StartMeshcat()`` in a notebook).
        publish_period: drawing period [s].
        triad_length: axis length [m].
        name: the system's name.

    Returns:
        The added system.
    """
    n = _check_num_agents(num_agents)
    if pose_port.size() != POSE_SIZE * n:
        raise ValueError(
            f"pose_port must be the pose bus of {n} agents ({POSE_SIZE * n} entries), "
            f"got a port of size {pose_port.size()}"
        )
    system = builder.AddSystem(
        MeshcatTriads(
            num_agents=n,
            meshcat=meshcat,
            publish_period=publish_period,
            triad_length=triad_length,
        )
    )
    system.set_name(name)
    builder.Connect(pose_port, system.get_input_port())
    return system
