"""Section 6 reproduced: the finite-time bound, the verdicts, the command, the example, the report.

The verdicts are checked on records built by hand, whose status and measured numbers are
known by construction (a passing and a failing case per claim, and the thresholds' edges);
on the real (short) reproduction their measured numbers are recomputed from the result
arrays by loops over the samples, and the paper's claims that the simulation confirms are
checked as statuses.
"""

from __future__ import annotations

import json
import math
import runpy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pbsmc_apps import cli
from pbsmc_apps.studies.reproduction import (
    FIGURE_FILES,
    RunRecord,
    Status,
    Verdict,
    all_verdicts,
    reaching_time_bound,
    reproduce_paper,
)
from pbsmc_apps.studies.reproduction import report as rp
from pbsmc_apps.studies.reproduction import verdicts as vd
from pbsmc_apps.studies.reproduction.section6 import time_within
from pbsmc_robot import NormPotential

REPO = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PAPER_KEYS = ["finite_time", "paper_reaching_time", "simultaneity", "chattering", "monotone_storage", "tracking"]
IMPLICIT_KEYS = ["implicit_chattering", "implicit_reaches_zero", "implicit_reaching_time"]


@pytest.fixture(scope="module")
def short_reproduction(tmp_path_factory: pytest.TempPathFactory):
    """A short reproduction (both potentials, two rates, both laws) shared by the tests of this module."""
    return reproduce_paper(tmp_path_factory.mktemp("paper"), duration=0.6, control_rates=(500.0, 1000.0))


# ---------------------------------------------------------------- hand-built records
PANEL_RS = {"a": (1.3, 2.0), "b": (1.0, 1.0)}


def record(panel: str, rate: float = 1000.0, law: str = "explicit", **changes: Any) -> dict:
    """A metrics.json run record with chosen numbers: a run that passes every claim unless changed.

    ``changes`` override the record's keys or, for keys of its ``metrics``, those.
    """
    r, s = PANEL_RS[panel]
    metrics: dict[str, Any] = {
        "reaching_time": [0.50, 0.52] if panel == "a" else [0.30, 0.90],
        "sliding_band": [1e-3, 2e-3],
        "chattering_index_total": 100.0 if panel == "a" else 1000.0,
        "peak_torque_rate": [50.0, 40.0],
        "hamiltonian_increases": 0,
        "hamiltonian_initial": 5.0,
        "hamiltonian_final": 1e-3,
        "hamiltonian_max_increase": 0.0,
        "hamiltonian_total_increase": 0.0,
        "hamiltonian_first_increase_time": None,
        "tracking_rmse": [1e-4, 2e-4],
        "tracking_max_error": [2e-3, 4e-3],
        "settling_time": 5.0,
    }
    rec: dict[str, Any] = {
        "panel": panel,
        "discretization": law,
        "r": r,
        "s": s,
        "control_rate": rate,
        "samples": 10001,
        "status": "ok",
        "wall_time": 0.5,
        "reaching_time_bound": 1.0,
        "desired_range": [1.0, 2.0],
        "lambda_min_along_run": 2.0,
        "sigma_residual": [1e-3, 2e-3],
        "sigma_final": [1e-3, 1e-3],
    }
    if law == "implicit":
        metrics["chattering_index_total"] = 0.2
        rec.update(sigma_residual=[1e-7, 2e-7], sigma_final=[1e-8, 1e-8], horizon=1.0 / rate)
    for key, value in changes.items():
        (metrics if key in metrics else rec)[key] = value
    metrics["reaching_time_max"] = None if None in metrics["reaching_time"] else max(metrics["reaching_time"])
    rec["metrics"] = metrics
    return rec


def grid(rates: tuple[float, ...] = (1000.0,), laws: tuple[str, ...] = ("explicit",), **changes: Any) -> list[dict]:
    """Both panels at every rate and law, with the same changes."""
    return [record(p, f, law, **changes) for f in rates for law in laws for p in "ab"]


def measured_of(verdict: Verdict, name: str) -> list[float]:
    """``name`` measured by each check of the verdict, in order."""
    return [c.measured[name] for c in verdict.checks]


