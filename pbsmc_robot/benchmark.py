r"""Speed budgets: the control step as a ratio to Pinocchio's own calls, and the simulator.

``pbsmc bench`` times, in one process, ``controller.compute(q, p, t)`` on the 7-DoF
Panda (fingers locked) and the bare Pinocchio calls the law needs
(``crba`` + ``computeCoriolisMatrix`` + ``computeGeneralizedGravity``), for both
momentum factors, and prints the ratio. Timing: best of ``repeat`` runs of
``number`` calls each (``timeit``), the usual way to suppress scheduler noise.

It also times a closed loop (:func:`time_simulation`): 10 s of the Panda tracking joint
sinusoids with the symmetric factor and K = k I (Lambda~ = 2k M^-1/2, positive
everywhere), 1 kHz control, plant at 5 kHz, gravity on, and reports the real-time
factor (simulated time / wall time, best of ``repeat`` runs).
"""

from __future__ import annotations

import platform
import timeit
from dataclasses import asdict, dataclass

import numpy as np
import pinocchio as pin

from pbsmc_robot.controllers import PBSMCController
from pbsmc_robot.model import FACTORS, RobotModel
from pbsmc_robot.potentials import NormPotential
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.trajectories import SinusoidTrajectory

PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

PANDA_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
"""The Panda's usual 'ready' configuration, rad (inside every joint range)."""


@dataclass(frozen=True)
class StepTiming:
    """Timing of one control step against the bare Pinocchio calls.

    Attributes:
        robot: Robot name.
        factor: Momentum factor.
        pinocchio_us: crba + computeCoriolisMatrix + computeGeneralizedGravity, microseconds.
        compute_us: ``controller.compute(q, p, t)``, microseconds.
        ratio: ``compute_us / pinocchio_us``.
    """

    robot: str
    factor: str
    pinocchio_us: float
    compute_us: float
    ratio: float


def _best_time_us(func, number: int, repeat: int) -> float:  # noqa: ANN001
    return min(timeit.repeat(func, number=number, repeat=repeat)) / number * 1e6


def time_control_step(
    robot: RobotModel | None = None, number: int = 20000, repeat: int = 7, seed: int = 0
) -> list[StepTiming]:
    """Time the control step on ``robot`` (default: Panda, fingers locked) for both factors.

    The controller tracks joint sinusoids about the neutral pose with
    ``LinearSurface(3 T(q0)^-1)`` (so Lambda~ = 6 I at q0, positive near it) and
    ``NormPotential(2, 1.3, 2)``; the state is near q0 with a random velocity.
    """
    if robot is None:
        robot = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    rng = np.random.default_rng(seed)
    n = robot.nv
    q0 = robot.neutral()
    q = robot.integrate(q0, 0.05 * rng.standard_normal(n))
    v = 0.2 * rng.standard_normal(n)
    p = robot.momentum_from_velocity(q, v)
    model, data = robot.model, robot.data
    trajectory = SinusoidTrajectory(q0, 0.2 * np.ones(n), 1.0, robot=robot)

    def bare() -> None:
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.computeGeneralizedGravity(model, data, q)

    results = []
    for factor in FACTORS:
        gains = 3.0 * robot.momentum_factor_inverse(q0, factor)
        controller = PBSMCController(
            robot, trajectory, LinearSurface(gains), NormPotential(2.0, 1.3, 2.0), factor=factor
        )
        controller.compute(q, p, 0.1)  # compile / warm caches

        def step(controller: PBSMCController = controller) -> None:
            controller.compute(q, p, 0.1)

        # Interleave the two measurements so that both see the same machine state.
        base_us = _best_time_us(bare, number, repeat)
        step_us = _best_time_us(step, number, repeat)
        base_us = min(base_us, _best_time_us(bare, number, repeat))
        results.append(StepTiming(robot.name, factor, base_us, step_us, step_us / base_us))
    return results


def report(timings: list[StepTiming]) -> str:
    """Human-readable table of :func:`time_control_step` results."""
    lines = [
        f"control step on {timings[0].robot} (python {platform.python_version()}, pinocchio {pin.__version__})",
        f"{'factor':<10} {'pinocchio [us]':>15} {'compute [us]':>13} {'ratio':>6}",
    ]
    for t in timings:
        lines.append(f"{t.factor:<10} {t.pinocchio_us:>15.2f} {t.compute_us:>13.2f} {t.ratio:>6.2f}")
    lines.append("pinocchio = crba + computeCoriolisMatrix + computeGeneralizedGravity (bare calls)")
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
    """Time :func:`pbsmc_robot.simulate` on the Panda (default) tracking joint sinusoids.

    Symmetric factor, ``LinearSurface(gain * I)``, ``NormPotential(2, 1.3, 2)``,
    sinusoids of 0.2 rad at 1 rad/s about the ready pose (the start), gravity on.
    A short run first compiles and warms the kernels.
    """
    from pbsmc_robot.simulation import simulate

    if robot is None:
        robot = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
        q_center = PANDA_READY.copy()
    else:
        q_center = robot.neutral()
    n = robot.nv
    trajectory = SinusoidTrajectory(q_center, 0.2 * np.ones(n), 1.0, robot=robot)
    controller = PBSMCController(
        robot, trajectory, LinearSurface(gain, n=n), NormPotential(2.0, 1.3, 2.0), factor="symmetric"
    )
    simulate(robot, controller, 20.0 / control_rate, q0=q_center, control_rate=control_rate, plant_rate=plant_rate)
    runs = [
        simulate(robot, controller, duration, q0=q_center, control_rate=control_rate, plant_rate=plant_rate)
        for _ in range(max(1, repeat))
    ]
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
