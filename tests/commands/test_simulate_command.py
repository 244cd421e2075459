"""`pbsmc simulate` on every fully-actuated example-robot-data arm, and its refusals.

Asserted on what the command returns and writes (exit code, metrics.json and its verdict
record, the files), and on the gain search it ran, not on its sentences. A refused
argument: exit 2, and the offending option or value named on stderr.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from pbsmc_apps import cli
from pbsmc_apps.commands.simulate import EXIT_HELP
from pbsmc_apps.exit_codes import EXIT_CODES
from pbsmc_apps.studies import defaults
from pbsmc_apps.studies.defaults import DEFAULT_TORQUE_RATE_LIMIT, DEFAULT_TORQUE_RATE_SOURCE
from pbsmc_robot.feasibility.gains_text import format_gains, parse_gains

ARMS = ["ur3", "ur5", "ur10", "panda", "kinova", "z1", "double_pendulum"]


def record_searches(monkeypatch: pytest.MonkeyPatch, cache: Path) -> list[Any]:
    """The gain searches ``pbsmc simulate`` runs (``default_gains``'s results), in order, with an empty gain cache."""
    monkeypatch.setenv("PBSMC_CACHE_DIR", str(cache))  # a search runs: no entry of an earlier test answers it
    searches: list[Any] = []
    search = defaults.default_gains

    def recorded(*args: Any, **kwargs: Any) -> Any:
        searches.append(search(*args, **kwargs))
        return searches[-1]

    monkeypatch.setattr(defaults, "default_gains", recorded)
    return searches


# The UR5 (with the replay) in the default run; the table over the other arms is slow.
@pytest.mark.parametrize("name", [n if n == "ur5" else pytest.param(n, marks=pytest.mark.slow) for n in ARMS])
def test_simulate_runs_unchanged_on_every_arm(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No --search-budget: the gains, hence the run, are the same on a loaded machine as on an idle one."""
    searches = record_searches(monkeypatch, tmp_path / "cache")
    args = ["simulate", "--robot", name, "--duration", "0.3", "--out", str(tmp_path)]
    if name != "ur5":
        args.append("--no-html")
    assert cli.main(args) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["robot"] == name
    # The searched diagonal gains, found without a time limit, are the ones the run used.
    [search] = searches
    assert search.feasible and search.structure == "diagonal" and not search.stopped_by_time_limit
    assert metrics["gains"] == format_gains(search.K) and metrics["factor"] == search.factor
    n = len(metrics["joint_rmse_rad"])
    assert len(metrics["peak_torque_Nm"]) == n == search.K.shape[0]
    assert metrics["ee_error_rms_mm"] >= 0 and metrics["ee_error_max_mm"] >= metrics["ee_error_rms_mm"]
    assert metrics["verdict"]["exit_code"] == 0
    for png in ("tracking.png", "sigma.png", "torques.png"):
        assert (tmp_path / png).stat().st_size > 10_000
    if name == "ur5":
        assert "MeshCat.Viewer" in (tmp_path / "replay.html").read_text()


def test_simulate_refuses_a_floating_base(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--robot", "solo12", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "FreeFlyer" in err  # the offending joint type, named for the user
    assert not (tmp_path / "out").exists()


def test_simulate_refuses_an_unknown_joint_and_bad_potential(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["simulate", "--robot", "ur5", "--lock-joint", "nope", "--out", str(tmp_path / "a")]) == 2
    assert "'nope'" in capsys.readouterr().err
    assert cli.main(["simulate", "--robot", "ur5", "--r", "2.5", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "--r" in err and "2.5" in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_simulate_with_given_gains_on_the_bundled_urdf(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    searches = record_searches(monkeypatch, tmp_path / "cache")
    urdf = Path(__file__).resolve().parents[2] / "urdf" / "planar_2dof.urdf"
    args = ["simulate", "--urdf", str(urdf), "--gains", "[[2, 0], [2, 2]]", "--duration", "1", "--no-html",
            "--out", str(tmp_path)]  # fmt: skip
    assert cli.main(args) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert searches == []  # the given gains, not searched ones
    assert metrics["gains"] == format_gains(parse_gains("[[2, 0], [2, 2]]", 2)) and metrics["factor"] == "cholesky"
    assert metrics["status"] == "ok" and metrics["verdict"]["exit_code"] == 0


def _simulate_planar(out: Path, *extra: str, code: int = 0) -> dict:
    """metrics.json of a short run of the bundled 2-DoF arm (0.3 s, searched gains: the same for every call)."""
    args = ["simulate", "--robot", "planar", "--duration", "0.3", "--no-html", "--out", str(out), *extra]
    assert cli.main(args) == code
    return json.loads((out / "metrics.json").read_text())


def test_a_search_budget_limits_the_gain_search(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    searches = record_searches(monkeypatch, tmp_path / "cache")
    metrics = _simulate_planar(tmp_path, "--search-budget", "0.001")
    [search] = searches
    assert search.stopped_by_time_limit and search.feasible and metrics["status"] == "ok"
    assert metrics["gains"] == format_gains(search.K) and metrics["factor"] == search.factor


def test_simulate_defaults_to_the_implicit_law_and_runs_explicit_on_request(tmp_path: Path) -> None:
    implicit = _simulate_planar(tmp_path / "implicit")
    assert implicit["discretization"] == "implicit"
    assert implicit["period_s"] == pytest.approx(1e-3)
    assert implicit["horizon_s"] == pytest.approx(1e-3)  # default: one control period
    assert implicit["disturbance_gain"] == pytest.approx(0.3)  # the library default
    # The explicit law's torque rate exceeds the default limit of the verdict (1000 N m/s): exit 4. At the
    # default r = 1 its chattering also leaves the error over the tolerance (the less severe failure).
    explicit = _simulate_planar(tmp_path / "explicit", "--discretization", "explicit", code=4)
    assert explicit["verdict"]["failures"][0] == "exceeded_torque_rate"
    assert set(explicit["verdict"]["failures"]) <= {"exceeded_torque_rate", "missed_tolerance"}
    assert implicit["verdict"]["failures"] == []
    assert explicit["discretization"] == "explicit"
    assert explicit["horizon_s"] is None and explicit["disturbance_gain"] is None
    # The sampled law as printed chatters at the control rate; the implicit step does not
    # (measured at r = 1.3: total variation ~170 against ~46000 N m/s on this run).
    assert sum(implicit["chattering_index_Nm_per_s"]) < 0.02 * sum(explicit["chattering_index_Nm_per_s"])
    assert max(implicit["peak_torque_rate_Nm_per_s"]) < 0.5 * max(explicit["peak_torque_rate_Nm_per_s"])
    # ... and tracks as well.
    assert implicit["ee_error_rms_mm"] < 1.5 * explicit["ee_error_rms_mm"]


def test_simulate_passes_horizon_and_disturbance_gain(tmp_path: Path) -> None:
    metrics = _simulate_planar(tmp_path, "--horizon", "0.004", "--disturbance-gain", "0")
    assert metrics["discretization"] == "implicit" and metrics["period_s"] == pytest.approx(1e-3)
    assert metrics["horizon_s"] == pytest.approx(0.004) and metrics["disturbance_gain"] == 0.0


def test_simulate_passes_the_momentum_observer(tmp_path: Path) -> None:
    """--momentum-observer reaches the controller and metrics.json; without it the key is None."""
    metrics = _simulate_planar(tmp_path / "on", "--momentum-observer", "50", "--disturbance-gain", "0")
    assert metrics["momentum_observer_per_s"] == [50.0, 50.0] and metrics["disturbance_gain"] == 0.0
    assert metrics["status"] == "ok"
    assert _simulate_planar(tmp_path / "off")["momentum_observer_per_s"] is None


def test_simulate_passes_the_latency_policy(tmp_path: Path) -> None:
    """--latency-policy reaches simulate (the franka-like sensor's one period of delay) and metrics.json;
    the default is the library's."""
    from pbsmc_robot.observers.prediction import DEFAULT_LATENCY_POLICY

    # the verdict is not what is compared
    SENSED = ("--sensor", "franka-like", "--tolerance", "0.1", "--torque-rate-limit", "none")  # fmt: skip
    runs = {policy: _simulate_planar(tmp_path / policy, *SENSED, "--latency-policy", policy)
            for policy in ("sample", "predict")}  # fmt: skip
    assert [runs[p]["latency_policy"] for p in runs] == ["sample", "predict"]
    assert runs["sample"]["joint_rmse_rad"] != runs["predict"]["joint_rmse_rad"]
    default = _simulate_planar(tmp_path / "default", *SENSED)
    assert default["latency_policy"] == DEFAULT_LATENCY_POLICY
    assert default["joint_rmse_rad"] == runs[DEFAULT_LATENCY_POLICY]["joint_rmse_rad"]


@pytest.mark.parametrize(
    ("extra", "named", "not_named"),
    [
        # Which options the refusal names (and, for a bad value, the value as read).
        (["--discretization", "explicit", "--horizon", "0.002"], ["--horizon"], ["--disturbance-gain"]),
        (["--discretization", "explicit", "--horizon", "0.002", "--disturbance-gain", "0.5"],
         ["--horizon", "--disturbance-gain"], []),
        (["--discretization", "explicit", "--disturbance-gain", "0.5"], ["--disturbance-gain"], ["--horizon"]),
        (["--horizon", "0"], ["--horizon", "0.0"], []),
        (["--horizon", "-0.001"], ["--horizon", "-0.001"], []),
        (["--horizon", "nan"], ["--horizon", "nan"], []),
        (["--disturbance-gain", "1.5"], ["--disturbance-gain", "1.5"], []),
        (["--control-rate", "0"], ["--control-rate", "0.0"], []),
    ],
)  # fmt: skip
def test_simulate_refuses_bad_discretization_options(
    extra: list[str], named: list[str], not_named: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Refused before the arm is loaded or the gains are searched: the out folder stays empty.
    assert cli.main(["simulate", "--robot", "planar", "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert all(word in err for word in named), err
    assert not any(word in err for word in not_named), err
    assert not (tmp_path / "out").exists()


def test_simulate_refuses_an_unknown_discretization(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--discretization", "backward"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--discretization" in err and "'backward'" in err


# ------------------------------------------------------------------------ the verdict
PLANAR_URDF = Path(__file__).resolve().parents[2] / "urdf" / "planar_2dof.urdf"
PLANAR_GAINS = ["--gains", "diag:13.2245,5.31644", "--factor", "symmetric"]  # fixed: no gain search


def _simulate_urdf(urdf: Path, out: Path, *extra: str, duration: str = "1") -> tuple[int, dict]:
    """Exit code and metrics.json of a run of ``urdf`` (no replay)."""
    args = ["simulate", "--urdf", str(urdf), "--duration", duration, "--no-html", "--out", str(out), *extra]
    code = cli.main(args)
    return code, json.loads((out / "metrics.json").read_text())


def _findings(metrics: dict, kind: str) -> list[dict]:
    return [f for f in metrics["verdict"]["findings"] if f["kind"] == kind]


def test_the_tolerance_decides_the_exit_code(tmp_path: Path) -> None:
    # The command of the issue: --urdf urdf/planar_2dof.urdf --duration 1 --tolerance ...
    code, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "tight", "--tolerance", "1e-12")
    assert code == 3
    assert metrics["status"] == "ok"  # it completed; the verdict says it was not good enough
    verdict = metrics["verdict"]
    assert verdict["status"] == "missed_tolerance" and verdict["exit_code"] == 3 and verdict["tolerance"] == [1e-12] * 2
    assert verdict["passed"] is False and verdict["failures"] == ["missed_tolerance"]
    assert not verdict["default_tolerance"]
    [tolerance] = _findings(metrics, "tolerance")
    assert not tolerance["passed"] and tolerance["measured"] == pytest.approx(max(metrics["joint_max_error_rad"]))
    assert tolerance["threshold"] == 1e-12 and tolerance["count"] > 0
    assert [f["kind"] for f in verdict["findings"] if not f["passed"]] == ["tolerance"]

    code, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "loose", "--tolerance", "0.5")
    assert code == 0
    verdict = metrics["verdict"]
    assert verdict["status"] == "ok" and verdict["passed"] is True and verdict["exit_code"] == 0
    assert all(f["passed"] for f in verdict["findings"]) and verdict["failures"] == []
    [tolerance] = _findings(metrics, "tolerance")
    assert tolerance["threshold"] == 0.5 and tolerance["measured"] <= 0.5
    # No --torque-rate-limit: the torque rate is checked against the default, which says so.
    assert verdict["torque_rate_limit"] == [DEFAULT_TORQUE_RATE_LIMIT] * 2
    assert metrics["torque_rate_limit_Nm_per_s"] == DEFAULT_TORQUE_RATE_LIMIT
    assert metrics["torque_rate_limit_source"] == DEFAULT_TORQUE_RATE_SOURCE
    assert [f["passed"] for f in _findings(metrics, "torque_rate")] == [True]


def test_the_torque_rate_limit_crossed_both_ways(tmp_path: Path) -> None:
    code, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "free", *PLANAR_GAINS, "--tolerance", "0.5")
    assert code == 0
    peak = max(metrics["peak_torque_rate_Nm_per_s"])
    above = f"{2 * peak:.6g}"
    code, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path / "above", *PLANAR_GAINS, "--tolerance", "0.5", "--torque-rate-limit", above
    )
    assert code == 0 and metrics["verdict"]["passed"] is True and metrics["verdict"]["exit_code"] == 0
    assert metrics["torque_rate_limit_exceeded"] is False
    assert [f["passed"] for f in _findings(metrics, "torque_rate")] == [True]
    below = f"{0.5 * peak:.6g}"
    code, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path / "below", *PLANAR_GAINS, "--tolerance", "0.5", "--torque-rate-limit", below
    )
    assert code == 4
    verdict = metrics["verdict"]
    assert verdict["status"] == "exceeded_torque_rate" and verdict["exit_code"] == 4
    assert verdict["failures"] == ["exceeded_torque_rate"]
    [rate] = _findings(metrics, "torque_rate")
    assert not rate["passed"] and rate["threshold"] == pytest.approx(0.5 * peak, rel=1e-5)
    assert rate["measured"] == pytest.approx(peak) and rate["count"] > 0
    assert verdict["torque_rate_limit"] == [pytest.approx(0.5 * peak, rel=1e-5)] * 2
    assert metrics["torque_rate_limit_exceeded"] is True


def test_the_torque_rate_is_checked_by_default_and_none_turns_it_off(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The chattering explicit law (the user report's PASS): the default limit fails it, and the output says why."""
    explicit = [*PLANAR_GAINS, "--discretization", "explicit", "--tolerance", "0.5"]
    code, metrics = _simulate_urdf(PLANAR_URDF, tmp_path / "default", *explicit, duration="0.3")
    out = capsys.readouterr().out
    assert code == 4 and metrics["verdict"]["failures"] == ["exceeded_torque_rate"]
    assert max(metrics["peak_torque_rate_Nm_per_s"]) > DEFAULT_TORQUE_RATE_LIMIT
    [rate] = _findings(metrics, "torque_rate")
    assert not rate["passed"] and rate["threshold"] == DEFAULT_TORQUE_RATE_LIMIT
    assert metrics["torque_rate_limit_source"] == DEFAULT_TORQUE_RATE_SOURCE
    [line] = [x for x in out.splitlines() if x.startswith("torque-rate limit:")]
    assert line and metrics["torque_rate_limit_Nm_per_s"] == DEFAULT_TORQUE_RATE_LIMIT  # the limit the line states
    # 'none': not checked, and said so; nothing else fails.
    code, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path / "none", *explicit, "--torque-rate-limit", "none", duration="0.3"
    )
    capsys.readouterr()
    assert code == 0 and metrics["verdict"]["torque_rate_limit"] is None and _findings(metrics, "torque_rate") == []
    assert metrics["torque_rate_limit_Nm_per_s"] is None
    assert metrics["torque_rate_limit_source"] == "--torque-rate-limit none"
    # A number given: that limit, from the option.
    code, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path / "given", *explicit, "--torque-rate-limit", "1e9", duration="0.3"
    )
    assert code == 0 and metrics["torque_rate_limit_source"] == "--torque-rate-limit"
    assert metrics["verdict"]["torque_rate_limit"] == [1e9, 1e9]


def test_an_effort_limit_exceeded_or_saturated_exits_4(tmp_path: Path) -> None:
    weak = tmp_path / "weak_planar.urdf"
    text = PLANAR_URDF.read_text()
    assert 'effort="100"' in text
    weak.write_text(text.replace('effort="100"', 'effort="2"'))  # the run needs about 6 N m on joint1
    code, metrics = _simulate_urdf(weak, tmp_path / "over", *PLANAR_GAINS, "--tolerance", "0.5")
    assert code == 4
    verdict = metrics["verdict"]
    assert verdict["status"] == "exceeded_effort" and verdict["exit_code"] == 4
    assert verdict["failures"] == ["exceeded_effort"]
    [effort] = _findings(metrics, "effort")
    assert not effort["passed"] and effort["threshold"] == 2.0  # joint1's limit, from the URDF
    assert effort["joint"] == 0 and effort["measured"] == pytest.approx(metrics["peak_torque_Nm"][0])
    assert effort["count"] > 0 and effort["ratio"] > 1
    # Clipped at the limit, the torque no longer exceeds it, but the verdict says it was clipped.
    code, metrics = _simulate_urdf(weak, tmp_path / "clipped", *PLANAR_GAINS, "--tolerance", "0.5", "--saturate")
    assert code == 4 and metrics["saturation_count"] > 0
    assert "saturated" in metrics["verdict"]["failures"] and "exceeded_effort" not in metrics["verdict"]["failures"]
    [saturation] = _findings(metrics, "saturation")
    assert not saturation["passed"] and saturation["count"] == metrics["saturation_count"]
    assert saturation["time"] is not None and saturation["time"] >= 0.0


def test_a_diverged_run_exits_5(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # The explicit law sampled at 20 Hz with a steep potential: the loop is unstable.
    code, metrics = _simulate_urdf(
        PLANAR_URDF, tmp_path, "--discretization", "explicit", "--control-rate", "20", "--gains", "100",
        "--factor", "symmetric", "--k", "100", "--r", "1.99",
    )  # fmt: skip
    assert code == 5 and metrics["status"] == "diverged"
    verdict = metrics["verdict"]
    assert verdict["status"] == "diverged" and verdict["exit_code"] == 5 and "diverged" in verdict["failures"]
    [completion] = _findings(metrics, "completion")
    assert not completion["passed"] and completion["status"] == "diverged"
    assert 0.0 <= completion["measured"] < 1.0  # stopped before the end of the 1 s run


@pytest.mark.parametrize(
    ("extra", "option", "value"),
    [
        (["--tolerance", "0"], "--tolerance", "0.0"),
        (["--tolerance=-1e-3"], "--tolerance", "-0.001"),
        (["--tolerance", "nan"], "--tolerance", "nan"),
        (["--torque-rate-limit", "0"], "--torque-rate-limit", "0.0"),
        (["--torque-rate-limit", "inf"], "--torque-rate-limit", "inf"),
        (["--torque-rate-limit=-5"], "--torque-rate-limit", "-5.0"),
    ],
)
def test_simulate_refuses_bad_verdict_thresholds(
    extra: list[str], option: str, value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Refused before the arm is loaded or the gains are searched.
    assert cli.main(["simulate", "--robot", "planar", "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert option in err and value in err
    assert not (tmp_path / "out").exists()


def test_the_help_documents_the_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--tolerance RAD" in out and "--torque-rate-limit NM_PER_S" in out
    # The epilog lists every exit code the command returns: 0, 2 and those of the verdicts.
    assert EXIT_HELP.strip() in out
    listed = {int(code) for code in re.findall(r"^  (\d)  ", EXIT_HELP, re.M)}
    assert listed == {0, 2, *EXIT_CODES.values()}