def test_the_hand_built_records_read_as_typed_records() -> None:
    rec = RunRecord.from_dict(record("b", 500.0, "implicit", reaching_time=[0.3, None]))
    assert (rec.panel, rec.r, rec.s, rec.control_rate, rec.discretization) == ("b", 1.0, 1.0, 500.0, "implicit")
    assert rec.reaching_time == (0.3, math.inf) and math.isinf(rec.reaching_time_max)  # null: never
    assert math.isinf(rec.hamiltonian_first_increase_time) and rec.horizon == pytest.approx(2e-3)
    band = RunRecord.from_dict(record("a", sliding_band=[None, 1e-3])).sliding_band
    assert math.isnan(band[0]) and band[1] == 1e-3
    old = record("a")
    del old["discretization"], old["sigma_residual"]
    assert vd.discretization(old) == "explicit" and RunRecord.from_dict(old).sigma_residual is None


def test_status_of_the_comparisons() -> None:
    assert Status.of([True, True]) is Status.CONFIRMED
    assert Status.of([True, False]) is Status.PARTLY
    assert Status.of([False, False]) is Status.NOT_CONFIRMED
    assert Status.of([]) is Status.NOT_CONFIRMED
    # The text of the report and of metrics.json.
    assert [s.value for s in Status] == ["confirmed", "partly confirmed", "not confirmed"]
    assert f"{Status.PARTLY:>17}" == " partly confirmed" and Status.CONFIRMED == "confirmed"


# ---------------------------------------------------------------- each claim, both sides
def test_finite_time_within_later_than_and_without_the_bound() -> None:
    good = vd.finite_time(grid())
    assert good.status is Status.CONFIRMED
    assert measured_of(good, "reaching_time_max") == [0.52, 0.90] and measured_of(good, "bound") == [1.0, 1.0]
    assert good.measured["excess_max"] == pytest.approx(0.90 - 1.0)
    late = vd.finite_time([record("a"), record("b", reaching_time_bound=0.8)])
    assert late.status is Status.PARTLY and late.measured["excess_max"] == pytest.approx(0.90 - 0.8)
    assert late.checks[1].conditions == {"reached": True, "within_bound": False}
    never = vd.finite_time([record("a", reaching_time=[0.5, None]), record("b", reaching_time_bound=0.1)])
    assert never.status is Status.NOT_CONFIRMED and math.isinf(never.measured["excess_max"])
    assert never.checks[0].conditions == {"reached": False, "within_bound": False}
    assert vd.finite_time([record("b", reaching_time_bound=None)]).status is Status.CONFIRMED  # null: no bound


def test_paper_reaching_time_within_its_tolerance() -> None:
    near = vd.paper_reaching_time([record("a", reaching_time=[0.9, 0.75]), record("b", reaching_time=[0.5, 1.29])])
    assert near.status is Status.CONFIRMED and near.thresholds == {"paper_time": 1.0, "tolerance": 0.3}
    assert near.measured == {"reaching_time_min": 0.9, "reaching_time_max": 1.29}
    early = vd.paper_reaching_time(grid())  # 0.52 s and 0.90 s: (a) is 48% early
    assert early.status is Status.PARTLY and [c.passed for c in early.checks] == [False, True]
    assert vd.paper_reaching_time(grid(reaching_time=[0.1, 0.13])).status is Status.NOT_CONFIRMED
    # Against another paper time, the same records pass.
    assert vd.paper_reaching_time(grid(reaching_time=[0.1, 0.13]), paper_time=0.12).status is Status.CONFIRMED


def test_simultaneity_reads_the_spread_of_the_reaching_times() -> None:
    good = vd.simultaneity(grid())
    assert good.status is Status.CONFIRMED
    (check,) = good.checks
    assert check.measured["spread_a"] == pytest.approx((0.52 - 0.50) / 0.52)
    assert check.measured["spread_b"] == pytest.approx((0.90 - 0.30) / 0.90)
    edge = vd.simultaneity([record("a", reaching_time=[0.9, 1.0]), record("b")])  # spread 10%: still simultaneous
    assert edge.status is Status.CONFIRMED
    both_together = vd.simultaneity([record("a"), record("b", reaching_time=[0.88, 0.90])])
    assert both_together.status is Status.NOT_CONFIRMED
    assert both_together.checks[0].conditions == {"simultaneous": True, "independent": False}
    # Judged per rate: one rate of two fails.
    rates = grid((500.0, 1000.0))
    rates[0]["metrics"]["reaching_time"] = [0.2, 0.6]  # (a) at 500 Hz: 67% apart
    mixed = vd.simultaneity(rates)
    assert mixed.status is Status.PARTLY and mixed.measured["spread_a_max"] == pytest.approx(2 / 3)


