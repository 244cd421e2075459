"""Computed torque with integral action and with the momentum observer; PD + gravity gains that stay stable."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies import campaign
from pbsmc_apps.studies.campaign import tuning
from pbsmc_robot import RobotModel
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController, ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.pd_gravity import PD_MARGIN, PDGravityController, pd_gravity_gains, sample_inertias
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.observers.momentum_residual import MomentumResidual
from pbsmc_robot.simulation.disturbances import Disturbances, StepDisturbance
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.simulator import simulate

PLANAR_TARGET = np.array([0.6, -0.8])
UR5_TARGET = np.array([0.3, -1.0, 1.2, -0.5, 0.4, 0.2])


def payload_plant(robot: RobotModel, fraction: float = 0.2) -> RobotModel:
    """``robot`` with a point mass of ``fraction`` of its mass at the end effector (unknown to the controllers)."""
    return perturbed_model(robot, payload=fraction * sum(i.mass for i in robot.model.inertias))


def sinusoid(robot: RobotModel, centre: np.ndarray) -> pr.SinusoidTrajectory:
    return pr.SinusoidTrajectory(centre, 0.3 * np.ones(robot.nv), np.linspace(0.7, 1.3, robot.nv), 0.2, robot=robot)


def rmse(result) -> float:
    return float(np.sqrt(np.mean(np.square(result.metrics.tracking_rmse))))


# ------------------------------------------------------------------ computed torque + integral
def test_ct_integral_removes_the_payload_error_that_computed_torque_leaves() -> None:
    """UR5 holding a set-point with a 20% payload: CT keeps M^-1 dg / Kp (0.2 rad), the integral removes it."""
    ur5 = load_arm("ur5")
    traj = pr.ConstantTrajectory(UR5_TARGET)
    heavy = payload_plant(ur5)
    w = 10.0
    final = {}
    for name, ctrl in {
        "ct": ComputedTorqueController(ur5, traj, w**2, 2 * w),
        "ct-integral": ComputedTorqueIntegral.from_bandwidth(ur5, traj, w),
    }.items():
        result = simulate(
            ctrl, 1.5, q0=UR5_TARGET, plant=PinocchioPlant(heavy), measurement=Measurement(feedback="velocity")
        )
        assert result.status == "ok", result.message
        final[name] = float(np.abs(result.tracking_error[-1]).max())
    assert final["ct"] > 0.15  # 0.196 rad
    assert final["ct-integral"] < 1e-3  # 7.5e-5 rad


def test_ct_integral_gains_place_a_triple_pole_and_reset_clears_the_integral() -> None:
    planar = load_arm("planar")
    ctrl = ComputedTorqueIntegral.from_bandwidth(planar, pr.ConstantTrajectory(PLANAR_TARGET), 4.0)
    assert ComputedTorqueIntegral.name == "ct-integral"
    np.testing.assert_allclose(np.diag(ctrl.kp), 48.0)
    np.testing.assert_allclose(np.diag(ctrl.kd), 12.0)
    np.testing.assert_allclose(np.diag(ctrl.ki), 64.0)
    # s^3 + Kd s^2 + Kp s + Ki has the triple root -w
    np.testing.assert_allclose(np.roots([1.0, 12.0, 48.0, 64.0]), -4.0, atol=1e-4)
    q = PLANAR_TARGET + np.array([0.1, -0.2])
    for k in range(3):
        ctrl.compute_from_velocity(q, np.zeros(2), 0.001 * k)
    np.testing.assert_allclose(ctrl.integral, 0.002 * np.array([0.1, -0.2]))  # z = 0 at the first step
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.integral, np.zeros(2))


def test_ct_integral_integral_limit_clamps_the_integral() -> None:
    planar = load_arm("planar")
    ctrl = ComputedTorqueIntegral.from_bandwidth(
        planar, pr.ConstantTrajectory(PLANAR_TARGET), 4.0, integral_limit=[1e-3, 5e-4]
    )
    q = PLANAR_TARGET + np.array([0.5, -0.5])
    for k in range(50):
        ctrl.compute_from_velocity(q, np.zeros(2), 0.001 * k)
    np.testing.assert_allclose(ctrl.integral, [1e-3, -5e-4])
    with pytest.raises(ParameterError, match="integral_limit"):
        ComputedTorqueIntegral(planar, pr.ConstantTrajectory(PLANAR_TARGET), 1.0, 1.0, 1.0, integral_limit=-1.0)


def test_ct_integral_anti_windup_holds_the_integral_while_the_torque_saturates() -> None:
    """A 0.3 rad step with a torque box: frozen integration settles; the plant's clip alone winds up."""
    planar = load_arm("planar")
    traj = pr.ConstantTrajectory(PLANAR_TARGET)
    q0 = PLANAR_TARGET - 0.3
    limit = np.array([5.0, 1.25])
    guarded = ComputedTorqueIntegral.from_bandwidth(planar, traj, 5.0, limits=pr.Limits(torque=limit))
    held = simulate(guarded, 3.0, q0=q0, measurement=Measurement(feedback="velocity"))
    blind = ComputedTorqueIntegral.from_bandwidth(planar, traj, 5.0)  # limits only in the plant: it winds up
    wound = simulate(
        blind,
        3.0,
        q0=q0,
        plant=PinocchioPlant(planar, torque_limit=limit),
        measurement=Measurement(feedback="velocity"),
    )
    assert held.status == wound.status == "ok"
    assert guarded.frozen_steps > 100 and guarded.limited_steps >= guarded.frozen_steps  # 744 of 3000
    assert held.tracking_error.max() < 0.1  # overshoot 0.089 rad
    assert wound.tracking_error.max() > 0.5  # 0.80 rad
    assert np.abs(held.tracking_error[-1]).max() < 1e-3  # 7.7e-5 rad
    assert np.abs(wound.tracking_error[-1]).max() > 0.1  # 0.54 rad: still swinging at 3 s


