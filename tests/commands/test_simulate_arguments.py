"""`pbsmc simulate` refuses a bad argument before anything slow: exit 2, the option named, no gain search.

Arguments that need no arm are refused before it is loaded (``load_robot`` is made to fail the
test if called); those that need it (``--gains``, a ``--law-torque-limit`` list) right after,
before any gain search or check (``default_gains`` and ``check_surface`` fail the test if called).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import pbsmc_robot.feasibility.check as feasibility_check
from pbsmc_apps import cli
from pbsmc_apps.commands import simulate
from pbsmc_apps.studies import defaults


def _forbid(monkeypatch: pytest.MonkeyPatch, owner: Any, name: str) -> None:
    def called(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError(f"{name} ran before the bad argument was refused")

    monkeypatch.setattr(owner, name, called)


@pytest.fixture
def no_search(monkeypatch: pytest.MonkeyPatch) -> None:
    """No gain search and no check of given gains may run."""
    _forbid(monkeypatch, defaults, "default_gains")
    _forbid(monkeypatch, feasibility_check, "check_surface")


def _refused(args: list[str], out: Path, capsys: pytest.CaptureFixture[str]) -> str:
    assert cli.main(["simulate", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert not out.exists()
    return err


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--duration", "-1"], ["--duration", "-1.0"]),
        (["--duration", "0"], ["--duration", "0.0"]),
        (["--duration", "nan"], ["--duration", "nan"]),
        (["--duration", "inf"], ["--duration", "inf"]),
        (["--duration", "0.0001"], ["--duration", "one control period"]),
        (["--amplitude", "0"], ["--amplitude", "0.0"]),
        (["--amplitude", "nan"], ["--amplitude", "nan"]),
        (["--k", "0"], ["--k", "0.0"]),
        (["--k", "inf"], ["--k", "inf"]),
        (["--r", "2"], ["--r", "2.0", "[1, 2)"]),
        (["--r", "0.5"], ["--r", "0.5"]),
        (["--s", "0.5"], ["--s", "0.5"]),
        (["--control-rate", "-5"], ["--control-rate", "-5.0"]),
        (["--search-budget", "0"], ["--search-budget", "0.0"]),
        (["--search-budget", "nan"], ["--search-budget", "nan"]),
        (["--tolerance", "0"], ["--tolerance", "0.0"]),
        (["--torque-rate-limit", "0"], ["--torque-rate-limit", "0.0"]),
        (["--law-torque-limit", "-1"], ["--law-torque-limit", "-1"]),
        (["--law-torque-rate-limit", "0"], ["--law-torque-rate-limit", "0.0"]),
        (["--horizon", "0"], ["--horizon"]),
        (["--momentum-observer", "0"], ["--momentum-observer", "0.0", "1/s"]),
        (["--momentum-observer", "-50"], ["--momentum-observer", "-50.0"]),
        (["--momentum-observer", "nan"], ["--momentum-observer", "nan"]),
        (["--mujoco-floor", "0"], ["--mujoco-floor", "--engine mujoco"]),
        (["--sensor", "franka-like", "--control-rate", "500"], ["--sensor franka-like", "1000 Hz", "500"]),
        (["--sensor", "ur-like"], ["--sensor ur-like", "500 Hz", "--control-rate 500"]),
    ],
)  # fmt: skip
def test_refused_before_the_arm_is_loaded(
    extra: list[str], words: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str], no_search: None,
) -> None:  # fmt: skip
    _forbid(monkeypatch, simulate, "load_robot")
    err = _refused(["--robot", "ur5", *extra], tmp_path / "out", capsys)
    assert all(word in err for word in words), err


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--gains", "diag:1,2"], ["diag:1,2"]),
        (["--gains", "[[1, 0], [0, 1]]"], ["(2, 2)", "(6, 6)"]),
        (["--law-torque-limit", "1,2"], ["--law-torque-limit", "2 values", "6 joints"]),
    ],
)
def test_refused_once_the_arm_is_loaded_before_any_search(
    extra: list[str], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str], no_search: None
) -> None:
    err = _refused(["--robot", "ur5", *extra], tmp_path / "out", capsys)
    assert all(word in err for word in words), err


def test_a_torque_rate_limit_that_is_not_a_number(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--torque-rate-limit", "fast"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--torque-rate-limit" in err and "'fast'" in err and "'none'" in err
