"""Panda (fingers locked): an end-effector circle tracked by PBSMC within the torque-rate limit.

As examples/ur5_tracking.py, on the 7-DoF Panda from its ready pose, with
U = 2 ||sigma||_2 (norm-potential, r = 1: it rejects the payload, and the implicit step keeps
it smooth). The Panda's controller rejects torque rates above 1000 N m/s: the law holds its
torque within that from the first command, and the report prints the peak rate against it.
The model-error run adds a 0.6 kg payload (20% of the rated 3 kg) and doubles friction.

The law runs with the implicit (proximal) reaching step at the 1 kHz control period
(horizon h' = one period, disturbance gain alpha = 0.3, the library defaults; docs/math.md,
section "Sampled-time implementation: the implicit reaching step");
``--discretization explicit`` runs the paper's law sampled as printed, for comparison.

Run: python examples/panda_tracking.py [duration_s] [--discretization {implicit,explicit}]
     [--horizon SECONDS] [--disturbance-gain ALPHA] [--search-budget SECONDS]
"""

from __future__ import annotations

import numpy as np

import pbsmc_robot as pr
from pbsmc_apps.studies.run_report import PANDA_TORQUE_RATE_LIMIT
from pbsmc_apps.studies.task_tracking import TaskTrackingExample

PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

PANDA = TaskTrackingExample(
    "panda",
    PANDA_READY,
    pr.NormPotential(2.0, 1.0, 2.0),
    payload=0.6,
    description="Panda end-effector circle tracked by PBSMC",
    locked_joints=PANDA_FINGERS,
    torque_rate_limit=PANDA_TORQUE_RATE_LIMIT,
)
main = PANDA.main
"""``main(duration=10.0, search_budget=None, discretization=ImplicitStep(1e-3), gains=None)``: the report."""
cli = PANDA.cli
"""The command line (see the module docstring); ``cli(argv)``, default ``sys.argv[1:]``."""

if __name__ == "__main__":
    cli()
