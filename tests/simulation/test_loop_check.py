"""The loop check (pbsmc_robot.simulation.loop_check): accessors, linearization, margins, verdict, growth."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import pbsmc_robot as pr
from pbsmc_robot.controllers.computed_torque import ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.observers.prediction import DEFAULT_LATENCY_POLICY
from pbsmc_robot.simulation.loop_check import check_loop
from pbsmc_robot.simulation.loop_linear import PeriodJacobian, linearize_period, loop_matrix
from pbsmc_robot.simulation.loop_map import SampledLoop
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.simulator import simulate

H = 1e-3


@pytest.fixture(scope="module")
def planar() -> pr.RobotModel:
    return pr.RobotModel.from_urdf(pr.bundled_urdf("planar_2dof.urdf"))


def _pbsmc(robot: pr.RobotModel, r: float = 1.0) -> pr.PBSMCController:
    return pr.PBSMCController(robot, pr.PlanarCircleTrajectory(), pr.LinearSurface(np.diag([13.2, 5.3])),
                              pr.NormPotential(2.0, r, 2.0), factor="symmetric",
                              discretization=pr.ImplicitStep(H, 2 * H, 0.3), residual_gain=20.0)  # fmt: skip


def _controllers(robot: pr.RobotModel) -> list:
    traj = pr.PlanarCircleTrajectory()
    return [
        _pbsmc(robot),
        ComputedTorqueGMO.from_bandwidth(robot, traj, 10.0),
        ComputedTorqueIntegral.from_bandwidth(robot, traj, 10.0),
    ]


@pytest.mark.parametrize("which", [0, 1, 2])
@pytest.mark.parametrize("observer", [None, "eso"])
def test_restore_then_step_gives_the_same_torque_bit_for_bit(planar: pr.RobotModel, which: int, observer) -> None:
    controller = _controllers(planar)[which]
    loop = SampledLoop(planar, controller, sensor="franka-like", observer=observer)
    traj = controller.trajectory
    q, v = (np.array(x) for x in traj(0.0)[:2])
    loop.start(q, v)
    for k in range(20):
        tau = loop.measure_and_compute(q, v, loop.sample_time(k * H))
        q, v = loop.advance(k * H, q, v, tau)
    saved = loop.chain_snapshot()
    first = loop.measure_and_compute(q, v, loop.sample_time(20 * H))
    after = loop.chain_snapshot().values.copy()
    loop.chain_restore(saved.values)
    again = loop.measure_and_compute(q, v, loop.sample_time(20 * H))
    assert np.array_equal(first, again)
    np.testing.assert_array_equal(loop.chain_snapshot().values, after)


def _lock_step(robot: pr.RobotModel, controller, observer, policy: str, quantize: bool, n: int = 60) -> None:
    """SampledLoop stepped along simulate's run gives simulate's torques (same latency rule)."""
    sensor = "franka-like" if quantize else SampledLoop(robot, controller, sensor="franka-like").measurement.sensor
    traj = controller.trajectory
    q0, v0 = (np.array(x) for x in traj(0.0)[:2])
    q0 = q0 + 0.01  # off the trajectory: the delay and the policy change the torque
    result = simulate(controller, n * H, q0=q0, v0=v0, plant=PinocchioPlant(robot),
                      measurement=Measurement(sensor=sensor, observer=observer, latency_policy=policy))  # fmt: skip
    assert result.status == "ok"
    loop = SampledLoop(robot, controller, PinocchioPlant(robot), sensor="franka-like", observer=observer,
                       latency_policy=policy, quantize=quantize)  # fmt: skip
    assert loop.latency_policy == policy and loop.delay_periods >= 1
    loop.start(q0, v0)
    q, v = q0, v0
    d = loop.delay_periods
    for k in range(n + 1):
        tau = loop.measure_and_compute(q, v, (k - d) * H)  # simulate stamps the sample (k - d) h
        scale = max(1.0, float(np.max(np.abs(result.tau_command[k]))))
        np.testing.assert_allclose(tau, result.tau_command[k], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(q, result.q[k], rtol=0, atol=1e-12)
        if k < n:
            q, v = loop.advance(k * H, q, v, tau)


@pytest.mark.parametrize("policy", ["sample", "predict"])
@pytest.mark.parametrize("observer", [None, "eso"])
@pytest.mark.parametrize("quantize", [True, False])
def test_the_loop_gives_the_controller_what_simulate_gives_it(planar: pr.RobotModel, policy, observer,
                                                              quantize) -> None:  # fmt: skip
    for controller in _controllers(planar)[:2]:
        _lock_step(planar, controller, observer, policy, quantize)


def test_the_kinematic_estimator_in_the_loop(planar: pr.RobotModel) -> None:
    """observer="kinematic" through the state protocol (snapshot()/restore() of the estimator)."""
    from pbsmc_robot.observers.kinematic import KinematicObserverRunner

    if not callable(getattr(KinematicObserverRunner, "snapshot", None)):
        with pytest.raises(ParameterError, match="snapshot"):
            SampledLoop(planar, _pbsmc(planar), sensor="franka-like", observer="kinematic")
        pytest.skip("KinematicObserverRunner has no snapshot()/restore() yet (the loop map refuses it, tested above)")
    policies = ["predict", "sample"] if hasattr(KinematicObserverRunner, "sample_estimate") else ["predict"]
    for policy in policies:
        _lock_step(planar, _pbsmc(planar), "kinematic", policy, True)
    test_restore_then_step_gives_the_same_torque_bit_for_bit(planar, 0, "kinematic")
    check = check_loop(planar, _pbsmc(planar, 1.5), sensor="franka-like", observer="kinematic", times=(0.05,),
                       window=2, warmup=20, margins=False)  # fmt: skip
    assert check.mode.part_shares.get("observer", 0.0) >= 0.0 and np.isfinite(check.spectral_radius)


def test_the_policies_give_different_torques(planar: pr.RobotModel) -> None:
    """The lock-step test can fail: the two policies' torques differ by far more than its tolerance."""
    taus = {}
    for policy in ("sample", "predict"):
        controller = _pbsmc(planar)
        loop = SampledLoop(planar, controller, sensor="franka-like", latency_policy=policy)
        q, v = (np.array(x) for x in controller.trajectory(0.0)[:2])
        loop.start(q, v)
        for k in range(5):
            tau = loop.measure_and_compute(q, v, loop.sample_time(k * H))
            q, v = loop.advance(k * H, q, v, tau)
        taus[policy] = tau
    assert float(np.max(np.abs(taus["sample"] - taus["predict"]))) > 1e-6


