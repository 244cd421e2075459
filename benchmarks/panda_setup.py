"""The Panda controllers the benchmarks time: one arm, trajectory, surface and potential, on any tree.

The benchmark scripts run on this tree and on trees before it (to compare), so the guard is
switched off through whichever argument the tree's controllers take (``limits=Limits(guard=...)``
or the earlier ``input_guard=``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def panda_parts() -> tuple[Any, Any, Any, Any, dict[str, Any]]:
    """``(robot, trajectory, surface, potential, guard_off)``: the Panda with its fingers locked and the parts.

    ``guard_off``: the keywords that turn the input guard off on this tree's controllers.
    """
    sys.path[:0] = [str(REPO / "tests")]
    from conftest import load_arm  # tests/conftest.py

    import pbsmc_robot as pr

    robot = load_arm("panda")
    n = robot.nv
    traj = pr.SinusoidTrajectory(robot.neutral(), 0.3 * np.ones(n), np.linspace(0.7, 1.3, n), 0.2, robot=robot)
    surface = pr.LinearSurface(np.diag(np.linspace(2.0, 4.0, n)))
    potential = pr.NormPotential(2.0, 1.3, 2.0)
    guard_off = {"limits": pr.Limits(guard="off")} if hasattr(pr, "Limits") else {"input_guard": "off"}
    return robot, traj, surface, potential, guard_off