def test_chattering_ratio_against_its_factor() -> None:
    good = vd.chattering(grid())
    assert good.status is Status.CONFIRMED and measured_of(good, "ratio") == [10.0]
    assert good.thresholds == {"factor": 2.0}
    low = vd.chattering([record("a"), record("b", chattering_index_total=150.0)])
    assert low.status is Status.NOT_CONFIRMED and low.measured == {"ratio_min": 1.5, "ratio_max": 1.5}
    two = grid((500.0, 1000.0))
    two[3]["metrics"]["chattering_index_total"] = 199.0  # (b) at 1 kHz: 1.99 times (a)
    mixed = vd.chattering(two)
    assert mixed.status is Status.PARTLY and mixed.measured == {"ratio_min": 1.99, "ratio_max": 10.0}
    assert measured_of(mixed, "peak_rate_b") == [50.0, 50.0]


def _rising(rises: int, largest: float, **changes: Any) -> dict[str, Any]:
    return {"hamiltonian_increases": rises, "hamiltonian_max_increase": largest,
            "hamiltonian_total_increase": rises * largest, "hamiltonian_first_increase_time": 1.5, **changes}  # fmt: skip


def test_monotone_storage_without_rises_with_shrinking_and_with_steady_rises() -> None:
    flat = vd.monotone_storage(grid((500.0, 1000.0)))
    assert flat.status is Status.CONFIRMED and flat.trends == ()
    assert flat.measured["rises_max"] == 0.0 and flat.measured["max_increase_fraction"] == 0.0
    shrinking = [record(p, f, **_rising(7, 1e-2 if f == 500.0 else 1e-4)) for f in (500.0, 1000.0) for p in "ab"]
    partly = vd.monotone_storage(shrinking)
    assert partly.status is Status.PARTLY
    assert partly.measured["shrink_a"] == pytest.approx(100.0) and partly.measured["shrink_b"] == pytest.approx(100.0)
    assert partly.measured["max_increase_fraction"] == pytest.approx(1e-2 / 5.0)
    steady = [record(p, f, **_rising(7, 1e-2 if p == "b" or f == 500.0 else 1e-4)) for f in (500.0, 1000.0)
              for p in "ab"]  # fmt: skip
    verdict = vd.monotone_storage(steady)
    assert verdict.status is Status.NOT_CONFIRMED
    assert [t.passed for t in verdict.trends] == [True, False] and verdict.measured["shrink_b"] == 1.0
    one_rate = vd.monotone_storage(grid(**_rising(3, 1e-3)))
    assert one_rate.status is Status.NOT_CONFIRMED and one_rate.measured["control_rates"] == 1.0


def test_tracking_error_against_its_share_of_the_range() -> None:
    good = vd.tracking(grid())
    assert good.status is Status.CONFIRMED
    assert measured_of(good, "error_share") == [pytest.approx(2e-3), pytest.approx(2e-3)]  # 2e-3 / 1, 4e-3 / 2
    off = vd.tracking([record("a"), record("b", tracking_max_error=[2e-3, 0.05])])
    assert off.status is Status.PARTLY and [c.passed for c in off.checks] == [True, False]
    assert off.measured["error_share_max"] == pytest.approx(0.025) and off.measured["error"] == 0.05
    assert off.measured["settling_time"] == 5.0
    assert vd.tracking(grid(tracking_max_error=[0.5, None])).status is Status.NOT_CONFIRMED  # null: never within