def test_check_loop_takes_the_latency_policy(planar: pr.RobotModel) -> None:
    check = check_loop(planar, _pbsmc(planar, 1.5), sensor="franka-like", times=(0.05,), window=2, warmup=20,
                       margins=False, latency_policy="sample")  # fmt: skip
    assert check.latency_policy == "sample" and check.as_dict()["latency_policy"] == "sample"
    assert check_loop(planar, _pbsmc(planar, 1.5), sensor="franka-like", times=(0.05,), window=2, warmup=20,
                      margins=False).latency_policy == DEFAULT_LATENCY_POLICY  # fmt: skip
    with pytest.raises(ParameterError):
        check_loop(planar, _pbsmc(planar), times=(0.05,), window=2, warmup=20, latency_policy="now")


def _rest_pd(robot: pr.RobotModel, kd: float) -> tuple[PDGravityController, np.ndarray]:
    q_star = np.array([0.3, 0.5])
    ctrl = PDGravityController(robot, pr.ConstantTrajectory(q_star), kp=4.0 * kd, kd=kd, period=H)
    return ctrl, q_star


def test_linearization_matches_the_zoh_discretization_of_the_linearized_plant(planar: pr.RobotModel) -> None:
    ctrl, q_star = _rest_pd(planar, 2.0)
    plant = PinocchioPlant(planar, plant_rate=2e5)
    loop = SampledLoop(planar, ctrl, plant, feedback="momentum")
    v0 = np.zeros(2)
    loop.start(q_star, v0)
    loop.measure_and_compute(q_star, v0, 0.0)
    jac = linearize_period(loop, q_star, v0, H, H)
    # independent route: M dv' = dtau - G dq - D dv at rest, held over h (expm of the augmented matrix)
    data = planar.model.createData()
    M = pin.crba(planar.model, data, q_star)
    M = np.triu(M) + np.triu(M, 1).T
    G = pin.computeGeneralizedGravityDerivatives(planar.model, data, q_star)
    Minv = np.linalg.inv(M)
    n = 2
    aug = np.zeros((3 * n, 3 * n))
    aug[:n, n : 2 * n] = np.eye(n)
    aug[n : 2 * n, :n] = -Minv @ G
    aug[n : 2 * n, n : 2 * n] = -Minv @ np.diag(planar.damping)
    aug[n : 2 * n, 2 * n :] = Minv
    E = scipy.linalg.expm(aug * H)
    Ad, Bd = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]
    # the plant integrates by semi-implicit Euler (200 steps a period): O(h_sub) from the exact ZOH
    np.testing.assert_allclose(
        jac.A - np.eye(2 * n), Ad - np.eye(2 * n), rtol=0, atol=1e-3 * np.max(np.abs(Ad - np.eye(2 * n)))
    )
    np.testing.assert_allclose(jac.B, Bd, rtol=0, atol=1e-3 * np.max(np.abs(Bd)))
    Cp = np.hstack([-ctrl.kp + G, -ctrl.kd])  # tau = -Kp e - Kd v + g(q)
    np.testing.assert_allclose(jac.Cp, Cp, rtol=1e-5, atol=1e-5 * np.max(np.abs(Cp)))


