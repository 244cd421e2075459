"""``pbsmc check-model``: does MuJoCo's import of the arm's URDF have Pinocchio's dynamics?

Examples::

    pbsmc check-model --robot ur5
    pbsmc check-model --robot panda --samples 100 --seed 3
    pbsmc check-model --urdf arm.urdf --lock-joint gripper_joint --tolerance 1e-12

MuJoCo's model is built as ``simulate --engine mujoco`` builds it
(:func:`pbsmc_robot.mujoco_model.build_mujoco_model`: the same URDF and locked joints, visuals
and collisions stripped, locked joints fixed at the reference configuration). Its mass matrix
and bias forces are compared with Pinocchio's at ``--samples`` configurations (the neutral
one, then seeded random ones in the joint range, with random velocities). The output: a
PASS or FAIL line with the largest relative errors, where each is largest (configuration,
joints, both values), on a failure the bodies and joints that differ, and what the build
changed (locked joints, massless links, mimic joints, welded bodies). A URDF MuJoCo refuses
(a massless moving link, a non-physical inertia) is reported with its reason. Exit status 0
when both errors are within ``--tolerance``, 1 when not, 2 for a library error (MuJoCo not
installed, a URDF MuJoCo cannot import, a bad command line).
"""

from __future__ import annotations

import argparse
import math

from pbsmc_apps.commands._robots import add_robot_arguments, load_robot

NAME = "check-model"
HELP = "compare MuJoCo's import of the arm's URDF with Pinocchio: mass matrix and bias forces (the mujoco extra)"


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc check-model``."""
    from pbsmc_robot.mujoco_model import DEFAULT_TOLERANCE

    add_robot_arguments(parser, default="ur5")
    parser.add_argument("--samples", type=_count, default=20, help="configurations compared (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random configurations (default 0)")
    parser.add_argument(
        "--tolerance", type=_positive, default=DEFAULT_TOLERANCE,
        help=f"largest relative error of M and of the bias forces that passes (default {DEFAULT_TOLERANCE:g})",
    )  # fmt: skip
    parser.add_argument(
        "--velocity", type=_positive, default=1.0, metavar="RAD_PER_S",
        help="range of the random velocities of the bias forces, rad/s (default 1)",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Load the arm, build MuJoCo's model, compare; 0 on PASS, 1 on FAIL (library errors: ``cli.main``, 2)."""
    from pbsmc_robot.mujoco_model import compare_dynamics, import_mujoco

    mujoco = import_mujoco()  # before anything slow: a missing extra is a clear error
    import pinocchio as pin

    robot = load_robot(args)
    print(
        f"check-model: MuJoCo {mujoco.__version__} against Pinocchio {pin.__version__} on {robot.name} "
        f"({robot.nv} joints: {', '.join(robot.joint_names)})"
    )
    comparison = compare_dynamics(
        robot, samples=args.samples, seed=args.seed, tolerance=args.tolerance, velocity_scale=args.velocity
    )
    lines = comparison.lines()
    for line in lines[1:]:
        print(line)
    for note in comparison.notes:
        print(f"note: {note}")
    print(lines[0])
    return 0 if comparison.passed else 1
