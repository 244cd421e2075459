"""UR5: an end-effector circle in front of the arm, tracked by PBSMC, exact plant and model error.

The task (10 cm circle, 1 rad/s, started at rest) becomes a joint spline by closed-loop IK
on Pinocchio's frame Jacobians; the surface gains come from the feasibility checker's
search over the joints' box (sigma = K q~ + eta~, def:Lambda_tilde kept positive); the law is
Feedback_Org2Err + Feedback_v with gravity compensation and U = 2 ||sigma||_2^1.6
(norm-potential). The second run adds a 1 kg payload at the tool (20% of the UR5's rated
5 kg, unknown to the controller) and doubles the joint friction.

Run: python examples/ur5_tracking.py [duration_s]
"""

from __future__ import annotations

import sys

import numpy as np

import pbsmc_robot as pr
from pbsmc_robot.task_tracking import TaskTrackingReport, run_task_tracking

UR5_START = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
"""Elbow up, tool pointing forward: away from the UR5's singularities."""


def main(duration: float = 10.0, control_rate: float = 1000.0, search_budget: float = 20.0) -> TaskTrackingReport:
    robot = pr.RobotModel.from_example_robot_data("ur5")
    report = run_task_tracking(
        robot, UR5_START, duration=duration, control_rate=control_rate, radius=0.1, omega=1.0,
        potential=pr.NormPotential(2.0, 1.6, 2.0), payload=1.0, friction_scale=2.0, search_budget=search_budget,
    )  # fmt: skip
    print(report.text())
    return report


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
