r"""End-effector tasks turned into smooth joint trajectories (closed-loop IK, then a spline).

A task is an end-effector path :math:`x^d(t)` (a circle or a figure eight in a plane in
front of the arm, starting at rest). :func:`joint_trajectory_for_task` solves inverse
kinematics at knot times by damped least squares on Pinocchio's frame Jacobians
(position, plus the initial orientation held constant when the arm has six or more
joints), warm-started from the previous knot, with a null-space pull toward the start
pose on redundant arms. The knots become a :class:`~pbsmc_robot.trajectories.SplineTrajectory`
(exact velocities and accelerations). The result is checked, not assumed: every knot must
reach the task within tolerance, stay inside the joint limits with a margin, and keep the
task Jacobian's smallest singular value above a floor; otherwise
:class:`~pbsmc_robot.exceptions.TrajectoryError` says which knot, which joint or how
close to a singularity, so the user can move or shrink the task.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import ParameterError, TrajectoryError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import SplineTrajectory

TaskPath = Callable[[float], np.ndarray]
"""``t -> x_d (3,)``: end-effector position in the world frame, m."""


@dataclass(frozen=True)
class PlanarTask:
    r"""A circle or figure eight in a plane, started from rest.

    :math:`x^d(t) = c + \rho\,(u\,f_1(\theta) + w\,f_2(\theta))` with the phase
    :math:`\theta(t) = \omega\,(t - \tau(1 - e^{-t/\tau}))` (zero speed at t = 0, full speed
    after a few :math:`\tau`). Circle: :math:`(f_1, f_2) = (\cos\theta - 1, \sin\theta)`, so
    the path starts at c. Figure eight: :math:`(\sin\theta, \sin\theta\cos\theta)`.

    Attributes:
        center: Start point c ``(3,)``, m.
        axis_u, axis_w: Orthonormal in-plane directions ``(3,)``.
        radius: :math:`\rho`, m.
        omega: :math:`\omega`, rad/s.
        ramp: :math:`\tau`, s.
        shape: ``"circle"`` or ``"eight"``.
    """

    center: np.ndarray
    axis_u: np.ndarray
    axis_w: np.ndarray
    radius: float = 0.1
    omega: float = 1.0
    ramp: float = 0.3
    shape: str = "circle"

    def __post_init__(self) -> None:
        if self.shape not in ("circle", "eight"):
            raise ParameterError(f"task shape must be 'circle' or 'eight', got {self.shape!r}")
        if not (self.radius > 0 and self.omega > 0 and self.ramp > 0):
            raise ParameterError("task radius, omega and ramp must be positive")

    def phase(self, t: float) -> float:
        r""":math:`\theta(t)`, rad."""
        return self.omega * (t - self.ramp * (1.0 - np.exp(-t / self.ramp)))

    def __call__(self, t: float) -> np.ndarray:
        th = self.phase(t)
        if self.shape == "circle":
            a, b = np.cos(th) - 1.0, np.sin(th)
        else:
            a, b = np.sin(th), np.sin(th) * np.cos(th)
        return self.center + self.radius * (a * self.axis_u + b * self.axis_w)


def task_in_front(
    robot: RobotModel, q_start: np.ndarray, frame: str | None = None, radius: float = 0.1, omega: float = 1.0,
    shape: str = "circle",
) -> PlanarTask:  # fmt: skip
    """A vertical-plane task through the end effector at ``q_start``, facing the arm's base.

    The plane contains the vertical axis and is normal to the horizontal direction from
    the base to the end effector (for a planar horizontal arm, the horizontal plane).
    """
    name = frame or robot.end_effector_frame()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q_start, float))
    start = data.oMf[robot.model.getFrameId(name)].translation.copy()
    horizontal = np.array([start[0], start[1], 0.0])
    if np.linalg.norm(horizontal) < 1e-6:
        horizontal = np.array([1.0, 0.0, 0.0])
    normal = horizontal / np.linalg.norm(horizontal)
    vertical = np.array([0.0, 0.0, 1.0])
    moves_vertically = _frame_reaches_direction(robot, q_start, name, vertical)
    if moves_vertically:
        axis_u, axis_w = np.cross(vertical, normal), vertical
    else:  # a horizontal arm: circle in the horizontal plane
        axis_u, axis_w = normal, np.cross(vertical, normal)
    return PlanarTask(start, axis_u, axis_w, radius=radius, omega=omega, shape=shape)


def _frame_reaches_direction(robot: RobotModel, q: np.ndarray, frame: str, direction: np.ndarray) -> bool:
    data = robot.model.createData()
    jac = pin.computeFrameJacobian(
        robot.model, data, np.asarray(q, float), robot.model.getFrameId(frame), pin.LOCAL_WORLD_ALIGNED
    )
    return bool(np.linalg.norm(direction @ jac[:3]) > 1e-6)


def joint_trajectory_for_task(
    robot: RobotModel,
    task: TaskPath,
    duration: float,
    q_start: np.ndarray,
    *,
    frame: str | None = None,
    knots_per_second: float = 100.0,
    tolerance: float = 1e-6,
    limit_margin: float = 0.05,
    min_singular_value: float = 1e-2,
    hold_orientation: bool | None = None,
) -> SplineTrajectory:
    """Closed-loop IK of ``task`` at knot times, then a clamped cubic spline through them.

    Args:
        robot: The arm.
        task: ``t -> x_d (3,)`` world position of ``frame``, m; ``task(0)`` must be the
            frame's position at ``q_start``.
        duration: Task length, s.
        q_start: Start configuration ``(nq,)``.
        frame: End-effector frame (default :meth:`RobotModel.end_effector_frame`).
        knots_per_second: IK knots per second (the spline interpolates between them).
        tolerance: Position residual (m) each knot must reach.
        limit_margin: Distance (rad or m) every knot keeps from the joint limits.
        min_singular_value: Floor on the task Jacobian's smallest singular value.
        hold_orientation: Keep the start orientation (default: when nv >= 6).

    Raises:
        TrajectoryError: A knot cannot be reached, leaves the joint limits, or comes
            closer to a singularity than allowed (the message names the time and why).
    """
    if not duration > 0:
        raise ParameterError(f"duration must be positive, got {duration}")
    model = robot.model
    data = model.createData()
    name = frame or robot.end_effector_frame()
    if not model.existFrame(name):
        raise ParameterError(f"unknown frame {name!r} of {robot.name!r}")
    fid = model.getFrameId(name)
    q = np.asarray(q_start, dtype=float).copy()
    pin.framesForwardKinematics(model, data, q)
    rotation0 = data.oMf[fid].rotation.copy()
    gap = np.linalg.norm(data.oMf[fid].translation - task(0.0))
    if gap > 1e-6:
        raise TrajectoryError(f"the task starts {gap:.3g} m away from the end effector at q_start")
    orient = robot.nv >= 6 if hold_orientation is None else hold_orientation
    lo, hi = robot.tangent_bounds()
    q_ref = robot.neutral()
    count = max(2, int(np.ceil(duration * knots_per_second)) + 1)
    times = np.linspace(0.0, duration, count)
    knots = [q.copy()]
    for t in times[1:]:
        q = _solve_ik(robot, data, fid, task(t), rotation0 if orient else None, q, q_start, tolerance)
        residual = np.linalg.norm(data.oMf[fid].translation - task(t))
        if residual > tolerance:
            raise TrajectoryError(
                f"IK does not reach the task at t = {t:.3f} s (residual {residual:.2e} m): "
                "the path leaves the workspace"
            )
        dq = pin.difference(model, q_ref, q)
        bounded = np.isfinite(lo) & (hi - lo < 2 * np.pi - 1e-9)
        low_hit = bounded & (dq < lo + limit_margin)
        high_hit = bounded & (dq > hi - limit_margin)
        if np.any(low_hit | high_hit):
            j = int(np.flatnonzero(low_hit | high_hit)[0])
            raise TrajectoryError(
                f"the task needs joint {robot.joint_names[j]!r} at {dq[j]:.3f}, within {limit_margin} of its limits "
                f"[{lo[j]:.3f}, {hi[j]:.3f}] at t = {t:.3f} s: move or shrink the task"
            )
        jac = _task_jacobian(model, data, fid, q, orient)
        smallest = float(np.linalg.svd(jac, compute_uv=False)[-1])
        if smallest < min_singular_value:
            raise TrajectoryError(
                f"the task comes near a singularity at t = {t:.3f} s (smallest singular value of the task "
                f"Jacobian {smallest:.2e} < {min_singular_value}): move the task away from it"
            )
        knots.append(q.copy())
    return SplineTrajectory(times, np.array(knots), robot=robot)


def _task_jacobian(model: pin.Model, data: pin.Data, fid: int, q: np.ndarray, orient: bool) -> np.ndarray:
    jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    if orient:
        return jac
    rows = jac[:3]
    return rows[np.linalg.norm(rows, axis=1) > 1e-12]


def _solve_ik(
    robot: RobotModel,
    data: pin.Data,
    fid: int,
    target: np.ndarray,
    rotation: np.ndarray | None,
    q0: np.ndarray,
    q_posture: np.ndarray,
    tolerance: float,
    iterations: int = 100,
    damping: float = 1e-6,
) -> np.ndarray:
    model = robot.model
    q = q0.copy()
    for _ in range(iterations):
        pin.framesForwardKinematics(model, data, q)
        pose = data.oMf[fid]
        err_pos = target - pose.translation
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        if rotation is not None:
            err_rot = pin.log3(rotation @ pose.rotation.T)
            err = np.concatenate([err_pos, err_rot])
            if np.linalg.norm(err_pos) < 0.1 * tolerance and np.linalg.norm(err_rot) < 1e-6:
                break
        else:
            jac = jac[:3]
            err = err_pos
            if np.linalg.norm(err_pos) < 0.1 * tolerance:
                break
        jjt = jac @ jac.T + damping * np.eye(jac.shape[0])
        step = jac.T @ np.linalg.solve(jjt, err)
        # Null-space pull toward the start pose on redundant arms.
        posture = pin.difference(model, q, q_posture)
        null = np.eye(robot.nv) - jac.T @ np.linalg.solve(jjt, jac)
        q = pin.integrate(model, q, step + 0.1 * null @ posture)
    pin.framesForwardKinematics(model, data, q)
    return q
