r"""Speed budgets: the control step as a ratio to Pinocchio's own calls, and the simulator.

``pbsmc bench`` times, in one process, ``controller.compute(q, p, t)`` on the 7-DoF
Panda (fingers locked) and the bare Pinocchio calls the law needs
(``crba`` + ``computeCoriolisMatrix`` + ``computeGeneralizedGravity``), for both
momentum factors and both discretizations (explicit, implicit), and prints the ratio,
with the median and 99.9th percentile of single calls. The implicit law is also timed with
the input guard off (``Limits(guard="off")``; every other row runs the default guard, which
raises on implausible measurements) and with the torque and torque-rate limits on (the URDF
effort limits and :data:`TORQUE_RATE_LIMIT`, :func:`variant_options`). :func:`time_pose_set`
checks that the step costs the same where Lambda~ is not positive definite (the warning
path). Timing: best of ``repeat`` runs of ``number`` calls each (``timeit``), the usual way to
suppress scheduler noise.

The state observer (:func:`time_observer`, docs/observer.md) is timed per control step the same
way: the running observer's ``observe(q)`` (the read stage) and ``command(tau)``, against the same
bare Pinocchio calls; a row of its own, reported without a budget.

It also times a closed loop (:func:`time_simulation`): 10 s of the Panda tracking joint
sinusoids with the symmetric factor and K = k I (Lambda~ = 2k M^-1/2, positive
everywhere), 1 kHz control, plant at 5 kHz, gravity on, and reports the real-time
factor (simulated time / wall time, best of ``repeat`` runs).

:func:`budget_checks` compares all of it with the budget of the README (:data:`BUDGET_RATIO`,
:data:`BUDGET_IMPLICIT`, :data:`BUDGET_WARNING_PATH`, :data:`BUDGET_REAL_TIME`) and
:func:`budget_report` prints ``pass`` or ``MISS``, one line per check (measured against the
budget, by how much), with the machine's load: the timings are wall times, and on a shared
machine they move with what else runs. :func:`budget_record` is the same for ``bench.json``.
"""

from __future__ import annotations

import math
import os
import platform
import time
import timeit
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.discretization import ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.limits.bundle import Limits
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import NormPotential
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.trajectories import SinusoidTrajectory
from pbsmc_robot.transform import FACTORS, MomentumTransform

PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

PANDA_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
"""The Panda's usual 'ready' configuration, rad (inside every joint range)."""


@dataclass(frozen=True)
class StepTiming:
    """Timing of one control step against the bare Pinocchio calls.

    Attributes:
        robot: Robot name.
        factor: Momentum factor.
        discretization: ``"explicit"`` or ``"implicit"`` (the reaching step, 1 kHz period).
        options: The controller's guard and limits: ``"guard on"`` (the default input guard, no
            limits), ``"guard off"`` (``Limits(guard="off")``) or ``"limits on"`` (the default guard
            and the limits of :func:`variant_options`).
        pinocchio_us: crba + computeCoriolisMatrix + computeGeneralizedGravity, microseconds.
        compute_us: ``controller.compute(q, p, t)``, microseconds (best of the repeats).
        ratio: ``compute_us / pinocchio_us``.
        median_us: Median of single calls timed one by one (``per_call`` of them), microseconds.
        p999_us: 99.9th percentile of the same single calls, microseconds.
    """

    robot: str
    factor: str
    discretization: str
    pinocchio_us: float
    compute_us: float
    ratio: float
    median_us: float = float("nan")
    p999_us: float = float("nan")
    options: str = "guard on"

    @property
    def label(self) -> str:
        """``explicit``, ``implicit``, ``implicit, guard off``, ``implicit, limits on``."""
        return self.discretization if self.options == DEFAULT_OPTIONS else f"{self.discretization}, {self.options}"


DEFAULT_OPTIONS = "guard on"
"""The options of a row without guard or limit options: the default input guard, no limits."""

TORQUE_RATE_LIMIT = 1000.0
"""The torque-rate limit of the ``"limits on"`` rows, N m/s (the Panda's)."""

VARIANTS: tuple[tuple[str, str], ...] = (
    ("explicit", DEFAULT_OPTIONS),
    ("implicit", DEFAULT_OPTIONS),
    ("implicit", "guard off"),
    ("implicit", "limits on"),
)
"""The rows of :func:`time_control_step` per factor: (discretization, options)."""


