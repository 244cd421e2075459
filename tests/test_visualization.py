"""Offline meshcat export: a self-contained HTML replay that shows the robot in headless Chromium."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot import ModelError, ParameterError
from pbsmc_robot.visualization import OfflineWindow, end_effector_positions, export_html, replay_samples

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def circle_samples(duration: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    traj = pr.PlanarCircleTrajectory()
    t = np.linspace(0.0, duration, 201)
    q_d = np.array([traj(ti)[0] for ti in t])
    return t, q_d + 0.05 * np.sin(3 * t)[:, None], q_d


def screenshot(html: Path, png: Path, tmp_path: Path) -> np.ndarray:
    cmd = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader", "--disable-quic", "--no-first-run", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=800,600", "--virtual-time-budget=4000", f"--screenshot={png}", html.as_uri(),
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    import matplotlib.image

    return matplotlib.image.imread(str(png))[..., :3]


def orange_fraction(image: np.ndarray) -> float:
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return float(((r > 0.6) & (g > 0.25) & (g < 0.6) & (b < 0.25)).mean())


def test_export_is_self_contained(tmp_path: Path) -> None:
    t, q, q_d = circle_samples()
    out = export_html(load_arm("planar"), replay_samples(t, q, q_d), tmp_path / "replay.html")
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
        export_html(load_arm("planar"), replay_samples(t, q, q_d), tmp_path / "x.html", speed=2.0)
    with pytest.raises(ModelError, match="no visual geometry"):
        export_html(pr.RobotModel.from_pinocchio(load_arm("planar").model), replay_samples(t, q), tmp_path / "y.html")


@pytest.mark.skipif(
    CHROMIUM is None, reason="headless Chromium not installed (Debian package 'chromium'; .ci/run installs it)"
)
def test_headless_browser_shows_the_robot(tmp_path: Path) -> None:
    t, q, q_d = circle_samples()
    html = export_html(load_arm("planar"), replay_samples(t, q, q_d), tmp_path / "replay.html")
    image = screenshot(html, tmp_path / "shot.png", tmp_path)
    # Link 2 is orange (0.9, 0.5, 0.1) in urdf/planar_2dof.urdf; meshcat's background and grid
    # have no such pixel, as the empty scene (the control) shows.
    empty = tmp_path / "empty.html"
    empty.write_text(OfflineWindow().get_scene())
    control = screenshot(empty, tmp_path / "empty.png", tmp_path)
    assert orange_fraction(control) == 0.0
    assert orange_fraction(image) > 0.002, f"no orange link in the screenshot ({orange_fraction(image):.4%} of pixels)"


def test_live_server_serves_the_replay() -> None:
    """`pbsmc simulate --open`: meshcat's own server on 127.0.0.1 with the same scene."""
    import urllib.request

    from pbsmc_robot.visualization import serve

    t, q, q_d = circle_samples(0.5)
    viewer = serve(load_arm("planar"), replay_samples(t, q, q_d))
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
