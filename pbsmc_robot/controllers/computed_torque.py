r"""Computed torque and its two variants: inverse-dynamics feed-forward plus PD.

With :math:`e = q \ominus q^d` (``pin.difference``) and :math:`\dot e = v - \dot q^d`:

* :class:`ComputedTorqueController`: :math:`\tau = M(q)(\ddot q^d - K_d\dot e - K_p e) + C(q, v)v + g(q) + D_0 v`;
* :class:`ComputedTorqueIntegral` (``"ct-integral"``): the same with :math:`-K_i\int e\,dt` in the
  acceleration and anti-windup;
* :class:`ComputedTorqueGMO` (``"ct-gmo"``): computed torque minus the residual of the
  generalized-momentum observer (:class:`~pbsmc_robot.observers.momentum_residual.MomentumResidual`).

The expression :math:`M a + C(q, v)v + g + D_0 v` is :func:`computed_torque` (the boundary-layer
SMC's equivalent control is the same expression). Plain numpy on Pinocchio calls
(:class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`): references for studies.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbsmc_robot.controllers.numpy_law import NumpyLaw, TrackingErrors, gain_matrix, positive_number
from pbsmc_robot.limits.guard import positive_vector
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.momentum_residual import MomentumResidual
from pbsmc_robot.state_vector import StateSnapshot, check_size, optional_time, time_of
from pbsmc_robot.trajectories import Trajectory


def computed_torque(
    mass: np.ndarray, coriolis: np.ndarray, gravity: np.ndarray, damping: np.ndarray, v: np.ndarray, acc: np.ndarray
) -> np.ndarray:
    r"""The inverse dynamics :math:`\tau = M a + C(q, v)v + g(q) + D_0 v` ``(nv,)``, N m.

    The joint-space equation of motion :math:`M\dot v + C(q, v)v + g + D_0 v = \tau` (Pinocchio's
    C, the URDF damping :math:`D_0`) solved for :math:`\tau` at :math:`\dot v = a`: M, C ``(nv, nv)``,
    g ``(nv,)`` N m, ``damping`` :math:`D_0` ``(nv,)`` N m s/rad, v ``(nv,)`` rad/s, ``acc`` ``(nv,)`` rad/s^2.
    """
    return mass @ acc + coriolis @ v + gravity + damping * v


class ComputedTorqueController(NumpyLaw):
    r"""Inverse dynamics feed-forward plus PD (exact model: :math:`\ddot e + K_d\dot e + K_p e = 0`).

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period`` (s) and ``limits`` (:class:`~pbsmc_robot.limits.bundle.Limits`) of
            :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`.
        kp: :math:`K_p` (1/s^2), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: :math:`K_d` (1/s), same forms.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, kp: np.ndarray | float, kd: np.ndarray | float, **options: Any
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp = gain_matrix(kp, robot.nv, "kp")
        self.kd = gain_matrix(kd, robot.nv, "kd")

    def _acceleration(self, errors: TrackingErrors) -> np.ndarray:
        r"""The commanded acceleration :math:`\ddot q^d - K_d\dot e - K_p e` ``(nv,)``, rad/s^2."""
        return errors.qdd_d - self.kd @ errors.de - self.kp @ errors.e

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        return computed_torque(*self._dynamics(q, v), self.robot.damping, v, self._acceleration(errors))

    def __repr__(self) -> str:
        return f"ComputedTorqueController(robot={self.robot.name!r}{self._limits_repr()})"


class ComputedTorqueIntegral(ComputedTorqueController):
    r"""Computed torque with integral action and anti-windup (name ``"ct-integral"``).

    :math:`\tau = M(q)(\ddot q^d - K_d\dot e - K_p e - K_i z) + C(q, v)v + g(q) + D_0 v` with
    :math:`z = \int e\,dt`: with the exact model the error obeys
    :math:`\dddot e + K_d\ddot e + K_p\dot e + K_i e = 0`, and a constant torque the model lacks
    (a payload, a bias) leaves no steady error. :meth:`from_bandwidth` places the triple pole
    :math:`(s + \omega)^3`: :math:`K_p = 3\omega^2`, :math:`K_d = 3\omega`, :math:`K_i = \omega^3`.

    **Integral.** :math:`z_k = z_{k-1} + \Delta_k e_k` (:math:`\Delta_k` the time since the previous
    step; z = 0 at the first step and after :meth:`reset`). **Anti-windup** (conditional integration):
    the step is not taken, z is held, while the torque it would give leaves the controller's own
    torque or rate limit (its ``limits``) on any joint; ``integral_limit`` (rad s) also clamps z to
    a box. A plant that saturates outside the controller (a plant with ``torque_limit``) is not seen:
    give the controller the same torque limit (``Limits(torque=...)``).

    Args:
        robot, trajectory: As for PBSMC.
        kp: :math:`K_p` (1/s^2), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: :math:`K_d` (1/s), same forms.
        ki: :math:`K_i` (1/s^3), same forms.
        integral_limit: Box on each :math:`|z_i|`, rad s, scalar or ``(nv,)``; None: no box.
        options: ``period`` (s) and ``limits`` (:class:`~pbsmc_robot.limits.bundle.Limits`) of
            :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`.
    """

    name = "ct-integral"

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        kp: np.ndarray | float,
        kd: np.ndarray | float,
        ki: np.ndarray | float,
        *,
        integral_limit: np.ndarray | float | None = None,
        **options: Any,
    ) -> None:
        super().__init__(robot, trajectory, kp, kd, **options)
        self.ki = gain_matrix(ki, robot.nv, "ki")
        self.integral_limit = (
            None if integral_limit is None else positive_vector(integral_limit, "integral_limit", robot.nv, "rad s")
        )
        self.frozen_steps = 0
        """Steps whose integration the anti-windup skipped (the torque would saturate)."""

    @classmethod
    def from_bandwidth(
        cls, robot: RobotModel, trajectory: Trajectory, bandwidth: float, **options: Any
    ) -> ComputedTorqueIntegral:
        r"""The triple pole at :math:`-\omega`: :math:`K_p = 3\omega^2`, :math:`K_d = 3\omega`, :math:`K_i = \omega^3`.

        Args:
            bandwidth: :math:`\omega`, rad/s.
            options: The constructor's keywords (``integral_limit``, ``period``, limits, ...).
        """
        w = positive_number("bandwidth", bandwidth)
        return cls(robot, trajectory, 3.0 * w**2, 3.0 * w, w**3, **options)

    @property
    def integral(self) -> np.ndarray:
        r""":math:`z = \int e\,dt` ``(nv,)``, rad s (a copy)."""
        return self._integral.copy()

    def _reset_law(self) -> None:
        """Forget the last command and the integral (z = 0)."""
        super()._reset_law()
        self._integral = np.zeros(self.robot.nv)
        self._t_integral: float | None = None

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        mass, coriolis, gravity = self._dynamics(q, v)
        dt = 0.0 if self._t_integral is None else max(t - self._t_integral, 0.0)
        integral = self._integral + dt * errors.e
        if self.integral_limit is not None:
            integral = np.clip(integral, -self.integral_limit, self.integral_limit)
        free = computed_torque(mass, coriolis, gravity, self.robot.damping, v, self._acceleration(errors))
        tau = free - mass @ (self.ki @ integral)
        if dt > 0.0 and self._would_limit(tau, q, t):
            self.frozen_steps += 1
            integral = self._integral
            tau = free - mass @ (self.ki @ integral)
        self._integral = integral
        self._t_integral = t
        return tau

    def __repr__(self) -> str:
        return f"ComputedTorqueIntegral(robot={self.robot.name!r}{self._limits_repr()})"

    def _save_law(self) -> object:
        return self._integral, self._t_integral, self.frozen_steps  # z is replaced, never written in place

    def _restore_law(self, saved: object) -> None:
        self._integral, self._t_integral, self.frozen_steps = saved  # type: ignore[misc]

    def _law_snapshot(self) -> StateSnapshot:
        """``[z (nv), its time, frozen steps]``; z is dynamic."""
        return StateSnapshot.of([(self._integral, True), (optional_time(self._t_integral), False),
                                 (float(self.frozen_steps), False)])  # fmt: skip

    def _law_restore(self, values: np.ndarray) -> None:
        nv = self.robot.nv
        x = check_size(values, nv + 3, "ct-integral law")
        self._integral = x[:nv].copy()
        self._t_integral = time_of(x[nv], x[nv + 1])
        self.frozen_steps = int(x[nv + 2])


class ComputedTorqueGMO(ComputedTorqueController):
    r"""Computed torque with the generalized-momentum disturbance observer as feed-forward (``"ct-gmo"``).

    :math:`\tau = M(q)(\ddot q^d - K_d\dot e - K_p e) + C(q, v)v + g(q) + D_0 v - \hat r` where
    :math:`\hat r` is the residual of a
    :class:`~pbsmc_robot.observers.momentum_residual.MomentumResidual` (De Luca and Mattone
    2003; Haddadin et al. 2017): :math:`\dot r = K_O(\tau_{ext} - r)`, sampled by its exact
    first-order step at the measured period and fed the torque this controller commanded (after
    its own limits) over the last period. A matched disturbance d (a payload's torque, friction
    the model lacks) is removed at the rate :math:`K_O`: the error sees :math:`M^{-1}(d - \hat r)`,
    which decays as :math:`e^{-K_O t}`. :meth:`from_bandwidth`: :math:`K_p = \omega^2`,
    :math:`K_d = 2\omega` (computed torque's) and :math:`K_O = 10\,\omega` by default.

    Args:
        robot, trajectory: As for PBSMC.
        kp: :math:`K_p` (1/s^2), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: :math:`K_d` (1/s), same forms.
        observer_gain: :math:`K_O` (1/s), scalar or ``(nv,)``.
        options: ``period`` (s) and ``limits`` (:class:`~pbsmc_robot.limits.bundle.Limits`) of
            :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`.
    """

    name = "ct-gmo"
    OBSERVER_RATIO = 10.0
    r""":math:`K_O / \omega` of :meth:`from_bandwidth`: the observer ten times faster than the loop."""

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        kp: np.ndarray | float,
        kd: np.ndarray | float,
        observer_gain: np.ndarray | float,
        **options: Any,
    ) -> None:
        super().__init__(robot, trajectory, kp, kd, **options)
        self.momentum_residual = MomentumResidual(robot, observer_gain, period=self.period)
        r"""The generalized-momentum residual (its ``residual`` is the last :math:`\hat r`)."""

    @classmethod
    def from_bandwidth(
        cls,
        robot: RobotModel,
        trajectory: Trajectory,
        bandwidth: float,
        observer_gain: np.ndarray | float | None = None,
        **options: Any,
    ) -> ComputedTorqueGMO:
        r"""Computed torque's :math:`K_p = \omega^2`, :math:`K_d = 2\omega`; :math:`K_O = 10\,\omega` by default.

        Args:
            bandwidth: :math:`\omega`, rad/s.
            observer_gain: :math:`K_O` (1/s); None: ``OBSERVER_RATIO * bandwidth``.
            options: The constructor's keywords (``period``, limits, ...).
        """
        w = positive_number("bandwidth", bandwidth)
        gain = cls.OBSERVER_RATIO * w if observer_gain is None else observer_gain
        return cls(robot, trajectory, w**2, 2.0 * w, gain, **options)

    @property
    def residual(self) -> np.ndarray:
        r""":math:`\hat r \approx \tau_{ext}` ``(nv,)``, N m, of the last step (a copy)."""
        return self.momentum_residual.residual.copy()

    def _reset_law(self) -> None:
        """Forget the last command and the residual's state (r = 0)."""
        super()._reset_law()
        observer = getattr(self, "momentum_residual", None)
        if observer is not None:
            observer.reset()

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        residual = self.momentum_residual.update(q, v, t, self._command)
        return super()._torque(q, v, t, errors) - residual

    def __repr__(self) -> str:
        gain = self.momentum_residual.gain.tolist()
        return f"ComputedTorqueGMO(robot={self.robot.name!r}, observer_gain={gain}{self._limits_repr()})"

    _reads_command = True

    def _save_law(self) -> object:
        return self.momentum_residual.state()

    def _restore_law(self, saved: object) -> None:
        self.momentum_residual.restore(saved)

    def _law_snapshot(self) -> StateSnapshot:
        """The momentum residual's state (:meth:`.MomentumResidual.snapshot`)."""
        observer = getattr(self, "momentum_residual", None)
        return StateSnapshot.of([]) if observer is None else observer.snapshot()

    def _law_restore(self, values: np.ndarray) -> None:
        self.momentum_residual.restore(values)
