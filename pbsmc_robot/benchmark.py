r"""Speed budget of the control step, as a ratio to Pinocchio's own calls.

``pbsmc bench`` times, in one process, ``controller.compute(q, p, t)`` on the 7-DoF
Panda (fingers locked) and the bare Pinocchio calls the law needs
(``crba`` + ``computeCoriolisMatrix`` + ``computeGeneralizedGravity``), for both
momentum factors, and prints the ratio. Timing: best of ``repeat`` runs of
``number`` calls each (``timeit``), the usual way to suppress scheduler noise.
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
