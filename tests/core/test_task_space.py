"""End-effector tasks to joint trajectories: the spline follows the task; failures are explained."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

from pbsmc_robot.exceptions import ParameterError, TrajectoryError
from pbsmc_robot.task_space import PlanarTask, joint_trajectory_for_task, task_in_front

UR5_START = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
PANDA_START = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])


def ee_error(robot, traj, task, times) -> float:
    data = robot.model.createData()
    fid = robot.model.getFrameId(robot.end_effector_frame())
    worst = 0.0
    for t in times:
        pin.framesForwardKinematics(robot.model, data, traj(t)[0])
        worst = max(worst, float(np.linalg.norm(data.oMf[fid].translation - task(t))))
    return worst


@pytest.mark.parametrize(("name", "q0"), [("ur5", UR5_START), ("panda", PANDA_START)])
@pytest.mark.parametrize("shape", ["circle", "eight"])
def test_spline_follows_the_task(name: str, q0: np.ndarray, shape: str) -> None:
    robot = load_arm(name)
    task = task_in_front(robot, q0, radius=0.1, omega=1.5, shape=shape)
    traj = joint_trajectory_for_task(robot, task, 3.0, q0)
    assert ee_error(robot, traj, task, np.linspace(0, 3, 301)) < 1e-4
    np.testing.assert_allclose(traj(0.0)[0], q0, atol=1e-12)
    np.testing.assert_allclose(traj(0.0)[1], 0.0, atol=1e-12)  # starts at rest


def test_planar_task_starts_at_rest_and_at_center() -> None:
    task = PlanarTask(np.array([0.4, 0.0, 0.5]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]), radius=0.1)
    np.testing.assert_allclose(task(0.0), task.center)
    h = 1e-6
    assert np.linalg.norm(task(h) - task(0.0)) / h < 1e-4
    assert np.linalg.norm(task(5.0) - task.center) <= 2 * task.radius + 1e-12


def test_joint_limit_violation_is_explained() -> None:
    robot = load_arm("panda")
    task = task_in_front(robot, PANDA_START, radius=0.25, omega=1.0)
    with pytest.raises(TrajectoryError, match=r"(limits|singularity|workspace)"):
        joint_trajectory_for_task(robot, task, 6.0, PANDA_START, limit_margin=0.3)


def test_unreachable_task_is_explained() -> None:
    robot = load_arm("ur5")
    far = PlanarTask(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), radius=2.0)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, UR5_START)
    start = data.oMf[robot.model.getFrameId(robot.end_effector_frame())].translation.copy()
    task = PlanarTask(start, far.axis_u, far.axis_w, radius=2.0)
    with pytest.raises(TrajectoryError, match=r"(workspace|singularity|limits)"):
        joint_trajectory_for_task(robot, task, 4.0, UR5_START)


def test_task_must_start_at_the_end_effector() -> None:
    robot = load_arm("ur5")
    task = PlanarTask(np.array([5.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]))
    with pytest.raises(TrajectoryError, match="away from the end effector"):
        joint_trajectory_for_task(robot, task, 1.0, UR5_START)
    with pytest.raises(ParameterError, match="shape"):
        PlanarTask(np.zeros(3), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]), shape="square")
