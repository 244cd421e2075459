"""Tests of pbsmc_robot.trajectories: exact derivatives, the paper's circle, continuous joints."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from pbsmc_robot import (
    ConstantTrajectory,
    PlanarCircleTrajectory,
    RobotModel,
    SinusoidTrajectory,
    SplineTrajectory,
)
from pbsmc_robot.exceptions import DimensionError, ParameterError

H = 1e-5  # finite-difference step, s


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="module")
def kinova() -> RobotModel:
    return RobotModel.from_example_robot_data("kinova")


def _euclidean_difference(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    return q1 - q0


def _check_derivatives(
    traj: Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]],
    times: np.ndarray,
    difference: Callable[[np.ndarray, np.ndarray], np.ndarray] = _euclidean_difference,
    tol: float = 1e-6,
) -> None:
    """qd_d against central differences of q_d, qdd_d against central differences of qd_d."""
    for t in times:
        q, qd, qdd = traj(t)
        q_m, qd_m, _ = traj(t - H)
        q_p, qd_p, _ = traj(t + H)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
        fd_qd = difference(q_m, q_p) / (2.0 * H)
        fd_qdd = (qd_p - qd_m) / (2.0 * H)
        np.testing.assert_allclose(qd, fd_qd, rtol=tol, atol=tol * max(1.0, np.max(np.abs(qd))), err_msg=f"t={t}")
        np.testing.assert_allclose(qdd, fd_qdd, rtol=tol, atol=tol * max(1.0, np.max(np.abs(qdd))), err_msg=f"t={t}")


# ----------------------------------------------------------------- ConstantTrajectory


def test_constant_trajectory(rng: np.random.Generator) -> None:
    q = rng.standard_normal(5)
    traj = ConstantTrajectory(q)
    for t in rng.uniform(-10.0, 10.0, 8):
        q_d, qd_d, qdd_d = traj(t)
        np.testing.assert_array_equal(q_d, q)
        np.testing.assert_array_equal(qd_d, np.zeros(5))
        np.testing.assert_array_equal(qdd_d, np.zeros(5))
    _check_derivatives(traj, rng.uniform(-10.0, 10.0, 5))


def test_constant_trajectory_nv_for_continuous_joints(kinova: RobotModel) -> None:
    traj = ConstantTrajectory(kinova.neutral(), nv=kinova.nv)
    q_d, qd_d, qdd_d = traj(1.0)
    assert q_d.shape == (9,) and qd_d.shape == (6,) and qdd_d.shape == (6,)


@pytest.mark.parametrize("bad", [np.array([0.0, np.nan]), np.ones((2, 2)), np.array([np.inf])])
def test_constant_trajectory_rejects_bad_target(bad: np.ndarray) -> None:
    with pytest.raises(ParameterError, match="q_target must be a finite vector"):
        ConstantTrajectory(bad)


# ----------------------------------------------------------------- SinusoidTrajectory


@pytest.mark.parametrize("n", [1, 3, 7])
def test_sinusoid_derivatives_match_finite_differences(rng: np.random.Generator, n: int) -> None:
    traj = SinusoidTrajectory(
        q_center=rng.standard_normal(n),
        amplitude=rng.uniform(0.1, 1.0, n),
        omega=rng.uniform(0.5, 3.0, n),
        phase=rng.uniform(-np.pi, np.pi, n),
    )
    _check_derivatives(traj, rng.uniform(-5.0, 20.0, 10))


@pytest.mark.parametrize("n", [1, 4])
def test_ramped_sinusoid_derivatives_and_rest_start(rng: np.random.Generator, n: int) -> None:
    """With a ramp: exact derivatives (inside and across the ramp) and a start at rest, zero acceleration."""
    q_center = rng.standard_normal(n)
    kwargs: dict[str, Any] = dict(
        amplitude=rng.uniform(0.1, 1.0, n), omega=rng.uniform(0.5, 3.0, n), phase=rng.uniform(-np.pi, np.pi, n)
    )
    ramped = SinusoidTrajectory(q_center, ramp=1.5, **kwargs)
    plain = SinusoidTrajectory(q_center, **kwargs)
    _check_derivatives(ramped, np.concatenate([rng.uniform(0.01, 1.49, 8), rng.uniform(1.51, 10.0, 4)]))
    for t in (-1.0, 0.0):
        q_d, qd_d, qdd_d = ramped(t)
        np.testing.assert_allclose(q_d, q_center, atol=1e-15)
        np.testing.assert_array_equal(qd_d, np.zeros(n))
        np.testing.assert_array_equal(qdd_d, np.zeros(n))
    assert np.abs(ramped(1e-3)[2]).max() < 1e-3 * np.abs(plain(1e-3)[2] + 1e-9).max() + 1e-4
    for t in (1.5, 2.0, 7.3):  # after the ramp it is the plain sinusoid
        for a, b in zip(ramped(t), plain(t), strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
    with pytest.raises(ParameterError, match="ramp must be a non-negative"):
        SinusoidTrajectory(q_center, ramp=-1.0, **kwargs)


def test_sinusoid_scalar_omega_and_phase(rng: np.random.Generator) -> None:
    traj = SinusoidTrajectory(np.zeros(3), amplitude=np.asarray(0.5), omega=2.0, phase=0.3)
    np.testing.assert_array_equal(traj.amplitude, np.full(3, 0.5))
    t = 0.7
    q_d, qd_d, qdd_d = traj(t)
    np.testing.assert_allclose(q_d, 0.5 * (np.sin(2.0 * t + 0.3) - np.sin(0.3)), rtol=1e-14)
    np.testing.assert_allclose(qd_d, 0.5 * 2.0 * np.cos(2.0 * t + 0.3), rtol=1e-14)
    np.testing.assert_allclose(qdd_d, -0.5 * 4.0 * np.sin(2.0 * t + 0.3), rtol=1e-14)
    _check_derivatives(traj, rng.uniform(0.0, 10.0, 5))


@pytest.mark.parametrize("phase", [0.0, 0.4, -2.0, np.pi / 2])
def test_sinusoid_starts_at_center(rng: np.random.Generator, phase: float) -> None:
    q_center = rng.standard_normal(4)
    traj = SinusoidTrajectory(q_center, amplitude=rng.uniform(0.1, 1.0, 4), omega=1.3, phase=phase)
    np.testing.assert_allclose(traj(0.0)[0], q_center, rtol=0, atol=1e-15)


def test_sinusoid_starts_at_center_on_continuous_joints(kinova: RobotModel) -> None:
    q_center = kinova.neutral()
    traj = SinusoidTrajectory(q_center, amplitude=np.asarray(0.4), omega=1.0, phase=0.8, robot=kinova)
    np.testing.assert_allclose(traj(0.0)[0], q_center, rtol=0, atol=1e-15)


def test_sinusoid_rejects_non_finite_parameters() -> None:
    with pytest.raises(ParameterError, match="SinusoidTrajectory omega must be finite"):
        SinusoidTrajectory(np.zeros(2), amplitude=np.asarray(0.1), omega=np.inf)
    with pytest.raises(ParameterError, match="SinusoidTrajectory amplitude must be finite"):
        SinusoidTrajectory(np.zeros(2), amplitude=np.array([0.1, np.nan]))


def test_sinusoid_does_not_alias_caller_arrays() -> None:
    q_center, amplitude = np.zeros(2), np.array([0.1, 0.2])
    traj = SinusoidTrajectory(q_center, amplitude=amplitude, omega=1.0)
    amplitude[:] = 5.0
    q_center[:] = 1.0
    q_d, qd_d, _ = traj(1.0)
    np.testing.assert_allclose(q_d, np.array([0.1, 0.2]) * np.sin(1.0), rtol=1e-14)
    np.testing.assert_allclose(qd_d, np.array([0.1, 0.2]) * np.cos(1.0), rtol=1e-14)


def test_sinusoid_continuous_joints(rng: np.random.Generator, kinova: RobotModel) -> None:
    assert (kinova.nq, kinova.nv) == (9, 6)
    traj = SinusoidTrajectory(
        q_center=kinova.neutral(),
        amplitude=rng.uniform(0.3, 2.0, kinova.nv),
        omega=rng.uniform(0.5, 2.0, kinova.nv),
        phase=rng.uniform(-np.pi, np.pi, kinova.nv),
        robot=kinova,
    )
    for t in rng.uniform(0.0, 10.0, 5):
        q_d, qd_d, qdd_d = traj(t)
        assert q_d.shape == (9,) and qd_d.shape == (6,) and qdd_d.shape == (6,)
    _check_derivatives(traj, rng.uniform(0.0, 10.0, 8), difference=kinova.difference)


def test_sinusoid_continuous_joints_wrong_center_shape(kinova: RobotModel) -> None:
    with pytest.raises(DimensionError, match=r"q_center must have shape \(9,\), got \(6,\)"):
        SinusoidTrajectory(np.zeros(6), amplitude=np.asarray(0.1), robot=kinova)


# ------------------------------------------------------------------- SplineTrajectory


def _random_times(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.cumsum(rng.uniform(0.5, 2.0, n)) - 1.0


def _interior_times(rng: np.random.Generator, knots: np.ndarray, count: int) -> np.ndarray:
    """Random times inside the spline range, at least 10 H away from any knot."""
    times = rng.uniform(knots[0], knots[-1], 4 * count)
    far = np.min(np.abs(times[:, None] - knots[None, :]), axis=1) > 10 * H
    return times[far][:count]


@pytest.mark.parametrize(("n_knots", "nq"), [(2, 1), (3, 2), (6, 7)])
def test_spline_derivatives_match_finite_differences(rng: np.random.Generator, n_knots: int, nq: int) -> None:
    knots = _random_times(rng, n_knots)
    waypoints = rng.uniform(-2.0, 2.0, (n_knots, nq))
    traj = SplineTrajectory(knots, waypoints)
    _check_derivatives(traj, _interior_times(rng, knots, 12))


@pytest.mark.parametrize("n_knots", [2, 4, 7])
def test_spline_passes_through_waypoints_and_holds_ends(rng: np.random.Generator, n_knots: int) -> None:
    knots = _random_times(rng, n_knots)
    waypoints = rng.uniform(-2.0, 2.0, (n_knots, 3))
    traj = SplineTrajectory(knots, waypoints)
    for t, w in zip(knots, waypoints, strict=True):
        np.testing.assert_allclose(traj(t)[0], w, rtol=0, atol=1e-12)
    zero = np.zeros(3)
    for t in (knots[0] - 5.0, knots[0] - 1e-9, knots[0]):
        q_d, qd_d, qdd_d = traj(t)
        np.testing.assert_allclose(q_d, waypoints[0], atol=1e-12)
        np.testing.assert_array_equal(qd_d, zero)
        np.testing.assert_array_equal(qdd_d, zero)
    for t in (knots[-1], knots[-1] + 1e-9, knots[-1] + 100.0):
        q_d, qd_d, qdd_d = traj(t)
        np.testing.assert_allclose(q_d, waypoints[-1], atol=1e-12)
        np.testing.assert_array_equal(qd_d, zero)
        np.testing.assert_array_equal(qdd_d, zero)
    # At rest at both ends: velocity and acceleration tend to zero from inside (no step in qdd_d).
    for t in (knots[0] + 1e-7, knots[-1] - 1e-7):
        _, qd_d, qdd_d = traj(t)
        np.testing.assert_allclose(qd_d, zero, atol=1e-6)
        np.testing.assert_allclose(qdd_d, zero, atol=1e-4)
    # ... and the acceleration is not identically zero near the ends (a real start, not a hold).
    assert np.abs(traj(knots[0] + 0.2 * (knots[1] - knots[0]))[2]).max() > 1e-3


def test_spline_continuous_joints(rng: np.random.Generator, kinova: RobotModel) -> None:
    knots = np.array([0.0, 1.0, 2.5, 3.0, 4.2])
    waypoints = np.array([kinova.random_configuration(np.random.default_rng(seed)) for seed in range(len(knots))])
    assert waypoints.shape == (5, 9)
    traj = SplineTrajectory(knots, waypoints, robot=kinova)
    for t, w in zip(knots, waypoints, strict=True):
        q_d = traj(t)[0]
        assert q_d.shape == (9,)
        np.testing.assert_allclose(q_d, w, rtol=0, atol=1e-12)
    q_d, qd_d, qdd_d = traj(1.7)
    assert q_d.shape == (9,) and qd_d.shape == (6,) and qdd_d.shape == (6,)
    _check_derivatives(traj, _interior_times(rng, knots, 10), difference=kinova.difference)
    np.testing.assert_allclose(traj(-1.0)[0], waypoints[0], atol=1e-12)
    np.testing.assert_allclose(traj(10.0)[0], waypoints[-1], atol=1e-12)


@pytest.mark.parametrize("shape", [(3,), (2, 2), (4, 2), (3, 2, 1)])
def test_spline_rejects_wrong_shape_waypoints(shape: tuple[int, ...]) -> None:
    with pytest.raises(DimensionError, match=r"waypoints must have shape \(3, 'nq'\)"):
        SplineTrajectory(np.array([0.0, 1.0, 2.0]), np.zeros(shape))


def test_spline_rejects_wrong_shape_waypoints_for_robot(kinova: RobotModel) -> None:
    with pytest.raises(DimensionError, match=r"q_center must have shape \(9,\), got \(6,\)"):
        SplineTrajectory(np.array([0.0, 1.0]), np.zeros((2, 6)), robot=kinova)


@pytest.mark.parametrize("times", [[0.0, 0.0, 1.0], [0.0, 2.0, 1.0], [1.0, 0.0], [0.0, np.nan]])
def test_spline_rejects_non_increasing_times(times: list[float]) -> None:
    with pytest.raises(ParameterError, match="knot times must be strictly increasing"):
        SplineTrajectory(np.array(times), np.zeros((len(times), 2)))


@pytest.mark.parametrize("times", [[0.0], [], [[0.0, 1.0]]])
def test_spline_needs_two_knots(times: list) -> None:
    with pytest.raises(ParameterError, match="needs at least 2 knot times"):
        SplineTrajectory(np.array(times), np.zeros((1, 2)))


def test_spline_rejects_non_finite_waypoints() -> None:
    with pytest.raises(ParameterError, match="SplineTrajectory waypoints must be finite"):
        SplineTrajectory(np.array([0.0, 1.0]), np.array([[0.0, 1.0], [np.inf, 0.0]]))


# ------------------------------------------------------------- PlanarCircleTrajectory


def test_planar_circle_matches_the_papers_circle(rng: np.random.Generator) -> None:
    traj = PlanarCircleTrajectory()
    for t in np.concatenate([np.linspace(0.0, 4.0 * np.pi, 41), rng.uniform(-50.0, 50.0, 20)]):
        q_d = traj(t)[0]
        xy = traj.forward_kinematics(q_d)
        np.testing.assert_allclose(xy, [1.0 + 0.5 * np.cos(t), 0.5 * np.sin(t)], rtol=0, atol=1e-12)
        assert 0.0 < q_d[1] < np.pi


def test_planar_circle_initial_configuration_by_hand() -> None:
    # x = (1.5, 0): r = 1.5; q1 = atan(0) - acos((1 - 1 + 2.25) / 3), q2 = acos((2.25 - 2) / 2).
    q_d = PlanarCircleTrajectory()(0.0)[0]
    np.testing.assert_allclose(q_d, [-np.arccos(0.75), np.arccos(0.125)], rtol=0, atol=1e-14)


def test_planar_circle_matches_the_papers_ik_formula(rng: np.random.Generator) -> None:
    l1, l2 = 1.0, 1.0
    traj = PlanarCircleTrajectory()
    for t in rng.uniform(0.0, 2.0 * np.pi, 10):
        x, y = 1.0 + 0.5 * np.cos(t), 0.5 * np.sin(t)
        r = np.hypot(x, y)
        q1 = np.arctan(y / x) - np.arccos((l1**2 - l2**2 + r**2) / (2 * l1 * r))
        q2 = np.arccos((r**2 - l1**2 - l2**2) / (2 * l1 * l2))
        np.testing.assert_allclose(traj(t)[0], [q1, q2], rtol=0, atol=1e-13)


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"omega": 2.5}, {"center": (0.3, 1.1), "radius": 0.3, "omega": -1.2, "l1": 0.9, "l2": 0.7}],
    ids=["paper", "fast", "general"],
)
def test_planar_circle_derivatives_match_finite_differences(rng: np.random.Generator, kwargs: dict) -> None:
    traj = PlanarCircleTrajectory(**kwargs)
    _check_derivatives(traj, rng.uniform(-10.0, 10.0, 15))
    for t in rng.uniform(-10.0, 10.0, 5):
        q_d = traj(t)[0]
        x = traj.task(t)[0]
        np.testing.assert_allclose(traj.forward_kinematics(q_d), x, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"center": (1.7, 0.0), "radius": 0.5},  # reaches past l1 + l2 = 2
        {"center": (0.0, 0.0), "radius": 0.5},  # passes through the base (r = 0)
        {"center": (1.0, 0.0), "radius": 1.0},  # touches r = 0
        {"center": (1.0, 0.0), "radius": 0.5, "l1": 1.0, "l2": 0.4},  # inside the hole |l1 - l2| = 0.6
    ],
)
def test_planar_circle_outside_workspace_raises(kwargs: dict) -> None:
    with pytest.raises(ParameterError, match=r"circle radii span \[.*\] m, outside the nonsingular workspace"):
        PlanarCircleTrajectory(**kwargs)
