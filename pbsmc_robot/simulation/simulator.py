r"""Closed-loop simulation: a sampled controller (zero-order hold) on an integrated plant.

At each control instant :math:`t_k = k\,\Delta t` (:math:`\Delta t = 1/f_c`) the
simulator measures the plant (optionally with noise), asks the controller for a torque,
saturates it if asked, records the sample, and holds that torque while the plant
(:class:`~pbsmc_robot.simulation.plant.Plant`, or MuJoCo's
:class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant` with ``engine="mujoco"``) is
integrated to :math:`t_{k+1}` with :math:`\Delta t / h` fixed steps (default
:math:`h = \Delta t / 5`) or adaptively.
A run that blows up stops with a status and keeps its samples (docs/simulation.md); every
result carries a verdict with the default thresholds (:mod:`pbsmc_robot.simulation.verdict`).
``faults=`` applies the faults of a real loop (clock jitter and offset, missed cycles, dropouts,
velocity spikes: :mod:`pbsmc_robot.simulation.faults`) to what the controller is given.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.controllers.step import Controller, ControlStep
from pbsmc_robot.discretization import positive_seconds
from pbsmc_robot.exceptions import DimensionError, ImplausibleInputError, ParameterError, PbsmcError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.faults import FaultSchedule, LoopFaults, as_loop_faults
from pbsmc_robot.simulation.metrics import compute_metrics
from pbsmc_robot.simulation.plant import Disturbance, IntegrationFailed, Plant
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.sensors import SensorModel, as_sensor_model
from pbsmc_robot.simulation.verdict import PositionLimits, run_verdict

if TYPE_CHECKING:
    from pbsmc_robot.mujoco_model import MujocoOptions

FEEDBACKS = ("momentum", "velocity")
"""What the controller is given besides q: the plant's momentum p, or its velocity v."""

CONTROLLER_ERROR_POLICIES = ("stop", "hold")
"""What a library error of the controller does to the run (after its first step): ``"stop"`` ends
it with status ``"controller_error"``; ``"hold"`` holds the previous torque for that period and
counts the error (:attr:`SimulationResult.controller_errors`)."""

ENGINES = ("pinocchio", "mujoco")
"""Plant engines: the library's own integration of Pinocchio's dynamics
(:class:`~pbsmc_robot.simulation.plant.Plant`) or MuJoCo on the same URDF
(:class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant`, the ``mujoco`` extra; docs/engines.md)."""


