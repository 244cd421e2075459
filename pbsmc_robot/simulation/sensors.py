r"""Joint sensor models: encoder quantization of q, the velocity source, a measurement delay.

A :class:`Sensor` is a frozen description (picklable, comparable); :meth:`Sensor.start`
makes the :class:`SensorRunner` of one run, which turns the plant's true state into what a real
arm's controller reads, once per control period :math:`\Delta t`:

1. **Encoders.** Each revolute (or helical) joint angle is rounded to the grid of
   :math:`N` counts per revolution, :math:`q_m = s\,\mathrm{round}(q / s)`,
   :math:`s = 2\pi / N` (``numpy.round``: exact half counts go to the even count); a
   continuous joint (Pinocchio's :math:`(\cos\theta, \sin\theta)`) has its angle
   :math:`\theta = \mathrm{atan2}(\sin, \cos)` rounded and :math:`(\cos, \sin)` rebuilt;
   a prismatic joint is rounded to ``counts_per_metre`` (exact when it is None).
2. **Velocity.** ``"exact"``: the plant's v. ``"difference"``: the backward difference
   of the *quantized* samples, :math:`d_k = (q_{m,k} \ominus q_{m,k-1}) / \Delta t`
   (``pin.difference``, so continuous joints wrap). ``"filtered"``: that difference through
   a first-order low-pass of cut-off :math:`f_c`, discretized exactly for a held input,
   :math:`y_k = y_{k-1} + \alpha (d_k - y_{k-1})`, :math:`\alpha = 1 - e^{-2\pi f_c \Delta t}`.
   The first sample has no predecessor: its velocity (and the filter's initial state) is the
   plant's v at that instant, as if the sensor had been running before the run began.
3. **Delay.** The controller at step k gets the measurement of step :math:`k - d`; for
   :math:`k < d` it gets the first measurement.

:data:`SENSOR_PRESETS` holds ``"ideal"`` (the default: today's exact measurement),
``"franka-like"`` and ``"ur-like"``; docs/simulation.md, "Sensors", gives their values and
why. Units: SI (rad, m, s, Hz); q has shape ``(nq,)``, v ``(nv,)``.
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.state_vector import StateSnapshot, check_size, join_snapshots

VelocitySource = Literal["exact", "difference", "filtered"]
"""Where the measured velocity comes from (see :class:`Sensor`)."""

VELOCITY_SOURCES: tuple[VelocitySource, ...] = ("exact", "difference", "filtered")
"""The velocity sources, in order of realism."""

_RATE_TOLERANCE = 1e-9


def _count(value: object, name: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
        raise ParameterError(f"{name} must be a positive integer or None, got {value!r}")
    return int(value)


def _positive(value: object, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a positive number of Hz or None, got {value!r}")
    number = float(value)
    if not (number > 0.0 and math.isfinite(number)):
        raise ParameterError(f"{name} must be positive and finite, got {value!r}")
    return number


@dataclass(frozen=True, kw_only=True)
class Sensor:
    """What the controller measures of the arm: encoder grid, velocity source, delay.

    Keyword-only; the defaults are the ideal sensor (exact q and v, no delay): :attr:`is_ideal`.

    Attributes:
        counts_per_revolution: Encoder counts per revolution N of the revolute, helical and
            continuous joints (grid step 2 pi / N rad); None: exact angles.
        counts_per_metre: Counts per metre of the prismatic joints (grid step 1/N m);
            None: exact positions.
        velocity: ``"exact"`` (the plant's v), ``"difference"`` (backward difference of the
            quantized q) or ``"filtered"`` (that difference through a first-order low-pass).
        cutoff_hz: Cut-off f_c of the low-pass, Hz; required by ``"filtered"``, refused by
            the others; below the Nyquist frequency ``control_rate / 2`` of the run.
        delay_periods: Measurement delay d, in whole control periods (>= 0).
        control_rate: The control rate the model is meant for, Hz (a preset's); None: any.
            :meth:`start` refuses another rate (``ParameterError``), since the delay and the
            filter mean other things there; ``dataclasses.replace(model, control_rate=None)``
            runs it at any rate (d periods and f_c Hz kept).

    Raises:
        ParameterError: A count that is not a positive integer, an unknown velocity source, a
            missing, superfluous or non-positive cut-off, a negative or non-integer delay, a
            non-positive rate.
    """

    counts_per_revolution: int | None = None
    velocity: VelocitySource = "exact"
    cutoff_hz: float | None = None
    delay_periods: int = 0
    control_rate: float | None = None
    counts_per_metre: int | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "counts_per_revolution", _count(self.counts_per_revolution, "counts_per_revolution"))
        set_(self, "counts_per_metre", _count(self.counts_per_metre, "counts_per_metre"))
        if self.velocity not in VELOCITY_SOURCES:
            raise ParameterError(f"velocity must be one of {VELOCITY_SOURCES}, got {self.velocity!r}")
        cutoff = _positive(self.cutoff_hz, "cutoff_hz")
        if self.velocity == "filtered" and cutoff is None:
            raise ParameterError("velocity='filtered' needs cutoff_hz (the low-pass cut-off, Hz)")
        if self.velocity != "filtered" and cutoff is not None:
            raise ParameterError(f"cutoff_hz applies to velocity='filtered', not {self.velocity!r}")
        set_(self, "cutoff_hz", cutoff)
        delay = self.delay_periods
        if isinstance(delay, bool) or not isinstance(delay, numbers.Integral) or int(delay) < 0:
            raise ParameterError(f"delay_periods must be a whole number of control periods >= 0, got {delay!r}")
        set_(self, "delay_periods", int(delay))
        set_(self, "control_rate", _positive(self.control_rate, "control_rate"))

    @property
    def is_ideal(self) -> bool:
        """True when the sensor returns the plant's q and v unchanged (no grid, exact v, no delay)."""
        return (
            self.counts_per_revolution is None
            and self.counts_per_metre is None
            and self.velocity == "exact"
            and self.delay_periods == 0
        )

    def start(self, robot: RobotModel, dt: float) -> SensorRunner:
        """The sensor of one run on ``robot`` sampled every ``dt`` seconds.

        Raises:
            ParameterError: ``robot`` is not a :class:`~pbsmc_robot.model.RobotModel`, ``dt``
                is not positive, ``1 / dt`` differs from :attr:`control_rate`, or the cut-off
                is not below the Nyquist frequency ``1 / (2 dt)``.
        """
        return SensorRunner(self, robot, dt)


def _preset_table() -> Mapping[str, Sensor]:
    return MappingProxyType(
        {
            "ideal": Sensor(),
            "franka-like": Sensor(
                counts_per_revolution=2**19,
                velocity="filtered",
                cutoff_hz=100.0,
                delay_periods=1,
                control_rate=1000.0,
            ),
            "ur-like": Sensor(
                counts_per_revolution=2**18,
                velocity="filtered",
                cutoff_hz=50.0,
                delay_periods=1,
                control_rate=500.0,
            ),
        }
    )


SENSOR_PRESETS: Mapping[str, Sensor] = _preset_table()
"""The named sensor models (read-only): ``"ideal"``, ``"franka-like"``, ``"ur-like"``.

Values and reasons in docs/simulation.md, "Sensors"; the encoder counts are assumptions of
encoder grade, not a vendor's figures.
"""


def sensor_preset(name: str) -> Sensor:
    """The preset called ``name`` (a key of :data:`SENSOR_PRESETS`).

    Raises:
        ParameterError: An unknown name (the message lists the known ones).
    """
    try:
        return SENSOR_PRESETS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"unknown sensor preset {name!r}; known: {', '.join(SENSOR_PRESETS)}") from None


