"""The comparison campaign: every run recorded (failures too), any Executor, reports from numbers."""

from __future__ import annotations

import json
import math
import pickle
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import cast

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_robot.controllers.pbsmc import DEFAULT_DISTURBANCE_GAIN
from pbsmc_robot.studies import campaign
from pbsmc_robot.studies.campaign.report import (
    best_per_scenario,
    best_rmse_verdicts,
    chattering_at_equal_error,
    horizon_choice,
    noise_verdict,
    rmse_verdicts,
    smoothness_verdicts,
    write_report,
)

STEP = campaign.Scenario("matched step", matched="step")


@pytest.fixture(scope="module")
def planar_setup() -> campaign.CampaignSetup:
    return campaign.default_setup(load_arm("planar"), duration=1.5)


def test_campaign_runs_every_controller_through_the_given_executor(planar_setup, tmp_path: Path) -> None:
    scenarios = (campaign.Scenario("exact"), STEP)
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
    # standard JSON: the nan parameters of the non-PBSMC rows are written as null, not NaN
    records = json.loads((tmp_path / "records.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert {row["discretization"] for row in records["campaign"]} == {"explicit", "implicit", ""}


def test_default_campaign_is_implicit_with_an_explicit_reference(planar_setup) -> None:
    labels = [c for c in campaign.controller_specs() if c.startswith("PBSMC")]
    result = campaign.run_campaign(planar_setup, labels, (STEP,), executor=ThreadPoolExecutor(2), progress=False)
    rows = {(r.discretization, r.r) for r in result.records}
    assert rows == {("explicit", 1.0), ("implicit", 1.0), ("implicit", 1.3)}
    for r in result.records:
        assert r.s == 2.0 and r.control_period == pytest.approx(1e-3)
        if r.discretization == "implicit":  # the parameters the controller was built with: h' = h, default alpha
            assert r.horizon == pytest.approx(1e-3) and r.disturbance_gain == DEFAULT_DISTURBANCE_GAIN
        else:
            assert math.isnan(r.horizon) and math.isnan(r.disturbance_gain)
    by = {(r.discretization, r.r): r for r in result.records}
    # the implicit step removes the sampled switching and rejects the step (docs/compare.md)
    assert by[("implicit", 1.0)].chattering < 0.01 * by[("explicit", 1.0)].chattering
    assert by[("implicit", 1.0)].rmse < 0.1 * by[("explicit", 1.0)].rmse
    explicit = campaign.controller_specs("explicit")
    assert [getattr(f, "discretization", "") for f in explicit.values()].count("implicit") == 0
    assert sum(isinstance(f, campaign.PBSMCFactory) for f in explicit.values()) == 2


def test_controller_at_another_control_rate_gets_the_matching_period(planar_setup) -> None:
    slow = campaign.Scenario("250 Hz", control_rate=250.0)
    ctrl = campaign.build_controller(planar_setup, campaign.PBSMCFactory(1.0, horizon_periods=10.0), slow)
    assert ctrl.period == pytest.approx(1 / 250) and ctrl.horizon == pytest.approx(10 / 250)
    # simulate refuses an implicit controller whose period is not 1/control_rate: the run must be ok
    record = campaign.run_one(campaign.with_duration(planar_setup, 0.5), "imp", campaign.PBSMCFactory(1.0), slow)
    assert record.status == "ok", record.message
    assert record.control_period == pytest.approx(1 / 250) and record.horizon_periods == pytest.approx(1.0)


def test_every_factory_pickles_for_process_pools() -> None:
    for registry in campaign.REGISTRIES:
        for discretization in ("implicit", "explicit"):
            for label, factory in campaign.registry_specs(registry, discretization).items():
                assert pickle.loads(pickle.dumps(factory)) == factory, label


def test_horizon_sweep_covers_h_to_50h_and_a_longer_horizon_passes_less_noise(planar_setup) -> None:
    specs = campaign.horizon_specs()
    factories = [f for f in specs.values() if isinstance(f, campaign.PBSMCFactory)]
    assert len(factories) == len(specs)
    assert {f.discretization for f in factories} == {"implicit"}
    assert min(f.horizon_periods for f in factories) == 1.0 and max(f.horizon_periods for f in factories) == 50.0
    gains = {f.disturbance_gain for f in factories}
    assert DEFAULT_DISTURBANCE_GAIN in gains and 0.0 in gains
    # every horizon with every alpha
    assert len(specs) == len({f.horizon_periods for f in factories}) * len(gains)
    ends = [
        label
        for label, f in specs.items()
        if cast(campaign.PBSMCFactory, f).horizon_periods in (1.0, 50.0)
        and cast(campaign.PBSMCFactory, f).disturbance_gain == 0.05
    ]
    result = campaign.run_campaign(planar_setup, ends, (campaign.NOISE_SCENARIO,), registry="horizon",
                                   executor=ThreadPoolExecutor(2), progress=False)  # fmt: skip
    short, long = sorted(result.records, key=lambda r: r.horizon)
    assert long.horizon_periods == pytest.approx(50.0) and long.disturbance_gain == 0.05
    assert long.chattering < 0.5 * short.chattering


def test_a_failing_run_is_a_row_not_an_exception(planar_setup) -> None:
    def broken(setup: campaign.CampaignSetup):
        raise ValueError("gains out of range")

    record = campaign.run_one(planar_setup, "broken", broken, campaign.Scenario("exact"))
    assert record.status == "failed" and "gains out of range" in record.message and np.isnan(record.rmse)


def test_diverging_run_is_recorded_as_diverged(planar_setup) -> None:
    from pbsmc_robot.controllers.baselines import PDGravityController

    def unstable(setup: campaign.CampaignSetup) -> PDGravityController:
        ctrl = PDGravityController(setup.robot, setup.trajectory, 1.0, 1.0)
        ctrl.kd = -50.0 * np.eye(setup.robot.nv)  # negative damping: energy grows without bound
        return ctrl

    record = campaign.run_one(
        campaign.with_duration(planar_setup, 5.0), "unstable", unstable, campaign.Scenario("exact")
    )
    assert record.status == "diverged"


def test_tradeoff_interpolates_the_smc_curve(planar_setup) -> None:
    labels = ["PBSMC r=1.6 s=2 implicit", "PBSMC r=1.9 s=2 explicit", "SMC phi=0.01w", "SMC phi=0.1w", "SMC phi=1w"]
    result = campaign.run_campaign(planar_setup, labels, (STEP,), registry="tradeoff",
                                   executor=ThreadPoolExecutor(2), progress=False)  # fmt: skip
    rows = chattering_at_equal_error(result, "matched step")
    assert {row["controller"] for row in rows} == {"PBSMC r=1.6 s=2 implicit", "PBSMC r=1.9 s=2 explicit"}
    smc = sorted((r for r in result.records if r.controller.startswith("SMC")), key=lambda r: r.rmse)
    for row in rows:
        if row["ratio"] == row["ratio"]:
            assert smc[0].rmse <= row["rmse"] <= smc[-1].rmse
            assert min(r.chattering for r in smc) <= row["smc_chattering"] <= max(r.chattering for r in smc)


def test_unknown_controller_is_refused(planar_setup) -> None:
    with pytest.raises(ValueError, match="unknown controllers"):
        campaign.run_campaign(planar_setup, ["nope"], progress=False)


# ------------------------------------------------------------ verdicts on synthetic records


def _rec(controller: str, scenario: str, rmse: float, chattering: float, law: str = "", r: float = 1.0,
         periods: float = 1.0, alpha: float = DEFAULT_DISTURBANCE_GAIN) -> campaign.RunRecord:  # fmt: skip
    nan = math.nan
    implicit = law == "implicit"
    return campaign.RunRecord(
        controller, scenario, "ok", "", rmse, nan, chattering, nan, nan, nan, 0, 0.0, discretization=law,
        r=r if law else nan, s=2.0 if law else nan, horizon=periods * 1e-3 if implicit else nan,
        disturbance_gain=alpha if implicit else nan, control_period=1e-3,
    )  # fmt: skip


def _result(records: list[campaign.RunRecord], setup: campaign.CampaignSetup) -> campaign.CampaignResult:
    return campaign.CampaignResult(tuple(records), setup)


def _pair(scenario: str, rmse_imp: float, rmse_exp: float, chat_imp: float = 1.0, chat_exp: float = 1e4) -> list:
    return [
        _rec("imp", scenario, rmse_imp, chat_imp, "implicit"),
        _rec("exp", scenario, rmse_exp, chat_exp, "explicit"),
    ]


def test_rmse_verdict_crosses_the_10x_threshold_both_ways(planar_setup) -> None:
    records = _pair("matched step", 1e-4, 1.1e-3) + _pair("payload +20%", 1e-4, 0.9e-3)
    # a decoy implicit row with another horizon must not be taken for the default one
    records.append(_rec("imp h'=50h", "payload +20%", 1e-6, 1.0, "implicit", periods=50.0))
    verdicts = {v.scenario: v for v in rmse_verdicts(_result(records, planar_setup))}
    assert verdicts["matched step"].met is True
    assert verdicts["payload +20%"].met is False and verdicts["payload +20%"].word == "MISSED"
    assert verdicts["matched sine"].met is None  # not in these records


def test_smoothness_verdict_against_the_smoothest_excludes_noise(planar_setup) -> None:
    records = [
        _rec("imp", "exact", 1e-5, 1.9, "implicit"), _rec("PD", "exact", 1e-2, 1.0),
        _rec("imp", "unmatched", 1e-5, 2.1, "implicit"), _rec("SL", "unmatched", 1e-2, 1.0),
        _rec(campaign.KPES_LABEL, "unmatched", 1e-5, 2.0),
        _rec("imp", "noise", 1e-5, 1e3, "implicit"), _rec("PD", "noise", 1e-2, 1.0),
    ]  # fmt: skip
    verdicts = {v.scenario: v for v in smoothness_verdicts(_result(records, planar_setup))}
    assert set(verdicts) == {"exact", "unmatched"}
    assert verdicts["exact"].met is True and verdicts["unmatched"].met is False
    assert campaign.KPES_LABEL in verdicts["unmatched"].detail  # the same-surface smooth law, for the why


def test_noise_verdict_both_ways(planar_setup) -> None:
    assert noise_verdict(_result(_pair("noise", 1e-5, 1e-4, 3e4, 1e5), planar_setup)).met is True
    assert noise_verdict(_result(_pair("noise", 1e-5, 1e-4, 2e5, 1e5), planar_setup)).met is False


def test_horizon_choice_picks_the_cheapest_setting_within_10x(planar_setup) -> None:
    main = _result([_rec("PD", "noise", 1e-2, 100.0)] + _pair("noise", 1e-5, 1e-4, 3e4, 1e5), planar_setup)
    sweep = [
        (1.0, 0.3, 3e4, 4e-6),
        (50.0, 0.05, 900.0, 5e-5),
        (20.0, 0.0, 500.0, 5e-2),
        (10.0, 0.0, 1001.0, 2e-2),
    ]  # (h'/h, alpha, chattering under noise, RMSE under the step)
    rows = []
    for n, a, chat, step_rmse in sweep:
        rows.append(_rec(f"h{n} a{a}", "noise", 1.2e-5, chat, "implicit", periods=n, alpha=a))
        rows.append(_rec(f"h{n} a{a}", "matched step", step_rmse, 10.0, "implicit", periods=n, alpha=a))
    choice = horizon_choice(main, _result(rows, planar_setup))
    assert choice.verdict.met is True and choice.reference is not None and choice.reference.controller == "PD"
    assert [r.horizon_periods for r in choice.qualifying] == [50.0, 20.0]  # 1001 > 10 x 100 is out
    assert choice.chosen is not None and choice.chosen.disturbance_gain == 0.05  # the lower cost under the step
    assert choice.chosen_cost is not None and choice.chosen_cost.rmse == 5e-5
    assert choice.default_cost is not None and choice.default_cost.rmse == 4e-6
    rough = [r for r in rows if r.chattering > 1000.0 or r.scenario != "noise"]
    missed = horizon_choice(main, _result(rough, planar_setup))
    assert missed.verdict.met is False and missed.chosen is None


def test_best_rmse_verdict_names_who_beats_implicit(planar_setup) -> None:
    won = _pair("matched step", 1e-6, 1e-3) + [_rec("SMC", "matched step", 1e-2, 10.0)]
    lost = _pair("payload +20%", 1e-4, 1e-5, chat_exp=5e4) + [_rec("SMC", "payload +20%", 1e-2, 10.0)]
    verdicts = {v.scenario: v for v in best_rmse_verdicts(_result(won + lost, planar_setup))}
    assert verdicts["matched step"].met is True
    assert verdicts["payload +20%"].met is False
    assert verdicts["payload +20%"].detail.startswith("exp beats it") and "switches" in verdicts["payload +20%"].detail


def test_report_says_missed_plainly(planar_setup, tmp_path: Path) -> None:
    records = _pair("matched step", 1e-4, 5e-4) + [_rec("PD", "matched step", 1e-2, 1.0)]
    write_report(_result(records, planar_setup), tmp_path, None, "synthetic")
    report = (tmp_path / "report.md").read_text()
    assert "- MISSED: implicit r=1 RMSE at least 10x below explicit r=1, matched step" in report
    assert "target(s) missed: " in report
