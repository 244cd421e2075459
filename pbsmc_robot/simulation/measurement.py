r"""The measurement chain: what the controller is given of the plant's true state, and when.

A :class:`Measurement` is a frozen description (picklable, comparable) of the whole chain, given
to ``simulate(..., measurement=...)``. Its stages run
in this order every control period (:meth:`MeasurementRunner.read`), the order of a real arm:

1. **Feedback**: the true ``(q, p)`` (``"momentum"``, the paper's state feedback, p from the
   plant's inertia) or ``(q, v)`` (``"velocity"``, the default with a sensor: encoders; the
   controller forms p with its own model, through ``compute_from_velocity``).
2. **Noise**: Gaussian, on q in the tangent space (``pin.integrate``) and on p or v, drawn from the
   run's generator (``Measurement(seed=...)``), q's draw first.
3. **Sensor** (:mod:`~pbsmc_robot.simulation.sensors`): encoder grid, velocity source, delay.
4. **Loop faults** (:mod:`~pbsmc_robot.simulation.faults`): the controller's clock reading,
   skipped calls, stale samples of a dropout, one-sample velocity spikes.
5. **Observer** (optional, :mod:`pbsmc_robot.observers`, docs/observer.md): an estimate of the
   present ``(q, p)`` from the measured q (the sensor's delay predicted over), the first sample's
   velocity (its initial state) and the torque commanded (:meth:`MeasurementRunner.commanded`,
   called after every control call). With an observer the controller gets ``(q_hat, p_hat)``
   through ``compute`` (momentum feedback), whatever the sensor measures.
6. **Latency** (:class:`~pbsmc_robot.observers.prediction.LatencyRule`, ``latency_policy``): the sample
   carries its measurement time :math:`t_s` (the clock reading of the step it was measured at,
   :math:`d` periods before the call with a sensor delay of :math:`d`; before the run's first
   :math:`d` steps the sensor repeats the first measurement, stamped :math:`t_0 - (d - k) h` as if
   it had been running with the arm held); ``"sample"`` gives the controller the sample at
   :math:`t_s`, ``"predict"`` the state predicted over :math:`L = d h` at :math:`t_s + L`
   (kinematically, or the observer's estimate of the present).

Why one object for the chain rather than stages composed by the caller: the order is physics
(noise is on the true state before the encoder grid, faults act on what the sensor delivers), and
the checks are between stages (a sensor measures v, so no momentum feedback; ``noise_p`` needs
momentum feedback); one value keeps both in one place and stays a picklable record of a scenario.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.estimator import Observer, ObserverRunner
from pbsmc_robot.observers.prediction import LatencyRule, latency_policy
from pbsmc_robot.observers.state import as_observer
from pbsmc_robot.simulation.faults import FaultSchedule, LoopFaults, as_loop_faults
from pbsmc_robot.simulation.sensors import Sensor, SensorRunner, as_sensor

FEEDBACKS = ("momentum", "velocity")
"""What the controller is given besides q: the plant's momentum p, or its velocity v."""

Noise = float | Sequence[float] | np.ndarray
"""A noise level: a number or one per joint ``(nv,)`` (stored as a float or a tuple of floats)."""


def _noise_value(value: object, name: str) -> float | tuple[Any, ...]:
    """A noise level as a float or (nested) tuple of floats, so that a Measurement compares and hashes."""
    arr = np.asarray(value, dtype=float)
    if not (np.all(arr >= 0.0) and np.all(np.isfinite(arr))):
        raise ParameterError(f"{name} must be finite and >= 0, got {arr.tolist()}")
    listed = arr.tolist()
    return tuple(listed) if isinstance(listed, list) else float(listed)


