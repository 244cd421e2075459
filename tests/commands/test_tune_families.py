"""``pbsmc tune --family``: every family over its own grid, each family's choice, the winner and its margin."""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_apps.cli import main
from pbsmc_apps.studies.defaults import default_gains, default_joint_trajectory
from pbsmc_apps.studies.law_tuning import (
    Candidate,
    CandidateGrid,
    Limits,
    SampleResult,
    TuningResult,
    TuningSetup,
    Uncertainty,
    select,
    summarize_all,
    tune,
)
from pbsmc_apps.studies.law_tuning.families import (
    BANDWIDTHS,
    FAMILY_NAMES,
    BaselineCandidate,
    baseline_grid,
    parse_families,
)
from pbsmc_apps.studies.law_tuning.family_report import families_document, family_lines, margin, ranking
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController, ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.simulator import simulate

# ------------------------------------------------------------------------- names and grids


def test_family_names_parse_in_one_order_and_bad_lists_are_refused() -> None:
    assert parse_families("all") == FAMILY_NAMES
    assert parse_families("smc, pbsmc") == ("pbsmc", "smc")  # the tuning's order, whatever the order given
    assert parse_families("ct-gmo") == ("ct-gmo",)
    with pytest.raises(ParameterError, match="did you mean ct-gmo"):
        parse_families("ct_gmo")
    with pytest.raises(ParameterError, match="twice"):
        parse_families("smc,smc")
    with pytest.raises(ParameterError, match="at least one"):
        parse_families(" , ")


def test_each_baseline_candidate_builds_its_campaign_controller_with_the_stated_gains() -> None:
    """The gains the module docstring states, read back off the controllers the candidates build."""
    robot = load_arm("planar")
    trajectory, _ = default_joint_trajectory(robot)
    q0 = trajectory(0.0)[0]
    setup = TuningSetup(robot, trajectory, q0, np.eye(2), "cholesky", 1.0, 1000.0)
    w = 20.0
    m0 = np.diag(robot.inertia(q0))
    expected: dict[str, tuple[Any, dict[str, Any]]] = {
        "computed-torque": (ComputedTorqueController, {"kp": w**2, "kd": 2 * w}),
        "ct-integral": (ComputedTorqueIntegral, {"kp": 3 * w**2, "kd": 3 * w, "ki": w**3}),
        "slotine-li": (SlotineLiController, {}),
    }
    for family, (cls, gains) in expected.items():
        controller = BaselineCandidate(family, w).controller(setup, robot)
        assert type(controller) is cls and controller.period == 1e-3
        for name, value in gains.items():
            assert np.allclose(getattr(controller, name), value * np.eye(2)), (family, name)
        assert controller.torque_rate_limit is None  # the setup has no law limit
    gmo = BaselineCandidate("ct-gmo", w, 3.0).controller(setup, robot)
    assert isinstance(gmo, ComputedTorqueGMO) and np.allclose(gmo.momentum_residual.gain, 3.0 * w)
    assert BaselineCandidate("ct-gmo", w, 3.0).params(1e-3) == {"bandwidth": w, "observer_ratio": 3.0, "kp": w**2,
                                                                "kd": 2 * w, "observer_gain": 3.0 * w}  # fmt: skip
    smc = BaselineCandidate("smc", w, 0.3).controller(setup, robot)
    assert isinstance(smc, BoundaryLayerSMC)
    assert BaselineCandidate("smc", w, 0.3).params(1e-3)["boundary_layer"] == pytest.approx(0.3 * w)
    assert isinstance(BaselineCandidate("pd-gravity", 5.0).controller(setup, robot), PDGravityController)
    assert BaselineCandidate("slotine-li", w).params(1e-3) == {"bandwidth": w, "slope": w, "kd_over_inertia": w}
    slotine = BaselineCandidate("slotine-li", w).controller(setup, robot)
    assert np.allclose(slotine.slope, w * np.eye(2)) and np.allclose(slotine.kd, np.diag(w * m0))
    # every family's grid, with its second number where it has one
    assert [c.bandwidth for c in baseline_grid("computed-torque")] == list(BANDWIDTHS)
    assert {c.option for c in baseline_grid("ct-gmo")} == {3.0, 10.0}
    assert all(c.option is None for c in baseline_grid("pd-gravity"))
    for bad in (("pbsmc", 1.0, None), ("computed-torque", 0.0, None), ("smc", 5.0, None), ("ct-integral", 5.0, 2.0)):
        with pytest.raises(ParameterError):
            BaselineCandidate(*bad)


