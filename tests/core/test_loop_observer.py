"""The state observer inside the fixed-rate loop (LoopMeasurement(observer=...), docs/observer.md "In your own loop").

Faster than real time, as in test_loop.py: a fake clock whose ``sleep`` steps the library's ``PinocchioStepper``
(a real Pinocchio model) under the torque last written, and an arm that samples its state, through
an optional sensor model, when the loop reads it. The expected values come from other routes: the
simulator on the same plant and sensor, the plant's true state, the controller's own limits.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import load_arm, loop_keywords

import pbsmc_robot as pr
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.loop import ControlLoop
from pbsmc_robot.observers.state import StateObserver
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.plant import PinocchioPlant, PinocchioStepper
from pbsmc_robot.simulation.sensors import SensorRunner, sensor_preset
from pbsmc_robot.simulation.simulator import simulate

PERIOD = 1e-3
SUB = 10  # plant steps per period
PLANT_STEP = PERIOD / SUB

# Jitter, missed cycles and stale stretches space the controller's calls irregularly: the implicit
# law may restart its estimate and warn (ClockWarning), as in test_loop.py.
pytestmark = pytest.mark.filterwarnings("ignore::pbsmc_robot.exceptions.ClockWarning")


def controller_of(robot: pr.RobotModel, trajectory: Any, **options: Any) -> pr.PBSMCController:
    return pr.PBSMCController(
        robot, trajectory, pr.LinearSurface(10.0 * np.eye(robot.nv)), pr.NormPotential(5.0, 1.0, 2.0),
        discretization=ImplicitStep(period=PERIOD), factor="symmetric", **options,
    )  # fmt: skip


def planar_setup(**options: Any) -> tuple[pr.RobotModel, pr.SinusoidTrajectory, pr.PBSMCController]:
    planar = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.array([0.3, -0.4]), 0.3 * np.ones(2), 2.0, robot=planar, ramp=0.2)
    return planar, trajectory, controller_of(planar, trajectory, **options)


class SensedArm:
    """Fake time, the library's PinocchioStepper, and a sensor that samples the arm when the loop reads it.

    ``read_state`` returns ``(q, v, t)`` of the plant's state at the last plant step, through
    ``sensor`` (a started :class:`~pbsmc_robot.simulation.sensors.SensorRunner`, measured once per fresh
    sample) if given; ``t`` is the time the sample was measured: that step's time (exactly
    ``k * PERIOD`` on the period grid) less the sensor's delay, the simulator's stamp.
    ``jitter(i)`` adds seconds to the i-th sleep (a wake-up early or late); ``drop`` holds the read
    indices at which the sensor publishes nothing new (the previous sample again: stale).
    ``first_v`` replaces the first sample's velocity (an unprimed velocity filter).
    """

    def __init__(
        self,
        plant_model: pr.RobotModel,
        q0: np.ndarray,
        v0: np.ndarray | None = None,
        sensor: SensorRunner | None = None,
    ) -> None:
        self.plant = PinocchioStepper(plant_model, PLANT_STEP, integrator="semi-implicit")
        self.start = 50.0  # the loop's clock origin: not the arm's time base
        self.elapsed = 0.0
        self.steps = 0
        self.q = q0.copy()
        self.v = np.zeros(plant_model.nv) if v0 is None else v0.copy()
        self.tau = np.zeros(plant_model.nv)
        self.sensor = sensor
        self.jitter: Any = lambda i: 0.0
        self.drop: set[int] = set()
        self.first_v: np.ndarray | None = None
        self.sleeps = 0
        self.reads = 0
        self.sample: tuple[np.ndarray, np.ndarray, float] | None = None
        self.truth: list[tuple[np.ndarray, np.ndarray, float]] = []  # the true (q, v, t) of each fresh sample
        self.written: list[np.ndarray] = []

    def clock(self) -> float:
        return self.start + self.elapsed

    def sleep(self, seconds: float) -> None:
        extra = self.jitter(self.sleeps)
        self.sleeps += 1
        self.elapsed += seconds + extra
        target = math.floor(self.elapsed / PLANT_STEP + 1e-6)
        if target > self.steps:
            self.q, self.v = self.plant.advance(self.steps * PLANT_STEP, self.q, self.v, self.tau, target - self.steps)
            self.steps = target

    def read_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        index = self.reads
        self.reads += 1
        if index in self.drop and self.sample is not None:
            return self.sample
        delay = 0 if self.sensor is None else self.sensor.model.delay_periods
        t = (self.steps // SUB - delay) * PERIOD + (self.steps % SUB) * PLANT_STEP
        q, v = (self.q, self.v) if self.sensor is None else self.sensor.measure(self.q, self.v)
        if index == 0 and self.first_v is not None:
            v = self.first_v
        self.sample = (np.array(q), np.array(v), t)
        self.truth.append((self.q.copy(), self.v.copy(), t))
        return self.sample

    def write_torque(self, tau: np.ndarray) -> None:
        self.written.append(np.array(tau, dtype=float))
        self.tau = np.array(tau, dtype=float)

    def loop(self, controller: Any, **options: Any) -> ControlLoop:
        options.setdefault("warm_up", False)  # read i is cycle i
        return ControlLoop(
            controller,
            self.read_state,
            self.write_torque,
            clock=self.clock,
            sleep=self.sleep,
            **loop_keywords(**options),
        )


def tracking_rmse(arm: SensedArm, trajectory: Any, robot: pr.RobotModel, after: float) -> float:
    errors = [robot.difference(trajectory(t)[0], q) for q, _, t in arm.truth if t >= after]
    return float(np.sqrt(np.mean(np.square(errors))))


# ----------------------------------------------------------------------- the simulator's law
@pytest.mark.parametrize("sensor_name", ["ideal", "franka-like"])
def test_the_loop_with_an_observer_gives_the_simulators_torques(sensor_name: str) -> None:
    """Lock-step with the simulator: same plant, same sensor (grid, filter, one period of delay), the
    same observer: the loop's torques are ``simulate(..., observer="eso")``'s to 1e-9 N m, so a user
    who calls the controller from their own loop gets the law the simulator shows."""
    planar, trajectory, controller = planar_setup()
    q0 = trajectory(0.0)[0]
    sensor_model = sensor_preset(sensor_name)
    res = simulate(controller, 0.5, q0=q0, plant=PinocchioPlant(planar, plant_rate=1.0 / PLANT_STEP), measurement=Measurement(sensor=sensor_model, observer="eso", latency_policy="predict"))  # fmt: skip
    assert res.status == "ok" and res.saturation_count == 0
    sensor = None if sensor_model.is_ideal else sensor_model.start(planar, PERIOD)
    arm = SensedArm(planar, q0, sensor=sensor)
    loop = arm.loop(controller, observer="eso", delay_periods=sensor_model.delay_periods, latency_policy="predict")
    report = loop.run(cycles=len(res.t))
    assert report.ok and report.stale == 0 and report.missed == 0
    np.testing.assert_allclose(np.array([q for q, _, _ in arm.truth]), res.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(arm.written[:-1]), res.tau_command, rtol=0, atol=1e-9)
    # Not the law without the observer: the estimate is what the controller got.
    plain = simulate(
        controller,
        0.5,
        q0=q0,
        plant=PinocchioPlant(planar, plant_rate=1.0 / PLANT_STEP),
        measurement=Measurement(sensor=sensor_model),
    )
    assert np.max(np.abs(plain.tau_command - res.tau_command)) > 1e-3


# ----------------------------------------------------------------------- jitter, drops, limits
def jittered(arm: SensedArm, seed: int, drop_fraction: float, late: tuple[int, ...]) -> None:
    """Wake-ups early or late by up to 20% of the period (seeded), ``late`` ones 1.5 periods late
    (a missed cycle each), and a fraction of the reads that deliver nothing new (stale)."""
    rng = np.random.default_rng(seed)
    extra = PLANT_STEP * rng.integers(-2, 3, size=5000).astype(float)
    extra[list(late)] = 1.5 * PERIOD
    arm.jitter = lambda i: float(extra[i])
    arm.drop = set(np.flatnonzero(rng.random(5000) < drop_fraction).tolist())


def test_jittered_timestamps_and_dropped_samples_still_track_within_the_torque_limits() -> None:
    """Planar arm started 0.05 rad off the trajectory, controller torque limit [60, 25] N m (it binds in
    the transient); wake-ups +-20% of h, 10% of the samples dropped, 3 missed cycles.

    Measured: tracking RMSE over t >= 0.5 s 4.9e-4 rad, against 5.1e-4 for the loop without observer
    on exact samples on the period grid (the transient from the offset dominates both); the
    observer's q error at each fresh sample at most 2.3e-6 rad after 0.1 s; every torque written
    within the limits.
    """
    limit = np.array([60.0, 25.0])
    planar, trajectory, controller = planar_setup(limits=pr.Limits(torque=limit))
    q0 = trajectory(0.0)[0] + np.array([0.05, -0.05])
    reference = SensedArm(planar, q0)
    assert reference.loop(controller).run(duration=1.0).ok  # no observer, no jitter, no drops
    arm = SensedArm(planar, q0)
    jittered(arm, seed=1, drop_fraction=0.1, late=(100, 400, 700))
    loop, rows = estimates_of(arm, controller, observer="eso")
    report = loop.run(duration=1.0)
    assert report.ok and report.missed == 3 and report.stale > 50
    intervals = np.diff([t for _, _, t in arm.truth])
    assert intervals.min() < 0.85 * PERIOD and intervals.max() > 2.5 * PERIOD  # jitter, drops, missed cycles
    written = np.array(arm.written[:-1])
    assert controller.limited_steps > 0  # the limit binds
    assert np.all(np.abs(written) <= limit + 1e-12)
    assert np.all(np.abs(arm.written[-1]) <= limit)  # the safe stop's g(q)
    observed, plain = (tracking_rmse(a, trajectory, planar, 0.5) for a in (arm, reference))
    assert observed < 1e-3 and observed < 1.1 * plain, (observed, plain)
    q_errors = [float(np.max(np.abs(dq))) for t, dq, _ in rows[:-1] if t >= 0.1]
    assert max(q_errors) < 5e-6, max(q_errors)


# ----------------------------------------------------------------------- initial state and runs
def estimates_of(arm: SensedArm, controller: Any, **options: Any) -> tuple[ControlLoop, list[tuple[Any, ...]]]:
    """A loop whose writes record ``(t, q_hat - q_true, v_hat - v_true)`` at the last fresh sample."""
    rows: list[tuple[Any, ...]] = []

    def write(tau: np.ndarray) -> None:
        estimator = loop.estimator
        assert estimator is not None
        q_true, v_true, t = arm.truth[-1]
        rows.append((t, estimator.q_hat - q_true, estimator.v_hat - v_true))
        arm.write_torque(tau)

    options.setdefault("warm_up", False)
    loop = ControlLoop(controller, arm.read_state, write, clock=arm.clock, sleep=arm.sleep, **loop_keywords(**options))
    return loop, rows


def test_a_wrong_initial_state_converges_inside_the_loop() -> None:
    """The arm moves at v0 = (0.5, -0.5) rad/s, the first sample says 0 (an unprimed velocity filter):
    the observer starts 0.5 rad/s wrong and, under the jitter of the test above, converges to the
    error floor of a run started right (its model's 1 kHz prediction on an accelerating arm).

    Measured: |v_hat - v| 0.5, 0.12 at 20 ms, 1.5e-2 at 50 ms, 4.5e-3 at 100 ms; after 0.1 s at most
    3.6e-3 rad/s against 3.6e-3 for the run started right; |q_hat - q| below 1e-5 rad from 70 ms.
    """

    def run(first_v: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        planar, trajectory, controller = planar_setup()
        arm = SensedArm(planar, trajectory(0.0)[0], v0=np.array([0.5, -0.5]))
        arm.first_v = first_v
        jittered(arm, seed=2, drop_fraction=0.0, late=())
        loop, rows = estimates_of(arm, controller, observer=StateObserver(bandwidth=150.0))
        assert loop.run(duration=0.2).ok
        assert tracking_rmse(arm, trajectory, planar, 0.1) < 1e-3
        rows = rows[:-1]
        return (np.array([row[0] for row in rows]), np.array([np.max(np.abs(row[1])) for row in rows]),
                np.array([np.max(np.abs(row[2])) for row in rows]))  # fmt: skip

    t, q_error, v_error = run(np.zeros(2))
    _, _, v_floor = run(None)
    assert v_error[0] == pytest.approx(0.5) and v_floor[0] < 1e-12
    assert q_error[t >= 0.07].max() < 1e-5
    assert v_error[t >= 0.05].max() < 2e-2
    assert v_error[t >= 0.1].max() < 1.2 * v_floor[t >= 0.1].max(), (v_error[t >= 0.1].max(), v_floor.max())


def test_the_observer_is_reset_at_every_run_start_and_the_warm_up_leaves_no_trace() -> None:
    """Two runs on a moving arm: the second's first estimate is its first sample (q exactly, v to
    1e-12), not the first run's estimate carried over; a warm-up (one sample through the observer
    and the controller before the clock starts) changes no torque."""
    planar, trajectory, controller = planar_setup()
    arm = SensedArm(planar, trajectory(0.0)[0])
    loop, rows = estimates_of(arm, controller, observer="eso")
    assert loop.run(cycles=100).ok
    arm.write_torque(controller.compute_from_velocity(arm.q, arm.v, 0.1))  # the arm moves on between runs
    arm.sleep(0.0123)
    count = len(rows)
    assert loop.run(cycles=50).ok
    _, dq, dv = rows[count]
    assert np.max(np.abs(arm.truth[100][1])) > 1e-2  # it moves
    np.testing.assert_array_equal(dq, np.zeros(2))
    np.testing.assert_allclose(dv, np.zeros(2), rtol=0, atol=1e-12)

    runs = []
    for warm_up in (False, True):
        planar, trajectory, controller = planar_setup()
        arm = SensedArm(planar, trajectory(0.0)[0], v0=np.array([0.2, 0.1]))
        arm.drop = {1 + warm_up} if warm_up else {1}  # the same cycle's sample dropped
        report = arm.loop(controller, observer="eso", warm_up=warm_up).run(cycles=100)
        assert report.ok and report.stale == 1
        runs.append(np.array(arm.written))
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-9)


def test_the_observer_is_told_what_the_arm_got_over_a_ramped_dropout() -> None:
    """A 5-sample dropout under stale_policy="ramp": the loop writes a ramp to g(q), not the
    controller's torque, and tells the observer (command_stale). At the first sample after it the
    velocity estimate is as good as before the dropout (measured 3.3e-4 rad/s, 2.8e-4 just before);
    told only the held torque (command_stale not called), 2.4e-3 rad/s."""
    planar, trajectory, controller = planar_setup()
    arm = SensedArm(planar, trajectory(0.0)[0])
    arm.drop = set(range(300, 305))
    loop, rows = estimates_of(arm, controller, observer="eso", stale_policy="ramp", ramp_cycles=5)
    report = loop.run(cycles=400)
    assert report.ok and report.stale == 5
    ramp = np.array(arm.written[299:305])
    assert np.max(np.abs(ramp[-1] - ramp[0])) > 1.0  # the torque the arm got moved (N m)
    v_error = [float(np.max(np.abs(dv))) for _, _, dv in rows]
    before, after = float(np.median(v_error[280:300])), v_error[305]
    assert after < 2.0 * before, (after, before)


def test_a_non_finite_q_is_a_controller_error_and_its_cycle_is_predicted_over() -> None:
    """A NaN q at read 200 (an encoder fault): the observer refuses it (NonFiniteError), the loop holds
    the last torque for that cycle and tells the observer (command_stale); the next sample resumes."""
    planar, trajectory, controller = planar_setup()
    arm = SensedArm(planar, trajectory(0.0)[0])
    read = arm.read_state

    def read_state() -> tuple[np.ndarray, np.ndarray, float]:
        q, v, t = read()
        return (np.full(2, np.nan), v, t) if arm.reads == 201 else (q, v, t)

    arm.read_state = read_state  # type: ignore[method-assign]
    loop, rows = estimates_of(arm, controller, observer="eso")
    report = loop.run(cycles=300)
    assert report.ok and report.controller_errors == 1 and report.first_error is not None
    assert report.first_error.startswith("NonFiniteError")
    np.testing.assert_array_equal(arm.written[200], arm.written[199])
    v_error = [float(np.max(np.abs(dv))) for _, _, dv in rows]
    assert v_error[201] < 2.0 * float(np.median(v_error[180:200])), v_error[195:205]


def test_no_observer_is_todays_loop_bit_for_bit() -> None:
    """``observer=None`` and ``"none"`` write the torques of a loop built without the argument."""
    runs = []
    for options in ({}, {"observer": None}, {"observer": "none"}):
        planar, trajectory, controller = planar_setup()
        arm = SensedArm(planar, trajectory(0.0)[0])
        jittered(arm, seed=4, drop_fraction=0.1, late=(50,))
        loop = arm.loop(controller, **options)
        assert loop.observer is None and loop.estimator is None
        assert loop.run(duration=0.2).ok
        runs.append(np.array(arm.written))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])


class VelocityOnly:
    """A controller with compute_from_velocity only: no route for an estimate of p."""

    def __init__(self, robot: pr.RobotModel) -> None:
        self.robot = robot
        self.period = PERIOD

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return np.zeros(self.robot.nv)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"observer": "kalman"}, r"unknown observer 'kalman'; known: none, eso"),
        ({"observer": 150.0}, r"observer must be a StateObserver, a KinematicObserver, a name or None, got float"),
        ({"observer": StateObserver(bandwidth=1000.0)}, r"w_o h = 1 > 0\.5"),
        ({"observer": "eso", "delay_periods": -1}, r"delay_periods must be an integer >= 0, got -1"),
        ({"observer": "eso", "delay_periods": 1.5}, r"delay_periods must be an integer >= 0, got 1\.5"),
        ({"observer": "eso", "delay_periods": True}, r"delay_periods must be an integer"),
        ({"delay_periods": 1, "latency_policy": "now"}, r"latency_policy must be one of \('sample', 'predict'\)"),
        ({"observer": "eso", "velocity_only": True}, r"the controller must have compute\(q, p, t\), got VelocityOnly"),
    ],
)
def test_bad_observer_arguments_are_parameter_errors(options: dict[str, Any], match: str) -> None:
    planar, _, pbsmc = planar_setup()
    controller: Any = pbsmc
    if options.pop("velocity_only", False):
        controller = VelocityOnly(planar)
    arm = SensedArm(planar, np.zeros(2))
    with pytest.raises(ParameterError, match=match):
        arm.loop(controller, **options)


# ----------------------------------------------------------------------- the observer on real timestamps
def _undamped_planar() -> pr.RobotModel:
    from pbsmc_robot.simulation.model_error import perturbed_model

    return perturbed_model(load_arm("planar"), friction_scale=0.0)


def _drive_jittered(timed: bool, seed: int = 3) -> tuple[float, float]:
    """The observer on an exact model (the undamped planar arm) fed the exact q at jittered sample
    times (intervals 0.8 h to 1.2 h, a 3 h gap every 100 samples); its worst q and v errors after 0.1 s."""
    arm = _undamped_planar()
    rng = np.random.default_rng(seed)
    plant = PinocchioStepper(arm, PLANT_STEP)
    q, v = np.array([0.3, -0.4]), np.zeros(2)
    observer = StateObserver().start(arm, PERIOD)
    observer.reset(q, v)
    step, worst_q, worst_v = 0, 0.0, 0.0
    for j in range(600):
        t = step * PLANT_STEP
        observer.observe(q, t) if timed else observer.observe(q)
        if t >= 0.1:
            worst_q = max(worst_q, float(np.max(np.abs(observer.q_hat - q))))
            worst_v = max(worst_v, float(np.max(np.abs(observer.v_hat - v))))
        tau = arm.gravity_torque(q) + np.array([2.0, 1.0]) * math.sin(10 * t)
        observer.command(tau)
        n = 3 * SUB if j % 100 == 50 else SUB + int(rng.integers(-2, 3))
        q, v = plant.advance(t, q, v, tau, n)
        step += n
    return worst_q, worst_v


def test_the_observer_predicts_over_the_measured_intervals() -> None:
    """Jittered and long intervals: observe(q, t) keeps the estimate to 1e-6 rad and 3e-3 rad/s
    (measured 1.0e-6, 2.2e-3); the fixed-period form on the same samples is off by 1.2e-3 rad and
    0.25 rad/s."""
    timed_q, timed_v = _drive_jittered(True)
    fixed_q, fixed_v = _drive_jittered(False)
    assert timed_q < 2e-6 and timed_v < 3e-3, (timed_q, timed_v)
    assert fixed_q > 100 * timed_q and fixed_v > 50 * timed_v, (fixed_q, fixed_v)


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_timestamps_on_the_period_grid_give_the_fixed_period_numbers(delay: int) -> None:
    """observe(q, t0 + k h) is observe(q), bit for bit (the simulator's path), at t0 = 1.7e3 s too."""
    arm = load_arm("planar")
    rng = np.random.default_rng(delay)
    for t0 in (0.0, 1.7e3):
        fixed, timed = (StateObserver().start(arm, PERIOD, delay) for _ in range(2))
        for observer in (fixed, timed):
            observer.reset(np.array([0.3, -0.2]), np.array([0.1, 0.0]))
        for k in range(200):
            y = np.array([0.3, -0.2]) + 0.01 * np.sin(k * PERIOD * np.array([3.0, 5.0]))
            a, b = fixed.observe(y), timed.observe(y, t0 + k * PERIOD)
            np.testing.assert_array_equal(a[0], b[0])
            np.testing.assert_array_equal(a[1], b[1])
            tau = rng.standard_normal(2)
            fixed.command(tau)
            timed.command(tau)
        np.testing.assert_array_equal(fixed.d_hat, timed.d_hat)


def test_a_stale_period_is_predicted_with_the_torque_written_and_not_corrected() -> None:
    """Exact model and q. After 50 fresh periods, 5 stale ones whose torques ramp by 0.8 N m a period
    (what a loop's "ramp" policy writes), then a fresh sample. Told the ramp by command_stale, the
    estimate there is as close as before the stretch (measured 2.4e-3 rad/s against 2.2e-3, the
    model's discretization); told only the held torque, 8.4e-2 rad/s off."""
    arm = _undamped_planar()
    errors = []
    for told in (True, False):
        plant = PinocchioStepper(arm, PLANT_STEP)
        q, v = np.array([0.3, -0.4]), np.array([0.1, 0.2])
        observer = StateObserver().start(arm, PERIOD)
        observer.reset(q, v)
        t, tau = 0.0, np.zeros(2)
        for _ in range(51):  # fresh periods
            observer.observe(q, t)
            tau = arm.gravity_torque(q)
            observer.command(tau)
            q, v = plant.advance(t, q, v, tau, SUB)
            t += PERIOD
        before = float(np.max(np.abs(observer.v_hat - v)))  # predicted one period past the last sample
        held = tau
        for j in range(1, 6):  # stale periods: the torque written changes, no sample
            written = held + 0.8 * j * np.ones(2)
            observer.command_stale(written if told else held)
            q, v = plant.advance(t, q, v, written, SUB)
            t += PERIOD
        observer.observe(q, t)
        errors.append((before, float(np.max(np.abs(observer.v_hat - v)))))
    (before, told_error), (_, held_error) = errors
    assert told_error < 1.5 * max(before, 2e-3) and held_error > 20 * told_error, errors


def test_timestamp_errors_are_parameter_errors() -> None:
    arm = load_arm("planar")
    observer = StateObserver().start(arm, PERIOD)
    observer.reset(np.zeros(2))
    with pytest.raises(ParameterError, match="command_stale"):
        observer.command_stale(np.zeros(2))  # no timed observe yet
    q_first, _ = observer.observe(np.zeros(2), 1.0)
    with pytest.raises(ParameterError, match="command_stale"):
        observer.command_stale(np.zeros(2))  # the command is due first
    observer.command(np.ones(2))
    # A repeated timestamp: no correction, however different the reading.
    q_again, p_again = observer.observe(np.array([0.1, 0.1]), 1.0)
    np.testing.assert_array_equal(q_again, q_first)
    observer.command(np.ones(2))
    with pytest.raises(ParameterError, match=r"time went back: observe at t = 0\.999 s after t = 1\.0 s"):
        observer.observe(np.zeros(2), 0.999)
    for bad in (math.nan, math.inf, "1.0"):
        with pytest.raises(ParameterError, match="t must be a finite number of seconds"):
            observer.observe(np.zeros(2), bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="mixed in one run"):
        observer.observe(np.zeros(2))
    fixed = StateObserver().start(arm, PERIOD)
    fixed.reset(np.zeros(2))
    fixed.observe(np.zeros(2))
    fixed.command(np.zeros(2))
    with pytest.raises(ParameterError, match="command_stale"):
        fixed.command_stale(np.zeros(2))
    with pytest.raises(ParameterError, match="mixed in one run"):
        fixed.observe(np.zeros(2), 1e-3)
