"""The comparison campaign: every run recorded (failures too), any Executor, reports from numbers."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_robot import campaign
from pbsmc_robot.campaign_report import best_per_scenario, chattering_at_equal_error, write_report


@pytest.fixture(scope="module")
def planar_setup() -> campaign.CampaignSetup:
    return campaign.default_setup(load_arm("planar"), duration=1.5)


def test_campaign_runs_every_controller_through_the_given_executor(planar_setup, tmp_path: Path) -> None:  # noqa: ANN001
    scenarios = (campaign.Scenario("exact"), campaign.Scenario("matched step", matched="step"))
    result = campaign.run_campaign(planar_setup, scenarios=scenarios, executor=ThreadPoolExecutor(2), progress=False)
    assert len(result.records) == len(campaign.controller_specs()) * 2
    assert {r.status for r in result.records} == {"ok"}
    best = best_per_scenario(result)
    assert best["exact"].rmse == min(r.rmse for r in result.records if r.scenario == "exact")
    # the disturbance really acts: every controller tracks worse under it
    by = {(r.controller, r.scenario): r for r in result.records}
    assert all(by[(c, "matched step")].rmse > by[(c, "exact")].rmse for c in campaign.controller_specs())
    written = write_report(result, tmp_path, None, "planar")
    assert (tmp_path / "table.csv").read_text().count("\n") == len(result.records) + 1
    report = (tmp_path / "report.md").read_text()
    assert f"{best['exact'].rmse:.3g}" in report and best["exact"].controller in report
    assert all(p.exists() for p in written)


def test_a_failing_run_is_a_row_not_an_exception(planar_setup) -> None:  # noqa: ANN001
    def broken(setup: campaign.CampaignSetup):  # noqa: ANN202
        raise ValueError("gains out of range")

    record = campaign.run_one(planar_setup, "broken", broken, campaign.Scenario("exact"))
    assert record.status == "failed" and "gains out of range" in record.message and np.isnan(record.rmse)


def test_diverging_run_is_recorded_as_diverged(planar_setup) -> None:  # noqa: ANN001
    from pbsmc_robot.controllers.baselines import PDGravityController

    def unstable(setup: campaign.CampaignSetup) -> PDGravityController:
        ctrl = PDGravityController(setup.robot, setup.trajectory, 1.0, 1.0)
        ctrl.kd = -50.0 * np.eye(setup.robot.nv)  # negative damping: energy grows without bound
        return ctrl

    record = campaign.run_one(
        campaign.with_duration(planar_setup, 5.0), "unstable", unstable, campaign.Scenario("exact")
    )
    assert record.status == "diverged"


def test_tradeoff_interpolates_the_smc_curve(planar_setup) -> None:  # noqa: ANN001
    labels = ["PBSMC r=1.6 s=2", "PBSMC r=1.9 s=2", "SMC phi=0.01w", "SMC phi=0.1w", "SMC phi=1w"]
    result = campaign.run_campaign(planar_setup, labels, (campaign.Scenario("matched step", matched="step"),),
                                   registry="tradeoff", executor=ThreadPoolExecutor(2), progress=False)  # fmt: skip
    rows = chattering_at_equal_error(result, "matched step")
    assert {row["controller"] for row in rows} == {"PBSMC r=1.6 s=2", "PBSMC r=1.9 s=2"}
    smc = sorted((r for r in result.records if r.controller.startswith("SMC")), key=lambda r: r.rmse)
    for row in rows:
        if row["ratio"] == row["ratio"]:
            assert smc[0].rmse <= row["rmse"] <= smc[-1].rmse
            assert min(r.chattering for r in smc) <= row["smc_chattering"] <= max(r.chattering for r in smc)


def test_unknown_controller_is_refused(planar_setup) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match="unknown controllers"):
        campaign.run_campaign(planar_setup, ["nope"], progress=False)
