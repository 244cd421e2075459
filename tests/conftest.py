"""Shared fixtures: real arms (bundled URDF and example-robot-data), seeded RNG."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pbsmc_robot import RobotModel

REPO = Path(__file__).resolve().parent.parent
PLANAR_URDF = REPO / "urdf" / "planar_2dof.urdf"
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

ARMS = ("planar", "ur5", "panda", "kinova")


def section6_lambda(q2: float) -> np.ndarray:
    """Erratum 1 of docs/math.md: Lambda~ of Section 6 in closed form, K = [[2, 0], [2, 2]], Cholesky T."""
    c = math.cos(q2)
    s = math.sqrt(16.0 - 9.0 * c * c)
    off = -6.0 * math.sqrt(3.0) * c / s
    return np.array([[8.0 * math.sqrt(3.0) / s, off], [off, 4.0 * math.sqrt(3.0)]])


"""The four arms of the core tests: the paper's, a 6-DoF, a 7-DoF with locked fingers, and
an arm with continuous joints (nq != nv)."""

_CACHE: dict[str, RobotModel] = {}


def load_arm(name: str) -> RobotModel:
    """A fresh-per-session RobotModel by short name."""
    if name not in _CACHE:
        if name == "planar":
            _CACHE[name] = RobotModel.from_urdf(PLANAR_URDF)
        elif name == "panda":
            _CACHE[name] = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
        else:
            _CACHE[name] = RobotModel.from_example_robot_data(name)
    return _CACHE[name]


@pytest.fixture(params=ARMS)
def arm(request: pytest.FixtureRequest) -> RobotModel:
    return load_arm(request.param)


@pytest.fixture
def planar() -> RobotModel:
    return load_arm("planar")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)
