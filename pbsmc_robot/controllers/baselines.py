r"""Baseline tracking controllers users would pick instead of PBSMC.

All take the same :class:`~pbsmc_robot.model.RobotModel` and trajectory
(``t -> (q_d, qd_d, qdd_d)``) as the PBSMC controller, and offer the same
``compute(q, p, t)`` / ``compute_from_velocity(q, v, t)`` calls (torque ``(nv,)``, N m).
With :math:`e = q \ominus q^d` (``pin.difference``) and :math:`\dot e = v - \dot q^d`:

* :class:`ComputedTorqueController`: inverse-dynamics feed-forward plus PD,
  :math:`\tau = M(q)(\ddot q^d - K_d\dot e - K_p e) + C(q, v)v + g(q) + D_0 v`.
* :class:`ComputedTorqueIntegral` (``"ct-integral"``): the same with :math:`-K_i\int e\,dt` in the
  acceleration and anti-windup.
* :class:`ComputedTorqueGMO` (``"ct-gmo"``): computed torque minus the residual of the
  generalized-momentum observer
  (:class:`~pbsmc_robot.controllers.disturbance_observer.MomentumResidual`).
* :class:`PDGravityController`: :math:`\tau = -K_p e - K_d\dot e + g(q)`; :func:`pd_gravity_gains`
  (:meth:`PDGravityController.from_bandwidth`) gives diagonal gains that stay stable when sampled.
* :class:`SlotineLiController`: the passivity-based tracking law of Slotine and Li,
  :math:`\dot q_r = \dot q^d - \Lambda e`, :math:`s = \dot e + \Lambda e`,
  :math:`\tau = M\ddot q_r + C(q, v)\dot q_r + g + D_0\dot q_r - K_d s`.
* :class:`BoundaryLayerSMC`: first-order sliding mode with a boundary layer,
  :math:`s = \dot e + \Lambda e`,
  :math:`\tau = M(\ddot q^d - \Lambda\dot e) + C v + g + D_0 v - K\,\mathrm{sat}(s/\phi)`.

The paper's own smooth member of the family is :class:`~pbsmc_robot.controllers.kpes.KPESController`.
These laws are plain numpy on Pinocchio calls (tens of microseconds a step): they are
references for studies, not tuned for a 1 kHz budget.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.controllers.clock import measured_interval
from pbsmc_robot.controllers.disturbance_observer import MomentumResidual
from pbsmc_robot.controllers.step import ControlStep, read_only
from pbsmc_robot.discretization import DEFAULT_PERIOD, positive_seconds
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.guards import InputGuard, as_input_guard, as_limit
from pbsmc_robot.model import RobotModel
from pbsmc_robot.state_vector import StateSnapshot, check_size, join_snapshots, optional_time, time_of
from pbsmc_robot.trajectories import Trajectory


def _gain_matrix(gain: np.ndarray | float, n: int, name: str, positive: bool = True) -> np.ndarray:
    try:
        arr = as_square_matrix(gain, name, n)
    except NonFiniteError as exc:
        raise ParameterError(f"{name} must be finite") from exc
    if positive and not np.linalg.eigvalsh(0.5 * (arr + arr.T))[0] > 0.0:
        raise ParameterError(f"{name} must be positive definite, got eigenvalues {np.linalg.eigvals(arr)}")
    return arr


def _positive(name: str, value: float) -> float:
    """``value`` as a positive finite float (rad/s, 1/s, ...)."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(out) and out > 0.0):
        raise ParameterError(f"{name} must be positive and finite, got {out!r}")
    return out


