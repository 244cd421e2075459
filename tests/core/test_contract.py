"""The controller contract, one property table: every law through the same checks.

Each property runs on every law (PBSMC explicit and implicit, KPES, computed torque, ct-integral,
ct-gmo, PD + gravity, Slotine-Li, boundary-layer SMC) on the bundled planar arm, and one row on
the UR5 (a 6-joint arm with gravity). Independent routes: g(q) from Pinocchio
(``RobotModel.gravity_torque``), a twin controller that never saw the call under test, the same
controllers run in sequence.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController, ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.contract import ControllerBase
from pbsmc_robot.controllers.numpy_law import NumpyLaw
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.controllers.step import ObservedController
from pbsmc_robot.discretization import Discretization
from pbsmc_robot.exceptions import DimensionError, ImplausibleInputError, ImplausibleInputWarning, NonFiniteError
from pbsmc_robot.limits.guard import InputGuard

H = 1e-3
Factory = Callable[[pr.RobotModel, Any, "pr.Limits | None"], ControllerBase]


def _pbsmc(step: Discretization) -> Factory:
    def make(robot: pr.RobotModel, traj: Any, limits: pr.Limits | None) -> ControllerBase:
        return pr.PBSMCController(robot, traj, pr.LinearSurface(3.0 * np.eye(robot.nv)), pr.NormPotential(5.0, 1.0, 2.0),
                                  "symmetric", step, limits=limits)  # fmt: skip

    return make


LAWS: dict[str, Factory] = {
    "pbsmc-explicit": _pbsmc(pr.ExplicitStep(H)),
    "pbsmc-implicit": _pbsmc(pr.ImplicitStep(H, horizon=5 * H, disturbance_gain=0.05)),
    "kpes": lambda robot, traj, limits: pr.KPESController(
        robot,
        traj,
        pr.LinearSurface(3.0 * np.eye(robot.nv)),
        pr.QuadraticPotential(4.0),
        2.0,
        "symmetric",
        period=H,
        limits=limits,
    ),
    "computed-torque": lambda robot, traj, limits: ComputedTorqueController(robot, traj, 100.0, 20.0, limits=limits),
    "ct-integral": lambda robot, traj, limits: ComputedTorqueIntegral.from_bandwidth(robot, traj, 8.0, limits=limits),
    "ct-gmo": lambda robot, traj, limits: ComputedTorqueGMO.from_bandwidth(robot, traj, 8.0, limits=limits),
    "pd-gravity": lambda robot, traj, limits: PDGravityController(robot, traj, 30.0, 5.0, limits=limits),
    "slotine-li": lambda robot, traj, limits: SlotineLiController(robot, traj, 5.0, 2.0, limits=limits),
    "boundary-layer": lambda robot, traj, limits: BoundaryLayerSMC(robot, traj, 5.0, 3.0, 0.2, limits=limits),
}
ROWS = [("planar", name) for name in LAWS] + [("ur5", "pbsmc-implicit")]
ROW_IDS = [f"{arm}-{name}" for arm, name in ROWS]


def _setup(arm: str, offset: float = 0.3) -> tuple[pr.RobotModel, pr.SinusoidTrajectory]:
    robot = load_arm(arm)
    centre = robot.neutral() + offset
    return robot, pr.SinusoidTrajectory(centre, 0.3 * np.ones(robot.nv), 2.0, 0.1, robot=robot, ramp=0.05)


def _state(robot: pr.RobotModel, traj: Any, k: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A plausible measured state near the trajectory at step k (t = k h), moving."""
    t = k * H
    q_d, qd_d, _ = traj(t)
    phase = np.arange(robot.nv)
    return robot.integrate(q_d, 0.05 * np.sin(3.0 * t + phase)), qd_d + 0.3 * np.cos(5.0 * t + phase) + 0.1, t


def _run(ctrl: ControllerBase, robot: pr.RobotModel, traj: Any, steps: range) -> np.ndarray:
    return np.array([ctrl.compute_from_velocity(*_state(robot, traj, k)) for k in steps])


