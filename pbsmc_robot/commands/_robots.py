"""Loading the arm named on a command line (``--robot`` or ``--urdf``, ``--lock-joint``)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from pbsmc_robot.model import RobotModel

GRIPPERS = {"panda": ("panda_finger_joint1", "panda_finger_joint2")}
"""Gripper joints locked by default for example-robot-data arms that have them."""


def load_robot(name: str | None, urdf: str | None, locked: Sequence[str] = ()) -> RobotModel:
    """The arm of ``--robot NAME`` or ``--urdf PATH``; grippers of known arms are locked (with a notice)."""
    if urdf:
        return RobotModel.from_urdf(urdf, locked_joints=list(locked))
    if name is None:
        raise SystemExit("give --robot NAME (example-robot-data) or --urdf PATH")
    joints = list(locked)
    if not joints and name in GRIPPERS:
        joints = list(GRIPPERS[name])
        print(f"note: locking the gripper joints of {name}: {', '.join(joints)} (pass --lock-joint to choose)",
              file=sys.stderr)  # fmt: skip
    return RobotModel.from_example_robot_data(name, locked_joints=joints)
