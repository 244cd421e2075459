"""The model-free kinematic estimator (pbsmc_robot.observers.kinematic, docs/observer.md "Under model error").

The expected values come from other routes: scipy's discrete algebraic Riccati equation for the
steady-state gains, the error matrix built here and its characteristic polynomial, polynomial
trajectories (exact in the model), the sensor's own filtered difference, a perturbed model.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm
from scipy.linalg import solve_discrete_are

from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.loop_records import LoopMeasurement
from pbsmc_robot.observers.estimator import Observer, ObserverRunner
from pbsmc_robot.observers.kinematic import KinematicObserver, KinematicObserverRunner, kinematic_gains
from pbsmc_robot.observers.state import OBSERVERS, StateObserver, StateObserverRunner, as_observer
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.sensors import sensor_preset


def _model(h: float, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """F, Gamma and C of the white-acceleration (order 2) or white-jerk (order 3) model, period h."""
    F = np.array([[1.0, h, h * h / 2.0], [0.0, 1.0, h], [0.0, 0.0, 1.0]])
    G = np.array([[h * h / 2.0], [h], [1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    return F[:order, :order], G[:order], C[:, :order]


def _dare_gains(w_h: float, h: float, order: int) -> np.ndarray:
    """The steady-state Kalman gain at lambda = (w h)^order = sigma_w h^2 / sigma_nu (sigma_nu = 1), as 3 numbers."""
    F, G, C = _model(h, order)
    sigma_w = w_h**order / h**2
    P = solve_discrete_are(F.T, C.T, sigma_w**2 * (G @ G.T), np.eye(1))  # the a priori covariance
    return np.pad((P @ C.T / (C @ P @ C.T + 1.0)).ravel(), (0, 3 - order))


def _error_matrix(gains: tuple[float, float, float], h: float, order: int) -> np.ndarray:
    F, _, C = _model(h, order)
    return (np.eye(order) - np.outer(gains[:order], C[0])) @ F


# ------------------------------------------------------------------------ gains and poles
@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("w_h", [0.01, 0.1, 0.3, 1.0, 2.0])
@pytest.mark.parametrize("h", [1e-3, 2e-3])
def test_the_gains_are_the_steady_state_kalman_gains_of_the_riccati_equation(order: int, w_h: float, h: float) -> None:
    np.testing.assert_allclose(kinematic_gains(w_h / h, h, order), _dare_gains(w_h, h, order), rtol=1e-8, atol=0)


@pytest.mark.parametrize("w_h", [0.05, 0.3, 1.0])
def test_the_order_3_error_poles_are_those_of_the_closed_form_polynomial(w_h: float) -> None:
    """eig((I - K C) F) against the roots of z^3 + (a + b + g/4 - 3) z^2 + (3 - 2a - b + g/4) z + a - 1."""
    h = 1e-3
    gains = kinematic_gains(w_h / h, h, 3)
    alpha, beta, gamma = gains[0], gains[1] * h, 2.0 * gains[2] * h * h
    closed = np.roots([1.0, alpha + beta + gamma / 4 - 3, 3 - 2 * alpha - beta + gamma / 4, alpha - 1])
    poles = np.sort_complex(np.linalg.eigvals(_error_matrix(gains, h, 3)))
    np.testing.assert_allclose(poles, np.sort_complex(closed), rtol=0, atol=1e-9)
    assert np.min(np.abs(poles - math.sqrt(1.0 - alpha))) < 1e-9  # the real root 1 - s = sqrt(1 - alpha)
    # Gray and Murray's relations between the gains of the optimal filter
    assert beta == pytest.approx(2 * (2 - alpha) - 4 * math.sqrt(1 - alpha), rel=1e-9)
    assert gamma == pytest.approx(beta**2 / alpha, rel=1e-9)
    assert w_h**6 == pytest.approx(gamma**2 / (4 * (1 - alpha)), rel=1e-9)
    if w_h <= 0.3:  # the image of the continuous filter's Butterworth poles of radius w
        butterworth = np.exp(w_h * np.exp(1j * np.array([math.pi, 2 * math.pi / 3, -2 * math.pi / 3])))
        np.testing.assert_allclose(poles, np.sort_complex(butterworth), rtol=0, atol=1e-5)


@pytest.mark.parametrize("w_h", [0.05, 0.3, 1.0, 2.0])
def test_the_order_2_error_poles_are_those_of_the_closed_form_polynomial(w_h: float) -> None:
    """eig((I - K C) F) against the roots of z^2 - (2 - alpha - beta) z + (1 - alpha); Kalata's beta(alpha)."""
    h = 1e-3
    gains = kinematic_gains(w_h / h, h, 2)
    alpha, beta = gains[0], gains[1] * h
    assert gains[2] == 0.0
    poles = np.sort_complex(np.linalg.eigvals(_error_matrix(gains, h, 2)))
    np.testing.assert_allclose(poles, np.sort_complex(np.roots([1.0, alpha + beta - 2, 1 - alpha])), atol=1e-12)
    assert beta == pytest.approx(2 * (2 - alpha) - 4 * math.sqrt(1 - alpha), rel=1e-9)
    assert w_h**4 == pytest.approx(beta**2 / (1 - alpha), rel=1e-9)  # lambda^2 = beta^2 / (1 - alpha)
    if w_h <= 0.05:  # the image of the continuous filter's Butterworth poles of radius w
        butterworth = np.exp(w_h * np.exp(1j * np.array([3 * math.pi / 4, -3 * math.pi / 4])))
        np.testing.assert_allclose(poles, np.sort_complex(butterworth), rtol=0, atol=1e-5)


