"""``pbsmc tune --observer kinematic`` end to end: every run goes through the model-free estimator, recorded."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_apps.cli import build_parser, main
from pbsmc_apps.studies.law_tuning import TuningSetup
from pbsmc_apps.studies.law_tuning.report import observer_record, observer_text
from pbsmc_robot.observers.state import OBSERVERS

BASE = ["tune", "--robot", "planar", "--samples", "2", "--validation-samples", "1", "--duration", "0.5",
        "--r", "1.3", "--k", "1", "--horizon-periods", "50", "--disturbance-gain", "0.01", "--bandwidth-scale", "1",
        "--gains", "diag:13.2245,5.31644", "--factor", "symmetric", "--workers", "1", "--no-progress"]  # fmt: skip


def test_tune_with_the_kinematic_estimator_writes_its_record(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Planar arm, 2 plants and 1 validation plant, 0.5 s runs: exit 0, tuning.json records the estimator and
    the w_o it ran at (1 / h at the 1 kHz default), every run differs from the run without it on the same
    plants, and the printed simulate line carries --observer kinematic."""
    docs = {}
    for name in ("none", "kinematic"):
        assert main([*BASE, "--observer", name, "--out", str(tmp_path / name)]) == 0
        docs[name] = json.loads((tmp_path / name / "tuning.json").read_text())
    capsys.readouterr()
    plain, kinematic = docs["none"], docs["kinematic"]
    rate = kinematic["settings"]["control_rate"]
    assert kinematic["settings"]["observer"] == "kinematic"
    assert kinematic["settings"]["observer_bandwidth"] == pytest.approx(rate, rel=1e-12)  # w_o = 1 / h
    assert plain["settings"]["observer_bandwidth"] is None
    assert kinematic["samples"] == plain["samples"] and len(kinematic["results"]) == 2
    for run, base in zip(kinematic["results"], plain["results"], strict=True):
        assert run["status"] == base["status"] == "ok"
        assert run["rmse"] != base["rmse"]  # the estimator is in every run's loop
    command = kinematic["chosen"]["simulate_command"]
    assert build_parser().parse_args(shlex.split(command)[1:]).observer == "kinematic"
    assert (tmp_path / "kinematic" / "report.md").stat().st_size > 0


@pytest.mark.parametrize(("observer", "rate"), [("kinematic", 500.0), ("kinematic", 1000.0), ("eso", 500.0)])
def test_the_observer_record_and_text_give_the_bandwidth_at_the_tunings_rate(observer: str, rate: float) -> None:
    """observer_record / observer_text against the running estimator's own bandwidth at h = 1 / rate."""
    arm = load_arm("planar")
    setup = TuningSetup(arm, None, arm.neutral(), np.eye(2), "symmetric", 1.0, rate, observer=observer)
    result = SimpleNamespace(setup=setup)
    description = OBSERVERS[observer]
    assert description is not None
    running = description.start(arm, 1.0 / rate)
    record = observer_record(result)  # type: ignore[arg-type]
    assert record == {"observer": observer, "observer_bandwidth": running.bandwidth}  # type: ignore[attr-defined]
    match = re.search(r"w_o = ([0-9.e+]+) rad/s", observer_text(result))  # type: ignore[arg-type]
    assert match is not None and float(match.group(1)) == pytest.approx(running.bandwidth)  # type: ignore[attr-defined]
    none = SimpleNamespace(setup=TuningSetup(arm, None, arm.neutral(), np.eye(2), "symmetric", 1.0, rate))
    assert observer_record(none) == {"observer": "none", "observer_bandwidth": None}  # type: ignore[arg-type]
    assert observer_text(none) == ""  # type: ignore[arg-type]