def _snapshot_bytes(ctrl: ControllerBase) -> bytes:
    return np.asarray(ctrl.snapshot().values).tobytes()  # type: ignore[attr-defined]


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_every_law_is_a_controller_base(arm: str, name: str) -> None:
    robot, traj = _setup(arm)
    ctrl = LAWS[name](robot, traj, None)
    assert isinstance(ctrl, ControllerBase) and isinstance(ctrl, TrackingController | NumpyLaw)
    assert isinstance(ctrl, ObservedController) and ctrl.period == H
    assert ctrl.limits.input_guard == InputGuard() and ctrl.limits.hold_stale


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_limits_hold_from_the_first_command(arm: str, name: str) -> None:
    """The first command within rate h of g(q) (Pinocchio's), every later one within rate h of the last, all in the box."""
    robot, traj = _setup(arm)
    q0 = _state(robot, traj, 0)[0]
    gravity = robot.gravity_torque(q0)
    rate = 200.0
    cap = np.abs(gravity) + 0.15  # room for the first step around g(q) on every joint
    ctrl = LAWS[name](robot, traj, pr.Limits(torque=cap, rate=rate))
    taus = _run(ctrl, robot, traj, range(40))
    assert np.all(np.abs(taus[0] - gravity) <= rate * H * (1 + 1e-12) + 1e-12)
    assert np.all(np.abs(np.diff(taus, axis=0)) <= rate * H * (1 + 1e-12) + 1e-12)
    assert np.all(np.abs(taus) <= cap)
    free = _run(LAWS[name](robot, traj, None), robot, traj, range(40))
    free_steps = np.abs(np.diff(np.vstack([gravity, free]), axis=0))  # from g(q), as the limit counts
    assert free_steps.max() > rate * H  # the limit binds: the law alone moves faster
    assert ctrl.limited_steps > 0


@pytest.mark.parametrize("offset", [0.3, 2.0], ids=["g-below-the-box", "g-above-the-box"])
@pytest.mark.parametrize("name", list(LAWS))
def test_a_reference_beyond_the_torque_box_is_clipped_to_it(name: str, offset: float) -> None:
    """UR5, a torque limit below |g(q)| by more than a step: the first command is g(q) clipped to the box.

    The one rule (kernels.limits.clamp_torque) for every law: where the rate window around the
    reference misses the torque box, the command is the reference clipped to the box. (The
    baselines' own rule, before issue 27, gave g - rate h above the box: 28.8 N m instead of 14.4
    at the shoulder in the ``g-above-the-box`` case.)
    """
    robot, traj = _setup("ur5", offset)
    q, v, t = _state(robot, traj, 0)
    gravity = robot.gravity_torque(q)
    rate = 100.0
    cap = np.maximum(0.5 * np.abs(gravity), 1.0)
    beyond = np.abs(gravity) > cap + rate * H
    assert beyond.sum() >= 2  # the UR5's shoulder and elbow at this pose
    tau = LAWS[name](robot, traj, pr.Limits(torque=cap, rate=rate)).compute_from_velocity(q, v, t)
    np.testing.assert_array_equal(tau[beyond], np.clip(gravity, -cap, cap)[beyond])
    assert np.all(np.abs(tau[~beyond] - gravity[~beyond]) <= rate * H * (1 + 1e-12) + 1e-12)


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_a_stale_sample_is_held_counted_and_the_next_fresh_one_advances(arm: str, name: str) -> None:
    robot, traj = _setup(arm)
    ctrl, twin, computed = (LAWS[name](robot, traj, limits) for limits in (None, None, pr.Limits(hold_stale=False)))
    for k in range(5):
        ctrl.compute_from_velocity(*_state(robot, traj, k))
        twin.compute_from_velocity(*_state(robot, traj, k))
        computed.compute_from_velocity(*_state(robot, traj, k))
    q, v, _ = _state(robot, traj, 4)
    held = ctrl.compute_from_velocity(q, v, 5 * H)  # the sample of t = 4 h again at 5 h: a dropout
    np.testing.assert_array_equal(held, ctrl.last_step.tau)
    np.testing.assert_array_equal(held, twin.last_step.tau)  # the last command, unchanged
    assert ctrl.stale_samples == 1
    computed.compute_from_velocity(q, v, 5 * H)
    assert computed.stale_samples == 0
    fresh = _state(robot, traj, 6)
    np.testing.assert_array_equal(ctrl.compute_from_velocity(*fresh), twin.compute_from_velocity(*fresh))
    assert ctrl.stale_samples == 1
    at_rest = LAWS[name](robot, traj, None)  # a repeated sample at zero velocity is not stale
    q0 = _state(robot, traj, 0)[0]
    at_rest.compute_from_velocity(q0, np.zeros(robot.nv), 0.0)
    at_rest.compute_from_velocity(q0, np.zeros(robot.nv), H)
    assert at_rest.stale_samples == 0


