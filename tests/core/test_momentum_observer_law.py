"""PBSMC with the generalized-momentum observer as its disturbance estimate (``residual_gain=K_O``).

The external torque of a payload plant is computed independently from Pinocchio on the two models
(:math:`\\tau_{ext} = g_{model}(q) - g_{plant}(q)` at rest); the semantics of a step (stale samples,
failed calls, repeats, reset, threads, the rate limit) are checked against twin controllers.
"""

from __future__ import annotations

import threading

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot import ImplicitStep, RobotModel
from pbsmc_robot.exceptions import NonFiniteError, ParameterError
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.simulator import simulate

UR5_TARGET = np.array([0.3, -1.0, 1.2, -0.5, 0.4, 0.2])
PLANAR_TARGET = np.array([0.6, -0.8])
H = 1e-3


def payload_plant(robot: RobotModel, fraction: float = 0.2) -> RobotModel:
    """``robot`` with a point mass of ``fraction`` of its mass at the end effector (unknown to the controller)."""
    return perturbed_model(robot, payload=fraction * sum(i.mass for i in robot.model.inertias))


def sinusoid(robot: RobotModel, centre: np.ndarray) -> pr.SinusoidTrajectory:
    return pr.SinusoidTrajectory(centre, 0.3 * np.ones(robot.nv), np.linspace(0.7, 1.3, robot.nv), 0.2, robot=robot)


def pbsmc(robot: RobotModel, traj, alpha: float = 0.0, observer: float | None = 50.0, **options) -> pr.PBSMCController:
    """The UR5 / planar law of these tests: K = 5, U = 2 ||sigma||^1.3, h' = h, Cholesky T."""
    return pr.PBSMCController(
        robot, traj, pr.LinearSurface(5.0, n=robot.nv), pr.NormPotential(2.0, 1.3, 2.0),
        discretization=ImplicitStep(H, H, alpha), residual_gain=observer, **options,
    )  # fmt: skip


def gravity(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    return pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q).copy()


def residual(ctrl: pr.PBSMCController) -> np.ndarray:
    """The controller's last residual (its observer is on)."""
    r = ctrl.residual
    assert r is not None
    return r


def rmse(result) -> float:
    return float(np.sqrt(np.mean(np.square(result.metrics.tracking_rmse))))


class Recorder:
    """The controller's ``compute`` with its residual recorded after each call (for the simulator)."""

    def __init__(self, controller: pr.PBSMCController) -> None:
        self.controller = controller
        self.robot = controller.robot
        self.period = controller.period
        self.residuals: list[np.ndarray] = []
        self.times: list[float] = []

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        tau = self.controller.compute(q, p, t)
        self.residuals.append(residual(self.controller))
        self.times.append(t)
        return tau


