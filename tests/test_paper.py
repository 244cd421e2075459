"""Section 6 reproduced: the finite-time bound, the command, the example, verdicts from metrics.

Both laws are run: the paper's sampled as printed (explicit) and the implicit reaching step;
the implicit metrics are recomputed from the result arrays, and the implicit verdicts are
flipped across their thresholds with synthetic metrics.
"""

from __future__ import annotations

import copy
import json
import math
import runpy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pbsmc_robot import NormPotential, cli
from pbsmc_robot.studies.reproduction import FIGURE_FILES, all_verdicts, reaching_time_bound, reproduce_paper
from pbsmc_robot.studies.reproduction import verdicts as vd
from pbsmc_robot.studies.reproduction.section6 import time_within

REPO = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def short_reproduction(tmp_path_factory: pytest.TempPathFactory):
    """A short reproduction (both potentials, two rates, both laws) shared by the tests of this module."""
    return reproduce_paper(tmp_path_factory.mktemp("paper"), duration=0.6, control_rates=(500.0, 1000.0))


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
    # The verdicts in the file are those computed again from the file's metrics.
    assert payload["verdicts"] == [v.as_dict() for v in all_verdicts(runs)]
    report = (out / "report.md").read_text()
    for v in payload["verdicts"]:
        assert v["claim"] in report and v["evidence"] in report
    for name in FIGURE_FILES.values():
        assert f"]({name})" in report


def test_section6_runs_show_the_papers_qualitative_claims(short_reproduction) -> None:
    by_key = {v.key: v for v in short_reproduction.verdicts}
    assert list(by_key)[:6] == ["finite_time", "paper_reaching_time", "simultaneity", "chattering",
                                "monotone_storage", "tracking"]  # fmt: skip
    assert by_key["finite_time"].status == vd.CONFIRMED
    assert by_key["simultaneity"].status == vd.CONFIRMED
    assert by_key["chattering"].status == vd.CONFIRMED
    for run in short_reproduction.runs:
        m = run.result.metrics
        assert m.reaching_time_max <= run.reaching_time_bound
        assert np.nanmin(run.result.lambda_min) > 0


def _records(short_reproduction) -> list[dict]:
    return copy.deepcopy(list(short_reproduction.records))


def test_verdicts_follow_the_metrics(short_reproduction) -> None:
    records = _records(short_reproduction)
    # Chattering: make r = 1 chatter less than twice r = 1.3 at every rate.
    for rec in records:
        if rec["panel"] == "b":
            twin = next(r for r in records if r["panel"] == "a" and r["control_rate"] == rec["control_rate"])
            rec["metrics"]["chattering_index_total"] = 1.5 * twin["metrics"]["chattering_index_total"]
    assert vd.chattering(records).status == vd.NOT_CONFIRMED
    assert "1.50 times" in vd.chattering(records).evidence
    # Finite time: one run never reaches.
    records[0]["metrics"]["reaching_time"][0] = None
    assert vd.finite_time(records).status == vd.PARTLY
    # Reaching time equal to the paper's: the paper's 1.0 s is then confirmed.
    for rec in records:
        rec["metrics"]["reaching_time"] = [0.9, 1.05]
    assert vd.paper_reaching_time(records).status == vd.CONFIRMED
    assert vd.simultaneity(records).status == vd.NOT_CONFIRMED  # (b) is no longer independent
    # Storage: no rise anywhere gives a plain confirmation.
    for rec in records:
        rec["metrics"]["hamiltonian_increases"] = 0
    assert vd.monotone_storage(records).status == vd.CONFIRMED
    # Tracking: errors within 1% of the range.
    for rec in records:
        rec["metrics"]["tracking_max_error"] = [0.5 * vd.TRACKING_FRACTION * s for s in rec["desired_range"]]
    assert vd.tracking(records).status == vd.CONFIRMED
    last = [r for r in records if r["discretization"] == "explicit"][-1]  # the paper's claims read explicit runs
    last["metrics"]["tracking_max_error"][1] = 2.0 * vd.TRACKING_FRACTION * last["desired_range"][1]
    assert vd.tracking(records).status == vd.PARTLY


def test_storage_verdict_reads_the_rate_trend(short_reproduction) -> None:
    records = _records(short_reproduction)
    for rec in records:
        rec["metrics"]["hamiltonian_increases"] = 3
        slow = rec["control_rate"] == 500.0
        rec["metrics"]["hamiltonian_max_increase"] = 1e-2 if slow else 1e-4
    assert vd.monotone_storage(records).status == vd.PARTLY
    for rec in records:
        rec["metrics"]["hamiltonian_max_increase"] = 1e-2
    verdict = vd.monotone_storage(records)
    assert verdict.status == vd.NOT_CONFIRMED and "shrinks 1 times" in verdict.evidence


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
    assert len(payload["verdicts"]) == 6 and not any(v["key"].startswith("implicit_") for v in payload["verdicts"])
    assert "implicit law side by side" not in (out / "report.md").read_text()
    printed = capsys.readouterr().out
    assert "report.md" in printed and "finite time" in printed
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


