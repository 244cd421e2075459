r"""Closed-loop simulation: a sampled controller (zero-order hold) on a plant object.

At each control instant :math:`t_k = k\,\Delta t` (:math:`\Delta t` = ``controller.period``) the
loop **measures** the plant through the measurement chain
(:class:`~pbsmc_robot.simulation.measurement.Measurement`: feedback, noise, sensor, loop faults),
**computes** the controller's torque, **records** the sample, and **advances** the plant
(a :class:`~pbsmc_robot.simulation.engines.Plant`: :class:`~pbsmc_robot.simulation.plant.PinocchioPlant`
by default, :class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant`, or a user's object) to :math:`t_{k+1}`
under the held torque, clipped to the plant's actuator limit if it has one.
A run that blows up stops with a status and keeps its samples (docs/simulation.md); every
result carries a verdict with the default thresholds (:mod:`pbsmc_robot.simulation.verdict`).

:func:`simulate` is three named steps: :func:`_set_up` (the checks, the plant and the chain of
this run), :func:`_loop` and :func:`_result` (metrics, verdict). It takes objects only: the arm
is the controller's, the plant a plant object, the measurement a :class:`Measurement`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.controllers.step import Controller
from pbsmc_robot.discretization import positive_seconds
from pbsmc_robot.exceptions import DimensionError, ImplausibleInputError, ParameterError, PbsmcError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.simulation.engines import DEFAULT_MAX_VELOCITY, Plant, check_plant
from pbsmc_robot.simulation.measurement import FEEDBACKS, Measurement, MeasurementRunner
from pbsmc_robot.simulation.metrics import compute_metrics
from pbsmc_robot.simulation.plant import IntegrationFailed, PinocchioPlant
from pbsmc_robot.simulation.recorder import StepRecorder, Trace, desired, desired_range
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.verdict import run_verdict
from pbsmc_robot.simulation.verdict_records import PositionLimits

__all__ = ["CONTROLLER_ERROR_POLICIES", "FEEDBACKS", "simulate"]

CONTROLLER_ERROR_POLICIES = ("stop", "hold")
"""What a library error of the controller does to the run (after its first step): ``"stop"`` ends
it with status ``"controller_error"``; ``"hold"`` holds the previous torque for that period and
counts the error (:attr:`SimulationResult.controller_errors`)."""


def simulate(
    controller: Controller,
    duration: float,
    *,
    plant: Plant | None = None,
    measurement: Measurement | None = None,
    disturbances: Disturbances | None = None,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    on_error: str = "stop",
) -> SimulationResult:
    r"""Simulate ``controller`` on a plant for ``duration`` seconds (docs/simulation.md).

    Args:
        controller: Anything with ``compute(q, p, t) -> tau (nv,)``, a ``period`` (s) and a ``robot``
            (its :class:`~pbsmc_robot.model.RobotModel`), e.g. a :class:`~.pbsmc.PBSMCController`;
            with velocity feedback it needs ``compute_from_velocity(q, v, t)``. It is called every
            ``controller.period`` seconds and its torque held in between (zero-order hold).
        duration: Simulated time T, s; rounded to a whole number of control periods.
        plant: A plant object (:class:`~pbsmc_robot.simulation.engines.Plant`: ``PinocchioPlant``,
            ``MujocoPlant`` or a user's) with the controller's joints; its optional ``torque_limit``
            (actuator saturation) and ``max_velocity`` (divergence bound) apply. Default
            ``PinocchioPlant(controller.robot)``.
        measurement: What the controller measures (:class:`~pbsmc_robot.simulation.measurement.Measurement`:
            feedback, noise and its seed, sensor, loop faults, observer, latency policy); default
            the exact state with momentum feedback.
        disturbances: The matched and unmatched disturbances (:class:`~.disturbances.Disturbances`,
            ``Original_PH_sys_with_disturbance``), given to the plant at its ``reset``; default none.
        q0: Initial configuration ``(nq,)``; default ``robot.neutral()``.
        v0: Initial velocity ``(nv,)``, rad/s; default zero.
        on_error: :data:`CONTROLLER_ERROR_POLICIES`: a library error (:class:`~pbsmc_robot.exceptions.PbsmcError`)
            of the controller after its first step ends the run (``"stop"``, status ``"controller_error"``)
            or holds the previous torque for that period (``"hold"``, counted in ``controller_errors``).
            An error at the first step is always raised.

    Returns:
        A :class:`~pbsmc_robot.simulation.result.SimulationResult` (its ``status``; its ``verdict`` with the
        default thresholds, ``result.with_verdict(...)`` and ``result.with_metrics(...)`` for others).

    Raises:
        ParameterError: A controller without ``compute``, ``period`` or ``robot``, a duration under one
            period, a plant that is not a plant object (a RobotModel: ``PinocchioPlant(model)``), a
            measurement that is not a Measurement, faults that fall after the run, a bad ``on_error``.
        DimensionError: Wrong shapes of q0, v0, a plant with other joints.
    """
    wall_start = time.perf_counter()
    run = _set_up(controller, duration, plant, measurement, disturbances, q0, v0, on_error)
    ending = _loop(run)
    return _result(run, ending, wall_start)


# ---------------------------------------------------------------------------------- set-up
@dataclass
class _Run:
    """Everything one run needs, checked: the arm, the controller, the plant, the chain, the grid."""

    robot: RobotModel
    controller: Any
    calls: _ControlCalls
    plant: Plant
    chain: MeasurementRunner
    dt: float
    duration: float
    n_steps: int
    t: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    torque_limit: np.ndarray | None
    trace: Trace
    recorder: StepRecorder
    max_velocity: float


@dataclass
class _Ending:
    """How the loop ended: the result's status, the samples kept, the message."""

    status: str
    kept: int
    message: str


def _robot_of(controller: object) -> RobotModel:
    """The controller's arm (``controller.robot``), checked."""
    robot = getattr(controller, "robot", None)
    if not isinstance(robot, RobotModel):
        raise ParameterError(
            f"the controller ({type(controller).__name__}) must have a 'robot' attribute, its RobotModel "
            f"(the arm it controls), got {type(robot).__name__}"
        )
    return robot


def _plant_of(robot: RobotModel, plant: object) -> Plant:
    """The plant object: ``plant`` checked, or ``PinocchioPlant(robot)`` for None."""
    if plant is None:
        return PinocchioPlant(robot)
    if isinstance(plant, RobotModel):
        raise ParameterError(
            "plant must be a plant object (Plant), got a RobotModel: wrap it in an engine, "
            "PinocchioPlant(model, ...) or MujocoPlant(model, ...)"
        )
    return check_plant(plant, robot)


def _measurement_of(measurement: object) -> Measurement:
    """``measurement`` checked, or the exact state with momentum feedback for None."""
    if measurement is None:
        return Measurement()
    if not isinstance(measurement, Measurement):
        raise ParameterError(f"measurement must be a Measurement or None, got {type(measurement).__name__}")
    return measurement


def _disturbances_of(disturbances: object) -> Disturbances:
    """``disturbances`` checked, or none for None."""
    if disturbances is None:
        return Disturbances()
    if not isinstance(disturbances, Disturbances):
        raise ParameterError(f"disturbances must be a Disturbances or None, got {type(disturbances).__name__}")
    return disturbances


def _period_of(controller: object, duration: float) -> tuple[float, float, int]:
    """The control period (the controller's), the duration (s) and its number of control steps."""
    period = getattr(controller, "period", None)
    if period is None:
        raise ParameterError(
            f"the controller ({type(controller).__name__}) has no period: give it a 'period' attribute, its control "
            "period in s (the library's controllers take period= or an ExplicitStep/ImplicitStep)"
        )
    dt = positive_seconds("the controller's period", period)
    control_rate = 1.0 / dt
    duration = float(duration)
    n_steps = int(round(duration * control_rate))
    if not (math.isfinite(duration) and n_steps >= 1):
        raise ParameterError(
            f"duration must cover at least one control period (1/{control_rate:g} s), got {duration!r}"
        )
    return dt, duration, n_steps


def _set_up(
    controller: Any,
    duration: float,
    plant: object,
    measurement: object,
    disturbances: object,
    q0: np.ndarray | None,
    v0: np.ndarray | None,
    on_error: str,
) -> _Run:
    """The checks, then the plant and the measurement chain of this run; the controller's ``reset()``."""
    chain_of = _measurement_of(measurement)
    calls = _ControlCalls.of(controller, chain_of.momentum_feedback, on_error)
    dt, duration, n_steps = _period_of(controller, duration)
    robot = _robot_of(controller)
    sim = _plant_of(robot, plant)
    nq, nv = robot.nq, robot.nv
    q = robot.neutral() if q0 is None else as_vector(q0, "q0", nq).copy()
    v = np.zeros(nv) if v0 is None else as_vector(v0, "v0", nv).copy()
    limit = getattr(sim, "torque_limit", None)
    limit = None if limit is None else as_vector(limit, "the plant's torque_limit", nv)
    sim.reset(q, v, dt, _disturbances_of(disturbances))
    n_samples = n_steps + 1
    chain = chain_of.start(robot, sim.momentum, dt, n_samples, np.random.default_rng(chain_of.seed))
    reset = getattr(controller, "reset", None)
    if callable(reset):
        reset()  # a fresh run: no estimate carried over from an earlier one
    return _Run(
        robot=robot, controller=controller, calls=calls, plant=sim, chain=chain, dt=dt, duration=duration,
        n_steps=n_steps, t=np.arange(n_samples) * dt, q0=q, v0=v, torque_limit=limit,
        trace=Trace(n_samples, nq, nv, limit), recorder=StepRecorder(controller, n_samples, nq, nv, dt),
        max_velocity=float(getattr(sim, "max_velocity", DEFAULT_MAX_VELOCITY)),
    )  # fmt: skip


# ------------------------------------------------------------------------------------ loop
class _Stopped(Exception):
    """The controller's error ended the run (``on_error="stop"``)."""

    def __init__(self, ending: _Ending) -> None:
        super().__init__(ending.message)
        self.ending = ending


class _ControlCalls:
    """The controller's calls of one run: its torque, or the previous one held (a skipped call, a held error)."""

    def __init__(self, compute: Any, hold_errors: bool) -> None:
        self.compute = compute
        self.hold_errors = hold_errors
        self.errors = 0
        self.first_error = ""

    @classmethod
    def of(cls, controller: Any, momentum_feedback: bool, on_error: str) -> _ControlCalls:
        """The calls of ``controller`` with the feedback's method, checked."""
        if on_error not in CONTROLLER_ERROR_POLICIES:
            raise ParameterError(f"on_error must be one of {CONTROLLER_ERROR_POLICIES}, got {on_error!r}")
        compute = getattr(controller, "compute", None)
        if not callable(compute):
            raise ParameterError(f"controller must have compute(q, p, t), got {type(controller).__name__}")
        if not momentum_feedback:
            compute = getattr(controller, "compute_from_velocity", None)
            if not callable(compute):
                raise ParameterError("feedback='velocity' needs a controller with compute_from_velocity(q, v, t)")
        return cls(compute, on_error == "hold")

    def torque(
        self, run: _Run, k: int, q: np.ndarray, x: np.ndarray, t_call: float, called: bool
    ) -> tuple[np.ndarray, bool]:
        """The torque commanded at step k and whether the controller gave it (else the previous one is held).

        Raises:
            _Stopped: A library error of the controller with ``on_error="stop"``.
            PbsmcError: A library error at the first step.
        """
        if called:
            try:
                tau = self.compute(q, x, t_call)
            except PbsmcError as exc:
                if k == 0:
                    raise
                self._failed(run, k, exc)
                called = False
        if not called:  # a skipped call or a held error: the previous command, for one more period
            tau = run.trace.tau_command[k - 1].copy()
        tau = np.asarray(tau, dtype=float)
        shape = (run.robot.nv,)
        if tau.shape != shape:
            raise DimensionError("controller torque", shape, tau.shape)
        return tau, called

    def _failed(self, run: _Run, k: int, exc: PbsmcError) -> None:
        t = run.t[k]
        if not self.hold_errors:
            ending = _Ending("controller_error", k, f"the controller failed at t = {t:.6g} s: {exc}")
            if isinstance(exc, ImplausibleInputError) and run.chain.faults is None:
                # The true state itself broke the input guard: the arm left its range.
                ending.status = "diverged"
                ending.message = (
                    f"the plant diverged: at t = {t:.6g} s the state left the controller's input guard "
                    f"({exc}); {k} samples up to t = {run.t[k - 1]:.6g} s are kept"
                )
            raise _Stopped(ending) from exc
        self.errors += 1
        if self.errors == 1:
            self.first_error = f"t = {t:.6g} s: {exc}"

    def note(self) -> str:
        """What the held errors add to the result's message (``""`` without one)."""
        errors = self.errors
        if not errors:
            return ""
        return (
            f"; the controller raised at {errors} control step{'s' if errors > 1 else ''} and the previous "
            f"torque was held {'there' if errors == 1 else 'at each'} (first at {self.first_error})"
        )


def _loop(run: _Run) -> _Ending:
    """Measure, compute, record, advance, at each control instant; how the run ended."""
    n_steps, t_arr, trace, recorder = run.n_steps, run.t, run.trace, run.recorder
    momentum_of, advance = run.plant.momentum, run.plant.advance
    read, commanded, torque = run.chain.read, run.chain.commanded, run.calls.torque
    ending = _Ending("ok", n_steps + 1, f"completed {run.duration:g} s ({n_steps} control steps)")
    q, v = run.q0, run.v0
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps + 1):
            t = t_arr[k]
            p = momentum_of(q, v)
            q_meas, x_meas, t_call, called = read(k, t, q, v, p)  # measure
            try:
                tau, called = torque(run, k, q_meas, x_meas, t_call, called)  # compute
            except _Stopped as stop:
                ending = stop.ending
                break
            commanded(k, tau)
            trace.record(k, q, v, p, tau)  # record
            if called:
                recorder.record(k)
            else:
                recorder.hold(k)
            tau = trace.saturate(k, tau)
            if k == n_steps:
                break
            try:
                q, v = advance(t, q, v, tau)  # advance
            except IntegrationFailed as exc:
                ending = _Ending("integrator_failed", k + 1, str(exc))
                break
            vmax = float(np.max(np.abs(v)))
            if not (vmax <= run.max_velocity and np.all(np.isfinite(q))):
                ending = _diverged(k, t, run.dt, vmax, q, run.max_velocity)
                break
    return ending


