"""``pbsmc tune``: selection on hand-built results, the refusal, reproducible JSON whichever executor, lost tasks."""

from __future__ import annotations

import dataclasses
import json
import math
import shlex
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_apps.cli import build_parser, main
from pbsmc_apps.studies.defaults import default_gains, default_joint_trajectory
from pbsmc_apps.studies.executors import open_executor
from pbsmc_apps.studies.law_tuning import (
    FAILED,
    LAW_RATE_MARGIN,
    Candidate,
    CandidateGrid,
    Limits,
    SampleResult,
    TuningSetup,
    Uncertainty,
    draw_samples,
    law_rate_limit,
    pareto_front,
    select,
    summarize_all,
    tune,
)
from pbsmc_apps.studies.law_tuning.report import dumps, simulate_command, tuning_document
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.feasibility.gains_text import parse_gains

# ------------------------------------------------------------------ hand-built selection

LIMITS = Limits((10.0, 10.0), 100.0)
NAMES = ("shoulder", "elbow")


def _ok(c: int, s: int, rmse: float, torque: tuple[float, float] = (5.0, 5.0),
        rate: tuple[float, float] = (50.0, 50.0)) -> SampleResult:  # fmt: skip
    return SampleResult(c, s, "ok", "completed", rmse, 2 * rmse, torque, rate)


def _bad(c: int, s: int, status: str, message: str) -> SampleResult:
    return SampleResult(c, s, status, message, math.nan, math.nan, (), ())


def _grid(n: int) -> list[Candidate]:
    return [Candidate(1.3, float(i + 1), 1.0, 0.3, 1.0) for i in range(n)]


def _hand_built() -> list[SampleResult]:
    """Two samples per candidate; the answer to every question is known by construction.

    0: feasible, worst RMSE 2e-3.
    1: feasible, worst RMSE 1.0000e-3, worst rate 80.
    2: feasible, worst RMSE 1.0004e-3 (the same to 3 digits: a tie), worst rate 60: chosen.
    3: the figures of 2 exactly, later in the grid: loses the tie on grid order.
    4: best RMSE, torque rate 150 > 100 in sample 1 only: rejected by the rate alone.
    5: best RMSE, torque 12 > 10 on the elbow in both samples: rejected by the torque alone.
    6: sample 1 lost with its worker.
    7: sample 0 diverged.
    8: torque rate exactly at the limit (100): not exceeded, feasible, RMSE 3e-3.
    """
    return [
        _ok(0, 0, 1e-3), _ok(0, 1, 2e-3),
        _ok(1, 0, 1.0e-3, rate=(80.0, 10.0)), _ok(1, 1, 0.5e-3),
        _ok(2, 0, 0.9e-3), _ok(2, 1, 1.0004e-3, rate=(20.0, 60.0)),
        _ok(3, 0, 0.9e-3), _ok(3, 1, 1.0004e-3, rate=(20.0, 60.0)),
        _ok(4, 0, 1e-5), _ok(4, 1, 1e-5, rate=(150.0, 20.0)),
        _ok(5, 0, 1e-5, torque=(1.0, 12.0)), _ok(5, 1, 1e-5, torque=(1.0, 11.0)),
        _ok(6, 0, 1e-5), _bad(6, 1, FAILED, "worker died: BrokenProcessPool: a process died"),
        _bad(7, 0, "diverged", "|v| exceeded 1e4 at t = 0.3 s"), _ok(7, 1, 1e-5),
        _ok(8, 0, 3e-3, rate=(100.0, 100.0)), _ok(8, 1, 1e-3),
    ]  # fmt: skip