class JointSpaceController(ABC):
    """Shared input checks, dynamics evaluation, guard, limits and stale samples of the baselines.

    Each controller owns a ``pin.Data``, so it never disturbs the robot's own. The keywords
    ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard`` and ``hold_stale`` mean
    what they mean for :class:`~pbsmc_robot.PBSMCController`, so that a comparison runs every law
    under the same limits and guards: an implausible state raises (or warns), a stale sample is
    held, and the torque is clipped to the limits (a static law has no estimate to inform).
    """

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        *,
        period: float = DEFAULT_PERIOD,
        torque_limit: float | np.ndarray | None = None,
        torque_rate_limit: float | np.ndarray | None = None,
        input_guard: InputGuard | str | None = None,
        hold_stale: bool = True,
    ) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if not callable(trajectory):
            raise ParameterError("trajectory must be callable: t -> (q_d, qd_d, qdd_d)")
        self.robot = robot
        self.trajectory = trajectory
        self._data = robot.model.createData()
        nan_v = np.full(robot.nv, np.nan)
        self._last_step = ControlStep(nan_v, np.full(robot.nq, np.nan), nan_v)
        self.period = positive_seconds("period", period)
        """Control period h, s (default 1e-3): what the simulator and the rate limit read."""
        self.torque_limit = as_limit(torque_limit, "torque_limit", robot.nv, "N m")
        self.torque_rate_limit = as_limit(torque_rate_limit, "torque_rate_limit", robot.nv, "N m/s")
        self.input_guard = as_input_guard(input_guard)
        self._bounds = self.input_guard.bounds(robot)
        self._hold_stale = bool(hold_stale)
        self.stale_samples = 0
        """Calls whose sample repeated the previous one bit for bit while moving (held)."""
        self.limited_steps = 0
        """Steps whose torque the limits changed."""
        self.implausible_inputs = 0
        """Steps whose state broke the input guard (``"warn"`` policy)."""
        self.reset()

    @property
    def last_step(self) -> ControlStep:
        """The last step's torque, q_d and q~ (the baselines have no sigma, eta or Lambda~)."""
        return self._last_step

    def reset(self) -> None:
        """Forget the last command (the rate limit's next reference is g(q)); the laws are static."""
        self._command: np.ndarray | None = None
        self._t_command: float | None = None
        self._sample = (b"", b"")

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` at configuration q, momentum p = M v, time t."""
        q, p = self._check(q, p, "p", t)
        held = self._held(q, p, t)
        if held is not None:
            return held
        pin.crba(self.robot.model, self._data, q)
        mass = np.triu(self._data.M) + np.triu(self._data.M, 1).T
        v = np.linalg.solve(mass, p)
        return self._commanded(q, p, v, t)

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` from joint velocities v."""
        q, v = self._check(q, v, "v", t)
        held = self._held(q, v, t)
        if held is not None:
            return held
        return self._commanded(q, v, v, t)

    def _held(self, q: np.ndarray, x: np.ndarray, t: float) -> np.ndarray | None:
        """The last command again for a stale sample (``hold_stale``), else None."""
        if not self._hold_stale or self._command is None:
            return None
        if (q.tobytes(), x.tobytes()) == self._sample and x.any() and t > self._t_command:  # type: ignore[operator]
            self.stale_samples += 1
            self._t_command = t
            return self._command.copy()
        return None

    def _commanded(self, q: np.ndarray, x: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Guard, law, limits; the state is recorded only once the torque is known (all or nothing)."""
        if self.input_guard.policy != "off":
            error = self._bounds.violation(q, v, self.robot.joint_names)
            if error is not None:
                if self.input_guard.policy == "raise":
                    raise error
                self.implausible_inputs += 1
        tau = self._torque(q, v, t)
        if self.torque_limit is not None or self.torque_rate_limit is not None:
            tau = self._limited(tau, q, t)
        self._command = tau.copy()
        self._t_command = t
        self._sample = (q.tobytes(), x.tobytes())
        return self._record(tau)

    def _limited(self, tau: np.ndarray, q: np.ndarray, t: float) -> np.ndarray:
        lo, hi = self._limit_box(q, t)
        out = np.clip(tau, lo, hi)
        if np.any(out != tau):
            self.limited_steps += 1
        return out

    def _saturates(self, tau: np.ndarray, q: np.ndarray, t: float) -> bool:
        """Whether the limits would change ``tau`` at this step (nothing counted)."""
        if self.torque_limit is None and self.torque_rate_limit is None:
            return False
        lo, hi = self._limit_box(q, t)
        return bool(np.any(tau < lo) or np.any(tau > hi))

    def _limit_box(self, q: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The torque box ``(lo, hi)``, ``(nv,)`` each (N m), of the torque and rate limits at this step."""
        lo = np.full(self.robot.nv, -np.inf) if self.torque_limit is None else -self.torque_limit
        hi = -lo
        if self.torque_rate_limit is not None:
            reference = (
                pin.computeGeneralizedGravity(self.robot.model, self._data, q).copy()
                if self._command is None
                else self._command
            )
            t_command = self._t_command
            given = t_command is not None and t > t_command
            dt = measured_interval(t, t_command, self.period) if t_command is not None and given else self.period
            step = self.torque_rate_limit * float(dt)
            lo, hi = np.maximum(lo, reference - step), np.minimum(hi, reference + step)
            hi = np.maximum(hi, lo)  # a reference beyond the torque box: the box wins
        return lo, hi

    def _record(self, tau: np.ndarray) -> np.ndarray:
        step = self._last_step
        step.tau = read_only(tau)
        return tau

    def _check(self, q: np.ndarray, x: np.ndarray, name: str, t: float) -> tuple[np.ndarray, np.ndarray]:
        robot = self.robot
        q = np.asarray(q, dtype=float)
        x = np.asarray(x, dtype=float)
        if q.shape != (robot.nq,):
            raise DimensionError("q", (robot.nq,), q.shape)
        if x.shape != (robot.nv,):
            raise DimensionError(name, (robot.nv,), x.shape)
        for label, arr in (("q", q), (name, x)):
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(label, np.flatnonzero(~np.isfinite(arr)))
        if not math.isfinite(t):
            raise NonFiniteError("t", [0])
        return q, x

    def _errors(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, ...]:
        q_d, qd_d, qdd_d = self.trajectory(t)
        q_d = np.asarray(q_d, dtype=float)
        qd_d = np.asarray(qd_d, dtype=float)
        qdd_d = np.asarray(qdd_d, dtype=float)
        if q_d.shape != (self.robot.nq,):
            raise DimensionError("trajectory q_d", (self.robot.nq,), q_d.shape)
        e = pin.difference(self.robot.model, q_d, q)
        step = self._last_step
        step.q_d = q_d
        step.q_err = read_only(e)
        return e, v - qd_d, qd_d, qdd_d

    def _dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M (nv, nv), C(q, v) (nv, nv), g (nv,) from this controller's pin.Data."""
        model, data = self.robot.model, self._data
        pin.crba(model, data, q)
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        coriolis = pin.computeCoriolisMatrix(model, data, q, v).copy()
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        return mass, coriolis, gravity

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        """The state carried across calls: ``[has command, command (nv), its time, last sample, counters, law's]``.

        Dynamic: the last command when something reads it (the rate limit's reference; the ct-gmo
        observer's input, :attr:`_reads_command`) and the law's own state (:meth:`_law_snapshot`).
        """
        nq, nv = self.robot.nq, self.robot.nv
        command = np.full(nv, np.nan) if self._command is None else self._command
        q_bytes, x_bytes = self._sample
        sample = (
            np.concatenate([np.frombuffer(q_bytes), np.frombuffer(x_bytes)]) if q_bytes else np.full(nq + nv, np.nan)
        )
        counters = np.array([self.stale_samples, self.limited_steps, self.implausible_inputs], dtype=float)
        reads = self._reads_command or self.torque_rate_limit is not None
        own = StateSnapshot.of([(float(self._command is not None), False), (command, reads),
                                (optional_time(self._t_command), False), (float(bool(q_bytes)), False),
                                (sample, False), (counters, False)])  # fmt: skip
        return join_snapshots([own, self._law_snapshot()])[0]

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed)."""
        nq, nv = self.robot.nq, self.robot.nv
        own_size = 1 + nv + 2 + 1 + nq + nv + 3
        x = np.asarray(values, dtype=float).ravel()
        law_size = self._law_snapshot().size
        x = check_size(x, own_size + law_size, type(self).__name__)
        self._command = x[1 : 1 + nv].copy() if x[0] != 0.0 else None
        self._t_command = time_of(x[1 + nv], x[2 + nv])
        sample = x[4 + nv : 4 + nv + nq + nv]
        self._sample = (sample[:nq].tobytes(), sample[nq:].tobytes()) if x[3 + nv] != 0.0 else (b"", b"")
        self.stale_samples, self.limited_steps, self.implausible_inputs = (int(c) for c in x[own_size - 3 : own_size])
        self._law_restore(x[own_size:])

    _reads_command = False
    """Whether the law reads its last command (the ct-gmo observer does)."""

    def _law_snapshot(self) -> StateSnapshot:
        """The law's own state across calls (none: a static law)."""
        return StateSnapshot.of([])

    def _law_restore(self, values: np.ndarray) -> None:
        """Set the law's own state from :meth:`_law_snapshot`'s values (none: a static law)."""
        check_size(values, 0, type(self).__name__)

    @abstractmethod
    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray: ...


