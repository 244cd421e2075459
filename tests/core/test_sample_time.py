"""A sample knows when it was measured: the latency rule of simulate and ControlLoop (docs/simulation.md).

The routes compared: the simulator's chain against a ControlLoop driven in lock-step with the
library's plant (the driver of test_loop_observer.py), the samples a controller written here is
given against the plant's true state, and a constant-velocity trajectory under a pure delay,
tracked by the law at the sample's own time against the same law handed the present time.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm
from test_loop_observer import PERIOD, PLANT_STEP, SensedArm, planar_setup

import pbsmc_robot as pr
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.observers.prediction import LATENCY_POLICIES, LatencyRule, latency_policy
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.sensors import Sensor, sensor_preset
from pbsmc_robot.simulation.simulator import simulate

pytestmark = pytest.mark.filterwarnings("ignore::pbsmc_robot.exceptions.ClockWarning")

# Largest |tau_loop - tau_simulate| over the 0.1 s run, N m (and 1e-12 of |tau|, up to 50 N m).
# Measured: 1.4e-17 (sample), 2.2e-16 (predict), 3.8e-12 (predict, eso: 1e-13 of the torque),
# 2.8e-17 (sample and predict, kinematic: the loop's timestamped path against simulate's fixed period);
# (sample, eso) 1.4e-10: the two plants (the driver's PinocchioStepper and simulate's) differ at the last bit
# (1e-17 N m in the torques of the first route), and that closed loop (the observer's estimate one
# period old) amplifies it, to 1.0e-9 by 0.3 s.
LOCK_STEP = {
    ("sample", None): 1e-12,
    ("predict", None): 1e-12,
    ("predict", "eso"): 1e-12,
    ("sample", "eso"): 1e-8,
    ("predict", "kinematic"): 1e-12,
    ("sample", "kinematic"): 1e-12,
}


@pytest.mark.parametrize(("policy", "observer"), list(LOCK_STEP))
def test_the_loop_gives_the_simulators_torques_under_each_latency_policy(policy: str, observer: str | None) -> None:
    """Planar arm, franka-like sensor (2^19 counts, 100 Hz filtered velocity, one period of delay): a
    ControlLoop fed the delayed samples stamped with their measurement time writes simulate's torques,
    without an estimator and with each of eso and kinematic."""
    planar, trajectory, controller = planar_setup()
    q0 = trajectory(0.0)[0]
    sensor_model = sensor_preset("franka-like")
    duration = 0.1
    res = simulate(controller, duration, q0=q0, plant=PinocchioPlant(planar, plant_rate=1.0 / PLANT_STEP), measurement=Measurement(sensor=sensor_model, observer=observer, latency_policy=policy))  # fmt: skip
    assert res.status == "ok"
    arm = SensedArm(planar, q0, sensor=sensor_model.start(planar, PERIOD))
    loop = arm.loop(controller, observer=observer, delay_periods=sensor_model.delay_periods, latency_policy=policy)
    report = loop.run(cycles=len(res.t))
    assert report.ok and report.stale == 0 and report.missed == 0
    np.testing.assert_allclose(
        np.array(arm.written[:-1]), res.tau_command, rtol=1e-12, atol=LOCK_STEP[policy, observer]
    )
    other = "sample" if policy == "predict" else "predict"  # the policy is what the torques depend on
    alternative = simulate(controller, duration, q0=q0, plant=PinocchioPlant(planar, plant_rate=1.0 / PLANT_STEP), measurement=Measurement(sensor=sensor_model, observer=observer, latency_policy=other))  # fmt: skip
    assert np.max(np.abs(alternative.tau_command - res.tau_command)) > 1e-6


class Recorder:
    """A controller written here: records the ``(q, v, t)`` it is given, commands gravity."""

    def __init__(self, robot: pr.RobotModel) -> None:
        self.robot = robot
        self.period = PERIOD
        self.calls: list[tuple[np.ndarray, np.ndarray, float]] = []
        self._data = robot.model.createData()

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        raise AssertionError("velocity feedback only")

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        self.calls.append((np.array(q), np.array(v), float(t)))
        return np.array(pin.computeGeneralizedGravity(self.robot.model, self._data, q)) + 0.3


@pytest.mark.parametrize("delay", [1, 3])
def test_a_delayed_sample_carries_its_measurement_time(delay: int) -> None:
    """With a pure delay of d periods the controller's k-th call gets the true state of step k - d
    with the time (k - d) h (``"sample"``), or that state moved on by d h v at k h (``"predict"``)."""
    planar = load_arm("planar")
    sensor = Sensor(delay_periods=delay)
    q0, v0 = np.array([0.2, -0.3]), np.array([0.5, -0.4])
    runs = {}
    for policy in LATENCY_POLICIES:
        recorder = Recorder(planar)
        res = simulate(recorder, 0.05, q0=q0, v0=v0, measurement=Measurement(sensor=sensor, latency_policy=policy))
        runs[policy] = (recorder.calls, res)
    calls, res = runs["sample"]
    for k in range(delay, len(calls)):
        q, v, t = calls[k]
        np.testing.assert_array_equal(q, res.q[k - delay])
        np.testing.assert_array_equal(v, res.v[k - delay])
        assert t == pytest.approx(res.t[k - delay], abs=1e-15)
    assert calls[0][2] == pytest.approx(-delay * PERIOD)  # the first samples: the sensor ran before the run
    calls, res = runs["predict"]
    for k in range(delay, len(calls)):
        q, v, t = calls[k]
        moved = pin.integrate(planar.model, res.q[k - delay], delay * PERIOD * res.v[k - delay])
        np.testing.assert_allclose(q, moved, rtol=0, atol=1e-15)
        assert t == pytest.approx(res.t[k], abs=1e-15)


def constant_velocity(q0: np.ndarray, velocity: np.ndarray) -> Any:
    def trajectory(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return q0 + velocity * t, velocity.copy(), np.zeros_like(velocity)

    return trajectory


class PresentTime:
    """The former convention, for comparison only: the delayed sample handed the present time."""

    def __init__(self, controller: pr.PBSMCController, delay: float) -> None:
        self.controller, self.delay = controller, delay
        self.period, self.trajectory, self.robot = controller.period, controller.trajectory, controller.robot

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return self.controller.compute_from_velocity(q, v, t + self.delay)

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.controller.compute(q, p, t + self.delay)

    def reset(self) -> None:
        self.controller.reset()


def test_a_pure_delay_costs_the_sample_time_law_little_and_the_present_time_law_v_h() -> None:
    """Planar arm (exact model) on q_d = q0 + v t, v = (0.8, -0.6) rad/s, started on it; exact
    samples one period late; the implicit law with h' = 5 h, alpha = 0.3, r = 1.5. At the sample's
    own time the law sees the arm's true error then; handed the present time it sees an error of
    v h (RMS 7.1e-4 rad) that is not there, and tracks about that far off. Measured RMSE over
    t > 0.5 s: 5.5e-8 rad (sample), 5.5e-8 (predict), 7.0e-4 (present time)."""
    planar = load_arm("planar")
    q0, velocity = np.array([0.1, 0.2]), np.array([0.8, -0.6])
    trajectory = constant_velocity(q0, velocity)
    sensor = Sensor(delay_periods=1)

    def rmse(controller: Any, policy: str) -> float:
        res = simulate(
            controller, 1.0, q0=q0, v0=velocity, measurement=Measurement(sensor=sensor, latency_policy=policy)
        )
        assert res.status == "ok"
        return float(np.sqrt(np.mean(np.square(res.tracking_error[res.t > 0.5]))))

    def law() -> pr.PBSMCController:
        return pr.PBSMCController(
            planar, trajectory, pr.LinearSurface(10.0 * np.eye(2)), pr.NormPotential(5.0, 1.5, 2.0),
            discretization=pr.ImplicitStep.in_periods(PERIOD, 5, 0.3), factor="symmetric",
        )  # fmt: skip

    at_sample = rmse(law(), "sample")
    predicted = rmse(law(), "predict")
    present = rmse(PresentTime(law(), PERIOD), "sample")
    v_h = float(np.sqrt(np.mean(np.square(velocity)))) * PERIOD
    assert present > 0.5 * v_h, (present, v_h)
    assert at_sample < 1e-3 * present and predicted < 1e-3 * present, (at_sample, predicted, present)


def test_latency_rule_arguments() -> None:
    planar = load_arm("planar")
    assert latency_policy(None) in LATENCY_POLICIES
    with pytest.raises(ParameterError, match="latency_policy must be one of"):
        latency_policy("now")
    with pytest.raises(ParameterError, match="delay_periods must be a whole number"):
        LatencyRule(planar, "predict", -1, PERIOD)
    rule = LatencyRule(planar, "predict", 2, PERIOD)
    assert rule.latency == pytest.approx(2 * PERIOD) and not rule.is_identity
    with pytest.raises(DimensionError):
        rule.velocity_sample(np.zeros(3), np.zeros(2), 0.0)
    assert LatencyRule(planar, "predict", 0, PERIOD).is_identity
    assert LatencyRule(planar, "sample", 2, PERIOD).is_identity
    with pytest.raises(ParameterError, match="latency_policy"):
        simulate(planar_setup()[2], 0.01, measurement=Measurement(latency_policy="later"))


def _library_controllers(robot: pr.RobotModel, trajectory: Any) -> dict[str, Any]:
    from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
    from pbsmc_robot.controllers.computed_torque import (
        ComputedTorqueController,
        ComputedTorqueGMO,
        ComputedTorqueIntegral,
    )
    from pbsmc_robot.controllers.pd_gravity import PDGravityController
    from pbsmc_robot.controllers.slotine_li import SlotineLiController

    options: dict[str, Any] = {"period": PERIOD, "limits": pr.Limits(guard="off")}
    return {
        "pbsmc": pr.PBSMCController(robot, trajectory, pr.LinearSurface(10.0 * np.eye(2)),
                                    pr.NormPotential(5.0, 1.0, 2.0), discretization=pr.ImplicitStep(PERIOD),
                                    factor="symmetric"),
        "kpes": pr.KPESController(robot, trajectory, pr.LinearSurface(10.0 * np.eye(2)), pr.QuadraticPotential(10.0),
                                  1.0, period=PERIOD, factor="symmetric"),
        "computed-torque": ComputedTorqueController(robot, trajectory, 400.0, 40.0, **options),
        "ct-integral": ComputedTorqueIntegral.from_bandwidth(robot, trajectory, 20.0, **options),
        "ct-gmo": ComputedTorqueGMO.from_bandwidth(robot, trajectory, 20.0, **options),
        "pd-gravity": PDGravityController(robot, trajectory, 100.0, 10.0, **options),
        "slotine-li": SlotineLiController(robot, trajectory, 5.0, 3.0, **options),
        "smc": BoundaryLayerSMC(robot, trajectory, 5.0, 2.0, 0.5, **options),
    }  # fmt: skip


@pytest.mark.parametrize("policy", LATENCY_POLICIES)
def test_every_library_controller_compares_the_sample_with_the_trajectory_at_its_time(policy: str) -> None:
    """Two periods of pure delay: the last call (step n) of PBSMC, KPES and every baseline sampled the
    trajectory at the sample's time (n - 2) h (``"sample"``) or at the torque's n h (``"predict"``)."""
    planar = load_arm("planar")
    trajectory = constant_velocity(np.array([0.1, 0.2]), np.array([0.8, -0.6]))
    sensor = Sensor(delay_periods=2)
    for name, controller in _library_controllers(planar, trajectory).items():
        res = simulate(controller, 0.02, q0=trajectory(0.0)[0], v0=trajectory(0.0)[1], measurement=Measurement(sensor=sensor, latency_policy=policy))  # fmt: skip
        n = len(res.t) - 1
        expected = trajectory((n - 2) * PERIOD if policy == "sample" else n * PERIOD)[0]
        np.testing.assert_allclose(controller.last_step.q_d, expected, rtol=0, atol=1e-15, err_msg=name)