def test_a_pure_delay_adds_the_roots_of_the_delayed_characteristic_polynomial() -> None:
    a, b, c = 0.9, 0.5, -0.6  # x+ = a x + b u, u = c x
    jac = PeriodJacobian(A=np.array([[a]]), B=np.array([[b]]), Cp=np.array([[c]]), Cc=np.zeros((1, 0)),
                         Dp=np.zeros((0, 1)), Dc=np.zeros((0, 0)), chain_index=np.zeros(0, dtype=int),
                         kink=0.0, tau=np.zeros(1))  # fmt: skip
    for m in range(4):
        eig = np.sort_complex(np.linalg.eigvals(loop_matrix(jac, 1.0, m)))
        poly = np.zeros(m + 2)
        poly[0], poly[1] = 1.0, -a  # z^(m+1) - a z^m - b c = 0
        poly[-1] -= b * c
        np.testing.assert_allclose(eig, np.sort_complex(np.roots(poly)), atol=1e-12)


def test_verdict_stable_and_unstable_gain_for_the_period(planar: pr.RobotModel) -> None:
    data = planar.model.createData()
    q_star = np.array([0.3, 0.5])
    M = pin.crba(planar.model, data, q_star)
    M = np.triu(M) + np.triu(M, 1).T
    lam = float(np.max(np.linalg.eigvals(np.linalg.inv(M))).real)
    for h_lambda, stable in ((0.5, True), (2.6, False)):  # v+ = (1 - h lambda kd) v: stable below 2
        ctrl, q_star = _rest_pd(planar, h_lambda / (H * lam))
        check = check_loop(planar, ctrl, times=(0.02,), window=4, warmup=10, feedback="momentum", margins=stable)
        assert check.stable is stable
        assert check.as_dict()["stable"] is stable
        if stable:
            assert check.gain_margin is not None and check.gain_margin[1] > 1.0


def test_predicted_growth_matches_a_simulation(planar: pr.RobotModel) -> None:
    data = planar.model.createData()
    q_star = np.array([0.3, 0.5])
    M = pin.crba(planar.model, data, q_star)
    lam = float(np.max(np.linalg.eigvals(np.linalg.inv(np.triu(M) + np.triu(M, 1).T))).real)
    ctrl, q_star = _rest_pd(planar, 2.3 / (H * lam))
    check = check_loop(planar, ctrl, times=(0.02,), window=4, warmup=10, feedback="momentum", margins=False)
    assert not check.stable
    result = simulate(ctrl, 0.06, q0=q_star, v0=np.array([1e-7, -1e-7]), plant=PinocchioPlant(planar, max_velocity=1e3))
    speed = np.max(np.abs(result.v), axis=1)
    measured = (speed[-1] / speed[-21]) ** (1.0 / 20)
    assert measured == pytest.approx(check.spectral_radius, rel=0.02)


def test_the_r1_law_is_linearized_within_one_piece(planar: pr.RobotModel) -> None:
    check = check_loop(planar, _pbsmc(planar, 1.0), sensor="franka-like", times=(0.1,), window=2, warmup=40,
                       margins=False)  # fmt: skip
    assert 0.0 <= check.kink < 1e-2  # both one-sided differences saw the same (sliding) piece
    assert not check.kinked