def _diverged(k: int, t: float, dt: float, vmax: float, q: np.ndarray, max_velocity: float) -> _Ending:
    kept = k + 1
    what = (
        "non-finite state"
        if not (np.isfinite(vmax) and np.all(np.isfinite(q)))
        else (f"max |v| = {vmax:.4g} rad/s > max_velocity = {max_velocity:g}")
    )
    message = (
        f"the plant diverged between t = {t:.6g} s and {t + dt:.6g} s ({what}); "
        f"{kept} samples up to t = {t:.6g} s are kept"
    )
    return _Ending("diverged", kept, message)


# ---------------------------------------------------------------------------------- result
def _result(run: _Run, ending: _Ending, wall_start: float) -> SimulationResult:
    """The kept samples as a read-only :class:`SimulationResult`, with its metrics and its verdict."""
    kept, recorder, trace, robot, plant = ending.kept, run.recorder, run.trace, run.robot, run.plant
    recorder.finish(kept)
    errors = run.calls.errors
    sl = slice(0, kept)
    t = run.t[sl]
    q_keep = trace.q[sl]
    # With faults or a delay (the controller's q_d is at the samples' times), or held errors (whose
    # steps repeat the previous q_d), q_d is resampled at the true times.
    faults = run.chain.faults
    shifted = errors or run.chain.shifts_time
    clock = (t if shifted else None) if faults is None else t + faults.clock_offset
    q_d, tracking_error = desired(robot, run.controller, recorder, q_keep, t, clock)
    hamiltonian = 0.5 * np.einsum("ij,ij->i", recorder.eta_err[sl], recorder.eta_err[sl]) + recorder.potential[sl]
    metrics = compute_metrics(t, tracking_error, recorder.sigma[sl], trace.tau[sl], hamiltonian, run.dt,
                              None, None, recorder.sigma_step[sl])  # fmt: skip
    result = SimulationResult(
        t=_ro(t), q=_ro(q_keep), v=_ro(trace.v[sl]), p=_ro(trace.p[sl]), q_d=_ro(q_d),
        tracking_error=_ro(tracking_error), tau=_ro(trace.tau[sl]), tau_command=_ro(trace.tau_command[sl]),
        sigma=_ro(recorder.sigma[sl]), sigma_step=_ro(recorder.sigma_step[sl]), hamiltonian=_ro(hamiltonian),
        lambda_min=_ro(recorder.lambda_min[sl]), status=ending.status, message=ending.message + run.calls.note(),
        saturation_count=int(trace.saturation_count), saturation_hits=_ro(trace.hits), control_rate=1.0 / run.dt,
        plant_rate=float(plant.rate), integrator=plant.integrator, wall_time=time.perf_counter() - wall_start,
        metrics=metrics,
        effort_limit=_ro(plant.robot.effort_limit if run.torque_limit is None else run.torque_limit),
        desired_range=_ro(desired_range(robot, q_d)), position_limits=PositionLimits.from_model(plant.robot.model),
        controller_errors=errors, first_controller_error=run.calls.first_error, faults=faults,
    )  # fmt: skip
    return replace(result, verdict=run_verdict(result))


def _ro(x: np.ndarray) -> np.ndarray:
    arr = np.array(x)
    arr.setflags(write=False)
    return arr