def _spike(robot: pr.RobotModel, traj: Any, k: int) -> tuple[np.ndarray, np.ndarray, float]:
    q, v, t = _state(robot, traj, k)
    v = v.copy()
    v[0] = 5.0 * float(robot.model.velocityLimit[0])
    return q, v, t


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_the_guard_raise_leaves_the_controller_unchanged(arm: str, name: str) -> None:
    robot, traj = _setup(arm)
    ctrl, twin = LAWS[name](robot, traj, None), LAWS[name](robot, traj, None)
    _run(ctrl, robot, traj, range(3))
    _run(twin, robot, traj, range(3))
    before, tau = _snapshot_bytes(ctrl), ctrl.last_step.tau.copy()
    with pytest.raises(ImplausibleInputError):
        ctrl.compute_from_velocity(*_spike(robot, traj, 3))
    assert _snapshot_bytes(ctrl) == before and ctrl.implausible_inputs == 0
    np.testing.assert_array_equal(ctrl.last_step.tau, tau)
    np.testing.assert_array_equal(_run(ctrl, robot, traj, range(3, 6)), _run(twin, robot, traj, range(3, 6)))


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_the_guard_warns_once_and_counts_and_off_does_nothing(arm: str, name: str) -> None:
    robot, traj = _setup(arm)
    warn, off = LAWS[name](robot, traj, pr.Limits(guard="warn")), LAWS[name](robot, traj, pr.Limits(guard="off"))
    calls = [_spike(robot, traj, 0), _state(robot, traj, 1), _spike(robot, traj, 2)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warned = [warn.compute_from_velocity(*call) for call in calls]
    assert [w.category for w in caught if issubclass(w.category, ImplausibleInputWarning)] == [ImplausibleInputWarning]
    assert warn.implausible_inputs == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error", ImplausibleInputWarning)
        silent = [off.compute_from_velocity(*call) for call in calls]
    assert off.implausible_inputs == 0
    np.testing.assert_array_equal(np.array(warned), np.array(silent))  # the same torque, computed anyway


class _NaNAt:
    """A trajectory that returns NaN at one time (a broken planner)."""

    def __init__(self, inner: Any, bad: float) -> None:
        self.inner, self.bad = inner, bad

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_d, qd_d, qdd_d = self.inner(t)
        return (np.full_like(q_d, np.nan), qd_d, qdd_d) if t == self.bad else (q_d, qd_d, qdd_d)


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_a_call_that_raises_leaves_the_snapshot_identical(arm: str, name: str) -> None:
    robot, inner = _setup(arm)
    bad_time = 3.5 * H
    traj = _NaNAt(inner, bad_time)
    ctrl, twin = LAWS[name](robot, traj, pr.Limits(rate=500.0)), LAWS[name](robot, traj, pr.Limits(rate=500.0))
    _run(ctrl, robot, inner, range(3))
    _run(twin, robot, inner, range(3))
    q, v, t = _state(robot, inner, 3)
    nan_v = v.copy()
    nan_v[-1] = np.nan
    failures: list[tuple[type[Exception], tuple[Any, ...]]] = [
        (NonFiniteError, (q, nan_v, t)),
        (DimensionError, (q[:-1], v, t)),
        (NonFiniteError, (q, v, float("nan"))),
        (NonFiniteError, (q, v, bad_time)),  # the trajectory's NaN
        (ImplausibleInputError, _spike(robot, inner, 3)),
    ]
    before = _snapshot_bytes(ctrl)
    for error, args in failures:
        with pytest.raises(error):
            ctrl.compute_from_velocity(*args)
        assert _snapshot_bytes(ctrl) == before, error
    np.testing.assert_array_equal(_run(ctrl, robot, inner, range(3, 8)), _run(twin, robot, inner, range(3, 8)))


@pytest.mark.parametrize(("arm", "name"), ROWS, ids=ROW_IDS)
def test_two_controllers_on_one_model_in_two_threads_give_the_sequential_torques(arm: str, name: str) -> None:
    robot, traj = _setup(arm)
    steps = range(60)
    sequential = [_run(LAWS[name](robot, traj, None), robot, traj, steps) for _ in range(2)]
    controllers = [LAWS[name](robot, traj, None) for _ in range(2)]
    out: list[np.ndarray | None] = [None, None]
    barrier = threading.Barrier(2)

    def work(i: int) -> None:
        barrier.wait()
        out[i] = _run(controllers[i], robot, traj, steps)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for i in range(2):
        np.testing.assert_array_equal(out[i], sequential[i])