def test_a_baseline_runs_under_the_law_rate_limit_it_is_given() -> None:
    """The same own torque-rate limit as the PBSMC law: the baseline clips to it from the first command."""
    robot = load_arm("planar")
    trajectory, _ = default_joint_trajectory(robot)
    q0, v0 = trajectory(0.0)[0], trajectory(0.0)[1]
    peaks = {}
    for limit in (None, 50.0):
        setup = TuningSetup(robot, trajectory, q0, np.eye(2), "cholesky", 0.5, 1000.0, "franka-like",
                            law_torque_rate_limit=limit)  # fmt: skip
        controller = setup.controller(BaselineCandidate("computed-torque", 80.0), robot)
        result = simulate(
            controller, 0.5, q0=q0, v0=v0, measurement=Measurement(sensor="franka-like", feedback="velocity")
        )
        peaks[limit] = float(np.max(result.metrics.peak_torque_rate))
    assert peaks[None] > 200.0  # the unlimited controller passes the encoder steps, far above 50
    assert peaks[50.0] <= 50.0 * (1 + 1e-9)


# ------------------------------------------------------------------ hand-built families

LIMITS = Limits((10.0, 10.0), 100.0)


def _ok(c: int, s: int, rmse: float, rate: float = 50.0) -> SampleResult:
    return SampleResult(c, s, "ok", "completed", rmse, 2 * rmse, (5.0, 5.0), (rate, rate))


def _hand_built() -> TuningResult:
    """Three families, two samples each; every answer known by construction.

    pbsmc 0: 2e-3 (feasible); pbsmc 1: 1e-3 but over the rate: rejected. pbsmc's choice: 0.
    computed-torque 2 (w = 5): 4e-3; 3 (w = 10): 5e-4: computed torque's choice and the winner.
    smc 4, 5: over the rate in both samples: no choice, not ranked.
    """
    candidates: list[Candidate | BaselineCandidate] = [
        Candidate(1.0, 1.0, 1.0, 0.3, 1.0),
        Candidate(1.0, 1.0, 1.0, 0.3, 2.0),
        BaselineCandidate("computed-torque", 5.0),
        BaselineCandidate("computed-torque", 10.0),
        BaselineCandidate("smc", 5.0, 0.05),
        BaselineCandidate("smc", 10.0, 0.05),
    ]
    results = [
        _ok(0, 0, 1e-3), _ok(0, 1, 2e-3),
        _ok(1, 0, 1e-3), _ok(1, 1, 1e-3, rate=150.0),
        _ok(2, 0, 4e-3), _ok(2, 1, 3e-3),
        _ok(3, 0, 5e-4), _ok(3, 1, 4e-4),
        _ok(4, 0, 1e-4, rate=200.0), _ok(4, 1, 1e-4, rate=200.0),
        _ok(5, 0, 1e-4, rate=300.0), _ok(5, 1, 1e-4, rate=300.0),
    ]  # fmt: skip
    summaries = tuple(summarize_all(candidates, results, LIMITS, ("a", "b")))
    return TuningResult(cast(Any, None), CandidateGrid(), tuple(candidates), Uncertainty((0.0, 0.0), (1.0, 1.0)),
                        0, (), LIMITS, tuple(results), summaries, select(summaries),
                        ("pbsmc", "computed-torque", "smc"))  # fmt: skip


