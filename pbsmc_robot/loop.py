"""A fixed-rate control loop: a controller called against a user's ``read_state`` / ``write_torque`` pair.

:class:`ControlLoop` is what a user's 1 kHz loop does, with the faults of a real arm handled by
documented policies (``docs/deployment.md``):

* **Schedule.** Cycle ``k`` is due at the absolute deadline ``t0 + k * period`` of a monotonic
  clock (``time.monotonic`` by default), so a late wake-up does not shift the cycles after it.
  A deadline that has already passed when a cycle ends is skipped and counted as *missed*: the
  loop never runs catch-up bursts on old samples.
* **Samples.** ``read_state()`` returns ``(q, v, t)`` or ``(q, v, t, seq)``, ``t`` the sample's own
  timestamp (s): the time it was measured. The controller is called through the latency rule
  (:class:`~pbsmc_robot.observers.prediction.LatencyRule`, ``latency_policy`` and ``delay_periods``): as
  ``compute_from_velocity(q, v, t)`` (``"sample"``), or on the state predicted over the latency
  ``L = delay_periods * period`` at ``t + L`` (``"predict"``), the simulator's rule. A sample is
  *fresh* when ``t`` is greater than the last fresh sample's (and, with a ``seq``, ``seq`` differs
  from the last fresh sample's); otherwise it is *stale* and the controller is not called.
* **Faults.** Stale data: the :class:`StalePolicy` (hold the last torque, or ramp to the safe
  torque), then a safe stop after ``max_stale_cycles``. A :class:`~pbsmc_robot.exceptions.PbsmcError`
  from the controller: the last torque is held for that cycle, and more than
  ``max_consecutive_errors`` in a row stop the loop. The watchdog: no fresh sample for
  ``watchdog_timeout`` seconds stops the loop. Any other exception (from the controller,
  ``read_state`` or ``write_torque``): a safe stop, then the exception is re-raised.
* **Safe stop.** Every stop, including the normal end, writes the :class:`SafeTorque` once, and it
  is the last torque written: ``g(q)`` at the last accepted configuration (computed with the
  loop's own ``pin.Data``) or zero.

The cycle does no allocation-heavy work: besides the user's callbacks and the controller, it
reads the clock a few times, compares timestamps and copies ``q`` into a buffer (about 5 us in
CPython). Before the clock starts, ``warm_up`` calls the controller once and resets it, so the first
call's loading of compiled kernels is not the first cycle's overrun.

* **Observer** (optional, ``observer=``, docs/observer.md "In your own loop"): every fresh sample's q
  goes through a running :class:`~pbsmc_robot.observers.estimator.ObserverRunner` at the present
  ``t + L`` (its estimate is of the present), reset from the run's first fresh sample (q and v), and
  the controller is called as ``compute(q_hat, p_hat, t + L)`` (``"predict"``) or on the estimate at
  the sample's time, ``compute(q_s, p_s, t)`` (``"sample"``), the simulator's route with an
  observer. The observer is told every
  torque the loop wrote (after its hold, ramp and error policies): ``command`` after a fresh
  sample, ``command_stale`` after a stale one, which is predicted over and never corrected again.

A run's state and steps are a :class:`_Run`; the policies and the report (:class:`SafeTorque`, :class:`StalePolicy`,
:class:`LoopStopReason`, :class:`LoopReport`) are defined in :mod:`pbsmc_robot.loop_records`.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import ParameterError, PbsmcError
from pbsmc_robot.loop_records import (
    LATE_FRACTION,
    STALE_WINDOW,
    FaultPolicy,
    LoopMeasurement,
    LoopReport,
    LoopStopReason,
    SafeTorque,
    StalePolicy,
)
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.estimator import Observer, ObserverRunner
from pbsmc_robot.observers.prediction import LatencyRule
from pbsmc_robot.observers.state import as_observer

ReadState = Callable[[], Sequence[Any]]
"""``read_state() -> (q (nq,), v (nv,), t)`` or ``(q, v, t, seq)``: the latest sample, without blocking."""

WriteTorque = Callable[[np.ndarray], None]
"""``write_torque(tau (nv,))``, N m. The loop never modifies an array after passing it (it may be kept)."""


class ControlLoop:
    """Calls a controller at a fixed rate against a ``read_state`` / ``write_torque`` pair.

    Args:
        controller: Anything with ``compute_from_velocity(q, v, t) -> tau (nv,)``, a ``robot``
            (:class:`~pbsmc_robot.model.RobotModel`) and a ``period`` (s), e.g. a
            :class:`~pbsmc_robot.controllers.pbsmc.PBSMCController`: the loop runs at the controller's
            period (the controller owns it). Its ``reset()``, when it has one, is called at the start
            of every run. Not thread-safe: nothing else may call the controller (or use its robot's
            ``pin.Data``) while the loop runs.
        read_state: ``() -> (q, v, t)`` or ``(q, v, t, seq)``: the latest sample, without blocking
            (the watchdog cannot interrupt a call that blocks). ``t`` is the sample's timestamp, s,
            in any time base: the time the arm measured it (libfranka's ``RobotState::time``,
            ur_rtde's ``getTimestamp()``, docs/deployment.md), not the host's clock when it
            arrived; the controller is called with it, or with ``t + L`` under ``"predict"`` (the
            implicit law advances its disturbance estimate only when ``t`` moves by one period).
            ``seq``, if given, is a sample counter.
        write_torque: ``(tau (nv,)) -> None``, N m.
        faults: The stale-data, error and watchdog policies (:class:`FaultPolicy`); default the library's.
        measurement: The sample's delay, the latency policy and an observer (:class:`LoopMeasurement`);
            default no delay, the default policy, no observer.
        warm_up: Before the first deadline, call the controller once on a sample (its torque is not
            written) and reset it, when the controller has ``reset()``. The first call of a
            controller loads its compiled kernels (about 40 ms), which would otherwise be the first
            cycle's overrun. Default True.
        clock: Monotonic clock, s.
        sleep: ``sleep(seconds)``.

    Raises:
        ParameterError: A controller without ``compute_from_velocity``, ``robot`` or a valid ``period``,
            ``faults`` or ``measurement`` of another type, an unknown policy name, a negative count, a
            non-callable callback, a bad observer (an unknown name, another type, a bandwidth too
            high for the period, a controller without ``compute``), delay or latency policy.

    Example:
        >>> loop = ControlLoop(controller, arm.read_state, arm.write_torque)
        >>> report = loop.run(duration=10.0)
        >>> report.stop_reason, report.summary()
    """

    def __init__(
        self,
        controller: Any,
        read_state: ReadState,
        write_torque: WriteTorque,
        *,
        faults: FaultPolicy | None = None,
        measurement: LoopMeasurement | None = None,
        warm_up: bool = True,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        faults = _record("faults", FaultPolicy() if faults is None else faults, FaultPolicy)
        measurement = _record("measurement", LoopMeasurement() if measurement is None else measurement, LoopMeasurement)
        robot = _controller_arm(controller)
        self.period = _seconds("the controller's period", getattr(controller, "period", None))
        """The loop's period, s: the controller's."""
        for name, func in (
            ("read_state", read_state),
            ("write_torque", write_torque),
            ("clock", clock),
            ("sleep", sleep),
        ):
            if not callable(func):
                raise ParameterError(f"{name} must be callable, got {type(func).__name__}")
        self.controller = controller
        self.read_state = read_state
        self.write_torque = write_torque
        self.clock = clock
        self.sleep = sleep
        self._set_fault_policy(faults)
        if not isinstance(warm_up, bool):
            raise ParameterError(f"warm_up must be True or False, got {warm_up!r}")
        self.warm_up = warm_up
        self.robot: RobotModel = robot
        self._set_measurement(measurement)
        self._model = robot.model
        self._data = robot.model.createData()  # the loop's own: never the robot's shared data
        self._nq, self._nv = robot.nq, robot.nv
        self._q_safe = np.zeros(robot.nq)
        self._have_q = False
        self._stop_requested = False
        self._running = False
        self.last_report: LoopReport | None = None
        """The report of the last run, also set when ``run`` re-raises."""

    def _set_fault_policy(self, faults: FaultPolicy) -> None:
        """The loop's answers to faults (:class:`~pbsmc_robot.loop_records.FaultPolicy`), checked on the period."""
        self.safe_torque = _choice("safe_torque", faults.safe_torque, SafeTorque)
        self.stale_policy = _choice("stale_policy", faults.stale_policy, StalePolicy)
        default_stale = max(1, round(STALE_WINDOW / self.period))
        stale, ramp = faults.max_stale_cycles, faults.ramp_cycles
        self.max_stale_cycles = default_stale if stale is None else _count("max_stale_cycles", stale)
        default_ramp = max(1, self.max_stale_cycles)
        self.ramp_cycles = default_ramp if ramp is None else _count("ramp_cycles", ramp, minimum=1)
        self.max_consecutive_errors = _count("max_consecutive_errors", faults.max_consecutive_errors)
        self.watchdog_timeout = _seconds("watchdog_timeout", faults.watchdog_timeout)
        if self.watchdog_timeout <= self.period:
            raise ParameterError(
                f"watchdog_timeout must exceed the period ({self.period:g} s), got {self.watchdog_timeout:g} s"
            )
        late = faults.late_tolerance
        self.late_tolerance = LATE_FRACTION * self.period if late is None else _seconds("late_tolerance", late, 0.0)

    def _set_measurement(self, measurement: LoopMeasurement) -> None:
        """The observer, the delay and the latency rule (:class:`~pbsmc_robot.loop_records.LoopMeasurement`)."""
        robot, controller = self.robot, self.controller
        self.observer: Observer | None = as_observer(measurement.observer)
        """The observer's description (None: none)."""
        self.delay_periods = _count("delay_periods", measurement.delay_periods)
        self.latency = LatencyRule(robot, measurement.latency_policy, self.delay_periods, self.period)
        """The latency rule (its ``policy`` and ``latency``, s)."""
        self._estimator: ObserverRunner | None = None
        if self.observer is not None:
            if not callable(getattr(controller, "compute", None)):
                raise ParameterError(
                    f"an observer gives (q_hat, p_hat): the controller must have compute(q, p, t), "
                    f"got {type(controller).__name__}"
                )
            self._estimator = self.observer.start(robot, self.period, self.delay_periods)

    # ---------------------------------------------------------------- public
    @property
    def estimator(self) -> ObserverRunner | None:
        """The running estimator (None without ``observer=``): ``q_hat``, ``p_hat``, ``v_hat`` (the eso's ``d_hat``).

        Reset at every run's first fresh sample; between cycles its estimate (``q_hat``, ...) is of
        the last fresh sample's ``t + L`` (``L = delay_periods * period``), and its
        ``sample_estimate`` of that sample's ``t``. Read it from ``write_torque`` or after a run, in
        the loop's thread.
        """
        return self._estimator

    def stop(self) -> None:
        """Ask a running loop to stop safely at its next cycle (reason ``stopped``); callable from any thread."""
        self._stop_requested = True

    def run(self, duration: float | None = None, cycles: int | None = None) -> LoopReport:
        """Run the loop until ``duration`` seconds or ``cycles`` cycles, a :meth:`stop` or a fault.

        ``duration`` runs the deadlines before ``t0 + duration`` (``ceil(duration / period)`` of them,
        run or missed); ``cycles`` stops after that many cycles have run; with both, whichever comes
        first; with neither, the loop runs until :meth:`stop` or a fault. Every stop writes the safe
        torque once, last.

        Args:
            duration: Run time, s, or None.
            cycles: Number of cycles, or None.

        Returns:
            The :class:`LoopReport` (also kept as :attr:`last_report`).

        Raises:
            ParameterError: A non-positive duration or cycle count.
            PbsmcError: ``run`` called while the loop is already running.
            BaseException: Any exception other than a controller's
                :class:`~pbsmc_robot.exceptions.PbsmcError` (from the controller, ``read_state``,
                ``write_torque``, the clock or ``sleep``, or a ``KeyboardInterrupt``), re-raised after
                the safe stop, with :attr:`last_report` set (reason ``exception``). A failure of the
                safe stop's own write is raised too (chained to the exception that stopped the loop).
        """
        end_k = math.inf if duration is None else math.ceil(_seconds("duration", duration) / self.period - 1e-9)
        max_cycles = math.inf if cycles is None else _count("cycles", cycles, minimum=1)
        if self._running:
            raise PbsmcError("ControlLoop.run is already running (one run at a time)")
        self._running = True
        try:
            return self._run(end_k, max_cycles)
        finally:
            self._running = False

    def _run(self, end_k: float, max_cycles: float) -> LoopReport:
        """Run the cycles (:class:`_Run`), then the safe stop, which writes the safe torque once, last."""
        self._stop_requested = False
        self._have_q = False
        run = _Run(self, end_k, max_cycles)
        failure: BaseException | None = None
        try:
            run.start()
            reason = run.cycles()
        except BaseException as exc:
            reason = LoopStopReason.EXCEPTION
            failure = exc
        safe: np.ndarray | None = None  # the safe stop
        write_failure: BaseException | None = None
        try:
            safe = self._safe_at(run.q)
            run.write_torque(safe)
        except BaseException as exc:
            write_failure = exc
            safe = None
        report = run.report(reason, failure, safe)
        self.last_report = report
        if write_failure is not None:
            raise write_failure from failure
        if failure is not None:
            raise failure
        return report

    def _safe_at(self, q: Any) -> np.ndarray:
        """The safe torque (a new array) at the last accepted q, else at ``q`` when it is a valid configuration.

        With no valid configuration ever read, the gravity torque cannot be formed and zero is returned.
        """
        if self.safe_torque == SafeTorque.ZERO:
            return np.zeros(self._nv)
        if self._have_q:
            q_use = self._q_safe
        else:
            try:
                q_use = np.asarray(q, dtype=float)
            except (TypeError, ValueError):
                return np.zeros(self._nv)
            if q_use.shape != (self._nq,) or not np.all(np.isfinite(q_use)):
                return np.zeros(self._nv)
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, q_use), dtype=float)

    def __repr__(self) -> str:
        return (
            f"ControlLoop(robot={self.robot.name!r}, period={self.period:g}, safe_torque={str(self.safe_torque)!r}, "
            f"stale_policy={str(self.stale_policy)!r}, max_stale_cycles={self.max_stale_cycles}, "
            f"ramp_cycles={self.ramp_cycles}, max_consecutive_errors={self.max_consecutive_errors}, "
            f"watchdog_timeout={self.watchdog_timeout:g}, observer={self.observer!r}, "
            f"delay_periods={self.delay_periods}, latency_policy={self.latency.policy!r})"
        )