class ComputedTorqueController(JointSpaceController):
    r"""Inverse dynamics feed-forward plus PD (exact model: :math:`\ddot e + K_d\dot e + K_p e = 0`).

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
        kp: :math:`K_p` (1/s^2), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: :math:`K_d` (1/s), same forms.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, kp: np.ndarray | float, kd: np.ndarray | float, **options: Any
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp = _gain_matrix(kp, robot.nv, "kp")
        self.kd = _gain_matrix(kd, robot.nv, "kd")

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        acc = qdd_d - self.kd @ de - self.kp @ e
        return mass @ acc + coriolis @ v + gravity + self.robot.damping * v

    def __repr__(self) -> str:
        return f"ComputedTorqueController(robot={self.robot.name!r})"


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
    ``torque_limit`` or ``torque_rate_limit`` on any joint; ``integral_limit`` (rad s) also clamps z to
    a box. A plant that saturates outside the controller (a plant with ``torque_limit``) is not seen:
    give the controller the same ``torque_limit``.

    Args:
        robot, trajectory: As for PBSMC.
        kp: :math:`K_p` (1/s^2), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: :math:`K_d` (1/s), same forms.
        ki: :math:`K_i` (1/s^3), same forms.
        integral_limit: Box on each :math:`|z_i|`, rad s, scalar or ``(nv,)``; None: no box.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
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
        self.ki = _gain_matrix(ki, robot.nv, "ki")
        self.integral_limit = as_limit(integral_limit, "integral_limit", robot.nv, "rad s")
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
        w = _positive("bandwidth", bandwidth)
        return cls(robot, trajectory, 3.0 * w**2, 3.0 * w, w**3, **options)

    @property
    def integral(self) -> np.ndarray:
        r""":math:`z = \int e\,dt` ``(nv,)``, rad s (a copy)."""
        return self._integral.copy()

    def reset(self) -> None:
        """Forget the last command and the integral (z = 0)."""
        super().reset()
        self._integral = np.zeros(self.robot.nv)
        self._t_integral: float | None = None

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        dt = 0.0 if self._t_integral is None else max(t - self._t_integral, 0.0)
        integral = self._integral + dt * e
        if self.integral_limit is not None:
            integral = np.clip(integral, -self.integral_limit, self.integral_limit)
        free = mass @ (qdd_d - self.kd @ de - self.kp @ e) + coriolis @ v + gravity + self.robot.damping * v
        tau = free - mass @ (self.ki @ integral)
        if dt > 0.0 and self._saturates(tau, q, t):
            self.frozen_steps += 1
            integral = self._integral
            tau = free - mass @ (self.ki @ integral)
        self._integral = integral
        self._t_integral = t
        return tau

    def __repr__(self) -> str:
        return f"ComputedTorqueIntegral(robot={self.robot.name!r})"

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
    :class:`~pbsmc_robot.controllers.disturbance_observer.MomentumResidual` (De Luca and Mattone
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
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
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
        self.observer = MomentumResidual(robot, observer_gain, period=self.period)
        r"""The disturbance observer (its ``residual`` is the last :math:`\hat r`)."""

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
        w = _positive("bandwidth", bandwidth)
        gain = cls.OBSERVER_RATIO * w if observer_gain is None else observer_gain
        return cls(robot, trajectory, w**2, 2.0 * w, gain, **options)

    @property
    def disturbance_estimate(self) -> np.ndarray:
        r""":math:`\hat r \approx \tau_{ext}` ``(nv,)``, N m, of the last step (a copy)."""
        return self.observer.residual.copy()

    def reset(self) -> None:
        """Forget the last command and the observer's state (r = 0)."""
        super().reset()
        observer = getattr(self, "observer", None)
        if observer is not None:
            observer.reset()

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, qdd_d = self._errors(q, v, t)
        residual = self.observer.update(q, v, t, self._command)
        mass, coriolis, gravity = self._dynamics(q, v)
        acc = qdd_d - self.kd @ de - self.kp @ e
        return mass @ acc + coriolis @ v + gravity + self.robot.damping * v - residual

    def __repr__(self) -> str:
        return f"ComputedTorqueGMO(robot={self.robot.name!r}, observer_gain={self.observer.gain.tolist()})"

    _reads_command = True

    def _law_snapshot(self) -> StateSnapshot:
        """The momentum residual's state (:meth:`~.disturbance_observer.MomentumResidual.snapshot`)."""
        observer = getattr(self, "observer", None)
        return StateSnapshot.of([]) if observer is None else observer.snapshot()

    def _law_restore(self, values: np.ndarray) -> None:
        self.observer.restore(values)


