"""Baseline controllers against the closed loops they are designed for, along Pinocchio's ABA."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import ARMS, load_arm

import pbsmc_robot as pr
from pbsmc_robot import RobotModel
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError

H = 1e-6


def trajectory(robot: RobotModel) -> pr.SinusoidTrajectory:
    return pr.SinusoidTrajectory(
        robot.neutral(), 0.3 * np.ones(robot.nv), np.linspace(0.7, 1.3, robot.nv), 0.2, robot=robot
    )


def flow(robot: RobotModel, controller, q: np.ndarray, v: np.ndarray, t: float, quantity, h: float = H):
    """quantity(q, v, t) now and its time derivative along the closed loop (central differences)."""
    tau = controller.compute_from_velocity(q, v, t)
    a = pin.aba(robot.model, robot.data, q, v, tau - robot.damping * v)

    def at(s: float) -> np.ndarray:
        return np.asarray(quantity(robot.integrate(q, s * v + 0.5 * s * s * a), v + s * a, t + s))

    return np.asarray(quantity(q, v, t)), (at(h) - at(-h)) / (2 * h)


def errors(robot: RobotModel, traj, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    q_d, qd_d, _ = traj(t)
    return robot.difference(q_d, q), v - qd_d


def random_state(robot: RobotModel, rng: np.random.Generator):
    return robot.random_configuration(rng), rng.normal(size=robot.nv), float(rng.uniform(0, 5))


@pytest.mark.parametrize("name", ARMS)
def test_computed_torque_gives_linear_error_dynamics(name: str, rng: np.random.Generator) -> None:
    robot = load_arm(name)
    traj = trajectory(robot)
    kp, kd = np.linspace(20, 40, robot.nv), np.linspace(5, 9, robot.nv)
    ctrl = ComputedTorqueController(robot, traj, kp, kd, limits=pr.Limits(guard="off"))
    q, v, t = random_state(robot, rng)
    (e, de), rate = flow(robot, ctrl, q, v, t, lambda qs, vs, ts: np.stack(errors(robot, traj, qs, vs, ts)))
    np.testing.assert_allclose(rate[1], -kd * de - kp * e, atol=1e-5 * max(1.0, np.abs(kp * e).max()))


@pytest.mark.parametrize("name", ARMS)
def test_pd_gravity_storage_decreases_by_damping(name: str, rng: np.random.Generator) -> None:
    """Regulation: V = v^T M v / 2 + e^T Kp e / 2, dV/dt = -v^T (Kd + D0) v."""
    robot = load_arm(name)
    target = robot.integrate(robot.neutral(), 0.2 * np.ones(robot.nv))
    kp, kd = 30.0, 4.0
    ctrl = PDGravityController(robot, pr.ConstantTrajectory(target, robot.nv), kp, kd, limits=pr.Limits(guard="off"))
    q, v, t = random_state(robot, rng)

    def storage(qs: np.ndarray, vs: np.ndarray, ts: float) -> float:
        e = robot.difference(target, qs)
        return 0.5 * vs @ robot.inertia(qs) @ vs + 0.5 * kp * e @ e

    # Kp on the Kinova's light wrist gives accelerations ~1e4 rad/s^2: a smaller step keeps
    # the O(h^2) error of the central difference below the tolerance.
    _, rate = flow(robot, ctrl, q, v, t, storage, h=1e-7)
    expected = -v @ ((kd + robot.damping) * v)
    assert float(rate) == pytest.approx(expected, rel=1e-5, abs=1e-7)


@pytest.mark.parametrize("name", ARMS)
def test_slotine_li_closed_loop(name: str, rng: np.random.Generator) -> None:
    """M s_dot = -(C + D0 + Kd) s along the plant."""
    robot = load_arm(name)
    traj = trajectory(robot)
    slope, kd = 3.0, 5.0
    ctrl = SlotineLiController(robot, traj, slope, kd, limits=pr.Limits(guard="off"))
    q, v, t = random_state(robot, rng)

    def s_of(qs: np.ndarray, vs: np.ndarray, ts: float) -> np.ndarray:
        e, de = errors(robot, traj, qs, vs, ts)
        return de + slope * e

    s, rate = flow(robot, ctrl, q, v, t, s_of)
    M = robot.inertia(q)
    expected = np.linalg.solve(M, -(robot.coriolis(q, v) + robot.damping_matrix + kd * np.eye(robot.nv)) @ s)
    np.testing.assert_allclose(rate, expected, atol=1e-5 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("name", ARMS)
def test_boundary_layer_smc_reaching_law(name: str, rng: np.random.Generator) -> None:
    """s_dot = -M^-1 K sat(s / phi) along the plant (exact model)."""
    robot = load_arm(name)
    traj = trajectory(robot)
    ctrl = BoundaryLayerSMC(
        robot, traj, slope=2.0, gain=np.linspace(5, 10, robot.nv), boundary_layer=0.5, limits=pr.Limits(guard="off")
    )
    q, v, t = random_state(robot, rng)
    s, rate = flow(robot, ctrl, q, v, t, ctrl.sliding_variable)
    expected = -np.linalg.solve(robot.inertia(q), ctrl.gain * np.clip(s / 0.5, -1, 1))
    np.testing.assert_allclose(rate, expected, atol=1e-5 * max(1.0, np.abs(expected).max()))


def test_momentum_and_velocity_calls_agree(rng: np.random.Generator) -> None:
    robot = load_arm("ur5")
    ctrl = SlotineLiController(robot, trajectory(robot), 2.0, 3.0)
    q, v, t = random_state(robot, rng)
    np.testing.assert_allclose(
        ctrl.compute(q, robot.momentum_from_velocity(q, v), t),
        ctrl.compute_from_velocity(q, v, t),
        rtol=1e-9,
        atol=1e-9,
    )


def test_baseline_errors() -> None:
    robot = load_arm("planar")
    traj = pr.PlanarCircleTrajectory()
    with pytest.raises(ParameterError, match="kp must be positive definite"):
        ComputedTorqueController(robot, traj, -1.0, 1.0)
    with pytest.raises(DimensionError, match="kd must have shape"):
        PDGravityController(robot, traj, 1.0, np.ones(3))
    with pytest.raises(ParameterError, match="boundary_layer must be > 0"):
        BoundaryLayerSMC(robot, traj, 1.0, 1.0, 0.0)
    ctrl = PDGravityController(robot, traj, 1.0, 1.0)
    with pytest.raises(NonFiniteError, match="q must be finite"):
        ctrl.compute(np.array([np.nan, 0.0]), np.zeros(2), 0.0)
    with pytest.raises(DimensionError, match=r"p must have shape \(2,\)"):
        ctrl.compute(np.zeros(2), np.zeros(3), 0.0)
