"""`pbsmc simulate` on every fully-actuated example-robot-data arm, and its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pbsmc_robot import cli

ARMS = ["ur3", "ur5", "ur10", "panda", "kinova", "z1", "double_pendulum"]


@pytest.mark.parametrize("name", ARMS)
def test_simulate_runs_unchanged_on_every_arm(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["simulate", "--robot", name, "--duration", "0.3", "--search-budget", "4", "--out", str(tmp_path)]
    if name != "ur5":
        args.append("--no-html")
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "end-effector error" in out and "peak torque" in out and "gains (diagonal" in out
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["robot"] == name
    assert len(metrics["peak_torque_Nm"]) == len(metrics["joint_rmse_rad"])
    for png in ("tracking.png", "sigma.png", "torques.png"):
        assert (tmp_path / png).stat().st_size > 10_000
    if name == "ur5":
        assert "MeshCat.Viewer" in (tmp_path / "replay.html").read_text()


def test_simulate_refuses_a_floating_base(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--robot", "solo12", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "floating base" in err and "fixed-base" in err


def test_simulate_refuses_an_unknown_joint_and_bad_potential(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["simulate", "--robot", "ur5", "--lock-joint", "nope", "--out", str(tmp_path)]) == 2
    assert "cannot lock unknown joint 'nope'" in capsys.readouterr().err
    assert cli.main(["simulate", "--robot", "ur5", "--r", "2.5", "--out", str(tmp_path)]) == 2
    assert "1 <= r < 2" in capsys.readouterr().err


def test_simulate_with_given_gains_on_the_bundled_urdf(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    urdf = Path(__file__).resolve().parent.parent / "urdf" / "planar_2dof.urdf"
    args = ["simulate", "--urdf", str(urdf), "--gains", "[[2, 0], [2, 2]]", "--duration", "1", "--no-html",
            "--out", str(tmp_path)]  # fmt: skip
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "gains given:" in out and "(cholesky)" in out and "status: ok" in out
