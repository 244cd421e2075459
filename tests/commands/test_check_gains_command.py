"""``pbsmc check-gains``: plain default output, details behind --verbose, suggestions, refused arguments."""

from __future__ import annotations

import argparse
import re

import numpy as np
import pytest
from conftest import PLANAR_URDF, load_arm

from pbsmc_apps import cli
from pbsmc_apps.commands.check_gains import robot_flags
from pbsmc_robot import feasibility

PAPER = "[[2,0],[2,2]]"
PLANAR = ["check-gains", "--urdf", str(PLANAR_URDF)]
SOLVER_WORDS = ("LP", "Sobol", "boxes", "SLSQP", "HiGHS", "Lipschitz")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def solver_words(text: str) -> list[str]:
    return [w for w in SOLVER_WORDS if re.search(rf"\b{w}", text)]


def test_default_output_is_plain_and_verbose_has_the_details(capsys: pytest.CaptureFixture[str]) -> None:
    args = [*PLANAR, "--gains", PAPER, "--samples", "512", "--max-boxes", "2000"]
    code, out, _ = run(capsys, *args)
    assert code == 0
    assert solver_words(out) == [], out
    assert len(out.splitlines()) <= 7, out
    assert "verdict: FEASIBLE" in out and "margin eps = " in out and "worst pose" in out
    assert re.search(r"^certificate: certified: lambda_min\(Lambda~\) >= [0-9.]+ 1/s at every configuration", out, re.M)
    code, verbose, _ = run(capsys, *args, "--verbose")
    assert code == 0
    assert {"Sobol", "boxes"} <= set(solver_words(verbose)), verbose
    assert "certificate status: certified" in verbose and "method: " in verbose
    # The verbose output adds to the default one: the same verdict, margin and certificate words.
    for line in ("verdict: FEASIBLE", out.splitlines()[1].split(" (")[0], "certificate: certified:"):
        assert line in verbose


def test_an_infeasible_check_suggests_what_to_try_and_the_suggestion_works(capsys: pytest.CaptureFixture[str]) -> None:
    """K = I with the Cholesky factor leaves Lambda~ indefinite on the paper's planar arm."""
    code, out, _ = run(capsys, *PLANAR, "--samples", "256")
    assert code == 1
    assert "verdict: INFEASIBLE" in out and solver_words(out) == []
    assert "certificate: none needed: the worst pose is a counterexample" in out
    tail = out[out.index("what to try:") :]
    assert f"--urdf {PLANAR_URDF} --factor symmetric --gains 1" in tail
    assert f"--urdf {PLANAR_URDF} --search" in tail and "--factor cholesky --structure lower" in tail
    # The first suggestion, as printed, is feasible and certified.
    suggested = tail.splitlines()[1].split("#")[0].split("pbsmc ", 1)[1].split()
    code, again, _ = run(capsys, *suggested, "--samples", "256")
    assert code == 0 and "verdict: FEASIBLE" in again and "certificate: certified:" in again


def test_an_indefinite_gain_with_the_symmetric_factor_suggests_a_scalar_one(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, *PLANAR, "--factor", "symmetric", "--gains", "[[1,0],[-8,1]]", "--samples", "256")
    assert code == 1 and "what to try:" in out
    k = float(np.linalg.norm([[1, 0], [-8, 1]], 2))
    assert f"--factor symmetric --gains {k:.4g}" in out


def test_certificate_beyond_the_budget_is_said_in_words(capsys: pytest.CaptureFixture[str]) -> None:
    """The UR5 with K = I and the Cholesky factor: the rigorous bound would need ~1e28 pieces."""
    code, out, _ = run(capsys, "check-gains", "--robot", "ur5", "--gains", "1", "--samples", "512")
    assert code == 0
    line = next(x for x in out.splitlines() if x.startswith("certificate: "))
    assert re.search(
        r"not certified: a rigorous bound over the whole joint range would need about [0-9.]+e\d+ pieces", line
    )
    match = re.search(r"margin eps = \S+ 1/s \(smallest eigenvalue of Lambda~ found, (\d+) states", out)
    assert match is not None
    n = int(match.group(1))
    assert f"Lambda~ > 0 is established at the {n} states evaluated, not between them" in line
    assert line.endswith("the margin is an estimate, not a proof")
    assert solver_words(out) == []
    code, verbose, _ = run(capsys, "check-gains", "--robot", "ur5", "--gains", "1", "--samples", "512", "-v")
    assert "certificate status: incomplete: budget" in verbose and "boxes" in verbose