def variant_options(robot: RobotModel, discretization: str, options: str) -> dict:
    """``PBSMCController`` keywords of a row: the discretization at :data:`PERIOD`, the guard and the limits.

    ``"limits on"``: ``torque_limit`` = the URDF effort limits, ``torque_rate_limit`` =
    :data:`TORQUE_RATE_LIMIT`.

    Raises:
        ParameterError: Unknown ``options``.
    """
    step = ImplicitStep(PERIOD) if discretization == ImplicitStep.name else ExplicitStep(PERIOD)
    kwargs: dict = {"discretization": step}
    if options == "guard off":
        kwargs["limits"] = Limits(guard="off")
    elif options == "limits on":
        kwargs["limits"] = Limits(torque=robot.effort_limit, rate=TORQUE_RATE_LIMIT)
    elif options != DEFAULT_OPTIONS:
        raise ParameterError(f"unknown bench options {options!r}; known: {sorted({o for _, o in VARIANTS})}")
    return kwargs


def _best_time_us(func, number: int, repeat: int) -> float:
    return min(timeit.repeat(func, number=number, repeat=repeat)) / number * 1e6


def _bare_pinocchio(robot: RobotModel, q: np.ndarray, v: np.ndarray) -> Callable[[], None]:
    """The bare Pinocchio calls the law needs at ``(q, v)``: crba, computeCoriolisMatrix, computeGeneralizedGravity."""
    model, data = robot.model, robot.data

    def bare() -> None:
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.computeGeneralizedGravity(model, data, q)

    return bare


def _against_pinocchio(
    step: Callable[[], None], bare: Callable[[], None], number: int, repeat: int, per_call: int
) -> tuple[float, float, float, float]:
    """``(pinocchio_us, step_us, median_us, p999_us)``: best of ``repeat`` x ``number``, interleaved.

    The bare calls are timed before and after the step (the smaller kept), so that both see the
    same machine state; ``per_call`` single steps (0: none, NaN) give the median and the 99.9th percentile.
    """
    base_us = _best_time_us(bare, number, repeat)
    step_us = _best_time_us(step, number, repeat)
    base_us = min(base_us, _best_time_us(bare, number, repeat))
    single = _single_calls_us(step, per_call) if per_call > 0 else np.full(1, np.nan)
    return base_us, step_us, float(np.median(single)), float(np.percentile(single, 99.9))


def _single_calls_us(func, count: int) -> np.ndarray:
    """Wall time of ``count`` single calls of ``func``, one by one, microseconds."""
    clock = time.perf_counter_ns
    out = np.empty(count)
    for i in range(count):
        start = clock()
        func()
        out[i] = clock() - start
    return out * 1e-3


def time_control_step(
    robot: RobotModel | None = None,
    number: int = 20000,
    repeat: int = 7,
    seed: int = 0,
    per_call: int = 100000,
    progress: Callable[[str], None] | None = None,
) -> list[StepTiming]:
    """Time the control step on ``robot`` (default: Panda, fingers locked), both factors and laws.

    The controller tracks joint sinusoids about the neutral pose with
    ``LinearSurface(3 T(q0)^-1)`` (so Lambda~ = 6 I at q0, positive near it) and
    ``NormPotential(2, 1.3, 2)``; the state is near q0 with a random velocity. Both laws are
    called one period (1 ms) later at each call, so that the implicit law's disturbance
    estimate advances as in a control loop, with a sample that changes from call to call
    (:func:`_stepper`). ``per_call`` single calls
    (0: none) give the median and the 99.9th percentile. Rows per factor: :data:`VARIANTS`.
    ``progress`` is called with one line as each factor's rows start.
    """
    if robot is None:
        robot = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    rng = np.random.default_rng(seed)
    n = robot.nv
    q0 = robot.neutral()
    q = robot.integrate(q0, 0.05 * rng.standard_normal(n))
    v = 0.2 * rng.standard_normal(n)
    p = robot.momentum_from_velocity(q, v)
    trajectory = SinusoidTrajectory(q0, 0.2 * np.ones(n), 1.0, robot=robot)
    bare = _bare_pinocchio(robot, q, v)
    results = []
    for factor in FACTORS:
        if progress is not None:
            singles = f", then {per_call} single calls" if per_call > 0 else ""
            progress(
                f"timing the control step, {factor} factor: {len(VARIANTS)} laws, best of {repeat} x {number} calls "
                f"against the bare Pinocchio calls{singles}"
            )
        gains = 3.0 * MomentumTransform(robot, factor).factor_at(q0).T_inv
        for discretization, options in VARIANTS:
            controller = PBSMCController(
                robot, trajectory, LinearSurface(gains), NormPotential(2.0, 1.3, 2.0), factor=factor,
                **variant_options(robot, discretization, options),
            )  # fmt: skip
            step = _stepper(controller, q, p)
            step()  # compile / warm caches
            base_us, step_us, median_us, p999_us = _against_pinocchio(step, bare, number, repeat, per_call)
            results.append(
                StepTiming(
                    robot.name, factor, discretization, base_us, step_us, step_us / base_us, median_us, p999_us,
                    options,
                )
            )  # fmt: skip
    return results


