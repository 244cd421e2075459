"""Loading arms the way a user expects: grippers locked on request (and listed), every active
mimic joint named in one error, the URDF's own name, joint units, parse errors with lines.

Real URDFs only: example-robot-data's Panda, UR5 and Z1, and small arms written to tmp_path.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_FINGERS, load_arm

from pbsmc_apps import cli
from pbsmc_apps.commands._robots import load_robot
from pbsmc_robot import RobotModel
from pbsmc_robot.exceptions import MimicJointError, ModelError, PbsmcWarning, UnsupportedModelError
from pbsmc_robot.loading import LockedJoint

DRIVEN = ("left_finger_joint", "right_finger_joint")
GRIPPER = ("drive_joint", "left_finger_joint", "right_finger_joint")


def _link(name: str, mass: float = 0.5) -> str:
    return (
        f'<link name="{name}"><inertial><origin xyz="0.05 0 0"/><mass value="{mass}"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
    )


def _joint(name: str, kind: str, parent: str, child: str, extra: str = "", axis: str = "0 0 1") -> str:
    limit = '<limit effort="20" lower="-1.5" upper="1.5" velocity="2"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0.1 0 0"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def _mimic(leader: str) -> str:
    return f'<mimic joint="{leader}" multiplier="1" offset="0"/>'


def _write_robot(path: Path, name: str, *elements: str) -> Path:
    """Write ``<robot name="name">`` holding ``elements`` (one a line) to ``path``; return it."""
    path.write_text("\n".join([f'<robot name="{name}">', *elements, "</robot>"]))
    return path


def _three_joint_chain(tmp_path: Path, name: str, middle: str, middle_extra: str = "") -> Path:
    """Chain base -joint1- a -``middle``- b -wrist- c (``middle_extra`` inside ``middle``), as ``name.urdf``."""
    return _write_robot(
        tmp_path / f"{name}.urdf",
        name,
        _link("base", 2.0),
        _link("a"),
        _link("b"),
        _link("c"),
        _joint("joint1", "revolute", "base", "a"),
        _joint(middle, "revolute", "a", "b", middle_extra, axis="0 1 0"),
        _joint("wrist", "revolute", "b", "c", axis="1 0 0"),
    )


def gripper_arm_urdf(robot_name: str = "two_link_with_gripper") -> str:
    """A 2-joint arm with an xArm-like gripper: drive_joint and two fingers that mimic it.

    The ``<transmission>`` also has ``<joint>`` elements: they are not the kinematic joints.
    """
    parts = [
        f'<?xml version="1.0"?>\n<robot name="{robot_name}">',
        _link("base", 2.0),
        _link("link1"),
        _link("link2"),
        _link("hand", 0.3),
        _link("outer_knuckle", 0.03),
        _link("left_finger", 0.03),
        _link("right_finger", 0.03),
        _joint("joint1", "revolute", "base", "link1"),
        _joint("joint2", "revolute", "link1", "link2", axis="0 1 0"),
        _joint("hand_fix", "fixed", "link2", "hand"),
        _joint("drive_joint", "revolute", "hand", "outer_knuckle", axis="1 0 0"),
        _joint("left_finger_joint", "revolute", "outer_knuckle", "left_finger", _mimic("drive_joint"), "1 0 0"),
        _joint("right_finger_joint", "revolute", "hand", "right_finger", _mimic("drive_joint"), "1 0 0"),
        '<transmission name="t"><joint name="drive_joint"><hardwareInterface>x</hardwareInterface></joint>'
        '<joint name="joint1"/></transmission>',
        "</robot>",
    ]
    return "\n".join(parts) + "\n"


@pytest.fixture
def gripper_urdf(tmp_path: Path) -> Path:
    path = tmp_path / "arm_file_name.urdf"
    path.write_text(gripper_arm_urdf())
    return path


# ----------------------------------------------------------------- mimic: one error, all joints
def test_every_active_mimic_joint_is_named_in_one_error(gripper_urdf: Path) -> None:
    with pytest.raises(MimicJointError) as info:
        RobotModel.from_urdf(gripper_urdf)
    message = str(info.value)
    assert re.search(
        r"'two_link_with_gripper' is not fully actuated: 2 joints follow another joint through a URDF <mimic> tag: "
        r"left_finger_joint \(mimic of drive_joint\), right_finger_joint \(mimic of drive_joint\); "
        r"lock the gripper with lock_grippers=True \(it locks drive_joint, left_finger_joint, right_finger_joint\)",
        message,
    ), message
    assert info.value.joints == dict.fromkeys(DRIVEN, "drive_joint")
    assert info.value.gripper == GRIPPER
    assert isinstance(info.value, UnsupportedModelError)  # callers catching the old class still do


def test_panda_error_names_the_mimic_finger_and_the_fix() -> None:
    with pytest.raises(
        MimicJointError,
        match=r"'panda' is not fully actuated: 1 joint follows another joint through a URDF <mimic> tag: "
        r"panda_finger_joint2 \(mimic of panda_finger_joint1\); lock the gripper with lock_grippers=True "
        r"\(it locks panda_finger_joint1, panda_finger_joint2\)",
    ):
        RobotModel.from_example_robot_data("panda")


def test_locking_the_leader_alone_leaves_its_mimic_active() -> None:
    with pytest.raises(MimicJointError, match=r"1 joint follows.*panda_finger_joint2 \(mimic of panda_finger_joint1\)"):
        RobotModel.from_example_robot_data("panda", locked_joints=["panda_finger_joint1"])


# ------------------------------------------------------------------ lock_grippers: what and why
def test_lock_grippers_on_a_mimic_gripper_urdf(gripper_urdf: Path, rng: np.random.Generator) -> None:
    robot = RobotModel.from_urdf(gripper_urdf, lock_grippers=True)
    assert robot.joint_names == ["joint1", "joint2"]
    assert robot.locked_joints == (
        LockedJoint("drive_joint", "gripper: drives left_finger_joint, right_finger_joint"),
        LockedJoint("left_finger_joint", "mimic of drive_joint"),
        LockedJoint("right_finger_joint", "mimic of drive_joint"),
    )
    by_hand = RobotModel.from_urdf(gripper_urdf, locked_joints=GRIPPER)
    assert by_hand.locked_joints == tuple(LockedJoint(j, "requested") for j in GRIPPER)
    q = robot.random_configuration(rng)
    np.testing.assert_allclose(robot.inertia(q), by_hand.inertia(q), atol=1e-14)
    np.testing.assert_allclose(robot.gravity_torque(q), by_hand.gravity_torque(q), atol=1e-14)
    assert [lock.name for lock in robot.locked_joints] == ["drive_joint", "left_finger_joint", "right_finger_joint"]


def test_lock_grippers_on_the_panda_locks_the_fingers(rng: np.random.Generator) -> None:
    panda = RobotModel.from_example_robot_data("panda", lock_grippers=True)
    assert panda.locked_joints == (
        LockedJoint("panda_finger_joint1", "gripper: drives panda_finger_joint2"),
        LockedJoint("panda_finger_joint2", "mimic of panda_finger_joint1"),
    )
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    q = panda.random_configuration(rng)
    np.testing.assert_allclose(panda.inertia(q), load_arm("panda").inertia(q), atol=1e-14)  # = locked by name
    assert load_arm("panda").locked_joints == tuple(LockedJoint(j, "requested") for j in PANDA_FINGERS)


def test_lock_grippers_leaves_the_ur5_alone() -> None:
    ur5 = RobotModel.from_example_robot_data("ur5", lock_grippers=True)
    assert ur5.locked_joints == () and ur5.nv == 6
    assert ur5.joint_names == load_arm("ur5").joint_names


def test_a_single_jaw_named_gripper_is_locked_by_name() -> None:
    z1 = RobotModel.from_example_robot_data("z1", lock_grippers=True)
    assert z1.locked_joints == (LockedJoint("jointGripper", "gripper (named like one)"),)
    assert z1.nv == 6 and "jointGripper" not in z1.joint_names
    assert RobotModel.from_example_robot_data("z1").nv == 7  # the strict default locks nothing


def test_requested_locks_come_first_and_are_not_repeated() -> None:
    panda = RobotModel.from_example_robot_data(
        "panda", locked_joints=["panda_joint7", "panda_finger_joint2"], lock_grippers=True
    )
    assert panda.locked_joints == (
        LockedJoint("panda_joint7", "requested"),
        LockedJoint("panda_finger_joint2", "requested"),
        LockedJoint("panda_finger_joint1", "gripper: drives panda_finger_joint2"),
    )
    assert panda.nv == 6


def test_a_finger_named_joint_with_an_arm_joint_below_is_kept(tmp_path: Path) -> None:
    """Rule 3 needs a leaf: 'finger_mount' carries the arm's last joint, so it is an arm joint."""
    path = _three_joint_chain(tmp_path, "mount", "finger_mount")
    robot = RobotModel.from_urdf(path, lock_grippers=True)
    assert robot.locked_joints == () and robot.joint_names == ["joint1", "finger_mount", "wrist"]
    # With the wrist locked, finger_mount is a leaf of what moves: then it is a gripper joint.
    robot = RobotModel.from_urdf(path, locked_joints=["wrist"], lock_grippers=True)
    assert [lock.name for lock in robot.locked_joints] == ["wrist", "finger_mount"]


