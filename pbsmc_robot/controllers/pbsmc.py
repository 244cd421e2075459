r"""Passivity-based sliding mode controller (Theorems ``thm_stabilization``, ``thm_tracking``).

The torque is ``Feedback_Org2Err`` composed with ``Feedback_v`` (in the form of
erratum 2 of ``docs/math.md``) plus gravity compensation; see :mod:`pbsmc_robot.law`. Along
the plant the closed loop is ``SMC_Error_PH_sys`` with the Lyapunov function
:math:`\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)` and
:math:`\dot\sigma = -\tilde\Lambda\nabla_\sigma U(\sigma)` (``DotSigma``), so sigma
reaches zero in finite time when :math:`\tilde\Lambda \succ \varepsilon I`
(``asm_positive_Lambda_Tracking``) and U satisfies ``asm_U``.

Sampled with a zero-order hold, the law as printed chatters at the sampling rate; the
implicit discretization (:mod:`pbsmc_robot.implicit`) replaces :math:`\nabla U(\sigma_k)`
by the g of a proximal step and removes the chattering. A potential written in Python runs
with either: under the implicit law its :meth:`~pbsmc_robot.potentials.Potential.proximal`
solves the step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pbsmc_robot import law
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.discretization import DEFAULT_DISCRETIZATION, Discretization, ImplicitStep, as_discretization
from pbsmc_robot.limits.bundle import Limits
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import Potential
from pbsmc_robot.surfaces import SlidingSurface
from pbsmc_robot.trajectories import ConstantTrajectory, Trajectory


class PBSMCController(TrackingController):
    r"""PBSMC tracking law for a fully-actuated arm.

    Args:
        robot: The arm (its model is the controller's model of the plant).
        trajectory: ``t -> (q_d (nq,), qd_d (nv,), qdd_d (nv,))``.
        surface: Sliding surface, e.g. ``LinearSurface(K)``.
        potential: U(sigma), e.g. ``NormPotential(k=2, r=1.3, s=2)``.
        factor: ``"cholesky"`` (the paper's lower-triangular T) or ``"symmetric"`` (M^-1/2).
        discretization: How the law is sampled, a value that holds the control period h:
            :class:`~pbsmc_robot.discretization.ImplicitStep` (the proximal reaching step, chattering-free under
            a zero-order hold; the default, ``ImplicitStep(period=1e-3)``) or
            :class:`~pbsmc_robot.discretization.ExplicitStep` (grad U(sigma_k), the paper's law as printed).
            The implicit law advances its estimate over the interval the calls' own times give,
            when it lies within 0.5 h to 10 h (:data:`pbsmc_robot.controllers.clock.ADVANCE_BAND`);
            any other spacing restarts the estimate, counted in ``clock_restarts`` and warned once.
        limits: The torque limit (N m), the torque-rate limit (N m/s; the first command after a
            start or :meth:`reset` within ``rate * period`` of g(q)), the input guard (by default
            velocities beyond twice the URDF limits and q beyond the joint ranges by 0.1 rad raise)
            and stale holding (a sample that repeats the previous call's q and velocity bit for bit
            while moving is held, counted in ``stale_samples``, and the next fresh sample advances
            the estimate over the whole interval the held torque acted): a
            :class:`~pbsmc_robot.limits.bundle.Limits`, or None (no limit, the default guard, stale held).
        residual_gain: :math:`K_O` (1/s, scalar or ``(nv,)``) of a generalized-momentum residual
            (:class:`~pbsmc_robot.observers.momentum_residual.MomentumResidual`, De Luca and
            Mattone 2003) the controller advances every step with the measured state and the torque
            it commanded (after its limits); the law then runs with :math:`g(q) - \hat r` in place of
            :math:`g(q)`, so the command carries :math:`-\hat r` and the limits hold on the total
            torque. In sigma coordinates this removes :math:`\hat d = \Phi_\eta T^\top\hat r` of the
            disturbance :math:`d = \Phi_\eta T^\top\tau_{ext}`: with ``disturbance_gain=0`` it replaces
            the one-sample estimate, with alpha > 0 that estimate sees only what the observer leaves
            (docs/math.md, "The momentum observer as the estimate"). The residual is
            :attr:`residual` (the object: :attr:`momentum_residual`); on a fresh start (the first
            call, :meth:`reset`) it is zero, so the first command's rate-limit reference stays g(q).
            Default None: no residual.

    The limits act inside the control step; the implicit law's estimate is formed from the
    torque actually commanded, so it does not wind up on a limited torque (docs/deployment.md).

    Raises:
        ParameterError: A discretization that is not an ``ExplicitStep`` or ``ImplicitStep``.

    Example:
        >>> ctrl = PBSMCController(robot, traj, LinearSurface(K), NormPotential(2.0, 1.0, 2.0),
        ...                        discretization=ImplicitStep(period=1e-3, horizon=5e-3))
        >>> tau = ctrl.compute(q, p, t)
    """

    _law = law.PBSMC

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        surface: SlidingSurface,
        potential: Potential,
        factor: str = "cholesky",
        discretization: Discretization = DEFAULT_DISCRETIZATION,
        *,
        limits: Limits | None = None,
        residual_gain: ArrayLike | None = None,
    ) -> None:
        step = as_discretization(discretization)
        implicit_step = step if isinstance(step, ImplicitStep) else None
        self.discretization: Discretization = step
        """How the law is sampled (:class:`~.discretization.ImplicitStep` or :class:`~.discretization.ExplicitStep`)."""
        super().__init__(
            robot, trajectory, surface, potential, factor, implicit_step=implicit_step, period=step.period,
            limits=limits, residual_gain=residual_gain,
        )  # fmt: skip

    @classmethod
    def regulation(
        cls,
        robot: RobotModel,
        q_target: np.ndarray,
        surface: SlidingSurface,
        potential: Potential,
        factor: str = "cholesky",
        **discretization_options: Any,
    ) -> PBSMCController:
        """Regulation to a fixed configuration: ``feedback_genPBSMC`` (Theorem 1).

        With a constant target, eta_d = 0 and ``Feedback_Org2Err`` reduces to
        u = G^-1 v, so the tracking law is exactly ``feedback_genPBSMC`` in the
        coordinates (q~, eta). ``discretization_options`` (``discretization``, the limits and the
        guard) are those of the constructor.
        """
        return cls(robot, ConstantTrajectory(q_target, robot.nv), surface, potential, factor, **discretization_options)

    def __repr__(self) -> str:
        return (
            f"PBSMCController(robot={self.robot.name!r}, surface={self.surface!r}, "
            f"potential={self.potential!r}, factor={self.factor!r}, discretization={self.discretization!r}"
            f"{self._limits_repr()}{self._observer_repr()}, "
            f"trajectory={self.trajectory!r})"
        )
