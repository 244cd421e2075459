"""Section 5 in simulation: the state enters B_1 and stays; with matched disturbances only and
asm_nonzero_delU, sigma reaches zero (a band shrinking with the control period) and q~ converges."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies.robustness import check_bounds_along
from pbsmc_robot.bundled import PAPER_GAINS
from pbsmc_robot.discretization import ExplicitStep
from pbsmc_robot.simulation.disturbances import Disturbances, SineDisturbance
from pbsmc_robot.simulation.simulator import simulate


def paper_controller(potential: pr.Potential, period: float = 1e-3) -> pr.PBSMCController:
    return pr.PBSMCController(
        load_arm("planar"),
        pr.PlanarCircleTrajectory(),
        pr.LinearSurface(PAPER_GAINS),
        potential,
        discretization=ExplicitStep(period),
    )


D_M = SineDisturbance(np.array([0.8, -0.5]), 0.7)
D_UM = SineDisturbance(np.array([0.02, 0.03]), 0.5)


def disturbed_run(potential: pr.Potential, rate: float = 1000.0):
    ctrl = paper_controller(potential, 1.0 / rate)
    q_d0, qd_d0, _ = ctrl.trajectory(0.0)
    result = simulate(ctrl, 8.0, q0=q_d0 + 0.3, v0=qd_d0, disturbances=Disturbances(matched=D_M, unmatched=D_UM))  # fmt: skip
    assert result.status == "ok"
    return result, check_bounds_along(result, ctrl, matched=D_M, unmatched=D_UM)


@pytest.mark.parametrize("potential", [pr.L1L2Potential(0.5, 2.0), pr.NormPotential(2.0, 1.3, 2.0)], ids=repr)
def test_state_enters_B1_and_stays_with_matched_and_unmatched_disturbances(potential: pr.Potential) -> None:
    _, check = disturbed_run(potential)
    assert check.entry_time < 1.0
    assert check.fraction_in_b1_after_entry == 1.0, check.worst_b1_after_entry


def test_pure_sliding_mode_lives_in_B2_not_B1() -> None:
    """r = 1: the sampled gradient k sgn(sigma) never shrinks, so B_1 (a ball on grad U) is never
    entered in discrete time although H_smc is bounded; the state is in B_2 once sigma slides.
    Reported in docs/robustness.md."""
    result, check = disturbed_run(pr.NormPotential(2.0, 1.0, 1.0))
    assert check.entry_time == float("inf")
    tail = check.t >= 4.0
    assert np.all(check.b2_residual[tail] <= 0.0)
    assert result.metrics.reached


def test_matched_only_sigma_reaches_zero_and_state_converges() -> None:
    """asm_nonzero_delU holds along the run; sigma slides in a band that shrinks with the period."""
    d_m = SineDisturbance(np.array([0.5, -0.4]), 0.7)
    bands, errors = [], []
    for rate in (1000.0, 10000.0):
        ctrl = paper_controller(pr.NormPotential(6.0, 1.0, 1.0), 1.0 / rate)
        result = simulate(ctrl, 6.0, disturbances=Disturbances(matched=d_m))
        check = check_bounds_along(result, ctrl, matched=d_m)
        reaching = result.t <= result.metrics.reaching_time_max
        assert np.all(check.delU_margin[reaching] > 0.0)  # the assumption holds while reaching
        assert result.metrics.reached and result.metrics.reaching_time_max < 1.0
        tail = result.t >= 4.0
        bands.append(np.abs(result.sigma[tail]).max())
        errors.append(np.abs(result.tracking_error[tail]).max())
    assert bands[0] < 0.1 and errors[0] < 0.01
    assert 5.0 < bands[0] / bands[1] < 20.0  # the band scales with the control period
    assert 3.0 < errors[0] / errors[1]