def test_implicit_chattering_ratio_against_its_fraction() -> None:
    laws = ("explicit", "implicit")
    good = vd.implicit_chattering(grid(laws=laws))
    assert good.status is Status.CONFIRMED
    assert measured_of(good, "ratio") == [pytest.approx(0.2 / 100), pytest.approx(0.2 / 1000)]
    records = grid(laws=laws)
    records[2]["metrics"]["chattering_index_total"] = 1.01  # (a): 1.01% of the explicit 100 N m/s
    partly = vd.implicit_chattering(records)
    assert partly.status is Status.PARTLY and partly.measured["ratio_max"] == pytest.approx(0.0101)
    records[3]["metrics"]["chattering_index_total"] = 20.0  # (b): 2%
    assert vd.implicit_chattering(records).status is Status.NOT_CONFIRMED


def test_implicit_reaches_zero_within_its_fraction_of_the_band() -> None:
    laws = ("explicit", "implicit")
    good = vd.implicit_reaches_zero(grid(laws=laws))
    assert good.status is Status.CONFIRMED and good.measured["residual_share_max"] == pytest.approx(1e-4)
    records = grid(laws=laws)
    records[2]["sigma_residual"] = [0.99e-5, 2.02e-5]  # 1.01% of the explicit band [1e-3, 2e-3] on sigma_2
    records[3]["metrics"]["reaching_time"] = [0.3, None]
    verdict = vd.implicit_reaches_zero(records)
    assert verdict.status is Status.NOT_CONFIRMED
    assert verdict.checks[0].conditions == {"reached": True, "within": False}
    assert verdict.checks[1].conditions == {"reached": False, "within": True}
    assert verdict.checks[0].measured["residual_share"] == pytest.approx(0.0101)


def test_implicit_reaching_time_matches_the_explicit_one() -> None:
    laws = ("explicit", "implicit")
    records = grid((500.0, 1000.0), laws)
    for rec in records:
        if rec["discretization"] == "implicit":
            rec["metrics"]["reaching_time"] = [t * 1.05 for t in rec["metrics"]["reaching_time"]]
            rec["metrics"]["reaching_time_max"] = max(rec["metrics"]["reaching_time"])
    same = vd.implicit_reaching_time(records)
    assert same.status is Status.CONFIRMED
    assert same.measured["change_min"] == pytest.approx(0.05) and same.measured["change_max"] == pytest.approx(0.05)
    assert [t.runs[0].panel for t in same.trends] == ["a", "b"]
    assert same.trends[0].measured["implicit_change"] == pytest.approx(0.0)  # the same times at both rates
    records[-1]["metrics"]["reaching_time"] = [0.3, 0.72]  # (b) implicit at 1 kHz: 20% sooner
    faster = vd.implicit_reaching_time(records)
    assert faster.status is Status.PARTLY and faster.measured["change_min"] == pytest.approx(-0.2)
    assert faster.trends[1].measured["implicit_change"] == pytest.approx(0.72 / (0.9 * 1.05) - 1)
    assert faster.trends[1].measured["explicit_change"] == 0.0


def test_the_paper_claims_read_the_explicit_runs_and_the_implicit_ones_need_a_twin() -> None:
    explicit = grid((500.0, 1000.0))
    both = grid((500.0, 1000.0), ("explicit", "implicit"))
    assert [v.key for v in all_verdicts(explicit)] == PAPER_KEYS
    assert [v.key for v in all_verdicts(both)] == PAPER_KEYS + IMPLICIT_KEYS
    for rec in both:  # spoil every implicit run: the paper's verdicts do not move
        if rec["discretization"] == "implicit":
            rec["metrics"].update(reaching_time=[None, None], chattering_index_total=1e9, tracking_max_error=[1.0, 1.0])
    assert [(v.status, v.measured) for v in all_verdicts(both)[:6]] == [
        (v.status, v.measured) for v in all_verdicts(explicit)
    ]
    assert vd.implicit_reaches_zero(both).status is Status.NOT_CONFIRMED
    # An implicit run without its explicit twin is compared with nothing.
    assert vd.implicit_pairs([record("a", law="implicit"), record("b")]) == []