PERIOD = 1e-3
"""Control period of the implicit law in the benchmarks, s (1 kHz)."""


SAMPLE_JITTER = 1e-12
"""Added to p on every other call of :func:`_stepper`, N m s: a real loop's samples change from call to call."""


def _stepper(controller: PBSMCController, q: np.ndarray, p: np.ndarray, clock: list[float] | None = None):
    """A no-argument call of ``compute`` as a control loop makes it: one period later at each call.

    The momentum alternates between ``p`` and ``p +`` :data:`SAMPLE_JITTER`: a controller holds
    its command on a sample that repeats bit for bit while the arm moves (a stale sensor), so a
    bench that repeated one sample would time that shortcut, not the step. ``clock`` (a
    one-element list, s) is the time of the previous call, shared by the steppers of one
    controller so that its time never runs backwards (default: a clock of its own from 0.1 s).
    """
    clock = [0.1] if clock is None else clock
    samples = (p, p + SAMPLE_JITTER)
    count = [0]

    def step() -> None:
        clock[0] += PERIOD
        count[0] ^= 1
        controller.compute(q, samples[count[0]], clock[0])

    return step


@dataclass(frozen=True)
class ObserverTiming:
    """Timing of the state observer's work per control step against the bare Pinocchio calls.

    Attributes:
        robot: Robot name.
        observer: Its name in :data:`pbsmc_robot.observers.state.OBSERVERS` (``"eso"``).
        bandwidth: w_o, rad/s.
        delay_periods: The sensor delay it predicts over, periods (the franka-like sensor's: 1).
        pinocchio_us: crba + computeCoriolisMatrix + computeGeneralizedGravity, microseconds.
        step_us: ``observe(q)`` then ``command(tau)``, microseconds (best of the repeats).
        ratio: ``step_us / pinocchio_us``.
        median_us: Median of single steps timed one by one, microseconds.
        p999_us: 99.9th percentile of the same single steps, microseconds.
    """

    robot: str
    observer: str
    bandwidth: float
    delay_periods: int
    pinocchio_us: float
    step_us: float
    ratio: float
    median_us: float = float("nan")
    p999_us: float = float("nan")


OBSERVER_NAME = "eso"
"""The observer :func:`time_observer` times (the named one of docs/observer.md)."""