# ------------------------------------------------------------------ the momentum observer
@pytest.mark.parametrize("feedback", ["momentum", "velocity"])
def test_momentum_observer_converges_to_the_external_torque_at_its_rate(feedback: str) -> None:
    """A matched constant torque d from t = 0.1 s: r(t) = d (1 - exp(-K_O (t - 0.1))), sample by sample."""
    planar = load_arm("planar")
    traj = sinusoid(planar, PLANAR_TARGET)
    d = np.array([1.0, -0.4])
    start, gain = 0.1, np.array([20.0, 50.0])
    ctrl = ComputedTorqueGMO.from_bandwidth(planar, traj, 5.0, observer_gain=gain)
    result = simulate(ctrl, 0.4, q0=traj(0.0)[0], v0=traj(0.0)[1], measurement=Measurement(feedback=feedback), disturbances=Disturbances(matched=StepDisturbance(d, start)))  # fmt: skip
    assert result.status == "ok", result.message
    # the same observer, fed the run's samples and applied torques, outside the controller
    observer = MomentumResidual(planar, gain)
    residual = np.array([
        observer.update(q, v, t, result.tau[k - 1] if k else None).copy()
        for k, (q, v, t) in enumerate(zip(result.q, result.v, result.t, strict=True))
    ])  # fmt: skip
    on = result.t >= start
    closed = np.zeros_like(residual)
    closed[on] = d * (1.0 - np.exp(-np.outer(result.t[on] - start, gain)))
    assert np.abs(residual[~on]).max() < 1e-4  # 1.3e-5 N m: the trapezoid on C^T v - g - D v
    assert np.abs(residual - closed).max() < 5e-4  # 1.0e-4 N m, for d = (1, -0.4) N m
    # the controller's own estimate at its last step (0.4 s: d (1 - e^-6) on the first joint)
    np.testing.assert_allclose(ctrl.residual, residual[-1], atol=1e-9)
    np.testing.assert_allclose(ctrl.residual, closed[-1], atol=2e-4)


def test_momentum_observer_exact_step_is_stable_where_euler_is_not() -> None:
    """K_O h = 3 (> 2, where r_k = r_k-1 + K_O h (tau_ext - r_k-1) diverges): the exact step still converges."""
    planar = load_arm("planar")
    observer = MomentumResidual(planar, 3000.0)
    np.testing.assert_allclose(observer.step_factor, np.exp(-3.0))
    q, v, d = PLANAR_TARGET, np.zeros(2), np.array([0.7, -0.2])
    tau = planar.gravity_torque(q) - d  # with d, p stays constant at rest
    for k in range(20):
        observer.update(q, v, 1e-3 * k, tau)
    np.testing.assert_allclose(observer.residual, d, atol=1e-9)
    with pytest.raises(ParameterError, match="reset"):
        observer.update(q, v, 0.0, tau)
    observer.reset()
    np.testing.assert_array_equal(observer.residual, np.zeros(2))
    with pytest.raises(ParameterError, match="positive"):
        MomentumResidual(planar, [10.0, 0.0])


def test_ct_gmo_tracks_a_payload_plant_better_than_computed_torque() -> None:
    """UR5 sinusoid, 20% payload, both at omega = 5 rad/s: RMSE 0.28 rad against 5.3e-3."""
    ur5 = load_arm("ur5")
    traj = sinusoid(ur5, UR5_TARGET)
    heavy = payload_plant(ur5)
    errors = {}
    for name, ctrl in {
        "ct": ComputedTorqueController(ur5, traj, 25.0, 10.0),
        "ct-gmo": ComputedTorqueGMO.from_bandwidth(ur5, traj, 5.0),
    }.items():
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
    assert errors["ct-gmo"] < 0.05 * errors["ct"]
    assert ComputedTorqueGMO.name == "ct-gmo"