class _Run:
    """One run of a :class:`ControlLoop`: its schedule, the counts of its report, the last sample and torque.

    Each of :meth:`cycles` is: :meth:`wait` for the deadline, :meth:`read` the sample, check it is
    :meth:`fresh`, :meth:`compute` the controller's torque or take the :meth:`stale_torque`,
    :meth:`write` it, :meth:`account` for the time. Times in s (the loop's clock), torques N m.
    """

    def __init__(self, loop: ControlLoop, end_k: float, max_cycles: float) -> None:
        self.loop = loop
        self.end_k, self.max_cycles = end_k, max_cycles
        self.reset = getattr(loop.controller, "reset", None)
        self.clock, self.sleep = loop.clock, loop.sleep
        self.read_state, self.write_torque = loop.read_state, loop.write_torque
        self.controller_compute = loop.controller.compute_from_velocity
        self.period, self.late_tolerance, self.watchdog = loop.period, loop.late_tolerance, loop.watchdog_timeout
        self.max_stale, self.max_errors = loop.max_stale_cycles, loop.max_consecutive_errors
        self.ramp, self.ramp_cycles = loop.stale_policy == StalePolicy.RAMP, loop.ramp_cycles
        self.q_safe = loop._q_safe
        self.n_cycles = self.missed = self.overruns = self.late = self.stale = self.errors = 0
        self.worst_work = self.total_work = self.worst_late = 0.0
        self.first_error: str | None = None
        self.k = self.error_run = self.stale_run = 0
        self.last_t, self.last_seq = -math.inf, None
        self.last_tau: np.ndarray | None = None
        self.tau: Any = None
        self.ramp_from = self.ramp_to = np.zeros(loop._nv)
        self.q: Any = None
        self.t0 = self.last_fresh = math.nan
        self.estimator = loop._estimator
        self.observed = False  # this cycle's sample went through the observer (a command is due)
        self.estimating = False  # the observer was reset from this run's first fresh sample
        self.rule = loop.latency
        if self.estimator is not None:
            self.controller_compute = self.compute_observed
            self.controller_momentum = loop.controller.compute
        elif not self.rule.is_identity:
            self.controller_velocity = loop.controller.compute_from_velocity
            self.controller_compute = self.compute_predicted

    def compute_predicted(self, q: Any, v: Any, t: Any) -> Any:
        """The controller on the sample predicted over the latency (:meth:`LatencyRule.velocity_sample`)."""
        return self.controller_velocity(*self.rule.velocity_sample(q, v, t))

    def compute_observed(self, q: Any, v: Any, t: Any) -> Any:
        """The controller on the observer's estimate (:meth:`LatencyRule.observed`).

        The observer is reset at the run's first sample and reads each sample at the present
        ``t + L`` (its reading is of ``L`` before).
        """
        estimator = self.estimator
        assert estimator is not None
        if not self.estimating:
            estimator.reset(q, v)
            self.estimating = True
        rule = self.rule
        estimator.observe(q, rule.applied_time(t))
        self.observed = True
        return self.controller_momentum(*rule.observed(estimator, t))

    def start(self) -> None:
        """Warm the controller up on one sample and reset it (when it has ``reset()``); start the clock."""
        if callable(self.reset):
            if self.loop.warm_up:
                self.q, v, t, _ = _unpack(self.read_state())
                try:
                    self.controller_compute(self.q, v, t)
                except PbsmcError:
                    pass  # the loop meets the same sample's fault in its first cycle
            self.reset()
        self.estimating = self.observed = False  # the warm-up's estimate is not the run's
        self.t0 = self.last_fresh = self.clock()

    def cycles(self) -> LoopStopReason:
        """Run cycles until ``duration`` or ``cycles``, a :meth:`ControlLoop.stop` or a fault; why they ended."""
        loop = self.loop
        while self.n_cycles < self.max_cycles and self.k < self.end_k:
            if loop._stop_requested:
                return LoopStopReason.STOPPED
            now = self.wait()
            q, v, t, seq = self.read()
            reason = self.compute(q, v, t) if self.fresh(t, seq) else self.stale_torque(q)
            if reason is not None:
                return reason
            self.write()
            self.account(now)
        return LoopStopReason.COMPLETED

    def wait(self) -> float:
        """Sleep until cycle ``k``'s deadline, count the wake-up's lateness and the cycle; the wake-up time."""
        deadline = self.t0 + self.k * self.period
        now = self.clock()
        if now < deadline:
            self.sleep(deadline - now)
            now = self.clock()
        lateness = now - deadline
        if lateness > self.late_tolerance:
            self.late += 1
        if lateness > self.worst_late:
            self.worst_late = lateness
        self.n_cycles += 1
        return now

    def read(self) -> tuple[Any, Any, Any, Any]:
        """The sample ``(q, v, t, seq)`` (``seq`` None for a 3-tuple); ``q`` is kept for the safe torque."""
        sample = self.read_state()
        if len(sample) == 3:
            q, v, t = sample
            seq = None
        else:
            q, v, t, seq = _unpack(sample)
        self.q = q
        return q, v, t, seq

    def fresh(self, t: Any, seq: Any) -> bool:
        """Whether a sample at ``t`` (with ``seq``) is fresh; if so it becomes the last fresh sample."""
        if t > self.last_t and (seq is None or seq != self.last_seq):
            self.last_t, self.last_seq = t, seq
            self.last_fresh = self.clock()
            self.stale_run = 0
            return True
        return False

    def compute(self, q: Any, v: Any, t: Any) -> LoopStopReason | None:
        """:attr:`tau` from the controller; on its :class:`PbsmcError` the last torque, or a stop past the limit."""
        try:
            tau = self.controller_compute(q, v, t)
        except PbsmcError as exc:
            self.errors += 1
            self.error_run += 1
            if self.first_error is None:
                self.first_error = f"{type(exc).__name__}: {exc}"
            if self.error_run > self.max_errors:
                return LoopStopReason.CONTROLLER_ERRORS
            self.tau = self.last_tau if self.last_tau is not None else self.loop._safe_at(q)
        else:
            self.tau = tau
            self.error_run = 0
            self.q_safe[:] = q
            self.loop._have_q = True
        return None

    def stale_torque(self, q: Any) -> LoopStopReason | None:
        """:attr:`tau` for a stale sample by the stale policy, or a stop (watchdog, too many stale in a row)."""
        self.stale += 1
        self.stale_run += 1
        if self.clock() - self.last_fresh > self.watchdog:
            return LoopStopReason.WATCHDOG
        if self.stale_run > self.max_stale:
            return LoopStopReason.STALE_DATA
        if self.last_tau is None:
            self.last_tau = self.loop._safe_at(q)
        if self.ramp:
            if self.stale_run == 1:
                self.ramp_from, self.ramp_to = self.last_tau, self.loop._safe_at(q)
            self.tau = self.ramp_from + min(self.stale_run / self.ramp_cycles, 1.0) * (self.ramp_to - self.ramp_from)
        else:
            self.tau = self.last_tau
        return None

    def write(self) -> None:
        """Write :attr:`tau`; it becomes the last torque, and the observer's input (what the arm got)."""
        self.write_torque(self.tau)
        self.last_tau = self.tau
        estimator = self.estimator
        if estimator is not None and self.estimating:
            if self.observed:
                estimator.command(self.tau)
            else:  # a stale sample, or one the observer refused: predicted over, not corrected
                estimator.command_stale(self.tau)
            self.observed = False

    def account(self, now: float) -> None:
        """Count the work since the wake-up ``now`` (worst, total, overrun); skip the deadlines already past."""
        done = self.clock()
        work = done - now
        self.total_work += work
        if work > self.worst_work:
            self.worst_work = work
        if work > self.period:
            self.overruns += 1
        self.k += 1
        if done >= self.t0 + self.k * self.period:  # deadlines already past: skip them
            k_next = math.floor((done - self.t0) / self.period) + 1
            self.missed += int(min(k_next, self.end_k)) - self.k if self.k < self.end_k else 0
            self.k = k_next

    def report(self, reason: LoopStopReason, failure: BaseException | None, safe: np.ndarray | None) -> LoopReport:
        """The run's :class:`LoopReport`, once the safe torque ``safe`` (None: its write failed) is written."""
        return LoopReport(
            stop_reason=reason,
            period=self.period,
            cycles=self.n_cycles,
            missed=self.missed,
            overruns=self.overruns,
            late=self.late,
            stale=self.stale,
            controller_errors=self.errors,
            first_error=self.first_error,
            exception=failure,
            worst_cycle_time=self.worst_work,
            mean_cycle_time=self.total_work / self.n_cycles if self.n_cycles else 0.0,
            worst_lateness=self.worst_late,
            wall_time=0.0 if math.isnan(self.t0) else self.clock() - self.t0,
            safe_torque=None if safe is None else safe.copy(),
            late_tolerance=self.late_tolerance,
        )