def time_observer(
    robot: RobotModel | None = None,
    number: int = 20000,
    repeat: int = 7,
    seed: int = 0,
    per_call: int = 100000,
    delay_periods: int | None = None,
) -> ObserverTiming:
    """Time one control step of the running observer :data:`OBSERVER_NAME` on ``robot`` (default: Panda).

    A step is what the measurement chain does each period (``MeasurementRunner.read``'s observer
    stage and ``commanded``): ``observe(q_meas)``, then ``command(tau)``. The measured q
    alternates between two samples 1e-6 rad apart near the neutral pose (a loop's samples
    change), the torque is gravity there (the estimate stays near rest). With the default delay
    (the franka-like sensor's, one period) a step is two model predictions and one correction.
    Timing as :func:`time_control_step`: best of ``repeat`` x ``number``, interleaved with the bare
    Pinocchio calls, and ``per_call`` single steps (0: none) for the median and the 99.9th percentile.
    """
    from pbsmc_robot.observers.state import OBSERVERS
    from pbsmc_robot.simulation.sensors import sensor_preset

    if robot is None:
        robot = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    description = OBSERVERS[OBSERVER_NAME]
    assert description is not None
    delay = sensor_preset("franka-like").delay_periods if delay_periods is None else delay_periods
    rng = np.random.default_rng(seed)
    n = robot.nv
    q = robot.integrate(robot.neutral(), 0.05 * rng.standard_normal(n))
    v = 0.2 * rng.standard_normal(n)
    samples = (q, robot.integrate(q, np.full(n, 1e-6)))
    tau = pin.computeGeneralizedGravity(robot.model, robot.data, q).copy()
    observer = description.start(robot, PERIOD, delay)
    observer.reset(q, v)
    count = [0]

    def step() -> None:
        count[0] ^= 1
        observer.observe(samples[count[0]])
        observer.command(tau)

    step()  # warm caches
    base_us, step_us, median_us, p999_us = _against_pinocchio(
        step, _bare_pinocchio(robot, q, v), number, repeat, per_call
    )
    return ObserverTiming(
        robot.name, OBSERVER_NAME, description.bandwidth_at(PERIOD), int(delay), base_us, step_us, step_us / base_us,
        median_us, p999_us,
    )  # fmt: skip


def observer_report(timing: ObserverTiming) -> str:
    """The observer's row, in the columns of :func:`report` (no budget: reported only)."""
    label = f"observer {timing.observer}"
    return "\n".join([
        f"state observer on {timing.robot}: {timing.observer}, w_o = {timing.bandwidth:g} rad/s, "
        f"{timing.delay_periods} period{'s' if timing.delay_periods != 1 else ''} of delay predicted over",
        f"{'':<10} {'stage':<20} {'pinocchio [us]':>15} {'step [us]':>13} {'ratio':>6} "
        f"{'median [us]':>12} {'p99.9 [us]':>11}",
        f"{'':<10} {label:<20} {timing.pinocchio_us:>15.2f} {timing.step_us:>13.2f} {timing.ratio:>6.2f} "
        f"{timing.median_us:>12.2f} {timing.p999_us:>11.2f}",
        "step = observe(q) (the read stage) + command(tau), per control period; no budget (reported only)",
    ])  # fmt: skip


def report(timings: list[StepTiming]) -> str:
    """Human-readable table of :func:`time_control_step` results."""
    lines = [
        f"control step on {timings[0].robot} (python {platform.python_version()}, pinocchio {pin.__version__})",
        f"{'factor':<10} {'law':<20} {'pinocchio [us]':>15} {'compute [us]':>13} {'ratio':>6} "
        f"{'median [us]':>12} {'p99.9 [us]':>11}",
    ]
    for t in timings:
        lines.append(
            f"{t.factor:<10} {t.label:<20} {t.pinocchio_us:>15.2f} {t.compute_us:>13.2f} {t.ratio:>6.2f} "
            f"{t.median_us:>12.2f} {t.p999_us:>11.2f}"
        )
    lines += [f"{label} ({factor}): {ratio:.2f}" for factor, label, ratio in implicit_ratios(timings)]
    lines.append("pinocchio = crba + computeCoriolisMatrix + computeGeneralizedGravity (bare calls)")
    lines.append("median and p99.9: single calls timed one by one (time.perf_counter_ns)")
    lines.append(
        f"guard on: the default input guard (raise); guard off: Limits(guard='off'); limits on: Limits(torque=the "
        f"URDF effort limits, rate={TORQUE_RATE_LIMIT:g} N m/s)"
    )
    return "\n".join(lines)


def implicit_ratios(timings: Sequence[StepTiming]) -> list[tuple[str, str, float]]:
    """``(factor, label, ratio)``: each implicit row's time over the explicit law's (default options), per factor.

    The labels read ``implicit / explicit``, ``implicit, guard off / explicit``, ...
    """
    explicit = {t.factor: t for t in timings if t.discretization == "explicit" and t.options == DEFAULT_OPTIONS}
    return [
        (t.factor, f"{t.label} / explicit", t.compute_us / explicit[t.factor].compute_us)
        for t in timings
        if t.discretization == "implicit" and t.factor in explicit
    ]


