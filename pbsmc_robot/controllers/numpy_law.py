r"""The numpy path of the controller contract: a law written in numpy on Pinocchio calls.

:class:`NumpyLaw` is the :class:`~pbsmc_robot.controllers.contract.ControllerBase` a law
written in Python subclasses (the baselines do): only :meth:`NumpyLaw._torque` is abstract.
One call, in order:

1. the inputs and the trajectory's sample checked (shapes, finiteness);
2. a stale sample (:mod:`pbsmc_robot.limits.stale`) returns the last command, counted;
3. :math:`v = M(q)^{-1}p` (one CRBA per call: :meth:`NumpyLaw._dynamics` reuses its M);
4. the input guard on ``(q, v)``;
5. the law's torque from :math:`e = q \ominus q^d` (``pin.difference``), :math:`\dot e = v - \dot q^d`;
6. the torque and rate limits by :func:`~pbsmc_robot.kernels.limits.clamp_torque` (the reference:
   the last command, or :math:`g(q)` on a fresh start; the interval: the measured time since it).

A call that raises leaves the controller as it was (the law's own state restored from
:meth:`NumpyLaw._save_law`).
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.controllers.clock import measured_interval
from pbsmc_robot.controllers.contract import ControllerBase, Sample
from pbsmc_robot.controllers.step import ControlStep, read_only
from pbsmc_robot.discretization import DEFAULT_PERIOD
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.limits.bundle import Limits, as_limits
from pbsmc_robot.model import RobotModel
from pbsmc_robot.state_vector import StateSnapshot, check_size, join_snapshots, optional_time, time_of
from pbsmc_robot.trajectories import Trajectory


class TrackingErrors(NamedTuple):
    r"""The tracking errors of one call: :math:`e = q \ominus q^d`, :math:`\dot e = v - \dot q^d` (``(nv,)`` each).

    ``qd_d`` and ``qdd_d`` are the trajectory's velocity and acceleration ``(nv,)``.
    """

    e: np.ndarray
    de: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray


class NumpyLaw(ControllerBase):
    """A controller whose law is written in numpy (module docstring); subclasses implement :meth:`_torque`.

    Each controller owns a ``pin.Data``, so it never disturbs the robot's own, and controllers
    on one :class:`~pbsmc_robot.model.RobotModel` run in separate threads.

    Args:
        robot, trajectory: As :class:`~pbsmc_robot.controllers.contract.ControllerBase`.
        period: Control period h, s (default 1e-3).
        limits: :class:`~pbsmc_robot.limits.bundle.Limits`, or None.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, *, period: float = DEFAULT_PERIOD, limits: Limits | None = None
    ) -> None:
        super().__init__(robot, trajectory, period=period, limits=limits)
        self._data = robot.model.createData()
        nan_v = np.full(robot.nv, np.nan)
        self._last_step = ControlStep(nan_v, np.full(robot.nq, np.nan), nan_v)
        self._delta = np.zeros(robot.nv)
        self._mass: np.ndarray | None = None
        self.reset()

    @property
    def last_step(self) -> ControlStep:
        """The last step's torque, q_d and q~ (a numpy law has no sigma, eta or Lambda~)."""
        return self._last_step

    def set_limits(self, limits: Limits | None) -> None:
        """Hold the controller to other limits from the next call on (the stale test starts fresh)."""
        self._set_limits(as_limits(limits))

    def _reset_law(self) -> None:
        """Forget the last command (the rate limit's next reference is g(q))."""
        self._command: np.ndarray | None = None
        self._t_command: float | None = None

    # ---------------------------------------------------------------- the step
    def _step(self, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool) -> np.ndarray:
        q, x = self._inputs(q, x, t, velocity_given)
        sample = self._sample_trajectory(t)
        self._check_finite(q, x, velocity_given, sample)
        key = (x.tobytes(), q.tobytes())
        command = self._command
        if command is not None and self._stale.is_stale(key, t, self._t_command):
            self.stale_samples += 1
            self._t_command = t
            return command
        self._mass = None
        v = x if velocity_given else np.linalg.solve(self._inertia(q), x)
        saved = (self._save_law(), self.implausible_inputs)
        try:
            if self.input_guard.policy != "off":
                error = self._bounds.violation(q, v, self.robot.joint_names)
                if error is not None:
                    self._implausible(error, t, stacklevel=3)
            errors = self._errors(q, v, sample)
            tau = np.array(self._torque(q, v, t, errors), dtype=float)
            if tau.shape != self._shape_v:
                raise DimensionError("law torque", self._shape_v, tau.shape)
            status = self._clamp(tau, q, t, self._delta) if self._torque_limits.active else 0
        except BaseException:
            self._restore_law(saved[0])
            self.implausible_inputs = saved[1]
            raise
        if status:
            self.limited_steps += 1
        self._command = tau.copy()
        self._t_command = t
        self._stale.record(key)
        step = self._last_step
        step.q_d = sample[0]
        step.q_err = read_only(errors.e)
        step.tau = read_only(tau)
        return tau

    def _errors(self, q: np.ndarray, v: np.ndarray, sample: Sample) -> TrackingErrors:
        q_d, qd_d, qdd_d = sample
        return TrackingErrors(pin.difference(self.robot.model, q_d, q), v - qd_d, qd_d, qdd_d)

    def _tracking_errors(self, q: np.ndarray, v: np.ndarray, t: float) -> TrackingErrors:
        """The checked tracking errors at ``(q, v, t)``, nothing recorded (for a law's own read-outs)."""
        q, v = self._inputs(q, v, t, True)
        sample = self._sample_trajectory(t)
        self._check_finite(q, v, True, sample)
        return self._errors(q, v, sample)

    def _inertia(self, q: np.ndarray) -> np.ndarray:
        """M(q) ``(nv, nv)`` (symmetrized from CRBA's upper triangle), computed once per call."""
        if self._mass is None:
            pin.crba(self.robot.model, self._data, q)
            self._mass = np.triu(self._data.M) + np.triu(self._data.M, 1).T
        return self._mass

    def _dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M (nv, nv), C(q, v) (nv, nv), g (nv,) from this controller's pin.Data (M: this call's)."""
        model, data = self.robot.model, self._data
        mass = self._inertia(q)
        coriolis = pin.computeCoriolisMatrix(model, data, q, v).copy()
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        return mass, coriolis, gravity

    # ---------------------------------------------------------------- the limits
    def _reference(self, q: np.ndarray, t: float) -> tuple[np.ndarray, float]:
        """The rate limit's reference ``(nv,)`` N m (the last command, or g(q) fresh) and its interval dt, s."""
        command, t_command = self._command, self._t_command
        if command is None:
            reference = pin.computeGeneralizedGravity(self.robot.model, self._data, q).copy()
        else:
            reference = command
        given = t_command is not None and t > t_command
        dt = measured_interval(t, t_command, self._period) if t_command is not None and given else self._period
        return reference, float(dt)

    def _clamp(self, tau: np.ndarray, q: np.ndarray, t: float, delta: np.ndarray) -> int:
        """``tau`` held within the limits in place (:meth:`~.TorqueLimits.clamp`); its status."""
        limits = self._torque_limits
        if limits.rate_limited:
            reference, dt = self._reference(q, t)
        else:
            reference, dt = tau, self._period  # not read without the rate limit
        return limits.clamp(tau, reference, dt, delta)

    def _would_limit(self, tau: np.ndarray, q: np.ndarray, t: float) -> bool:
        """Whether the limits would change ``tau`` at this step (nothing changed or counted)."""
        if not self._torque_limits.active:
            return False
        return bool(self._clamp(tau.copy(), q, t, np.empty_like(tau)))

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        """The state carried across calls: ``[has command, command (nv), its time, stale test, counters, law's]``.

        Dynamic: the last command when something reads it (the rate limit's reference; a law
        that reads it, :attr:`_reads_command`) and the law's own state (:meth:`_law_snapshot`).
        """
        nq, nv = self.robot.nq, self.robot.nv
        command = np.full(nv, np.nan) if self._command is None else self._command
        counters = np.array([self.stale_samples, self.limited_steps, self.implausible_inputs], dtype=float)
        reads = self._reads_command or self._torque_limits.rate_limited
        own = StateSnapshot.of([(float(self._command is not None), False), (command, reads),
                                (optional_time(self._t_command), False), *self._stale.values(nv, nq),
                                (counters, False)])  # fmt: skip
        return join_snapshots([own, self._law_snapshot()])[0]

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed)."""
        nq, nv = self.robot.nq, self.robot.nv
        own_size = 1 + nv + 2 + 1 + nv + nq + 1 + 3
        x = np.asarray(values, dtype=float).ravel()
        x = check_size(x, own_size + self._law_snapshot().size, type(self).__name__)
        self._command = x[1 : 1 + nv].copy() if x[0] != 0.0 else None
        self._t_command = time_of(x[1 + nv], x[2 + nv])
        start = 3 + nv
        self._stale.restore(x[start], x[start + 1 : start + 1 + nv + nq], x[start + 1 + nv + nq], nv)
        self.stale_samples, self.limited_steps, self.implausible_inputs = (int(c) for c in x[own_size - 3 : own_size])
        self._law_restore(x[own_size:])

    _reads_command = False
    """Whether the law reads its last command (the ct-gmo residual does)."""

    def _save_law(self) -> object:
        """A cheap copy of the law's own state, taken before each step (none: a static law)."""
        return None

    def _restore_law(self, saved: object) -> None:
        """Return to :meth:`_save_law`'s copy after a step that raised (none: a static law)."""

    def _law_snapshot(self) -> StateSnapshot:
        """The law's own state across calls (none: a static law)."""
        return StateSnapshot.of([])

    def _law_restore(self, values: np.ndarray) -> None:
        """Set the law's own state from :meth:`_law_snapshot`'s values (none: a static law)."""
        check_size(values, 0, type(self).__name__)

    @abstractmethod
    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        """The law's torque ``(nv,)``, N m, at ``(q, v, t)`` before the limits; ``errors`` of this call."""


def gain_matrix(gain: np.ndarray | float, n: int, name: str, positive: bool = True) -> np.ndarray:
    """A gain as an ``(n, n)`` matrix from a scalar, ``(n,)`` or ``(n, n)``; positive definite (symmetric part)."""
    try:
        arr = as_square_matrix(gain, name, n)
    except NonFiniteError as exc:
        raise ParameterError(f"{name} must be finite") from exc
    if positive and not np.linalg.eigvalsh(0.5 * (arr + arr.T))[0] > 0.0:
        raise ParameterError(f"{name} must be positive definite, got eigenvalues {np.linalg.eigvals(arr)}")
    return arr


def positive_number(name: str, value: float) -> float:
    """``value`` as a positive finite float (rad/s, 1/s, ...), else ParameterError."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(out) and out > 0.0):
        raise ParameterError(f"{name} must be positive and finite, got {out!r}")
    return out