def _unpack(sample: Sequence[Any]) -> tuple[Any, Any, Any, Any]:
    """``(q, v, t, seq)`` from a sample of ``read_state`` (``seq`` None for a 3-tuple), else :class:`ParameterError`."""
    if len(sample) == 3:
        q, v, t = sample
        return q, v, t, None
    if len(sample) == 4:
        q, v, t, seq = sample
        return q, v, t, seq
    raise ParameterError(f"read_state must return (q, v, t) or (q, v, t, seq), got {len(sample)} values")


def _seconds(name: str, value: Any, minimum: float | None = None) -> float:
    """A positive (or ``>= minimum``) finite number of seconds, else :class:`ParameterError`."""
    ok_type = isinstance(value, numbers.Real) and not isinstance(value, bool)
    number = float(value) if ok_type else math.nan
    valid = math.isfinite(number) and (number > 0.0 if minimum is None else number >= minimum)
    if not valid:
        bound = "positive" if minimum is None else f">= {minimum:g}"
        raise ParameterError(f"{name} must be a {bound}, finite number of seconds, got {value!r}")
    return number


def _controller_arm(controller: Any) -> RobotModel:
    """The arm of a controller the loop can drive (``compute_from_velocity`` and a ``robot``), or ParameterError."""
    compute = getattr(controller, "compute_from_velocity", None)
    if not callable(compute):
        raise ParameterError(
            f"controller must have a method compute_from_velocity(q, v, t), got {type(controller).__name__}"
        )
    robot = getattr(controller, "robot", None)
    if not isinstance(robot, RobotModel):
        raise ParameterError(f"controller.robot must be a RobotModel, got {type(robot).__name__}")
    return robot


def _record(name: str, value: Any, kind: type) -> Any:
    """``value`` if it is a ``kind``, else :class:`ParameterError` naming the type expected."""
    if not isinstance(value, kind):
        raise ParameterError(f"{name} must be a {kind.__name__} or None, got {type(value).__name__}")
    return value


def _count(name: str, value: Any, minimum: int = 0) -> int:
    """A whole number ``>= minimum``, else :class:`ParameterError`."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or int(value) < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _choice(name: str, value: Any, kind: type[SafeTorque] | type[StalePolicy]) -> Any:
    """The member of ``kind`` named ``value``, else :class:`ParameterError` listing the names."""
    names = [member.value for member in kind]
    if isinstance(value, str) and value in names:
        return kind(value)
    raise ParameterError(f"{name} must be one of {names}, got {value!r}")