@dataclass(frozen=True)
class PoseSetTiming:
    """Timing of the control step over a set of random poses, split by whether Lambda~ is PD there.

    Attributes:
        robot: Robot name.
        factor: Momentum factor.
        discretization: ``"explicit"`` or ``"implicit"``.
        gain: The surface is ``LinearSurface(gain * I)``.
        poses: Number of poses; ``not_pd`` of them have Lambda~ not positive definite.
        not_pd: See ``poses``.
        pd_us: Median over the PD poses of the best time of ``calls`` calls at each, microseconds.
        not_pd_us: The same over the other poses (the warning path), microseconds.
        pinocchio_us: Median of the bare Pinocchio calls over all poses, microseconds.
        slowdown: ``not_pd_us / pd_us``.
    """

    robot: str
    factor: str
    discretization: str
    gain: float
    poses: int
    not_pd: int
    pd_us: float
    not_pd_us: float
    pinocchio_us: float
    slowdown: float


def time_pose_set(
    robot: RobotModel | None = None,
    factor: str = "cholesky",
    gain: float = 3.0,
    poses: int = 200,
    calls: int = 200,
    seed: int = 1,
) -> list[PoseSetTiming]:
    """Whether the step costs the same where Lambda~ is not PD (warning path) as where it is.

    With the Cholesky factor and K = 3 I, Lambda~ is indefinite on much of the Panda's joint
    space. For each random pose (uniform in the joint limits, random velocity) the best of
    ``calls`` calls is kept; medians are taken over the PD and the non-PD poses, for both laws.
    """
    import warnings

    from pbsmc_robot.exceptions import LambdaNotPositiveWarning

    if robot is None:
        robot = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    rng = np.random.default_rng(seed)
    n = robot.nv
    trajectory = SinusoidTrajectory(robot.neutral(), 0.2 * np.ones(n), 1.0, robot=robot)
    states = []
    for _ in range(poses):
        q = robot.random_configuration(rng)
        v = 0.2 * rng.standard_normal(n)
        states.append((q, v, robot.momentum_from_velocity(q, v)))
    bare_us = [_best_time_us(_bare_pinocchio(robot, q, v), calls, 3) for q, v, _ in states]
    results = []
    for discretization in ("explicit", "implicit"):
        controller = PBSMCController(
            robot, trajectory, LinearSurface(gain, n=n), NormPotential(2.0, 1.3, 2.0), factor=factor,
            **variant_options(robot, discretization, DEFAULT_OPTIONS),
        )  # fmt: skip
        pd_times: list[float] = []
        not_pd_times: list[float] = []
        clock = [0.1]  # one clock across the poses: the controller's time runs forward
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LambdaNotPositiveWarning)
            for q, _, p in states:
                step = _stepper(controller, q, p, clock)
                step()
                before = controller.lambda_violations
                step()
                is_pd = controller.lambda_violations == before
                (pd_times if is_pd else not_pd_times).append(_best_time_us(step, calls, 3))
        pd_us = float(np.median(pd_times)) if pd_times else float("nan")
        not_pd_us = float(np.median(not_pd_times)) if not_pd_times else float("nan")
        results.append(
            PoseSetTiming(
                robot.name, factor, discretization, gain, poses, len(not_pd_times), pd_us, not_pd_us,
                float(np.median(bare_us)), not_pd_us / pd_us,
            )
        )  # fmt: skip
    return results


def pose_set_report(timings: list[PoseSetTiming]) -> str:
    """Human-readable account of :func:`time_pose_set`."""
    first = timings[0]
    lines = [
        f"pose set on {first.robot}: {first.poses} random poses, {first.factor} factor, K = {first.gain:g} I "
        f"(Lambda~ not PD at {first.not_pd} of them), pinocchio {first.pinocchio_us:.2f} us (median)",
        f"{'law':<9} {'PD [us]':>8} {'not PD [us]':>12} {'not PD / PD':>12}",
    ]
    for t in timings:
        lines.append(f"{t.discretization:<9} {t.pd_us:>8.2f} {t.not_pd_us:>12.2f} {t.slowdown:>12.2f}")
    return "\n".join(lines)


def as_dict(timings: list[StepTiming]) -> list[dict]:
    """JSON-ready form of the timings."""
    return [asdict(t) for t in timings]


