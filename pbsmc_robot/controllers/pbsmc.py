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
by the g of a proximal step and removes the chattering.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbsmc_robot import law
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.controllers.clock import positive_seconds
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.guards import InputGuard
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import PYTHON, Potential
from pbsmc_robot.surfaces import SlidingSurface
from pbsmc_robot.trajectories import ConstantTrajectory, Trajectory

DISCRETIZATIONS = ("explicit", "implicit")
"""``"explicit"``: the paper's law sampled as printed; ``"implicit"``: the proximal reaching step."""

DEFAULT_DISTURBANCE_GAIN = 0.3
"""Default alpha of the implicit law's one-sample disturbance estimate (docs/math.md: chosen by
measurement; 0.2 to 0.5 give the same tracking on the arms measured)."""


class PBSMCController(TrackingController):
    """PBSMC tracking law for a fully-actuated arm.

    Args:
        robot: The arm (its model is the controller's model of the plant).
        trajectory: ``t -> (q_d (nq,), qd_d (nv,), qdd_d (nv,))``.
        surface: Sliding surface, e.g. ``LinearSurface(K)``.
        potential: U(sigma), e.g. ``NormPotential(k=2, r=1.3, s=2)``.
        factor: ``"cholesky"`` (the paper's lower-triangular T) or ``"symmetric"`` (M^-1/2).
        discretization: ``"explicit"`` (grad U(sigma_k), the paper's law as printed) or
            ``"implicit"`` (the proximal reaching step of :mod:`pbsmc_robot.implicit`,
            chattering-free under a zero-order hold).
        period: Control period h, s; required for ``"implicit"`` and with
            ``torque_rate_limit``. The implicit law advances its estimate over the interval
            the calls' own times give, when it lies within 0.5 h to 10 h
            (:data:`pbsmc_robot.controllers.clock.ADVANCE_BAND`); any other spacing restarts the
            estimate, counted in ``clock_restarts`` and warned once.
        horizon: Prediction horizon h' of the implicit step, s (default ``period``); larger
            values pass less measurement noise into the torque and reject disturbances
            more slowly.
        disturbance_gain: alpha in [0, 1] of the one-sample disturbance estimate (0: off).
        torque_limit: Torque limit per joint (N m, or N for a prismatic joint; scalar or
            ``(nv,)``, inf: none) that the commanded torque never exceeds. Default None.
        torque_rate_limit: Torque-rate limit per joint (N m/s; scalar or ``(nv,)``): each
            command lies within ``torque_rate_limit * dt`` of the previous one (dt: the measured
            interval; the first command after a start or :meth:`reset` within
            ``torque_rate_limit * period`` of g(q)). Default None.
        input_guard: What an implausible measurement does (:class:`~pbsmc_robot.guards.InputGuard`,
            a policy name ``"raise"``, ``"warn"``, ``"off"``, or None for the default guard:
            velocities beyond twice the URDF limits and q beyond the joint ranges by 0.1 rad raise).
        hold_stale: A sample that repeats the previous call's q and velocity (or momentum) bit for
            bit, while moving (nonzero velocity), at a later time, is stale (a sensor dropout: a
            real encoder and velocity filter never repeat exactly while the arm moves). With
            ``hold_stale`` (default True) the controller then returns its last command unchanged,
            counts it in ``stale_samples``, and the next fresh sample advances the estimate over
            the whole interval the held torque acted. False: stale samples are computed as any other.

    The limits act inside the control step; the implicit law's estimate is formed from the
    torque actually commanded, so it does not wind up on a limited torque (docs/deployment.md).

    Raises:
        ParameterError: An unknown discretization, a missing or bad period, horizon or gain,
            implicit options with ``"explicit"``, or ``"implicit"`` with a Python potential.

    Example:
        >>> ctrl = PBSMCController(robot, traj, LinearSurface(K), NormPotential(2.0, 1.0, 2.0),
        ...                        discretization="implicit", period=1e-3)
        >>> tau = ctrl.compute(q, p, t)
    """

    _law_code = law.PBSMC

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        surface: SlidingSurface,
        potential: Potential,
        factor: str = "cholesky",
        discretization: str = "explicit",
        period: float | None = None,
        horizon: float | None = None,
        disturbance_gain: float | None = None,
        *,
        torque_limit: float | np.ndarray | None = None,
        torque_rate_limit: float | np.ndarray | None = None,
        input_guard: InputGuard | str | None = None,
        hold_stale: bool = True,
    ) -> None:
        implicit_step = _implicit_options(potential, discretization, period, horizon, disturbance_gain)
        self.discretization = discretization
        self.period = None if period is None else positive_seconds("period", period)
        self.horizon = None if implicit_step is None else implicit_step[1]
        self.disturbance_gain = None if implicit_step is None else implicit_step[2]
        super().__init__(
            robot, trajectory, surface, potential, factor, implicit_step=implicit_step, period=self.period,
            torque_limit=torque_limit, torque_rate_limit=torque_rate_limit, input_guard=input_guard,
            hold_stale=hold_stale,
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
        coordinates (q~, eta). ``discretization_options`` (``discretization``, ``period``,
        ``horizon``, ``disturbance_gain``, the limits and the guard) are those of the constructor.
        """
        return cls(robot, ConstantTrajectory(q_target, robot.nv), surface, potential, factor, **discretization_options)

    def __repr__(self) -> str:
        implicit = (
            f", discretization='implicit', period={self.period:g}, horizon={self.horizon:g}, "
            f"disturbance_gain={self.disturbance_gain:g}"
            if self.discretization == "implicit"
            else ""
        )
        return (
            f"PBSMCController(robot={self.robot.name!r}, surface={self.surface!r}, "
            f"potential={self.potential!r}, factor={self.factor!r}{implicit}{self._limits_repr()}, "
            f"trajectory={self.trajectory!r})"
        )


def _implicit_options(
    potential: Potential,
    discretization: str,
    period: float | None,
    horizon: float | None,
    disturbance_gain: float | None,
) -> tuple[float, float, float] | None:
    """Check the discretization options; ``(period, horizon, gain)`` for the implicit law, else None."""
    if discretization not in DISCRETIZATIONS:
        raise ParameterError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
    if discretization == "explicit":
        given = [name for name, value in (("horizon", horizon), ("disturbance_gain", disturbance_gain))
                 if value is not None]  # fmt: skip
        if given:
            raise ParameterError(f"{', '.join(given)} apply to discretization='implicit' only")
        if period is not None:
            positive_seconds("period", period)
        return None
    if period is None:
        raise ParameterError("discretization='implicit' needs period, the control period in s (e.g. 1e-3 at 1 kHz)")
    if isinstance(potential, Potential) and potential.kind == PYTHON:
        raise ParameterError(
            "discretization='implicit' needs a library potential with a proximal solver (NormPotential, "
            f"L1L2Potential, QuadraticPotential), got {type(potential).__name__}"
        )
    h = positive_seconds("period", period)
    h_prime = h if horizon is None else positive_seconds("horizon", horizon)
    gain = DEFAULT_DISTURBANCE_GAIN if disturbance_gain is None else float(disturbance_gain)
    if not (0.0 <= gain <= 1.0):
        raise ParameterError(f"disturbance_gain must be in [0, 1], got {disturbance_gain!r}")
    return h, h_prime, gain