def test_the_r1_law_reports_its_piece(planar: pr.RobotModel) -> None:
    plant = perturbed_model(planar, payload=1.0)
    pieces = {}
    for k in (1e-3, 50.0):
        ctrl = pr.PBSMCController(planar, pr.PlanarCircleTrajectory(), pr.LinearSurface(np.diag([13.2, 5.3])),
                                  pr.NormPotential(k, 1.0, 2.0), factor="symmetric",
                                  discretization=pr.ImplicitStep(H, 10 * H, 0.3))  # fmt: skip
        check = check_loop(planar, ctrl, [plant], times=(0.1,), window=2, warmup=40, margins=False)
        pieces[k] = check.windows[0].reaching_piece
        assert check.holds_surface is not pieces[k] and check.as_dict()["holds_surface"] is check.holds_surface
        x = ctrl.proximal_point
        assert x is not None and bool(np.any(x != 0.0)) is pieces[k]
    assert pieces == {1e-3: True, 50.0: False}


def test_a_bound_rate_limit_is_linearized_as_the_held_torque(planar: pr.RobotModel) -> None:
    """Where the rate limit binds, tau = previous command + constant: d tau/d x_p = 0, d tau/d command = I."""
    q_star = np.array([0.3, 0.5])
    ctrl = PDGravityController(planar, pr.ConstantTrajectory(q_star), kp=40.0, kd=5.0, period=H,
                               limits=pr.Limits(rate=1.0))  # fmt: skip
    with pytest.raises(ParameterError):
        check_loop(planar, ctrl, times=(0.02,), window=2, warmup=10, feedback="momentum")
    loop = SampledLoop(planar, ctrl, feedback="momentum")
    q, v = q_star + 0.2, np.zeros(2)  # far off: the PD torque moves by far more than 1 N m/s * h
    loop.start(q, v)
    for k in range(5):
        q, v = loop.advance(k * H, q, v, loop.measure_and_compute(q, v, k * H))
    hits = ctrl.limited_steps
    jac = linearize_period(loop, q, v, 5 * H, 5 * H)
    assert ctrl.limited_steps == hits + 1  # the unperturbed period was limited, and counted once
    np.testing.assert_allclose(jac.Cp, 0.0, atol=1e-9)
    command = [list(jac.chain_index).index(i) for i in (1, 2)]  # the snapshot's command entries
    np.testing.assert_allclose(jac.Cc[:, command], np.eye(2), atol=1e-9)
    unbound = PDGravityController(planar, pr.ConstantTrajectory(q_star), kp=40.0, kd=5.0, period=H,
                                  limits=pr.Limits(rate=1e6))  # fmt: skip
    free = SampledLoop(planar, unbound, feedback="momentum")
    free.start(q, v)
    free.measure_and_compute(q, v, 0.0)
    assert float(np.max(np.abs(linearize_period(free, q, v, H, H).Cp))) > 1.0  # the limit inactive: PD's gains
    # at rest on the trajectory the limit never binds: the limited loop's verdict is the unlimited one's
    check = check_loop(planar, ctrl, times=(0.02,), window=2, warmup=10, feedback="momentum", limits=True,
                       margins=False)  # fmt: skip
    plain = check_loop(planar, PDGravityController(planar, pr.ConstantTrajectory(q_star), kp=40.0, kd=5.0, period=H),
                       times=(0.02,), window=2, warmup=10, feedback="momentum", margins=False)  # fmt: skip
    assert check.limits and not any(w.limited for w in check.windows)
    assert check.spectral_radius == pytest.approx(plain.spectral_radius, rel=1e-9)


def test_an_unstable_loop_says_which_feedback_scale_would_stabilize_it(planar: pr.RobotModel) -> None:
    """v+ = (1 - g h lambda kd) v: with h lambda kd = 2.6 the loop is stable for the factors g < 2 / 2.6 = 0.77."""
    from pbsmc_robot.simulation.loop_check import STABILIZING_GRID

    data = planar.model.createData()
    M = pin.crba(planar.model, data, np.array([0.3, 0.5]))
    lam = float(np.max(np.linalg.eigvals(np.linalg.inv(np.triu(M) + np.triu(M, 1).T))).real)
    ctrl, _ = _rest_pd(planar, 2.6 / (H * lam))
    check = check_loop(planar, ctrl, times=(0.02,), window=4, warmup=10, feedback="momentum")
    assert not check.stable and check.gain_margin is None
    assert check.stabilizing_gains is not None
    low, high = check.stabilizing_gains
    expected_high = max(g for g in STABILIZING_GRID if g * 2.6 < 2.0)
    assert high == pytest.approx(expected_high) and low < high
    assert check.as_dict()["stabilizing_gains"] == [low, high]
    stable = check_loop(planar, _rest_pd(planar, 0.5 / (H * lam))[0], times=(0.02,), window=4, warmup=10,
                        feedback="momentum")  # fmt: skip
    assert stable.stable and stable.stabilizing_gains is None
