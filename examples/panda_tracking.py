"""Panda (fingers locked): an end-effector circle tracked by PBSMC within the torque-rate limit.

As examples/ur5_tracking.py, on the 7-DoF Panda from its ready pose, with
U = 2 ||sigma||_2^1.9 (norm-potential, r close to 2: a smooth input, because the Panda's
controller rejects torque rates above 1000 N m/s; the report prints the peak rate against
it). The model-error run adds a 0.6 kg payload (20% of the rated 3 kg) and doubles friction.

The law runs with the implicit (proximal) reaching step at the 1 kHz control period
(horizon h' = one period, disturbance gain alpha = 0.3, the library defaults; docs/math.md,
section "Sampled-time implementation: the implicit reaching step");
``--discretization explicit`` runs the paper's law sampled as printed, for comparison.

Run: python examples/panda_tracking.py [duration_s] [--discretization {implicit,explicit}]
     [--horizon SECONDS] [--disturbance-gain ALPHA] [--search-budget SECONDS]
"""

from __future__ import annotations

import argparse

import numpy as np

import pbsmc_robot as pr
from pbsmc_robot.commands._law import add_law_arguments
from pbsmc_robot.studies.run_report import PANDA_TORQUE_RATE_LIMIT
from pbsmc_robot.studies.task_tracking import TaskTrackingReport, run_task_tracking

PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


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
    robot = pr.RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    report = run_task_tracking(
        robot, PANDA_READY, duration=duration, control_rate=control_rate, radius=0.1, omega=1.0,
        potential=pr.NormPotential(2.0, 1.9, 2.0), payload=0.6, friction_scale=2.0,
        torque_rate_limit=PANDA_TORQUE_RATE_LIMIT, search_budget=search_budget,
        discretization=discretization, horizon=horizon, disturbance_gain=disturbance_gain, gains=gains,
    )  # fmt: skip
    print(report.text())
    return report


def cli(argv: list[str] | None = None) -> TaskTrackingReport:
    """The command line (see the module docstring); ``argv`` default: ``sys.argv[1:]``."""
    parser = argparse.ArgumentParser(description="Panda end-effector circle tracked by PBSMC")
    parser.add_argument("duration", nargs="?", type=float, default=10.0, help="simulated seconds (default 10)")
    add_law_arguments(parser)
    args = parser.parse_args(argv)
    return main(args.duration, search_budget=args.search_budget, discretization=args.discretization,
                horizon=args.horizon, disturbance_gain=args.disturbance_gain)  # fmt: skip


if __name__ == "__main__":
    cli()
