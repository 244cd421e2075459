r"""Passivity-based sliding mode controller (Theorems ``thm_stabilization``, ``thm_tracking``).

The torque is ``Feedback_Org2Err`` composed with ``Feedback_v`` (in the form of
DESIGN.md erratum 2) plus gravity compensation; see :mod:`pbsmc_robot.law`. Along
the plant the closed loop is ``SMC_Error_PH_sys`` with the Lyapunov function
:math:`\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)` and
:math:`\dot\sigma = -\tilde\Lambda\nabla_\sigma U(\sigma)` (``DotSigma``), so sigma
reaches zero in finite time when :math:`\tilde\Lambda \succ \varepsilon I`
(``asm_positive_Lambda_Tracking``) and U satisfies ``asm_U``.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot import law
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import Potential
from pbsmc_robot.surfaces import SlidingSurface
from pbsmc_robot.trajectories import ConstantTrajectory


class PBSMCController(TrackingController):
    """PBSMC tracking law for a fully-actuated arm.

    Args:
        robot: The arm (its model is the controller's model of the plant).
        trajectory: ``t -> (q_d (nq,), qd_d (nv,), qdd_d (nv,))``.
        surface: Sliding surface, e.g. ``LinearSurface(K)``.
        potential: U(sigma), e.g. ``NormPotential(k=2, r=1.3, s=2)``.
        factor: ``"cholesky"`` (the paper's lower-triangular T) or ``"symmetric"`` (M^-1/2).

    Example:
        >>> ctrl = PBSMCController(robot, traj, LinearSurface(K), NormPotential(2.0, 1.3, 2.0))
        >>> tau = ctrl.compute(q, p, t)
    """

    _law_code = law.PBSMC

    @classmethod
    def regulation(
        cls,
        robot: RobotModel,
        q_target: np.ndarray,
        surface: SlidingSurface,
        potential: Potential,
        factor: str = "cholesky",
    ) -> PBSMCController:
        """Regulation to a fixed configuration: ``feedback_genPBSMC`` (Theorem 1).

        With a constant target, eta_d = 0 and ``Feedback_Org2Err`` reduces to
        u = G^-1 v, so the tracking law is exactly ``feedback_genPBSMC`` in the
        coordinates (q~, eta).
        """
        return cls(robot, ConstantTrajectory(q_target, robot.nv), surface, potential, factor)

    def __repr__(self) -> str:
        return (
            f"PBSMCController(robot={self.robot.name!r}, surface={self.surface!r}, "
            f"potential={self.potential!r}, factor={self.factor!r}, trajectory={self.trajectory!r})"
        )
