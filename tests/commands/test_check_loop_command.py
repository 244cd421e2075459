"""``pbsmc check-loop``: verdict, exit codes and JSON of the loop check on the planar arm."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pbsmc_apps import cli

PLANAR = ["check-loop", "--robot", "planar", "--gains", "diag:13.2,5.3", "--factor", "symmetric", "--sensor",
          "franka-like"]  # fmt: skip


@pytest.mark.parametrize(("horizon", "code"), [("0.01", 0), ("0.001", 3)])
def test_exit_code_and_json_follow_the_verdict(tmp_path: Path, horizon: str, code: int) -> None:
    out = tmp_path / "out"
    assert cli.main([*PLANAR, "--samples", "1", "--horizon", horizon, "--out", str(out)]) == code
    record = json.loads((out / "check_loop.json").read_text())
    assert record["exit_code"] == code
    check = record["check"]
    assert check["stable"] is (code == 0)
    assert (check["spectral_radius"] <= 1.0 + check["rho_tolerance"]) is (code == 0)
    assert len(check["windows"]) == 2 * 2  # two plants, two start times
    if code == 0:
        assert check["gain_margin"][0] < 1.0 < check["gain_margin"][1]
        assert check["delay_margin"] >= 0


def test_bad_arguments_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([*PLANAR, "--k", "-1"]) == 2
    assert cli.main([*PLANAR, "--samples", "-1"]) == 2


def test_latency_policy_reaches_the_check(tmp_path: Path) -> None:
    from pbsmc_robot.observers.prediction import DEFAULT_LATENCY_POLICY

    radii = {}
    for policy in ("sample", "predict", None):
        out = tmp_path / str(policy)
        extra = [] if policy is None else ["--latency-policy", policy]
        cli.main([*PLANAR, "--samples", "0", "--horizon", "0.01", *extra, "--out", str(out)])
        check = json.loads((out / "check_loop.json").read_text())["check"]
        assert check["latency_policy"] == (policy or DEFAULT_LATENCY_POLICY)
        radii[policy] = check["spectral_radius"]
    assert radii[None] == radii[DEFAULT_LATENCY_POLICY]
    assert radii["sample"] != radii["predict"]  # the rule changes the loop the check linearizes
    with pytest.raises(SystemExit) as exc:  # argparse's choices
        cli.main([*PLANAR, "--latency-policy", "now"])
    assert exc.value.code == 2