@dataclass(frozen=True, kw_only=True)
class Measurement:
    """What the controller measures (module docstring): feedback, noise, sensor, loop faults, observer.

    Keyword-only; the defaults are the exact state with momentum feedback and a perfect loop.

    Attributes:
        sensor: A :class:`~pbsmc_robot.simulation.sensors.Sensor` or a preset name (stored as the
            model); default the ideal sensor (exact q and v, no delay).
        feedback: ``"momentum"`` or ``"velocity"`` (:data:`FEEDBACKS`); default ``"momentum"``
            with the ideal sensor, ``"velocity"`` with another (stored resolved).
        noise_q: Standard deviation of the noise on q (tangent), rad; a number or ``(nv,)``.
        noise_p: Of the noise on p, N m s (momentum feedback only).
        noise_v: Of the noise on v, rad/s (velocity feedback only).
        seed: Seed of the run's generator of the noise (``numpy.random.default_rng(seed)``).
        faults: The faults of a real loop (:class:`~pbsmc_robot.simulation.faults.LoopFaults`); None or a
            :attr:`~pbsmc_robot.simulation.faults.LoopFaults.is_none` value: a perfect loop (stored as None).
        observer: A :class:`~pbsmc_robot.observers.state.StateObserver` or
            :class:`~pbsmc_robot.observers.kinematic.KinematicObserver` (an
            :class:`~pbsmc_robot.observers.estimator.Observer`), a name of
            :data:`~pbsmc_robot.observers.state.OBSERVERS` (stored as the description; ``"none"``: None) or
            None (default: the controller gets the measurement itself). With one, ``feedback`` is
            what the sensor stage gives the observer and the controller gets ``(q_hat, p_hat)``.
        latency_policy: One of :data:`~pbsmc_robot.observers.prediction.LATENCY_POLICIES`: the sample at its
            own time (``"sample"``) or predicted over the sensor's delay (``"predict"``); None (stored
            resolved): :data:`~pbsmc_robot.observers.prediction.DEFAULT_LATENCY_POLICY`.

    Raises:
        ParameterError: An unknown sensor preset or feedback, a sensor with momentum feedback, a
            negative or non-finite noise, ``noise_v`` with momentum or ``noise_p`` with velocity
            feedback, faults that are not a LoopFaults, an unknown observer name or another type,
            an unknown latency policy.
    """

    sensor: Sensor | str | None = None
    feedback: str | None = None
    noise_q: Noise = 0.0
    noise_p: Noise = 0.0
    noise_v: Noise = 0.0
    seed: int | None = 0
    faults: LoopFaults | None = None
    observer: Observer | str | None = None
    latency_policy: str | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "latency_policy", latency_policy(self.latency_policy))
        set_(self, "faults", as_loop_faults(self.faults))
        set_(self, "observer", as_observer(self.observer))
        sensor = as_sensor(self.sensor)
        set_(self, "sensor", sensor)
        feedback = self.feedback
        if feedback is None:
            feedback = "momentum" if sensor.is_ideal else "velocity"
        if feedback not in FEEDBACKS:
            raise ParameterError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
        if not sensor.is_ideal and feedback != "velocity":
            raise ParameterError("a sensor measures (q, v): use feedback='velocity' (the default with a sensor)")
        set_(self, "feedback", feedback)
        for name in ("noise_q", "noise_p", "noise_v"):
            set_(self, name, _noise_value(getattr(self, name), name))
        if feedback == "momentum" and np.any(np.asarray(self.noise_v) > 0.0):
            raise ParameterError("noise_v applies to feedback='velocity'; with momentum feedback use noise_p")
        if feedback == "velocity" and np.any(np.asarray(self.noise_p) > 0.0):
            raise ParameterError("noise_p applies to feedback='momentum'; with velocity feedback use noise_v")

    @property
    def sensor_model(self) -> Sensor:
        """The sensor as a :class:`~pbsmc_robot.simulation.sensors.Sensor` (never a name after construction)."""
        assert isinstance(self.sensor, Sensor)
        return self.sensor

    @property
    def momentum_feedback(self) -> bool:
        """Whether the controller is given p (``compute``) rather than v (``compute_from_velocity``).

        True with momentum feedback, and with an observer (its estimate ``p_hat``).
        """
        return self.feedback == "momentum" or self.observer is not None

    @property
    def state_observer(self) -> Observer | None:
        """The observer as an :class:`~pbsmc_robot.observers.estimator.Observer` (never a name after construction)."""
        assert self.observer is None or isinstance(self.observer, Observer)
        return self.observer

    def start(
        self, robot: RobotModel, momentum_of: Any, dt: float, n_samples: int, rng: np.random.Generator
    ) -> MeasurementRunner:
        """The chain of one run (:class:`MeasurementRunner`).

        Args:
            robot: The controller's arm (the noise on q is integrated on it; the sensor reads its joints).
            momentum_of: The plant's ``momentum(q, v)`` (a spike enters p through the plant's inertia).
            dt: Control period, s.
            n_samples: Control instants of the run.
            rng: The run's generator of the noise.

        Raises:
            DimensionError: A per-joint noise of the wrong length.
            ParameterError: A sensor meant for another rate, faults that fall after the run or on a
                joint the arm does not have, an observer bandwidth too high for ``dt``.
        """
        return MeasurementRunner(self, robot, momentum_of, dt, n_samples, rng)


