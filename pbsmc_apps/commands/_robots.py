"""The arm named on a command line: ``--robot NAME`` | ``--urdf PATH``, ``--lock-joint J``, ``--keep-gripper``.

Shared by ``pbsmc check-gains``, ``simulate`` and ``compare``. ``--robot`` takes an
example-robot-data name or ``planar`` (the bundled paper arm). The gripper is locked, with a
notice naming each joint and why, unless ``--keep-gripper`` is given: the rule of
``RobotModel.from_urdf(..., lock_grippers=True)`` (mimic joints, the joints they follow,
joints named like a finger, gripper or knuckle, when no arm joint moves below them).
On a robot that is all gripper (example-robot-data's ``finger_edu``) the rule locks nothing
it would leave without a joint to move, and says so in one line. ``--lock-joint`` locks more
joints. Loading errors are worded with these options.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from pbsmc_robot.exceptions import MimicJointError, PbsmcWarning, UnsupportedModelError
from pbsmc_robot.model import RobotModel


def add_robot_arguments(parser: argparse.ArgumentParser, default: str) -> None:
    """``--robot`` / ``--urdf`` (exclusive), ``--lock-joint`` (repeatable) and ``--keep-gripper``."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--robot", default=None,
        help=f"example-robot-data name (ur5, panda, kinova, z1...) or 'planar' (default {default})",
    )  # fmt: skip
    source.add_argument("--urdf", default=None, help="URDF file of the arm")
    parser.add_argument(
        "--lock-joint", action="append", default=None, metavar="JOINT",
        help="lock this joint (repeat); the gripper is locked anyway unless --keep-gripper",
    )  # fmt: skip
    parser.add_argument(
        "--keep-gripper", action="store_true",
        help="do not lock the gripper (mimic joints, the joints they follow, finger/gripper/knuckle joints with "
        "no arm joint below); the arm must then be fully actuated as loaded",
    )  # fmt: skip
    parser.set_defaults(robot_default=default)


def _flags(joints: tuple[str, ...] | list[str]) -> str:
    return " ".join(f"--lock-joint {joint}" for joint in joints)


def cli_message(error: MimicJointError, keep_gripper: bool) -> str:
    """The library's mimic-joint error in command-line terms (``--lock-joint J``, ``--keep-gripper``)."""
    listing = ", ".join(f"{j} (mimic of {leader})" if leader else j for j, leader in error.joints.items())
    if not keep_gripper and not error.arm_joints and not error.gripper:
        return (
            f"{error.robot!r} is not fully actuated: {listing} follow{'s' if len(error.joints) == 1 else ''} another "
            "joint through a URDF <mimic> tag, and the gripper is all that moves, so locking it would leave no joint "
            "to control; this library controls fully-actuated arms only"
        )
    if error.arm_joints or not error.gripper:
        moving = f" (arm joints move with it: {', '.join(error.arm_joints)})" if error.arm_joints else ""
        return (
            f"{error.robot!r}: {listing}: a URDF <mimic> pair inside the arm chain{moving} is a coupled joint, "
            "which this library does not control and the automatic gripper locking leaves alone; lock the "
            "joints you do not need with --lock-joint JOINT or remove the <mimic> tag"
        )
    count = len(error.joints)
    head = (
        f"{error.robot!r} is not fully actuated: {count} joint{'s' if count > 1 else ''} "
        f"follow{'' if count > 1 else 's'} another joint through a URDF <mimic> tag: {listing}"
    )
    lock = "leave out --keep-gripper to lock the gripper, or pass" if keep_gripper else "lock the gripper with"
    return f"{head}; {lock} {_flags(error.gripper)}"


def _notice(robot: RobotModel) -> None:
    auto = [lock for lock in robot.locked_joints if lock.reason != "requested"]
    if not auto:
        return
    joints = f"joints {', '.join(lock.name for lock in auto)}" if len(auto) > 1 else f"joint {auto[0].name}"
    lines = [
        f"note: locking the gripper {joints} of {robot.name} (the arm must be fully actuated; "
        f"--keep-gripper keeps {'them' if len(auto) > 1 else 'it'}):"
    ]
    lines += [f"  {lock.name}: {lock.reason}" for lock in auto]
    print("\n".join(lines), file=sys.stderr)


def load_robot(args: argparse.Namespace) -> RobotModel:
    """The arm of ``--robot`` / ``--urdf`` / ``--lock-joint`` / ``--keep-gripper`` (see the module docstring).

    Raises:
        UnsupportedModelError: Mimic joints left active (``--keep-gripper``) or inside the arm
            chain, worded with the command's options; the library's other loading errors.
    """
    from pbsmc_robot.bundled import bundled_urdf

    locks = list(args.lock_joint or ())
    keep = bool(getattr(args, "keep_gripper", False))
    name = args.robot or getattr(args, "robot_default", "ur5")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if args.urdf:
                robot = RobotModel.from_urdf(args.urdf, locked_joints=locks, lock_grippers=not keep)
            elif name == "planar":
                robot = RobotModel.from_urdf(bundled_urdf("planar_2dof.urdf"), locked_joints=locks,
                                             lock_grippers=not keep)  # fmt: skip
            else:
                robot = RobotModel.from_example_robot_data(name, locked_joints=locks, lock_grippers=not keep)
        except MimicJointError as exc:
            _show(caught)
            raise UnsupportedModelError(cli_message(exc, keep)) from exc
    _show(caught)
    _notice(robot)
    return robot


def _show(caught: list[warnings.WarningMessage]) -> None:
    """The library's loading notices as ``note:`` lines on stderr (e.g. a gripper left active); others re-warned."""
    for w in caught:
        if issubclass(w.category, PbsmcWarning):
            print(f"note: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
