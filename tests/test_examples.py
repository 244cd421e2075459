"""The example scripts run (short durations) and report what their docstrings promise."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def load(name: str) -> dict:
    return runpy.run_path(str(EXAMPLES / name))


@pytest.mark.parametrize("script", ["ur5_tracking.py", "panda_tracking.py"])
def test_task_tracking_scripts(script: str, capsys: pytest.CaptureFixture[str]) -> None:
    report = load(script)["main"](duration=1.5, search_budget=4.0)
    exact, perturbed = report.runs
    assert exact.result.status == "ok" and perturbed.result.status == "ok"
    assert exact.summary["ee_error_rms_mm"] < 1.0  # the target on the exact plant at 1 kHz
    assert perturbed.summary["ee_error_rms_mm"] > exact.summary["ee_error_rms_mm"]  # the model error is real
    out = capsys.readouterr().out
    assert "end-effector error" in out and "peak torque rate" in out and "model error" in out
    if script.startswith("panda"):
        assert "torque-rate limit 1000 N m/s" in out
