"""The command line and the examples run (small settings), and write what they compute.

Asserted on exit codes, the JSON files the commands write and the numbers they print, not
on their sentences.
"""

from __future__ import annotations

import json
import runpy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pbsmc_apps import cli

REPO = Path(__file__).resolve().parents[2]


def test_quickstart_prints_torques(capsys: pytest.CaptureFixture[str]) -> None:
    """The torques and lambda_min printed are those of the paper's controller at the two states."""
    from pbsmc_apps.studies.quickstart import run_quickstart
    from pbsmc_robot import ExplicitStep, LinearSurface, NormPotential, PBSMCController, PlanarCircleTrajectory
    from pbsmc_robot.bundled import PAPER_GAINS, planar_arm

    assert cli.main(["quickstart"]) == 0
    out = capsys.readouterr().out
    assert out == run_quickstart() + "\n"
    robot = planar_arm()
    ctrl = PBSMCController(
        robot,
        PlanarCircleTrajectory(),
        LinearSurface(PAPER_GAINS),
        NormPotential(2.0, 1.3, 2.0),
        discretization=ExplicitStep(),
    )
    assert robot.name in out
    for q, p, t in [(np.zeros(2), np.zeros(2), 0.0), (np.array([-0.7, 1.4]), np.array([0.1, -0.2]), 0.5)]:
        tau = ctrl.compute(q, p, t)
        assert np.all(np.isfinite(tau)) and np.any(tau != 0.0)
        assert str(np.round(tau, 4).tolist()) in out
        assert f"{ctrl.diagnostics(q, p, t).lambda_min:.4f}" in out


def test_help_of_the_installed_program() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pbsmc_apps.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert result.returncode == 0
    names = [module.NAME for module in cli._command_modules()]
    assert {"quickstart", "bench", "simulate", "check-gains", "tune"} <= set(names)
    assert all(name in result.stdout for name in names)


def test_quickstart_example_runs() -> None:
    namespace = runpy.run_path(str(REPO / "examples" / "quickstart.py"))
    from pbsmc_apps.studies.quickstart import run_quickstart

    assert namespace["main"]() == run_quickstart()  # the study's report, returned


def test_reproduce_paper_records_its_verdicts_and_prints_why_claims_are_not_confirmed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Short runs (0.3 s): tracking, the t ~ 1 s reaching time... are not confirmed, and the output says why."""
    from pbsmc_apps.commands.reproduce_paper import why_not_confirmed
    from pbsmc_apps.studies.reproduction import Status, all_verdicts

    out = tmp_path / "paper"
    args = ["reproduce-paper", "--duration", "0.3", "--rates", "500,1000", "--laws", "explicit", "--out", str(out)]
    assert cli.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert (out / "report.md").is_file() and (out / "report.md").stat().st_size > 0
    payload = json.loads((out / "metrics.json").read_text())
    doubtful = [v for v in payload["verdicts"] if v["status"] != "confirmed"]
    assert doubtful, "a 0.3 s run confirms every claim?"
    # The written verdicts are those of the written records: every claim, whatever its status.
    verdicts = all_verdicts(payload["runs"])
    assert [(v.key, v.status.value) for v in verdicts] == [(v["key"], v["status"]) for v in payload["verdicts"]]
    assert {v["status"] for v in payload["verdicts"]} <= {s.value for s in Status}
    assert all(v["claim"] and isinstance(v["measured"], dict) for v in payload["verdicts"])
    # The paper's reaching time (t ~ 1 s) is not reached by a 0.3 s run: measured, against the paper's.
    reaching = next(v for v in payload["verdicts"] if v["key"] == "paper_reaching_time")
    assert reaching["thresholds"]["paper_time"] == 1.0 and reaching["status"] != "confirmed"
    assert reaching["measured"], reaching
    # One line per claim not confirmed, in the verdicts' order, one after the other; none for the others.
    why = [f"  {why_not_confirmed(v)}" for v in verdicts if v.status is not Status.CONFIRMED]
    assert len(why) == len(doubtful)
    start = lines.index(why[0])
    assert lines[start : start + len(why)] == why
    confirmed = [f"  {why_not_confirmed(v)}" for v in verdicts if v.status is Status.CONFIRMED]
    assert not set(confirmed) & set(lines)


@pytest.mark.parametrize("command", ["compare", "simulate", "check-gains"])
def test_a_library_error_is_a_message_and_exit_2(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every subcommand: an unknown robot gives 'pbsmc CMD: error: ...' on stderr, no traceback."""
    assert cli.main([command, "--robot", "no_such_robot", "--out", "/tmp/pbsmc-no-such-robot"]) == 2
    err = capsys.readouterr().err
    assert command in err and "no_such_robot" in err