def states(robot: RobotModel, n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """n smooth (q, v) samples near PLANAR_TARGET, one control period apart."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(1.0, 3.0, robot.nv)
    return [(PLANAR_TARGET + 0.1 * np.sin(w * k * H), 0.1 * w * np.cos(w * k * H)) for k in range(n)]


# ------------------------------------------------------------------ the estimate and its effect
def test_residual_converges_to_the_payload_torque_at_the_observer_rate() -> None:
    """UR5 at rest under a 20% payload: r(t) follows tau_ext (1 - exp(-K_O t)), tau_ext = g_model - g_plant."""
    ur5 = load_arm("ur5")
    heavy = payload_plant(ur5)
    gain = 40.0
    recorder = Recorder(pbsmc(ur5, pr.ConstantTrajectory(UR5_TARGET), observer=gain))
    result = simulate(recorder, 0.3, q0=UR5_TARGET, plant=PinocchioPlant(heavy))
    assert result.status == "ok", result.message
    tau_ext = gravity(ur5, result.q[-1]) - gravity(heavy, result.q[-1])
    assert np.abs(tau_ext).max() > 10.0  # the payload is real (26.6 N m on the shoulder)
    r = np.array(recorder.residuals)
    t = np.array(recorder.times) - recorder.times[0]
    # The first sample anchors the balance: r_k = tau_ext (1 - exp(-K_O t_k)) from there, while q stays put.
    expected = np.outer(1.0 - np.exp(-gain * t), tau_ext)
    scale = np.abs(tau_ext).max()
    assert np.abs(r - expected).max() < 0.02 * scale  # 1.5e-3 of scale measured (q moves 1e-4 rad)
    assert np.abs(r[-1] - tau_ext).max() < 1e-4 * scale  # exp(-12) after 0.3 s
    np.testing.assert_array_equal(r[0], 0.0)


def test_observer_removes_the_payload_error_that_the_one_sample_estimate_leaves() -> None:
    """UR5 sinusoid, 20% payload, 1 s: RMSE 0.138 rad (alpha 0), 0.137 (alpha 0.3), 1.8e-4 (alpha 0 + K_O 50)."""
    ur5 = load_arm("ur5")
    traj = sinusoid(ur5, UR5_TARGET)
    heavy = payload_plant(ur5)
    errors = {}
    for name, (alpha, observer) in {"alpha 0": (0.0, None), "alpha 0.3": (0.3, None), "gmo": (0.0, 50.0)}.items():
        ctrl = pbsmc(ur5, traj, alpha, observer, factor="cholesky")
        result = simulate(
            ctrl,
            1.0,
            q0=traj(0.0)[0],
            v0=traj(0.0)[1],
            plant=PinocchioPlant(heavy),
            measurement=Measurement(feedback="velocity"),
        )
        assert result.status == "ok", result.message
        errors[name] = rmse(result)
    assert errors["gmo"] < 0.01 * errors["alpha 0"]
    assert errors["gmo"] < 0.01 * errors["alpha 0.3"]


def test_off_is_bit_identical_to_a_controller_built_without_the_option() -> None:
    ur5 = load_arm("ur5")
    traj = sinusoid(ur5, UR5_TARGET)
    runs = []
    for ctrl in (
        pr.PBSMCController(ur5, traj, pr.LinearSurface(5.0, n=ur5.nv), pr.NormPotential(2.0, 1.3, 2.0)),
        pbsmc(ur5, traj, alpha=ImplicitStep(H).disturbance_gain, observer=None),
    ):
        runs.append(simulate(ctrl, 0.3, q0=traj(0.0)[0], plant=PinocchioPlant(payload_plant(ur5))))
        assert ctrl.residual is None and ctrl.momentum_residual is None
    np.testing.assert_array_equal(runs[0].tau, runs[1].tau)
    observed = simulate(pbsmc(ur5, traj, observer=50.0), 0.3, q0=traj(0.0)[0], plant=PinocchioPlant(payload_plant(ur5)))
    assert not np.array_equal(observed.tau, runs[0].tau)  # the option does act


# ------------------------------------------------------------------ the semantics of a step
def test_momentum_and_velocity_inputs_give_the_same_torque_and_residual() -> None:
    planar = load_arm("planar")
    traj = sinusoid(planar, PLANAR_TARGET)
    by_p, by_v = pbsmc(planar, traj), pbsmc(planar, traj)
    data = planar.model.createData()
    for k, (q, v) in enumerate(states(planar, 40)):
        mass = pin.crba(planar.model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        tau_p = by_p.compute(q, mass @ v, k * H)
        tau_v = by_v.compute_from_velocity(q, v, k * H)
        np.testing.assert_allclose(tau_p, tau_v, rtol=1e-9, atol=1e-9)
    r_now = by_v.residual
    assert r_now is not None and np.abs(r_now).max() > 1e-3  # a real estimate (the samples are no plant)
    np.testing.assert_allclose(residual(by_p), r_now, rtol=1e-8, atol=1e-9)


def test_a_stale_sample_does_not_advance_the_observer() -> None:
    """A held stale sample then a fresh one equals a twin that skipped the stale call (same held torque)."""
    planar = load_arm("planar")
    traj = sinusoid(planar, PLANAR_TARGET)
    held, twin = pbsmc(planar, traj), pbsmc(planar, traj)
    samples = states(planar, 12)
    for k, (q, v) in enumerate(samples[:10]):
        held.compute_from_velocity(q, v, k * H)
        twin.compute_from_velocity(q, v, k * H)
    before = held.residual
    q, v = samples[9]
    tau_stale = held.compute_from_velocity(q, v, 10 * H)  # the sample of t = 9h again: stale
    assert held.stale_samples == 1
    np.testing.assert_array_equal(residual(held), before)
    np.testing.assert_array_equal(tau_stale, twin.last_step.tau)
    q, v = samples[11]
    np.testing.assert_array_equal(held.compute_from_velocity(q, v, 11 * H), twin.compute_from_velocity(q, v, 11 * H))
    np.testing.assert_array_equal(residual(held), residual(twin))


def test_a_call_that_raises_leaves_the_observer_as_it_was() -> None:
    planar = load_arm("planar")
    traj = sinusoid(planar, PLANAR_TARGET)
    failed, twin = pbsmc(planar, traj), pbsmc(planar, traj)
    samples = states(planar, 12)
    for k, (q, v) in enumerate(samples[:10]):
        failed.compute_from_velocity(q, v, k * H)
        twin.compute_from_velocity(q, v, k * H)
    before = failed.residual
    q, v = samples[10]
    with pytest.raises(NonFiniteError):
        failed.compute_from_velocity(q, np.array([np.nan, 0.0]), 10 * H)
    np.testing.assert_array_equal(residual(failed), before)
    for k in (10, 11):
        q, v = samples[k]
        np.testing.assert_array_equal(
            failed.compute_from_velocity(q, v, k * H), twin.compute_from_velocity(q, v, k * H)
        )
    np.testing.assert_array_equal(residual(failed), residual(twin))


def test_a_repeat_at_the_same_time_does_not_advance_the_observer_twice() -> None:
    """compute (and diagnostics) called again at the previous call's t: the same step, the observer once."""
    planar = load_arm("planar")
    traj = sinusoid(planar, PLANAR_TARGET)
    repeated, twin = pbsmc(planar, traj), pbsmc(planar, traj)
    data = planar.model.createData()
    for k, (q, v) in enumerate(states(planar, 15)):
        mass = pin.crba(planar.model, data, q)
        p = (np.triu(mass) + np.triu(mass, 1).T) @ v
        tau = twin.compute(q, p, k * H)
        first = repeated.compute(q, p, k * H)
        r_now = repeated.residual
        again = repeated.compute(q, p, k * H)
        step = repeated.diagnostics(q, p, k * H)
        # A repeat recomputes the step from the same bases; the proximal solve may differ in the last ulp
        # (2e-14 N m, with or without the observer), so the torques agree to 1e-12 and the residual exactly.
        np.testing.assert_allclose(first, tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(again, tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(step.tau, tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(residual(repeated), r_now)
    assert np.abs(residual(twin)).max() > 1e-3
    np.testing.assert_allclose(residual(repeated), residual(twin), rtol=1e-10, atol=1e-12)


def test_reset_restarts_the_observer_and_the_rate_limit_holds_from_the_first_command() -> None:
    """After reset() (r was 26 N m) the first command lies within rate * h of g(q), as a fresh controller's."""
    ur5 = load_arm("ur5")
    heavy = payload_plant(ur5)
    rate = 2000.0
    ctrl = pbsmc(ur5, pr.ConstantTrajectory(UR5_TARGET), limits=pr.Limits(rate=rate))
    result = simulate(ctrl, 0.2, q0=UR5_TARGET, plant=PinocchioPlant(heavy))
    assert result.status == "ok", result.message
    assert np.abs(result.tau[0] - gravity(ur5, UR5_TARGET)).max() <= rate * H * (1 + 1e-12)
    assert np.abs(np.diff(result.tau, axis=0)).max() <= rate * H * (1 + 1e-9)
    r_now = ctrl.residual
    assert r_now is not None and np.abs(r_now).max() > 10.0
    ctrl.reset()
    np.testing.assert_array_equal(residual(ctrl), 0.0)
    q, p = result.q[-1], result.p[-1]
    fresh = pbsmc(ur5, pr.ConstantTrajectory(UR5_TARGET), limits=pr.Limits(rate=rate))
    tau = ctrl.compute(q, p, 5.0)
    # Equal to 1e-10 N m, not bit for bit: the proximal solver's warm start outlives reset() (without the observer too).
    np.testing.assert_allclose(tau, fresh.compute(q, p, 5.0), rtol=1e-12, atol=1e-10)
    assert np.abs(tau - gravity(ur5, q)).max() <= rate * H * (1 + 1e-12)
    np.testing.assert_allclose(ctrl.compute(q, p, 5.0 + H), fresh.compute(q, p, 5.0 + H), rtol=1e-12, atol=1e-10)


def test_two_controllers_on_one_model_in_two_threads_match_each_alone() -> None:
    ur5 = load_arm("ur5")
    heavy = payload_plant(ur5)
    traj = sinusoid(ur5, UR5_TARGET)
    recorded = simulate(pbsmc(ur5, traj), 0.05, q0=traj(0.0)[0], plant=PinocchioPlant(heavy))
    samples = list(zip(recorded.q, recorded.p, recorded.t, strict=True))

    def run(ctrl: pr.PBSMCController, out: list) -> None:
        out.extend(ctrl.compute(q, p, t) for q, p, t in samples)

    alone: list = []
    run(pbsmc(ur5, traj, observer=30.0), alone)
    outs: list[list] = [[], []]
    threads = [threading.Thread(target=run, args=(pbsmc(ur5, traj, observer=30.0), out)) for out in outs]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for out in outs:
        np.testing.assert_array_equal(np.array(out), np.array(alone))


def test_bad_observer_gains_are_refused_and_the_repr_names_the_gain() -> None:
    planar = load_arm("planar")
    traj = pr.ConstantTrajectory(PLANAR_TARGET)
    for bad in (0.0, -1.0, np.nan, [1.0, 2.0, 3.0]):
        with pytest.raises(ParameterError, match="residual gain"):
            pbsmc(planar, traj, observer=bad)  # type: ignore[arg-type]
    assert "residual_gain=50.0" in repr(pbsmc(planar, traj, observer=50.0))
    assert "momentum_observer" not in repr(pbsmc(planar, traj, observer=None))
