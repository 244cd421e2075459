"""What both running observers share: the arm and the delay checked, their state's accessors, the two call forms.

:class:`~pbsmc_robot.observers.state.StateObserverRunner` (model-based) and
:class:`~pbsmc_robot.observers.kinematic.KinematicObserverRunner` (model-free) estimate
different states (``(q, p, d)`` and ``(q, v, a)``) from the same readings and the same calls:
a :meth:`reset`, then ``observe(q)`` every period or ``observe(q, t)`` at real timestamps (one
form per run), whose times must not go back. :class:`SampledRunner` holds that part once.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel

_Estimate = tuple[np.ndarray, np.ndarray, np.ndarray]
"""The runner's state: q ``(nq,)`` first, then two ``(nv,)`` vectors of its own kind."""


class SampledRunner:
    """The shared part of a running observer (module docstring); subclasses own their state's meaning.

    Attributes:
        robot: The arm's model.
        period: h, s.
        bandwidth: w_o, rad/s.
        delay_periods: n: a reading is of the sample n periods ago.
    """

    _noun = "observer"
    """How the runner's errors name it."""

    def __init__(self, robot: RobotModel, period: float, bandwidth: float, delay_periods: int) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if isinstance(delay_periods, bool) or not isinstance(delay_periods, numbers.Integral) or delay_periods < 0:
            raise ParameterError(f"delay_periods must be a whole number of periods >= 0, got {delay_periods!r}")
        self.robot: RobotModel = robot
        self.period: float = float(period)
        self.bandwidth: float = float(bandwidth)
        self.delay_periods: int = int(delay_periods)
        self._model: pin.Model = robot.model
        self._data: pin.Data = robot.model.createData()
        self._nq: int = robot.nq
        self._nv: int = robot.nv
        self._base: _Estimate | None = None  # the estimate at the last corrected sample's time
        self._now: _Estimate | None = None
        self._base_index: int = 0
        self._calls: int = 0
        # the timed path (observe with t): None until the first observe of a run decides
        self._timed: bool | None = None
        self._t_last: float = math.nan
        self._base_time: float = math.nan

    def _start_run(self, base: _Estimate) -> None:
        """A run's first state (:meth:`reset`): the base and the present estimate, the calls and times forgotten."""
        self._base = self._now = base
        self._calls = self._base_index = 0
        self._timed = None
        self._t_last = self._base_time = math.nan

    @property
    def started(self) -> bool:
        """Whether :meth:`reset` has given the runner a state."""
        return self._base is not None

    def _state(self) -> _Estimate:
        if self._now is None:
            raise ParameterError(f"the {self._noun} has no state yet: call reset(q0, v0) first")
        return self._now

    @property
    def q_hat(self) -> np.ndarray:
        """The estimated configuration now, ``(nq,)`` (a copy)."""
        return self._state()[0].copy()

    def _require_start(self) -> None:
        """ParameterError before the first :meth:`reset`."""
        if self._base is None:
            raise ParameterError(f"the {self._noun} has no state yet: call reset(q0, v0) first")

    def _call_form(self, t: float | None) -> None:
        """Fix the run's form at its first ``observe`` (with or without ``t``); ParameterError on a mix."""
        timed = t is not None
        if self._timed is None:
            self._timed = timed
        elif self._timed != timed:
            raise ParameterError("observe(q, t) and observe(q) are mixed in one run: give t always or never")

    @staticmethod
    def _timestamp(t_given: float) -> float:
        """``t_given`` as a finite float, s (ParameterError otherwise)."""
        if isinstance(t_given, bool) or not isinstance(t_given, numbers.Real) or not math.isfinite(t_given):
            raise ParameterError(f"t must be a finite number of seconds, got {t_given!r}")
        return float(t_given)

    def _check_forward(self, t: float) -> None:
        """ParameterError when ``t`` is before the previous ``observe``'s."""
        if t < self._t_last:
            raise ParameterError(
                f"time went back: observe at t = {t!r} s after t = {self._t_last!r} s (timestamps must not decrease)"
            )

    def _require_fixed_period(self) -> None:
        """ParameterError when the run is on timestamps: a snapshot covers the fixed-period path."""
        if self._timed:
            raise ParameterError(f"snapshot() covers the fixed-period {self._noun} (observe(q) without t)")
