"""The controller as a real loop calls it: measured intervals, all-or-nothing steps, guards, limits, threads.

Every check compares against an independent route: the estimate against its formula evaluated in
numpy from the public step views, the limited torque's predicted rate against sigma's rate along
the plant (ABA, finite differences), a failed call against a controller that never saw it, two
threads against each alone.
"""

from __future__ import annotations

import threading
import warnings
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies.defaults import default_joint_trajectory
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.clock import ADVANCE_BAND
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.discretization import ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import (
    ClockWarning,
    ImplausibleInputError,
    ImplausibleInputWarning,
    NonFiniteError,
    ParameterError,
    PbsmcError,
    SingularInertiaError,
)
from pbsmc_robot.limits.guard import InputGuard
from pbsmc_robot.simulation.disturbances import StepDisturbance
from pbsmc_robot.simulation.plant import PinocchioStepper
from pbsmc_robot.surfaces import SlidingSurface

H = 1e-3


def _implicit(robot: pr.RobotModel, trajectory=None, **options) -> pr.PBSMCController:
    if trajectory is None:
        trajectory, _ = default_joint_trajectory(robot)
    q0 = trajectory(0.0)[0]
    K = 3.0 * np.real(scipy.linalg.sqrtm(robot.inertia(q0)))
    step = pr.ImplicitStep(H, options.pop("horizon", None), options.pop("disturbance_gain", 0.3))
    return pr.PBSMCController(
        robot, trajectory, pr.LinearSurface(K), pr.NormPotential(5.0, 1.0, 2.0), factor="symmetric",
        discretization=step, **options,
    )  # fmt: skip


def _closed_loop(robot, controller, times, duration=3.0, dropout=None, step=True):
    """Run ``controller`` on the library's plant; ``times(k)`` is the k-th call's timestamp or None (missed)."""
    plant = PinocchioStepper(robot, H / 5, matched=StepDisturbance(0.03 * robot.effort_limit, 1.0) if step else None)
    q, v = controller.trajectory(0.0)[0].copy(), np.zeros(robot.nv)
    stale = (q, v)
    taus, errors, tau = [], [], None
    for k in range(int(round(duration / H)) + 1):
        t = times(k)
        if t is not None:
            if dropout is not None and dropout[0] <= k < dropout[0] + dropout[1]:
                qm, vm = stale
            else:
                qm, vm = stale = (q, v)
            tau = controller.compute_from_velocity(qm, vm, t)
        taus.append(tau.copy())
        errors.append(robot.difference(controller.trajectory(t if t is not None else k * H)[0], q))
        q, v = plant.advance(k * H, q, v, tau, 5)
    return np.array(taus), np.array(errors)


def _view(x: np.ndarray | None) -> np.ndarray:
    """A step view the implicit law has (narrowed for the type checker)."""
    assert x is not None
    return x


def _rmse_after(errors: np.ndarray, start: float = 1.5) -> float:
    return float(np.sqrt(np.mean(errors[int(round(start / H)) :] ** 2)))


# ------------------------------------------------------------------ timestamps


@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_jitter_epoch_and_missed_cycles_keep_the_estimate(name: str) -> None:
    """+-0.1 ms jitter, epoch timestamps and one missed cycle in 200: no restart, RMSE within 2x of exact."""
    robot = load_arm(name)
    rng = np.random.default_rng(7)
    jitter = rng.uniform(-1e-4, 1e-4, 4000)
    epoch = 1.7e9
    cases = {
        "exact": (lambda k: k * H, None),
        "jitter": (lambda k: k * H + jitter[k], None),
        "epoch": (lambda k: epoch + k * H, epoch),
        "missed": (lambda k: None if k % 200 == 199 else k * H, None),
    }
    rmse = {}
    for label, (times, offset) in cases.items():
        traj, _ = default_joint_trajectory(robot)
        trajectory = traj if offset is None else (lambda t, traj=traj, offset=offset: traj(t - offset))
        ctrl = _implicit(robot, trajectory)
        with warnings.catch_warnings():
            warnings.simplefilter("error", ClockWarning)
            _, errors = _closed_loop(robot, ctrl, times)
        assert ctrl.clock_restarts == 0, label
        rmse[label] = _rmse_after(errors)
    assert rmse["exact"] < 1e-4
    for label in ("jitter", "epoch", "missed"):
        assert rmse[label] <= 2.0 * rmse["exact"], (label, rmse)