def test_certificate_stopped_by_its_budget_is_said_in_words(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, *PLANAR, "--gains", PAPER, "--samples", "256", "--max-boxes", "50")
    assert code == 0
    assert "certificate: not certified: its budget of 50 pieces ran out" in out and "not a proof" in out


def test_search_output_is_brief_by_default() -> None:
    found = feasibility.search_gains(load_arm("planar"), "cholesky", "lower", n_samples=256, n_check=1024)
    brief, verbose = found.summary(), found.summary(verbose=True)
    assert solver_words(brief) == [], brief
    assert "LP" in solver_words(verbose) and "Sobol" in solver_words(verbose)
    first = brief.splitlines()[0]
    assert first.startswith("gains (lower, cholesky factor): --gains '") and first.endswith("--factor cholesky")
    assert f"verdict: {found.verdict}" in brief and "certificate: " in brief
    assert all(line in verbose for line in brief.splitlines()[:3])


def test_an_infeasible_search_suggests_what_to_try(capsys: pytest.CaptureFixture[str]) -> None:
    """A scalar K with the Cholesky factor is infeasible on the planar arm (so is K = I)."""
    code, out, _ = run(capsys, *PLANAR, "--search", "--factor", "cholesky", "--structure", "scalar", "--samples", "256")
    assert code == 1
    assert "verdict: INFEASIBLE" in out and solver_words(out) == [], out
    tail = out[out.index("what to try:") :]
    assert "--search --factor symmetric --structure scalar" in tail
    assert "--search --factor cholesky --structure lower" in tail


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--samples", "0", "expected a positive whole number, got '0'"),
        ("--samples", "1.5", "expected a positive whole number"),
        ("--samples", "many", "expected a positive whole number"),
        ("--seed", "-1", "expected a whole number >= 0"),
        ("--time-budget", "nan", "expected a positive number, got 'nan'"),
        ("--time-budget", "0", "expected a positive number"),
        ("--control-rate", "-1000", "expected a positive number"),
        ("--step-ratio", "2", "expected a number in (0, 1]"),
        ("--required-margin", "inf", "expected a positive number"),
        ("--max-boxes", "0", "expected a positive whole number"),
    ],
)
def test_bad_numbers_are_refused_before_anything_runs(
    option: str, value: str, message: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("a check or a search ran")

    monkeypatch.setattr(feasibility, "check_surface", never)
    monkeypatch.setattr(feasibility, "search_gains", never)
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*PLANAR, "--search", f"{option}={value}"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}: {message}" in err, err


def test_bad_gains_and_a_missing_urdf_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("a check ran")

    monkeypatch.setattr(feasibility, "check_surface", never)
    code, _, err = run(capsys, *PLANAR, "--gains", "diag:1,x")
    assert code == 2 and err.startswith("pbsmc check-gains: error: cannot read gains 'diag:1,x'")
    code, _, err = run(capsys, *PLANAR, "--gains", "[1,2,3]")
    assert code == 2 and "the arm needs (2, 2)" in err
    code, _, err = run(capsys, "check-gains", "--urdf", "no/such/arm.urdf")
    assert code == 2 and "pbsmc check-gains: error:" in err and "no/such/arm.urdf" in err


def test_search_options_of_a_check_are_noted_as_ignored(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, *PLANAR, "--gains", "2", "--factor", "symmetric", "--structure", "lower",
                       "--required-margin", "3", "--samples", "256")  # fmt: skip
    assert code == 0
    assert "note: --structure, --required-margin only apply to --search; ignored" in err


def test_robot_flags_rebuild_the_arm_options() -> None:
    args = argparse.Namespace(urdf="my arm.urdf", robot=None, lock_joint=["j 1", "j2"], robot_default="planar")
    assert robot_flags(args) == "--urdf 'my arm.urdf' --lock-joint 'j 1' --lock-joint j2"
    args = argparse.Namespace(urdf=None, robot=None, lock_joint=None, robot_default="planar")
    assert robot_flags(args) == "--robot planar"
