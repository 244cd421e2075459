"""A new controller takes one file: written here, it runs in simulate, under the limits, and in the campaign.

docs/architecture.md, "Where new parts go": a joint-space law subclasses
:class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw` and implements ``_torque``; the
input checks, the guard, the torque and rate limits, stale-sample holding and ``period`` come
with the base class. Any object with ``compute(q, p, t)`` and ``period`` runs in ``simulate``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies import campaign
from pbsmc_robot.controllers.numpy_law import NumpyLaw, TrackingErrors
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.exceptions import ImplausibleInputError, ParameterError
from pbsmc_robot.simulation.measurement import Measurement


class DampedGravityPD(NumpyLaw):
    """tau = g(q) - Kp q~ - Kd (v - qd_d): PD about the trajectory with gravity compensation, for this test."""

    def __init__(self, robot: pr.RobotModel, trajectory: Any, kp: float, kd: float, **options: Any) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp, self.kd = kp, kd

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        q_err, v_err, _, _ = errors
        _, _, gravity = self._dynamics(q, v)
        return gravity - self.kp * q_err - self.kd * v_err


class Hold:
    """The smallest controller ``simulate`` accepts: a period, its arm and ``compute``."""

    period = 2e-3

    def __init__(self, robot: pr.RobotModel, tau: np.ndarray) -> None:
        self.robot = robot
        self.tau = tau

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.tau.copy()


def test_a_new_joint_space_law_is_the_pd_gravity_law_it_restates(rng: np.random.Generator) -> None:
    """Independent route: the library's PD + gravity with the same diagonal gains gives the same torque."""
    robot = load_arm("ur5")
    trajectory = pr.SinusoidTrajectory(robot.neutral(), 0.2 * np.ones(robot.nv), 1.0, robot=robot)
    mine = DampedGravityPD(robot, trajectory, 100.0, 20.0, limits=pr.Limits(guard="off"))
    reference = PDGravityController(robot, trajectory, 100.0, 20.0, limits=pr.Limits(guard="off"))
    for k in range(5):
        q = robot.integrate(robot.neutral(), rng.uniform(-0.5, 0.5, robot.nv))
        v = rng.normal(size=robot.nv)
        t = 0.01 * k
        np.testing.assert_allclose(
            mine.compute_from_velocity(q, v, t), reference.compute_from_velocity(q, v, t), rtol=1e-12, atol=1e-12
        )


def test_the_new_law_inherits_the_period_the_guard_and_the_limits() -> None:
    robot = load_arm("panda")
    middle = 0.5 * (robot.model.lowerPositionLimit + robot.model.upperPositionLimit)  # inside every joint range
    trajectory = pr.SinusoidTrajectory(middle, 0.2 * np.ones(robot.nv), 1.0, robot=robot)
    rate = 200.0
    law = DampedGravityPD(robot, trajectory, 400.0, 40.0, period=2e-3, limits=pr.Limits(rate=rate))
    result = pr.simulate(law, 0.2, q0=middle + 0.05, measurement=Measurement(feedback="velocity"))
    assert result.status == "ok" and result.control_rate == pytest.approx(500.0)  # the controller's period
    steps = np.abs(np.diff(np.asarray(result.tau), axis=0))
    assert steps.max() <= rate * 2e-3 * (1 + 1e-9) and law.limited_steps > 0  # the base class's rate limit
    spike = np.full(robot.nv, 10.0 * float(np.max(robot.model.velocityLimit)))
    with pytest.raises(ImplausibleInputError):
        law.compute_from_velocity(middle, spike, 1.0)


def test_the_smallest_protocol_controller_and_a_campaign_factory() -> None:
    planar = load_arm("planar")
    result = pr.simulate(Hold(planar, np.array([0.1, 0.0])), 0.1)
    assert result.status == "ok" and result.t.size == 51 and np.allclose(np.diff(result.t), 2e-3)

    class NoPeriod:
        def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
            return np.zeros(2)

    with pytest.raises(ParameterError, match="period"):
        pr.simulate(NoPeriod(), 0.1)  # type: ignore[arg-type]


def test_a_plain_factory_runs_the_new_law_in_the_campaign_at_each_scenarios_period() -> None:
    setup = campaign.default_setup(load_arm("planar"), duration=0.5)
    slow = campaign.Scenario("250 Hz", control_rate=250.0)

    def mine(s: campaign.CampaignSetup) -> DampedGravityPD:
        return DampedGravityPD(s.robot, s.trajectory, 100.0, 20.0, period=s.control_period)

    record = campaign.run_one(setup, "mine", mine, slow)
    assert record.status == "ok" and record.family == campaign.CUSTOM_FAMILY
    assert record.control_period == pytest.approx(1 / 250) and record.rmse < 0.05

    def ignores_the_rate(s: campaign.CampaignSetup) -> DampedGravityPD:  # built for the default 1 kHz
        return DampedGravityPD(s.robot, s.trajectory, 100.0, 20.0)

    refused = campaign.run_one(setup, "wrong period", ignores_the_rate, slow)
    assert refused.status == "failed" and "period" in refused.message  # never a silently different loop
