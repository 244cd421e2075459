"""UR5: an end-effector circle in front of the arm, tracked by PBSMC, exact plant and model error.

The task (10 cm circle, 1 rad/s, started at rest) becomes a joint spline by closed-loop IK
on Pinocchio's frame Jacobians; the surface gains come from the feasibility checker's
search over the joints' box (sigma = K q~ + eta~, def:Lambda_tilde kept positive); the law is
Feedback_Org2Err + Feedback_v with gravity compensation and U = 2 ||sigma||_2^1.6
(norm-potential). The second run adds a 1 kg payload at the tool (20% of the UR5's rated
5 kg, unknown to the controller) and doubles the joint friction.

The law runs with the implicit (proximal) reaching step at the 1 kHz control period
(horizon h' = one period, disturbance gain alpha = 0.3, the library defaults; docs/math.md,
section "Sampled-time implementation: the implicit reaching step");
``--discretization explicit`` runs the paper's law sampled as printed, for comparison.

Run: python examples/ur5_tracking.py [duration_s] [--discretization {implicit,explicit}]
     [--horizon SECONDS] [--disturbance-gain ALPHA] [--search-budget SECONDS]
"""

from __future__ import annotations

import argparse

import numpy as np

import pbsmc_robot as pr
from pbsmc_robot.commands._law import add_law_arguments
from pbsmc_robot.studies.task_tracking import TaskTrackingReport, run_task_tracking

UR5_START = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
"""Elbow up, tool pointing forward: away from the UR5's singularities."""


def main(
    duration: float = 10.0,
    control_rate: float = 1000.0,
    search_budget: float | None = None,
    discretization: str = "implicit",
    horizon: float | None = None,
    disturbance_gain: float | None = None,
    gains: pr.GainSearchResult | None = None,
) -> TaskTrackingReport:
    """Gains (searched unless given), then the exact and the perturbed plant, implicit law unless told otherwise."""
    robot = pr.RobotModel.from_example_robot_data("ur5")
    report = run_task_tracking(
        robot, UR5_START, duration=duration, control_rate=control_rate, radius=0.1, omega=1.0,
        potential=pr.NormPotential(2.0, 1.6, 2.0), payload=1.0, friction_scale=2.0, search_budget=search_budget,
        discretization=discretization, horizon=horizon, disturbance_gain=disturbance_gain, gains=gains,
    )  # fmt: skip
    print(report.text())
    return report


def cli(argv: list[str] | None = None) -> TaskTrackingReport:
    """The command line (see the module docstring); ``argv`` default: ``sys.argv[1:]``."""
    parser = argparse.ArgumentParser(description="UR5 end-effector circle tracked by PBSMC")
    parser.add_argument("duration", nargs="?", type=float, default=10.0, help="simulated seconds (default 10)")
    add_law_arguments(parser)
    args = parser.parse_args(argv)
    return main(args.duration, search_budget=args.search_budget, discretization=args.discretization,
                horizon=args.horizon, disturbance_gain=args.disturbance_gain)  # fmt: skip


if __name__ == "__main__":
    cli()