def test_verdicts_are_json_values_and_the_report_writes_their_numbers() -> None:
    records = grid((500.0, 1000.0), ("explicit", "implicit"))
    records[1]["metrics"]["chattering_index_total"] = 150.0  # (b) explicit at 500 Hz: 1.5 times (a)
    verdict = vd.chattering(records)
    out = json.loads(json.dumps(rp.verdict_record(verdict), allow_nan=False))
    assert out == {
        "key": "chattering",
        "claim": verdict.claim,
        "status": "partly confirmed",
        "evidence": rp.evidence(verdict),
        "measured": {"ratio_min": 1.5, "ratio_max": 10.0},
        "thresholds": {"factor": 2.0},
    }
    first = verdict.checks[0]  # 500 Hz: (b) 150 N m/s against (a) 100 N m/s, below the factor 2
    assert (first.measured["chattering_a"], first.measured["chattering_b"]) == (100.0, 150.0)
    assert first.conditions == {"much_less": False}
    never = vd.finite_time([record("a", reaching_time=[None, None])])
    assert json.loads(json.dumps(never.as_dict(), allow_nan=False))["measured"] == {"excess_max": None}
    [check] = never.checks
    assert check.conditions == {"reached": False, "within_bound": False}  # never reached: not within the bound
    assert check.measured["bound"] == pytest.approx(1.0) and math.isinf(check.measured["reaching_time_max"])


# ---------------------------------------------------------------- the bound
@pytest.mark.parametrize(("r", "s"), [(1.0, 1.0), (1.3, 2.0), (1.5, 3.0)])
def test_reaching_time_bound_is_the_time_the_comparison_ode_hits_zero(r: float, s: float) -> None:
    """The bound integrates U_dot = -lambda c^2 r^2 k^(2-b) U^b (b = 2(r-1)/r) exactly to U = 0."""
    k, lam = 2.0, 2.5
    sigma0 = np.array([1.2, -1.9])
    potential = NormPotential(k, r, s)
    bound = reaching_time_bound(potential, sigma0, lam)
    beta = 2.0 * (r - 1.0) / r
    c = min(1.0, 2 ** (1.0 / s - 0.5))
    rate = lam * c * c * r * r * k ** (2.0 - beta)

    def hit_zero(t: float, u: np.ndarray) -> float:
        return u[0] - 1e-12

    event: Any = hit_zero  # solve_ivp reads the 'terminal' attribute of an event function
    event.terminal = True
    sol = solve_ivp(lambda t, u: [-rate * max(u[0], 0.0) ** beta], (0, 10 * bound), [potential.value(sigma0)],
                    events=hit_zero, rtol=1e-10, atol=1e-14)  # fmt: skip
    assert sol.t_events[0][0] == pytest.approx(bound, rel=1e-3)
    assert math.isinf(reaching_time_bound(potential, sigma0, 0.0))


# ---------------------------------------------------------------- the real reproduction
def test_reproduce_paper_writes_figures_metrics_and_report(short_reproduction) -> None:
    out = short_reproduction.out_dir
    for name in FIGURE_FILES.values():
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20_000, name
    payload = json.loads((out / "metrics.json").read_text())
    runs = payload["runs"]
    assert sorted((r["panel"], r["control_rate"], r["discretization"]) for r in runs) == sorted(
        (p, f, d) for p in "ab" for f in (500.0, 1000.0) for d in ("explicit", "implicit")
    )
    for rec in runs:
        assert rec["status"] == "ok" and rec["samples"] == int(0.6 * rec["control_rate"]) + 1
        assert {"reaching_time", "chattering_index", "hamiltonian_increases", "tracking_rmse"} <= set(rec["metrics"])
    written = payload["verdicts"]
    assert [v["key"] for v in written] == PAPER_KEYS + IMPLICIT_KEYS
    assert [v["status"] for v in written] == [v.status.value for v in short_reproduction.verdicts]
    for v in written:
        assert set(v) == {"key", "claim", "status", "evidence", "measured", "thresholds"}
    report = (out / "report.md").read_text()
    for v in written:
        assert v["claim"] in report and v["evidence"] in report and f"Verdict: **{v['status']}**." in report
    assert payload["report"]["figures"] == list(FIGURE_FILES.values())  # the report shows every figure


def _total_variation_per_second(t: np.ndarray, tau: np.ndarray) -> float:
    total = 0.0
    for k in range(1, len(t)):
        for j in range(tau.shape[1]):
            total += abs(float(tau[k, j]) - float(tau[k - 1, j]))
    return total / (float(t[-1]) - float(t[0]))


