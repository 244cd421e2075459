"""``pbsmc reproduce-paper``: progress while it runs; a claim not confirmed is a finding, a run that stops is not."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from pbsmc_apps.cli import main
from pbsmc_apps.commands import reproduce_paper as command
from pbsmc_apps.studies.executors import COMPILE_NOTICE
from pbsmc_apps.studies.reproduction import PAPER_REACHING_TIME, Status, all_verdicts


@dataclass(frozen=True)
class CommandRun:
    code: int
    out: list[str]
    err: list[str]
    folder: Path

    @property
    def records(self) -> list[dict]:
        return json.loads((self.folder / "metrics.json").read_text())["runs"]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> CommandRun:
    """Two 0.3 s runs of the paper's law: the paper's t ~ 1 s is not confirmed (erratum 3), every run completes."""
    folder = tmp_path_factory.mktemp("paper")
    out, err = io.StringIO(), io.StringIO()
    args = ["reproduce-paper", "--duration", "0.3", "--rates", "500", "--laws", "explicit", "--out", str(folder)]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return CommandRun(code, out.getvalue().splitlines(), err.getvalue().splitlines(), folder)


def test_progress_names_each_run_and_phase_on_stderr_as_it_starts(short_run: CommandRun) -> None:
    progress = [line for line in short_run.err if line != COMPILE_NOTICE]
    assert progress[:4] == [
        "run 1 of 2: (a) U = 2 ||sigma||_2^1.3, explicit law, 500 Hz, 0.3 s ...",
        "run 2 of 2: (b) U = 2 ||sigma||_1, explicit law, 500 Hz, 0.3 s ...",
        f"drawing the figures into {short_run.folder} ...",
        "writing metrics.json and report.md ...",
    ]
    assert progress[4].startswith("done in ") and len(progress) == 5
    assert not any(line.startswith("run 1 of 2") for line in short_run.out)


def test_a_claim_not_confirmed_is_a_finding_and_exits_0(short_run: CommandRun) -> None:
    assert short_run.code == 0
    assert any(
        line.startswith("    not confirmed: The sliding variables reach zero at t ~ 1.0 s") for line in short_run.out
    )
    assert short_run.out[-2].startswith("findings, not failures: ")
    assert any(v.status is Status.NOT_CONFIRMED for v in all_verdicts(short_run.records, PAPER_REACHING_TIME))
    assert short_run.out[-1].startswith("exit code 0: every run completed")
    assert command.EXIT_INCOMPLETE == 5 and command.exit_code([{**short_run.records[0], "status": "diverged"}]) == 5
    assert command.exit_code(short_run.records) == 0


def test_a_run_that_did_not_complete_exits_5_and_is_named(short_run: CommandRun) -> None:
    records = short_run.records
    verdicts = all_verdicts(records, PAPER_REACHING_TIME)
    assert any(v.status is Status.NOT_CONFIRMED for v in verdicts)
    stopped = [{**records[0], "status": "diverged", "message": "state not finite at t = 0.1 s"}, *records[1:]]
    assert command.exit_code(stopped) == command.EXIT_INCOMPLETE == 5
    lines = command.summary_lines(verdicts, {"report": short_run.folder / "report.md"}, stopped, 0.3)
    assert lines[-3].startswith("findings, not failures: ")
    assert lines[-2].startswith("1 of 2 runs did not complete")
    assert "(a) U = 2 ||sigma||_2^1.3, explicit law, 500 Hz: diverged (state not finite at t = 0.1 s)" in lines[-2]
    assert lines[-1].startswith("exit code 5: a run did not complete")


def test_help_names_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["reproduce-paper", "--help"])
    text = capsys.readouterr().out
    assert "is a finding" in text and "5  a run did not complete" in text
