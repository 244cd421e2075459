"""``pbsmc check-gains``: plain default output, details behind --verbose, suggestions, refused arguments.

Asserted on the exit code, on check_gains.json (``--out``), on the library results the
command computed, and on the suggested command lines parsed back; a refused argument: exit 2
and the offending option or value on stderr.
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import PLANAR_URDF, load_arm

import pbsmc_robot.feasibility.check as feasibility_check
import pbsmc_robot.feasibility.search as feasibility_search
from pbsmc_apps import cli
from pbsmc_apps.commands.check_gains import check_suggestions, robot_flags, search_progress, search_suggestions
from pbsmc_robot.feasibility.budget import SearchBudget
from pbsmc_robot.feasibility.certificate import CertificateStatus, SkipReason, StopReason
from pbsmc_robot.feasibility.gains_text import parse_gains
from pbsmc_robot.feasibility.search import search_gains

PAPER = "[[2,0],[2,2]]"
PLANAR = ["check-gains", "--urdf", str(PLANAR_URDF)]
SOLVER_WORDS = ("LP", "Sobol", "boxes", "SLSQP", "HiGHS", "Lipschitz")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_json(capsys: pytest.CaptureFixture[str], out: Path, *argv: str) -> tuple[int, str, dict]:
    """Exit code, standard output and check_gains.json of one ``pbsmc check-gains`` run."""
    code, printed, _ = run(capsys, *argv, "--out", str(out))
    return code, printed, json.loads((out / "check_gains.json").read_text())


def solver_words(text: str) -> list[str]:
    return [w for w in SOLVER_WORDS if re.search(rf"\b{w}", text)]


def record(monkeypatch: pytest.MonkeyPatch, name: str) -> list[Any]:
    """The results of ``feasibility.<name>`` (check_surface, search_gains) the command computes, in order."""
    results: list[Any] = []
    owner = feasibility_check if name == "check_surface" else feasibility_search
    function = getattr(owner, name)

    def recorded(*args: Any, **kwargs: Any) -> Any:
        results.append(function(*args, **kwargs))
        return results[-1]

    monkeypatch.setattr(owner, name, recorded)
    return results


def suggested(lines: list[str]) -> list[argparse.Namespace]:
    """The ``pbsmc ...`` command lines of a ``what to try:`` block, parsed by the command line's parser."""
    assert lines[0].endswith(":") and len(lines) > 1
    argvs = [shlex.split(line.split("#")[0]) for line in lines[1:]]
    assert all(argv[:2] == ["pbsmc", "check-gains"] for argv in argvs)
    return [cli.build_parser().parse_args(argv[1:]) for argv in argvs]


