r"""Generalized kinetic-potential energy shaping (Lemma ``lem_genKPES``).

``General_KPES_input`` applied to the error system ``Error_PH_Sys`` (G = I there):

.. math::
    v = -(D_d - D)\tilde\eta - (T^\top\Phi_q^\top + D_d\Phi_\eta^\top)\nabla_\sigma U ,

composed with ``Feedback_Org2Err`` and gravity compensation. The closed loop is
``General_KPES_sys`` in the error coordinates, with
:math:`H_d = \|\tilde\eta\|^2/2 + U(\phi(\tilde q, \tilde\eta))` and
:math:`\dot{\tilde\eta} = -T^\top\Phi_q^\top\nabla U - D_d(\tilde\eta + \Phi_\eta^\top\nabla U)`.
With a constant target it is exactly ``General_KPES_input``. It is the smooth,
purely passivity-based member of the family (no sliding mode).
"""

from __future__ import annotations

import warnings

import numpy as np

from pbsmc_robot import law
from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.discretization import DEFAULT_PERIOD
from pbsmc_robot.exceptions import ParameterError, PbsmcWarning
from pbsmc_robot.limits.bundle import Limits
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import Potential
from pbsmc_robot.surfaces import SlidingSurface
from pbsmc_robot.trajectories import Trajectory


class KPESController(TrackingController):
    r"""KPES tracking law with a user damping :math:`D_d` (Lemma 1).

    Args:
        robot, trajectory, surface, potential, factor: As :class:`PBSMCController`.
        damping: :math:`D_d`, scalar, ``(nv,)`` diagonal or ``(nv, nv)``; asymptotic
            stability needs :math:`D_d + D_d^\top \succ 0` (``condition_thm1_posDd``).
        period: Control period h, s (default 1e-3, 1 kHz): what the simulator and the rate limit read.
        limits: The limits, the guard and stale holding (:class:`~pbsmc_robot.limits.bundle.Limits`), as
            :class:`PBSMCController`.

    Raises:
        ParameterError: :math:`D_d + D_d^\top` not positive definite.

    Warns:
        PbsmcWarning: A potential that is not continuously differentiable (``is_smooth`` False).
    """

    _law = law.KPES

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        surface: SlidingSurface,
        potential: Potential,
        damping: np.ndarray | float = 1.0,
        factor: str = "cholesky",
        *,
        period: float = DEFAULT_PERIOD,
        limits: Limits | None = None,
    ) -> None:
        super().__init__(robot, trajectory, surface, potential, factor, period=period, limits=limits)
        if not potential.is_smooth:
            warnings.warn(
                f"KPES (Lemma 1, lem_genKPES) needs a continuously differentiable U; {potential!r} is not, "
                "so the KPES input is discontinuous where grad U is (use QuadraticPotential, or PBSMC for "
                "sliding-mode potentials)",
                PbsmcWarning,
                stacklevel=2,
            )
        damping_d = as_square_matrix(damping, "damping", robot.nv)
        smallest = float(np.linalg.eigvalsh(damping_d + damping_d.T)[0])
        if not smallest > 0.0:
            raise ParameterError(
                f"KPES damping needs D_d + D_d^T > 0 (condition_thm1_posDd); smallest eigenvalue {smallest:.4g}"
            )
        self._set_damping_d(damping_d)
        self.damping = damping_d

    def __repr__(self) -> str:
        return (
            f"KPESController(robot={self.robot.name!r}, surface={self.surface!r}, "
            f"potential={self.potential!r}, factor={self.factor!r}{self._limits_repr()})"
        )