@dataclass(frozen=True)
class SimulationTiming:
    """Wall time of a closed-loop simulation.

    Attributes:
        robot: Robot name.
        factor: Momentum factor.
        duration: Simulated time, s.
        control_rate: Controller rate, Hz.
        plant_rate: Plant integration rate, Hz.
        wall_time: Best wall time over the repeats, s.
        real_time_factor: ``duration / wall_time``.
        status: Simulation status (``"ok"`` expected).
        tracking_rmse_max: Largest per-joint tracking RMSE after the settling time, rad.
    """

    robot: str
    factor: str
    duration: float
    control_rate: float
    plant_rate: float
    wall_time: float
    real_time_factor: float
    status: str
    tracking_rmse_max: float


def time_simulation(
    robot: RobotModel | None = None,
    duration: float = 10.0,
    control_rate: float = 1000.0,
    plant_rate: float = 5000.0,
    gain: float = 3.0,
    repeat: int = 3,
) -> SimulationTiming:
    """Time :func:`pbsmc_robot.simulation.simulator.simulate` on the Panda (default) tracking joint sinusoids.

    Symmetric factor, ``LinearSurface(gain * I)``, ``NormPotential(2, 1.3, 2)``,
    sinusoids of 0.2 rad at 1 rad/s about the ready pose (the start), gravity on.
    A short run first compiles and warms the kernels.
    """
    from pbsmc_robot.simulation.plant import PinocchioPlant
    from pbsmc_robot.simulation.simulator import simulate

    if robot is None:
        robot = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
        q_center = PANDA_READY.copy()
    else:
        q_center = robot.neutral()
    n = robot.nv
    trajectory = SinusoidTrajectory(q_center, 0.2 * np.ones(n), 1.0, robot=robot)
    controller = PBSMCController(robot, trajectory, LinearSurface(gain, n=n), NormPotential(2.0, 1.3, 2.0),
                                 factor="symmetric", discretization=ExplicitStep(1.0 / control_rate))  # fmt: skip
    plant = PinocchioPlant(robot, plant_rate=plant_rate)
    simulate(controller, 20.0 / control_rate, q0=q_center, plant=plant)
    runs = [simulate(controller, duration, q0=q_center, plant=plant) for _ in range(max(1, repeat))]
    best = min(runs, key=lambda result: result.wall_time)
    return SimulationTiming(
        robot=robot.name,
        factor="symmetric",
        duration=best.duration,
        control_rate=best.control_rate,
        plant_rate=best.plant_rate,
        wall_time=best.wall_time,
        real_time_factor=best.real_time_factor,
        status=best.status,
        tracking_rmse_max=float(np.max(best.metrics.tracking_rmse)),
    )


def simulation_report(timing: SimulationTiming) -> str:
    """One-paragraph account of :func:`time_simulation`."""
    return (
        f"closed loop on {timing.robot} ({timing.factor} factor): {timing.duration:g} s simulated, "
        f"{timing.control_rate:g} Hz control, plant at {timing.plant_rate:g} Hz\n"
        f"wall time {timing.wall_time:.3f} s, real-time factor {timing.real_time_factor:.1f}x "
        f"(status {timing.status}, tracking RMSE {timing.tracking_rmse_max:.2e} rad)"
    )


# --------------------------------------------------------------------------------- budget

BUDGET_RATIO = {"cholesky": 3.0, "symmetric": 4.0}
"""Largest ratio of the explicit law's step to the bare Pinocchio calls, per factor (README)."""
BUDGET_IMPLICIT = 1.5
"""Largest ratio of an implicit row's step to the explicit law's (README)."""
BUDGET_WARNING_PATH = 1.2
"""Largest ratio of the step where Lambda~ is not PD to where it is (README)."""
BUDGET_REAL_TIME = 10.0
"""Smallest real-time factor of the Panda's closed loop (README)."""


