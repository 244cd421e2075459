"""Section 6 reproduced: the finite-time bound, the command, the example, verdicts from metrics."""

from __future__ import annotations

import copy
import json
import math
import runpy
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pbsmc_robot import NormPotential, cli
from pbsmc_robot.reproduction import FIGURE_FILES, all_verdicts, reaching_time_bound, reproduce_paper
from pbsmc_robot.reproduction import verdicts as vd

REPO = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def short_reproduction(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    """A short reproduction (both potentials, two rates) shared by the tests of this module."""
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

    hit_zero.terminal = True
    sol = solve_ivp(lambda t, u: [-rate * max(u[0], 0.0) ** beta], (0, 10 * bound), [potential.value(sigma0)],
                    events=hit_zero, rtol=1e-10, atol=1e-14)  # fmt: skip
    assert sol.t_events[0][0] == pytest.approx(bound, rel=1e-3)
    assert math.isinf(reaching_time_bound(potential, sigma0, 0.0))


def test_reproduce_paper_writes_figures_metrics_and_report(short_reproduction) -> None:  # noqa: ANN001
    out = short_reproduction.out_dir
    for name in FIGURE_FILES.values():
        data = (out / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20_000, name
    payload = json.loads((out / "metrics.json").read_text())
    runs = payload["runs"]
    assert {(r["panel"], r["control_rate"]) for r in runs} == {(p, f) for p in "ab" for f in (500.0, 1000.0)}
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


def test_section6_runs_show_the_papers_qualitative_claims(short_reproduction) -> None:  # noqa: ANN001
    by_key = {v.key: v for v in short_reproduction.verdicts}
    assert by_key["finite_time"].status == vd.CONFIRMED
    assert by_key["simultaneity"].status == vd.CONFIRMED
    assert by_key["chattering"].status == vd.CONFIRMED
    for run in short_reproduction.runs:
        m = run.result.metrics
        assert m.reaching_time_max <= run.reaching_time_bound
        assert np.nanmin(run.result.lambda_min) > 0


def _records(short_reproduction) -> list[dict]:  # noqa: ANN001
    return copy.deepcopy(list(short_reproduction.records))


def test_verdicts_follow_the_metrics(short_reproduction) -> None:  # noqa: ANN001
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
    records[-1]["metrics"]["tracking_max_error"][1] = 2.0 * vd.TRACKING_FRACTION * records[-1]["desired_range"][1]
    assert vd.tracking(records).status == vd.PARTLY


def test_storage_verdict_reads_the_rate_trend(short_reproduction) -> None:  # noqa: ANN001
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
    monkeypatch.chdir(tmp_path)
    assert cli.main(["reproduce-paper", "--duration", "0.3", "--rates", "500"]) == 0
    out = tmp_path / "out" / "reproduce-paper"
    assert (out / "report.md").is_file() and (out / "metrics.json").is_file()
    assert all((out / name).is_file() for name in FIGURE_FILES.values())
    printed = capsys.readouterr().out
    assert "report.md" in printed and "finite time" in printed
    with pytest.raises(SystemExit):
        cli.main(["reproduce-paper", "--rates", "fast"])


def test_example_main_runs(tmp_path: Path) -> None:
    namespace = runpy.run_path(str(REPO / "examples" / "paper_planar_arm.py"))
    result = namespace["main"](out_dir=tmp_path, duration=0.3, control_rates=(500.0,))
    assert result.files["report"].is_file() and len(result.runs) == 2
