"""Meshcat replay of a tracking run: the arm's meshes, desired and actual end-effector paths.

Two ways to look at a run:

* :func:`export_html` writes a self-contained HTML file (three.js viewer, meshes and the
  animation inlined) that opens in a browser offline. No meshcat server runs: the scene
  is recorded by :class:`OfflineWindow`, which keeps meshcat's commands exactly as the
  server would and packs them the way ``Visualizer.static_html()`` does.
* :func:`serve` starts meshcat's local server and plays the same animation live
  (``pbsmc simulate --open``).

The arm is drawn by Pinocchio's ``MeshcatVisualizer``; the animation plays at real time
(``speed = 1``) or slower (``speed < 1``). The desired path is drawn green, the actual
path orange, with a sphere on the desired point. The camera (:func:`camera_view`) looks at
the arm from above a floor grid sized to it, with the whole arm, over the whole motion, in view.
"""

from __future__ import annotations

import itertools
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel

DESIRED_COLOR = 0x22AA22
ACTUAL_COLOR = 0xFF8800


def _meshcat() -> Any:
    try:
        with warnings.catch_warnings():  # meshcat's server module imports pyzmq's deprecated ioloop
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
            import meshcat.servers.zmqserver
    except ImportError as exc:  # pragma: no cover - meshcat is a dependency
        raise ImportError("visualization needs meshcat: pip install meshcat") from exc
    return meshcat


class OfflineWindow:
    """A meshcat window with no server: records the scene tree, renders static HTML.

    It implements the part of ``meshcat.visualizer.ViewerWindow`` that a
    ``meshcat.Visualizer`` uses (``send``, ``get_scene``), with the server's own scene
    semantics (``meshcat.servers.tree``) and command packing.
    """

    web_url = "offline (no server)"

    def __init__(self) -> None:
        _meshcat()
        from meshcat.servers.tree import SceneTree

        self._tree = SceneTree()

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``...)."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "set_object":
            node = find_node(self._tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            find_node(self._tree, path).transform = packed
        elif kind == "set_property":
            find_node(self._tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self._tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self._tree, path[:-1])
                if path[-1] in parent:
                    del parent[path[-1]]
            else:
                self._tree = SceneTree()

    def get_scene(self) -> str:
        """The recorded scene as one self-contained HTML page."""
        from meshcat.servers.tree import walk
        from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

        commands = []
        for node in walk(self._tree):
            for blob in ([node.object] if node.object is not None else []) + list(node.properties):
                commands.append(create_command(blob))
            if node.transform is not None:
                commands.append(create_command(node.transform))
            if node.animation is not None:
                commands.append(create_command(node.animation))
        script = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
        return (
            "<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>pbsmc_robot replay</title>"
            "<style>body{margin:0}#meshcat-pane{width:100vw;height:100vh;overflow:hidden}</style></head>"
            '<body><div id="meshcat-pane"></div>\n<script>\n'
            + script
            + '\n</script>\n<script>\nvar viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            + "".join(commands)
            + "\n</script></body></html>\n"
        )

    def get_image(self) -> None:
        """Not available offline (no browser is attached)."""
        raise NotImplementedError("an offline meshcat window has no browser to capture an image from")


def end_effector_positions(robot: RobotModel, q: np.ndarray, frame: str | None = None) -> np.ndarray:
    """World positions ``(N, 3)`` (m) of ``frame`` (default the arm's end effector) along ``q (N, nq)``."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[1] != robot.nq:
        raise DimensionError("q", ("N", robot.nq), q.shape)
    name = frame or robot.end_effector_frame()
    if not robot.model.existFrame(name):
        raise ParameterError(f"unknown frame {name!r} of {robot.name!r}")
    fid = robot.model.getFrameId(name)
    data = robot.model.createData()
    out = np.empty((q.shape[0], 3))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(robot.model, data, qi)
        out[i] = data.oMf[fid].translation
    return out


def _frame_times(t: np.ndarray, speed: float, fps: float) -> np.ndarray:
    if not (speed > 0 and speed <= 1.0):
        raise ParameterError(f"replay speed must be in (0, 1] (real time or slower), got {speed}")
    if not fps > 0:
        raise ParameterError(f"fps must be positive, got {fps}")
    duration = float(t[-1] - t[0])
    count = max(2, int(np.floor(duration / speed * fps)) + 1)
    return t[0] + np.arange(count) * speed / fps


CAMERA_DIRECTION = np.array([1.0, -1.0, 0.95]) / np.linalg.norm([1.0, -1.0, 0.95])
"""From the arm's centre towards the camera, world frame: front-right and above (34 degrees down)."""

CAMERA_FOV = 45.0
"""Vertical field of view of the replay's camera, degrees (meshcat's default is 75)."""

FLOOR_COLOR = 0x8A8A8A


@dataclass(frozen=True)
class CameraView:
    """Where the replay's camera is and what it looks at, in the world frame of the arm (z up, m).

    Attributes:
        target: The point looked at and orbited: the centre of the arm's bounding box and the floor.
        position: The camera, above the floor (``position[2] > floor_height``).
        fov: Vertical field of view, degrees.
        box: ``(lower, upper)`` corners of the bounding box of the arm (links' meshes over the
            replayed motion) and of the end-effector paths.
        floor: ``(x0, x1, y0, y1)`` of the floor grid; its lines are ``spacing`` apart and pass
            under the base.
        floor_height: z of the floor grid: 0 (the base's plane), or the lowest point of the box
            when the arm reaches below its base, so that the whole arm is above the floor.
        spacing: Distance between floor lines, m.
    """

    target: np.ndarray
    position: np.ndarray
    fov: float
    box: tuple[np.ndarray, np.ndarray]
    floor: tuple[float, float, float, float]
    floor_height: float
    spacing: float

    def depth(self, points: np.ndarray) -> np.ndarray:
        """Distance in front of the camera, along its axis, of world points ``(N, 3)``; m."""
        axis = (self.target - self.position) / np.linalg.norm(self.target - self.position)
        return (np.atleast_2d(points) - self.position) @ axis

    def floor_corners(self) -> np.ndarray:
        """The floor grid's four corners ``(4, 3)``."""
        x0, x1, y0, y1 = self.floor
        z = self.floor_height
        return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])


