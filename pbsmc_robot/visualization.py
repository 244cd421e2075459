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
path orange, with a sphere on the desired point.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel

DESIRED_COLOR = 0x22AA22
ACTUAL_COLOR = 0xFF8800


def _meshcat() -> Any:  # noqa: ANN401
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

    def send(self, command: Any) -> None:  # noqa: ANN401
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


def _frame_camera(viewer: Any, points: np.ndarray) -> None:  # noqa: ANN401
    """Aim meshcat's orbit camera at the scene's points (m, world frame) from the front-right."""
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = max(0.25, float(np.linalg.norm(points - center, axis=1).max()))
    viewer["/Cameras/default"].set_transform(pin.SE3(np.eye(3), center).homogeneous)
    # three.js axes under /Cameras/default/rotated: x, y up, z = -world y.
    distance = 2.8 * radius
    position = [0.75 * distance, 0.55 * distance, 0.75 * distance]
    viewer["/Cameras/default/rotated/<object>"].set_property("position", position)


def _build_scene(
    viewer: Any,  # noqa: ANN401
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
    _frame_camera(viewer, np.vstack([points for _, points, _ in paths] + [np.zeros((1, 3))]))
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
    result: Any,  # noqa: ANN401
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
            ``q_d (N, nq)`` (e.g. :class:`pbsmc_robot.simulation.SimulationResult`).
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
    result: Any,  # noqa: ANN401
    *,
    open_browser: bool = False,
    speed: float = 1.0,
    fps: float = 25.0,
    frame: str | None = None,
    zmq_url: str | None = None,
) -> Any:  # noqa: ANN401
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
) -> Any:  # noqa: ANN401
    """A minimal result-like object for :func:`export_html` from raw arrays."""
    from types import SimpleNamespace

    return SimpleNamespace(
        t=np.asarray(t, float), q=np.asarray(q, float), q_d=None if q_d is None else np.asarray(q_d, float)
    )