class MeasurementRunner:
    """The measurement of one run (:meth:`Measurement.start`): call :meth:`read` once per control instant, in order.

    Attributes:
        measurement: The description.
        faults: The run's loop faults (None: a perfect loop).
        momentum_feedback: Whether ``read`` gives p (else v).
        observer: The run's :class:`~pbsmc_robot.observers.estimator.ObserverRunner` (None: none).
    """

    def __init__(
        self,
        measurement: Measurement,
        robot: RobotModel,
        momentum_of: Any,
        dt: float,
        n_samples: int,
        rng: np.random.Generator,
    ) -> None:
        nv = robot.nv
        self.measurement = measurement
        self.momentum_feedback = measurement.momentum_feedback
        measured_p = measurement.feedback == "momentum"  # what the sensor stage gives (p or v)
        self._measured_p = measured_p
        self.faults = measurement.faults
        self._std_q = _noise(measurement.noise_q, "noise_q", nv)
        std_p = _noise(measurement.noise_p, "noise_p", nv)
        std_v = _noise(measurement.noise_v, "noise_v", nv)
        self._std_x = std_p if measured_p else std_v
        sensor = measurement.sensor_model
        self._meter: SensorRunner | None = None if sensor.is_ideal else sensor.start(robot, dt)
        observer = measurement.state_observer
        self.observer: ObserverRunner | None = (
            None if observer is None else observer.start(robot, dt, sensor.delay_periods)
        )
        plan = None if self.faults is None else self.faults.schedule(n_samples, dt, nv)
        self._delivery = None if plan is None else FaultDelivery(plan, measured_p, momentum_of)
        self._delay = sensor.delay_periods
        self._dt = dt
        self.rule = LatencyRule(robot, measurement.latency_policy, sensor.delay_periods, dt)
        self._rng = rng
        self._model = robot.model
        self._nv = nv

    @property
    def shifts_time(self) -> bool:
        """Whether the controller is called at times other than the steps' ``k h`` (a delay or loop faults)."""
        return self._delay > 0 or self.faults is not None

    def sample_time(self, k: int) -> float:
        """The measurement time of the sample delivered at step k, s, on the controller's clock (module docstring)."""
        j = k - self._delay
        delivery = self._delivery
        if delivery is None:
            return j * self._dt
        times = delivery.times
        return float(times[j]) if j >= 0 else float(times[0]) + j * self._dt

    def read(
        self, k: int, t: float, q: np.ndarray, v: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float, bool]:
        """What the controller gets at step k from the true state: ``(q, p or v, t, called)``.

        ``t`` is the sample's measurement time, or the time it is predicted to (``latency_policy``,
        module docstring, stage 6). ``called`` is False when the loop skips this call (a missed
        cycle): the previous torque is held.
        """
        std_q, std_x = self._std_q, self._std_x
        nv = self._nv
        q_meas = q if std_q is None else pin.integrate(self._model, q, std_q * self._rng.standard_normal(nv))
        x_meas = p if self._measured_p else v
        if std_x is not None:
            x_meas = x_meas + std_x * self._rng.standard_normal(nv)
        if self._meter is not None:
            q_meas, x_meas = self._meter.measure(q_meas, x_meas)
        delivery = self._delivery
        called = True
        t_sample = t if self._delay == 0 and delivery is None else self.sample_time(k)
        if delivery is not None:
            q_meas, x_meas = delivery.deliver(k, q, q_meas, x_meas)
            called = not delivery.skipped[k]
        q_meas, x_meas, t_call = controller_sample(self.rule, self.observer, self._measured_p, k == 0, q_meas,
                                                   x_meas, t_sample)  # fmt: skip
        return q_meas, x_meas, t_call, called

    def commanded(self, k: int, tau: np.ndarray) -> None:
        """The torque commanded at step k (held over a skipped or failed call): the observer's input."""
        if self.observer is not None:
            self.observer.command(tau)


def controller_sample(
    rule: LatencyRule,
    observer: ObserverRunner | None,
    momentum: bool,
    first: bool,
    q: np.ndarray,
    x: np.ndarray,
    t_sample: float,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The stage after the sensor: what the controller gets for a sample ``(q, x)`` of time ``t_sample`` (s).

    With an observer: the observer (reset from this sample when ``first``: q and p, or q and v)
    reads q, and ``rule.observed`` gives its estimate and time. Without one: momentum feedback
    (``momentum``: no sensor, so no delay) gives the sample itself; velocity feedback goes through
    ``rule.velocity_sample``. One rule for :meth:`MeasurementRunner.read` and the sampled-loop check's
    loop map (:class:`~pbsmc_robot.simulation.loop_map.SampledLoop`).

    Returns:
        ``(q (nq,), p or v (nv,), t)``, the state and time the controller is called with.
    """
    if observer is not None:
        if first:
            if momentum:
                observer.reset(q, p0=x)
            else:
                observer.reset(q, x)
        observer.observe(q)
        return rule.observed(observer, t_sample)
    if momentum:
        return q, x, t_sample
    return rule.velocity_sample(q, x, t_sample)


class FaultDelivery:
    """What the controller is given under loop faults: stale samples in a dropout, velocity spikes.

    The samples before a dropout are kept (copied) so that a dropout repeats the last one the
    controller got before it (without that sample's spike, which lasts one sample).
    """

    def __init__(self, plan: FaultSchedule, momentum: bool, momentum_of: Any) -> None:
        self.times = plan.times
        self.skipped = plan.skipped
        self.stale = plan.stale
        self.spikes = plan.spikes
        self.momentum = momentum
        self.momentum_of = momentum_of
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    def deliver(self, k: int, q: np.ndarray, q_meas: np.ndarray, x_meas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (q, p or v) given at step k: the measurement, or the stale one, plus a spike."""
        if self.stale[k] and self._last is not None:
            q_meas, x_meas = self._last
        else:
            self._last = (np.array(q_meas, dtype=float), np.array(x_meas, dtype=float))
        spike = self.spikes.get(k)
        if spike is not None:  # in velocity; through the plant's inertia with momentum feedback
            x_meas = x_meas + (self.momentum_of(q, spike) if self.momentum else spike)
        return q_meas, x_meas


def _noise(value: Noise, name: str, nv: int) -> np.ndarray | None:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise DimensionError(name, (nv,), arr.shape)
    return arr if np.any(arr > 0.0) else None