def test_default_output_is_plain_and_verbose_has_the_details(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = [*PLANAR, "--gains", PAPER, "--samples", "512", "--max-boxes", "2000"]
    code, out, result = run_json(capsys, tmp_path / "plain", *args)
    assert code == 0
    assert solver_words(out) == [], out
    assert len(out.splitlines()) <= 7 + 1, out  # and the "wrote" line
    assert result["mode"] == "check" and result["feasible"] is True and result["factor"] == "cholesky"
    assert result["gains"] == [[2.0, 0.0], [2.0, 2.0]]
    assert result["status"] == CertificateStatus.CERTIFIED.value
    assert 0.0 < result["lower_bound"] <= result["margin"]  # certified: a bound at every configuration
    assert len(result["worst_q"]) == 2
    code, verbose, again = run_json(capsys, tmp_path / "verbose", *args, "--verbose")
    assert code == 0
    # --verbose adds the solver's details (how the states were sampled and the certificate went) ...
    assert {"Sobol", "boxes"} <= set(solver_words(verbose)), verbose
    assert result["method"] in verbose and result["method"] not in out
    assert result["status_detail"] in verbose and result["status_detail"] not in out
    # ... to the same verdict: the same first line, the same result but for the time taken.
    assert out.splitlines()[0] in verbose.splitlines()
    assert {k: v for k, v in again.items() if k != "time_s"} == {k: v for k, v in result.items() if k != "time_s"}


def test_an_infeasible_check_suggests_what_to_try_and_the_suggestion_works(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """K = I with the Cholesky factor leaves Lambda~ indefinite on the paper's planar arm."""
    code, out, result = run_json(capsys, tmp_path / "check", *PLANAR, "--samples", "256")
    assert code == 1 and solver_words(out) == []
    assert result["feasible"] is False and result["margin"] < 0 and result["gains"] == np.eye(2).tolist()
    # No certificate needed: the worst pose is a counterexample.
    assert result["status"].startswith(CertificateStatus.NOT_ATTEMPTED.value)
    assert result["status_detail"].startswith(SkipReason.INFEASIBLE.value) and result["lower_bound"] is None
    args = cli.build_parser().parse_args([*PLANAR, "--samples", "256"])
    tries = check_suggestions(args, np.eye(2), "cholesky")
    assert "\n".join(tries) in out  # printed as the command builds them
    first, search, lower = suggested(tries)
    assert (first.urdf, first.factor, float(first.gains), first.search) == (str(PLANAR_URDF), "symmetric", 1.0, False)
    assert search.search and search.urdf == str(PLANAR_URDF) and search.factor is None
    assert lower.search and (lower.factor, lower.structure) == ("cholesky", "lower")
    # The first suggestion, as printed, is feasible and certified.
    argv = shlex.split(tries[1].split("#")[0])[1:]
    code, _, again = run_json(capsys, tmp_path / "again", *argv, "--samples", "256")
    assert code == 0 and again["feasible"] is True and again["status"] == CertificateStatus.CERTIFIED.value


def test_an_indefinite_gain_with_the_symmetric_factor_suggests_a_scalar_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gains = "[[1,0],[-8,1]]"
    code, out, result = run_json(
        capsys, tmp_path, *PLANAR, "--factor", "symmetric", "--gains", gains, "--samples", "256"
    )
    assert code == 1 and result["feasible"] is False and result["factor"] == "symmetric"
    K = np.array([[1.0, 0.0], [-8.0, 1.0]])
    tries = check_suggestions(cli.build_parser().parse_args([*PLANAR, "--gains", gains]), K, "symmetric")
    assert "\n".join(tries) in out
    scalar = suggested(tries)[0]
    assert scalar.factor == "symmetric" and float(scalar.gains) == pytest.approx(np.linalg.norm(K, 2), rel=1e-3)


def test_certificate_beyond_the_budget_is_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The UR5 with K = I and the Cholesky factor: the rigorous bound would need ~1e28 pieces."""
    checks = record(monkeypatch, "check_surface")
    args = ["check-gains", "--robot", "ur5", "--gains", "1", "--samples", "512"]
    code, out, result = run_json(capsys, tmp_path / "plain", *args)
    assert code == 0 and result["feasible"] is True
    [check] = checks
    certificate = check.certificate
    # Not started: far more pieces needed than the budget allows; the margin rests on the states evaluated.
    assert certificate.stop is StopReason.NOT_STARTED and certificate.boxes_needed > 1e20 * certificate.max_boxes
    assert result["status"] == CertificateStatus.INCOMPLETE.value and result["lower_bound"] is None
    assert result["n_evaluated"] == check.n_evaluated > 0 and result["margin"] == pytest.approx(check.margin)
    assert solver_words(out) == []
    code, verbose, again = run_json(capsys, tmp_path / "verbose", *args, "-v")
    assert code == 0 and again["status"] == CertificateStatus.INCOMPLETE.value
    assert again["status_detail"] in verbose and "boxes" in solver_words(verbose)


def test_certificate_stopped_by_its_budget_is_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    checks = record(monkeypatch, "check_surface")
    code, _, result = run_json(capsys, tmp_path, *PLANAR, "--gains", PAPER, "--samples", "256", "--max-boxes", "50")
    assert code == 0 and result["feasible"] is True
    [check] = checks
    assert check.certificate.stop is StopReason.BOX_BUDGET and check.certificate.max_boxes == 50
    assert result["status"] == CertificateStatus.INCOMPLETE.value and result["lower_bound"] is None  # not a proof


def test_search_output_is_brief_by_default() -> None:
    found = search_gains(load_arm("planar"), "cholesky", "lower", budget=SearchBudget(n_samples=256, n_check=1024))
    brief, verbose = found.summary(), found.summary(verbose=True)
    assert solver_words(brief) == [], brief
    assert "LP" in solver_words(verbose) and "Sobol" in solver_words(verbose)
    # The first line is the gains as options of the command line: they read back to the gains found.
    words = shlex.split(brief.splitlines()[0].split(":", 1)[1])
    assert words[0] == "--gains" and words[-2:] == ["--factor", found.factor] and found.factor == "cholesky"
    np.testing.assert_allclose(parse_gains(words[1], 2), found.K, rtol=1e-3, atol=1e-6)
    assert found.structure == "lower" and found.verdict in brief
    assert all(line in verbose for line in brief.splitlines()[:3])


def test_an_infeasible_search_suggests_what_to_try(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scalar K with the Cholesky factor is infeasible on the planar arm (so is K = I)."""
    searches = record(monkeypatch, "search_gains")
    argv = [*PLANAR, "--search", "--factor", "cholesky", "--structure", "scalar", "--samples", "256"]
    code, out, result = run_json(capsys, tmp_path, *argv)
    assert code == 1 and solver_words(out) == [], out
    assert result["mode"] == "search" and result["feasible"] is False
    assert (result["factor"], result["structure"]) == ("cholesky", "scalar")
    [found] = searches
    tries = search_suggestions(cli.build_parser().parse_args(argv), found)
    assert "\n".join(tries) in out
    symmetric, lower = suggested(tries)
    assert symmetric.search and (symmetric.factor, symmetric.structure) == ("symmetric", "scalar")
    assert lower.search and (lower.factor, lower.structure) == ("cholesky", "lower")


def test_a_search_says_what_it_starts_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    """A search can take minutes: one flushed line on stderr as it starts, nothing else."""
    code, _, err = run(capsys, *PLANAR, "--search", "--factor", "cholesky", "--samples", "256")
    assert code == 0 and err.splitlines() == [
        "searching diagonal gains for planar_2dof with the cholesky factor on 256 Sobol states, then checking them "
        "on fresh states: can take minutes on a 6- or 7-joint arm; no time limit (--time-budget S sets one)"
    ]
    assert search_progress("ur5", None, "lower", 4096, 30.0).startswith(
        "searching lower gains for ur5 with both factors on 4096 Sobol states"
    ) and search_progress("ur5", None, "lower", 4096, 30.0).endswith("; at most 30 s")


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--samples", "0"),
        ("--samples", "1.5"),
        ("--samples", "many"),
        ("--seed", "-1"),
        ("--time-budget", "nan"),
        ("--time-budget", "0"),
        ("--control-rate", "-1000"),
        ("--step-ratio", "2"),
        ("--required-margin", "inf"),
        ("--max-boxes", "0"),
    ],
)
def test_bad_numbers_are_refused_before_anything_runs(
    option: str, value: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("a check or a search ran")

    monkeypatch.setattr(feasibility_check, "check_surface", never)
    monkeypatch.setattr(feasibility_search, "search_gains", never)
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*PLANAR, "--search", f"{option}={value}"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert option in err and repr(value) in err, err


def test_bad_gains_and_a_missing_urdf_exit_2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("a check ran")

    monkeypatch.setattr(feasibility_check, "check_surface", never)
    out = ["--out", str(tmp_path / "out")]
    code, _, err = run(capsys, *PLANAR, "--gains", "diag:1,x", *out)
    assert code == 2 and "diag:1,x" in err
    code, _, err = run(capsys, *PLANAR, "--gains", "[1,2,3]", *out)
    assert code == 2 and "(2, 2)" in err  # the shape the arm needs
    code, _, err = run(capsys, "check-gains", "--urdf", "no/such/arm.urdf", *out)
    assert code == 2 and "no/such/arm.urdf" in err
    assert not (tmp_path / "out").exists()


def test_search_options_of_a_check_are_noted_as_ignored(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, *PLANAR, "--gains", "2", "--factor", "symmetric", "--structure", "lower",
                       "--required-margin", "3", "--samples", "256", "--out", str(tmp_path))  # fmt: skip
    assert code == 0
    # The search-only options given are named; the ones a check uses are not.
    assert json.loads((tmp_path / "check_gains.json").read_text())["ignored_options"] == [
        "--structure",
        "--required-margin",
    ]
    result = json.loads((tmp_path / "check_gains.json").read_text())
    assert result["mode"] == "check" and result["gains"] == [[2.0, 0.0], [0.0, 2.0]]


def test_robot_flags_rebuild_the_arm_options() -> None:
    args = argparse.Namespace(urdf="my arm.urdf", robot=None, lock_joint=["j 1", "j2"], robot_default="planar")
    assert robot_flags(args) == "--urdf 'my arm.urdf' --lock-joint 'j 1' --lock-joint j2"
    args = argparse.Namespace(urdf=None, robot=None, lock_joint=None, robot_default="planar")
    assert robot_flags(args) == "--robot planar"