class SimulatedPlant(Protocol):
    """What :func:`simulate` needs of a plant: :class:`Plant` and :class:`.mujoco_plant.MujocoPlant` have it."""

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, ``(nv,)``, from the plant's own inertia."""
        ...

    def advance(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` after ``substeps`` plant steps under the held torque; may raise IntegrationFailed."""
        ...


DEFAULT_PLANT_OVERSAMPLING = 5
"""Plant steps per control period when ``plant_rate`` is not given."""

_LAMBDA_CHUNK = 1024


class _Recorder:
    """Copies each step's quantities from the controller's :class:`~pbsmc_robot.controllers.ControlStep`.

    The step holds read-only views of the controller's arrays, so a sample is a copy of a
    few rows (no recomputation). A controller without ``last_step`` (or a quantity its
    step does not have) leaves NaN; q_d then comes from its ``trajectory`` if it has one.
    """

    def __init__(self, controller: Any, n_samples: int, nq: int, nv: int, dt: float) -> None:
        self.dt = dt
        self.sigma = np.full((n_samples, nv), np.nan)
        self.grad = np.full((n_samples, nv), np.nan)
        self.sigma_step = np.full((n_samples, nv), np.nan)
        self.eta_err = np.full((n_samples, nv), np.nan)
        self.potential = np.full(n_samples, np.nan)
        self.q_d = np.full((n_samples, nq), np.nan)
        self.lambda_min = np.full(n_samples, np.nan)
        step = getattr(controller, "last_step", None)
        self.step: ControlStep | None = step if isinstance(step, ControlStep) else None
        self.has_q_d = self.step is not None
        self._pairs: list[tuple[np.ndarray, np.ndarray]] = []
        self._lam: np.ndarray | None = None
        self._lam_start = 0
        if self.step is not None:
            for dest, src in ((self.sigma, self.step.sigma), (self.grad, self.step.grad_potential),
                              (self.eta_err, self.step.eta_err)):  # fmt: skip
                if src is not None:
                    self._pairs.append((dest, src))
            if self.step.Lambda is not None:
                self._lam = np.zeros((_LAMBDA_CHUNK, nv, nv))

    def record(self, k: int) -> None:
        step = self.step
        if step is None:
            return
        for dest, src in self._pairs:
            dest[k] = src
        self.q_d[k] = step.q_d
        potential = step.potential
        if potential is not None:
            self.potential[k] = potential
        if self._lam is not None and step.Lambda is not None:
            j = k - self._lam_start
            if j == _LAMBDA_CHUNK:
                self._flush(k)
                j = 0
            self._lam[j] = step.Lambda

    def hold(self, k: int) -> None:
        """Sample k repeats sample k-1's quantities: the controller was not called (or failed) at k."""
        if self.step is None:
            return
        for dest, _ in self._pairs:
            dest[k] = dest[k - 1]
        self.q_d[k] = self.q_d[k - 1]
        self.potential[k] = self.potential[k - 1]
        if self._lam is not None:
            j = k - self._lam_start
            if j == _LAMBDA_CHUNK:
                self._flush(k)
                j = 0
            self._lam[j] = self._lam[(j - 1) % _LAMBDA_CHUNK]  # after a flush, k-1's is still the last row

    def _flush(self, stop: int) -> None:
        count = stop - self._lam_start
        if count > 0 and self._lam is not None:
            sl = slice(self._lam_start, stop)
            lam = self._lam[:count]
            self.lambda_min[sl] = np.linalg.eigvalsh(lam)[:, 0]
            self.sigma_step[sl] = self.dt * np.einsum("kij,kj->ki", np.abs(lam), np.abs(self.grad[sl]))
        self._lam_start = stop

    def finish(self, n_kept: int) -> None:
        self._flush(n_kept)


def simulate(
    robot: RobotModel,
    controller: Controller,
    duration: float,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    *,
    plant: RobotModel | None = None,
    plant_rate: float | None = None,
    integrator: str = "semi-implicit",
    saturate: bool = False,
    torque_limit: np.ndarray | None = None,
    matched_disturbance: Disturbance | None = None,
    unmatched_disturbance: Disturbance | None = None,
    feedback: str | None = None,
    noise_q: float | np.ndarray = 0.0,
    noise_p: float | np.ndarray = 0.0,
    noise_v: float | np.ndarray = 0.0,
    seed: int | None = 0,
    max_velocity: float = 1e4,
    settling_time: float | None = None,
    sigma_tolerance: float | None = None,
    scipy_method: str = "LSODA",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    engine: str = "pinocchio",
    mujoco_integrator: str = "implicitfast",
    mujoco_options: MujocoOptions | None = None,
    sensor: SensorModel | str | None = None,
    faults: LoopFaults | None = None,
    on_controller_error: str = "stop",
) -> SimulationResult:
    r"""Simulate ``controller`` on a plant for ``duration`` seconds.

    Args:
        robot: The controller's model of the arm (also the plant unless ``plant`` is given).
        controller: Anything with ``compute(q, p, t) -> tau (nv,)`` and a ``period`` (s), e.g. a
            :class:`~pbsmc_robot.PBSMCController`; with ``feedback="velocity"`` it needs
            ``compute_from_velocity(q, v, t)``. It is called every ``controller.period`` seconds
            (its control period is the simulation's: the controller owns it) and its torque held
            in between (zero-order hold).
        duration: Simulated time T, s; rounded to a whole number of control periods.
        q0: Initial configuration ``(nq,)``; default ``robot.neutral()``.
        v0: Initial velocity ``(nv,)``, rad/s; default zero.
        plant: The simulated arm if it differs from ``robot`` (model error, see
            :func:`~pbsmc_robot.simulation.perturbed_model`); same joints required.
        plant_rate: Plant integration rate, Hz; default five times the control rate
            ``1 / controller.period``; rounded up to a whole multiple of it. Ignored by
            ``integrator="scipy"``.
        integrator: ``"semi-implicit"`` (damping implicit, default), ``"explicit"`` or
            ``"scipy"`` (:mod:`pbsmc_robot.simulation.plant`).
        saturate: Clip the torque to ``torque_limit`` (and count the hits).
        torque_limit: Limits ``(nv,)``, N m, of the saturation (default ``robot.effort_limit``,
            URDF) and of the verdict's effort check (default the plant's ``effort_limit``).
        matched_disturbance: :math:`d_m(t, q, p)` added to :math:`\dot p`, N m
            (``Original_PH_sys_with_disturbance``).
        unmatched_disturbance: :math:`d_{um}(t, q, p)` added to :math:`\dot q`, rad/s.
        feedback: ``"momentum"`` (the controller gets the plant's :math:`p = M_{plant}(q) v`,
            the paper's state feedback; the default without a sensor) or ``"velocity"`` (the
            default with a sensor: it gets v and forms p with its
            own model, as on a real arm with encoders).
        noise_q: Standard deviation of Gaussian noise on the measured q (tangent), rad.
        noise_p: Standard deviation of noise on the measured p, N m s (momentum feedback).
        noise_v: Standard deviation of noise on the measured v, rad/s (velocity feedback).
        seed: Seed of the noise generator.
        max_velocity: A velocity beyond this (rad/s), or any non-finite state, ends the
            run with status ``"diverged"``; so does a true state that the controller's input
            guard refuses (:class:`~pbsmc_robot.exceptions.ImplausibleInputError` without ``faults``:
            the arm left the range it can be in).
        settling_time: Start of the tracking-error window of the metrics and the verdict, s
            (default T/2).
        sigma_tolerance: Band of the reaching-time metric (default: from the run,
            :mod:`pbsmc_robot.simulation.metrics`).
        scipy_method, rtol, atol: ``solve_ivp`` options for ``integrator="scipy"``.
        engine: ``"pinocchio"`` (default: the library integrates Pinocchio's dynamics) or
            ``"mujoco"`` (MuJoCo on the same URDF and locked joints, the ``mujoco`` extra:
            :class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant`, docs/engines.md). A
            plant with model error (``plant=perturbed_model(...)``) is built from ``robot``'s
            URDF with the plant's inertias, damping and armature. Everything else (ZOH,
            disturbances, noise, saturation, divergence, metrics, verdict) is the same.
        mujoco_integrator: MuJoCo's integrator, ``"implicitfast"`` (default, the scheme of
            ``integrator="semi-implicit"``), ``"implicit"``, ``"rk4"`` or ``"euler"``
            (``engine="mujoco"`` only; ``integrator`` is then left at its default).
        mujoco_options: Joint limits, a floor, friction loss for MuJoCo
            (:class:`~pbsmc_robot.mujoco_model.MujocoOptions`; default all off).
        sensor: What the controller measures: a :class:`~pbsmc_robot.simulation.sensors.SensorModel`
            or a preset name (``"ideal"``, ``"franka-like"``, ``"ur-like"``; docs/simulation.md,
            "Sensors"). Default None: exact q and p (or v), as before. A sensor quantizes q,
            forms v (exact, differenced or filtered) and delays both by whole periods; the
            controller then gets ``(q, v)`` through ``compute_from_velocity``. Noise, if asked,
            is added to the true state before the sensor.
        faults: The faults of a real control loop applied to what the controller is given
            (:class:`~pbsmc_robot.simulation.LoopFaults`, docs/simulation.md, "Loop faults"):
            jittered and offset timestamps (the plant is still sampled at ``k h``),
            skipped calls (the previous torque held two periods), dropouts (the stale sample of
            the step before, with time advancing), one-sample velocity spikes; applied after the
            noise and the sensor. Default None: a perfect loop, as before. The recorded arrays
            keep their meaning (the true state, the applied torque); ``q_d`` and the tracking
            error are then the controller's trajectory at the true times (plus the offset).
        on_controller_error: ``"stop"`` (default): a library error (:class:`~pbsmc_robot.PbsmcError`)
            of the controller after its first step ends the run with status
            ``"controller_error"``; ``"hold"``: the previous torque is held for that period and
            the run goes on; the result counts the errors (``controller_errors``) and keeps the
            first one's message. An error at the first step is always raised.

    Returns:
        A :class:`~pbsmc_robot.simulation.SimulationResult`; its ``status`` says whether the run
        completed, its ``verdict`` (default thresholds, :func:`~pbsmc_robot.simulation.run_verdict`;
        ``result.with_verdict(...)`` for others) whether it tracked within the limits.

    Raises:
        ParameterError: Bad rates, duration, options, faults whose events fall after the run or
            on a joint the arm does not have, or a controller without ``compute``;
            ``engine="mujoco"`` without MuJoCo installed (``pip install ".[mujoco]"``).
        DimensionError: Wrong shapes of q0, v0, limits, noise, a plant with other joints.
        ModelError: ``engine="mujoco"`` on an arm MuJoCo cannot reproduce (no URDF, a URDF
            MuJoCo imports differently: :func:`~pbsmc_robot.mujoco_model.build_mujoco_model`).
    """
    wall_start = time.perf_counter()
    if on_controller_error not in CONTROLLER_ERROR_POLICIES:
        raise ParameterError(
            f"on_controller_error must be one of {CONTROLLER_ERROR_POLICIES}, got {on_controller_error!r}"
        )
    hold_errors = on_controller_error == "hold"
    loop_faults = as_loop_faults(faults)
    compute = getattr(controller, "compute", None)
    if not callable(compute):
        raise ParameterError(f"controller must have compute(q, p, t), got {type(controller).__name__}")
    sensor_model = as_sensor_model(sensor)
    if feedback is None:
        feedback = "momentum" if sensor_model.is_ideal else "velocity"
    if feedback not in FEEDBACKS:
        raise ParameterError(f"feedback must be one of {FEEDBACKS}, got {feedback!r}")
    if not sensor_model.is_ideal and feedback != "velocity":
        raise ParameterError("a sensor measures (q, v): use feedback='velocity' (the default with a sensor)")
    if feedback == "velocity":
        compute = getattr(controller, "compute_from_velocity", None)
        if not callable(compute):
            raise ParameterError("feedback='velocity' needs a controller with compute_from_velocity(q, v, t)")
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
    reset = getattr(controller, "reset", None)
    if callable(reset):
        reset()  # a fresh run: no estimate carried over from an earlier one
    if plant_rate is None:
        substeps = DEFAULT_PLANT_OVERSAMPLING
    else:
        if not (float(plant_rate) > 0.0 and math.isfinite(float(plant_rate))):
            raise ParameterError(f"plant_rate must be positive, got {plant_rate!r}")
        substeps = max(1, math.ceil(float(plant_rate) / control_rate - 1e-9))
    plant_robot = robot if plant is None else plant
    if not isinstance(plant_robot, RobotModel):
        raise ParameterError(f"plant must be a RobotModel, got {type(plant_robot).__name__}")
    if (plant_robot.nq, plant_robot.nv) != (robot.nq, robot.nv):
        raise DimensionError("plant", (robot.nq, robot.nv), (plant_robot.nq, plant_robot.nv), "(nq, nv) of the plant")
    sim = _make_plant(
        engine, robot, plant_robot, dt / substeps, integrator, matched_disturbance, unmatched_disturbance,
        scipy_method, rtol, atol, mujoco_integrator, mujoco_options,
    )  # fmt: skip
    adaptive = engine == "pinocchio" and integrator == "scipy"
    integrator_name = integrator if engine == "pinocchio" else f"mujoco:{mujoco_integrator}"
    nq, nv = robot.nq, robot.nv
    q = robot.neutral() if q0 is None else as_vector(q0, "q0", nq).copy()
    v = np.zeros(nv) if v0 is None else as_vector(v0, "v0", nv).copy()
    limit = None
    given_limit = None if torque_limit is None else as_vector(torque_limit, "torque_limit", nv)
    if given_limit is not None and not np.all(given_limit > 0):
        raise ParameterError(f"torque_limit must be positive, got {given_limit.tolist()}")
    if saturate:
        limit = robot.effort_limit if given_limit is None else given_limit
    std_q = _noise(noise_q, "noise_q", nv)
    std_p = _noise(noise_p, "noise_p", nv)
    std_v = _noise(noise_v, "noise_v", nv)
    if feedback == "momentum" and std_v is not None:
        raise ParameterError("noise_v applies to feedback='velocity'; with momentum feedback use noise_p")
    if feedback == "velocity" and std_p is not None:
        raise ParameterError("noise_p applies to feedback='momentum'; with velocity feedback use noise_v")
    std_x = std_p if feedback == "momentum" else std_v
    meter = None if sensor_model.is_ideal else sensor_model.start(robot, dt)
    rng = np.random.default_rng(seed)
    max_velocity = float(max_velocity)

    n_samples = n_steps + 1
    plan = None if loop_faults is None else loop_faults.schedule(n_samples, dt, nv)
    t_arr = np.arange(n_samples) * dt
    q_arr = np.empty((n_samples, nq))
    v_arr = np.empty((n_samples, nv))
    p_arr = np.empty((n_samples, nv))
    tau_cmd = np.empty((n_samples, nv))
    tau_arr = np.empty((n_samples, nv)) if saturate else tau_cmd
    hits = np.zeros(nv, dtype=np.int64)
    saturation_count = 0
    recorder = _Recorder(controller, n_samples, nq, nv, dt)
    model = robot.model
    integrate = pin.integrate
    momentum_of = sim.momentum
    advance = sim.advance
    record = recorder.record
    status, message = "ok", f"completed {duration:g} s ({n_steps} control steps)"
    kept = n_samples
    shape_v = (nv,)
    delivery = None if plan is None else _Delivery(plan, feedback == "momentum", momentum_of)
    errors, first_error = 0, ""
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_samples):
            t = t_arr[k]
            p = momentum_of(q, v)
            q_meas = q if std_q is None else integrate(model, q, std_q * rng.standard_normal(nv))
            x_meas = p if feedback == "momentum" else v
            if std_x is not None:
                x_meas = x_meas + std_x * rng.standard_normal(nv)
            if meter is not None:
                q_meas, x_meas = meter.measure(q_meas, x_meas)
            called = True
            if delivery is None:
                t_call = t
            else:
                q_meas, x_meas = delivery.deliver(k, q, q_meas, x_meas)
                t_call = delivery.times[k]
                called = not delivery.skipped[k]
            if called:
                try:
                    tau = compute(q_meas, x_meas, t_call)
                except PbsmcError as exc:
                    if k == 0:
                        raise
                    if not hold_errors:
                        status, kept = "controller_error", k
                        message = f"the controller failed at t = {t:.6g} s: {exc}"
                        if isinstance(exc, ImplausibleInputError) and delivery is None:
                            # The true state itself broke the input guard: the arm left its range.
                            status = "diverged"
                            message = (
                                f"the plant diverged: at t = {t:.6g} s the state left the controller's input guard "
                                f"({exc}); {kept} samples up to t = {t_arr[k - 1]:.6g} s are kept"
                            )
                        break
                    errors += 1
                    if errors == 1:
                        first_error = f"t = {t:.6g} s: {exc}"
                    called = False
            if not called:  # a skipped call or a held error: the previous command, for one more period
                tau = tau_cmd[k - 1].copy()
            tau = np.asarray(tau, dtype=float)
            if tau.shape != shape_v:
                raise DimensionError("controller torque", shape_v, tau.shape)
            q_arr[k] = q
            v_arr[k] = v
            p_arr[k] = p
            tau_cmd[k] = tau
            if called:
                record(k)
            else:
                recorder.hold(k)
            if limit is not None:
                over = np.abs(tau) > limit
                if over.any():
                    saturation_count += 1
                    hits += over
                    tau = np.clip(tau, -limit, limit)
                tau_arr[k] = tau
            if k == n_steps:
                break
            try:
                q, v = advance(t, q, v, tau, substeps)
            except IntegrationFailed as exc:
                status, kept, message = "integrator_failed", k + 1, str(exc)
                break
            vmax = float(np.max(np.abs(v)))
            if not (vmax <= max_velocity and np.all(np.isfinite(q))):
                status, kept = "diverged", k + 1
                what = (
                    "non-finite state"
                    if not (np.isfinite(vmax) and np.all(np.isfinite(q)))
                    else (f"max |v| = {vmax:.4g} rad/s > max_velocity = {max_velocity:g}")
                )
                message = (
                    f"the plant diverged between t = {t:.6g} s and {t + dt:.6g} s ({what}); "
                    f"{kept} samples up to t = {t:.6g} s are kept"
                )
                break
    recorder.finish(kept)
    if errors:
        message += (
            f"; the controller raised at {errors} control step{'s' if errors > 1 else ''} and the previous "
            f"torque was held {'there' if errors == 1 else 'at each'} (first at {first_error})"
        )

    sl = slice(0, kept)
    q_keep = q_arr[sl]
    # With faults (or held errors, whose steps repeat the previous q_d) q_d is resampled at the true times.
    clock = (t_arr[sl] if errors else None) if loop_faults is None else t_arr[sl] + loop_faults.clock_offset
    q_d, tracking_error = _desired(robot, controller, recorder, q_keep, t_arr[sl], clock)
    hamiltonian = 0.5 * np.einsum("ij,ij->i", recorder.eta_err[sl], recorder.eta_err[sl]) + recorder.potential[sl]
    metrics = compute_metrics(
        t_arr[sl],
        tracking_error,
        recorder.sigma[sl],
        tau_arr[sl],
        hamiltonian,
        dt,
        settling_time,
        sigma_tolerance,
        recorder.sigma_step[sl],
    )
    result = SimulationResult(
        t=_ro(t_arr[sl]),
        q=_ro(q_keep),
        v=_ro(v_arr[sl]),
        p=_ro(p_arr[sl]),
        q_d=_ro(q_d),
        tracking_error=_ro(tracking_error),
        tau=_ro(tau_arr[sl]),
        tau_command=_ro(tau_cmd[sl]),
        sigma=_ro(recorder.sigma[sl]),
        sigma_step=_ro(recorder.sigma_step[sl]),
        hamiltonian=_ro(hamiltonian),
        lambda_min=_ro(recorder.lambda_min[sl]),
        status=status,
        message=message,
        saturation_count=int(saturation_count),
        saturation_hits=_ro(hits),
        control_rate=control_rate,
        plant_rate=math.nan if adaptive else control_rate * substeps,
        integrator=integrator_name,
        wall_time=time.perf_counter() - wall_start,
        metrics=metrics,
        effort_limit=_ro(plant_robot.effort_limit if given_limit is None else given_limit),
        desired_range=_ro(_desired_range(robot, q_d)),
        position_limits=PositionLimits.from_model(plant_robot.model),
        controller_errors=errors,
        first_controller_error=first_error,
        faults=loop_faults,
    )
    return replace(result, verdict=run_verdict(result))


def _make_plant(
    engine: str,
    robot: RobotModel,
    plant_robot: RobotModel,
    step: float,
    integrator: str,
    matched: Disturbance | None,
    unmatched: Disturbance | None,
    scipy_method: str,
    rtol: float,
    atol: float,
    mujoco_integrator: str,
    mujoco_options: MujocoOptions | None,
) -> SimulatedPlant:
    """The plant of ``engine`` (:data:`ENGINES`), checking that the options fit the engine."""
    if engine not in ENGINES:
        raise ParameterError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine == "pinocchio":
        if mujoco_integrator != "implicitfast" or mujoco_options is not None:
            raise ParameterError("mujoco_integrator and mujoco_options apply to engine='mujoco'")
        return Plant(plant_robot, step, integrator, matched, unmatched, scipy_method, rtol, atol)
    if integrator != "semi-implicit":
        raise ParameterError(
            f"integrator={integrator!r} is the Pinocchio plant's; with engine='mujoco' choose "
            "mujoco_integrator='implicitfast' (the same scheme as 'semi-implicit') or 'rk4'"
        )
    from pbsmc_robot.simulation.mujoco_plant import MujocoPlant

    if plant_robot is not robot and plant_robot.joint_names != robot.joint_names:
        raise ParameterError(f"the plant's joints {plant_robot.joint_names} are not the arm's {robot.joint_names}")
    return MujocoPlant(plant_robot, step, mujoco_integrator, matched, unmatched, source=robot, options=mujoco_options)


def _desired_range(robot: RobotModel, q_d: np.ndarray) -> np.ndarray:
    """Peak-to-peak range of q_d per joint ``(nv,)`` in tangent coordinates (continuous joints unwrapped)."""
    n = q_d.shape[0]
    if n == 0 or not np.all(np.isfinite(q_d)):
        return np.full(robot.nv, np.nan)
    if robot.is_euclidean:
        return np.ptp(q_d, axis=0)
    model = robot.model
    steps = np.zeros((n, robot.nv))
    for k in range(1, n):
        steps[k] = pin.difference(model, q_d[k - 1], q_d[k])
    return np.ptp(np.cumsum(steps, axis=0), axis=0)


def _desired(
    robot: RobotModel,
    controller: Any,
    recorder: _Recorder,
    q: np.ndarray,
    t: np.ndarray,
    clock: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """q_d as the controller sampled it (or from its trajectory) and the true tracking error q (-) q_d.

    With loop faults or held controller errors (``clock``: the true sample times on the
    controller's clock, without the jitter) q_d is the controller's trajectory at those times
    when it has one: the error is then the arm's against the trajectory in real time, not
    against the jittered or held samples.
    """
    n = q.shape[0]
    model = robot.model
    trajectory = getattr(controller, "trajectory", None)
    if recorder.has_q_d and (clock is None or not callable(trajectory)):
        q_d = recorder.q_d[:n].copy()
    else:
        if not callable(trajectory):
            return np.full((n, robot.nq), np.nan), np.full((n, robot.nv), np.nan)
        times = t if clock is None else clock
        q_d = np.array([np.asarray(trajectory(tk)[0], dtype=float) for tk in times]).reshape(n, robot.nq)
    if robot.is_euclidean:
        return q_d, q - q_d
    return q_d, np.array([pin.difference(model, q_d[k], q[k]) for k in range(n)]).reshape(n, robot.nv)


class _Delivery:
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


def _noise(value: float | np.ndarray, name: str, nv: int) -> np.ndarray | None:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise DimensionError(name, (nv,), arr.shape)
    if not (np.all(arr >= 0.0) and np.all(np.isfinite(arr))):
        raise ParameterError(f"{name} must be finite and >= 0, got {arr.tolist()}")
    return arr if np.any(arr > 0.0) else None


def _ro(x: np.ndarray) -> np.ndarray:
    arr = np.array(x)
    arr.setflags(write=False)
    return arr
