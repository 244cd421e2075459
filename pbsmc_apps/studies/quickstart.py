"""The quickstart: the paper's 2-DoF arm, its controller, torques and diagnostics."""

from __future__ import annotations

import numpy as np

from pbsmc_robot.bundled import PAPER_GAINS, planar_arm
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.discretization import ExplicitStep
from pbsmc_robot.potentials import NormPotential
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.trajectories import PlanarCircleTrajectory


def run_quickstart() -> str:
    """Build the Section 6 controller and report torques and diagnostics at a few states."""
    robot = planar_arm()
    controller = PBSMCController(
        robot,
        trajectory=PlanarCircleTrajectory(),
        surface=LinearSurface(PAPER_GAINS),
        potential=NormPotential(k=2.0, r=1.3, s=2.0),
        discretization=ExplicitStep(),  # the paper's law as printed, at states far apart in time
    )
    lines = [repr(robot), repr(controller), ""]
    states = [(np.zeros(2), np.zeros(2), 0.0), (np.array([-0.7, 1.4]), np.array([0.1, -0.2]), 0.5)]
    for q, p, t in states:
        tau = controller.compute(q, p, t)
        diag = controller.diagnostics(q, p, t)
        lines += [
            f"t = {t:.2f} s  q = {np.round(q, 4).tolist()} rad  p = {np.round(p, 4).tolist()} N m s",
            f"  tau        = {np.round(tau, 4).tolist()} N m",
            f"  sigma      = {np.round(diag.sigma, 4).tolist()}",
            f"  H_smc      = {diag.hamiltonian:.4f}",
            f"  lambda_min = {diag.lambda_min:.4f}  (Lambda~ = K T + T^T K^T, def:Lambda_tilde)",
        ]
    return "\n".join(lines)