def test_a_mimic_pair_inside_the_arm_chain_is_refused_even_with_lock_grippers(tmp_path: Path) -> None:
    path = _three_joint_chain(tmp_path, "coupled", "elbow", _mimic("joint1"))
    with pytest.raises(
        MimicJointError, match=r"elbow \(mimic of joint1\): a URDF <mimic> pair inside the arm chain"
    ) as info:
        RobotModel.from_urdf(path, lock_grippers=True)
    assert info.value.arm_joints == ("wrist",) and info.value.gripper == ()
    with pytest.raises(MimicJointError, match=r"elbow \(mimic of joint1\); lock them with locked_joints=\['elbow'\]"):
        RobotModel.from_urdf(path)


def test_a_robot_that_is_all_finger_keeps_its_joints_and_says_so() -> None:
    """finger_edu's three joints are all named like a finger: locking them would leave nothing to control."""
    with pytest.warns(
        PbsmcWarning,
        match=r"^not locking the gripper joints finger_base_to_upper_joint, finger_upper_to_middle_joint, "
        r"finger_middle_to_lower_joint of 'finger_edu': locking the gripper would leave no joint to control$",
    ) as record:
        finger = RobotModel.from_example_robot_data("finger_edu", lock_grippers=True)
    assert len(record) == 1 and record[0].filename == __file__  # the warning points at the caller
    assert finger.locked_joints == () and finger.nv == 3
    assert finger.joint_names == RobotModel.from_example_robot_data("finger_edu").joint_names
    # a joint locked by request leaves two: the rest is still all finger, still kept
    with pytest.warns(PbsmcWarning, match=r"joints finger_upper_to_middle_joint, finger_middle_to_lower_joint of"):
        two = RobotModel.from_example_robot_data(
            "finger_edu", locked_joints=["finger_base_to_upper_joint"], lock_grippers=True
        )
    assert two.locked_joints == (LockedJoint("finger_base_to_upper_joint", "requested"),) and two.nv == 2


