r"""The faults of a real control loop: what a 1 kHz loop on a real arm does to the samples a controller gets.

A :class:`LoopFaults` is a frozen description (picklable, comparable) given to
:func:`~pbsmc_robot.simulation.simulator.simulate` (``faults=...``). It changes only what the
controller is *given* and *when it is called*; the plant keeps being sampled at the control
instants :math:`t_k = k h` (:math:`h = 1/f_c`) and integrated under the torque actually
applied, and the result's arrays keep their meaning (the true state, the applied torque):

* **Clock jitter** (``clock_jitter`` j, a fraction of h): the timestamp handed to the
  controller at step k is :math:`k h + u_k`, :math:`u_k \sim \mathcal U(-j h, +j h)`, drawn
  once per run from ``seed``. This is the controller's *reading* of the clock; the plant's
  sampling stays at :math:`k h` (the sample is taken on time, its time stamp is off). With a
  sensor delay of d periods the sample handed at step k carries the reading of the step it was
  measured at, k - d (docs/simulation.md, "The time a sample carries").
* **Clock offset** (``clock_offset``, s): added to every timestamp handed to the controller
  (e.g. ``1.7e9`` for epoch seconds). The controller samples its trajectory at those times,
  so the trajectory must accept them (wrap it: ``lambda t: traj(t - offset)``). At
  :math:`1.7 \times 10^9` s a double resolves :math:`2.4 \times 10^{-7}` s: the timestamps
  carry that rounding, as on a real arm's clock.
* **Missed cycles** (``missed_cycle_every`` N): every N-th control call (steps
  :math:`k = N-1, 2N-1, \dots`) is skipped: the controller is not called and the previous
  torque is held, so it acts for two periods. 0: never.
* **Dropouts** (``dropouts``, ``(start s, cycles)`` pairs): from the first control instant at
  or after ``start``, for ``cycles`` steps, the controller is called with the same stale
  measurement (q, and v or p) as the sample before the dropout, while its time advances.
* **Velocity spikes** (``velocity_spikes``, ``(time s, joint, rad/s)`` triples): at the first
  control instant at or after ``time`` the measured velocity of ``joint`` (velocity index)
  gets that many rad/s added, for that one sample (with momentum feedback the momentum gets
  :math:`M(q)\,\delta v`).

:func:`real_loop_faults` is the preset of the campaign's "real loop" scenario. A fault is
applied after the noise and the sensor (:mod:`pbsmc_robot.simulation.sensors`): the sensor
keeps measuring every period, a dropout or a skipped call only changes what reaches the
controller. :meth:`LoopFaults.schedule` gives the per-step plan of one run (docs/simulation.md,
"Loop faults").
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from pbsmc_robot.exceptions import ParameterError

REAL_LOOP_JITTER = 0.1
"""Clock jitter of :func:`real_loop_faults`: +-10% of the control period."""
REAL_LOOP_MISSED_CYCLE_EVERY = 200
"""One control call in this many is missed in :func:`real_loop_faults`."""
REAL_LOOP_DROPOUT_CYCLES = 5
"""Length of the dropout of :func:`real_loop_faults`, control periods."""
REAL_LOOP_DROPOUT_AT = 0.4
"""Start of the dropout of :func:`real_loop_faults`, as a fraction of the run."""
REAL_LOOP_SPIKE = 100.0
"""The one-sample velocity spike of :func:`real_loop_faults`, rad/s."""
REAL_LOOP_SPIKE_AT = 0.7
"""Time of the velocity spike of :func:`real_loop_faults`, as a fraction of the run."""

_TIME_EPS = 1e-9  # an event exactly at a control instant (up to rounding) falls on it


def _real(value: object, name: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ParameterError(f"{name} must be {what}, got {value!r}")
    return float(value)


def _integer(value: object, name: str, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{name} must be {what}, got {value!r}")
    return int(value)


def _events(value: Any, name: str, size: int, layout: str) -> list[tuple]:
    try:
        items = [tuple(item) for item in value]
    except TypeError as exc:
        raise ParameterError(f"{name} must be a sequence of {layout} tuples, got {value!r}") from exc
    for item in items:
        if len(item) != size:
            raise ParameterError(f"each entry of {name} must be a {layout} tuple, got {item!r}")
    return items


@dataclass(frozen=True, kw_only=True)
class LoopFaults:
    """What a real control loop does to the samples its controller gets (module docstring).

    Keyword-only; the defaults are a perfect loop (:attr:`is_none`). Lists are stored as tuples.

    Attributes:
        clock_jitter: Jitter j of the controller's clock reading, a fraction of the control
            period h, ``0 <= j < 0.5`` (so the timestamps keep increasing): the controller gets
            ``k h + u``, ``u ~ uniform(-j h, +j h)``; the plant is still sampled at ``k h``.
        clock_offset: Added to every timestamp handed to the controller, s (e.g. 1.7e9 for
            epoch seconds); the controller's trajectory is then sampled at those times and
            must accept them.
        missed_cycle_every: N: every N-th control call (steps N-1, 2N-1, ...) is skipped and
            the previous torque held for two periods; 0 = never, else ``N >= 2``.
        dropouts: ``(start, cycles)`` pairs, s and control periods: from the first control
            instant at or after ``start`` (> 0), ``cycles`` (>= 1) steps get the stale
            measurement of the sample before, while their time advances.
        velocity_spikes: ``(time, joint, value)`` triples, s, velocity index, rad/s: the
            measured velocity of ``joint`` at the first control instant at or after ``time``
            (>= 0) gets ``value`` added, for that sample only.
        seed: Seed of the jitter's generator (independent of the noise's seed of ``simulate``).

    Raises:
        ParameterError: A jitter outside [0, 0.5), a non-finite offset, a missed-cycle period
            of 1 or below 0, a dropout that does not start after t = 0 or lasts no cycle, a
            spike at a negative time, on a negative joint or non-finite.
    """

    clock_jitter: float = 0.0
    clock_offset: float = 0.0
    missed_cycle_every: int = 0
    dropouts: Sequence[tuple[float, int]] = ()
    velocity_spikes: Sequence[tuple[float, int, float]] = ()
    seed: int | None = 0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        jitter = _real(self.clock_jitter, "clock_jitter", "a fraction of the control period in [0, 0.5)")
        if not 0.0 <= jitter < 0.5:
            raise ParameterError(
                f"clock_jitter must be in [0, 0.5) (a fraction of the control period; 0.1 is +-10%), got {jitter!r}"
            )
        set_(self, "clock_jitter", jitter)
        set_(self, "clock_offset", _real(self.clock_offset, "clock_offset", "a finite number of seconds"))
        every = _integer(self.missed_cycle_every, "missed_cycle_every", "0 (never) or an integer >= 2")
        if every < 0 or every == 1:
            raise ParameterError(
                f"missed_cycle_every must be 0 (never) or an integer >= 2 (1 would skip every call), got {every!r}"
            )
        set_(self, "missed_cycle_every", every)
        dropouts = []
        for start, cycles in _events(self.dropouts, "dropouts", 2, "(start s, cycles)"):
            t0 = _real(start, "a dropout's start", "a finite time in s")
            if not t0 > 0.0:
                raise ParameterError(f"a dropout must start after t = 0 (it repeats the sample before), got {t0!r} s")
            n = _integer(cycles, "a dropout's cycles", "a whole number of control periods >= 1")
            if n < 1:
                raise ParameterError(f"a dropout must last at least 1 control period, got {n!r}")
            dropouts.append((t0, n))
        set_(self, "dropouts", tuple(dropouts))
        spikes = []
        for time, joint, value in _events(self.velocity_spikes, "velocity_spikes", 3, "(time s, joint, rad/s)"):
            t1 = _real(time, "a velocity spike's time", "a finite time in s")
            if not t1 >= 0.0:
                raise ParameterError(f"a velocity spike's time must be >= 0, got {t1!r} s")
            j = _integer(joint, "a velocity spike's joint", "a joint (velocity) index >= 0")
            if j < 0:
                raise ParameterError(f"a velocity spike's joint must be a velocity index >= 0, got {j!r}")
            spikes.append((t1, j, _real(value, "a velocity spike's value", "a finite number of rad/s")))
        set_(self, "velocity_spikes", tuple(spikes))
        if self.seed is not None:
            seed = _integer(self.seed, "seed", "a non-negative integer or None")
            if seed < 0:
                raise ParameterError(f"seed must be a non-negative integer or None, got {seed!r}")
            set_(self, "seed", seed)

    @property
    def is_none(self) -> bool:
        """True when nothing is changed: no jitter, no offset, no missed cycle, no dropout, no spike."""
        return (
            self.clock_jitter == 0.0
            and self.clock_offset == 0.0
            and self.missed_cycle_every == 0
            and not self.dropouts
            and not self.velocity_spikes
        )

    def schedule(self, n_samples: int, dt: float, nv: int) -> FaultSchedule:
        """The per-step plan of one run of ``n_samples`` control instants ``k dt`` on an arm of ``nv`` joints.

        Raises:
            ParameterError: A dropout or a spike after the last control instant, or a spike on
                a joint the arm does not have.
        """
        if not (dt > 0.0 and math.isfinite(dt)) or n_samples < 1:
            raise ParameterError(f"a schedule needs dt > 0 and at least one sample, got dt={dt!r}, n={n_samples!r}")
        last = (n_samples - 1) * dt
        times = np.arange(n_samples) * dt
        if self.clock_jitter > 0.0:
            rng = np.random.default_rng(self.seed)
            times = times + rng.uniform(-self.clock_jitter * dt, self.clock_jitter * dt, n_samples)
        if self.clock_offset != 0.0:
            times = times + self.clock_offset
        skipped = np.zeros(n_samples, dtype=bool)
        if self.missed_cycle_every:
            skipped[self.missed_cycle_every - 1 :: self.missed_cycle_every] = True
        stale = np.zeros(n_samples, dtype=bool)
        for start, cycles in self.dropouts:
            k0 = _step_at(start, dt)
            if k0 > n_samples - 1:
                raise ParameterError(
                    f"a dropout starts at t = {start:g} s, after the last control instant of the run ({last:g} s)"
                )
            stale[k0 : k0 + cycles] = True
        spikes: dict[int, np.ndarray] = {}
        for time, joint, value in self.velocity_spikes:
            if joint >= nv:
                raise ParameterError(
                    f"a velocity spike on joint {joint}, but the arm has {nv} joints (velocity indices 0..{nv - 1})"
                )
            k = _step_at(time, dt)
            if k > n_samples - 1:
                raise ParameterError(
                    f"a velocity spike at t = {time:g} s, after the last control instant of the run ({last:g} s)"
                )
            spikes.setdefault(k, np.zeros(nv))[joint] += value
        for arr in (times, skipped, stale, *spikes.values()):
            arr.setflags(write=False)
        return FaultSchedule(times=times, skipped=skipped, stale=stale, spikes=MappingProxyType(spikes))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the fields."""
        return {
            "clock_jitter": self.clock_jitter,
            "clock_offset": self.clock_offset,
            "missed_cycle_every": self.missed_cycle_every,
            "dropouts": [list(d) for d in self.dropouts],
            "velocity_spikes": [list(s) for s in self.velocity_spikes],
            "seed": self.seed,
        }