PD_SAMPLES = 64
"""Random configurations (plus the neutral one) :func:`pd_gravity_gains` samples by default."""
PD_MARGIN = 0.5
r""":math:`h\,\lambda_{max}(M^{-1}K_d)` that :func:`pd_gravity_gains` allows: half the one-period-delay limit 1."""


def sample_inertias(
    robot: RobotModel, configurations: np.ndarray | None = None, samples: int = PD_SAMPLES, seed: int = 0
) -> np.ndarray:
    """M(q) ``(k, nv, nv)`` at ``configurations`` ``(k, nq)``, or at neutral and ``samples`` random ones.

    The random configurations are uniform in the joint range
    (:meth:`~pbsmc_robot.model.RobotModel.random_configuration`, seeded by ``seed``).
    """
    if configurations is None:
        rng = np.random.default_rng(seed)
        qs = [robot.neutral()] + [robot.random_configuration(rng) for _ in range(int(samples))]
    else:
        qs = list(np.atleast_2d(np.asarray(configurations, dtype=float)))
    data = robot.model.createData()
    out = np.empty((len(qs), robot.nv, robot.nv))
    for k, q in enumerate(qs):
        if q.shape != (robot.nq,):
            raise DimensionError("configurations row", (robot.nq,), q.shape)
        pin.crba(robot.model, data, q)
        out[k] = np.triu(data.M) + np.triu(data.M, 1).T
    return out


