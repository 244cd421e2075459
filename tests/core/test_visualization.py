"""Offline meshcat export: a self-contained HTML replay that shows the robot in headless Chromium."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot import visualization
from pbsmc_robot.exceptions import ModelError, ParameterError
from pbsmc_robot.visualization import OfflineWindow, end_effector_positions, export_html, replay_samples

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def circle_samples(duration: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    traj = pr.PlanarCircleTrajectory()
    t = np.linspace(0.0, duration, 201)
    q_d = np.array([traj(ti)[0] for ti in t])
    return t, q_d + 0.05 * np.sin(3 * t)[:, None], q_d


def screenshot(html: Path, png: Path, tmp_path: Path) -> np.ndarray:
    assert CHROMIUM is not None
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=800,600", "--virtual-time-budget=4000", f"--screenshot={png}", html.as_uri(),
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    import matplotlib.image

    return matplotlib.image.imread(str(png))[..., :3]


def grid_rows(image: np.ndarray) -> np.ndarray:
    """Rows of the screenshot with grey floor-grid pixels (r = g = b, light; the sky is blue)."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    grey = (np.abs(r - g) < 0.06) & (np.abs(g - b) < 0.06) & (r > 0.45)
    return np.flatnonzero(grey.sum(axis=1) >= 3)


def orange_mask(image: np.ndarray) -> np.ndarray:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 0.6) & (g > 0.25) & (g < 0.6) & (b < 0.25)


def orange_fraction(image: np.ndarray) -> float:
    return float(orange_mask(image).mean())


def test_export_is_self_contained(tmp_path: Path) -> None:
    t, q, q_d = circle_samples()
    out = export_html(
        load_arm("planar"), replay_samples(t.tolist(), q.tolist(), q_d.tolist()), tmp_path / "replay.html"
    )
    text = out.read_text()
    assert "MeshCat.Viewer" in text and "handle_command" in text
    assert "http://" not in text.split("<script>")[0] and "<script src" not in text  # nothing fetched


def test_end_effector_positions_follow_the_paper_circle() -> None:
    t, _, q_d = circle_samples()
    points = end_effector_positions(load_arm("planar"), q_d)
    np.testing.assert_allclose(points[:, 0], 1 + 0.5 * np.cos(t), atol=1e-9)
    np.testing.assert_allclose(points[:, 1], 0.5 * np.sin(t), atol=1e-9)


def test_bad_replays(tmp_path: Path) -> None:
    t, q, q_d = circle_samples()
    with pytest.raises(ParameterError, match="real time or slower"):
        export_html(
            load_arm("planar"), replay_samples(t.tolist(), q.tolist(), q_d.tolist()), tmp_path / "x.html", speed=2.0
        )
    with pytest.raises(ModelError, match="no visual geometry"):
        export_html(
            pr.RobotModel.from_pinocchio(load_arm("planar").model),
            replay_samples(t.tolist(), q.tolist()),
            tmp_path / "y.html",
        )


@pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not installed (Debian package 'chromium'; .ci/run installs it)"
)
def test_headless_browser_shows_the_robot(tmp_path: Path) -> None:
    t, q, q_d = circle_samples()
    html = export_html(
        load_arm("planar"), replay_samples(t.tolist(), q.tolist(), q_d.tolist()), tmp_path / "replay.html"
    )
    image = screenshot(html, tmp_path / "shot.png", tmp_path)
    # Link 2 is orange (0.9, 0.5, 0.1) in urdf/planar_2dof.urdf; meshcat's background and grid
    # have no such pixel, as the empty scene (the control) shows.
    empty = tmp_path / "empty.html"
    empty.write_text(OfflineWindow().get_scene())
    control = screenshot(empty, tmp_path / "empty.png", tmp_path)
    assert orange_fraction(control) == 0.0
    assert orange_fraction(image) > 0.002, f"no orange link in the screenshot ({orange_fraction(image):.4%} of pixels)"
    # The floor is drawn under the arm, down to the lower part of the view: with meshcat's own
    # 20 m grid the renderer dropped every line that passes behind the camera, and only the
    # grid's far edge showed, above the arm.
    rows = grid_rows(image)
    links = np.flatnonzero(orange_mask(image).any(axis=1))
    assert rows.size and rows.max() > links.max() + 20 and rows.max() > 0.6 * image.shape[0], (rows, links)


class RecordingWindow(OfflineWindow):
    """An offline window that also keeps meshcat's command objects, to read the scene back."""

    def __init__(self) -> None:
        super().__init__()
        self.commands: list = []

    def send(self, command) -> None:
        self.commands.append(command)
        super().send(command)


