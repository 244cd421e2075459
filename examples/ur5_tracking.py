"""UR5: an end-effector circle in front of the arm, tracked by PBSMC, exact plant and model error.

The task (10 cm circle, 1 rad/s, started at rest) becomes a joint spline by closed-loop IK
on Pinocchio's frame Jacobians; the surface gains come from the feasibility checker's
search over the joints' box (sigma = K q~ + eta~, def:Lambda_tilde kept positive); the law is
Feedback_Org2Err + Feedback_v with gravity compensation and U = 2 ||sigma||_2 (norm-potential,
r = 1: the sliding mode, which rejects the payload below; r > 1 leaves a payload error, 1.0 mm
at r = 1.6: docs/simulation.md, "The potential's default"). The second run adds a 1 kg payload
at the tool (20% of the UR5's rated 5 kg, unknown to the controller) and doubles the joint
friction. The law holds its torque rate within 1000 N m/s from the first command (the
torque-rate limit every arm is checked against by default, docs/simulation.md).

The law runs with the implicit (proximal) reaching step at the 1 kHz control period
(horizon h' = one period, disturbance gain alpha = 0.3, the library defaults; docs/math.md,
section "Sampled-time implementation: the implicit reaching step");
``--discretization explicit`` runs the paper's law sampled as printed, for comparison.

The pipeline is :func:`pbsmc_apps.studies.task_tracking.run_task_tracking`; this script
only names the arm and its settings.

Run: python examples/ur5_tracking.py [duration_s] [--discretization {implicit,explicit}]
     [--horizon SECONDS] [--disturbance-gain ALPHA] [--search-budget SECONDS]
"""

from __future__ import annotations

import numpy as np

import pbsmc_robot as pr
from pbsmc_apps.studies.defaults import DEFAULT_TORQUE_RATE_LIMIT
from pbsmc_apps.studies.task_tracking import TaskTrackingExample

UR5_START = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
"""Elbow up, tool pointing forward: away from the UR5's singularities."""

UR5 = TaskTrackingExample(
    "ur5",
    UR5_START,
    pr.NormPotential(2.0, 1.0, 2.0),
    payload=1.0,
    description="UR5 end-effector circle tracked by PBSMC",
    torque_rate_limit=DEFAULT_TORQUE_RATE_LIMIT,
)
main = UR5.main
"""``main(duration=10.0, search_budget=None, discretization=ImplicitStep(1e-3), gains=None)``: the report."""
cli = UR5.cli
"""The command line (see the module docstring); ``cli(argv)``, default ``sys.argv[1:]``."""

if __name__ == "__main__":
    cli()