def _hand_urdf(tmp_path: Path, thumb: bool) -> Path:
    """A hand alone: drive_joint with a finger that mimics it and, with ``thumb``, a thumb_finger_joint."""
    thumb_parts = [_link("thumb", 0.03), _joint("thumb_finger_joint", "revolute", "base", "thumb")] if thumb else []
    return _write_robot(
        tmp_path / f"hand_{thumb}.urdf",
        "hand",
        _link("base", 0.5),
        _link("knuckle", 0.03),
        _link("finger", 0.03),
        *thumb_parts,
        _joint("drive_joint", "revolute", "base", "knuckle", axis="1 0 0"),
        _joint("left_finger_joint", "revolute", "knuckle", "finger", _mimic("drive_joint"), "1 0 0"),
    )


def test_a_hand_alone_locks_its_mimic_pair_and_keeps_a_joint_named_like_a_finger(tmp_path: Path) -> None:
    with pytest.warns(PbsmcWarning, match=r"^not locking the gripper joint thumb_finger_joint of 'hand'"):
        hand = RobotModel.from_urdf(_hand_urdf(tmp_path, thumb=True), lock_grippers=True)
    assert hand.joint_names == ["thumb_finger_joint"]
    assert [lock.name for lock in hand.locked_joints] == ["drive_joint", "left_finger_joint"]