def test_selection_on_a_hand_checked_grid() -> None:
    results = _hand_built()
    summaries = summarize_all(_grid(9), results[::-1], LIMITS, NAMES)  # any order of the results
    selection = select(summaries)
    assert selection.chosen == 2 and selection.closest is None
    assert selection.feasible == (0, 1, 2, 3, 8)
    reasons = {s.index: s.reasons for s in summaries}
    assert reasons[4] == ("torque rate 150 > 100 N m/s in 1/2 samples",)
    assert reasons[5] == ("torque 12 > 10 N m (elbow) in 2/2 samples",)
    assert reasons[6] == ("sample 1 failed: worker died: BrokenProcessPool: a process died",)
    assert reasons[7] == ("sample 0 diverged: |v| exceeded 1e4 at t = 0.3 s",)
    assert summaries[6].lost == 1 and summaries[7].lost == 0
    # the figures of a rejected or failed candidate are over the samples that ran
    assert summaries[6].worst_rmse == 1e-5 and summaries[7].worst_rmse == 1e-5
    two = summaries[2]
    assert (two.worst_rmse, two.median_rmse, two.worst_torque_rate) == (1.0004e-3, (0.9e-3 + 1.0004e-3) / 2, 60.0)
    assert two.median_torque_rate == 55.0 and two.worst_torque_ratio == 0.5 and two.violation == 0.6
    assert summaries[5].worst_peak_torque == (1.0, 12.0) and summaries[5].torque_exceeded == 2
    assert summaries[4].rate_exceeded == 1 and summaries[4].torque_exceeded == 0
    # of the candidates that ran every sample, 5 (RMSE 1e-5 at the lowest rate, 50) dominates all the others
    assert pareto_front(summaries) == [5]


def test_exact_ties_go_to_grid_order_and_rmse_beats_rate() -> None:
    results = [_ok(0, 0, 2e-3, rate=(10.0, 10.0)), _ok(1, 0, 1e-3, rate=(90.0, 0.0)), _ok(2, 0, 1e-3, rate=(90.0, 0.0))]
    assert select(summarize_all(_grid(3), results, LIMITS)).chosen == 1


def test_refusal_shows_the_closest_candidate() -> None:
    results = [
        _ok(0, 0, 1e-4, rate=(200.0, 0.0)),  # v = 2
        _ok(1, 0, 5e-3, torque=(15.0, 0.0)),  # v = 1.5: closest
        _bad(2, 0, FAILED, "ValueError: boom"),  # no figures: after every candidate that ran
        _ok(3, 0, 1e-4, torque=(15.0, 0.0)),  # v = 1.5 as well, lower RMSE: closer than 1
    ]
    selection = select(summarize_all(_grid(4), results, LIMITS))
    assert not selection.found and selection.chosen is None and selection.closest == 3
    only_failed = select(summarize_all(_grid(1), [_bad(0, 0, FAILED, "ValueError: boom")], LIMITS))
    assert only_failed.closest == 0


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(ParameterError):
        Limits((10.0, 0.0), 100.0)
    with pytest.raises(ParameterError):
        Limits((10.0,), -1.0)
    with pytest.raises(ParameterError, match="r must lie"):
        CandidateGrid(exponents=(2.0,))
    with pytest.raises(ParameterError, match="repeat"):
        CandidateGrid(potential_gains=(1.0, 1.0))
    with pytest.raises(ParameterError, match="alpha"):
        CandidateGrid(disturbance_gains=(1.5,))
    with pytest.raises(ParameterError, match="payload"):
        Uncertainty((2.0, 1.0))
    with pytest.raises(ParameterError, match="no candidates"):
        select([])