def _run(short_reproduction, panel: str, rate: float, law: str = "explicit"):
    return next(run for run in short_reproduction.runs
                if run.case.panel == panel and run.control_rate == rate and run.discretization == law)  # fmt: skip


def test_section6_verdicts_measure_what_the_arrays_show(short_reproduction) -> None:
    """The verdicts' numbers recomputed from the simulated arrays, by loops; the claims the runs confirm."""
    by_key = {v.key: v for v in short_reproduction.verdicts}
    assert list(by_key) == PAPER_KEYS + IMPLICIT_KEYS
    # Chattering: TV/s of u of r = 1 over r = 1.3, at each rate.
    chat = by_key["chattering"]
    for check, rate in zip(chat.checks, (500.0, 1000.0), strict=True):
        a, b = (_run(short_reproduction, p, rate).result for p in "ab")
        ratio = _total_variation_per_second(b.t, b.tau) / _total_variation_per_second(a.t, a.tau)
        assert check.measured["ratio"] == pytest.approx(ratio, rel=1e-9)
        assert check.passed is (ratio >= vd.CHATTER_FACTOR)
    # Tracking: the largest |q - q_d| after the settling time over the peak-to-peak range of q_d.
    for check in by_key["tracking"].checks:
        (rec,) = check.runs
        res = _run(short_reproduction, rec.panel, rec.control_rate).result
        after = res.t >= res.t[0] + res.metrics.settling_time
        share = max(float(np.max(np.abs(res.q[after, j] - res.q_d[after, j]))) / float(np.ptp(res.q_d[:, j]))
                    for j in range(res.q.shape[1]))  # fmt: skip
        assert check.measured["error_share"] == pytest.approx(share, rel=1e-9)
    # Finite time: every run reaches within the theorem's bound (the bound: the ODE test above).
    for run in short_reproduction.runs:
        assert run.result.metrics.reaching_time_max <= run.reaching_time_bound
        assert np.nanmin(run.result.lambda_min) > 0
    for key in ("finite_time", "simultaneity", "chattering", "implicit_reaches_zero", "implicit_reaching_time"):
        assert by_key[key].status is Status.CONFIRMED, key
    # The paper's t ~ 1 s is not what sigma_dot = -Lambda~ grad U gives with Table 1 (erratum 3).
    reach = by_key["paper_reaching_time"]
    assert reach.status is Status.NOT_CONFIRMED and reach.measured["reaching_time_max"] < 0.5


def test_command_writes_into_the_default_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """The default folder, and --laws: the explicit law alone gives the paper's claims only."""
    monkeypatch.chdir(tmp_path)
    assert cli.main(["reproduce-paper", "--duration", "0.3", "--rates", "500", "--laws", "explicit"]) == 0
    out = tmp_path / "out" / "reproduce-paper"
    assert (out / "report.md").is_file() and (out / "metrics.json").is_file()
    assert all((out / name).is_file() for key, name in FIGURE_FILES.items() if key != "implicit")
    assert not (out / FIGURE_FILES["implicit"]).exists()
    payload = json.loads((out / "metrics.json").read_text())
    assert {r["discretization"] for r in payload["runs"]} == {"explicit"}
    assert [v["key"] for v in payload["verdicts"]] == PAPER_KEYS
    assert payload["report"] == {  # no implicit section, no implicit figure
        "sections": ["Setup", "The paper's claims against the simulation",
                     "Dependence on the control rate (erratum 3 of docs/math.md)", "Figures"],
        "figures": [name for key, name in FIGURE_FILES.items() if key != "implicit"],
    }  # fmt: skip
    printed = capsys.readouterr().out
    assert str((out / "report.md").relative_to(tmp_path)) in printed  # where the report went (the default folder)
    assert all(v["claim"] in printed for v in payload["verdicts"])  # every claim with its status
    with pytest.raises(SystemExit):
        cli.main(["reproduce-paper", "--rates", "fast"])
    with pytest.raises(SystemExit):
        cli.main(["reproduce-paper", "--laws", "explicit,semi"])


