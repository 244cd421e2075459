r"""The generalized-momentum residual (disturbance observer), sampled at the controller's period.

With :math:`p = M(q)v` and Pinocchio's Coriolis matrix (:math:`\dot M = C + C^\top`), the arm
obeys :math:`\dot p = \tau + C(q, v)^\top v - g(q) - D v + \tau_{ext}`. The residual of De Luca
and Mattone (2003, "Actuator failure detection and isolation using generalized momenta") and
Haddadin et al. (2017, IEEE T-RO, "Robot collisions: a survey on detection, isolation, and
identification")

.. math:: r = K_O\Big(p - p(0) - \int_0^t \big(\tau + C^\top v - g - D v + r\big)\,ds\Big)

obeys :math:`\dot r = K_O(\tau_{ext} - r)` per joint: a first-order low-pass of the external
joint torque, with no acceleration measured and no inverse of M.

**Sampling** (the exact first-order step). Between two samples :math:`t_{k-1}, t_k`
(:math:`\Delta = t_k - t_{k-1}`, the torque :math:`\tau_{k-1}` held) the momentum balance gives the
mean external torque over the period,

.. math:: \bar\tau_{ext,k} = \big(p_k - p_{k-1} - \Delta\,\tau_{k-1}
          - \tfrac{\Delta}{2}(\beta_{k-1} + \beta_k)\big) / \Delta, \qquad \beta = C^\top v - g - D v

(the held torque integrated exactly, :math:`\beta` by the trapezoid), and the residual takes the
exact step of :math:`\dot r = K_O(\bar\tau_{ext,k} - r)`:
:math:`r_k = e^{-K_O\Delta} r_{k-1} + (1 - e^{-K_O\Delta})\,\bar\tau_{ext,k}`. A constant external
torque d from rest therefore gives :math:`r(t_k) = d\,(1 - e^{-K_O t_k})` (up to the trapezoid's
error on :math:`\beta`), at any :math:`K_O h`; the standard Euler form
:math:`r_k = r_{k-1} + K_O\Delta(\bar\tau_{ext,k} - r_{k-1})` is its first-order expansion and
needs :math:`K_O h < 2`. :math:`\Delta` is the measured time between calls, so a missed or held
sample only lengthens one step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pbsmc_robot.controllers.clock import measured_interval
from pbsmc_robot.controllers.step import read_only
from pbsmc_robot.discretization import DEFAULT_PERIOD, positive_seconds
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.balance import momentum_balance
from pbsmc_robot.state_vector import StateSnapshot, check_size


def _observer_gain(gain: ArrayLike, nv: int) -> np.ndarray:
    """:math:`K_O` as ``(nv,)`` positive finite rates, 1/s."""
    try:
        arr = np.broadcast_to(np.asarray(gain, dtype=float), (nv,)).copy()
    except ValueError:
        raise ParameterError(f"residual gain K_O must be a scalar or ({nv},), got shape {np.shape(gain)}") from None
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0.0)):
        raise ParameterError(f"residual gain K_O must be positive and finite (1/s), got {arr}")
    return arr


class MomentumResidual:
    r"""First-order generalized-momentum observer of the external joint torque (module docstring).

    Call :meth:`update` once per control step with the measured state and the torque applied
    since the previous call; :attr:`residual` is :math:`\hat\tau_{ext}`, N m, ``(nv,)``. A
    controller subtracts it from its torque to cancel a matched disturbance (payload, friction
    its model lacks, a push). The observer owns its ``pin.Data``.

    Args:
        robot: The controller's model (M, C, g, D).
        gain: :math:`K_O` (1/s), scalar or ``(nv,)``: the residual's bandwidth per joint.
        period: Nominal period h (s): :attr:`step_factor`, and a measured interval within the
            timestamps' resolution of it is h (:func:`~pbsmc_robot.controllers.clock.measured_interval`).
    """

    def __init__(self, robot: RobotModel, gain: ArrayLike, *, period: float = DEFAULT_PERIOD) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        self.robot = robot
        self.gain = _observer_gain(gain, robot.nv)
        """:math:`K_O` ``(nv,)``, 1/s."""
        self.period = positive_seconds("period", period)
        self._data = robot.model.createData()
        self._residual = np.zeros(robot.nv)
        self._decay = np.ones(robot.nv)
        self._decay_dt = math.nan
        self.reset()

    @property
    def step_factor(self) -> np.ndarray:
        r""":math:`e^{-K_O h}` ``(nv,)`` at the nominal period: the residual's decay per step."""
        return np.exp(-self.gain * self.period)

    @property
    def residual(self) -> np.ndarray:
        r"""The estimate :math:`r \approx \tau_{ext}` ``(nv,)``, N m (read-only; zero before two updates)."""
        return read_only(self._residual)

    def reset(self) -> None:
        """Forget the state: the next :meth:`update` starts the observer (r = 0, p(0) its momentum)."""
        self._residual[:] = 0.0
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = None

    def update(self, q: np.ndarray, v: np.ndarray, t: float, tau: np.ndarray | None) -> np.ndarray:
        r"""Advance to the sample ``(q, v)`` at time t (s) and return the residual ``(nv,)``, N m.

        Args:
            q: Configuration ``(nq,)``.
            v: Joint velocity ``(nv,)``, rad/s.
            t: Sample time, s; not before the previous call's.
            tau: The torque ``(nv,)``, N m, held since the previous call (ignored at the first).

        Raises:
            ParameterError: t before the previous sample's (call :meth:`reset` for a new run).
            DimensionError: tau of the wrong shape.
        """
        momentum, beta = self._balance_terms(q, v)
        return self.advance(t, momentum, beta, tau)

    def advance(self, t: float, momentum: np.ndarray, beta: np.ndarray, tau: np.ndarray | None) -> np.ndarray:
        r""":meth:`update` from the balance terms a caller already has: :math:`p` and :math:`\beta` ``(nv,)``.

        ``momentum`` is :math:`p = M(q)v` (N m s), ``beta`` is :math:`C(q, v)^\top v - g(q) - D_0 v`
        (N m), both at the sample time t (s); ``tau`` as for :meth:`update`. The exact first-order
        step of the module docstring; the first sample after :meth:`reset` or :meth:`anchor` only
        records the sample, a second one at the same t changes nothing.

        Raises:
            ParameterError: t before the previous sample's (call :meth:`reset` for a new run).
            DimensionError: tau of the wrong shape.
        """
        previous = self._previous
        if previous is None:
            self._previous = (float(t), momentum, beta)
            return self.residual
        t_prev, p_prev, beta_prev = previous
        dt = measured_interval(float(t), t_prev, self.period)  # an interval within the stamps' resolution of h is h
        if dt < 0.0 or not math.isfinite(dt):
            raise ParameterError(f"observer sample at t = {t} s is before the previous one ({t_prev} s): reset() it")
        if dt == 0.0:
            return self.residual
        tau_arr = np.asarray(tau, dtype=float)
        if tau_arr.shape != (self.robot.nv,):
            raise DimensionError("tau", (self.robot.nv,), tau_arr.shape)
        external = (momentum - p_prev) / dt - tau_arr - 0.5 * (beta_prev + beta)
        if dt != self._decay_dt:  # exp(-K_O dt) once per distinct interval (a fixed-rate loop: once)
            self._decay = np.exp(-self.gain * dt)
            self._decay_dt = dt
        self._residual += (1.0 - self._decay) * (external - self._residual)
        self._previous = (float(t), momentum, beta)
        return self.residual

    def anchor(self) -> None:
        """Keep the residual but forget the last sample: the next update starts the balance there.

        For a sample whose interval to the last one is not to be trusted (a gap in the loop,
        time going backwards): nothing is integrated over it, and the estimate carries on.
        """
        self._previous = None

    def state(self) -> tuple[np.ndarray, tuple[float, np.ndarray, np.ndarray] | None, np.ndarray, float]:
        """A cheap copy of the state for :meth:`restore`: the residual (copied), the last sample, the decay."""
        return self._residual.copy(), self._previous, self._decay, self._decay_dt

    def _balance_terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r""":math:`p = M v` and :math:`\beta = C^\top v - g - D v` (:func:`.balance.momentum_balance`), ``(nv,)``."""
        model, data = self.robot.model, self._data
        pin.crba(model, data, q)
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        coriolis = pin.computeCoriolisMatrix(model, data, q, v)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        return mass @ v, momentum_balance(coriolis, v, gravity, self.robot.damping)

    def __repr__(self) -> str:
        return f"MomentumResidual(robot={self.robot.name!r}, gain={self.gain.tolist()})"

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        r"""The observer's state: ``[r (nv), has sample, t, p (nv), beta (nv), decay (nv), its interval]``.

        The residual and the last sample's :math:`p` and :math:`\beta` are dynamic.
        """
        nv = self.robot.nv
        previous = self._previous
        t, p, beta = (math.nan, np.full(nv, np.nan), np.full(nv, np.nan)) if previous is None else previous
        return StateSnapshot.of([(self._residual, True), (float(previous is not None), False), (t, False),
                                 (p, True), (beta, True), (self._decay, False), (self._decay_dt, False)])  # fmt: skip

    def restore(self, values: Any) -> None:
        """Return to a :meth:`state` snapshot (a failed control step leaves no trace) or a :meth:`snapshot`'s values."""
        if isinstance(values, tuple):
            residual, self._previous, self._decay, self._decay_dt = values
            self._residual[:] = residual
            return
        nv = self.robot.nv
        x = check_size(values, 4 * nv + 3, "momentum residual")
        self._residual[:] = x[:nv]
        has, t = x[nv], x[nv + 1]
        p, beta = x[nv + 2 : 2 * nv + 2].copy(), x[2 * nv + 2 : 3 * nv + 2].copy()
        self._previous = (float(t), p, beta) if has != 0.0 else None
        self._decay = x[3 * nv + 2 : 4 * nv + 2].copy()
        self._decay_dt = float(x[4 * nv + 2])