def test_grid_order_and_the_seeded_plants() -> None:
    grid = CandidateGrid((1.0, 1.3), (1.0,), (1.0, 50.0), (0.3,), (0.5, 1.0))
    assert len(grid) == 8
    assert [(c.r, c.horizon_periods, c.bandwidth_scale) for c in grid.candidates()[:4]] == [
        (1.0, 1.0, 0.5), (1.0, 1.0, 1.0), (1.0, 50.0, 0.5), (1.0, 50.0, 1.0)]  # fmt: skip
    uncertainty = Uncertainty((0.5, 1.5), (0.8, 1.2))
    planar = load_arm("planar")
    a, b = draw_samples(uncertainty, 6, planar, seed=7), draw_samples(uncertainty, 6, planar, seed=7)
    assert a == b and a != draw_samples(uncertainty, 6, planar, seed=8)
    assert draw_samples(uncertainty, 3, planar, seed=7) == a[:3]  # a sample does not depend on how many follow
    assert len({s.seed for s in a}) == 6
    assert all(0.5 <= s.payload <= 1.5 and all(0.8 <= f <= 1.2 for f in s.friction_scale) for s in a)
    plant = a[0].plant(planar)
    assert np.allclose(plant.damping, planar.damping * np.asarray(a[0].friction_scale))
    mass = sum(i.mass for i in plant.model.inertias) - sum(i.mass for i in planar.model.inertias)
    assert mass == pytest.approx(a[0].payload)


# ------------------------------------------------------------------------- real runs

GRID = CandidateGrid((1.3,), (1.0,), (1.0, 50.0), (0.01,), (1.0,))
"""Two candidates: h' = h (about 1.4e4 N m/s on the planar arm's franka-like sensor) and h' = 50 h (under 1000)."""
UNCERTAINTY = Uncertainty((0.0, 0.4), (0.5, 2.0))


@pytest.fixture(scope="module")
def planar_setup() -> TuningSetup:
    robot = load_arm("planar")
    trajectory, box = default_joint_trajectory(robot)
    search = default_gains(robot, box)
    assert search.feasible
    return TuningSetup(robot, trajectory, trajectory(0.0)[0], search.K, search.factor, 1.5, 1000.0, "franka-like")


def _document(result: Any) -> str:
    return dumps(tuning_document(result, {"robot": {"name": "planar_2dof"}}, "--robot planar", 0.3))


def test_tuning_json_is_identical_across_runs_and_executors(planar_setup: TuningSetup) -> None:
    limits = Limits(tuple(planar_setup.robot.effort_limit), 1000.0)
    texts = []
    for _ in range(2):
        with open_executor(None, 2) as pool:
            texts.append(_document(tune(planar_setup, GRID, UNCERTAINTY, 2, limits, pool, seed=3, progress=False)))
    with ThreadPoolExecutor(2) as threads:
        threaded = tune(planar_setup, GRID, UNCERTAINTY, 2, limits, threads, seed=3, progress=False)
    texts.append(_document(threaded))
    assert texts[0] == texts[1] == texts[2]
    doc = json.loads(texts[0])
    assert [r["status"] for r in doc["results"]] == ["ok"] * 4
    planar = planar_setup.robot
    assert [s["seed"] for s in doc["samples"]] == [s.seed for s in draw_samples(UNCERTAINTY, 2, planar, seed=3)]
    # the long horizon is the one within 1000 N m/s; the one-period horizon chatters on the encoder steps
    assert doc["selection"]["chosen"] == 1 and doc["candidates"][1]["feasible"]
    assert doc["candidates"][0]["reasons"][0].startswith("torque rate ")
    assert "wall_time" not in texts[0]
    # a different seed draws other plants
    with ThreadPoolExecutor(2) as threads:
        other = tune(planar_setup, GRID, UNCERTAINTY, 2, limits, threads, seed=4, progress=False)
    assert _document(other) != texts[2]


def test_printed_command_is_one_pbsmc_simulate_accepts(planar_setup: TuningSetup) -> None:
    limits = Limits(tuple(planar_setup.robot.effort_limit), 1000.0)
    with ThreadPoolExecutor(2) as threads:
        result = tune(planar_setup, GRID, UNCERTAINTY, 1, limits, threads, progress=False)
    command = simulate_command(result, 1, "--robot planar", 0.3)
    argv = shlex.split(command)
    assert argv[:2] == ["pbsmc", "simulate"]
    args = build_parser().parse_args(argv[1:])
    candidate = result.candidates[1]
    assert isinstance(candidate, Candidate)
    assert (args.k, args.r, args.s, args.disturbance_gain) == (candidate.k, candidate.r, 2.0, 0.01)
    assert args.horizon == pytest.approx(0.05) and args.discretization == "implicit"
    assert (args.sensor, args.control_rate, args.duration, args.factor) == ("franka-like", 1000.0, 1.5,
                                                                           planar_setup.factor)  # fmt: skip
    assert np.allclose(parse_gains(args.gains, 2), planar_setup.gains(candidate), rtol=1e-5)
    assert args.torque_rate_limit == 1000.0