def _epoch_run(robot: pr.RobotModel, offset: float, grid_trajectory: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The rate-limited implicit law (1000 N m/s, h' = h, alpha = 0.6) on the trajectory at speed from t = 0
    (no ramp, the arm started at rest on it) and a matched step of 3% of the effort limits from 1 s,
    called at ``offset + k h``; ``grid_trajectory``: the trajectory sampled at the exact grid time, so
    that the only effect of the offset is the rounding of the intervals the controller measures."""
    traj, _ = default_joint_trajectory(robot, ramp=0.0)
    q0 = traj(0.0)[0]
    trajectory: Any
    if offset == 0.0:
        trajectory = traj
    elif grid_trajectory:
        trajectory = lambda t: traj(round((t - offset) / H) * H)  # noqa: E731
    else:
        trajectory = lambda t: traj(t - offset)  # noqa: E731
    K = 3.0 * np.real(scipy.linalg.sqrtm(robot.inertia(q0)))
    ctrl = pr.PBSMCController(
        robot, trajectory, pr.LinearSurface(K), pr.NormPotential(5.0, 1.0, 2.0), factor="symmetric",
        discretization=pr.ImplicitStep(H, disturbance_gain=0.6), limits=pr.Limits(rate=1000.0),
    )  # fmt: skip
    plant = PinocchioStepper(robot, H / 5, matched=StepDisturbance(0.03 * robot.effort_limit, 1.0))
    q, v = q0.copy(), np.zeros(robot.nv)
    taus, errors = [], []
    for k in range(int(round(2.5 / H)) + 1):
        tau = ctrl.compute_from_velocity(q, v, offset + k * H)
        taus.append(tau.copy())
        errors.append(robot.difference(traj(k * H)[0], q))
        q, v = plant.advance(k * H, q, v, tau, 5)
    assert ctrl.clock_restarts == 0 and ctrl.limited_steps > 0  # the rate limit binds
    return np.array(taus), np.array(errors)


def test_epoch_timestamps_cost_the_rate_limited_law_nothing() -> None:
    """Epoch seconds (1.7e9 s, resolution 2.4e-7 s) against t from 0 on the Panda.

    Intervals within the stamps' resolution of h are h (controllers.clock.measured_interval): with the
    trajectory sampled on the grid the torques are the zero-offset run's (measured: equal to the last
    bit; before, the rate limit's step R dt and the estimate's 1/dt read the rounding as jitter of
    2.4e-4 h and the torques moved from the first limited step on, 2.0 to 1.99993 N m), and with the trajectory at the rounded time the
    RMSE over t > 1 s is within 3% of the zero-offset run's (measured 3.111e-4 against 3.151e-4 rad,
    the rounded trajectory samples' own 1.3%; before, 3.394e-4: 7.7% more; a 1e6 s offset, resolution
    1.2e-10 s, 3.151e-4 both before and after).
    """
    robot = load_arm("panda")
    taus_zero, errors_zero = _epoch_run(robot, 0.0)
    taus_grid, _ = _epoch_run(robot, 1.7e9, grid_trajectory=True)
    np.testing.assert_allclose(taus_grid, taus_zero, rtol=0, atol=1e-9)
    _, errors_epoch = _epoch_run(robot, 1.7e9)
    zero, epoch = _rmse_after(errors_zero, 1.0), _rmse_after(errors_epoch, 1.0)
    assert abs(epoch - zero) <= 0.03 * zero, (epoch, zero)


def test_measured_interval_is_the_period_within_the_timestamps_resolution() -> None:
    """ulp(1.7e9) = 2.4e-7 s: an interval off h by less is h; by more, or at small t, it is kept."""
    from pbsmc_robot.controllers.clock import measured_interval

    epoch = 1.7e9
    assert measured_interval(epoch + 1e-3, epoch, H) == H and (epoch + 1e-3) - epoch != H
    assert measured_interval(epoch + 1.5e-3, epoch, H) == (epoch + 1.5e-3) - epoch  # a real late sample
    assert measured_interval(0.5 + H + 1e-9, 0.5, H) == pytest.approx(H + 1e-9, abs=1e-15)  # small t: kept
    assert np.spacing(epoch) == pytest.approx(2.384e-7, rel=1e-3)


def test_estimate_advances_over_the_measured_interval(rng: np.random.Generator) -> None:
    """dhat_k = dhat_{k-1} + alpha (sigma_k - sigma_{k-1} - dt sdot_{k-1}) / dt, from the public views."""
    robot = load_arm("ur5")
    ctrl = _implicit(robot, disturbance_gain=0.4)
    q = ctrl.trajectory(0.0)[0] + 0.01 * rng.standard_normal(robot.nv)
    v = 0.1 * rng.standard_normal(robot.nv)
    t = 0.0
    ctrl.compute_from_velocity(q, v, t)
    for dt in (1.0e-3, 0.62e-3, 2.0e-3, 2.9e-3, 1.37e-3):
        before = ctrl.last_step
        sigma_prev = _view(before.sigma).copy()
        rate_prev = (_view(before.sigma_predicted) - sigma_prev) / H
        dhat_prev = _view(before.disturbance_estimate).copy()
        q = robot.integrate(q, dt * v)
        v = v + dt * rng.standard_normal(robot.nv)
        t += dt
        ctrl.compute_from_velocity(q, v, t)
        now = ctrl.last_step
        expected = dhat_prev + 0.4 * (_view(now.sigma) - sigma_prev - dt * rate_prev) / dt
        np.testing.assert_allclose(_view(now.disturbance_estimate), expected, rtol=1e-9, atol=1e-9)
    assert ctrl.clock_restarts == 0


@pytest.mark.parametrize(
    "interval", [0.49 * H, ADVANCE_BAND[1] * H * 1.01, -10e-3], ids=["too-soon", "gap", "backwards"]
)
def test_intervals_outside_the_band_restart_counted_and_warned_once(interval: float) -> None:
    robot = load_arm("planar")
    ctrl = _implicit(robot)
    q, v = ctrl.trajectory(0.0)[0] + 0.01, np.full(robot.nv, 0.2)
    for k in range(3):
        ctrl.compute_from_velocity(q, v + k, k * H)
    assert np.abs(_view(ctrl.last_step.disturbance_estimate)).max() > 0.0
    with pytest.warns(ClockWarning, match="outside"):
        ctrl.compute_from_velocity(q, v, 2 * H + interval)
    assert ctrl.clock_restarts == 1
    assert np.all(_view(ctrl.last_step.disturbance_estimate) == 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ClockWarning)  # warned once per controller
        ctrl.compute_from_velocity(q, v + 0.1, 2 * H + interval + 10.0)
    assert ctrl.clock_restarts == 2
    assert ctrl.diagnostics(q, robot.momentum_from_velocity(q, v + 0.2), 2 * H + interval + 10.0).clock_restarts == 2


@pytest.mark.parametrize("periods", [ADVANCE_BAND[0], 1.0, 2.0, ADVANCE_BAND[1]])
def test_intervals_inside_the_band_advance(periods: float) -> None:
    robot = load_arm("planar")
    ctrl = _implicit(robot)
    q, v = ctrl.trajectory(0.0)[0] + 0.01, np.full(robot.nv, 0.2)
    ctrl.compute_from_velocity(q, v, 0.0)
    ctrl.compute_from_velocity(q, v + 0.5, periods * H)
    assert ctrl.clock_restarts == 0
    assert np.abs(_view(ctrl.last_step.disturbance_estimate)).max() > 0.0


# ------------------------------------------------------------ all or nothing


def _snapshot(ctrl) -> dict[str, np.ndarray]:
    step = ctrl.last_step
    names = ("tau", "q_err", "sigma", "grad_potential", "eta", "eta_err", "Lambda", "T", "sigma_predicted",
             "disturbance_estimate", "torque_delta")  # fmt: skip
    return {name: np.array(getattr(step, name)) for name in names} | {"q_d": np.array(step.q_d)}


def _singular_arm() -> pr.RobotModel:
    """Joint 1 about z, joint 2 sliding along y from y = -0.5; all mass a point on joint 2: M singular at q2 = 0.5."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(j1, pin.Inertia.Zero(), pin.SE3.Identity())
    offset = pin.SE3(np.eye(3), np.array([0.0, -0.5, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelPY(), offset, "joint2")
    model.appendBodyToJoint(j2, pin.Inertia(1.0, np.zeros(3), np.zeros((3, 3))), pin.SE3.Identity())
    model.lowerPositionLimit[:] = -1.0
    model.upperPositionLimit[:] = 1.0
    model.velocityLimit[:] = 10.0
    return pr.RobotModel.from_pinocchio(model)


class _FailingTrajectory:
    def __init__(self, inner, bad_time: float) -> None:
        self.inner, self.bad_time = inner, bad_time

    def __call__(self, t: float):
        if t == self.bad_time:
            raise ValueError("no sample there")
        return self.inner(t)


@pytest.mark.parametrize(
    "fault", ["nonfinite-input", "nonfinite-torque", "implausible-velocity", "trajectory", "singular"]
)
def test_a_failed_call_leaves_the_controller_as_it_was(fault: str, rng: np.random.Generator) -> None:
    """Bad call at t3, good call at t4: equal, bit for bit, to a controller that never saw t3."""
    robot = _singular_arm() if fault == "singular" else load_arm("panda")
    traj: Any = (
        pr.ConstantTrajectory(np.array([0.3, 0.2]), 2) if fault == "singular" else default_joint_trajectory(robot)[0]
    )
    bad_time = 3 * H
    if fault == "trajectory":
        traj = _FailingTrajectory(traj, bad_time)
    guard = "off" if fault == "nonfinite-torque" else None
    K = 2.0 * np.eye(robot.nv)
    pair = [
        pr.PBSMCController(robot, traj, pr.LinearSurface(K), pr.NormPotential(5.0, 1.0, 2.0), discretization=ImplicitStep(period=H), factor="symmetric", limits=pr.Limits(rate=500.0, guard=guard))
        for _ in range(2)
    ]  # fmt: skip
    q0 = traj(0.0)[0]
    states = [(q0 + 0.01 * rng.standard_normal(robot.nv), 0.1 * rng.standard_normal(robot.nv)) for _ in range(5)]
    for k in range(3):
        for ctrl in pair:
            ctrl.compute_from_velocity(*states[k], k * H)
    seen, clean = pair
    before = _snapshot(seen)
    q_bad, v_bad = states[3]
    if fault == "nonfinite-input":
        v_bad = v_bad.copy()
        v_bad[2] = np.nan
    elif fault == "nonfinite-torque":
        v_bad = v_bad.copy()
        v_bad[2] = 1e155
    elif fault == "implausible-velocity":
        v_bad = v_bad.copy()
        v_bad[2] += 100.0
    elif fault == "singular":
        q_bad = np.array([0.3, 0.5])
    expected_error = {
        "nonfinite-input": NonFiniteError, "nonfinite-torque": PbsmcError, "implausible-velocity":
        ImplausibleInputError, "trajectory": ParameterError, "singular": SingularInertiaError,
    }[fault]  # fmt: skip
    with pytest.raises(expected_error):
        seen.compute_from_velocity(q_bad, v_bad, bad_time)
    after = _snapshot(seen)
    for name in before:
        np.testing.assert_array_equal(after[name], before[name], err_msg=name)
    assert (seen.clock_restarts, seen.limited_steps) == (clean.clock_restarts, clean.limited_steps)
    tau_seen = seen.compute_from_velocity(*states[4], 4 * H)
    tau_clean = clean.compute_from_velocity(*states[4], 4 * H)
    np.testing.assert_array_equal(tau_seen, tau_clean)
    for name, value in _snapshot(clean).items():
        np.testing.assert_array_equal(_snapshot(seen)[name], value, err_msg=name)
    assert seen.clock_restarts == clean.clock_restarts == 0  # 1 ms to 4 ms: two periods, one long interval


# ------------------------------------------------------------------- guards


def test_velocity_spike_raises_by_default_and_warn_counts() -> None:
    robot = load_arm("panda")
    bound = 2.0 * np.array(robot.model.velocityLimit)
    ctrl = _implicit(robot)
    q = ctrl.trajectory(0.0)[0]
    v = np.zeros(robot.nv)
    v[3] = bound[3] * (1 - 1e-9)
    ctrl.compute_from_velocity(q, v, 0.0)  # just inside
    v[3] = bound[3] * (1 + 1e-9)
    with pytest.raises(ImplausibleInputError, match="panda_joint4") as info:
        ctrl.compute_from_velocity(q, v, H)
    assert info.value.name == "v" and info.value.joints == ["panda_joint4"]
    warn = _implicit(robot, limits=pr.Limits(guard="warn"))
    with pytest.warns(ImplausibleInputWarning, match="panda_joint4"):
        warn.compute_from_velocity(q, v, 0.0)
    warn.compute_from_velocity(q, v * 1.001, H)
    assert warn.implausible_inputs == 2
    off = _implicit(robot, limits=pr.Limits(guard="off"))
    np.testing.assert_array_equal(
        off.compute_from_velocity(q, v, 0.0),
        _implicit(robot, limits=pr.Limits(guard="warn")).compute_from_velocity(q, v, 0.0),
    )


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_position_guard_from_both_sides_of_limit_plus_margin(side: float) -> None:
    robot = load_arm("panda")
    guard = InputGuard(position_margin=0.1)
    ctrl = _implicit(robot, limits=pr.Limits(guard=guard))
    q = ctrl.trajectory(0.0)[0].copy()
    limit = robot.model.upperPositionLimit[3] if side > 0 else robot.model.lowerPositionLimit[3]
    q[3] = limit + side * (0.1 - 1e-9)
    ctrl.compute_from_velocity(q, np.zeros(robot.nv), 0.0)
    q[3] = limit + side * (0.1 + 1e-9)
    with pytest.raises(ImplausibleInputError, match="position past its joint limit"):
        ctrl.compute_from_velocity(q, np.zeros(robot.nv), H)


def test_guard_on_momentum_input_and_continuous_joints() -> None:
    """compute(q, p, t) guards v = M^-1 p; the Kinova's continuous joints have no position test."""
    robot = load_arm("kinova")
    ctrl = _implicit(robot)
    q = ctrl.trajectory(0.0)[0]
    v = np.zeros(robot.nv)
    v[0] = 10.0
    with pytest.raises(ImplausibleInputError, match="v"):
        ctrl.compute(q, robot.momentum_from_velocity(q, v), 0.0)
    bounds = InputGuard().bounds(robot)
    joint_kinds = robot.joint_types
    for i, kind in enumerate(joint_kinds):
        assert (bounds.position_index[i] >= 0) == (kind != "continuous")


def test_guard_arguments_are_checked() -> None:
    robot = load_arm("planar")
    with pytest.raises(ParameterError, match="policy"):
        _implicit(robot, limits=pr.Limits(guard="ignore"))
    with pytest.raises(ParameterError, match="velocity_factor"):
        InputGuard(velocity_factor=0.0)
    with pytest.raises(ParameterError, match="torque limit"):
        _implicit(robot, limits=pr.Limits(torque=[1.0, -1.0]))
    with pytest.raises(ParameterError, match="torque-rate limit"):
        _implicit(robot, limits=pr.Limits(rate=np.ones(3)))
    traj, _ = default_joint_trajectory(robot)
    with pytest.raises(ParameterError, match="period"):  # the rate limit reads the step's period
        pr.PBSMCController(robot, traj, pr.LinearSurface(np.eye(2)), pr.NormPotential(1.0, 1.3, 2.0),
                           discretization=ExplicitStep(0.0), limits=pr.Limits(rate=100.0))  # fmt: skip


# ------------------------------------------------------------------- limits


@pytest.mark.parametrize("hold_stale", [True, False])
def test_limits_hold_from_the_first_command_and_through_a_dropout(hold_stale: bool) -> None:
    """Panda, 1000 N m/s: every command within rate * dt of the last (the first within rate * h of g).

    A 5-cycle dropout (the same q, v while t advances): held as stale by default, so the error
    after the resume is what it was before within 20 ms; computed from the stale samples, the rate
    limit still bounds every step.
    """
    robot = load_arm("panda")
    rate = 1000.0
    cap = 0.5 * robot.effort_limit
    ctrl = _implicit(robot, limits=pr.Limits(torque=cap, rate=rate, hold_stale=hold_stale))
    dropout = (1500, 5)
    taus, errors = _closed_loop(robot, ctrl, lambda k: k * H, duration=2.0, dropout=dropout)
    q0 = ctrl.trajectory(0.0)[0]
    assert np.all(np.abs(taus[0] - robot.gravity_torque(q0)) <= rate * H + 1e-9)
    assert np.all(np.abs(np.diff(taus, axis=0)) <= rate * H * (1 + 1e-12) + 1e-12)
    assert np.all(np.abs(taus) <= cap + 1e-12)
    assert ctrl.stale_samples == (dropout[1] if hold_stale else 0)
    assert ctrl.clock_restarts == 0
    if hold_stale:
        resume = dropout[0] + dropout[1]
        before = np.abs(errors[dropout[0] - 100 : dropout[0]]).max()
        after = np.abs(errors[resume + 20 : resume + 200]).max()
        assert after <= 1.5 * before, (before, after)


def test_a_stale_sample_is_held_and_an_identical_sample_at_rest_is_not() -> None:
    robot = load_arm("ur5")
    ctrl = _implicit(robot)
    q = ctrl.trajectory(0.0)[0]
    v = np.full(robot.nv, 0.1)
    tau = ctrl.compute_from_velocity(q, v, 0.0)
    np.testing.assert_array_equal(ctrl.compute_from_velocity(q, v, H), tau)
    assert ctrl.stale_samples == 1
    at_rest = _implicit(robot)
    rest = np.zeros(robot.nv)
    at_rest.compute_from_velocity(q, rest, 0.5)
    q_d_first = np.array(at_rest.last_step.q_d)
    at_rest.compute_from_velocity(q, rest, 0.5 + H)  # a quantized encoder at rest repeats: computed
    assert at_rest.stale_samples == 0
    assert not np.array_equal(at_rest.last_step.q_d, q_d_first)  # the step ran at the new time


def _surface(robot: pr.RobotModel, kind: str, K: np.ndarray) -> SlidingSurface:
    if kind == "linear":
        return pr.LinearSurface(K)
    n = robot.nv
    return pr.NonlinearSurface(  # dphi/deta~ != I: the general path, erratum 2
        lambda qe, ee: K @ qe + 0.2 * np.sin(qe) + ee + 0.3 * np.tanh(ee),
        lambda qe, ee: K + 0.2 * np.diag(np.cos(qe)),
        lambda qe, ee: np.eye(n) + 0.3 * np.diag(1.0 - np.tanh(ee) ** 2),
        n,
    )


@pytest.mark.parametrize("kind", ["linear", "nonlinear"])
@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_predicted_rate_under_limits_is_sigma_rate_along_the_plant(
    name: str, kind: str, rng: np.random.Generator
) -> None:
    """sdot = dhat - Lambda~ g + Phi_eta T^T delta (alpha = 0: dhat = 0) against d sigma/dt along ABA."""
    robot = load_arm(name)
    traj, _ = default_joint_trajectory(robot)
    q = robot.integrate(traj(0.2)[0], 0.05 * rng.standard_normal(robot.nv))
    v = 0.3 * rng.standard_normal(robot.nv)
    K = 3.0 * np.eye(robot.nv)

    def law(torque: np.ndarray | None = None) -> pr.PBSMCController:
        return pr.PBSMCController(
            robot, traj, _surface(robot, kind, K), pr.NormPotential(5.0, 1.0, 2.0), factor="symmetric",
            discretization=pr.ImplicitStep(H, disturbance_gain=0.0), limits=pr.Limits(torque=torque, guard="off"),
        )  # fmt: skip

    limited, probe = law(0.05 * robot.effort_limit), law()
    tau = limited.compute_from_velocity(q, v, 0.2)
    assert np.abs(_view(limited.last_step.torque_delta)).max() > 1.0  # the limit binds
    predicted = (_view(limited.last_step.sigma_predicted) - _view(limited.last_step.sigma)) / H
    eps = 1e-7
    a = pin.aba(robot.model, robot.model.createData(), q, v, tau - robot.damping * v)
    q1, v1 = robot.integrate(q, eps * v), v + eps * a
    probe.compute_from_velocity(q, v, 0.2)
    sigma0 = _view(probe.last_step.sigma).copy()
    probe.reset()
    probe.compute_from_velocity(q1, v1, 0.2 + eps)
    fd = (_view(probe.last_step.sigma) - sigma0) / eps
    np.testing.assert_allclose(predicted, fd, rtol=1e-4, atol=1e-4 * np.abs(fd).max())


def test_kpes_and_the_general_path_keep_their_limits_and_roll_back(rng: np.random.Generator) -> None:
    """KPES (explicit, fused) and a nonlinear surface (general path) under limits; a failed call rolls back."""
    robot = load_arm("panda")
    traj, _ = default_joint_trajectory(robot)
    K = 3.0 * np.eye(robot.nv)
    rate, cap = 500.0, 0.5 * robot.effort_limit
    controllers = [
        pr.KPESController(robot, traj, pr.LinearSurface(K), pr.QuadraticPotential(4.0), damping=5.0,
                          factor="symmetric", period=H, limits=pr.Limits(torque=cap, rate=rate)),
        pr.PBSMCController(robot, traj, _surface(robot, "nonlinear", K), pr.NormPotential(5.0, 1.0, 2.0),
                           discretization=ImplicitStep(period=H),
                           factor="symmetric", limits=pr.Limits(torque=cap, rate=rate)),
    ]  # fmt: skip
    for ctrl in controllers:
        q = traj(0.0)[0]
        for k in range(20):
            q = robot.integrate(q, 0.02 * rng.standard_normal(robot.nv))
            v = 0.2 * rng.standard_normal(robot.nv)
            if k == 0:
                last = robot.gravity_torque(q)  # a fresh start: within rate * h of g(q)
            before = np.array(ctrl.last_step.tau)
            spike = v.copy()
            spike[0] = 50.0
            with pytest.raises(ImplausibleInputError):
                ctrl.compute_from_velocity(q, spike, k * H)
            np.testing.assert_array_equal(ctrl.last_step.tau, before)
            tau = ctrl.compute_from_velocity(q, v, k * H)
            assert np.all(np.abs(tau - last) <= rate * H * (1 + 1e-12) + 1e-12)
            assert np.all(np.abs(tau) <= cap)
            last = tau
        assert ctrl.limited_steps > 0


def test_estimate_does_not_wind_up_against_a_binding_rate_limit() -> None:
    """Exact plant, no disturbance, a start 0.05 rad off the trajectory under a binding rate limit.

    Nothing disturbs the arm, so an estimate formed from the torque actually commanded stays near zero;
    the same law clipped afterwards (not told) reads the withheld torque as a disturbance.
    """
    robot = load_arm("ur5")
    traj, _ = default_joint_trajectory(robot)
    rate = 200.0
    informed = _implicit(robot, traj, limits=pr.Limits(rate=rate))
    unaware = _implicit(robot, traj)
    plant = PinocchioStepper(robot, H / 5)
    peaks = {}
    for label, ctrl in (("informed", informed), ("clip after", unaware)):
        q, v = robot.integrate(traj(0.0)[0], np.full(robot.nv, 0.05)), np.zeros(robot.nv)
        last = robot.gravity_torque(q)
        peak, limited = 0.0, 0
        for k in range(400):
            tau = ctrl.compute_from_velocity(q, v, k * H)
            if label == "clip after":
                clipped = np.clip(tau, last - rate * H, last + rate * H)
                limited += int(np.any(clipped != tau))
                tau = clipped
            last = tau
            peak = max(peak, float(np.abs(_view(ctrl.last_step.disturbance_estimate)).max()))
            q, v = plant.advance(k * H, q, v, tau, 5)
        peaks[label] = peak
    assert informed.limited_steps > 20  # the limit binds
    assert peaks["informed"] < 0.01 * peaks["clip after"], peaks


# ------------------------------------------------------------------ threads


def test_two_threads_on_one_robot_model_give_the_torques_of_each_alone(rng: np.random.Generator) -> None:
    robot = load_arm("panda")
    traj, _ = default_joint_trajectory(robot)
    n = 3000
    inputs = [
        [(traj(k * H)[0] + 0.01 * rng.standard_normal(robot.nv), 0.1 * rng.standard_normal(robot.nv)) for k in range(n)]
        for _ in range(2)
    ]

    def run(ctrl, states, out, barrier=None):
        if barrier is not None:
            barrier.wait()
        for k, (q, v) in enumerate(states):
            out.append(ctrl.compute_from_velocity(q, v, k * H))

    alone = []
    for states in inputs:
        out: list[np.ndarray] = []
        run(_implicit(robot, traj, limits=pr.Limits(rate=1e4)), states, out)
        alone.append(out)
    together: list[list[np.ndarray]] = [[], []]
    barrier = threading.Barrier(2)
    threads = [
        threading.Thread(
            target=run, args=(_implicit(robot, traj, limits=pr.Limits(rate=1e4)), inputs[i], together[i], barrier)
        )
        for i in range(2)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    wrong = sum(int(not np.array_equal(a, b)) for i in range(2) for a, b in zip(alone[i], together[i], strict=True))
    assert wrong == 0


# ---------------------------------------------------------------- baselines


@pytest.mark.parametrize("family", ["computed-torque", "pd-gravity", "slotine-li", "smc"])
def test_baselines_share_the_guard_the_limits_and_stale_holding(family: str) -> None:
    """The peers of a comparison run under the same limits and guards as PBSMC."""
    robot = load_arm("ur5")
    traj, _ = default_joint_trajectory(robot)
    rate, cap = 300.0, 0.6 * robot.effort_limit
    options = {"period": H, "limits": pr.Limits(torque=cap, rate=rate)}
    make = {
        "computed-torque": lambda **o: ComputedTorqueController(robot, traj, 400.0, 40.0, **o),
        "pd-gravity": lambda **o: PDGravityController(robot, traj, 400.0, 40.0, **o),
        "slotine-li": lambda **o: SlotineLiController(robot, traj, 10.0, 20.0, **o),
        "smc": lambda **o: BoundaryLayerSMC(robot, traj, 10.0, 20.0, 0.5, **o),
    }[family]
    ctrl = make(**options)
    q = robot.integrate(traj(0.0)[0], np.full(robot.nv, 0.1))
    v = np.full(robot.nv, 0.2)
    first = ctrl.compute_from_velocity(q, v, 0.0)
    assert np.all(np.abs(first - robot.gravity_torque(q)) <= rate * H + 1e-12)
    np.testing.assert_array_equal(ctrl.compute_from_velocity(q, v, H), first)  # stale: held
    assert ctrl.stale_samples == 1
    second = ctrl.compute_from_velocity(q, v * 1.01, 3 * H)
    assert np.all(np.abs(second - first) <= rate * 3 * H + 1e-12)  # three periods since the last command
    assert np.all(np.abs(second) <= cap) and ctrl.limited_steps == 2
    spike = v.copy()
    spike[1] += 100.0
    with pytest.raises(ImplausibleInputError, match="v"):
        ctrl.compute_from_velocity(q, spike, 4 * H)
    np.testing.assert_array_equal(ctrl.last_step.tau, second)  # the failed call changed nothing
    assert make(limits=pr.Limits(rate=rate)).period == 1e-3  # the default period, which the rate limit reads
    with pytest.raises(ParameterError, match="period"):
        make(limits=pr.Limits(rate=rate), period=0.0)