def recorded_scene(robot: pr.RobotModel, t: np.ndarray, q: np.ndarray, tmp_path: Path,
                   monkeypatch: pytest.MonkeyPatch) -> dict:  # fmt: skip
    """Camera, look-at point and floor of an exported replay, in the arm's world frame (z up, m).

    Read from the commands sent to meshcat: the camera's position under
    /Cameras/default/rotated (three.js axes: x, y up, z = -world y), the transforms of
    /Cameras/default, of /meshcat (the arm) and of /Grid; meshcat's orbit camera looks at the
    scene's origin. Without a floor object the floor is meshcat's default grid (20 m, z = 0).
    """
    windows: list[RecordingWindow] = []

    def window() -> RecordingWindow:
        windows.append(RecordingWindow())
        return windows[-1]

    monkeypatch.setattr(visualization, "OfflineWindow", window)
    export_html(robot, replay_samples(t.tolist(), q.tolist(), q.tolist()), tmp_path / "replay.html")
    transforms = {"/Cameras/default": np.eye(4), "/meshcat": np.eye(4), "/Grid": np.eye(4)}
    camera, fov, floor = np.array([3.0, 1.0, 0.0]), 75.0, None
    for c in windows[0].commands:
        path = c.path.lower() if hasattr(c, "path") else ""
        if type(c).__name__ == "SetTransform" and path in transforms:
            transforms[path] = np.asarray(c.matrix, dtype=float)
        elif type(c).__name__ == "SetProperty" and path == "/Cameras/default/rotated/<object>":
            if c.key == "position":
                camera = np.asarray(c.value, dtype=float)
            elif c.key == "fov":
                fov = float(c.value)
        elif type(c).__name__ == "SetObject" and path == "/Grid":
            floor = np.asarray(c.object.geometry.position, dtype=float).T
    if floor is None:
        floor = np.array([[x, y, 0.0] for x in (-10.0, 10.0) for y in (-10.0, 10.0)])

    def world(T: np.ndarray, points: np.ndarray) -> np.ndarray:  # scene frame of T -> the arm's world frame
        viewer = points @ T[:3, :3].T + T[:3, 3]
        arm = transforms["/meshcat"]
        return (viewer - arm[:3, 3]) @ arm[:3, :3]

    x, y, z = camera
    return {
        "camera": world(transforms["/Cameras/default"], np.array([[x, -z, y]]))[0],
        "target": world(np.eye(4), np.zeros((1, 3)))[0],
        "fov": fov,
        "floor": world(transforms["/Grid"], floor),
    }


def frame_positions(robot: pr.RobotModel, q: np.ndarray) -> np.ndarray:
    data = robot.model.createData()
    points = []
    for qi in q:
        pin.framesForwardKinematics(robot.model, data, qi)
        points += [oMf.translation.copy() for oMf in data.oMf[1:]]
    return np.array(points)


@pytest.mark.parametrize("name", ["planar", "ur5"])
def test_camera_looks_at_the_arm_from_above_its_floor(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The replay's default view: from above the floor, at the arm, the arm and the floor in front and in view."""
    robot = load_arm(name)
    t = np.linspace(0.0, 2.0, 41)
    if name == "planar":
        _, q, _ = circle_samples()
        t = np.linspace(0.0, 2.0, q.shape[0])
    else:  # the UR5's wrist dips below its base's plane
        q = np.array([robot.neutral() + 0.4 * np.sin(ti) * np.ones(robot.nq) for ti in t])
    scene = recorded_scene(robot, t, q, tmp_path, monkeypatch)
    camera, target, floor = scene["camera"], scene["target"], scene["floor"]
    joints = frame_positions(robot, q)  # joints, links, end effector
    floor_z = float(floor[:, 2].max())
    assert np.ptp(floor[:, 2]) < 1e-9  # a level floor
    assert camera[2] > max(0.0, floor_z), (camera, floor_z)  # above the floor plane
    assert np.all(joints[:, 2] > floor_z), "the arm goes through the floor"
    # It looks at the arm: the look-at point is near the centre of the box of the arm's frames.
    centre = 0.5 * (joints.min(axis=0) + joints.max(axis=0))
    size = float(np.linalg.norm(np.ptp(joints, axis=0))) + 0.2
    assert np.linalg.norm(target - centre) < 0.25 * size, (target, centre)
    axis = (target - camera) / np.linalg.norm(target - camera)
    assert axis[2] < -0.2  # looking down
    # Everything drawn is in front of the camera (a line behind it is dropped by headless
    # Chromium's renderer), and the arm is in the view (vertical fov, window 4:3 at least).
    assert np.all((floor - camera) @ axis > 0.05), "part of the floor is behind the camera"
    rel = joints - camera
    depth = rel @ axis
    right = np.cross(axis, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, axis)
    half = np.tan(np.radians(scene["fov"]) / 2)
    assert np.all(depth > 0)
    assert np.all(np.abs(rel @ up) < half * depth) and np.all(np.abs(rel @ right) < half * 4 / 3 * depth)


@pytest.mark.parametrize(
    "box", [([-0.2, -0.3, -0.4], [0.9, 0.4, 0.5]), ([-1.0, -1.0, 0.0], [1.0, 1.0, 3.0]), ([0.0, 0.0, 0.0], [0.01] * 3)]
)
def test_camera_view_of_a_box(box: tuple[list[float], list[float]]) -> None:
    lower, upper = (np.array(b) for b in box)
    view = visualization.camera_view((lower, upper))
    assert view.floor_height == min(0.0, lower[2])
    x0, x1, y0, y1 = view.floor
    assert x0 < lower[0] and x1 > upper[0] and y0 < lower[1] and y1 > upper[1]  # under the whole box
    assert all(abs(v / view.spacing - round(v / view.spacing)) < 1e-9 for v in view.floor)  # lines under the base
    assert view.position[2] > view.floor_height and view.position[2] > upper[2]
    assert np.all(view.depth(view.floor_corners()) > 0)
    corners = np.array(
        [[x, y, z] for x in (lower[0], upper[0]) for y in (lower[1], upper[1]) for z in (lower[2], upper[2])]
    )
    assert np.all(view.depth(corners) > 0)


def test_live_server_serves_the_replay() -> None:
    """`pbsmc simulate --open`: meshcat's own server on 127.0.0.1 with the same scene."""
    import urllib.request

    from pbsmc_robot.visualization import serve

    t, q, q_d = circle_samples(0.5)
    viewer = serve(load_arm("planar"), replay_samples(t.tolist(), q.tolist(), q_d.tolist()))
    try:
        url = viewer.url()
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
        assert "MeshCat.Viewer" in viewer.static_html()
    finally:
        proc = getattr(viewer.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait(timeout=10)