class _KillsOneWorker(Executor):
    """A thread pool whose task ``doomed`` comes back as Dask's KilledWorker (its workers died under it)."""

    def __init__(self, doomed: int) -> None:
        self.pool = ThreadPoolExecutor(2)
        self.doomed, self.count = doomed, 0

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future:
        index, self.count = self.count, self.count + 1
        if index != self.doomed:
            return self.pool.submit(fn, *args, **kwargs)
        from distributed import KilledWorker

        future: Future = Future()
        worker = SimpleNamespace(address="tcp://10.0.0.9:40000")  # the scheduler's WorkerState, as far as read
        future.set_exception(KilledWorker("evaluate_task-3", worker, 3))  # type: ignore[arg-type]
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self.pool.shutdown(wait=wait, cancel_futures=cancel_futures)


def test_a_task_lost_with_its_worker_is_a_failed_row_and_counted(planar_setup: TuningSetup) -> None:
    pytest.importorskip("distributed")
    limits = Limits(tuple(planar_setup.robot.effort_limit), 1000.0)
    executor = _KillsOneWorker(doomed=3)  # candidate 1 (the feasible one), sample 1
    result = tune(planar_setup, GRID, UNCERTAINTY, 2, limits, executor, progress=False)
    executor.shutdown()
    lost = result.results[3]
    assert (lost.candidate, lost.sample, lost.status) == (1, 1, FAILED)
    assert lost.message.startswith("worker died: KilledWorker")
    assert result.lost_runs == 1 and result.failed_runs == 1
    assert result.summaries[1].reasons == (f"sample 1 failed: {lost.message}",)
    # the only candidate within the limits lost a sample: none is chosen, and the closest is one that ran
    # every sample (0, over the rate), not the one with a sample unknown
    assert not result.selection.found and result.selection.closest == 0
    doc = json.loads(_document(result))
    assert doc["runs"] == {
        "total": 4,
        "not_completed": 1,
        "raised": 1,
        "lost": 1,
        "screened_candidates": 0,
        "validation": 0,
    }  # nothing feasible: nothing to validate


