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


def _simulate_planar(out: Path, *extra: str) -> dict:
    """metrics.json of a short run of the bundled 2-DoF arm (0.3 s, searched gains)."""
    args = ["simulate", "--robot", "planar", "--duration", "0.3", "--search-budget", "2", "--no-html",
            "--out", str(out), *extra]  # fmt: skip
    assert cli.main(args) == 0
    return json.loads((out / "metrics.json").read_text())


def test_simulate_defaults_to_the_implicit_law_and_runs_explicit_on_request(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    implicit = _simulate_planar(tmp_path / "implicit")
    out = capsys.readouterr().out
    assert implicit["discretization"] == "implicit"
    assert implicit["period_s"] == pytest.approx(1e-3)
    assert implicit["horizon_s"] == pytest.approx(1e-3)  # default: one control period
    assert implicit["disturbance_gain"] == pytest.approx(0.3)  # the library default
    assert "law: implicit (proximal reaching step), h = 1 ms, h' = 1 ms, disturbance gain alpha = 0.3" in out
    explicit = _simulate_planar(tmp_path / "explicit", "--discretization", "explicit")
    out = capsys.readouterr().out
    assert explicit["discretization"] == "explicit"
    assert explicit["horizon_s"] is None and explicit["disturbance_gain"] is None
    assert "law: explicit" in out and "law: implicit" not in out
    # The sampled law as printed chatters at the control rate; the implicit step does not
    # (measured: total variation ~170 against ~46000 N m/s on this run).
    assert sum(implicit["chattering_index_Nm_per_s"]) < 0.02 * sum(explicit["chattering_index_Nm_per_s"])
    assert max(implicit["peak_torque_rate_Nm_per_s"]) < 0.5 * max(explicit["peak_torque_rate_Nm_per_s"])
    # ... and tracks as well.
    assert implicit["ee_error_rms_mm"] < 1.5 * explicit["ee_error_rms_mm"]


def test_simulate_passes_horizon_and_disturbance_gain(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    metrics = _simulate_planar(tmp_path, "--horizon", "0.004", "--disturbance-gain", "0")
    assert metrics["discretization"] == "implicit"
    assert metrics["horizon_s"] == pytest.approx(0.004) and metrics["disturbance_gain"] == 0.0
    assert "h' = 4 ms, disturbance gain alpha = 0" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--discretization", "explicit", "--horizon", "0.002"], "--horizon applies to the implicit law only; drop it"),
        (
            ["--discretization", "explicit", "--horizon", "0.002", "--disturbance-gain", "0.5"],
            "--horizon and --disturbance-gain apply to the implicit law only; drop them",
        ),
        (["--discretization", "explicit", "--disturbance-gain", "0.5"], "--disturbance-gain applies to the implicit"),
        (["--horizon", "0"], "--horizon must be a positive number of seconds"),
        (["--horizon", "-0.001"], "--horizon must be a positive number of seconds"),
        (["--horizon", "nan"], "--horizon must be a positive number of seconds"),
        (["--disturbance-gain", "1.5"], "--disturbance-gain must be in [0, 1]"),
        (["--control-rate", "0"], "--control-rate must be a positive number"),
    ],
)
def test_simulate_refuses_bad_discretization_options(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Refused before the arm is loaded or the gains are searched: the out folder stays empty.
    assert cli.main(["simulate", "--robot", "planar", "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbsmc simulate: error: ") and message in err
    assert not (tmp_path / "out").exists()


def test_simulate_refuses_an_unknown_discretization(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--discretization", "backward"])
    assert exc.value.code == 2
    assert "invalid choice: 'backward'" in capsys.readouterr().err
