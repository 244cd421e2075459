"""The records of :class:`~pbsmc_robot.loop.ControlLoop`: its policies and the report of one run.

:class:`SafeTorque` (what a stop writes) and :class:`StalePolicy` (what a stale cycle writes) are
chosen when the loop is built, with the limits of its fault handling, in one :class:`FaultPolicy`;
:class:`LoopMeasurement` is how a sample becomes the controller's input (its delay, the latency
policy, an observer); :class:`LoopReport` says what one ``run`` did and why it stopped
(:class:`LoopStopReason`). All are importable from :mod:`pbsmc_robot.loop` and :mod:`pbsmc_robot`.

Units: s for times, N m (or N) for torques.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pbsmc_robot._enum import TextEnum

if TYPE_CHECKING:
    from pbsmc_robot.observers.estimator import Observer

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


@dataclass(frozen=True, kw_only=True)
class FaultPolicy:
    """How :class:`~pbsmc_robot.loop.ControlLoop` handles stale data, controller errors and stalls (docs/deployment.md).

    Keyword-only; the defaults are the library's. The loop checks the values when it is built
    (the period-dependent defaults and bounds need the controller's period).

    Attributes:
        safe_torque: What a stop writes, :class:`SafeTorque` or its name.
        stale_policy: What a stale cycle writes, :class:`StalePolicy` or its name.
        max_stale_cycles: Stale samples in a row that are handled by ``stale_policy``; the next one
            stops the loop (0: the first stale sample stops it). None: :data:`STALE_WINDOW` (20 ms)
            of cycles, at least 1.
        ramp_cycles: Length of the ``"ramp"``, cycles; None: ``max_stale_cycles`` (at least 1), so
            the ramp reaches the safe torque when the stale limit stops the loop.
        max_consecutive_errors: Controller errors in a row that are ridden through by holding the
            last torque; the next one stops the loop.
        watchdog_timeout: Longest time without a fresh sample, s, on the loop's clock; more stops
            the loop. Must exceed the period.
        late_tolerance: A cycle that wakes up more than this after its deadline is counted late, s;
            None: :data:`LATE_FRACTION` of the period.
    """

    safe_torque: SafeTorque | str = SafeTorque.GRAVITY
    stale_policy: StalePolicy | str = StalePolicy.HOLD
    max_stale_cycles: int | None = None
    ramp_cycles: int | None = None
    max_consecutive_errors: int = MAX_CONSECUTIVE_ERRORS
    watchdog_timeout: float = WATCHDOG_TIMEOUT
    late_tolerance: float | None = None


@dataclass(frozen=True, kw_only=True)
class LoopMeasurement:
    """How :class:`~pbsmc_robot.loop.ControlLoop` turns a sample into the controller's input (docs/observer.md).

    The loop's counterpart of the simulator's :class:`~pbsmc_robot.simulation.measurement.Measurement` latency
    and observer stages; keyword-only, checked when the loop is built.

    Attributes:
        delay_periods: The latency L from a sample's timestamp ``t`` to the time its torque acts
            on the arm, whole periods: a sensor that delivers at ``t + period`` what it measured at
            ``t`` has 1 (the simulator's ``"franka-like"`` and ``"ur-like"`` presets have 1).
            ``"predict"`` predicts over it (kinematically, or the observer with the torques
            written); ``"sample"`` uses it only to align the observer's torques.
        latency_policy: One of :data:`~pbsmc_robot.observers.prediction.LATENCY_POLICIES` (None: the default
            :data:`~pbsmc_robot.observers.prediction.DEFAULT_LATENCY_POLICY`, the simulator's): ``"sample"``
            gives the controller each sample at its own time, ``"predict"`` predicted to ``t + L``
            (:class:`~pbsmc_robot.observers.prediction.LatencyRule`).
        observer: A :class:`~pbsmc_robot.observers.state.StateObserver` or
            :class:`~pbsmc_robot.observers.kinematic.KinematicObserver`, a name of
            :data:`~pbsmc_robot.observers.state.OBSERVERS` (``"eso"``, ``"kinematic"``; ``"none"``: None)
            or None (the controller gets the samples themselves). With one, the controller must
            have ``compute(q, p, t)``: it is called with the observer's ``(q_hat, p_hat)``.
    """

    delay_periods: int = 0
    latency_policy: str | None = None
    observer: Observer | str | None = None


class LoopStopReason(TextEnum):
    """Why :meth:`~pbsmc_robot.loop.ControlLoop.run` stopped; behaves as its value (``"completed"``...).

    * ``completed``: ``duration`` or ``cycles`` reached.
    * ``stopped``: :meth:`~pbsmc_robot.loop.ControlLoop.stop` was called.
    * ``stale data``: more than ``max_stale_cycles`` stale samples in a row.
    * ``watchdog``: no fresh sample for more than ``watchdog_timeout`` seconds.
    * ``controller errors``: more than ``max_consecutive_errors`` controller errors
      (:class:`~pbsmc_robot.exceptions.PbsmcError`) in a row.
    * ``exception``: any other exception (from the controller, ``read_state``, ``write_torque``,
      the clock, or a ``KeyboardInterrupt``); :meth:`~pbsmc_robot.loop.ControlLoop.run` re-raises it
      after the safe stop.
    """

    COMPLETED = "completed"
    STOPPED = "stopped"
    STALE_DATA = "stale data"
    WATCHDOG = "watchdog"
    CONTROLLER_ERRORS = "controller errors"
    EXCEPTION = "exception"


@dataclass(frozen=True)
class LoopReport:
    """What one :meth:`~pbsmc_robot.loop.ControlLoop.run` did.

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
