r"""One control period of the whole sampled loop as a map of its state, built from the loop's parts.

:class:`SampledLoop` runs, for one period :math:`[t_k, t_k + h)`, exactly what
:func:`~pbsmc_robot.simulation.simulator.simulate` runs (simulation/simulator.py, ``_loop``; the
measurement chain of simulation/measurement.py): **measure** (the plant's q and v, or p; the
sensor's velocity filter and delay line; the state observer), **compute** (the controller's
torque), the observer is told the **commanded** torque, then the plant **advances** under the
held torque (zero-order hold). Its state is one vector,

.. math:: x_k = (q_k, v_k, \text{sensor}, \text{observer}, \text{controller})

(each part's :meth:`~pbsmc_robot.state_vector.LoopStateful.snapshot`), so that
:math:`x_{k+1} = F_k(x_k)`. Which state and time the controller is given for the delayed sample
is the measurement chain's own rule, :class:`~pbsmc_robot.observers.prediction.LatencyRule` (stage 6 of
simulation/measurement.py), built with the same policy (``latency_policy``, default the library's
:data:`~pbsmc_robot.observers.prediction.DEFAULT_LATENCY_POLICY`), delay and period: a sample measured at
:math:`t_s = t_k - d h` is given at :math:`t_s` (``"sample"``) or predicted to :math:`t_s + d h`
(``"predict"``), exactly as ``simulate`` gives it (test: the torques of a stepped loop equal
``simulate``'s to 1e-12 N m for both policies, with and without an observer).

Left out, on purpose, for a map that can be linearized: the encoder quantization (the sensor
runs with the same filter and delay but exact angles; ``quantize=True`` keeps it, for the
lock-step comparison with ``simulate`` only), noise and loop faults. The controller's
own torque and rate limits are its own (build it without them for the linearization:
:func:`~pbsmc_robot.simulation.loop_check.check_loop` refuses a limited controller).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.estimator import Observer
from pbsmc_robot.observers.prediction import LatencyRule
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.simulation.measurement import Measurement, controller_sample
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.sensors import Sensor, as_sensor
from pbsmc_robot.state_vector import StateSnapshot, join_snapshots, split_values

__all__ = ["SampledLoop", "unquantized"]


def unquantized(sensor: Sensor | str | None) -> Sensor:
    """The sensor model without its encoder grid (same velocity source, filter and delay)."""
    model = as_sensor(sensor)
    return dataclasses.replace(model, counts_per_revolution=None, counts_per_metre=None)


class SampledLoop:
    """The parts of one loop (plant, sensor, observer, controller) and its one-period map (module docstring).

    Args:
        robot: The controller's model of the arm.
        controller: A controller with ``compute``/``compute_from_velocity``, ``period``, ``reset`` and the
            state accessors ``snapshot()``/``restore(values)`` (the library's controllers have them).
        plant: The plant's model (default ``robot``; a perturbed one from
            :func:`~.model_error.perturbed_model`) or a :class:`~pbsmc_robot.simulation.plant.PinocchioPlant`.
        sensor: A sensor model or preset name (quantization dropped, :func:`unquantized`, unless
            ``quantize``); None: exact.
        observer: A ``StateObserver``, a ``KinematicObserver`` or a name of
            :data:`~pbsmc_robot.observers.state.OBSERVERS`; None: none.
        feedback: ``"momentum"`` or ``"velocity"``; default as :class:`~pbsmc_robot.simulation.measurement.Measurement`
            resolves it for the sensor *with* its quantization (velocity with any real sensor).
        latency_policy: One of :data:`~pbsmc_robot.observers.prediction.LATENCY_POLICIES` (None: the library's
            default), as ``Measurement(latency_policy=...)``.
        quantize: Keep the sensor's encoder grid (a map that is then piecewise constant in q: for
            comparisons with ``simulate``, not for the linearization).

    Attributes:
        rule: The loop's :class:`~pbsmc_robot.observers.prediction.LatencyRule`.

    Raises:
        ParameterError: A controller, sensor or observer without the state accessors, a controller
            without a period, a plant of another type,
            arms with continuous joints (the map works in q's own coordinates: nq must equal nv).
    """

    def __init__(
        self,
        robot: RobotModel,
        controller: Any,
        plant: RobotModel | PinocchioPlant | None = None,
        *,
        sensor: Sensor | str | None = None,
        observer: Observer | str | None = None,
        feedback: str | None = None,
        latency_policy: str | None = None,
        quantize: bool = False,
    ) -> None:
        if robot.nq != robot.nv:
            raise ParameterError(
                f"the loop check needs q in its own coordinates (nq == nv); {robot.name} has continuous joints"
            )
        for name in ("snapshot", "restore", "compute", "reset"):
            if not callable(getattr(controller, name, None)):
                raise ParameterError(f"the controller ({type(controller).__name__}) has no {name}()")
        full = as_sensor(sensor)
        resolved = Measurement(sensor=full, feedback=feedback).feedback
        self.measurement = Measurement(sensor=full if quantize else unquantized(full), feedback=resolved,
                                       observer=observer, latency_policy=latency_policy)  # fmt: skip
        self.robot = robot
        self.controller = controller
        self.period = float(controller.period)
        if plant is None or isinstance(plant, RobotModel):
            plant = PinocchioPlant(robot if plant is None else plant)
        if not isinstance(plant, PinocchioPlant):
            raise ParameterError(f"plant must be a RobotModel or a PinocchioPlant, got {type(plant).__name__}")
        self.plant = plant
        self.delay_periods = self.measurement.sensor_model.delay_periods
        self.rule = LatencyRule(robot, self.measurement.latency_policy, self.delay_periods, self.period)
        model = self.measurement.sensor_model
        self.sensor = None if model.is_ideal else model.start(robot, self.period)
        state_observer = self.measurement.state_observer
        self.observer = None if state_observer is None else state_observer.start(robot, self.period, self.delay_periods)
        for part, what in ((self.sensor, "sensor"), (self.observer, "observer")):
            if part is not None and not all(callable(getattr(part, m, None)) for m in ("snapshot", "restore")):
                raise ParameterError(f"the {what} ({type(part).__name__}) has no snapshot()/restore(): the loop map "
                                     "needs its state (pbsmc_robot.state_vector)")  # fmt: skip
        self._measured_p = self.measurement.feedback == "momentum"
        compute_name = "compute" if self.measurement.momentum_feedback else "compute_from_velocity"
        compute = getattr(controller, compute_name, None)
        if not callable(compute):
            raise ParameterError(f"velocity feedback needs a controller with {compute_name}(q, v, t)")
        self._compute = compute
        self._model = robot.model
        self._sizes: list[int] = []

    # ------------------------------------------------------------------ the run
    def start(self, q0: np.ndarray, v0: np.ndarray) -> None:
        """A fresh run from ``(q0, v0)``: the plant's stepper, the sensor's and the controller's reset."""
        self.plant.reset(np.asarray(q0, dtype=float), np.asarray(v0, dtype=float), self.period, Disturbances())
        if self.sensor is not None:
            self.sensor.reset()
        self.controller.reset()
        self._started = False

    @property
    def latency_policy(self) -> str:
        """The loop's latency policy (resolved)."""
        return self.rule.policy

    def sample_time(self, t: float) -> float:
        """:math:`t_s = t - d h`, s: the measurement time of the sample delivered at the control instant ``t``."""
        return t - self.delay_periods * self.period

    def measure_and_compute(self, q: np.ndarray, v: np.ndarray, t_sample: float) -> np.ndarray:
        """Measure the plant state ``(q, v)``, compute the torque ``(nv,)``, tell the observer.

        ``t_sample`` (s) is the time of the sample the sensor delivers now (:meth:`sample_time`; ``simulate``
        stamps it ``(k - d) h``); the controller gets the state and time of :attr:`rule`, as in
        :meth:`~pbsmc_robot.simulation.measurement.MeasurementRunner.read`.
        """
        x = self.plant.momentum(q, v) if self._measured_p else v
        q_m, x_m = (q, x) if self.sensor is None else self.sensor.measure(q, x)
        observer = self.observer
        q_m, x_m, t_call = controller_sample(self.rule, observer, self._measured_p, not self._started, q_m, x_m,
                                             t_sample)  # fmt: skip
        self._started = True
        tau = np.asarray(self._compute(q_m, x_m, t_call), dtype=float).copy()
        if observer is not None:
            observer.command(tau)
        return tau

    def advance(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The plant one period after ``t`` under the held ``tau`` (as ``simulate`` integrates it)."""
        return self.plant.advance(t, q, v, tau)

    # ------------------------------------------------------------------ the chain's state
    def chain_snapshot(self) -> StateSnapshot:
        """The sensor's, observer's and controller's state, joined (in that order)."""
        parts = [part.snapshot() for part in (self.sensor, self.observer, self.controller) if part is not None]
        snapshot, self._sizes = join_snapshots(parts)
        return snapshot

    def chain_restore(self, values: np.ndarray) -> None:
        """Set the sensor's, observer's and controller's state from :meth:`chain_snapshot`'s values."""
        parts = [part for part in (self.sensor, self.observer, self.controller) if part is not None]
        for part, piece in zip(parts, split_values(values, self._sizes), strict=True):
            part.restore(piece)
        self._started = True

    def chain_labels(self) -> list[str]:
        """The part each entry of :meth:`chain_snapshot` belongs to (``"sensor"``, ``"observer"``, ``"controller"``)."""
        names = [name for name, part in (("sensor", self.sensor), ("observer", self.observer),
                                         ("controller", self.controller)) if part is not None]  # fmt: skip
        return [name for name, size in zip(names, self._sizes, strict=True) for _ in range(size)]

    # ------------------------------------------------------------------ tangent coordinates of q
    def displace(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q (+) dq`` on the arm's configuration space."""
        return pin.integrate(self._model, q, dq)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1 (-) q0`` in the tangent space, ``(nv,)``."""
        return pin.difference(self._model, q0, q1)
