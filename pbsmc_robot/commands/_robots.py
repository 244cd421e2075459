"""The arm named on a command line: ``--robot NAME`` | ``--urdf PATH``, ``--lock-joint J``.

Shared by ``pbsmc check-gains``, ``simulate`` and ``compare``. ``--robot`` takes an
example-robot-data name or ``planar`` (the bundled paper arm). Joints of mimic pairs
(grippers) are locked automatically, with a notice, unless ``--lock-joint`` is given: the
arm must be fully actuated.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ElementTree

from pbsmc_robot.model import RobotModel


def add_robot_arguments(parser: argparse.ArgumentParser, default: str) -> None:
    """``--robot`` / ``--urdf`` (exclusive) and ``--lock-joint`` (repeatable)."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--robot", default=None,
        help=f"example-robot-data name (ur5, panda, kinova, z1...) or 'planar' (default {default})",
    )  # fmt: skip
    source.add_argument("--urdf", default=None, help="URDF file of the arm")
    parser.add_argument(
        "--lock-joint", action="append", default=None, metavar="JOINT",
        help="lock this joint (repeat); default: lock mimic gripper joints with a notice",
    )  # fmt: skip
    parser.set_defaults(robot_default=default)


def gripper_joints(urdf_path: str) -> list[str]:
    """Joints of mimic pairs in a URDF (the mimicking joint and the one it follows), in file order."""
    try:
        root = ElementTree.parse(urdf_path).getroot()
    except (ElementTree.ParseError, OSError):
        return []
    found: list[str] = []
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            for name in (mimic.get("joint", ""), joint.get("name", "")):
                if name and name not in found:
                    found.append(name)
    return found


def _notice(joints: list[str], what: str) -> None:
    print(
        f"note: locking the gripper joints {', '.join(joints)}{what} (a mimic pair: the arm must be fully "
        "actuated); pass --lock-joint to choose",
        file=sys.stderr,
    )


def load_robot(args: argparse.Namespace) -> RobotModel:
    """The arm of ``--robot`` / ``--urdf`` / ``--lock-joint`` (see the module docstring)."""
    from pbsmc_robot.exceptions import UnsupportedModelError
    from pbsmc_robot.quickstart import bundled_urdf

    locks = args.lock_joint
    if args.urdf:
        if locks is None:
            locks = gripper_joints(args.urdf)
            if locks:
                _notice(locks, "")
        return RobotModel.from_urdf(args.urdf, locked_joints=locks)
    name = args.robot or getattr(args, "robot_default", "ur5")
    if name == "planar":
        return RobotModel.from_urdf(bundled_urdf("planar_2dof.urdf"), locked_joints=locks or ())
    try:
        return RobotModel.from_example_robot_data(name, locked_joints=locks or ())
    except UnsupportedModelError:
        if locks is not None:
            raise
        import example_robot_data as erd

        auto = gripper_joints(str(getattr(erd.load(name), "urdf", "") or ""))
        if not auto:
            raise
        _notice(auto, f" of {name}")
        return RobotModel.from_example_robot_data(name, locked_joints=auto)
