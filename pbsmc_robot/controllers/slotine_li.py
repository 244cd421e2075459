r"""The passivity-based tracking law of Slotine and Li (1987, "On the adaptive control of robot manipulators").

With :math:`e = q \ominus q^d`, :math:`\dot e = v - \dot q^d`: :math:`\dot q_r = \dot q^d - \Lambda e`,
:math:`s = \dot e + \Lambda e`, :math:`\tau = M\ddot q_r + C(q, v)\dot q_r + g + D_0\dot q_r - K_d s`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbsmc_robot.controllers.numpy_law import NumpyLaw, TrackingErrors, gain_matrix
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import Trajectory


class SlotineLiController(NumpyLaw):
    r"""Slotine-Li passivity-based tracking: storage :math:`s^\top M s / 2` decreases by :math:`s^\top K_d s`.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period`` (s) and ``limits`` (:class:`~pbsmc_robot.limits.bundle.Limits`) of
            :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`.
        slope: :math:`\Lambda` (1/s) of the reference :math:`\dot q_r = \dot q^d - \Lambda e`.
        kd: :math:`K_d` (N m s/rad) on :math:`s = \dot e + \Lambda e`.
    """

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        slope: np.ndarray | float,
        kd: np.ndarray | float,
        **options: Any,
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.slope = gain_matrix(slope, robot.nv, "slope")
        self.kd = gain_matrix(kd, robot.nv, "kd")

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        e, de, qd_d, qdd_d = errors
        mass, coriolis, gravity = self._dynamics(q, v)
        qd_r = qd_d - self.slope @ e
        qdd_r = qdd_d - self.slope @ de
        s = de + self.slope @ e
        return mass @ qdd_r + coriolis @ qd_r + gravity + self.robot.damping * qd_r - self.kd @ s

    def __repr__(self) -> str:
        return f"SlotineLiController(robot={self.robot.name!r}{self._limits_repr()})"
