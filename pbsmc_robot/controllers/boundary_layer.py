r"""Classical first-order sliding mode control with a boundary layer (Slotine 1984).

With :math:`e = q \ominus q^d`, :math:`\dot e = v - \dot q^d`, :math:`s = \dot e + \Lambda e`:
:math:`\tau = M(\ddot q^d - \Lambda\dot e) + C v + g + D_0 v - K\,\mathrm{sat}(s/\phi)`, the
equivalent control being the computed-torque expression
(:func:`~pbsmc_robot.controllers.computed_torque.computed_torque`) at :math:`a = \ddot q^d - \Lambda\dot e`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pbsmc_robot.controllers.computed_torque import computed_torque
from pbsmc_robot.controllers.numpy_law import NumpyLaw, TrackingErrors, gain_matrix
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import Trajectory


class BoundaryLayerSMC(NumpyLaw):
    r"""Classical first-order sliding mode control with a boundary layer.

    :math:`s = \dot e + \Lambda e`; equivalent control plus switching term
    :math:`-K\,\mathrm{sat}(s/\phi)` (:math:`\mathrm{sat}` clips each component to
    [-1, 1]); inside the layer :math:`|s_i| < \phi` it is a high-gain linear law.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period`` (s) and ``limits`` (:class:`~pbsmc_robot.limits.bundle.Limits`) of
            :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`.
        slope: :math:`\Lambda` (1/s) of the sliding surface.
        gain: Switching gain K (N m), scalar or ``(nv,)``.
        boundary_layer: :math:`\phi > 0` (rad/s); smaller is closer to pure SMC.
    """

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        slope: np.ndarray | float,
        gain: np.ndarray | float,
        boundary_layer: float,
        **options: Any,
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.slope = gain_matrix(slope, robot.nv, "slope")
        gain_arr = np.broadcast_to(np.asarray(gain, dtype=float), (robot.nv,)).copy()
        if not np.all(gain_arr > 0) or not np.all(np.isfinite(gain_arr)):
            raise ParameterError(f"BoundaryLayerSMC gain must be positive and finite, got {gain_arr}")
        if not (math.isfinite(boundary_layer) and boundary_layer > 0):
            raise ParameterError(f"BoundaryLayerSMC boundary_layer must be > 0, got {boundary_layer}")
        self.gain = gain_arr
        self.boundary_layer = float(boundary_layer)

    def sliding_variable(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        r""":math:`s = \dot e + \Lambda e`, ``(nv,)`` (rad/s)."""
        e, de, _, _ = self._tracking_errors(q, v, t)
        return de + self.slope @ e

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        e, de, _, qdd_d = errors
        s = de + self.slope @ e
        equivalent = computed_torque(*self._dynamics(q, v), self.robot.damping, v, qdd_d - self.slope @ de)
        return equivalent - self.gain * np.clip(s / self.boundary_layer, -1.0, 1.0)

    def __repr__(self) -> str:
        return f"BoundaryLayerSMC(robot={self.robot.name!r}, boundary_layer={self.boundary_layer}{self._limits_repr()})"