def _total_variation_per_second(t: np.ndarray, tau: np.ndarray) -> float:
    total = 0.0
    for k in range(1, len(t)):
        for j in range(tau.shape[1]):
            total += abs(float(tau[k, j]) - float(tau[k - 1, j]))
    return total / (float(t[-1]) - float(t[0]))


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
    assert by_key["implicit_reaches_zero"].status == vd.CONFIRMED
    assert by_key["implicit_reaching_time"].status == vd.CONFIRMED
    flags = [
        _total_variation_per_second(i.result.t, i.result.tau)
        <= vd.IMPLICIT_TV_FRACTION * _total_variation_per_second(e.result.t, e.result.tau)
        for e, i, _ in _twins(short_reproduction)
    ]
    expected = vd.CONFIRMED if all(flags) else (vd.PARTLY if any(flags) else vd.NOT_CONFIRMED)
    assert by_key["implicit_chattering"].status == expected
    evidence = by_key["implicit_reaching_time"].evidence
    assert "(a) from 500 Hz to 1 kHz" in evidence and "(b) from 500 Hz to 1 kHz" in evidence


def _implicit(records: list[dict]) -> list[tuple[dict, dict]]:
    return vd.implicit_pairs(records)  # type: ignore[return-value]


def test_implicit_chattering_verdict_flips_at_its_threshold(short_reproduction) -> None:
    records = _records(short_reproduction)
    pairs = _implicit(records)
    for factor, status in ((0.999, vd.CONFIRMED), (1.001, vd.NOT_CONFIRMED)):
        for exp, imp in pairs:
            imp["metrics"]["chattering_index_total"] = (
                factor * vd.IMPLICIT_TV_FRACTION * exp["metrics"]["chattering_index_total"]
            )
        assert vd.implicit_chattering(records).status == status
    pairs[0][1]["metrics"]["chattering_index_total"] = 0.0
    verdict = vd.implicit_chattering(records)
    assert verdict.status == vd.PARTLY and "0.000%" in verdict.evidence and "1.001%" in verdict.evidence


def test_implicit_zero_verdict_flips_at_its_tolerance(short_reproduction) -> None:
    records = _records(short_reproduction)
    pairs = _implicit(records)
    for factor, status in ((0.99, vd.CONFIRMED), (1.01, vd.NOT_CONFIRMED)):
        for exp, imp in pairs:
            imp["sigma_residual"] = [factor * vd.ZERO_FRACTION * b for b in exp["metrics"]["sliding_band"]]
        assert vd.implicit_reaches_zero(records).status == status
    for exp, imp in pairs:
        imp["sigma_residual"] = [0.5 * vd.ZERO_FRACTION * b for b in exp["metrics"]["sliding_band"]]
    pairs[-1][1]["metrics"]["reaching_time"][1] = None  # one component never on the surface
    assert vd.implicit_reaches_zero(records).status == vd.PARTLY


def test_implicit_reaching_time_verdict_flips_at_its_threshold(short_reproduction) -> None:
    records = _records(short_reproduction)
    pairs = _implicit(records)
    for factor, status in (
        (1.0 + 0.9 * vd.REACHING_MATCH, vd.CONFIRMED),
        (1.0 - 1.1 * vd.REACHING_MATCH, vd.NOT_CONFIRMED),
    ):
        for exp, imp in pairs:
            imp["metrics"]["reaching_time"] = [factor * max(vd._times(exp))] * 2
        assert vd.implicit_reaching_time(records).status == status
    # The rate line is computed from the records: halve the fast implicit reaching time of (a).
    fast_a = next(imp for _, imp in pairs if imp["panel"] == "a" and imp["control_rate"] == 1000.0)
    slow_a = next(imp for _, imp in pairs if imp["panel"] == "a" and imp["control_rate"] == 500.0)
    fast_a["metrics"]["reaching_time"] = [0.5 * max(vd._times(slow_a))] * 2
    assert "(-50.0%)" in vd.implicit_reaching_time(records).evidence


def test_paper_claims_are_checked_on_the_explicit_runs_only(short_reproduction) -> None:
    records = _records(short_reproduction)
    explicit = [r for r in records if r["discretization"] == "explicit"]
    only_explicit = all_verdicts(explicit)
    assert [v.key for v in only_explicit] == [v.key for v in all_verdicts(records)][:6]
    # Spoil every implicit run: the paper's verdicts do not move.
    for rec in records:
        if rec["discretization"] == "implicit":
            rec["metrics"]["reaching_time"] = [None, None]
            rec["metrics"]["chattering_index_total"] = 1e9
            rec["metrics"]["tracking_max_error"] = [1.0, 1.0]
    assert all_verdicts(records)[:6] == only_explicit
    assert vd.implicit_reaches_zero(records).status == vd.NOT_CONFIRMED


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
    assert "## The implicit law side by side" in report
    assert "docs/math.md, 'Sampled-time implementation: the implicit reaching step'" in report
    assert "the reaching phase is not faster" in report and "not tested here" in report
    assert "1/h' (500 1/s at 500 Hz, 1000 1/s at 1 kHz)" in report
    assert f"]({FIGURE_FILES['implicit']})" in report
    for exp, imp in _implicit(list(short_reproduction.records)):
        cell = f"{exp['metrics']['chattering_index_total']:.4g} / {imp['metrics']['chattering_index_total']:.4g}"
        assert cell in report
    internal_note = "DESIGN" + ".md"  # the team's internal note, which users never have: never cited
    for path in [out / "report.md", out / "metrics.json", REPO / "docs" / "reproduction.md",
                 *sorted((REPO / "pbsmc_robot" / "reproduction").glob("*.py"))]:  # fmt: skip
        assert internal_note not in path.read_text(), path
