"""A fixed-rate control loop: a controller called against a user's ``read_state`` / ``write_torque`` pair.

:class:`ControlLoop` is what a user's 1 kHz loop does, with the faults of a real arm handled by
documented policies (``docs/deployment.md``):

* **Schedule.** Cycle ``k`` is due at the absolute deadline ``t0 + k * period`` of a monotonic
  clock (``time.monotonic`` by default), so a late wake-up does not shift the cycles after it.
  A deadline that has already passed when a cycle ends is skipped and counted as *missed*: the
  loop never runs catch-up bursts on old samples.
* **Samples.** ``read_state()`` returns ``(q, v, t)`` or ``(q, v, t, seq)``, ``t`` the sample's own
  timestamp (s); the controller is called as ``compute_from_velocity(q, v, t)``. A sample is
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
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot._enum import TextEnum
from pbsmc_robot.exceptions import ParameterError, PbsmcError
from pbsmc_robot.model import RobotModel

ReadState = Callable[[], Sequence[Any]]
"""``read_state() -> (q (nq,), v (nv,), t)`` or ``(q, v, t, seq)``: the latest sample, without blocking."""

WriteTorque = Callable[[np.ndarray], None]
"""``write_torque(tau (nv,))``, N m. The loop never modifies an array after passing it (it may be kept)."""

STALE_WINDOW = 0.02
"""Default stale window, s: ``max_stale_cycles`` defaults to this many seconds of cycles (20 at 1 kHz)."""

WATCHDOG_TIMEOUT = 0.05
"""Default ``watchdog_timeout``, s: 2.5 times the default stale window, so that on a loop that keeps
its rate the stale-cycle limit acts first and the watchdog catches the loops that stall."""

LATE_FRACTION = 0.25
"""Default ``late_tolerance`` as a fraction of the period (250 us at 1 kHz)."""

MAX_CONSECUTIVE_ERRORS = 3
"""Default ``max_consecutive_errors``: a one-off implausible sample is ridden through, a persistent
fault (NaN from an encoder, a singular inertia) stops the loop on its fourth cycle."""


class SafeTorque(TextEnum):
    """The torque a safe stop writes; behaves as its value (``"gravity"``, ``"zero"``).

    ``GRAVITY`` (the default): ``g(q)`` at the last accepted configuration, so an arm whose drives
    apply the commanded torque as is holds its pose while the brakes engage or an operator steps in,
    instead of falling. ``ZERO``: for arms whose drives add gravity compensation themselves (``g(q)``
    would be counted twice), or horizontal arms.
    """

    GRAVITY = "gravity"
    ZERO = "zero"


class StalePolicy(TextEnum):
    """What the loop writes on a stale sample; behaves as its value (``"hold"``, ``"ramp"``).

    ``HOLD`` (the default): the last torque written again; right for the brief dropouts of a
    field bus (one or two lost packets), when the torque of a millisecond ago is still the right one.
    ``RAMP``: at the ``j``-th stale cycle in a row, ``tau_last + min(j / ramp_cycles, 1) (tau_safe -
    tau_last)``, linear from the torque written before the stretch to the safe torque at the last
    accepted ``q``; the safe stop then writes the torque the ramp ended on, without a step.
    """

    HOLD = "hold"
    RAMP = "ramp"


class LoopStopReason(TextEnum):
    """Why :meth:`ControlLoop.run` stopped; behaves as its value (``"completed"``...).

    * ``completed``: ``duration`` or ``cycles`` reached.
    * ``stopped``: :meth:`ControlLoop.stop` was called.
    * ``stale data``: more than ``max_stale_cycles`` stale samples in a row.
    * ``watchdog``: no fresh sample for more than ``watchdog_timeout`` seconds.
    * ``controller errors``: more than ``max_consecutive_errors`` controller errors
      (:class:`~pbsmc_robot.exceptions.PbsmcError`) in a row.
    * ``exception``: any other exception (from the controller, ``read_state``, ``write_torque``,
      the clock, or a ``KeyboardInterrupt``); :meth:`ControlLoop.run` re-raises it after the safe stop.
    """

    COMPLETED = "completed"
    STOPPED = "stopped"
    STALE_DATA = "stale data"
    WATCHDOG = "watchdog"
    CONTROLLER_ERRORS = "controller errors"
    EXCEPTION = "exception"


@dataclass(frozen=True)
class LoopReport:
    """What one :meth:`ControlLoop.run` did.

    Attributes:
        stop_reason: Why the loop stopped.
        period: Loop period, s.
        cycles: Cycles run (each called ``read_state`` once), including the one that stopped the loop.
        missed: Deadlines skipped because they had passed when a cycle ended. ``cycles + missed`` is
            the number of deadlines the loop went through (``ceil(duration / period)`` when a run of
            ``duration`` completes).
        overruns: Cycles whose work (wake-up to end of ``write_torque``) took longer than the period.
        late: Cycles that woke up more than ``late_tolerance`` after their deadline.
        stale: Cycles whose sample was stale (the controller was not called).
        controller_errors: Controller calls that raised a :class:`~pbsmc_robot.exceptions.PbsmcError`.
        first_error: ``"TypeName: message"`` of the first controller error, or None.
        exception: The exception that stopped the loop (reason ``exception``; re-raised by ``run``), or
            None.
        worst_cycle_time: Longest cycle work, s.
        mean_cycle_time: Mean cycle work, s.
        worst_lateness: Largest wake-up delay after a deadline, s.
        wall_time: From the start of the run to the end of the safe stop, s (the loop's clock).
        safe_torque: The safe torque written at the stop, ``(nv,)`` N m (a copy), or None when
            writing it failed (then ``run`` raises).
        late_tolerance: The tolerance ``late`` was counted against, s.
    """

    stop_reason: LoopStopReason
    period: float
    cycles: int
    missed: int
    overruns: int
    late: int
    stale: int
    controller_errors: int
    first_error: str | None
    exception: BaseException | None = field(compare=False)
    worst_cycle_time: float
    mean_cycle_time: float
    worst_lateness: float
    wall_time: float
    safe_torque: np.ndarray | None = field(compare=False)
    late_tolerance: float

    @property
    def ok(self) -> bool:
        """True when the run completed (``duration`` or ``cycles`` reached)."""
        return self.stop_reason == LoopStopReason.COMPLETED

    def summary(self) -> str:
        """One line with the counts, the worst times in microseconds and the stop reason."""
        error = f", first error: {self.first_error}" if self.first_error else ""
        return (
            f"{self.stop_reason}: {self.cycles} cycles, {self.missed} missed, {self.overruns} overruns, "
            f"{self.late} late, {self.stale} stale, {self.controller_errors} controller errors; worst cycle "
            f"{self.worst_cycle_time * 1e6:.0f} us (mean {self.mean_cycle_time * 1e6:.0f} us), worst lateness "
            f"{self.worst_lateness * 1e6:.0f} us, wall time {self.wall_time:.3f} s{error}"
        )


class ControlLoop:
    """Calls a controller at a fixed rate against a ``read_state`` / ``write_torque`` pair.

    Args:
        controller: Anything with ``compute_from_velocity(q, v, t) -> tau (nv,)`` and a ``robot``
            (:class:`~pbsmc_robot.model.RobotModel`), e.g. a
            :class:`~pbsmc_robot.controllers.PBSMCController`. A controller with a ``period``
            attribute (the implicit law) must have the loop's period. Its ``reset()``, when it has
            one, is called at the start of every run. Not thread-safe: nothing else may call the
            controller (or use its robot's ``pin.Data``) while the loop runs.
        read_state: ``() -> (q, v, t)`` or ``(q, v, t, seq)``: the latest sample, without blocking
            (the watchdog cannot interrupt a call that blocks). ``t`` is the sample's timestamp, s,
            in any time base; the controller is called with it (the implicit law advances its
            disturbance estimate only when ``t`` moves by one period, so use the arm's own sample
            time, not the host's clock). ``seq``, if given, is a sample counter.
        write_torque: ``(tau (nv,)) -> None``, N m.
        period: Loop period, s (1e-3 for 1 kHz).
        clock: Monotonic clock, s.
        sleep: ``sleep(seconds)``.
        safe_torque: What a stop writes, :class:`SafeTorque` or its name; default ``"gravity"``.
        stale_policy: What a stale cycle writes, :class:`StalePolicy` or its name; default ``"hold"``.
        max_stale_cycles: Stale samples in a row that are handled by ``stale_policy``; the next one stops
            the loop (0: the first stale sample stops it). Default: :data:`STALE_WINDOW` (20 ms) of
            cycles, at least 1.
        ramp_cycles: Length of the ``"ramp"``, cycles; default ``max_stale_cycles`` (at least 1), so
            the ramp reaches the safe torque when the stale limit stops the loop.
        max_consecutive_errors: Controller errors in a row that are ridden through by holding the
            last torque; the next one stops the loop. Default :data:`MAX_CONSECUTIVE_ERRORS`.
        watchdog_timeout: Longest time without a fresh sample, s, on the loop's clock; more stops
            the loop. Must exceed the period. Default :data:`WATCHDOG_TIMEOUT`.
        late_tolerance: A cycle that wakes up more than this after its deadline is counted late, s;
            default :data:`LATE_FRACTION` of the period.
        warm_up: Before the first deadline, call the controller once on a sample (its torque is not
            written) and reset it, when the controller has ``reset()``. The first call of a
            controller loads its compiled kernels (about 40 ms), which would otherwise be the first
            cycle's overrun. Default True.

    Raises:
        ParameterError: A bad period, an unknown policy name, a negative count, a non-callable
            callback, a controller without ``compute_from_velocity`` or ``robot``, or a controller
            period different from the loop's.

    Example:
        >>> loop = ControlLoop(controller, arm.read_state, arm.write_torque, 1e-3)
        >>> report = loop.run(duration=10.0)
        >>> report.stop_reason, report.summary()
    """

    def __init__(
        self,
        controller: Any,
        read_state: ReadState,
        write_torque: WriteTorque,
        period: float,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        safe_torque: SafeTorque | str = SafeTorque.GRAVITY,
        stale_policy: StalePolicy | str = StalePolicy.HOLD,
        max_stale_cycles: int | None = None,
        ramp_cycles: int | None = None,
        max_consecutive_errors: int = MAX_CONSECUTIVE_ERRORS,
        watchdog_timeout: float = WATCHDOG_TIMEOUT,
        late_tolerance: float | None = None,
        warm_up: bool = True,
    ) -> None:
        self.period = _seconds("period", period)
        compute = getattr(controller, "compute_from_velocity", None)
        if not callable(compute):
            raise ParameterError(
                f"controller must have a method compute_from_velocity(q, v, t), got {type(controller).__name__}"
            )
        robot = getattr(controller, "robot", None)
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"controller.robot must be a RobotModel, got {type(robot).__name__}")
        controller_period = getattr(controller, "period", None)
        if controller_period is not None and abs(float(controller_period) - self.period) > 1e-9 * self.period:
            raise ParameterError(
                f"the controller is built for a period of {float(controller_period):g} s, the loop's period is "
                f"{self.period:g} s; build the controller with period={self.period:g}"
            )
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
        self.safe_torque = _choice("safe_torque", safe_torque, SafeTorque)
        self.stale_policy = _choice("stale_policy", stale_policy, StalePolicy)
        default_stale = max(1, round(STALE_WINDOW / self.period))
        self.max_stale_cycles = (
            default_stale if max_stale_cycles is None else _count("max_stale_cycles", max_stale_cycles)
        )
        default_ramp = max(1, self.max_stale_cycles)
        self.ramp_cycles = default_ramp if ramp_cycles is None else _count("ramp_cycles", ramp_cycles, minimum=1)
        self.max_consecutive_errors = _count("max_consecutive_errors", max_consecutive_errors)
        self.watchdog_timeout = _seconds("watchdog_timeout", watchdog_timeout)
        if self.watchdog_timeout <= self.period:
            raise ParameterError(
                f"watchdog_timeout must exceed the period ({self.period:g} s), got {self.watchdog_timeout:g} s"
            )
        if not isinstance(warm_up, bool):
            raise ParameterError(f"warm_up must be True or False, got {warm_up!r}")
        self.warm_up = warm_up
        self.late_tolerance = (
            LATE_FRACTION * self.period if late_tolerance is None else _seconds("late_tolerance", late_tolerance, 0.0)
        )
        self.robot: RobotModel = robot
        self._model = robot.model
        self._data = robot.model.createData()  # the loop's own: never the robot's shared data
        self._nq, self._nv = robot.nq, robot.nv
        self._q_safe = np.zeros(robot.nq)
        self._have_q = False
        self._stop_requested = False
        self._running = False
        self.last_report: LoopReport | None = None
        """The report of the last run, also set when ``run`` re-raises."""

    # ---------------------------------------------------------------- public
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

    # --------------------------------------------------------------- internal
    def _run(self, end_k: float, max_cycles: float) -> LoopReport:
        self._stop_requested = False
        self._have_q = False
        reset = getattr(self.controller, "reset", None)
        clock, sleep, read, write = self.clock, self.sleep, self.read_state, self.write_torque
        compute = self.controller.compute_from_velocity
        period, late_tolerance, watchdog = self.period, self.late_tolerance, self.watchdog_timeout
        max_stale, max_errors = self.max_stale_cycles, self.max_consecutive_errors
        ramp = self.stale_policy == StalePolicy.RAMP
        ramp_cycles = self.ramp_cycles
        q_safe = self._q_safe

        n_cycles = missed = overruns = late = stale = errors = 0
        worst_work = total_work = worst_late = 0.0
        first_error: str | None = None
        error_run = stale_run = 0
        last_t = -math.inf
        last_seq: Any = None
        last_tau: np.ndarray | None = None
        ramp_from = ramp_to = np.zeros(self._nv)
        q: Any = None
        reason = LoopStopReason.COMPLETED
        failure: BaseException | None = None
        k = 0
        t0 = last_fresh = math.nan
        try:
            if callable(reset):
                if self.warm_up:
                    q, v, t, _ = _unpack(read())
                    try:
                        compute(q, v, t)
                    except PbsmcError:
                        pass  # the loop meets the same sample's fault in its first cycle
                reset()
            t0 = clock()
            last_fresh = t0
            while True:
                if n_cycles >= max_cycles or k >= end_k:
                    break
                if self._stop_requested:
                    reason = LoopStopReason.STOPPED
                    break
                deadline = t0 + k * period
                now = clock()
                if now < deadline:
                    sleep(deadline - now)
                    now = clock()
                lateness = now - deadline
                if lateness > late_tolerance:
                    late += 1
                if lateness > worst_late:
                    worst_late = lateness
                n_cycles += 1

                sample = read()
                if len(sample) == 3:
                    q, v, t = sample
                    seq = None
                else:
                    q, v, t, seq = _unpack(sample)
                if t > last_t and (seq is None or seq != last_seq):
                    last_t, last_seq = t, seq
                    last_fresh = clock()
                    stale_run = 0
                    try:
                        tau = compute(q, v, t)
                    except PbsmcError as exc:
                        errors += 1
                        error_run += 1
                        if first_error is None:
                            first_error = f"{type(exc).__name__}: {exc}"
                        if error_run > max_errors:
                            reason = LoopStopReason.CONTROLLER_ERRORS
                            break
                        tau = last_tau if last_tau is not None else self._safe_at(q)
                    else:
                        error_run = 0
                        q_safe[:] = q
                        self._have_q = True
                else:
                    stale += 1
                    stale_run += 1
                    if clock() - last_fresh > watchdog:
                        reason = LoopStopReason.WATCHDOG
                        break
                    if stale_run > max_stale:
                        reason = LoopStopReason.STALE_DATA
                        break
                    if last_tau is None:
                        last_tau = self._safe_at(q)
                    if ramp:
                        if stale_run == 1:
                            ramp_from, ramp_to = last_tau, self._safe_at(q)
                        tau = ramp_from + min(stale_run / ramp_cycles, 1.0) * (ramp_to - ramp_from)
                    else:
                        tau = last_tau
                write(tau)
                last_tau = tau

                done = clock()
                work = done - now
                total_work += work
                if work > worst_work:
                    worst_work = work
                if work > period:
                    overruns += 1
                k += 1
                if done >= t0 + k * period:  # deadlines already past: skip them
                    k_next = math.floor((done - t0) / period) + 1
                    missed += int(min(k_next, end_k)) - k if k < end_k else 0
                    k = k_next
        except BaseException as exc:
            reason = LoopStopReason.EXCEPTION
            failure = exc

        safe: np.ndarray | None = None
        write_failure: BaseException | None = None
        try:
            safe = self._safe_at(q)
            write(safe)
        except BaseException as exc:
            write_failure = exc
            safe = None
        report = LoopReport(
            stop_reason=reason,
            period=period,
            cycles=n_cycles,
            missed=missed,
            overruns=overruns,
            late=late,
            stale=stale,
            controller_errors=errors,
            first_error=first_error,
            exception=failure,
            worst_cycle_time=worst_work,
            mean_cycle_time=total_work / n_cycles if n_cycles else 0.0,
            worst_lateness=worst_late,
            wall_time=0.0 if math.isnan(t0) else clock() - t0,
            safe_torque=None if safe is None else safe.copy(),
            late_tolerance=late_tolerance,
        )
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
            f"watchdog_timeout={self.watchdog_timeout:g})"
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