@pytest.mark.parametrize("order", [2, 3])
def test_the_runner_error_follows_the_error_matrix(order: int) -> None:
    """A still arm read exactly, the estimate started off in q and v: e_k = ((I - K C) F)^k e_0, per joint."""
    arm = load_arm("planar")
    h, w = 1e-3, 120.0
    estimator = KinematicObserver(bandwidth=w, order=order).start(arm, h)
    q_true = np.array([0.3, -0.4])
    e0_q, e0_v = np.array([0.01, -0.02]), np.array([0.5, 0.2])
    estimator.reset(q_true + e0_q, e0_v)
    E = _error_matrix(estimator.gains, h, order)
    error = np.vstack([e0_q, e0_v, np.zeros(2)])[:order]
    for k in range(200):
        estimator.observe(q_true)
        estimator.command(np.zeros(2))
        if k > 0:  # the first reading is the reset's sample: no correction
            error = E @ error
        np.testing.assert_allclose(estimator.q_hat - q_true, error[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(estimator.v_hat, error[1], rtol=0, atol=1e-10)
        np.testing.assert_allclose(estimator.a_hat, error[2] if order == 3 else 0.0, rtol=0, atol=1e-7)
    assert np.abs(error[:2]).max() < 1e-4  # it did decay from 0.5 rad/s (the comparison was not of zeros)


# ------------------------------------------------------------------------ exactness and delay
def _polynomial(t: float, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q(t) = q0 + v0 t (+ a t^2 / 2 at order 3): a polynomial of the model's degree, with v and a."""
    q0, v0 = np.array([0.2, -0.3]), np.array([0.4, -0.1])
    a = np.array([-0.6, 0.5]) if order == 3 else np.zeros(2)
    return q0 + v0 * t + 0.5 * a * t * t, v0 + a * t, a


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("delay", [0, 1, 3])
def test_a_polynomial_of_the_models_degree_is_tracked_with_no_steady_error_over_the_delay(
    order: int, delay: int
) -> None:
    """Readings n periods late of q(t) (degree order - 1), the estimate started at rest: it reaches the present."""
    arm = load_arm("planar")
    h = 1e-3
    estimator = KinematicObserver(bandwidth=100.0, order=order).start(arm, h, delay)
    estimator.reset(_polynomial(0.0, order)[0], np.zeros(2))
    errors = []
    for k in range(1500):
        q_now, v_now, a_now = _polynomial(k * h, order)
        estimator.observe(_polynomial(max(k - delay, 0) * h, order)[0])  # the sensor repeats its first sample
        estimator.command(np.zeros(2))
        errors.append((np.abs(estimator.q_hat - q_now).max(), np.abs(estimator.v_hat - v_now).max(),
                       np.abs(estimator.a_hat - a_now).max()))  # fmt: skip
    first, last = errors[5], errors[-1]
    assert first[1] > 0.1  # started wrong in v by 0.4 rad/s
    assert last[0] < 1e-12 and last[1] < 1e-10 and last[2] < 1e-8, last


def test_order_2_lags_a_constant_acceleration() -> None:
    """Beyond its degree the model is biased: order 2 on q = a t^2 / 2 keeps a steady velocity error (the test can fail)."""
    arm = load_arm("planar")
    h = 1e-3
    estimator = KinematicObserver(bandwidth=100.0, order=2).start(arm, h, 1)
    estimator.reset(_polynomial(0.0, 3)[0], _polynomial(0.0, 3)[1])
    for k in range(1500):
        estimator.observe(_polynomial(max(k - 1, 0) * h, 3)[0])
    # alpha-beta lag: v error a h (1 - alpha) / beta... measured > 1e-3 rad/s at 0.6 rad/s^2, w = 100 rad/s
    assert np.abs(estimator.v_hat - _polynomial(1499 * h, 3)[1]).max() > 1e-3


@pytest.mark.parametrize("order", [2, 3])
def test_jittered_timestamps_still_track_a_polynomial_exactly(order: int) -> None:
    """Intervals of 0.7 h to 1.3 h (seeded), a repeated t and a missed cycle: F(dt) is exact for any dt."""
    arm = load_arm("planar")
    h, delay = 1e-3, 1
    estimator = KinematicObserver(bandwidth=100.0, order=order).start(arm, h, delay)
    rng = np.random.default_rng(3)
    t = 100.0
    estimator.reset(_polynomial(t - 100.0 - delay * h, order)[0], np.zeros(2))
    for k in range(1500):
        estimator.observe(_polynomial(t - 100.0 - delay * h, order)[0], t)
        estimator.command(np.zeros(2))
        if k == 700:  # a repeated t (another reading): the same estimate, no correction
            before = estimator.q_hat, estimator.v_hat
            estimator.observe(_polynomial(t - 100.0 - delay * h, order)[0] + 1e-3, t)
            np.testing.assert_array_equal(estimator.q_hat, before[0])
            np.testing.assert_array_equal(estimator.v_hat, before[1])
            estimator.command_stale(np.zeros(2))
        last = t
        t += h * (2.0 if k == 900 else rng.uniform(0.7, 1.3))
    q_ref, v_ref, _ = _polynomial(last - 100.0, order)
    np.testing.assert_allclose(estimator.q_hat, q_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(estimator.v_hat, v_ref, rtol=0, atol=1e-7)


def test_timestamps_on_the_grid_give_the_fixed_period_numbers_and_time_cannot_go_back() -> None:
    arm = load_arm("planar")
    h = 1e-3
    fixed = KinematicObserver(bandwidth=100.0).start(arm, h, 1)
    timed = KinematicObserver(bandwidth=100.0).start(arm, h, 1)
    rng = np.random.default_rng(0)
    q0 = np.array([0.3, -0.4])
    for observer in (fixed, timed):
        observer.reset(q0, np.array([0.1, 0.0]))
    t0 = 12.5
    for k in range(300):
        y = q0 + 0.001 * np.sin(k * 0.05) + 1e-6 * rng.standard_normal(2)
        a = fixed.observe(y)
        b = timed.observe(y, t0 + k * h)
        np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-13)
        np.testing.assert_allclose(fixed.v_hat, timed.v_hat, rtol=0, atol=1e-10)
        fixed.command(np.zeros(2))
        timed.command(np.zeros(2))
    with pytest.raises(ParameterError, match="time went back"):
        timed.observe(q0, t0)
    with pytest.raises(ParameterError, match="mixed"):
        timed.observe(q0)
    with pytest.raises(ParameterError, match="command_stale"):
        fixed.command_stale(np.zeros(2))


def test_reset_starts_a_run_afresh() -> None:
    arm = load_arm("planar")
    estimator = KinematicObserver().start(arm, 1e-3, 1)
    readings = [np.array([0.3, -0.4]) + 0.01 * np.array([math.sin(0.01 * k), math.cos(0.02 * k)]) for k in range(100)]

    def run() -> list[np.ndarray]:
        estimator.reset(readings[0], np.array([0.2, -0.1]))
        return [np.concatenate([estimator.observe(y)[0], estimator.v_hat]) for y in readings]

    first = run()
    second = run()  # the same numbers after a reset, bit for bit
    np.testing.assert_array_equal(np.array(first), np.array(second))
    assert not np.allclose(first[-1][2:], 0.2)
    q0, v0 = np.array([0.3, -0.4]), np.array([0.2, -0.1])  # from the momentum: v0 = M(q0)^-1 p0
    estimator.reset(q0, p0=_crba(arm, q0) @ v0)
    np.testing.assert_allclose(estimator.v_hat, v0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(estimator.p_hat, _crba(arm, q0) @ v0, rtol=0, atol=1e-14)


# ------------------------------------------------------------------------ against the sensor, and the model
@pytest.mark.parametrize(
    ("observer", "ratio"), [(KinematicObserver(), 0.95), (KinematicObserver(order=3, bandwidth=100.0), 0.5)]
)
def test_the_velocity_estimate_is_closer_than_the_sensors_filtered_difference_on_the_panda(
    observer: KinematicObserver, ratio: float
) -> None:
    """The Panda on its default trajectory through "franka-like" (grid 2^19, 100 Hz filter, one period late).

    RMS over 0.1..2 s of v_hat - v_true against v_sensor - v_true, both of the present sample,
    rad/s. Measured: the sensor 3.40e-3 (mostly its lag); the preset (order 2, w_o = 1000 rad/s)
    2.95e-3, fast and passing more of the encoder grid; order 3 at w_o = 100 rad/s 1.25e-3, smooth
    but slow in closed loop (docs/observer.md, "Under model error").
    """
    from pbsmc_apps.studies.defaults import default_joint_trajectory

    arm = load_arm("panda")
    trajectory, _ = default_joint_trajectory(arm)
    model = sensor_preset("franka-like")
    h = 1e-3
    sensor = model.start(arm, h)
    estimator = observer.start(arm, h, model.delay_periods)
    ours, theirs = [], []
    for k in range(2000):
        q, v, _ = trajectory(k * h)
        q_meas, v_meas = sensor.measure(q, v)
        if k == 0:
            estimator.reset(q_meas, v_meas)
        estimator.observe(q_meas)
        estimator.command(np.zeros(arm.nv))
        if k >= 100:
            ours.append(estimator.v_hat - v)
            theirs.append(v_meas - v)
    estimated = float(np.sqrt(np.mean(np.square(ours))))
    measured = float(np.sqrt(np.mean(np.square(theirs))))
    assert estimated < ratio * measured, (estimated, measured)


def test_the_estimate_does_not_depend_on_the_model() -> None:
    """The same readings through the URDF's model and a perturbed one: the same q_hat and v_hat, bit for bit.

    Only p_hat = M(q_hat) v_hat differs, by each model's own inertia (Pinocchio's CRBA).
    """
    arm = load_arm("panda")
    scale = np.random.default_rng(1).uniform(0.7, 1.3, arm.model.njoints - 1)
    other = perturbed_model(arm, payload=1.0, armature=0.1, friction_scale=2.0, mass_scale=scale)
    runs = [KinematicObserver().start(robot, 1e-3, 1) for robot in (arm, other)]
    q0 = arm.neutral_configuration() if hasattr(arm, "neutral_configuration") else pin.neutral(arm.model)
    for estimator in runs:
        estimator.reset(q0, np.full(arm.nv, 0.1))
    p = []
    for k in range(200):
        y = pin.integrate(arm.model, q0, 0.05 * np.sin(0.03 * k) * np.ones(arm.nv))
        p = [estimator.observe(y)[1] for estimator in runs]
        for estimator in runs:
            estimator.command(np.full(arm.nv, float(k)))
        np.testing.assert_array_equal(runs[0].q_hat, runs[1].q_hat)
        np.testing.assert_array_equal(runs[0].v_hat, runs[1].v_hat)
    for estimator, robot, momentum in zip(runs, (arm, other), p, strict=True):
        inertia = pin.crba(robot.model, robot.model.createData(), estimator.q_hat)
        inertia = np.triu(inertia) + np.triu(inertia, 1).T
        np.testing.assert_allclose(momentum, inertia @ estimator.v_hat, rtol=1e-12, atol=1e-14)
    assert not np.allclose(p[0], p[1])


# ------------------------------------------------------------------------ the interface
def test_it_is_named_and_taken_wherever_an_observer_is() -> None:
    import argparse

    from pbsmc_apps.commands import simulate as command

    arm = load_arm("planar")
    described = OBSERVERS["kinematic"]
    assert isinstance(described, KinematicObserver) and isinstance(described, Observer)
    assert not isinstance(described, StateObserver)  # its bandwidth may be None: not a StateObserver's number
    assert as_observer("kinematic") == KinematicObserver() != StateObserver()
    assert described.bandwidth is None and described.order == 2  # the preset: order 2 at w_o = 1 / h
    assert described.bandwidth_at(2e-3) == 500.0 and KinematicObserver(bandwidth=80.0).bandwidth_at(2e-3) == 80.0
    assert pickle.loads(pickle.dumps(described)) == described
    measurement = Measurement(sensor="franka-like", observer="kinematic")
    assert measurement.state_observer == described and measurement.momentum_feedback
    estimator = described.start(arm, 1e-3, 1)
    assert isinstance(estimator, KinematicObserverRunner)
    assert isinstance(StateObserver().start(arm, 1e-3, 1), StateObserverRunner)
    members = [name for name in vars(ObserverRunner) if not name.startswith("_")]
    assert {
        "reset",
        "observe",
        "command",
        "command_stale",
        "started",
        "q_hat",
        "p_hat",
        "v_hat",
        "sample_estimate",
        "snapshot",
        "restore",
    } <= set(members)
    for runner in (KinematicObserverRunner, StateObserverRunner):  # the runner interface, by name
        assert all(hasattr(runner, name) for name in members if name not in ("period", "delay_periods"))
    assert estimator.period == 1e-3 and estimator.delay_periods == 1 and estimator.bandwidth == 1000.0
    assert estimator.gains == pytest.approx((0.75, 500.0, 0.0), rel=1e-12)  # lambda = 1: alpha 3/4, beta 1/2
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    assert parser.parse_args(["--sensor", "franka-like", "--observer", "kinematic"]).observer == "kinematic"
    from pbsmc_apps.commands import tune

    parser = argparse.ArgumentParser()
    tune.add_arguments(parser)
    assert parser.parse_args(["--observer", "kinematic"]).observer == "kinematic"
    for rate in (500.0, 1000.0, 4000.0):  # the preset at every rate (w_o = 1 / h: no bound applies)
        tune._check_observer("kinematic", rate)  # the command's own check
    with pytest.raises(ParameterError, match="--observer eso"):
        tune._check_observer("eso", 200.0)  # 150 rad/s at 5 ms: w_o h = 0.75 > 0.5


def test_simulate_and_the_loop_run_it() -> None:
    """A closed-loop run through the measurement chain: the plant's true state tracks."""
    import pbsmc_robot as pr
    from pbsmc_robot.simulation.simulator import simulate

    arm = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.array([0.3, -0.4]), np.array([0.2, 0.1]), np.array([2.0, 3.0]))
    controller = pr.PBSMCController(arm, trajectory, pr.LinearSurface(np.diag([13.2245, 5.31644])),
                                    pr.NormPotential(1.0, 1.0, 2.0), factor="symmetric",
                                    discretization=pr.ImplicitStep(1e-3))  # fmt: skip
    result = simulate(
        controller, 0.5, q0=trajectory(0.0)[0], measurement=Measurement(sensor="franka-like", observer="kinematic")
    )
    assert result.status == "ok"
    late = result.t > 0.25
    assert float(np.sqrt(np.mean(result.tracking_error[late] ** 2))) < 5e-3
    loop = pr.ControlLoop(controller, lambda: (np.zeros(2), np.zeros(2), 0.0), lambda tau: None,
                          measurement=LoopMeasurement(observer="kinematic", delay_periods=1))  # fmt: skip
    assert isinstance(loop.estimator, KinematicObserverRunner) and loop.estimator.delay_periods == 1


def test_bad_input_is_refused_with_a_clear_error() -> None:
    arm = load_arm("planar")
    for bad in (0.0, -1.0, math.inf, "fast", True):
        with pytest.raises(ParameterError, match="bandwidth"):
            KinematicObserver(bandwidth=bad)  # type: ignore[arg-type]
    for order in (1, 4, 2.0, True):
        with pytest.raises(ParameterError, match="order"):
            KinematicObserver(order=order)  # type: ignore[arg-type]
    for period in (0.0, -1e-3, math.nan):
        with pytest.raises(ParameterError, match="period"):
            KinematicObserver().start(arm, period)
    with pytest.raises(ParameterError, match="delay_periods"):
        KinematicObserver().start(arm, 1e-3, -1)
    with pytest.raises(ParameterError, match="RobotModel"):
        KinematicObserverRunner("planar", 1e-3, 100.0)  # type: ignore[arg-type]
    estimator = KinematicObserver().start(arm, 1e-3)
    with pytest.raises(ParameterError, match="reset"):
        estimator.observe(np.zeros(2))
    with pytest.raises(ParameterError, match="reset"):
        _ = estimator.q_hat
    with pytest.raises(ParameterError, match="not both"):
        estimator.reset(np.zeros(2), np.zeros(2), p0=np.zeros(2))
    with pytest.raises(DimensionError):
        estimator.reset(np.zeros(3))
    estimator.reset(np.zeros(2))
    with pytest.raises(DimensionError):
        estimator.observe(np.zeros(3))
    with pytest.raises(NonFiniteError):
        estimator.observe(np.array([0.0, math.nan]))
    with pytest.raises(DimensionError):
        estimator.command(np.zeros(3))
    with pytest.raises(ParameterError, match="finite"):
        estimator.observe(np.zeros(2), math.inf)


def _crba(robot: object, q: np.ndarray) -> np.ndarray:
    """M(q) from Pinocchio's CRBA (its upper triangle mirrored)."""
    upper = np.triu(pin.crba(robot.model, robot.model.createData(), q))  # type: ignore[attr-defined]
    return upper + np.triu(upper, 1).T


# The loop in lock-step with simulate, under both latency policies: tests/core/test_sample_time.py.


# ------------------------------------------------------------------------ the common description
def test_every_description_gives_the_bandwidth_and_gains_its_running_estimator_has() -> None:
    """bandwidth_at(h) and gains_at(h) of both descriptions against the estimator start(robot, h) builds."""
    from pbsmc_robot.observers.state import MAX_BANDWIDTH_PERIOD, observer_gains

    arm = load_arm("planar")
    for description in (
        StateObserver(bandwidth=150.0),
        KinematicObserver(),
        KinematicObserver(order=3, bandwidth=80.0),
    ):
        for h in (2e-3, 1e-3, 2.5e-4):
            running = description.start(arm, h, 1)
            assert description.bandwidth_at(h) == running.bandwidth
            assert description.gains_at(h) == running.gains
    assert KinematicObserver().bandwidth_at(2e-3) == 500.0 and StateObserver().bandwidth_at(2e-3) == 150.0
    h = 1e-3  # the eso's bound: w_o h at most MAX_BANDWIDTH_PERIOD, the same error as observer_gains'
    with pytest.raises(ParameterError, match="w_o h"):
        StateObserver(bandwidth=1.01 * MAX_BANDWIDTH_PERIOD / h).gains_at(h)
    with pytest.raises(ParameterError, match="w_o h"):
        observer_gains(1.01 * MAX_BANDWIDTH_PERIOD / h, h)
    assert KinematicObserver(bandwidth=10.0 / h).gains_at(h)[0] > 0.99  # no bound: near dead-beat
    for description in (StateObserver(), KinematicObserver()):
        for bad in (0.0, -1e-3, math.inf, math.nan):
            with pytest.raises(ParameterError, match="period"):
                description.bandwidth_at(bad)


# ------------------------------------------------------------------------ the sample's estimate
@pytest.mark.parametrize(("order", "delay"), [(2, 0), (2, 1), (3, 2)])
def test_the_sample_estimate_is_the_present_one_before_the_kinematic_prediction(order: int, delay: int) -> None:
    """sample_estimate (q_s, p_s) at t - n h: predicted over n h with F(n h) (pin.integrate, v + a dt) it is
    (q_hat, p_hat); p_s = M(q_s) v_s (CRBA built here); before any reading it is the reset state."""
    arm = load_arm("planar")
    h = 1e-3
    estimator = KinematicObserver(bandwidth=200.0, order=order).start(arm, h, delay)
    q0, v0 = np.array([0.3, -0.2]), np.array([0.5, 0.1])
    estimator.reset(q0, v0)
    q_s, p_s = estimator.sample_estimate
    np.testing.assert_array_equal(q_s, q0)
    np.testing.assert_allclose(p_s, _crba(arm, q0) @ v0, rtol=1e-14)
    rng = np.random.default_rng(3)
    for k in range(40):
        estimator.observe(q0 + 0.4 * k * h + 1e-3 * rng.standard_normal(2) + 2.0 * (k * h) ** 2)
    q_s, p_s = estimator.sample_estimate
    v_s = np.linalg.solve(_crba(arm, q_s), p_s)
    a = estimator.a_hat
    dt = delay * h
    np.testing.assert_allclose(estimator.q_hat, pin.integrate(arm.model, q_s, dt * v_s + 0.5 * dt * dt * a),
                               rtol=0, atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(estimator.v_hat, v_s + dt * a, rtol=1e-12, atol=1e-12)
    if delay == 0:
        np.testing.assert_array_equal(q_s, estimator.q_hat)
    else:
        assert np.max(np.abs(q_s - estimator.q_hat)) > 1e-5  # the prediction moved it
    with pytest.raises(ParameterError, match="reset"):
        _ = KinematicObserver().start(arm, h).sample_estimate


# ------------------------------------------------------------------------ snapshot and restore
@pytest.mark.parametrize(("order", "delay"), [(2, 1), (3, 2)])
def test_restoring_a_snapshot_then_stepping_gives_the_same_estimate_bit_for_bit(order: int, delay: int) -> None:
    """The state_vector protocol: snapshot after 30 readings, 20 more; restore (into this and into a fresh
    estimator), the same 20 readings give the same estimates, bit for bit; a perturbed restore does not."""
    arm = load_arm("planar")
    h = 1e-3
    description = KinematicObserver(bandwidth=300.0, order=order)
    estimator = description.start(arm, h, delay)
    fresh = description.start(arm, h, delay)
    empty = fresh.snapshot()  # before reset: the not-started state round-trips too
    estimator.reset(np.array([0.1, 0.2]), np.array([0.3, -0.1]))
    rng = np.random.default_rng(7)
    readings = [np.array([0.1, 0.2]) + 0.3 * k * h + 1e-4 * rng.standard_normal(2) for k in range(50)]
    for y in readings[:30]:
        estimator.observe(y)
    snap = estimator.snapshot()
    first = [estimator.observe(y) for y in readings[30:]]
    nq, nv = arm.nq, arm.nv
    assert snap.size == 3 + 2 * (nq + 2 * nv)
    assert int(snap.dynamic.sum()) == nq + nv + (nv if order == 3 else 0)  # base q, v (and a at order 3)
    for target in (estimator, fresh):
        target.restore(snap.values)
        again = [target.observe(y) for y in readings[30:]]
        for (q1, p1), (q2, p2) in zip(first, again, strict=True):
            np.testing.assert_array_equal(q1, q2)
            np.testing.assert_array_equal(p1, p2)
        np.testing.assert_array_equal(target.snapshot().values, estimator.snapshot().values)
    perturbed = np.array(snap.values)
    perturbed[np.flatnonzero(snap.dynamic)[0]] += 1e-6
    estimator.restore(perturbed)
    assert not np.array_equal(estimator.observe(readings[30])[0], first[0][0])
    estimator.restore(empty.values)
    assert not estimator.started
    with pytest.raises(DimensionError):
        estimator.restore(snap.values[:-1])
    timed = description.start(arm, h, delay)
    timed.reset(readings[0])
    timed.observe(readings[0], 0.0)
    with pytest.raises(ParameterError, match="fixed-period"):
        timed.snapshot()


def test_the_sampled_loop_restores_it_with_the_rest_of_the_chain() -> None:
    """SampledLoop (the loop check's map) with observer="kinematic": the chain's snapshot holds the estimator's,
    and restoring it then stepping gives the same torque and chain state bit for bit."""
    import pbsmc_robot as pr
    from pbsmc_robot.simulation.loop_map import SampledLoop

    arm = load_arm("planar")
    h = 1e-3
    controller = pr.PBSMCController(arm, pr.PlanarCircleTrajectory(), pr.LinearSurface(np.diag([13.2, 5.3])),
                                    pr.NormPotential(2.0, 1.0, 2.0), factor="symmetric",
                                    discretization=pr.ImplicitStep(h, 2 * h, 0.3))  # fmt: skip
    loop = SampledLoop(arm, controller, sensor="franka-like", observer="kinematic")
    assert isinstance(loop.observer, KinematicObserverRunner)
    q, v = (np.array(x) for x in controller.trajectory(0.0)[:2])
    loop.start(q, v)
    for k in range(20):
        tau = loop.measure_and_compute(q, v, k * h)
        q, v = loop.advance(k * h, q, v, tau)
    saved = loop.chain_snapshot()
    labels = loop.chain_labels()
    assert labels.count("observer") == estimator_size(arm)
    first = loop.measure_and_compute(q, v, 20 * h)
    after = loop.chain_snapshot().values.copy()
    loop.chain_restore(saved.values)
    again = loop.measure_and_compute(q, v, 20 * h)
    np.testing.assert_array_equal(first, again)
    np.testing.assert_array_equal(loop.chain_snapshot().values, after)


def estimator_size(arm: object) -> int:
    """A kinematic snapshot's length: flag, base (q, v, a), index, calls, now (q, v, a)."""
    nq, nv = arm.nq, arm.nv  # type: ignore[attr-defined]
    return 3 + 2 * (nq + 2 * nv)
