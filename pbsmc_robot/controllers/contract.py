r"""The one base every controller subclasses: the contract from ``(q, p or v, t)`` to a torque.

:class:`ControllerBase` owns what every law shares, so that every law (PBSMC, KPES, the
baselines, a new one) behaves the same around its torque:

* ``compute(q, p, t)`` and ``compute_from_velocity(q, v, t)``: torque ``(nv,)``, N m;
* the input checks: q ``(nq,)``, p or v ``(nv,)``, finite, t finite, and the trajectory's three
  samples ``(q_d (nq,), qd_d (nv,), qdd_d (nv,))``;
* the limits (:class:`~pbsmc_robot.limits.bundle.Limits`): the torque and rate limits by the one rule
  :func:`~pbsmc_robot.kernels.limits.clamp_torque`, the input guard (``"raise"``: the call fails
  and the controller is unchanged; ``"warn"``: warned once per controller, each step counted;
  ``"off"``), stale-sample holding (:mod:`pbsmc_robot.limits.stale`);
* the counters ``stale_samples``, ``implausible_inputs``, ``limited_steps``;
* all or nothing: a call that raises leaves the controller exactly as it was before it
  (``snapshot()`` identical, :mod:`pbsmc_robot.state_vector`).

Two subclasses implement the law: :class:`~pbsmc_robot.controllers.base.TrackingController`
(PBSMC and KPES, whose compiled kernel applies the guard and the limits inside the step by the
same rule) and :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw` (the baselines, and the one
to subclass for a new law written in numpy: only its ``_torque`` is abstract).
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod

import numpy as np

from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.discretization import positive_seconds
from pbsmc_robot.exceptions import (
    DimensionError,
    ImplausibleInputError,
    ImplausibleInputWarning,
    NonFiniteError,
    ParameterError,
)
from pbsmc_robot.limits.bundle import Limits, as_limits
from pbsmc_robot.limits.guard import InputGuard
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import Trajectory

Sample = tuple[np.ndarray, np.ndarray, np.ndarray]
"""A trajectory sample ``(q_d (nq,), qd_d (nv,), qdd_d (nv,))``."""

_as_float = np.asarray
"""``np.asarray(x, float)`` with the dtype positional: 70 ns against 250 ns as a keyword (measured, numpy 2)."""


class ControllerBase(ABC):
    """The shared contract of every controller (module docstring).

    Args:
        robot: The arm (its model is the controller's model of the plant).
        trajectory: ``t -> (q_d (nq,), qd_d (nv,), qdd_d (nv,))``.
        period: Control period h, s: the interval the simulator and a real loop call the controller at.
        limits: The torque and rate limits, the input guard and stale holding
            (:class:`~pbsmc_robot.limits.bundle.Limits`); None: no limit, the default guard, stale samples held.

    Raises:
        ParameterError: A robot that is not a RobotModel, a trajectory that is not callable, a bad period or limits.
    """

    def __init__(self, robot: RobotModel, trajectory: Trajectory, *, period: float, limits: Limits | None) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if not callable(trajectory):
            raise ParameterError("trajectory must be callable: t -> (q_d, qd_d, qdd_d)")
        self.robot = robot
        self.trajectory = trajectory
        self._period = positive_seconds("period", period)
        self._shape_q = (robot.nq,)
        self._shape_v = (robot.nv,)
        self._set_limits(as_limits(limits))
        self.stale_samples = 0
        """Calls whose sample repeated the previous one bit for bit while moving (held, ``hold_stale``)."""
        self.implausible_inputs = 0
        """Steps whose measured state broke the input guard (``"warn"`` policy; ``"raise"`` fails them)."""
        self.limited_steps = 0
        """Steps whose torque the torque or rate limit changed."""

    def _set_limits(self, limits: Limits) -> None:
        """Resolve ``limits`` on the arm: the torque and rate limits, the guard's bounds, the stale test."""
        robot = self.robot
        self._limits = limits
        self._torque_limits = limits.torque_limits(robot.nv)
        self._bounds = limits.input_guard.bounds(robot)
        self._stale = limits.stale_hold(robot.nv)

    # ---------------------------------------------------------------- properties
    @property
    def period(self) -> float:
        """Control period h, s: the interval the simulator and a real loop call the controller at."""
        return self._period

    @property
    def limits(self) -> Limits:
        """The :class:`~pbsmc_robot.limits.bundle.Limits` the controller holds its command and inputs to."""
        return self._limits

    @property
    def torque_limit(self) -> np.ndarray | None:
        """Torque limit ``(nv,)`` (N m) the commanded torque never exceeds, or None."""
        return self._torque_limits.torque

    @property
    def torque_rate_limit(self) -> np.ndarray | None:
        """Torque-rate limit ``(nv,)`` (N m/s) between consecutive commands, or None."""
        return self._torque_limits.rate

    @property
    def input_guard(self) -> InputGuard:
        """The :class:`~pbsmc_robot.limits.guard.InputGuard` of the measured state."""
        return self._limits.input_guard

    @property
    @abstractmethod
    def last_step(self) -> ControlStep:
        """Read-only views of the last control step's quantities."""

    # ---------------------------------------------------------------- public
    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` (N m) at configuration q, momentum p (``p = M v``), time t (s).

        Raises:
            DimensionError: q not ``(nq,)``, p not ``(nv,)``, or a trajectory sample of wrong shape.
            NonFiniteError: NaN or inf in the inputs or the trajectory's sample.
            ImplausibleInputError: The input guard's ``"raise"`` policy and a state beyond its bounds.
            SingularInertiaError: M(q) not positive definite.
        """
        return self._step(q, p, t, False).copy()

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` from joint velocities v (rad/s) instead of momenta (the same errors)."""
        return self._step(q, v, t, True).copy()

    def reset(self) -> None:
        """Forget the previous step: a fresh start (the rate limit's next reference is g(q))."""
        self._stale.reset()
        self._reset_law()

    # ---------------------------------------------------------------- for the subclasses
    @abstractmethod
    def _step(self, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool) -> np.ndarray:
        """The torque of one call (the workspace's array; :meth:`compute` copies it)."""

    @abstractmethod
    def _reset_law(self) -> None:
        """Forget the law's own state across calls (:meth:`reset`)."""

    def _inputs(self, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool) -> tuple[np.ndarray, np.ndarray]:
        """Q and x as float arrays of the arm's shapes, t finite (DimensionError, NonFiniteError for t).

        The finiteness of q and x is the subclass's to test (the compiled law tests it in its kernel).
        """
        q = _as_float(q, float)
        x = _as_float(x, float)
        if q.shape != self._shape_q:
            raise DimensionError("q", self._shape_q, q.shape)
        if x.shape != self._shape_v:
            raise DimensionError("v" if velocity_given else "p", self._shape_v, x.shape)
        if not math.isfinite(t):
            raise NonFiniteError("t", [0])
        return q, x

    def _sample_trajectory(self, t: float) -> Sample:
        """The trajectory at t as three float arrays of the arm's shapes (ParameterError, DimensionError)."""
        try:
            q_d, qd_d, qdd_d = self.trajectory(t)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"a trajectory must return (q_d, qd_d, qdd_d): {exc}") from exc
        q_d = _as_float(q_d, float)
        qd_d = _as_float(qd_d, float)
        qdd_d = _as_float(qdd_d, float)
        if q_d.shape != self._shape_q or qd_d.shape != self._shape_v or qdd_d.shape != self._shape_v:
            for name, arr, shape in (
                ("trajectory q_d", q_d, self._shape_q),
                ("trajectory qd_d", qd_d, self._shape_v),
                ("trajectory qdd_d", qdd_d, self._shape_v),
            ):
                if arr.shape != shape:
                    raise DimensionError(name, shape, arr.shape)
        return q_d, qd_d, qdd_d

    @staticmethod
    def _check_finite(q: np.ndarray, x: np.ndarray, velocity_given: bool, sample: Sample) -> None:
        """NonFiniteError naming the first of q, p or v and the trajectory's samples that holds a NaN or inf."""
        inputs = [("q", q), ("v" if velocity_given else "p", x)]
        inputs += list(zip(("trajectory q_d", "trajectory qd_d", "trajectory qdd_d"), sample, strict=True))
        for name, arr in inputs:
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr)))

    def _implausible(self, error: ImplausibleInputError, t: float, stacklevel: int) -> None:
        """The guard's one rule: raise ``error`` (``"raise"``), or count and warn once per controller (``"warn"``)."""
        if self.input_guard.policy == "raise":
            raise error
        self.implausible_inputs += 1
        if self.implausible_inputs == 1:
            warnings.warn(
                f"{error} at t = {t:.6g}; the torque was computed from it ({self.input_guard!r}). Warned once per "
                "controller; the count is in controller.implausible_inputs",
                ImplausibleInputWarning,
                stacklevel=stacklevel + 1,
            )

    def _limits_repr(self) -> str:
        """``, limits=Limits(...)`` when the limits are not the default, else empty."""
        text = repr(self._limits)
        return "" if text == "Limits()" else f", limits={text}"
