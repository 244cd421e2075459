"""The comparison campaign: every run recorded (failures too), any Executor, reports from numbers."""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import pickle
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import cast

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_apps.studies import campaign
from pbsmc_apps.studies.campaign.report import (
    best_per_scenario,
    best_rmse_verdicts,
    chattering_at_equal_error,
    horizon_choice,
    noise_verdict,
    realistic_findings,
    realistic_section,
    rmse_verdicts,
    smoothness_verdicts,
    write_report,
)
from pbsmc_apps.studies.campaign.tuning import CT_GMO_FAMILY, CT_INTEGRAL_FAMILY
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController, ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.kpes import KPESController
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.controllers.pd_gravity import PDGravityController, pd_gravity_gains
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN, ImplicitStep
from pbsmc_robot.potentials import NormPotential
from pbsmc_robot.simulation.disturbances import SineDisturbance, StepDisturbance

STEP = campaign.Scenario("matched step", matched="step")


@pytest.fixture(scope="module")
def planar_setup() -> campaign.CampaignSetup:
    return campaign.default_setup(load_arm("planar"), duration=1.5)


def test_campaign_runs_every_controller_through_the_given_executor(planar_setup, tmp_path: Path) -> None:
    scenarios = (campaign.Scenario("exact"), STEP)
    result = campaign.run_campaign(planar_setup, scenarios=scenarios, executor=ThreadPoolExecutor(2), progress=False)
    labels = list(campaign.controller_specs())
    # controller-major, in the registry's order, one row per scenario
    assert [(r.controller, r.scenario) for r in result.records] == [(c, s.name) for c in labels for s in scenarios]
    assert {r.status for r in result.records} == {"ok"}
    # the disturbance really acts: every controller tracks worse under it
    by = {(r.controller, r.scenario): r for r in result.records}
    assert all(by[(c, "matched step")].rmse > by[(c, "exact")].rmse for c in labels)
    written = write_report(result, tmp_path, None, "planar")
    assert all(p.exists() for p in written)
    rows = list(csv.DictReader(io.StringIO((tmp_path / "table.csv").read_text())))
    assert [(row["controller"], row["family"]) for row in rows] == [(r.controller, r.family) for r in result.records]
    assert json.loads(rows[0]["params"]) == result.records[0].params
    # standard JSON: the nan parameters of the non-PBSMC rows are written as null, not NaN
    records = json.loads((tmp_path / "records.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert {row["discretization"] for row in records["campaign"]} == {"explicit", "implicit", ""}
    assert {row["family"] for row in records["campaign"]} == set(campaign.FAMILIES) - {campaign.CUSTOM_FAMILY}
    assert all(row["params"] for row in records["campaign"])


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
    assert {r.family for r in result.records} == {campaign.PBSMC_FAMILY}
    explicit = campaign.controller_specs("explicit")
    pbsmc = [f for f in explicit.values() if isinstance(f, campaign.PBSMCFactory)]
    assert sorted((f.r, f.discretization) for f in pbsmc) == [(1.0, "explicit"), (1.3, "explicit")]


def test_controller_at_another_control_rate_gets_the_matching_period(planar_setup) -> None:
    slow = campaign.Scenario("250 Hz", control_rate=250.0)
    ctrl = campaign.build_controller(planar_setup, campaign.PBSMCFactory(1.0, horizon_periods=10.0), slow)
    assert ctrl.period == pytest.approx(1 / 250) and ctrl.discretization.horizon == pytest.approx(10 / 250)
    # simulate refuses an implicit controller whose period is not 1/control_rate: the run must be ok
    record = campaign.run_one(campaign.with_duration(planar_setup, 0.5), "imp", campaign.PBSMCFactory(1.0), slow)
    assert record.status == "ok", record.message
    assert record.control_period == pytest.approx(1 / 250) and record.horizon_periods == pytest.approx(1.0)
    assert record.family == campaign.PBSMC_FAMILY and record.params["horizon"] == pytest.approx(1 / 250)


def test_every_factory_pickles_for_process_pools() -> None:
    for registry in campaign.REGISTRIES:
        for discretization in ("implicit", "explicit"):
            for label, factory in campaign.registry_specs(registry, discretization).items():
                assert pickle.loads(pickle.dumps(factory)) == factory, label


def test_horizon_sweep_covers_h_to_50h_and_a_longer_horizon_passes_less_noise(planar_setup) -> None:
    specs = {
        label: f
        for label, f in campaign.horizon_specs().items()
        if cast(campaign.PBSMCFactory, f).observer_ratio is None
    }
    factories = [f for f in specs.values() if isinstance(f, campaign.PBSMCFactory)]
    assert len(factories) == len(specs)
    assert {f.discretization for f in factories} == {"implicit"}
    assert min(f.horizon_periods for f in factories) == 1.0 and max(f.horizon_periods for f in factories) == 50.0
    gains = {f.disturbance_gain for f in factories}
    assert DEFAULT_DISTURBANCE_GAIN in gains and 0.0 in gains
    # every horizon with every alpha, once
    pairs = [(f.horizon_periods, f.disturbance_gain) for f in factories]
    assert sorted(pairs) == sorted(itertools.product(campaign.HORIZON_PERIODS, campaign.HORIZON_DISTURBANCE_GAINS))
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


def test_horizon_sweep_compares_the_one_sample_estimate_with_the_momentum_observer(planar_setup) -> None:
    """h' = h under the 20% payload: alpha 0, alpha 0.3 and alpha 0 + K_O = 10 omega; the main registry has none.

    Measured (planar, omega = 5 rad/s, 1.5 s): RMSE 3.0e-4 rad (alpha 0), 3.8e-5 (observer), 1.0e-5
    (alpha 0.3): here the potential's reach covers the payload and the one-sample estimate is the better one.
    """
    assert all(cast(campaign.PBSMCFactory, f).observer_ratio is None
               for f in campaign.controller_specs().values() if isinstance(f, campaign.PBSMCFactory))  # fmt: skip
    specs = campaign.horizon_specs()
    observed = {label: f for label, f in specs.items() if cast(campaign.PBSMCFactory, f).observer_ratio is not None}
    pairs = {(cast(campaign.PBSMCFactory, f).horizon_periods, cast(campaign.PBSMCFactory, f).disturbance_gain)
             for f in observed.values()}  # fmt: skip
    assert (1.0, 0.0) in pairs and {a for _, a in pairs} == {0.0}
    one_sample = "PBSMC r=1 s=2 implicit h'=1h alpha=0.3"
    off = "PBSMC r=1 s=2 implicit h'=1h alpha=0"
    gmo = "PBSMC r=1 s=2 implicit h'=1h alpha=0 gmo=10w"
    assert one_sample in specs and off in specs and gmo in observed
    payload = campaign.Scenario("payload +20%", payload_fraction=0.2)
    result = campaign.run_campaign(planar_setup, [off, gmo], (payload,), registry="horizon",
                                   executor=ThreadPoolExecutor(2), progress=False)  # fmt: skip
    by = {r.controller: r for r in result.records}
    assert {r.status for r in result.records} == {"ok"}
    assert by[gmo].params["momentum_observer"] == pytest.approx(10 * planar_setup.bandwidth)
    assert by[gmo].rmse < 0.25 * by[off].rmse  # the observer as the estimate alpha 0 lacks: 3.8e-5 against 3.0e-4
    # the sweep's tables and verdicts read the rows without the observer; observer_rows finds these
    assert [r.controller for r in campaign.tables.observer_rows(result.records)] == [gmo]
    assert campaign.tables.find_pbsmc(result.records, "implicit", 1.0, disturbance_gain=0.0) == [by[off]]


def test_a_failing_run_is_a_row_not_an_exception(planar_setup) -> None:
    def broken(setup: campaign.CampaignSetup):
        raise ValueError("gains out of range")

    record = campaign.run_one(planar_setup, "broken", broken, campaign.Scenario("exact"))
    assert record.status == "failed" and "gains out of range" in record.message and np.isnan(record.rmse)
    assert record.family == campaign.CUSTOM_FAMILY and record.params == {}  # a plain callable describes nothing


def test_diverging_run_is_recorded_as_diverged(planar_setup) -> None:
    from pbsmc_robot.controllers.pd_gravity import PDGravityController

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
    assert {row["discretization"] for row in rows} == {"implicit", "explicit"}
    smc = sorted((r for r in result.records if r.family == campaign.SMC_FAMILY), key=lambda r: r.rmse)
    assert [r.params["boundary_layer_scale"] for r in smc] == [0.01, 0.1, 1.0]  # a wider layer tracks worse
    comparable = [row for row in rows if row["ratio"] == row["ratio"]]
    assert comparable  # the implicit r = 1.6 point falls inside the SMC's error range on this arm
    for row in comparable:
        assert smc[0].rmse <= row["rmse"] <= smc[-1].rmse
        assert min(r.chattering for r in smc) <= row["smc_chattering"] <= max(r.chattering for r in smc)


def test_unknown_controller_is_refused(planar_setup) -> None:
    with pytest.raises(ValueError, match="unknown controllers"):
        campaign.run_campaign(planar_setup, ["nope"], progress=False)


# ------------------------------------------------------------ verdicts on synthetic records


def _rec(controller: str, scenario: str, rmse: float, chattering: float, law: str = "", r: float = 1.0,
         periods: float = 1.0, alpha: float = DEFAULT_DISTURBANCE_GAIN, family: str | None = None,
         status: str = "ok", torque_rms: float = math.nan, params: dict | None = None) -> campaign.RunRecord:  # fmt: skip
    """A hand-made record; ``law`` (a discretization) makes it a PBSMC row, else ``family`` says what it is."""
    nan = math.nan
    implicit = law == "implicit"
    return campaign.RunRecord(
        controller, scenario, status, "", rmse, nan, chattering, torque_rms, nan, nan, 0, 0.0, discretization=law,
        r=r if law else nan, s=2.0 if law else nan, horizon=periods * 1e-3 if implicit else nan,
        disturbance_gain=alpha if implicit else nan, control_period=1e-3,
        family=family or (campaign.PBSMC_FAMILY if law else campaign.PD_GRAVITY_FAMILY), params=params or {},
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
        _rec("smooth law", "unmatched", 1e-5, 2.0, family=campaign.KPES_FAMILY),
        _rec("KPES (Lemma 1)", "unmatched", 1e-5, 9.0, family=campaign.SLOTINE_LI_FAMILY),  # not KPES, whatever its label
        _rec("imp", "noise", 1e-5, 1e3, "implicit"), _rec("PD", "noise", 1e-2, 1.0),
    ]  # fmt: skip
    verdicts = {v.scenario: v for v in smoothness_verdicts(_result(records, planar_setup))}
    assert set(verdicts) == {"exact", "unmatched"}
    assert verdicts["exact"].met is True and verdicts["unmatched"].met is False
    # the same-surface smooth law, for the why: found by its family, cited by its label
    assert "smooth law, the same surface and factor" in verdicts["unmatched"].detail
    assert "varies 2 N m/s" in verdicts["unmatched"].detail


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
    findings = json.loads((tmp_path / "records.json").read_text())["findings"]  # what the report's sentences say
    assert [(v["word"], v["target"], v["scenario"]) for v in findings["verdicts"] if v["met"] is False] == [
        ("MISSED", "implicit r=1 RMSE at least 10x below explicit r=1", "matched step")
    ]


def test_best_per_scenario_on_records_whose_best_is_known(planar_setup) -> None:
    records = [
        _rec("a", "exact", 3e-3, 1.0),
        _rec("b", "exact", 1e-3, 1.0),  # the best
        _rec("c", "exact", 1e-3, 1.0),  # ties with b, comes later: b stays
        _rec("d", "exact", 1e-9, 1.0, status="diverged"),  # lower, but did not finish
        _rec("e", "exact", math.nan, 1.0),  # status ok, no RMSE
        _rec("f", "payload +20%", math.nan, 1.0),
        _rec("g", "payload +20%", 2e-2, 1.0),  # the only finite one
        _rec("h", "noise", 1e-6, 1.0, status="failed"),  # no successful run: no entry
    ]
    best = best_per_scenario(_result(records, planar_setup))
    assert {s: r.controller for s, r in best.items()} == {"exact": "b", "payload +20%": "g"}


def test_report_finds_rows_by_family_not_by_label(planar_setup, tmp_path: Path) -> None:
    # the computed-torque, SMC and PBSMC rows under labels the code never saw; decoys named like others
    ct = campaign.COMPUTED_TORQUE_FAMILY
    step = [
        _rec("CT (tuned)", "matched step", 1e-6, 1.0, family=ct, torque_rms=1.0),
        _rec("computed torque", "matched step", 1e-2, 5.0, family=campaign.SLOTINE_LI_FAMILY, torque_rms=2.0),
        _rec("law A", "matched step", 1e-4, 50.0, "implicit", torque_rms=3.0),
        _rec("law B", "matched step", 1e-3, 5e4, "explicit", torque_rms=3.0),
    ]
    write_report(_result(step, planar_setup), tmp_path, None, "relabelled")
    report = (tmp_path / "report.md").read_text()
    assert "Computed torque has the lowest tracking error in: matched step; the smoothest torque in: matched step; " \
           "the lowest RMS torque in: matched step." in report  # fmt: skip
    findings = json.loads((tmp_path / "records.json").read_text())["findings"]  # what the report's sentences say
    assert findings["chattering_over_computed_torque"] == {"law A": ["matched step"], "law B": ["matched step"]}
    rmse = [v for v in findings["verdicts"] if v["target"] == "implicit r=1 RMSE at least 10x below explicit r=1"]
    assert [(v["scenario"], v["word"]) for v in rmse if v["met"] is not None] == [("matched step", "met")]
    # the trade-off: SMC found by family, PBSMC by family and discretization
    smc = campaign.SMC_FAMILY
    sweep = [
        _rec("wide layer", "matched step", 1e-1, 1.0, family=smc, params={"boundary_layer_scale": 1.0}),
        _rec("narrow layer", "matched step", 1e-3, 100.0, family=smc, params={"boundary_layer_scale": 0.01}),
        _rec("SMC decoy", "matched step", 1e-2, 1e9),  # named like an SMC, a PD row: not on the curve
        _rec("law C", "matched step", 1e-2, 5.0, "implicit", r=1.3),  # the curve gives 10 at 1e-2: 0.5x
        _rec("law D", "matched step", 1e-2, 20.0, "explicit", r=1.9),  # 2x
        _rec("law E", "matched step", 1e-5, 1.0, "implicit", r=1.6),  # outside the SMC's range
        _rec("law F", "matched step", 1e-2, 1.0, "implicit", r=1.0),  # r = 1: not in the comparison
    ]
    tradeoff = _result(sweep, planar_setup)
    rows = {row["controller"]: row for row in chattering_at_equal_error(tradeoff, "matched step")}
    assert set(rows) == {"law C", "law D", "law E"}
    assert rows["law C"]["smc_chattering"] == pytest.approx(10.0) and rows["law C"]["ratio"] == pytest.approx(0.5)
    assert rows["law D"]["ratio"] == pytest.approx(2.0) and rows["law D"]["discretization"] == "explicit"
    assert math.isnan(rows["law E"]["ratio"])
    write_report(_result(step, planar_setup), tmp_path, tradeoff, "relabelled")
    counts = json.loads((tmp_path / "records.json").read_text())["findings"]["tradeoff"]["matched step"]
    assert counts["wins"] == {"implicit": {"wins": 1, "of": 1}, "explicit": {"wins": 0, "of": 1}}  # C wins, D does not
    assert (counts["points"], counts["comparable"]) == (3, 2)  # law E is outside the SMC's error range
    assert counts["smc_floor"] == pytest.approx(1e-3) and counts["below_floor"] == ["law E"]


def test_every_registry_factory_declares_its_family_and_the_params_it_builds_with(planar_setup) -> None:
    setup = campaign.with_duration(planar_setup, 1.0)
    w = setup.bandwidth
    m0 = np.diag(setup.robot.inertia(setup.q0))
    main = {
        "PBSMC r=1 s=2 explicit": campaign.PBSMC_FAMILY, "PBSMC r=1 s=2 implicit": campaign.PBSMC_FAMILY,
        "PBSMC r=1.3 s=2 implicit": campaign.PBSMC_FAMILY, "KPES (Lemma 1)": campaign.KPES_FAMILY,
        "computed torque": campaign.COMPUTED_TORQUE_FAMILY, "ct-integral": CT_INTEGRAL_FAMILY,
        "ct-gmo": CT_GMO_FAMILY, "PD + gravity": campaign.PD_GRAVITY_FAMILY,
        "Slotine-Li": campaign.SLOTINE_LI_FAMILY, "SMC boundary layer": campaign.SMC_FAMILY,
    }  # fmt: skip
    assert {label: campaign.describe(f, setup)[0] for label, f in campaign.controller_specs().items()} == main
    slow = campaign.Scenario("250 Hz", control_rate=250.0)
    for registry in campaign.REGISTRIES:
        for discretization in ("implicit", "explicit"):
            for label, factory in campaign.registry_specs(registry, discretization).items():
                family, params = campaign.describe(factory, replace(setup, control_rate=slow.control_rate))
                assert family in campaign.FAMILIES and family != campaign.CUSTOM_FAMILY, label
                ctrl = campaign.build_controller(setup, factory, slow)
                if family == campaign.PBSMC_FAMILY:
                    f = cast(campaign.PBSMCFactory, factory)
                    assert isinstance(ctrl, PBSMCController) and params["discretization"] == ctrl.discretization.name
                    assert ctrl.period == pytest.approx(1 / 250), label
                    assert (params["k"], params["r"], params["s"]) == (w / 2, f.r, f.s), label
                    pot = cast(NormPotential, ctrl.potential)
                    assert (pot.k, pot.r, pot.s) == (w / 2, f.r, f.s), label
                    if f.discretization == "implicit":
                        step = ctrl.discretization
                        assert isinstance(step, ImplicitStep), label
                        assert params["horizon"] == pytest.approx(f.horizon_periods / 250) == step.horizon, label
                        assert params["disturbance_gain"] == step.disturbance_gain, label
                    else:
                        assert "horizon" not in params and "disturbance_gain" not in params, label
                    observer = ctrl.momentum_residual
                    if f.observer_ratio is None:
                        assert observer is None and "momentum_observer" not in params, label
                    else:
                        assert observer is not None and params["observer_ratio"] == f.observer_ratio, label
                        assert params["momentum_observer"] == pytest.approx(f.observer_ratio * w), label
                        np.testing.assert_array_equal(observer.gain, params["momentum_observer"])
                elif family == campaign.SMC_FAMILY:
                    assert isinstance(ctrl, BoundaryLayerSMC)
                    scale = cast(campaign.SMCFactory, factory).boundary_layer_scale
                    assert params["boundary_layer_scale"] == scale and ctrl.boundary_layer == pytest.approx(scale * w)
                    assert params["boundary_layer"] == pytest.approx(scale * w), label
                    np.testing.assert_allclose(ctrl.gain, 0.2 * w**2 * m0)
                elif family == campaign.KPES_FAMILY:
                    assert isinstance(ctrl, KPESController) and params == {"k": w, "damping": w}
                elif family == campaign.COMPUTED_TORQUE_FAMILY:
                    assert isinstance(ctrl, ComputedTorqueController) and params == {"kp": w**2, "kd": 2 * w}
                    np.testing.assert_allclose(ctrl.kp, w**2 * np.eye(setup.robot.nv))
                elif family == CT_INTEGRAL_FAMILY:
                    assert isinstance(ctrl, ComputedTorqueIntegral)
                    assert params == {"kp": 3 * w**2, "kd": 3 * w, "ki": w**3}
                elif family == CT_GMO_FAMILY:
                    assert isinstance(ctrl, ComputedTorqueGMO) and params["observer_gain"] == 10 * w
                elif family == campaign.PD_GRAVITY_FAMILY:
                    assert isinstance(ctrl, PDGravityController) and params["rule"] == "sampled"
                    kp, kd = pd_gravity_gains(setup.robot, w, 1 / 250)
                    np.testing.assert_allclose(np.diag(ctrl.kp), kp)
                    np.testing.assert_allclose(np.diag(ctrl.kd), kd)
                else:
                    assert isinstance(ctrl, SlotineLiController) and params["slope"] == w
                    np.testing.assert_allclose(np.diag(ctrl.kd), w * m0)


def test_scenarios_apply_their_disturbances_and_noise(planar_setup) -> None:
    q, p = planar_setup.q0, np.zeros(planar_setup.robot.nv)  # the disturbances depend on t only
    scale = planar_setup.disturbance_scale
    assert campaign.Scenario("exact").simulation_options(planar_setup) == {}
    assert campaign.Scenario("exact").plant(planar_setup) is None
    step = STEP.simulation_options(planar_setup)["matched_disturbance"]
    assert isinstance(step, StepDisturbance)
    np.testing.assert_array_equal(step(0.999, q, p), np.zeros_like(scale))
    np.testing.assert_array_equal(step(1.0, q, p), scale)
    sine = campaign.Scenario("s", matched="sine").simulation_options(planar_setup)["matched_disturbance"]
    np.testing.assert_allclose(sine(0.125, q, p), scale)  # 2 Hz: the crest at 1/8 s
    unmatched = campaign.Scenario("u", unmatched=True).simulation_options(planar_setup)["unmatched_disturbance"]
    np.testing.assert_allclose(unmatched(1 / 6, q, p), np.full(planar_setup.robot.nv, 0.05))  # 1.5 Hz
    assert campaign.NOISE_SCENARIO.simulation_options(planar_setup) == {"noise_q": 1e-4, "noise_v": 1e-3}
    heavy = campaign.Scenario("payload", payload_fraction=0.2).plant(planar_setup)
    mass = [sum(i.mass for i in arm.model.inertias) for arm in (planar_setup.robot, heavy) if arm is not None]
    assert len(mass) == 2 and mass[1] == pytest.approx(1.2 * mass[0])
    d = pickle.loads(pickle.dumps(SineDisturbance(np.array([1.0, 2.0]), 0.5)))
    np.testing.assert_allclose(d(0.5, q, p), [1.0, 2.0])


def test_engine_and_sensor_scenarios_pass_their_options(planar_setup) -> None:
    engine = campaign.Scenario("mujoco rk4", engine="mujoco", mujoco_integrator="rk4")
    sensor = campaign.Scenario("encoders", sensor="franka-like")
    assert engine.simulation_options(planar_setup) == {"engine": "mujoco", "mujoco_integrator": "rk4"}
    assert sensor.simulation_options(planar_setup) == {"sensor": "franka-like"}
    assert campaign.Scenario("exact").simulation_options(planar_setup) == {}
    names = {s.name for s in campaign.FULL_SCENARIOS}
    assert {"mujoco rk4", "encoders"} <= names and {"mujoco rk4", "encoders"} <= {
        s.name for s in campaign.QUICK_SCENARIOS
    }


def test_encoder_run_follows_the_sensor(planar_setup) -> None:
    """The encoder scenario's run sees quantized measurements: its error differs from the exact run's."""
    factory = campaign.controller_specs()["computed torque"]
    exact = campaign.run_one(planar_setup, "computed torque", factory, campaign.Scenario("exact"))
    measured = campaign.run_one(planar_setup, "computed torque", factory, campaign.ENCODER_SCENARIO)
    assert exact.status == measured.status == "ok"
    assert measured.rmse > 2 * exact.rmse  # one period of delay and 2^19 counts cost accuracy


def test_realistic_section_names_who_stays_best(planar_setup) -> None:
    records = [
        _rec("A", "exact", 1e-6, 1.0, family=campaign.COMPUTED_TORQUE_FAMILY),
        _rec("B", "exact", 2e-6, 1.0, family=campaign.KPES_FAMILY),
        _rec("A", "encoders", 5e-4, 1.0, family=campaign.COMPUTED_TORQUE_FAMILY),
        _rec("B", "encoders", 3e-4, 1.0, family=campaign.KPES_FAMILY),
        _rec("A", "mujoco rk4", 1e-6, 1.0, family=campaign.COMPUTED_TORQUE_FAMILY),
        _rec("B", "mujoco rk4", math.nan, math.nan, family=campaign.KPES_FAMILY, status="failed"),
    ]
    found = realistic_findings(_result(records, planar_setup))  # what the section's lines say
    assert found["encoders"] == {"best": "B", "best_rmse": 3e-4, "exact_best": "A", "failed": 0, "skipped": 0}
    assert found["mujoco rk4"] == {"best": "A", "best_rmse": 1e-6, "exact_best": "A", "failed": 1, "skipped": 0}
    assert realistic_section(_result(records, planar_setup), None)[0] == "## Realistic measurements and a second engine"
    assert realistic_section(_result(records[:2], planar_setup), None) == []