def test_a_mimic_pair_that_is_all_that_moves_is_refused_in_cli_words(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _hand_urdf(tmp_path, thumb=False)
    with pytest.warns(PbsmcWarning, match="not locking the gripper joints drive_joint, left_finger_joint"):
        with pytest.raises(MimicJointError, match=r"left_finger_joint \(mimic of drive_joint\); lock them with"):
            RobotModel.from_urdf(path, lock_grippers=True)
    with pytest.raises(
        UnsupportedModelError,
        match=r"^'hand' is not fully actuated: left_finger_joint \(mimic of drive_joint\) follows another joint "
        r"through a URDF <mimic> tag, and the gripper is all that moves, so locking it would leave no joint to "
        r"control; this library controls fully-actuated arms only$",
    ):
        load_robot(_args("--urdf", str(path)))
    assert capsys.readouterr().err.splitlines() == [
        "note: not locking the gripper joints drive_joint, left_finger_joint of 'hand': locking the gripper would "
        "leave no joint to control"
    ]


def test_from_pinocchio_sees_the_mimic_joints_of_a_mimic_model(gripper_urdf: Path) -> None:
    try:
        model = pin.buildModelFromUrdf(str(gripper_urdf), mimic=True)
    except TypeError:  # pragma: no cover - Pinocchio without mimic support
        pytest.skip("this Pinocchio has no mimic joints")
    with pytest.raises(MimicJointError, match=r"left_finger_joint \(mimic of drive_joint\), right_finger_joint"):
        RobotModel.from_pinocchio(model)
    robot = RobotModel.from_pinocchio(model, lock_grippers=True)
    assert [lock.name for lock in robot.locked_joints] == list(GRIPPER) and robot.nv == 2


def test_locked_joints_survive_pickling() -> None:
    robot = RobotModel.from_example_robot_data("panda", lock_grippers=True)
    copy = pickle.loads(pickle.dumps(robot))
    assert copy.locked_joints == robot.locked_joints and isinstance(copy.locked_joints[0], LockedJoint)


def test_unknown_joints_are_listed_at_once(gripper_urdf: Path) -> None:
    with pytest.raises(ModelError, match=r"cannot lock unknown joints 'nope', 'neither'; joints are \['joint1'"):
        RobotModel.from_urdf(gripper_urdf, locked_joints=["nope", "joint1", "neither"])


# ---------------------------------------------------------------------- name and units
def test_the_name_is_the_urdf_robot_name(gripper_urdf: Path) -> None:
    assert RobotModel.from_urdf(gripper_urdf, lock_grippers=True).name == "two_link_with_gripper"  # not the file's
    assert RobotModel.from_example_robot_data("ur3").name == "ur3"  # the name asked for (its URDF says ur5)


def test_prismatic_joints_are_in_metres_and_newtons(tmp_path: Path) -> None:
    path = _write_robot(
        tmp_path / "gantry.urdf",
        "gantry",
        _link("base", 2.0),
        _link("carriage"),
        _link("arm"),
        '<joint name="rail" type="prismatic"><parent link="base"/><child link="carriage"/>'
        '<axis xyz="1 0 0"/><limit effort="150" lower="0" upper="0.5" velocity="1"/>'
        '<dynamics damping="2.5"/></joint>',
        _joint("shoulder", "revolute", "carriage", "arm"),
    )
    robot = RobotModel.from_urdf(path)
    assert robot.joint_types == ["prismatic", "revolute"]
    assert robot.position_units == ["m", "rad"] and robot.effort_units == ["N", "N m"]
    lines = robot.describe_joints().splitlines()
    assert lines == [
        "rail: prismatic, range [0, 0.5] m, effort limit 150 N, damping 2.5 N s/m",
        "shoulder: revolute, range [-1.5, 1.5] rad, effort limit 20 N m, damping 0 N m s/rad",
    ]


def test_units_on_real_arms() -> None:
    """The Panda's fingers (a PY and an unaligned prismatic joint in Pinocchio) are in m and N."""
    import example_robot_data as erd

    panda = RobotModel.from_pinocchio(erd.load("panda").model)  # a model without mimic joints: all 9 move
    assert panda.joint_types == ["revolute"] * 7 + ["prismatic"] * 2
    assert panda.position_units[-2:] == ["m", "m"] and panda.effort_units[-2:] == ["N", "N"]
    lines = panda.describe_joints().splitlines()
    assert lines[0].startswith("panda_joint1: revolute, range [-2.8973, 2.8973] rad, effort limit 87 N m, damping ")
    assert lines[0].endswith(" N m s/rad")
    assert lines[7].startswith("panda_finger_joint1: prismatic, range [0, 0.04] m, effort limit 100 N, damping ")
    assert lines[7].endswith(" N s/m") and lines[8].startswith("panda_finger_joint2: prismatic")


def test_describe_joints_lists_the_locked_joints_and_why() -> None:
    text = RobotModel.from_example_robot_data("panda", lock_grippers=True).describe_joints()
    assert "panda_joint4: revolute, range [-3.0718, -0.0698] rad, effort limit 87 N m" in text
    assert text.endswith(
        "locked panda_finger_joint1: gripper: drives panda_finger_joint2\n"
        "locked panda_finger_joint2: mimic of panda_finger_joint1"
    )
    kinova = load_arm("kinova").describe_joints()
    assert "j2s6s200_joint_1: continuous, unbounded, effort limit" in kinova


# ------------------------------------------------------------------------- parse errors
BROKEN_XML = """<?xml version="1.0"?>
<robot name="broken">
  <link name="a"/>
  <link name="b"/>
  <joint name="j" type="revolute">
    <parent link="a"/>
    <child link="b"
  </joint>
</robot>
"""


def test_malformed_xml_keeps_the_parser_line(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "broken.urdf"
    path.write_text(BROKEN_XML)
    with pytest.raises(
        ModelError, match=r"could not parse URDF .*broken\.urdf'.*: not well-formed \(invalid token\): line 8, column 2"
    ):
        RobotModel.from_urdf(path)
    path.write_text('<sdf version="1.6">\n<model name="m"/></sdf>\n')
    with pytest.raises(ModelError, match=r"could not parse URDF .*line 1: the root element is <sdf>, not <robot>"):
        RobotModel.from_urdf(path)
    assert capfd.readouterr().err == ""


def test_urdf_errors_name_the_element_and_its_line(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "dangling.urdf"
    lines = ['<robot name="dangling">', _link("a"), _link("b"), _joint("j", "revolute", "a", "missing"), "</robot>"]
    path.write_text("\n".join(lines))
    with pytest.raises(
        ModelError,
        match=r"could not parse URDF .*: Failed to build tree: child link \[missing\] of joint \[j\] not found "
        r"\(joint 'j' is at line 4\)$",
    ):
        RobotModel.from_urdf(path)
    lines[3] = _joint("j", "revolutex", "a", "b")
    path.write_text("\n".join(lines))
    with pytest.raises(ModelError, match=r"Joint \[j\] has no known type \[revolutex\].*\(joint 'j' is at line 4\)"):
        RobotModel.from_urdf(path)
    # The C++ parser's own report (with its source-file lines) does not reach the terminal.
    assert capfd.readouterr().err == ""


# ------------------------------------------------------------------------------ CLI
def _args(*argv: str):
    return cli.build_parser().parse_args(["check-gains", *argv])


def test_cli_locks_the_gripper_and_says_why(gripper_urdf: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = load_robot(_args("--urdf", str(gripper_urdf)))
    assert robot.joint_names == ["joint1", "joint2"]
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "note: locking the gripper joints drive_joint, left_finger_joint, right_finger_joint of "
        "two_link_with_gripper (the arm must be fully actuated; --keep-gripper keeps them):",
        "  drive_joint: gripper: drives left_finger_joint, right_finger_joint",
        "  left_finger_joint: mimic of drive_joint",
        "  right_finger_joint: mimic of drive_joint",
    ]
    robot = load_robot(_args("--robot", "ur5", "--lock-joint", "wrist_3_joint"))
    assert robot.nv == 5 and capsys.readouterr().err == ""  # nothing locked automatically: no notice


def test_cli_loads_a_robot_that_is_all_finger(capsys: pytest.CaptureFixture[str]) -> None:
    """pbsmc simulate --robot finger_edu: the default gripper rule keeps the three finger joints, in one line."""
    robot = load_robot(cli.build_parser().parse_args(["simulate", "--robot", "finger_edu"]))
    assert robot.nv == 3 and robot.locked_joints == ()
    assert capsys.readouterr().err.splitlines() == [
        "note: not locking the gripper joints finger_base_to_upper_joint, finger_upper_to_middle_joint, "
        "finger_middle_to_lower_joint of 'finger_edu': locking the gripper would leave no joint to control"
    ]


def test_cli_errors_use_cli_options(gripper_urdf: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(
        UnsupportedModelError,
        match=r"2 joints follow another joint through a URDF <mimic> tag: left_finger_joint \(mimic of drive_joint\), "
        r"right_finger_joint \(mimic of drive_joint\); leave out --keep-gripper to lock the gripper, or pass "
        r"--lock-joint drive_joint --lock-joint left_finger_joint --lock-joint right_finger_joint$",
    ):
        load_robot(_args("--urdf", str(gripper_urdf), "--keep-gripper"))
    args = ["simulate", "--robot", "panda", "--keep-gripper", "--out", str(tmp_path / "out")]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert "--lock-joint panda_finger_joint1 --lock-joint panda_finger_joint2" in err
    assert "locked_joints" not in err and "lock_grippers" not in err


def test_a_model_pinocchio_cannot_reduce_is_refused_with_the_reason() -> None:
    """so100 has a joint and a link both named 'gripper': Pinocchio's reduction fails; we say why."""
    with pytest.raises(UnsupportedModelError, match="Pinocchio could not lock .*gripper"):
        RobotModel.from_example_robot_data("so100", lock_grippers=True)