def _step_at(time: float, dt: float) -> int:
    """The first control instant ``k dt`` at or after ``time`` (up to rounding)."""
    return max(0, math.ceil(time / dt - _TIME_EPS))


@dataclass(frozen=True)
class FaultSchedule:
    """The per-step plan of one run (:meth:`LoopFaults.schedule`); read-only arrays of ``n`` steps.

    Attributes:
        times: Timestamp handed to the controller at each step ``(n,)``, s: ``k dt``, plus the
            jitter and the offset.
        skipped: Steps whose control call is skipped (the previous torque held) ``(n,)``.
        stale: Steps of a dropout: the controller gets the measurement of the last step before it ``(n,)``.
        spikes: Step -> velocity added to that step's measurement ``(nv,)``, rad/s.
    """

    times: np.ndarray
    skipped: np.ndarray
    stale: np.ndarray
    spikes: Mapping[int, np.ndarray]

    @property
    def skipped_count(self) -> int:
        """How many control calls are skipped."""
        return int(np.count_nonzero(self.skipped))


def real_loop_faults(duration: float, spike_joint: int = 0, seed: int | None = 0) -> LoopFaults:
    """The faults of a real 1 kHz loop over a run of ``duration`` s (the campaign's "real loop").

    Clock jitter +-10% of the period (:data:`REAL_LOOP_JITTER`), one control call in 200 missed
    (:data:`REAL_LOOP_MISSED_CYCLE_EVERY`), one dropout of 5 periods at 40% of the run, one
    one-sample spike of +100 rad/s on ``spike_joint`` at 70% of the run; no clock offset.

    Args:
        duration: The run's length, s (> 0).
        spike_joint: Velocity index of the spiked joint.
        seed: Seed of the jitter.

    Raises:
        ParameterError: A duration that is not positive and finite.
    """
    length = _real(duration, "duration", "a positive number of seconds")
    if not length > 0.0:
        raise ParameterError(f"duration must be a positive number of seconds, got {duration!r}")
    return LoopFaults(
        clock_jitter=REAL_LOOP_JITTER,
        missed_cycle_every=REAL_LOOP_MISSED_CYCLE_EVERY,
        dropouts=((REAL_LOOP_DROPOUT_AT * length, REAL_LOOP_DROPOUT_CYCLES),),
        velocity_spikes=((REAL_LOOP_SPIKE_AT * length, spike_joint, REAL_LOOP_SPIKE),),
        seed=seed,
    )


def as_loop_faults(value: object) -> LoopFaults | None:
    """``value`` if it is a :class:`LoopFaults` or None; None for a loop without faults (:attr:`LoopFaults.is_none`).

    Raises:
        ParameterError: Anything else.
    """
    if value is None:
        return None
    if not isinstance(value, LoopFaults):
        raise ParameterError(f"faults must be a LoopFaults or None, got {type(value).__name__}")
    return None if value.is_none else value
