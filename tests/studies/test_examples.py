"""The example scripts run (short durations) and report what their docstrings promise."""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

from pbsmc_robot.exceptions import ParameterError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def load(name: str) -> dict:
    return runpy.run_path(str(EXAMPLES / name))


@pytest.mark.parametrize("script", ["ur5_tracking.py", "panda_tracking.py"])
def test_task_tracking_scripts(script: str, capsys: pytest.CaptureFixture[str]) -> None:
    report = load(script)["main"](duration=1.5, search_budget=4.0)
    exact, perturbed = report.runs
    assert exact.result.status == "ok" and perturbed.result.status == "ok"
    assert exact.summary["ee_error_rms_mm"] < 1.0  # the target on the exact plant at 1 kHz
    # The model error is real (the law holds the payload: its mean torque differs by the payload's gravity, N m),
    # and r = 1 rejects it: the perturbed plant tracks within 0.05 mm (at r = 1.6 the UR5's was 1.0 mm).
    held = np.abs(perturbed.result.tau.mean(axis=0) - exact.result.tau.mean(axis=0)).max()
    assert held > 0.5
    assert perturbed.summary["ee_error_rms_mm"] < 0.05
    # Within the torque-rate limit from the first command: the law holds it.
    assert max(perturbed.result.metrics.peak_torque_rate) <= 1000.0 * (1 + 1e-9)
    # The implicit law by default, at the library's horizon (one period) and disturbance gain.
    assert report.law == {"discretization": "implicit", "period_s": 1e-3, "horizon_s": 1e-3, "disturbance_gain": 0.3,
                          "momentum_observer_per_s": None}  # fmt: skip
    assert all(run.summary["discretization"] == "implicit" for run in report.runs)
    out = capsys.readouterr().out
    assert report.text() in out  # the report printed, its law and runs the records above
    assert all(run.summary["torque_rate_limit_Nm_per_s"] == 1000.0 for run in report.runs)


def test_ur5_command_line_runs_the_explicit_law_and_it_chatters(capsys: pytest.CaptureFixture[str]) -> None:
    module = load("ur5_tracking.py")
    explicit = module["cli"](["1.5", "--discretization", "explicit", "--search-budget", "4"])
    out = capsys.readouterr().out
    assert explicit.law["discretization"] == "explicit" and explicit.law["horizon_s"] is None
    assert explicit.text() in out and all(run.summary["discretization"] == "explicit" for run in explicit.runs)
    implicit = module["main"](duration=1.5, gains=explicit.gains)  # the same gains, the default law
    assert implicit.law["discretization"] == "implicit"
    for ex, im in zip(explicit.runs, implicit.runs, strict=True):
        assert ex.result.status == "ok" and im.result.status == "ok"
        assert ex.summary["discretization"] == "explicit"
        # Same gains and trajectory: the law is the only difference.
        np.testing.assert_allclose(ex.result.q_d, im.result.q_d)
        # The implicit law tracks no worse (a 1% allowance) ...
        assert im.summary["ee_error_rms_mm"] <= 1.01 * ex.summary["ee_error_rms_mm"]
    # ... and, on the exact plant, where sigma sits at zero and the sampled law as printed
    # chatters, its torque variation is far lower (measured over 10 s: ~3 against ~5900 N m/s).
    ex_exact, im_exact = explicit.runs[0].summary, implicit.runs[0].summary
    assert sum(im_exact["chattering_index_Nm_per_s"]) < 0.05 * sum(ex_exact["chattering_index_Nm_per_s"])


def test_ur5_command_line_refuses_bad_law_options_before_the_gain_search() -> None:
    module = load("ur5_tracking.py")
    with pytest.raises(ParameterError, match="--horizon"):
        module["cli"](["1.5", "--discretization", "explicit", "--horizon", "0.002"])
    with pytest.raises(ParameterError, match="--horizon"):
        module["cli"](["1.5", "--horizon", "-1"])
    with pytest.raises(ParameterError, match="--disturbance-gain"):
        module["cli"](["1.5", "--disturbance-gain", "2"])
    with pytest.raises(SystemExit):
        module["cli"](["--discretization", "trapezoidal"])


def test_real_loop_script_measures_what_its_docstring_says(capsys: pytest.CaptureFixture[str]) -> None:
    measured = load("real_loop.py")["main"]("ur5", quick=True)
    out = capsys.readouterr().out
    table = [line for line in out.splitlines() if line.startswith("| ") and "timestamps" not in line]
    assert len(table) == 5 and all(line.split("|")[2].strip() == "0" for line in table)  # no restart
    assert measured["poisoning_difference_Nm"] == 0.0  # the 39 calls after the refused one
    assert measured["thread_mismatches"] == 0 and measured["thread_calls"] == 1000


@pytest.mark.slow
def test_limits_study_inside_the_step_keeps_the_rate_and_stays_stable() -> None:
    rows = load("limits_study.py")["main"](quick=True)
    inside = [row for row in rows if row["mode"] == "inside"]
    assert inside and all(row["rate"] <= 1000.0 * (1 + 1e-9) for row in rows)
    assert all(np.isfinite(row["rmse"]) and row["torque"] < 1.0 for row in inside)
