"""KPES (Lemma 1) needs a continuously differentiable potential: the controller says so otherwise."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot.exceptions import PbsmcWarning


def test_kpes_warns_on_a_potential_that_is_not_smooth() -> None:
    robot = load_arm("planar")
    traj = pr.ConstantTrajectory(np.zeros(2))
    with pytest.warns(PbsmcWarning, match="continuously differentiable"):
        pr.KPESController(robot, traj, pr.LinearSurface(np.eye(2)), pr.NormPotential(1.0, 1.0, 2.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pr.KPESController(robot, traj, pr.LinearSurface(np.eye(2)), pr.QuadraticPotential(1.0))