@dataclass(frozen=True)
class BudgetCheck:
    """One figure against its budget.

    Attributes:
        name: What was measured, e.g. ``"cholesky explicit / pinocchio"``.
        measured: The figure.
        bound: The budget.
        at_most: True: the figure must be at most ``bound``; False: at least.
    """

    name: str
    measured: float
    bound: float
    at_most: bool = True

    @property
    def passed(self) -> bool:
        """Within the budget (a NaN figure is not)."""
        return self.measured <= self.bound if self.at_most else self.measured >= self.bound

    @property
    def excess(self) -> float:
        """``measured / bound - 1``: how far above (> 0) or below (< 0) the budget the figure is."""
        return self.measured / self.bound - 1.0

    def line(self) -> str:
        """``  pass  symmetric explicit / pinocchio 3.21 <= 4 (20% under)``, ``  MISS  ... 4.13 > 3 (38% over)``."""
        if math.isnan(self.measured):
            return f"  MISS  {self.name}: not measured (budget {'<=' if self.at_most else '>='} {self.bound:g})"
        relation = ("<=" if self.passed else ">") if self.at_most else (">=" if self.passed else "<")
        verdict = "pass" if self.passed else "MISS"
        return f"  {verdict}  {self.name} {self.measured:.3g} {relation} {self.bound:g} ({_by(self.excess)})"


def _by(excess: float) -> str:
    """``38% over``, ``75% under``, ``0.4% over``, ``at the budget``."""
    percent = abs(excess) * 100.0
    if percent == 0.0:
        return "at the budget"
    amount = f"{percent:.1f}" if percent < 1.0 else f"{percent:.0f}"
    return f"{amount}% {'over' if excess > 0 else 'under'}"


def budget_checks(
    timings: Sequence[StepTiming],
    poses: Sequence[PoseSetTiming] | None = None,
    simulation: SimulationTiming | None = None,
) -> list[BudgetCheck]:
    """Every measured figure against its budget (:data:`BUDGET_RATIO`, ...); what was not timed is left out."""
    checks = [
        BudgetCheck(f"{t.factor} explicit / pinocchio", t.ratio, BUDGET_RATIO[t.factor])
        for t in timings
        if t.discretization == "explicit" and t.options == DEFAULT_OPTIONS and t.factor in BUDGET_RATIO
    ]
    checks += [
        BudgetCheck(f"{label} ({factor})", ratio, BUDGET_IMPLICIT) for factor, label, ratio in implicit_ratios(timings)
    ]
    checks += [
        BudgetCheck(f"warning path, {p.discretization} ({p.factor}): not PD / PD", p.slowdown, BUDGET_WARNING_PATH)
        for p in poses or ()
        if not math.isnan(p.slowdown)  # every pose PD or none: nothing to compare
    ]
    if simulation is not None:
        checks.append(BudgetCheck("real-time factor", simulation.real_time_factor, BUDGET_REAL_TIME, at_most=False))
    return checks


def load_average() -> tuple[float, float, float] | None:
    """The machine's 1, 5 and 15 min load averages, or None where the OS has none."""
    try:
        return os.getloadavg()
    except (AttributeError, OSError):  # pragma: no cover - not on Linux
        return None


def budget_report(checks: Sequence[BudgetCheck], load_before: tuple[float, float, float] | None = None) -> str:
    """``budget (README): pass (m checks)`` or ``MISS (n of m checks)``, one line per check, the machine's load."""
    failed = [c for c in checks if not c.passed]
    head = (
        f"budget (README): pass ({len(checks)} checks)"
        if not failed
        else f"budget (README): MISS ({len(failed)} of {len(checks)} checks)"
    )
    lines = [head, *(c.line() for c in checks)]
    cores = os.cpu_count() or 1
    after = load_average()
    if load_before is not None and after is not None:
        lines.append(
            f"load average {load_before[0]:.2f} before, {after[0]:.2f} after, on {cores} cores"
            + (" (loaded: other processes shared the cores)" if max(load_before[0], after[0]) > 0.5 * cores else "")
        )
    lines.append(
        "these are wall times: on a shared or loaded machine they move by 10% or more between runs; rerun "
        "on a quiet machine before reading a MISS as a regression"
    )
    return "\n".join(lines)


def budget_record(checks: Sequence[BudgetCheck], load_before: tuple[float, float, float] | None = None) -> dict:
    """The checks as written to ``bench.json``.

    ``passed``, one record per check (its fields, ``passed``, ``excess`` and the printed ``line``),
    the load averages before and now, the cores.
    """
    return {
        "passed": all(c.passed for c in checks),
        "checks": [{**asdict(c), "passed": c.passed, "excess": c.excess, "line": c.line().strip()} for c in checks],
        "load_average_before": load_before,
        "load_average_after": load_average(),
        "cores": os.cpu_count(),
    }
