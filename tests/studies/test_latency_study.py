"""The latency study (pbsmc_apps/studies/latency.py, docs/simulation.md "The time a sample carries").

Checked against other routes: its RMSE against the simulator's own metrics, its plants against the
Pinocchio model they are built from, its "now" wrapper against the controller called at the shifted
time, its table against records written here.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies import latency
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.sensors import Sensor
from pbsmc_robot.simulation.simulator import simulate


def test_rmse_after_is_the_metrics_rmse_over_the_same_window() -> None:
    planar = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.array([0.3, -0.4]), 0.3 * np.ones(2), 2.0, robot=planar)
    controller = pr.PBSMCController(planar, trajectory, pr.LinearSurface(10.0 * np.eye(2)),
                                    pr.NormPotential(5.0, 1.0, 2.0), factor="symmetric")  # fmt: skip
    after = 0.1005  # between two samples: "> after" and the metrics' ">= settling_time" are the same window
    res = simulate(
        controller, 0.3, q0=np.zeros(2), measurement=Measurement(sensor=Sensor(delay_periods=1))
    ).with_metrics(settling_time=after)
    per_joint = np.asarray(res.metrics.tracking_rmse)
    assert latency.rmse_after(res, after) == pytest.approx(float(np.sqrt(np.mean(per_joint**2))), rel=1e-12)
    assert latency.rmse_after(res, 1.0) != latency.rmse_after(res, 1.0)  # no sample after 1 s: nan


def test_the_plants_carry_the_model_error_asked_for() -> None:
    robot = load_arm("ur5")
    plants = latency.plants(robot)
    assert len(plants) == len(latency.PAYLOADS)
    nominal = pin.computeTotalMass(robot.model)
    for plant, payload in zip(plants, latency.PAYLOADS, strict=True):
        np.testing.assert_array_equal(plant.model.armature, 0.1)
        np.testing.assert_allclose(plant.damping, 2.0 * np.asarray(robot.damping), rtol=1e-12)
        ratios = [plant.model.inertias[j].mass / robot.model.inertias[j].mass for j in range(1, robot.model.njoints)]
        scaled = ratios[:-1]  # the last body also carries the payload
        assert all(0.7 <= r <= 1.3 for r in scaled) and len(set(np.round(scaled, 9))) > 1
        assert pin.computeTotalMass(plant.model) != pytest.approx(nominal + payload, abs=1e-6)  # masses scaled too
    assert not np.allclose(plants[0].model.inertias[1].mass, plants[1].model.inertias[1].mass)  # seeds differ


def test_present_time_hands_the_controller_the_shifted_time() -> None:
    planar = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.array([0.3, -0.4]), 0.3 * np.ones(2), 2.0, robot=planar)

    def law() -> pr.PBSMCController:
        return pr.PBSMCController(planar, trajectory, pr.LinearSurface(10.0 * np.eye(2)),
                                  pr.NormPotential(5.0, 1.0, 2.0), factor="symmetric")  # fmt: skip

    wrapped, direct = latency.PresentTime(law(), 2e-3), law()
    q, v = np.array([0.31, -0.42]), np.array([0.1, 0.2])
    for k in range(3):
        np.testing.assert_array_equal(
            wrapped.compute_from_velocity(q, v, k * 1e-3), direct.compute_from_velocity(q, v, k * 1e-3 + 2e-3)
        )
    assert wrapped.period == direct.period and wrapped.last_step is not None


def test_the_table_takes_the_worst_plant_and_names_the_divergences() -> None:
    def record(policy: str, plant: int, rmse: float, observer: str = "none") -> dict:
        return {"arm": "a", "law": latency.LAWS[0], "observer": observer, "policy": policy, "plant": plant,
                "rmse": rmse}  # fmt: skip

    records = [record("sample", 0, 1e-4), record("sample", 1, 3e-4), record("predict", 0, 2e-4),
               record("predict", 1, math.nan), record("now", 0, 5e-4), record("now", 1, 4e-4),
               record("sample", 0, 1e-3, "eso"), record("predict", 0, 2e-3, "eso")]  # fmt: skip
    rows = latency.worst_table(records)
    assert rows[2] == f"| a | {latency.LAWS[0]} | eso | 1.00e-03 | 2.00e-03 | (= predict) |"
    assert rows[3] == f"| a | {latency.LAWS[0]} | none | 3.00e-04 | diverged | 5.00e-04 |"


def test_the_controllers_are_the_settings_of_the_table() -> None:
    robot = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.array([0.3, -0.4]), 0.3 * np.ones(2), 2.0, robot=robot)
    gains = np.diag([3.0, 2.0])
    makers = latency.controllers(robot, trajectory, gains, "symmetric", 1e-3, scale=2.0, r=1.3)
    assert tuple(makers) == latency.LAWS
    tight, long_, gmo = (make() for make in makers.values())
    for ctrl, periods, alpha in ((tight, 1, 0.6), (long_, 5, 0.3)):
        step = ctrl.discretization
        assert (step.horizon_periods, step.disturbance_gain) == pytest.approx((periods, alpha))
        np.testing.assert_array_equal(ctrl.torque_rate_limit, latency.RATE_LIMIT)
        np.testing.assert_array_equal(ctrl.surface.K, 2.0 * gains)
        assert ctrl.potential.r == 1.3
    np.testing.assert_allclose(gmo.kp, 1600.0 * np.eye(2))  # w = 40: K_p = w^2
    assert makers[latency.LAWS[0]]() is not tight  # a fresh controller per run