def pd_gravity_gains(
    robot: RobotModel,
    bandwidth: float,
    period: float = DEFAULT_PERIOD,
    *,
    damping_ratio: float = 1.0,
    margin: float = PD_MARGIN,
    configurations: np.ndarray | None = None,
    samples: int = PD_SAMPLES,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Diagonal PD + gravity gains ``(kp, kd)``, ``(nv,)`` each (N m/rad, N m s/rad), that stay stable sampled.

    Over the sampled inertias :math:`M(q_j)` (:func:`sample_inertias`, the joint range by default):

    1. Each joint's mode at its largest inertia :math:`\bar m_i = \max_j M_{ii}(q_j)`:
       :math:`K_{d,i} = 2\zeta\omega\bar m_i`, critically damped (:math:`\zeta = 1`) or more at every q.
    2. The sampled-time limit. With the torque held over h, gravity compensated and
       :math:`\omega h \ll 1`, the velocity obeys :math:`M(v_{k+1} - v_k) = -hK_d v_{k-d}`. Without
       delay (d = 0) each mode of :math:`M^{-1}K_d` is :math:`v_{k+1} = (1 - h\lambda)v_k`, stable for
       :math:`h\lambda < 2`; with one period of measurement delay (d = 1, every sensor preset) it is
       :math:`z^2 - z + h\lambda = 0`, stable for :math:`h\lambda < 1`. The rule keeps
       :math:`h\lambda_{max}(M(q_j)^{-1}K_d) \le` ``margin`` (0.5: half that limit, room for the
       velocity filter) at every sample: first each joint alone,
       :math:`K_{d,i} \le \text{margin} / (h \max_j (M(q_j)^{-1})_{ii})` (its inertia with the other
       joints free), then all of :math:`K_d` scaled by one factor for the coupled modes. (The
       cruder :math:`K_{d,i} h / \lambda_{min}(M) < 1` implies it.)
    3. :math:`K_{p,i} = \omega_i^2\bar m_i` with :math:`\omega_i = K_{d,i} / (2\zeta\bar m_i)`: a joint
       whose damping was capped gets a lower bandwidth, not a lower damping ratio.

    The rule of :meth:`PDGravityController` before it, :math:`K_p = \omega^2\mathrm{diag}(M_0)`,
    :math:`K_d = 2\omega\,\mathrm{diag}(M_0)`, has :math:`h\lambda_{max} = 0.77` on the Panda at the
    campaign's centre at ω = 5 rad/s and diverges at ω = 10 rad/s with the franka-like sensor.

    Args:
        robot: The arm.
        bandwidth: :math:`\omega`, rad/s.
        period: Control period h, s.
        damping_ratio: :math:`\zeta` at each joint's largest inertia.
        margin: The bound on :math:`h\lambda_{max}(M^{-1}K_d)`, in (0, 1).
        configurations, samples, seed: Where M is sampled (:func:`sample_inertias`).
    """
    w = _positive("bandwidth", bandwidth)
    h = positive_seconds("period", period)
    zeta = _positive("damping_ratio", damping_ratio)
    margin = _positive("margin", margin)
    if margin >= 1.0:
        raise ParameterError(f"margin must be below 1 (the one-period-delay limit of h lambda_max), got {margin}")
    inertias = sample_inertias(robot, configurations, samples, seed)
    largest = np.max(np.diagonal(inertias, axis1=1, axis2=2), axis=0)
    inverse_diag = np.max(np.diagonal(np.linalg.inv(inertias), axis1=1, axis2=2), axis=0)
    kd = np.minimum(2.0 * zeta * w * largest, margin / (h * inverse_diag))
    coupled = max(float(np.max(np.linalg.eigvals(np.linalg.solve(m, np.diag(kd))).real)) for m in inertias)
    kd = kd * min(1.0, margin / (h * coupled))
    rates = kd / (2.0 * zeta * largest)
    return rates**2 * largest, kd


class PDGravityController(JointSpaceController):
    r"""PD plus gravity compensation: :math:`\tau = -K_p e - K_d \dot e + g(q)`.

    :meth:`from_bandwidth` chooses diagonal gains that stay stable at the control period
    (:func:`pd_gravity_gains`); the constructor takes any gains.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
        kp: Stiffness (N m/rad), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: Damping (N m s/rad), same forms.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, kp: np.ndarray | float, kd: np.ndarray | float, **options: Any
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp = _gain_matrix(kp, robot.nv, "kp")
        self.kd = _gain_matrix(kd, robot.nv, "kd")

    @classmethod
    def from_bandwidth(
        cls,
        robot: RobotModel,
        trajectory: Trajectory,
        bandwidth: float,
        *,
        damping_ratio: float = 1.0,
        margin: float = PD_MARGIN,
        configurations: np.ndarray | None = None,
        samples: int = PD_SAMPLES,
        seed: int = 0,
        **options: Any,
    ) -> PDGravityController:
        """Diagonal gains of :func:`pd_gravity_gains` at bandwidth ω (rad/s) and the ``period`` of ``options``."""
        period = options.get("period", DEFAULT_PERIOD)
        kp, kd = pd_gravity_gains(robot, bandwidth, period, damping_ratio=damping_ratio, margin=margin,
                                  configurations=configurations, samples=samples, seed=seed)  # fmt: skip
        return cls(robot, trajectory, kp, kd, **options)

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, _ = self._errors(q, v, t)
        gravity = pin.computeGeneralizedGravity(self.robot.model, self._data, q)
        return -self.kp @ e - self.kd @ de + gravity

    def __repr__(self) -> str:
        return f"PDGravityController(robot={self.robot.name!r})"


class SlotineLiController(JointSpaceController):
    r"""Slotine-Li passivity-based tracking: storage :math:`s^\top M s / 2` decreases by :math:`s^\top K_d s`.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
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
        self.slope = _gain_matrix(slope, robot.nv, "slope")
        self.kd = _gain_matrix(kd, robot.nv, "kd")

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, qd_d, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        qd_r = qd_d - self.slope @ e
        qdd_r = qdd_d - self.slope @ de
        s = de + self.slope @ e
        return mass @ qdd_r + coriolis @ qd_r + gravity + self.robot.damping * qd_r - self.kd @ s

    def __repr__(self) -> str:
        return f"SlotineLiController(robot={self.robot.name!r})"


class BoundaryLayerSMC(JointSpaceController):
    r"""Classical first-order sliding mode control with a boundary layer.

    :math:`s = \dot e + \Lambda e`; equivalent control plus switching term
    :math:`-K\,\mathrm{sat}(s/\phi)` (:math:`\mathrm{sat}` clips each component to
    [-1, 1]); inside the layer :math:`|s_i| < \phi` it is a high-gain linear law.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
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
        self.slope = _gain_matrix(slope, robot.nv, "slope")
        gain_arr = np.broadcast_to(np.asarray(gain, dtype=float), (robot.nv,)).copy()
        if not np.all(gain_arr > 0) or not np.all(np.isfinite(gain_arr)):
            raise ParameterError(f"BoundaryLayerSMC gain must be positive and finite, got {gain_arr}")
        if not (math.isfinite(boundary_layer) and boundary_layer > 0):
            raise ParameterError(f"BoundaryLayerSMC boundary_layer must be > 0, got {boundary_layer}")
        self.gain = gain_arr
        self.boundary_layer = float(boundary_layer)

    def sliding_variable(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        r""":math:`s = \dot e + \Lambda e`, ``(nv,)`` (rad/s)."""
        e, de, _, _ = self._errors(*self._check(q, v, "v", t), t)
        return de + self.slope @ e

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        s = de + self.slope @ e
        equivalent = mass @ (qdd_d - self.slope @ de) + coriolis @ v + gravity + self.robot.damping * v
        return equivalent - self.gain * np.clip(s / self.boundary_layer, -1.0, 1.0)

    def __repr__(self) -> str:
        return f"BoundaryLayerSMC(robot={self.robot.name!r}, boundary_layer={self.boundary_layer})"