def as_sensor(sensor: Sensor | str | None) -> Sensor:
    """A :class:`Sensor` from a model, a preset name, or None (the ideal sensor).

    Raises:
        ParameterError: An unknown preset name or another type.
    """
    if sensor is None:
        return SENSOR_PRESETS["ideal"]
    if isinstance(sensor, Sensor):
        return sensor
    if isinstance(sensor, str):
        return sensor_preset(sensor)
    raise ParameterError(f"sensor must be a Sensor, a preset name or None, got {type(sensor).__name__}")


class SensorRunner:
    """The measurement of one run: call :meth:`measure` once per control period, in order.

    Made by :meth:`Sensor.start`. It keeps the previous quantized sample, the filter's
    state and the last ``d + 1`` measurements; :meth:`reset` forgets them.

    Attributes:
        model: The :class:`Sensor`.
        robot: The arm whose joints are measured.
        dt: Control period, s.
        alpha: Gain of the low-pass, ``1 - exp(-2 pi f_c dt)`` (1 without a filter).
    """

    def __init__(self, model: Sensor, robot: RobotModel, dt: float) -> None:
        if not isinstance(model, Sensor):
            raise ParameterError(f"model must be a Sensor, got {type(model).__name__}")
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ParameterError(f"dt must be a positive period in s, got {dt!r}")
        rate = 1.0 / dt
        if model.control_rate is not None and abs(rate - model.control_rate) > _RATE_TOLERANCE * model.control_rate:
            raise ParameterError(
                f"this sensor model is meant for {model.control_rate:g} Hz but the run samples at {rate:g} Hz; "
                f"give the controller a period of {1.0 / model.control_rate:g} s, or "
                f"dataclasses.replace(sensor, control_rate=None) to keep "
                f"its {model.delay_periods}-period delay and cut-off at {rate:g} Hz"
            )
        if model.cutoff_hz is not None and not model.cutoff_hz < 0.5 * rate:
            raise ParameterError(
                f"cutoff_hz {model.cutoff_hz:g} Hz must be below the Nyquist frequency {0.5 * rate:g} Hz "
                f"of a {rate:g} Hz run; use velocity='difference' for no filtering"
            )
        self.model = model
        self.robot = robot
        self.dt = dt
        self.alpha = 1.0 if model.cutoff_hz is None else -math.expm1(-2.0 * math.pi * model.cutoff_hz * dt)
        self._nq, self._nv = robot.nq, robot.nv
        self._pin_model = robot.model
        angles: list[int] = []
        circles: list[int] = []
        slides: list[int] = []
        pin_model = robot.model
        for jid, unit in enumerate(robot.position_units, start=1):
            joint = pin_model.joints[jid]
            if joint.nq == 2:
                circles.append(int(joint.idx_q))
            elif unit == "m":
                slides.append(int(joint.idx_q))
            else:
                angles.append(int(joint.idx_q))
        counts = model.counts_per_revolution
        self._angle_step = None if counts is None else 2.0 * math.pi / counts
        self._angles = np.array(angles if counts is not None else [], dtype=np.intp)
        self._cos = np.array(circles if counts is not None else [], dtype=np.intp)
        self._sin = self._cos + 1
        metre = model.counts_per_metre
        self._slide_step = None if metre is None else 1.0 / metre
        self._slides = np.array(slides if metre is not None else [], dtype=np.intp)
        self._quantizes = self._angles.size + self._cos.size + self._slides.size > 0
        self._history: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=model.delay_periods + 1)
        self._previous: np.ndarray | None = None
        self._velocity = np.zeros(self._nv)

    def reset(self) -> None:
        """Forget every sample: the next :meth:`measure` is the first of a run."""
        self._history.clear()
        self._previous = None
        self._velocity = np.zeros(self._nv)

    def quantize(self, q: np.ndarray) -> np.ndarray:
        """The encoder reading of the configuration ``q (nq,)``: a new ``(nq,)`` array.

        Angles in rad go to multiples of ``2 pi / counts_per_revolution`` (continuous joints
        through their angle, rebuilt as ``(cos, sin)``), prismatic positions in m to
        multiples of ``1 / counts_per_metre``; joints without counts are copied.
        """
        out = np.array(q, dtype=float)
        if out.shape != (self._nq,):
            raise DimensionError("q", (self._nq,), out.shape)
        if not self._quantizes:
            return out
        step = self._angle_step
        if step is not None:
            if self._angles.size:
                out[self._angles] = step * np.round(out[self._angles] / step)
            if self._cos.size:
                theta = step * np.round(np.arctan2(out[self._sin], out[self._cos]) / step)
                out[self._cos] = np.cos(theta)
                out[self._sin] = np.sin(theta)
        if self._slide_step is not None and self._slides.size:
            out[self._slides] = self._slide_step * np.round(out[self._slides] / self._slide_step)
        return out

    def measure(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sample the true state of this control period; return what the controller reads.

        Args:
            q: The plant's configuration ``(nq,)``.
            v: The plant's velocity ``(nv,)``, rad/s or m/s (used by ``"exact"``, and for the
                first sample of the other sources).

        Returns:
            ``(q_meas (nq,), v_meas (nv,))``, new arrays: the measurement made ``d`` periods
            ago (the first one while fewer than ``d`` periods have passed).
        """
        q_meas = self.quantize(q)
        v_true = np.array(v, dtype=float)
        if v_true.shape != (self._nv,):
            raise DimensionError("v", (self._nv,), v_true.shape)
        source = self.model.velocity
        previous = self._previous
        if source == "exact":
            v_meas = v_true
        elif previous is None:
            v_meas = v_true
            self._velocity = v_true.copy()
        else:
            rate = pin.difference(self._pin_model, previous, q_meas) / self.dt
            if source == "filtered":
                self._velocity = self._velocity + self.alpha * (rate - self._velocity)
            else:
                self._velocity = rate
            v_meas = self._velocity.copy()
        self._previous = q_meas
        history = self._history
        history.append((q_meas, v_meas))
        q_out, v_out = history[0]
        return q_out.copy(), v_out.copy()

    # ------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        """The sensor's state: the previous quantized q, the filter's output, the delay line (oldest first).

        Layout: ``[has_previous, previous q (nq), filter (nv), samples held, (q (nq), v (nv)) * (d + 1)]``
        (unused rows NaN). Dynamic: what the next :meth:`measure` reads: the previous q (for a
        differenced velocity), the filter (filtered or differenced), and the delayed samples it will
        return later. The newest sample is the previous q and the filter's output (with a
        differenced velocity): those entries are tied to them (:meth:`restore` copies them over),
        not counted twice; the oldest sample of a full line is dropped by the next call.
        """
        nq, nv, rows = self._nq, self._nv, self.model.delay_periods + 1
        exact = self.model.velocity == "exact"
        previous = np.full(nq, np.nan) if self._previous is None else self._previous
        line = np.full((rows, nq + nv), np.nan)
        live = np.zeros((rows, nq + nv), dtype=bool)
        held = len(self._history)
        for i, (q_s, v_s) in enumerate(self._history):
            line[i, :nq], line[i, nq:] = q_s, v_s
            live[i] = not (held == rows and i == 0)
        if held:
            live[held - 1, :nq] = False  # tied to the previous q
            if not exact:
                live[held - 1, nq:] = False  # tied to the filter
        head = StateSnapshot.of([(float(self._previous is not None), False), (previous, not exact),
                                 (self._velocity, not exact), (float(held), False)])  # fmt: skip
        return join_snapshots([head, StateSnapshot(line.ravel(), live.ravel())])[0]

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed; tied entries follow)."""
        nq, nv, rows = self._nq, self._nv, self.model.delay_periods + 1
        x = check_size(values, 2 + nq + nv + rows * (nq + nv), "sensor")
        self._previous = x[1 : 1 + nq].copy() if x[0] != 0.0 else None
        self._velocity = x[1 + nq : 1 + nq + nv].copy()
        held = int(x[1 + nq + nv])
        line = x[2 + nq + nv :].reshape(rows, nq + nv).copy()
        if held and self._previous is not None:
            line[held - 1, :nq] = self._previous
            if self.model.velocity != "exact":
                line[held - 1, nq:] = self._velocity
        self._history.clear()
        for i in range(held):
            self._history.append((line[i, :nq].copy(), line[i, nq:].copy()))


__all__ = [
    "SENSOR_PRESETS",
    "VELOCITY_SOURCES",
    "SensorRunner",
    "Sensor",
    "VelocitySource",
    "as_sensor",
    "sensor_preset",
]
