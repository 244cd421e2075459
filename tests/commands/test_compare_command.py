"""``pbsmc compare`` on an install without MuJoCo, and what it prints about skipped and failed runs."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

from pbsmc_apps.cli import main
from pbsmc_apps.studies import campaign
from pbsmc_apps.studies.campaign.report import count_lines

ENGINE = campaign.Scenario("mujoco rk4", engine="mujoco", mujoco_integrator="rk4")


def test_without_mujoco_the_mujoco_scenario_is_skipped_not_failed(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now raises ImportError: the README's install
    monkeypatch.setattr(campaign, "QUICK_SCENARIOS", (campaign.Scenario("exact"), ENGINE))  # two scenarios, fast
    args = ["compare", "--robot", "planar", "--quick", "--no-tradeoff", "--duration", "0.2", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    controllers = len(campaign.controller_specs())
    notices = [line for line in err.splitlines() if "mujoco rk4" in line and "skipping" in line]
    assert len(notices) == 1, err
    written = json.loads((tmp_path / "records.json").read_text())["campaign"]  # the advice, for the user: recorded
    assert {row["message"] for row in written if row["status"] == "skipped"} == {ENGINE.unavailable()}
    assert [row["scenario"] for row in written if row["status"] == "ok"] == ["exact"] * controllers  # what ran
    rows = json.loads((tmp_path / "records.json").read_text())["campaign"]
    status = {(row["controller"], row["scenario"]): row["status"] for row in rows}
    assert sorted(set(status.values())) == ["ok", "skipped"]
    assert all(status[(c, "mujoco rk4")] == "skipped" for c in campaign.controller_specs())
    assert sum(s == "skipped" for s in status.values()) == controllers and len(status) == 2 * controllers
    report = (tmp_path / "report.md").read_text()
    engine = json.loads((tmp_path / "records.json").read_text())["findings"]["realistic"]["mujoco rk4"]
    assert report and (engine["best"], engine["failed"], engine["skipped"]) == (None, 0, controllers)


def test_the_mujoco_scenario_is_available_where_mujoco_imports() -> None:
    pytest.importorskip("mujoco")
    assert ENGINE.unavailable() is None
    assert campaign.unavailable_scenarios(campaign.QUICK_SCENARIOS) == {}


def _record(controller: str, scenario: str, status: str, message: str) -> campaign.RunRecord:
    nan = math.nan
    return campaign.RunRecord(controller, scenario, status, message, nan, nan, nan, nan, nan, nan, 0, nan)


def test_identical_failure_messages_are_printed_once_with_their_count(mixed_result) -> None:
    lines = count_lines("campaign", mixed_result, examples=2)
    assert (
        lines[0]
        == "campaign: 2 of 6 runs skipped, not failed (scenario 'mujoco rk4': 2 runs; its package is not installed)"
    )
    assert lines[1] == "campaign: 3 of 6 runs failed (rows of status 'failed'):"
    assert lines[2:] == [
        "  2 x ParameterError: no engine (A / exact, B / exact)",
        "  1 x worker died: BrokenProcessPool (C / exact)",
    ]
    assert count_lines("campaign", campaign.CampaignResult((), mixed_result.setup)) == []


@pytest.fixture
def mixed_result() -> campaign.CampaignResult:
    records = (
        _record("A", "exact", "failed", "ParameterError: no engine"),
        _record("B", "exact", "failed", "ParameterError: no engine"),
        _record("C", "exact", "failed", "worker died: BrokenProcessPool"),
        _record("D", "exact", "ok", ""),
        _record("A", "mujoco rk4", "skipped", "not installed"),
        _record("B", "mujoco rk4", "skipped", "not installed"),
    )
    return campaign.CampaignResult(records, setup=None)  # type: ignore[arg-type]  # count_lines reads the records only