@pytest.mark.parametrize("law", [ComputedTorqueIntegral, ComputedTorqueGMO])
def test_both_run_under_the_franka_like_sensor_and_with_momentum_feedback(law) -> None:
    """Encoders on a payload plant (velocity feedback); the plant's p on the exact plant; a matched step in both."""
    planar = load_arm("planar")
    traj = sinusoid(planar, PLANAR_TARGET)
    step = Disturbances(matched=StepDisturbance(np.array([1.0, 0.3]), 0.5))
    cases = [(PinocchioPlant(payload_plant(planar)), Measurement(sensor="franka-like")),
             (PinocchioPlant(planar), Measurement(feedback="momentum"))]  # fmt: skip
    for plant, measured in cases:
        result = simulate(law.from_bandwidth(planar, traj, 5.0), 1.0, q0=traj(0.0)[0], v0=traj(0.0)[1], plant=plant,
                          measurement=measured, disturbances=step)  # fmt: skip
        assert result.status == "ok", (measured, result.message)
        assert rmse(result) < 0.01, measured  # 4e-4 to 6.8e-3 rad (computed torque: 4.7e-3 to 2.0e-2)


# ------------------------------------------------------------------ PD + gravity
def test_pd_gravity_sampled_gains_keep_the_sampled_velocity_loop_inside_its_margin() -> None:
    panda = load_arm("panda")
    h = 1e-3
    kp, kd = pd_gravity_gains(panda, 10.0, h)
    inertias = sample_inertias(panda)
    worst = max(np.linalg.eigvals(np.linalg.solve(m, np.diag(kd))).real.max() for m in inertias)
    assert h * worst <= PD_MARGIN * (1 + 1e-9)
    largest = np.diagonal(inertias, axis1=1, axis2=2).max(axis=0)
    np.testing.assert_allclose(kd / (2 * np.sqrt(kp * largest)), 1.0)  # critically damped at the largest inertia
    assert np.all(np.sqrt(kp / largest) <= 10.0 + 1e-9)
    with pytest.raises(ParameterError, match="margin"):
        pd_gravity_gains(panda, 5.0, margin=1.0)
    # the former constructor still takes explicit gains
    ctrl = PDGravityController(panda, pr.ConstantTrajectory(panda.neutral()), 10.0, 1.0)
    np.testing.assert_allclose(np.diag(ctrl.kp), 10.0)


@pytest.fixture(scope="module")
def panda_setup() -> campaign.CampaignSetup:
    return campaign.with_duration(campaign.default_setup(load_arm("panda")), 0.5)


def test_pd_gravity_of_the_campaign_does_not_diverge_on_the_panda(panda_setup) -> None:
    """0.5 s runs at the campaign's bandwidth (5 rad/s) and at 10; the diag(M0) rule diverges at 250 Hz."""
    scenarios = (campaign.Scenario("exact"), campaign.ENCODER_SCENARIO, campaign.Scenario("250 Hz", control_rate=250.0))
    factory = campaign.controller_specs()["PD + gravity"]
    assert factory == tuning.PDGravityFactory("sampled")
    for bandwidth in (panda_setup.bandwidth, 10.0):
        setup = replace(panda_setup, bandwidth=bandwidth)
        for scenario in scenarios:
            record = campaign.run_one(setup, "PD + gravity", factory, scenario)
            assert record.status == "ok", (bandwidth, scenario.name, record.message)
            assert record.rmse < 0.05, (bandwidth, scenario.name)  # 0.018 to 0.027 rad
    old = tuning.PDGravityFactory("diag_m0")
    assert campaign.run_one(panda_setup, "old", old, scenarios[2]).status == "diverged"
    assert campaign.run_one(replace(panda_setup, bandwidth=10.0), "old", old, scenarios[1]).status == "diverged"
    with pytest.raises(ParameterError, match="rule"):
        tuning.PDGravityFactory("bogus")


# ------------------------------------------------------------------ the campaign's factories
def test_campaign_lists_both_with_the_computed_torque_bandwidth(panda_setup) -> None:
    specs = campaign.controller_specs()
    setup = replace(panda_setup, control_rate=250.0)
    w = setup.bandwidth
    integral, gmo = specs["ct-integral"], specs["ct-gmo"]
    assert campaign.describe(integral, setup) == (tuning.CT_INTEGRAL_FAMILY, {"kp": 3 * w**2, "kd": 3 * w, "ki": w**3})
    assert campaign.describe(gmo, setup) == (tuning.CT_GMO_FAMILY, {"kp": w**2, "kd": 2 * w, "observer_gain": 10 * w})
    assert {tuning.CT_INTEGRAL_FAMILY, tuning.CT_GMO_FAMILY} <= set(campaign.FAMILIES)
    for factory, law in ((integral, ComputedTorqueIntegral), (gmo, ComputedTorqueGMO)):
        ctrl = factory(setup)
        assert isinstance(ctrl, law) and ctrl.period == pytest.approx(1 / 250)
        assert pickle.loads(pickle.dumps(factory)) == factory
    assert isinstance(gmo(setup), ComputedTorqueGMO)
    np.testing.assert_allclose(gmo(setup).momentum_residual.gain, 10 * w)
