"""`pbsmc simulate` on every fully-actuated example-robot-data arm, and its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pbsmc_apps import cli

ARMS = ["ur3", "ur5", "ur10", "panda", "kinova", "z1", "double_pendulum"]


@pytest.mark.parametrize("name", ARMS)
def test_simulate_runs_unchanged_on_every_arm(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No --search-budget: the gains, hence the run, are the same on a loaded machine as on an idle one."""
    args = ["simulate", "--robot", name, "--duration", "0.3", "--out", str(tmp_path)]
    if name != "ur5":
        args.append("--no-html")
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "end-effector error" in out and "peak torque" in out and "gains (diagonal" in out
    assert "stopped at the time limit" not in out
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
    urdf = Path(__file__).resolve().parents[2] / "urdf" / "planar_2dof.urdf"
    args = ["simulate", "--urdf", str(urdf), "--gains", "[[2, 0], [2, 2]]", "--duration", "1", "--no-html",
            "--out", str(tmp_path)]  # fmt: skip
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "gains given:" in out and "(cholesky)" in out and "status: ok" in out


def _simulate_planar(out: Path, *extra: str) -> dict:
    """metrics.json of a short run of the bundled 2-DoF arm (0.3 s, searched gains: the same for every call)."""
    args = ["simulate", "--robot", "planar", "--duration", "0.3", "--no-html", "--out", str(out), *extra]
    assert cli.main(args) == 0
    return json.loads((out / "metrics.json").read_text())


def test_a_search_budget_limits_the_gain_search_and_is_said(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    metrics = _simulate_planar(tmp_path, "--search-budget", "0.001")
    out = capsys.readouterr().out
    assert "stopped at the time limit of 0.001 s" in out and metrics["status"] == "ok"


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


# ------------------------------------------------------------------------ the verdict
PLANAR_URDF = Path(__file__).resolve().parents[2] / "urdf" / "planar_2dof.urdf"
PLANAR_GAINS = ["--gains", "diag:13.2245,5.31644", "--factor", "symmetric"]  # fixed: no gain search


def _simulate_urdf(
    urdf: Path, out: Path, capsys: pytest.CaptureFixture[str], *extra: str, duration: str = "1"
) -> tuple[int, str, dict]:
    """Exit code, console output and metrics.json of a run of ``urdf`` (no replay)."""
    args = ["simulate", "--urdf", str(urdf), "--duration", duration, "--no-html", "--out", str(out), *extra]
    code = cli.main(args)
    return code, capsys.readouterr().out, json.loads((out / "metrics.json").read_text())


def _verdict_block(out: str) -> list[str]:
    lines = out.splitlines()
    start = max(
        i for i, line in enumerate(lines) if line.startswith("verdict: PASS") or line.startswith("verdict: FAIL")
    )
    return lines[start:]


def test_the_tolerance_decides_the_exit_code(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The command of the issue: --urdf urdf/planar_2dof.urdf --duration 1 --tolerance ...
    code, out, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "tight", capsys, "--tolerance", "1e-12")
    assert code == 3
    block = _verdict_block(out)
    assert block[0] == "verdict: FAIL (missed_tolerance) -> exit 3"
    assert (
        block[1].startswith("  FAIL  tracking error ") and "exceeds the tolerance 1e-12 rad (--tolerance)" in block[1]
    )
    assert "status: ok (completed 1 s (1000 control steps)); verdict: FAIL (missed_tolerance), see below" in out
    assert metrics["status"] == "ok"  # it completed; the verdict says it was not good enough
    verdict = metrics["verdict"]
    assert verdict["status"] == "missed_tolerance" and verdict["exit_code"] == 3 and verdict["tolerance"] == [1e-12] * 2
    assert not verdict["default_tolerance"]
    tolerance = next(f for f in verdict["findings"] if f["kind"] == "tolerance")
    assert not tolerance["passed"] and tolerance["measured"] == pytest.approx(max(metrics["joint_max_error_rad"]))

    code, out, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "loose", capsys, "--tolerance", "0.5")
    assert code == 0
    block = _verdict_block(out)
    assert block[0] == "verdict: PASS -> exit 0" and all(line.startswith("  pass") for line in block[1:-1])
    assert "within the tolerance 0.5 rad (--tolerance)" in block[1]
    assert block[-1] == "  ----  torque rate not checked (no --torque-rate-limit)"
    assert metrics["verdict"]["status"] == "ok" and metrics["verdict"]["passed"] is True


