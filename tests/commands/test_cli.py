"""The command line and the examples run (small settings), and say what they compute."""

from __future__ import annotations

import json
import re
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from pbsmc_apps import cli

REPO = Path(__file__).resolve().parents[2]


def test_quickstart_prints_torques(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["quickstart"]) == 0
    out = capsys.readouterr().out
    assert "tau" in out and "lambda_min" in out and "planar_2dof" in out


def test_bench_prints_ratio_for_both_factors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["bench", "--number", "200", "--repeat", "2", "--sim-duration", "1", "--sim-repeat", "1"]
    code = cli.main([*args, "--per-call", "300", "--poses", "6", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "cholesky" in out and "symmetric" in out and "ratio" in out and "real-time factor" in out
    assert "implicit / explicit (cholesky)" in out and "not PD / PD" in out
    assert "implicit, guard off / explicit (symmetric)" in out and "implicit, limits on / explicit (cholesky)" in out
    rows = json.loads((tmp_path / "bench.json").read_text())
    assert {(r["factor"], r["discretization"]) for r in rows} == {
        (f, d) for f in ("cholesky", "symmetric") for d in ("explicit", "implicit")
    }
    assert sorted((r["factor"], r["discretization"], r["options"]) for r in rows) == sorted(
        (f, d, o) for f in ("cholesky", "symmetric")
        for d, o in (("explicit", "guard on"), ("implicit", "guard on"), ("implicit", "guard off"),
                     ("implicit", "limits on"))
    )  # fmt: skip
    # The budget: PASS -> 0, FAIL -> 4 (tiny timing runs on a shared machine may miss it), said either way.
    budget = json.loads((tmp_path / "bench_budget.json").read_text())
    assert len(budget["checks"]) == 2 + 6 + 2 + 1  # explicit ratios, implicit rows, warning paths, real time
    assert code == (0 if budget["passed"] else 4)
    assert ("budget (README): PASS" in out) == budget["passed"]
    assert "on a shared or loaded machine they move" in out
    for check in budget["checks"]:
        assert f"  {'pass' if check['passed'] else 'FAIL'}  {check['name']} " in out
    assert all(r["ratio"] == pytest.approx(r["compute_us"] / r["pinocchio_us"]) for r in rows)
    assert all(0 < r["median_us"] <= r["p999_us"] for r in rows)
    poses = json.loads((tmp_path / "bench_poses.json").read_text())
    assert {p["discretization"] for p in poses} == {"explicit", "implicit"}
    assert all(p["poses"] == 6 and 0 <= p["not_pd"] <= 6 for p in poses)
    sim = json.loads((tmp_path / "bench_simulation.json").read_text())
    assert sim["status"] == "ok" and sim["real_time_factor"] == pytest.approx(sim["duration"] / sim["wall_time"])


def test_help_of_the_installed_program() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "pbsmc_apps.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "quickstart" in result.stdout and "bench" in result.stdout


def test_quickstart_example_runs() -> None:
    namespace = runpy.run_path(str(REPO / "examples" / "quickstart.py"))
    assert "tau" in namespace["main"]()


def test_reproduce_paper_ends_with_the_report_and_why_claims_are_not_confirmed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Short runs (0.3 s): tracking, the t ~ 1 s reaching time... are not confirmed, and the last lines say why."""
    from pbsmc_apps.commands.reproduce_paper import why_not_confirmed
    from pbsmc_apps.studies.reproduction import Status, all_verdicts

    out = tmp_path / "paper"
    args = ["reproduce-paper", "--duration", "0.3", "--rates", "500,1000", "--laws", "explicit", "--out", str(out)]
    assert cli.main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    payload = json.loads((out / "metrics.json").read_text())
    doubtful = [v for v in payload["verdicts"] if v["status"] != "confirmed"]
    assert doubtful, "a 0.3 s run confirms every claim?"
    report = next(i for i, line in enumerate(lines) if line.startswith("report: "))
    assert lines[report].startswith(f"report: {out / 'report.md'}")
    assert all(not line.startswith("wrote ") for line in lines[report:])  # the closing lines
    why = lines[report + 2 : report + 2 + len(doubtful)]
    assert lines[report + 1].startswith("not confirmed:")
    for verdict, line in zip(doubtful, why, strict=True):
        assert f"({verdict['status']}): measured: " in line, line
    reaching = next(line for line in why if line.lstrip().startswith("reaching time"))
    assert "the paper: t ~ 1.0 s" in reaching and re.search(r"at [0-9.]+( to [0-9.]+)? s", reaching)
    # Every claim has its line, whatever its status (the paper's claims: against the paper's words),
    # from the verdicts of the written records.
    verdicts = all_verdicts(payload["runs"])
    assert [v.status.value for v in verdicts] == [v["status"] for v in payload["verdicts"]]
    assert [f"  {why_not_confirmed(v)}" for v in verdicts if v.status is not Status.CONFIRMED] == why
    for v in verdicts:
        text = why_not_confirmed(v)
        assert "measured: " in text and ("the paper: " in text or "the claim: " in text), text


@pytest.mark.parametrize("command", ["compare", "simulate", "check-gains"])
def test_a_library_error_is_a_message_and_exit_2(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every subcommand: an unknown robot gives 'pbsmc CMD: error: ...' on stderr, no traceback."""
    assert cli.main([command, "--robot", "no_such_robot", "--out", "/tmp/pbsmc-no-such-robot"]) == 2
    err = capsys.readouterr().err
    assert f"pbsmc {command}: error: " in err and "no_such_robot" in err and "Traceback" not in err