def test_example_main_runs(tmp_path: Path) -> None:
    namespace = runpy.run_path(str(REPO / "examples" / "paper_planar_arm.py"))
    result = namespace["main"](out_dir=tmp_path, duration=0.3, control_rates=(500.0,))
    assert result.files["report"].is_file() and len(result.runs) == 4
    assert sorted(run.discretization for run in result.runs) == ["explicit"] * 2 + ["implicit"] * 2


# ---------------------------------------------------------------- the implicit law side by side
def _twins(short_reproduction):
    """(explicit run, implicit run, implicit record) of the same potential and rate."""
    runs = short_reproduction.runs
    out = []
    for run, rec in zip(runs, short_reproduction.records, strict=True):
        if run.discretization == "implicit":
            twin = next(o for o in runs if o.discretization == "explicit" and o.case == run.case
                        and o.control_rate == run.control_rate)  # fmt: skip
            out.append((twin, run, rec))
    assert len(out) == 4
    return out


def test_implicit_records_match_the_result_arrays(short_reproduction) -> None:
    """TV/s, residual, |sigma(T)| and the time to 'zero' recomputed by loops over the samples."""
    for explicit, implicit, rec in _twins(short_reproduction):
        res = implicit.result
        assert rec["period"] == pytest.approx(1.0 / implicit.control_rate, rel=1e-12)
        assert rec["horizon"] == pytest.approx(rec["period"], rel=1e-12)
        tv = _total_variation_per_second(res.t, res.tau)
        assert rec["metrics"]["chattering_index_total"] == pytest.approx(tv, rel=1e-9)
        half = res.t >= 0.5 * res.t[-1]
        assert rec["torque_variation_settled"] == pytest.approx(
            _total_variation_per_second(res.t[half], res.tau[half]), rel=1e-9
        )
        assert rec["sigma_residual"] == pytest.approx(list(np.abs(res.sigma[half]).max(axis=0)), rel=1e-12)
        assert rec["sigma_final"] == pytest.approx(list(np.abs(res.sigma[-1])), rel=1e-12)
        band = explicit.result.metrics.sliding_band
        assert rec["zero_tolerance"] == pytest.approx([vd.ZERO_FRACTION * b for b in band], rel=1e-12)
        for i in range(res.sigma.shape[1]):
            k = len(res.t)
            while k > 0 and abs(res.sigma[k - 1, i]) <= vd.ZERO_FRACTION * band[i]:
                k -= 1
            expected = None if k == len(res.t) else float(res.t[k])
            assert rec["reaching_time_to_zero"][i] == pytest.approx(expected, abs=1e-12)
            assert expected is not None and expected >= res.metrics.reaching_time[i] - 1e-12
        jumps = np.abs(np.diff(res.tau, axis=0))
        assert rec["torque_jump_max"] == pytest.approx(float(jumps.max()), rel=1e-12)
        assert rec["torque_jump_max"] * implicit.control_rate == pytest.approx(
            max(rec["metrics"]["peak_torque_rate"]), rel=1e-9
        )


def test_implicit_law_removes_the_chattering_and_keeps_the_reaching_phase(short_reproduction) -> None:
    """After the settling time the implicit torque varies < 1% as much, sigma is far inside the band; same t_reach."""
    for explicit, implicit, _ in _twins(short_reproduction):
        e, i = explicit.result, implicit.result
        assert i.ok and e.ok
        half = i.t >= 0.5 * i.t[-1]
        tv_e = _total_variation_per_second(e.t[half], e.tau[half])
        tv_i = _total_variation_per_second(i.t[half], i.tau[half])
        assert tv_i <= vd.IMPLICIT_TV_FRACTION * tv_e
        assert np.all(np.abs(i.sigma[half]).max(axis=0) <= vd.ZERO_FRACTION * e.metrics.sliding_band)
        assert i.metrics.reaching_time_max == pytest.approx(e.metrics.reaching_time_max, rel=vd.REACHING_MATCH)
        # The reaching phase itself is the same motion: sigma agrees until the explicit law reaches.
        before = e.t < 0.8 * e.metrics.reaching_time_max
        assert np.max(np.abs(i.sigma[before] - e.sigma[before])) <= 0.02 * np.max(np.abs(e.sigma[0]))