def test_each_family_is_chosen_by_the_same_rule_and_the_winner_is_the_overall_choice() -> None:
    result = _hand_built()
    assert result.family_selection("pbsmc").chosen == 0
    assert result.family_selection("computed-torque").chosen == 3
    assert result.family_selection("smc").chosen is None and result.family_selection("smc").closest == 4
    assert result.selection.chosen == 3 and result.winner == "computed-torque"
    assert [family for family, _ in ranking(result)] == ["computed-torque", "pbsmc"]
    runner_up, ratio = cast(tuple[str, float], margin(result))
    assert runner_up == "pbsmc" and ratio == pytest.approx(2e-3 / 5e-4)
    lines = family_lines(result)
    assert lines[-1] == "winner: computed-torque, 4x lower worst-case RMSE than the runner-up, pbsmc"
    assert any(line.strip().startswith("smc") and "none within the limits" in line for line in lines)


def test_tuning_json_families_have_the_chosen_shape_and_name_the_winner() -> None:
    result = _hand_built()

    def entry(index: int | None) -> Any:
        return None if index is None else result.summaries[index].as_dict(1e-3)

    doc = families_document(result, entry)
    assert list(doc["families"]) == ["pbsmc", "computed-torque", "smc"]
    cts = doc["families"]["computed-torque"]
    assert cts["candidates"] == 2 and cts["feasible"] == 2 and cts["grid"] == {"bandwidth": list(BANDWIDTHS)}
    assert cts["chosen"]["worst"]["rmse"] == 5e-4 and cts["chosen"]["worst"]["peak_torque_rate"] == 50.0
    assert cts["chosen"]["family"] == "computed-torque" and cts["chosen"]["params"]["kp"] == 100.0
    assert doc["families"]["pbsmc"]["chosen"]["index"] == 0
    assert doc["families"]["smc"]["chosen"] is None and doc["families"]["smc"]["closest"]["index"] == 4
    assert doc["winner"] == "computed-torque"
    assert doc["winner_margin"] == {"runner_up": "pbsmc", "ratio": pytest.approx(4.0)}
    json.dumps(doc, allow_nan=False)


# ------------------------------------------------------------------------------ real runs