def test_the_torque_rate_limit_crossed_both_ways(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "free", capsys, *PLANAR_GAINS, "--tolerance", "0.5")
    assert code == 0
    peak = max(metrics["peak_torque_rate_Nm_per_s"])
    above = f"{2 * peak:.6g}"
    code, out, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path / "above", capsys, *PLANAR_GAINS, "--tolerance", "0.5", "--torque-rate-limit", above
    )
    assert code == 0 and "verdict: PASS -> exit 0" in out
    assert metrics["torque_rate_limit_exceeded"] is False
    assert [f["passed"] for f in metrics["verdict"]["findings"] if f["kind"] == "torque_rate"] == [True]
    below = f"{0.5 * peak:.6g}"
    code, out, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path / "below", capsys, *PLANAR_GAINS, "--tolerance", "0.5", "--torque-rate-limit", below
    )
    assert code == 4
    block = _verdict_block(out)
    assert block[0] == "verdict: FAIL (exceeded_torque_rate) -> exit 4"
    assert f"exceeds the limit {0.5 * peak:.4g} N m/s (--torque-rate-limit)" in block[1]
    assert metrics["verdict"]["torque_rate_limit"] == [pytest.approx(0.5 * peak, rel=1e-5)] * 2
    assert metrics["torque_rate_limit_exceeded"] is True


def test_an_effort_limit_exceeded_or_saturated_exits_4(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    weak = tmp_path / "weak_planar.urdf"
    text = PLANAR_URDF.read_text()
    assert 'effort="100"' in text
    weak.write_text(text.replace('effort="100"', 'effort="2"'))  # the run needs about 6 N m on joint1
    code, out, metrics = _simulate_urdf(weak, tmp_path / "over", capsys, *PLANAR_GAINS, "--tolerance", "0.5")
    assert code == 4
    block = _verdict_block(out)
    assert block[0] == "verdict: FAIL (exceeded_effort) -> exit 4"
    assert "on joint joint1 exceeds its effort limit 2 N m by" in block[1]
    effort = next(f for f in metrics["verdict"]["findings"] if f["kind"] == "effort")
    assert effort["joint"] == 0 and effort["measured"] == pytest.approx(metrics["peak_torque_Nm"][0])
    assert effort["count"] > 0 and effort["ratio"] > 1
    # Clipped at the limit, the torque no longer exceeds it, but the verdict says it was clipped.
    code, out, metrics = _simulate_urdf(
        weak, tmp_path / "clipped", capsys, *PLANAR_GAINS, "--tolerance", "0.5", "--saturate"
    )
    assert code == 4 and metrics["saturation_count"] > 0
    assert "saturated" in metrics["verdict"]["failures"] and "exceeded_effort" not in metrics["verdict"]["failures"]
    assert any(line.startswith("  FAIL  torque clipped at its limit at ") for line in _verdict_block(out))


def test_a_diverged_run_exits_5(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The explicit law sampled at 20 Hz with a steep potential: the loop is unstable.
    code, out, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path, capsys, "--discretization", "explicit", "--control-rate", "20", "--gains", "100",
        "--factor", "symmetric", "--k", "100", "--r", "1.99",
    )  # fmt: skip
    assert code == 5 and metrics["status"] == "diverged"
    assert "status: diverged (" in out
    block = _verdict_block(out)
    assert block[0].startswith("verdict: FAIL (diverged") and block[0].endswith("-> exit 5")
    assert any(line.startswith("  FAIL  run diverged: stopped at t = ") for line in block)
    assert metrics["verdict"]["status"] == "diverged"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--tolerance", "0"], "--tolerance must be a positive number of rad"),
        (["--tolerance=-1e-3"], "--tolerance must be a positive number of rad"),
        (["--tolerance", "nan"], "--tolerance must be a positive number of rad"),
        (["--torque-rate-limit", "0"], "--torque-rate-limit must be a positive number of N m/s"),
        (["--torque-rate-limit", "inf"], "--torque-rate-limit must be a positive number of N m/s"),
    ],
)
def test_simulate_refuses_bad_verdict_thresholds(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Refused before the arm is loaded or the gains are searched.
    assert cli.main(["simulate", "--robot", "planar", "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbsmc simulate: error: ") and message in err
    assert not (tmp_path / "out").exists()


def test_the_help_documents_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "verdict and exit codes:" in out and "--tolerance RAD" in out and "--torque-rate-limit NM_PER_S" in out
    for line in ("  0  pass", "  3  tracking:", "  4  a limit:", "  5  the run did not complete"):
        assert line in out