def test_implicit_verdicts_on_the_short_run_follow_independent_numbers(short_reproduction) -> None:
    by_key = {v.key: v for v in short_reproduction.verdicts}
    twins = _twins(short_reproduction)
    chat = by_key["implicit_chattering"]
    ratios = [_total_variation_per_second(i.result.t, i.result.tau) / _total_variation_per_second(e.result.t, e.result.tau)
              for e, i, _ in sorted(twins, key=lambda x: (x[1].control_rate, x[1].case.panel))]  # fmt: skip
    assert measured_of(chat, "ratio") == pytest.approx(ratios, rel=1e-9)
    assert chat.status is Status.of([r <= vd.IMPLICIT_TV_FRACTION for r in ratios])
    zero = by_key["implicit_reaches_zero"]
    for check in zero.checks:
        exp, imp = check.runs
        res = _run(short_reproduction, imp.panel, imp.control_rate, "implicit").result
        half = res.t >= 0.5 * res.t[-1]
        shares = np.abs(res.sigma[half]).max(axis=0) / np.array(exp.sliding_band)
        assert check.measured["residual_share"] == pytest.approx(float(shares.max()), rel=1e-9)
    reach = by_key["implicit_reaching_time"]
    for check in reach.checks:
        exp, imp = check.runs
        te = _run(short_reproduction, exp.panel, exp.control_rate).result.metrics.reaching_time_max
        ti = _run(short_reproduction, imp.panel, imp.control_rate, "implicit").result.metrics.reaching_time_max
        assert check.measured["change"] == pytest.approx((ti - te) / te, rel=1e-12)
    assert [(t.runs[0].panel, t.runs[0].control_rate, t.runs[1].control_rate) for t in reach.trends] == [
        ("a", 500.0, 1000.0),
        ("b", 500.0, 1000.0),
    ]


def test_time_within_is_the_start_of_the_final_run_inside() -> None:
    t = np.arange(6) * 0.1
    sigma = np.array([[1.0, 0.0, 3.0], [0.5, 0.0, 3.0], [0.01, 0.0, 3.0], [0.2, 0.0, 3.0], [0.01, 0.0, 3.0],
                      [0.0, 0.0, 0.0]])  # fmt: skip
    assert time_within(t, sigma, np.array([0.1, 0.1, 0.1])) == pytest.approx([0.4, 0.0, 0.5])
    assert time_within(t, sigma, np.array([0.1, 0.1, 1e-3]))[2] == pytest.approx(0.5)
    assert math.isinf(time_within(t, sigma + 1.0, np.array([0.1, 0.1, 0.1]))[0])


def test_report_says_what_the_implicit_law_changes_and_does_not_test(short_reproduction) -> None:
    out = short_reproduction.out_dir
    report = (out / "report.md").read_text()
    payload = json.loads((out / "metrics.json").read_text())  # the report's outline, the runs it quotes
    sections = payload["report"]["sections"]
    assert sections[1:3] == ["The paper's claims against the simulation", "The implicit law side by side"]
    assert "docs/math.md, 'Sampled-time implementation: the implicit reaching step'" in report
    assert "the reaching phase is not faster" in report and "not tested here" in report
    gains = {r["control_rate"]: 1.0 / r["horizon"] for r in payload["runs"] if r["discretization"] == "implicit"}
    assert gains == pytest.approx({500.0: 500.0, 1000.0: 1000.0})  # the noise gain 1/h' the report quotes: h' = h
    assert FIGURE_FILES["implicit"] in payload["report"]["figures"]
    for exp, imp in vd.implicit_pairs(short_reproduction.records):
        assert f"{exp.chattering_index_total:.4g} / {imp.chattering_index_total:.4g}" in report
    internal_note = "DESIGN" + ".md"  # the team's internal note, which users never have: never cited
    sources = sorted((REPO / "pbsmc_apps" / "studies" / "reproduction").glob("*.py"))
    assert len(sources) >= 5  # the package's modules, so that the loop below reads them
    for path in [out / "report.md", out / "metrics.json", REPO / "docs" / "reproduction.md",
                 REPO / "pbsmc_apps" / "commands" / "reproduce_paper.py", *sources]:  # fmt: skip
        assert internal_note not in path.read_text(), path