def test_cli_refuses_when_no_candidate_meets_the_limits(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Without the law's own rate limit (the old behaviour), 1 N m/s is out of reach of every candidate."""
    out = tmp_path / "tune"
    argv = ["tune", "--robot", "planar", "--samples", "2", "--duration", "1.5", "--r", "1.3", "--k", "1",
            "--horizon-periods", "1,50", "--disturbance-gain", "0.01", "--bandwidth-scale", "1",
            "--torque-rate-limit", "1", "--no-law-rate-limit", "--workers", "2", "--no-progress",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 3
    err = capsys.readouterr().err.splitlines()
    # one line per phase as it starts, flushed; no progress lines with --no-progress
    assert err[0].startswith("searching the surface gains K_0")
    assert any(": 2 candidates x 2 plants = 4 runs of 1.5 s" in line for line in err)
    assert (out / "tuning.json").is_file() and not any(" runs done" in line for line in err)  # written; no progress
    doc = json.loads((out / "tuning.json").read_text())
    # The law ran without a torque-rate limit of its own: 1 N m/s was only checked.
    assert doc["settings"]["law_rate_limit"] is False and doc["settings"]["law_torque_rate_limit"] is None
    # The closest candidate is the long horizon (r = 1.3, k = 1, h' = 50 h, alpha = 0.01, b = 1); over the
    # rate in both samples.
    closest = doc["closest"]
    assert closest == doc["candidates"][1] | {k: closest[k] for k in ("gains", "gains_text", "simulate_command")}
    assert not closest["feasible"] and closest["rate_exceeded_samples"] == 2
    assert closest["worst"]["peak_torque_rate"] > 1.0
    assert [r["candidate"] for r in doc["results"] if r["candidate"] == 1 and max(r["peak_torque_rate"]) > 1.0] == [
        1,
        1,
    ]
    assert doc["grid"]["horizon_periods"] == [1.0, 50.0] and doc["grid"]["r"] == [1.3] and doc["grid"]["k"] == [1.0]
    assert "--law-torque-rate-limit" not in doc["closest"]["simulate_command"]
    assert doc["chosen"] is None and doc["closest"]["index"] == 1
    assert doc["selection"] == {**doc["selection"], "found": False, "feasible": 0, "candidates": 2}
    assert doc["closest"]["simulate_command"].startswith("pbsmc simulate --robot planar ")
    assert {p.name for p in out.iterdir()} == {"tuning.json", "report.md", "pareto.png", "timing.json"}
    assert (out / "report.md").stat().st_size > 0 and (out / "pareto.png").stat().st_size > 0


def test_cli_checks_its_options_before_running(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = ["--out", str(tmp_path / "out")]
    assert main(["tune", "--robot", "planar", "--sensor", "ur-like", "--control-rate", "1000", *out]) == 2
    err = capsys.readouterr().err
    assert "--sensor ur-like" in err and "--control-rate" in err  # the two options that disagree
    assert main(["tune", "--robot", "planar", "--torque-rate-limit", "0", *out]) == 2
    assert "--torque-rate-limit" in capsys.readouterr().err
    assert main(["tune", "--robot", "planar", "--disturbance-gain", "2", *out]) == 2
    assert "2.0" in capsys.readouterr().err  # the offending alpha
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ the law's own rate limit


def test_the_law_rate_limit_is_the_checked_limit_less_a_rounding_margin() -> None:
    assert law_rate_limit(1000.0) == 999.999 and LAW_RATE_MARGIN == 1e-6
    assert law_rate_limit(500.0) == 499.9995
    with pytest.raises(ParameterError, match="must be a positive number of N m/s"):
        law_rate_limit(0.0)
    with pytest.raises(ParameterError, match="must be a positive number of N m/s"):
        law_rate_limit(math.inf)


def test_with_the_law_rate_limit_every_run_holds_the_limit_and_the_short_horizon_passes(
    planar_setup: TuningSetup,
) -> None:
    """The h' = h candidate exceeds 1000 N m/s by 14x unlimited (the test above); limited, no run exceeds it."""
    limited = dataclasses.replace(planar_setup, law_torque_rate_limit=law_rate_limit(1000.0))
    controller = limited.controller(GRID.candidates()[0])
    assert controller.torque_rate_limit is not None and np.all(controller.torque_rate_limit == 999.999)
    assert controller.torque_limit is None  # the URDF effort limits stay a check, not a limit of the law
    assert planar_setup.controller(GRID.candidates()[0]).torque_rate_limit is None
    limits = Limits(tuple(planar_setup.robot.effort_limit), 1000.0)
    with ThreadPoolExecutor(2) as threads:
        result = tune(limited, GRID, UNCERTAINTY, 2, limits, threads, seed=3, progress=False)
    assert [r.status for r in result.results] == ["ok"] * 4
    assert all(r.max_torque_rate <= 1000.0 for r in result.results)
    assert all(s.feasible for s in result.summaries)  # h' = h is now within the limit too
    doc = json.loads(_document(result))
    assert doc["settings"]["law_rate_limit"] is True and doc["settings"]["law_torque_rate_limit"] == 999.999
    command = doc["chosen"]["simulate_command"]
    assert command.endswith("--torque-rate-limit 1000 --law-torque-rate-limit 999.999")
    assert build_parser().parse_args(shlex.split(command)[1:]).law_torque_rate_limit == 999.999


def test_the_printed_line_reproduces_the_rate_limited_law(
    planar_setup: TuningSetup, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """pbsmc simulate with the printed line: the law's own limit holds, the verdict checks it and passes."""
    limited = dataclasses.replace(planar_setup, law_torque_rate_limit=law_rate_limit(1000.0))
    limits = Limits(tuple(planar_setup.robot.effort_limit), 1000.0)
    with ThreadPoolExecutor(1) as threads:
        result = tune(limited, GRID, UNCERTAINTY, 1, limits, threads, progress=False)
    argv = shlex.split(simulate_command(result, 0, "--robot planar", 0.3))
    assert main([*argv[1:], "--no-html", "--out", str(tmp_path)]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["verdict"]["passed"] is True and metrics["verdict"]["exit_code"] == 0
    assert [f["passed"] for f in metrics["verdict"]["findings"] if f["kind"] == "torque_rate"] == [True]
    assert metrics["law_torque_rate_limit_Nm_per_s"] == [999.999, 999.999] and metrics["law_torque_limit_Nm"] is None
    assert metrics["limited_steps"] > 0 and max(metrics["peak_torque_rate_Nm_per_s"]) <= 1000.0
    # the run is the tuning's on its first plant but for the plant: the nominal arm rates alike
    assert max(metrics["peak_torque_rate_Nm_per_s"]) == pytest.approx(result.results[0].max_torque_rate, rel=0.2)


@pytest.mark.parametrize(
    ("extra", "value"),
    [
        (["--law-torque-limit", "abc"], "'abc'"),
        (["--law-torque-limit", "0"], "'0'"),
        (["--law-torque-limit", "1,2,3"], "3"),  # three values for an arm of two joints
        (["--law-torque-rate-limit", "-5"], "-5"),
    ],
)
def test_simulate_refuses_bad_law_limits(
    extra: list[str], value: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    assert main(["simulate", "--robot", "planar", "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert extra[0] in err and value in err
    assert not (tmp_path / "out").exists()  # refused before the gain search and the run


def test_simulate_passes_the_law_limits_to_the_controller(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    argv = ["simulate", "--robot", "planar", "--duration", "0.5", "--gains", "diag:13.2245,5.31644", "--factor",
            "symmetric", "--law-torque-limit", "urdf", "--law-torque-rate-limit", "5", "--no-html",
            "--out", str(tmp_path)]  # fmt: skip
    main(argv)
    capsys.readouterr()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["law_torque_limit_Nm"] == [100.0, 100.0] and metrics["law_torque_rate_limit_Nm_per_s"] == [5, 5]
    assert metrics["limited_steps"] > 0 and max(metrics["peak_torque_rate_Nm_per_s"]) <= 5.0 * (1 + 1e-9)
    main([*argv[:-2], "--law-torque-limit", "5,7", "--out", str(tmp_path / "list")])
    listed = json.loads((tmp_path / "list" / "metrics.json").read_text())
    assert listed["law_torque_limit_Nm"] == [5.0, 7.0] and max(listed["peak_torque_Nm"]) <= 7.0
    assert listed["law_torque_rate_limit_Nm_per_s"] == [5, 5] and listed["limited_steps"] > 0


# ------------------------------------------------------------ dry friction (--coulomb), armature and damping


def test_coulomb_ranges_scale_the_table_and_armature_and_damping_add() -> None:
    from pbsmc_apps.studies.campaign.joint_friction import arm_friction
    from pbsmc_robot.simulation.friction import joint_friction

    planar = load_arm("planar")
    table = arm_friction(planar)
    before = draw_samples(Uncertainty((0.0, 0.4), (0.5, 2.0)), 4, planar, seed=5)
    ranges = Uncertainty((0.0, 0.4), (0.5, 2.0), (0.5, 1.0), 0.2, (0.0, 0.15), (0.0, 1.5))
    drawn = draw_samples(ranges, 4, planar, seed=5, table=table)
    # the payload and damping-factor draws come first: adding the other ranges leaves them as they were
    assert [(s.payload, s.friction_scale) for s in drawn] == [(s.payload, s.friction_scale) for s in before]
    for sample in drawn:
        plant = sample.plant(planar)
        friction = joint_friction(plant)
        assert friction is not None
        assert np.all((friction.coulomb >= 0.5 * np.array(table.coulomb)) & (friction.coulomb <= table.coulomb))
        np.testing.assert_allclose(friction.static / friction.coulomb, np.array(table.static) / table.coulomb)
        # armature and damping are absolute, added to the URDF's (the table's armature is not used)
        np.testing.assert_allclose(plant.model.armature, sample.armature)
        assert all(0.0 <= x <= 0.15 for x in sample.armature) and all(0.0 <= x <= 1.5 for x in sample.damping)
        np.testing.assert_allclose(plant.damping, planar.damping * np.asarray(sample.friction_scale) + sample.damping)
        assert [round(f, 12) for f in sample.mass_factors(planar)[1:]] != [1.0]
        assert all(0.8 <= f <= 1.2 for f in sample.mass_factors(planar))
    # no range: no table, no dry friction, no armature, no links drawn
    assert all(s.table is None and s.links == () for s in before) and joint_friction(before[0].plant(planar)) is None
    assert not np.any(before[0].plant(planar).model.armature)
    assert set(before[0].as_dict()) == {"index", "seed", "payload", "friction_scale", "links", "armature", "damping"}
    with pytest.raises(ParameterError, match="friction table"):
        draw_samples(Uncertainty((0.0, 0.0), (1.0, 1.0), (0.5, 1.0)), 1, planar)
    with pytest.raises(ParameterError, match="coulomb scale"):
        Uncertainty((0.0, 0.0), (1.0, 1.0), (1.0, 0.5))
    with pytest.raises(ParameterError, match="link error"):
        Uncertainty((0.0, 0.0), link_error=0.95)


def test_cli_draws_dry_friction_armature_and_damping_and_records_them(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from pbsmc_apps.studies.campaign.joint_friction import arm_friction

    out = tmp_path / "tune"
    argv = ["tune", "--robot", "planar", "--coulomb", "0.5", "1", "--armature", "0", "0.1", "--damping", "0.2", "0.4",
            "--link-error", "0.2", "--samples", "2", "--validation-samples", "0",
            "--duration", "0.5", "--r", "1.3", "--k", "1", "--horizon-periods", "50", "--disturbance-gain", "0.01",
            "--bandwidth-scale", "1", "--gains", "diag:13.2245,5.31644", "--factor", "symmetric", "--workers", "1",
            "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    doc = json.loads((out / "tuning.json").read_text())
    planar = load_arm("planar")
    table = arm_friction(planar)
    record = doc["uncertainty"]
    assert record["coulomb_scale"] == [0.5, 1.0] and record["armature"] == [0.0, 0.1]
    assert record["damping"] == [0.2, 0.4] and record["link_error"] == 0.2
    assert record["joint_friction"] == json.loads(json.dumps(table.as_dict()))
    uncertainty = Uncertainty(tuple(record["payload"]), tuple(record["friction_scale"]), (0.5, 1.0), 0.2,
                              (0.0, 0.1), (0.2, 0.4))  # fmt: skip
    expected = [s.as_dict() for s in draw_samples(uncertainty, 2, planar, seed=0, table=table)]
    assert doc["samples"] == json.loads(json.dumps(expected))
    assert doc["validation"] is None and doc["runs"]["validation"] == 0
    for sample in doc["samples"]:
        fc = np.array(sample["coulomb"])
        assert np.all((fc >= 0.5 * np.array(table.coulomb)) & (fc <= np.array(table.coulomb)))
        assert all(0.0 <= a <= 0.1 for a in sample["armature"]) and all(0.2 <= d <= 0.4 for d in sample["damping"])
        assert len(sample["links"]) == 2 and all(len(p) == 10 for p in sample["links"])
    assert doc["report"]["sections"] == ["Outcome", "Validation", "Candidates", "Samples"]  # report.md's outline


@pytest.mark.parametrize(
    ("option", "values"),
    [("--coulomb", ("1", "0.5")), ("--coulomb", ("-0.5", "1")), ("--armature", ("0", "inf")),
     ("--armature", ("nan", "1")), ("--friction-scale", ("2", "1")), ("--damping", ("1", "-1"))],
)  # fmt: skip
def test_cli_refuses_bad_factor_ranges_before_anything_slow(
    tmp_path: Path, capsys: pytest.CaptureFixture, option: str, values: tuple[str, str], no_arm_loaded: None
) -> None:
    # no arm loaded (no_arm_loaded): no gain search, no run
    assert main(["tune", "--robot", "planar", option, *values, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{option} needs two finite values 0 <= LOW <= HIGH" in err
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ the state observer (--observer)


def test_cli_runs_every_candidate_through_the_observer_and_records_it(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """--observer eso is in every run's loop (other figures, another line); none is the default, byte for byte."""
    base = ["tune", "--robot", "planar", "--samples", "1", "--duration", "0.5", "--r", "1.3", "--k", "1",
            "--horizon-periods", "50", "--disturbance-gain", "0.01", "--bandwidth-scale", "1",
            "--gains", "diag:13.2245,5.31644", "--factor", "symmetric", "--workers", "1", "--no-progress"]  # fmt: skip
    docs = {}
    for name, extra in (("default", []), ("none", ["--observer", "none"]), ("eso", ["--observer", "eso"])):
        assert main([*base, *extra, "--out", str(tmp_path / name)]) == 0
        docs[name] = (tmp_path / name / "tuning.json").read_text()
    out = capsys.readouterr().out
    assert docs["none"] == docs["default"]
    plain, eso = json.loads(docs["default"]), json.loads(docs["eso"])
    assert (plain["settings"]["observer"], plain["settings"]["observer_bandwidth"]) == ("none", None)
    assert (eso["settings"]["observer"], eso["settings"]["observer_bandwidth"]) == ("eso", 150.0)
    [run_plain], [run_eso] = plain["results"], eso["results"]
    assert run_plain["status"] == run_eso["status"] == "ok"
    assert run_eso["rmse"] != run_plain["rmse"] and run_eso["peak_torque_rate"] != run_plain["peak_torque_rate"]
    assert eso["samples"] == plain["samples"]  # the same plant: the observer makes the difference
    command = eso["chosen"]["simulate_command"]
    assert command.endswith(" --observer eso") and "--observer" not in plain["chosen"]["simulate_command"]
    assert build_parser().parse_args(shlex.split(command)[1:]).observer == "eso"
    assert f"  {command}" in out.splitlines()
    assert "observer eso (w_o = 150 rad/s)" in (tmp_path / "eso" / "report.md").read_text()
    assert "observer" not in (tmp_path / "default" / "report.md").read_text()


def test_cli_refuses_a_bad_observer_before_anything_slow(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["tune", "--robot", "planar", "--observer", "luenberger", "--out", str(tmp_path / "out")])
    assert exit_info.value.code == 2
    assert "'luenberger'" in capsys.readouterr().err
    # eso's 150 rad/s at 200 Hz: w_o h = 0.75 > 0.5, refused with the largest bandwidth the rate allows
    argv = ["tune", "--robot", "planar", "--sensor", "ideal", "--control-rate", "200", "--observer", "eso"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "--observer eso at --control-rate 200" in err and "at most 100 rad/s" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ParameterError, match="unknown observer"):
        TuningSetup(load_arm("planar"), None, np.zeros(2), np.eye(2), "cholesky", 1.0, 1000.0, observer="x")
