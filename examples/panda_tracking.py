"""Panda (fingers locked): an end-effector circle tracked by PBSMC within the torque-rate limit.

As examples/ur5_tracking.py, on the 7-DoF Panda from its ready pose, with
U = 2 ||sigma||_2^1.9 (norm-potential, r close to 2: a smooth input, because the Panda's
controller rejects torque rates above 1000 N m/s; the report prints the peak rate against
it). The model-error run adds a 0.6 kg payload (20% of the rated 3 kg) and doubles friction.

Run: python examples/panda_tracking.py [duration_s]
"""

from __future__ import annotations

import sys

import numpy as np

import pbsmc_robot as pr
from pbsmc_robot.run_report import PANDA_TORQUE_RATE_LIMIT
from pbsmc_robot.task_tracking import TaskTrackingReport, run_task_tracking

PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def main(duration: float = 10.0, control_rate: float = 1000.0, search_budget: float = 20.0) -> TaskTrackingReport:
    robot = pr.RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    report = run_task_tracking(
        robot, PANDA_READY, duration=duration, control_rate=control_rate, radius=0.1, omega=1.0,
        potential=pr.NormPotential(2.0, 1.9, 2.0), payload=0.6, friction_scale=2.0,
        torque_rate_limit=PANDA_TORQUE_RATE_LIMIT, search_budget=search_budget,
    )  # fmt: skip
    print(report.text())
    return report


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