def test_tune_of_two_families_on_the_planar_arm(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """The command end to end: both families' runs, their choices, the winner, fronts.png, the printout."""
    out = tmp_path / "tune"
    argv = ["tune", "--robot", "planar", "--family", "computed-torque,pbsmc", "--samples", "2", "--duration", "1",
            "--r", "1", "--k", "1", "--horizon-periods", "1", "--disturbance-gain", "0.3", "--bandwidth-scale", "1",
            "--workers", "2", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    doc = json.loads((out / "tuning.json").read_text())
    assert list(doc["families"]) == ["pbsmc", "computed-torque"]
    n_ct = len(BANDWIDTHS)
    assert doc["families"]["pbsmc"]["candidates"] == 1 and doc["families"]["computed-torque"]["candidates"] == n_ct
    # the screen (on by default) rejects some candidates before their runs: each other candidate runs every plant
    screened = [c["index"] for c in doc["candidates"] if c["screened"] is not None]
    assert doc["runs"]["screened_candidates"] == len(screened) < 1 + n_ct
    assert len(doc["results"]) == 2 * (1 + n_ct - len(screened))
    assert not {r["candidate"] for r in doc["results"]} & set(screened)
    families = [c["family"] for c in doc["candidates"]]
    assert families == ["pbsmc"] + ["computed-torque"] * n_ct
    # the winner is the family of the overall choice, and its chosen entry is the overall one
    winner = doc["winner"]
    assert winner in ("pbsmc", "computed-torque") and doc["chosen"]["family"] == winner
    assert doc["families"][winner]["chosen"] == doc["chosen"]
    # each family's chosen is the lowest worst-case RMSE among its feasible candidates (to 3 digits)
    for name, record in doc["families"].items():
        feasible = [c for c in doc["candidates"] if c["family"] == name and c["feasible"]]
        if feasible:
            best = min(float(f"{c['worst']['rmse']:.3g}") for c in feasible)
            assert float(f"{record['chosen']['worst']['rmse']:.3g}") == best
    # every run held the law's rate limit: the baselines clip to it as the PBSMC law does
    assert all(max(r["peak_torque_rate"]) <= 1000.0 for r in doc["results"] if r["status"] == "ok")
    assert printed and len(doc["samples"]) == 2 and doc["winner"] in doc["families"]  # 2 plants, one winner
    assert (out / "fronts.png").stat().st_size > 0
    assert doc["report"]["sections"][:3] == ["Outcome", "Validation", "Families"]  # report.md's outline
    assert doc["report"]["figures"] == ["pareto.png", "fronts.png"]


def test_tune_without_family_keeps_one_family_and_no_fronts(tmp_path: Path) -> None:
    robot = load_arm("planar")
    trajectory, box = default_joint_trajectory(robot)
    search = default_gains(robot, box)
    setup = TuningSetup(robot, trajectory, trajectory(0.0)[0], search.K, search.factor, 0.5, 1000.0)
    grid = CandidateGrid((1.0,), (1.0,), (1.0,), (0.3,), (1.0,))
    with ThreadPoolExecutor(2) as pool:
        result = tune(setup, grid, Uncertainty((0.0, 0.0), (1.0, 1.0)), 1, Limits((100.0, 100.0), 1e4), pool,
                      progress=False)  # fmt: skip
    assert result.families == ("pbsmc",) and len(result.candidates) == 1 and result.winner == "pbsmc"
    assert math.isfinite(result.summaries[0].worst_rmse)


def test_a_bad_family_exits_2_before_the_arm_loads(
    tmp_path: Path, capsys: pytest.CaptureFixture, no_arm_loaded
) -> None:
    assert main(["tune", "--robot", "planar", "--family", "pbsmc,slotine", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown family 'slotine'; did you mean slotine-li?" in err  # no arm loaded (no_arm_loaded): no search
    assert not (tmp_path / "o").exists()


def test_the_pbsmc_grid_compares_the_one_sample_estimate_with_the_momentum_observer() -> None:
    """K_O as an axis of the pbsmc grid: the observer's candidate runs the observer, and under a payload it
    tracks better than the law with neither estimate (alpha = 0); its printed line carries the observer."""
    import shlex

    from pbsmc_apps.cli import build_parser
    from pbsmc_apps.studies.law_tuning.report import simulate_command

    robot = load_arm("planar")
    trajectory, box = default_joint_trajectory(robot)
    search = default_gains(robot, box)
    setup = TuningSetup(robot, trajectory, trajectory(0.0)[0], search.K, search.factor, 1.0, 1000.0)
    grid = CandidateGrid((1.0,), (1.0,), (1.0,), (0.0,), (1.0,), momentum_observers=(None, 50.0))
    assert len(grid) == 2 and [c.momentum_observer for c in grid.candidates()] == [None, 50.0]
    assert grid.as_dict()["momentum_observer"] == [None, 50.0] and "momentum_observer" not in CandidateGrid().as_dict()
    plain, observed = grid.candidates()
    assert setup.controller(plain).momentum_residual is None
    assert np.allclose(setup.controller(observed).momentum_residual.gain, 50.0)
    assert observed.label.endswith(" K_O=50") and observed.params(1e-3)["momentum_observer"] == 50.0
    assert "momentum_observer" not in plain.params(1e-3)
    with ThreadPoolExecutor(2) as pool:
        result = tune(setup, grid, Uncertainty((2.0, 2.0), (1.0, 1.0)), 1, Limits((100.0, 100.0), 1e6), pool,
                      progress=False)  # fmt: skip
    without, with_observer = (s.worst_rmse for s in result.summaries)
    assert with_observer < 0.5 * without, (without, with_observer)
    args = build_parser().parse_args(shlex.split(simulate_command(result, 1, "--robot planar", 0.3))[1:])
    assert args.momentum_observer == 50.0 and args.disturbance_gain == 0.0
    with pytest.raises(ParameterError, match="K_O"):
        CandidateGrid(momentum_observers=(-1.0,))
    with pytest.raises(ParameterError, match="K_O"):
        CandidateGrid(momentum_observers=(None, None))