def arm_box(robot: RobotModel, q: np.ndarray, points: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box ``(lower, upper)`` (m, world frame) of the arm's visual meshes along ``q (N, nq)``.

    Up to 40 configurations of ``q`` are used; ``points`` ``(M, 3)`` (the end-effector paths) and
    the base's origin are included. A mesh without a bounding box counts as its origin plus 5 cm.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    model = robot.model
    data = model.createData()
    geometry = robot.visual_model()
    geometry_data = pin.GeometryData(geometry)
    local: list[np.ndarray] = []
    for obj in geometry.geometryObjects:
        try:
            obj.geometry.computeLocalAABB()
            lo, hi = np.asarray(obj.geometry.aabb_local.min_), np.asarray(obj.geometry.aabb_local.max_)
        except (AttributeError, RuntimeError):
            lo, hi = np.full(3, -0.05), np.full(3, 0.05)
        local.append(np.array(list(itertools.product(*zip(lo, hi, strict=True)))))  # the 8 corners
    found = [np.zeros((1, 3))] + ([] if points is None else [np.atleast_2d(points)])
    for qi in q[np.unique(np.linspace(0, q.shape[0] - 1, min(40, q.shape[0])).astype(int))]:
        pin.forwardKinematics(model, data, qi)
        pin.updateGeometryPlacements(model, data, geometry, geometry_data)
        for corners, placement in zip(local, geometry_data.oMg, strict=True):
            found.append(corners @ placement.rotation.T + placement.translation)
        found.append(np.array([oMi.translation for oMi in data.oMi]))
    every = np.vstack(found)
    return every.min(axis=0), every.max(axis=0)


def camera_view(box: tuple[np.ndarray, np.ndarray], aspect: float = 4.0 / 3.0) -> CameraView:
    """The replay's camera for an arm in ``box`` (:func:`arm_box`): from above the floor, on the arm.

    The floor grid covers the box's footprint with a margin, at z = 0 or under the box's lowest
    point. The camera looks from :data:`CAMERA_DIRECTION` at the centre of the box and the floor
    together, close enough for both to fill about 90% of a :data:`CAMERA_FOV`-degree view in a
    window ``aspect`` times as wide as high. Everything drawn is then in front of the camera: a
    line that passes behind it is not drawn by some WebGL renderers (headless Chromium's among
    them), which with meshcat's own 20 m grid left only the grid's far edge, above the arm.
    """
    lower, upper = (np.asarray(b, dtype=float) for b in box)
    size = max(0.2, float(np.linalg.norm(upper - lower)))
    # Floor: the footprint and a margin, lines under the base at a 1-2-5 spacing (8 to 20 squares across).
    margin = 0.1 * size
    width = float(np.max(upper[:2] - lower[:2])) + 2 * margin
    decade = 10.0 ** math.floor(math.log10(width / 20))
    spacing = next(m * decade for m in (1.0, 2.0, 5.0, 10.0) if m * decade >= width / 20)
    x0, y0 = (np.floor((lower[:2] - margin) / spacing) * spacing).tolist()
    x1, y1 = (np.ceil((upper[:2] + margin) / spacing) * spacing).tolist()
    height = min(0.0, float(lower[2]))
    floor = (float(x0), float(x1), float(y0), float(y1))
    # The view: the box and the floor, centred, from u (towards the camera); right and up on the screen.
    floor_corners = np.array([[x, y, height] for x in (x0, x1) for y in (y0, y1)])
    scene = np.vstack([np.array(list(itertools.product(*zip(lower, upper, strict=True)))), floor_corners])
    target = 0.5 * (scene.min(axis=0) + scene.max(axis=0))
    u = CAMERA_DIRECTION
    right = np.cross(-u, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -u)
    rel = scene - target
    along, across, high = rel @ u, np.abs(rel @ right), np.abs(rel @ up)
    tan_v = 0.92 * math.tan(math.radians(CAMERA_FOV) / 2)
    distance = float(np.max(along + np.maximum(across / (tan_v * aspect), high / tan_v)))
    return CameraView(target, target + distance * u, CAMERA_FOV, (lower, upper), floor, height, float(spacing))


def _floor_lines(view: CameraView) -> np.ndarray:
    """Segments ``(3, 2 m)`` of the floor grid of ``view`` (meshcat's LineSegments layout)."""
    x0, x1, y0, y1 = view.floor
    s = view.spacing
    xs = np.arange(round(x0 / s), round(x1 / s) + 1) * s
    ys = np.arange(round(y0 / s), round(y1 / s) + 1) * s
    segments = [((x, y0), (x, y1)) for x in xs] + [((x0, y), (x1, y)) for y in ys]
    return np.array([[a[0], a[1], view.floor_height] for pair in segments for a in pair]).T


def _frame_camera(viewer: Any, view: CameraView) -> None:
    """Point meshcat's orbit camera at ``view.target`` from ``view.position``; draw the floor grid.

    meshcat's orbit camera always looks at (and turns about) the scene's origin, so the scene is
    drawn shifted by ``-target``: the arm and its paths (``/meshcat``), the floor (``/Grid``,
    replaced by a grid sized to the arm) and the world axes (``/Axes``) alike. What is seen is
    the arm in its world frame, looked at from ``view.position``.
    """
    mc = _meshcat()
    shift = pin.SE3(np.eye(3), -view.target).homogeneous
    for path in ("/meshcat", "/Grid", "/Axes"):
        viewer[path].set_transform(shift)
    viewer["/Grid"].set_object(
        mc.geometry.LineSegments(
            mc.geometry.PointsGeometry(_floor_lines(view)), mc.geometry.LineBasicMaterial(color=FLOOR_COLOR)
        )
    )
    offset = view.position - view.target
    camera = viewer["/Cameras/default/rotated/<object>"]
    # three.js axes under /Cameras/default/rotated: x, y up, z = -world y.
    camera.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    camera.set_property("fov", view.fov)


def _build_scene(
    viewer: Any,
    robot: RobotModel,
    t: np.ndarray,
    q: np.ndarray,
    q_desired: np.ndarray | None,
    frame: str | None,
    speed: float,
    fps: float,
) -> int:
    mc = _meshcat()
    from pinocchio.visualize import MeshcatVisualizer

    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape != (t.shape[0], robot.nq):
        raise DimensionError("q", (t.shape[0], robot.nq), q.shape)
    viz = MeshcatVisualizer(robot.model, None, robot.visual_model())
    viz.initViewer(viewer=viewer)
    viz.loadViewerModel(rootNodeName=robot.name)
    viz.display(q[0])
    paths: list[tuple[str, np.ndarray, int]] = [("actual", end_effector_positions(robot, q, frame), ACTUAL_COLOR)]
    if q_desired is not None:
        paths.insert(0, ("desired", end_effector_positions(robot, q_desired, frame), DESIRED_COLOR))
    for name, points, color in paths:
        viewer[f"paths/{name}"].set_object(
            mc.geometry.Line(
                mc.geometry.PointsGeometry(points.T), mc.geometry.LineBasicMaterial(color=color, linewidth=3)
            )
        )
    target = paths[0][1]
    motion = q if q_desired is None else np.vstack([q, q_desired])
    _frame_camera(viewer, camera_view(arm_box(robot, motion, np.vstack([p for _, p, _ in paths]))))
    viewer["paths/target"].set_object(mc.geometry.Sphere(0.02), mc.geometry.MeshLambertMaterial(color=paths[0][2]))
    viewer["paths/target"].set_transform(pin.SE3(np.eye(3), target[0]).homogeneous)

    frames = _frame_times(t, speed, fps)
    index = np.clip(np.searchsorted(t, frames, side="right") - 1, 0, t.shape[0] - 1)
    animation = mc.animation.Animation(default_framerate=fps)
    for k, i in enumerate(index):
        with animation.at_frame(viewer, k) as frame_viewer:
            viz.viewer = frame_viewer
            viz.display(q[i])
            frame_viewer["paths/target"].set_transform(pin.SE3(np.eye(3), target[i]).homogeneous)
    viz.viewer = viewer
    viewer.set_animation(animation, play=True, repetitions=1000)
    return len(frames)


def export_html(
    robot: RobotModel,
    result: Any,
    path: str | os.PathLike[str],
    *,
    speed: float = 1.0,
    fps: float = 25.0,
    frame: str | None = None,
) -> Path:
    """Write a self-contained, offline HTML replay of ``result`` (no server needed).

    Args:
        robot: The arm that was simulated (its meshes are drawn).
        result: A simulation result with ``t (N,)``, ``q (N, nq)`` and optionally
            ``q_d (N, nq)`` (e.g. :class:`pbsmc_robot.simulation.result.SimulationResult`).
        path: Output ``.html`` file.
        speed: Replay speed, 1 = real time, < 1 slower.
        fps: Animation frame rate.
        frame: End-effector frame (default :meth:`RobotModel.end_effector_frame`).

    Returns:
        The path written.
    """
    mc = _meshcat()
    window = OfflineWindow()
    viewer = mc.Visualizer(window=window)
    _build_scene(viewer, robot, result.t, result.q, getattr(result, "q_d", None), frame, speed, fps)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(window.get_scene(), encoding="utf-8")
    return out


def serve(
    robot: RobotModel,
    result: Any,
    *,
    open_browser: bool = False,
    speed: float = 1.0,
    fps: float = 25.0,
    frame: str | None = None,
    zmq_url: str | None = None,
) -> Any:
    """Replay ``result`` in a live meshcat viewer (a local server on 127.0.0.1).

    Returns:
        The ``meshcat.Visualizer``; its ``url()`` is the page to open.
    """
    mc = _meshcat()
    viewer = mc.Visualizer(zmq_url=zmq_url)
    _build_scene(viewer, robot, result.t, result.q, getattr(result, "q_d", None), frame, speed, fps)
    if open_browser:
        viewer.open()
    return viewer


def replay_samples(
    t: Sequence[float], q: Sequence[Sequence[float]], q_d: Sequence[Sequence[float]] | None = None
) -> Any:
    """A minimal result-like object for :func:`export_html` from raw arrays."""
    from types import SimpleNamespace

    return SimpleNamespace(
        t=np.asarray(t, float), q=np.asarray(q, float), q_d=None if q_d is None else np.asarray(q_d, float)
    )
