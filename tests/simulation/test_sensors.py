"""Sensor models: encoder quantization, difference and filtered velocity, delay, presets.

Every expected value is computed by hand (counts worked out in the comments) or in closed
form (trigonometric identities, the continuous filter's step response, the steady state of a
first-order recursion), never by running the sensor's own formulas. Real arms only: the
bundled planar arm, the Kinova Gen3 (continuous joints, nq = 9, nv = 6), the Panda with
its prismatic fingers.
"""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_robot import RobotModel
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.sensors import (
    SENSOR_PRESETS,
    VELOCITY_SOURCES,
    Sensor,
    SensorRunner,
    as_sensor,
    sensor_preset,
)

PI = math.pi
EIGHTH = PI / 4  # the grid step of an 8-count encoder


def _run(sensor: SensorRunner, qs: np.ndarray, vs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    out = [sensor.measure(q, v) for q, v in zip(qs, vs, strict=True)]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def _circle(theta: float, radius: float = 1.0) -> list[float]:
    return [radius * math.cos(theta), radius * math.sin(theta)]


# ------------------------------------------------------------------------ quantization
def test_revolute_angles_round_to_the_nearest_count() -> None:
    sensor = Sensor(counts_per_revolution=8).start(load_arm("planar"), 1e-3)
    # angle / (pi/4): 0.3 -> 0.38, -0.3 -> -0.38, 1.0 -> 1.27, -1.0 -> -1.27, 2.0 -> 2.55,
    # -2.5 -> -3.18, 3.0 -> 3.82, -3.0 -> -3.82
    cases = {
        (0.3, -0.3): (0.0, 0.0),
        (1.0, -1.0): (EIGHTH, -EIGHTH),
        (2.0, -2.5): (3 * EIGHTH, -3 * EIGHTH),
        (3.0, -3.0): (PI, -PI),
    }
    for q, expected in cases.items():
        np.testing.assert_allclose(sensor.quantize(np.array(q)), expected, rtol=0, atol=1e-15)


def test_exact_half_counts_go_to_the_even_count() -> None:
    """numpy's rounding: 0.5 -> 0, 1.5 -> 2, 2.5 -> 2, -0.5 -> 0, -1.5 -> -2, -2.5 -> -2 counts."""
    sensor = Sensor(counts_per_revolution=8).start(load_arm("planar"), 1e-3)
    for half, even in ((0.5, 0), (1.5, 2), (2.5, 2), (-0.5, 0), (-1.5, -2), (-2.5, -2), (3.5, 4)):
        angle = half * EIGHTH
        assert angle / EIGHTH == half  # the input is exactly on a half count
        got = sensor.quantize(np.array([angle, -angle]))
        assert got.tolist() == [even * EIGHTH, -even * EIGHTH]


def test_an_encoder_grade_grid_reads_within_half_a_count(rng: np.random.Generator) -> None:
    counts = 2**19
    step = 2 * PI / counts  # 1.198e-5 rad
    sensor = Sensor(counts_per_revolution=counts).start(load_arm("planar"), 1e-3)
    # 0.1 rad = 0.1 * 524288 / (2 pi) = 8344.30 counts -> 8344; -0.1 -> -8344
    np.testing.assert_allclose(sensor.quantize(np.array([0.1, -0.1])), [8344 * step, -8344 * step], rtol=1e-15)
    q = rng.uniform(-PI, PI, size=(200, 2))
    got = np.array([sensor.quantize(x) for x in q])
    assert np.max(np.abs(got - q)) <= step / 2 * (1 + 1e-9)
    counts_read = got / step
    np.testing.assert_allclose(counts_read, np.round(counts_read), rtol=0, atol=1e-6)


def test_continuous_joints_quantize_their_angle_and_stay_on_the_circle() -> None:
    kinova = load_arm("kinova")
    assert kinova.joint_types == ["continuous", "revolute", "revolute", "continuous", "revolute", "continuous"]
    sensor = Sensor(counts_per_revolution=8).start(kinova, 1e-3)
    # continuous 3.1 (3.95 counts -> 4: pi), revolute 1.0 (-> pi/4), revolute -2.5 (-> -3pi/4),
    # continuous -2.0 given off the unit circle (-2.55 -> -3: -3pi/4), revolute 0.3 (-> 0),
    # continuous -3.1 (-3.95 -> -4: -pi)
    q = np.array([*_circle(3.1), 1.0, -2.5, *_circle(-2.0, radius=2.0), 0.3, *_circle(-3.1)])
    half = math.sqrt(0.5)
    expected = [-1.0, 0.0, EIGHTH, -3 * EIGHTH, -half, -half, 0.0, -1.0, 0.0]
    np.testing.assert_allclose(sensor.quantize(q), expected, rtol=0, atol=1e-15)


def test_prismatic_joints_use_counts_per_metre_or_stay_exact() -> None:
    import example_robot_data as erd

    panda = RobotModel.from_pinocchio(erd.load("panda").model)  # 7 revolute joints, 2 prismatic fingers
    assert panda.position_units[-2:] == ["m", "m"]
    q = np.array([0.1, -0.1, 0.0, -1.0, 0.0, 1.0, 0.3, 0.01234, 0.03456])
    angles_only = Sensor(counts_per_revolution=8).start(panda, 1e-3).quantize(q)
    np.testing.assert_allclose(angles_only, [0, 0, 0, -EIGHTH, 0, EIGHTH, 0, 0.01234, 0.03456], rtol=0, atol=1e-15)
    # 10^4 counts/m (0.1 mm): 123.4 -> 123, 345.6 -> 346 counts
    fingers_only = Sensor(counts_per_metre=10_000).start(panda, 1e-3).quantize(q)
    np.testing.assert_allclose(fingers_only, [*q[:7], 0.0123, 0.0346], rtol=0, atol=1e-15)


# ------------------------------------------------------------------------ velocity
def test_difference_of_a_quantized_ramp() -> None:
    """q = (+2t, -2t) at dt = 0.1 s on an 8-count grid; the velocity jumps by a count per period."""
    dt = 0.1
    sensor = Sensor(counts_per_revolution=8, velocity="difference").start(load_arm("planar"), dt)
    t = dt * np.arange(7)
    qs = np.column_stack([2 * t, -2 * t])
    vs = np.tile([2.0, -2.0], (7, 1))
    q_meas, v_meas = _run(sensor, qs, vs)
    # 0.2 k / (pi/4) = 0, 0.25, 0.51, 0.76, 1.02, 1.27, 1.53 -> counts 0, 0, 1, 1, 1, 1, 2
    counts = np.array([0, 0, 1, 1, 1, 1, 2])
    np.testing.assert_allclose(q_meas, np.column_stack([counts * EIGHTH, -counts * EIGHTH]), rtol=0, atol=1e-15)
    jump = EIGHTH / dt  # 2.5 pi rad/s: one count in one period
    # first sample: the plant's velocity; then (q_k - q_k-1) / dt of the counts
    expected = np.array([[2.0, -2.0], [0, 0], [jump, -jump], [0, 0], [0, 0], [0, 0], [jump, -jump]])
    np.testing.assert_allclose(v_meas, expected, rtol=1e-14, atol=1e-12)


def test_difference_of_a_sine_is_the_chord_slope() -> None:
    """(sin w t_k - sin w t_k-1) / dt = 2 sin(w dt / 2) cos(w (t_k - dt/2)) / dt, exact q."""
    dt, amplitude, omega = 1e-3, 0.4, 2 * PI * 3.0
    sensor = Sensor(velocity="difference").start(load_arm("planar"), dt)
    t = dt * np.arange(400)
    qs = np.column_stack([amplitude * np.sin(omega * t), np.full_like(t, 0.7)])
    vs = np.column_stack([amplitude * omega * np.cos(omega * t), np.zeros_like(t)])
    _, v_meas = _run(sensor, qs, vs)
    chord = 2 * amplitude * math.sin(omega * dt / 2) * np.cos(omega * (t[1:] - dt / 2)) / dt
    assert v_meas[0].tolist() == [amplitude * omega, 0.0]
    np.testing.assert_allclose(v_meas[1:, 0], chord, rtol=0, atol=1e-10)
    np.testing.assert_allclose(v_meas[:, 1], 0.0, atol=0)


def test_the_difference_wraps_across_pi_on_a_continuous_joint() -> None:
    kinova = load_arm("kinova")
    dt = 0.01
    sensor = Sensor(velocity="difference").start(kinova, dt)
    q = kinova.neutral()
    q[0:2] = _circle(PI - 0.05)
    sensor.measure(q, np.zeros(6))
    q[0:2] = _circle(-PI + 0.05)  # 0.1 rad further, across the cut of atan2
    _, v = sensor.measure(q, np.zeros(6))
    np.testing.assert_allclose(v, [10.0, 0, 0, 0, 0, 0], rtol=1e-9, atol=1e-9)


def test_filtered_ramp_follows_the_continuous_step_response() -> None:
    """A ramp of rate r read at rest at t = 0: the filter's output is r (1 - exp(-2 pi fc t_k)) at the samples."""
    dt, fc, rate = 1e-3, 20.0, 1.5
    sensor = Sensor(velocity="filtered", cutoff_hz=fc).start(load_arm("planar"), dt)
    t = dt * np.arange(300)
    qs = np.column_stack([rate * t, -rate * t])
    vs = np.zeros_like(qs)  # the first sample's velocity (and the filter's initial state): 0
    _, v_meas = _run(sensor, qs, vs)
    step = rate * (1 - np.exp(-2 * PI * fc * t))
    np.testing.assert_allclose(v_meas[:, 0], step, rtol=0, atol=1e-11)
    np.testing.assert_allclose(v_meas[:, 1], -step, rtol=0, atol=1e-11)
    # after one time constant 1/(2 pi fc) = 7.96 ms the output is at 1 - 1/e of the rate
    assert v_meas[8, 0] == pytest.approx(rate * (1 - math.exp(-8 / 7.9577)), rel=1e-4)


def test_filtered_sine_is_the_steady_state_plus_a_decaying_transient() -> None:
    r"""Input d_k = Re(D e^{j W k}) (the chord slope of A sin w t, W = w dt), filter
    y_k = (1 - a) y_k-1 + a d_k: y_k = Re(H D e^{j W k}) + (y_0 - Re(H D)) (1 - a)^k,
    H = a / (1 - (1 - a) e^{-j W}), a = 1 - exp(-2 pi fc dt).
    """
    dt, fc, amplitude = 1e-3, 10.0, 0.3
    omega = 2 * PI * fc  # a sine at the cut-off frequency
    sensor = Sensor(velocity="filtered", cutoff_hz=fc).start(load_arm("planar"), dt)
    n = 1000
    t = dt * np.arange(n)
    qs = np.column_stack([amplitude * np.sin(omega * t), np.zeros(n)])
    vs = np.column_stack([amplitude * omega * np.cos(omega * t), np.zeros(n)])
    _, v_meas = _run(sensor, qs, vs)

    a = 1 - math.exp(-2 * PI * fc * dt)
    w = omega * dt
    d = -1j * amplitude * (1 - np.exp(-1j * w)) / dt  # sin x = Re(-j e^{jx})
    h = a / (1 - (1 - a) * np.exp(-1j * w))
    k = np.arange(n)
    steady = np.real(h * d * np.exp(1j * w * k))
    y0 = amplitude * omega  # the first sample: the plant's velocity
    expected = steady + (y0 - steady[0]) * (1 - a) ** k
    np.testing.assert_allclose(v_meas[:, 0], expected, rtol=0, atol=1e-10)
    # the physics: at the cut-off the amplitude is about 1/sqrt(2) of A w
    assert np.max(np.abs(v_meas[500:, 0])) == pytest.approx(amplitude * omega / math.sqrt(2), rel=0.01)


# ------------------------------------------------------------------------ delay
def test_the_delay_shifts_by_whole_periods_and_holds_the_first_measurement() -> None:
    sensor = Sensor(delay_periods=2).start(load_arm("planar"), 1e-3)
    k = np.arange(6.0)
    q_meas, v_meas = _run(sensor, np.column_stack([0.1 * k, -0.1 * k]), np.column_stack([k, -k]))
    np.testing.assert_allclose(q_meas[:, 0], [0, 0, 0, 0.1, 0.2, 0.3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(q_meas[:, 1], [0, 0, 0, -0.1, -0.2, -0.3], rtol=0, atol=1e-15)
    assert v_meas[:, 0].tolist() == [0, 0, 0, 1, 2, 3]
    assert v_meas[:, 1].tolist() == [0, 0, 0, -1, -2, -3]


def test_delay_applies_after_quantization_and_difference() -> None:
    """The ramp of test_difference_of_a_quantized_ramp, one period late."""
    dt = 0.1
    model = Sensor(counts_per_revolution=8, velocity="difference", delay_periods=1)
    sensor = model.start(load_arm("planar"), dt)
    t = dt * np.arange(7)
    q_meas, v_meas = _run(sensor, np.column_stack([2 * t, -2 * t]), np.tile([2.0, -2.0], (7, 1)))
    jump = EIGHTH / dt
    np.testing.assert_allclose(q_meas[:, 0], np.array([0, 0, 0, 1, 1, 1, 1]) * EIGHTH, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v_meas[:, 0], [2.0, 2.0, 0, jump, 0, 0, 0], rtol=1e-14, atol=1e-12)


def test_reset_starts_a_new_run() -> None:
    sensor = Sensor(velocity="filtered", cutoff_hz=50.0, delay_periods=3).start(load_arm("planar"), 1e-3)
    for k in range(10):
        sensor.measure(np.array([0.01 * k, 0.0]), np.array([10.0, 0.0]))
    sensor.reset()
    q, v = sensor.measure(np.array([0.5, -0.5]), np.array([1.0, 2.0]))
    assert q.tolist() == [0.5, -0.5] and v.tolist() == [1.0, 2.0]  # the new run's first sample, not the old ones


def test_the_ideal_sensor_returns_the_state_unchanged(rng: np.random.Generator) -> None:
    kinova = load_arm("kinova")
    model = as_sensor(None)
    assert model == Sensor() == SENSOR_PRESETS["ideal"] and model.is_ideal
    sensor = model.start(kinova, 1e-3)
    for _ in range(3):
        q, v = kinova.random_configuration(rng), rng.normal(size=6)
        q_meas, v_meas = sensor.measure(q, v)
        assert q_meas.tolist() == q.tolist() and v_meas.tolist() == v.tolist()
        q_meas[:] = 0.0
        assert not np.all(q == 0.0)  # new arrays, not views of the plant's state


# ------------------------------------------------------------------------ presets
def test_preset_values() -> None:
    franka, ur = sensor_preset("franka-like"), sensor_preset("ur-like")
    assert franka == Sensor(
        counts_per_revolution=524288, velocity="filtered", cutoff_hz=100.0, delay_periods=1, control_rate=1000.0
    )
    assert ur == Sensor(
        counts_per_revolution=262144, velocity="filtered", cutoff_hz=50.0, delay_periods=1, control_rate=500.0
    )
    assert not franka.is_ideal and not ur.is_ideal
    assert list(SENSOR_PRESETS) == ["ideal", "franka-like", "ur-like"]
    assert as_sensor("ur-like") is ur and as_sensor(franka) is franka
    # both filters: exp(-2 pi 100 / 1000) = exp(-2 pi 50 / 500) = 0.533488
    assert franka.start(load_arm("panda"), 1e-3).alpha == pytest.approx(0.466512, abs=1e-6)
    assert ur.start(load_arm("ur5"), 2e-3).alpha == pytest.approx(0.466512, abs=1e-6)


def test_a_preset_refuses_another_rate_unless_released() -> None:
    ur5 = load_arm("ur5")
    with pytest.raises(ParameterError, match="meant for 500 Hz but the run samples at 1000 Hz"):
        sensor_preset("ur-like").start(ur5, 1e-3)
    released = dataclasses.replace(sensor_preset("ur-like"), control_rate=None)
    assert released.start(ur5, 1e-3).alpha == pytest.approx(1 - math.exp(-2 * PI * 50 * 1e-3))


def test_models_are_frozen_and_picklable() -> None:
    franka = sensor_preset("franka-like")
    with pytest.raises(dataclasses.FrozenInstanceError):
        franka.delay_periods = 2  # type: ignore[misc]
    with pytest.raises(TypeError):
        SENSOR_PRESETS["mine"] = franka  # type: ignore[index]
    assert pickle.loads(pickle.dumps(franka)) == franka
    assert VELOCITY_SOURCES == ("exact", "difference", "filtered")


# ------------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"counts_per_revolution": 0}, "counts_per_revolution must be a positive integer"),
        ({"counts_per_revolution": -8}, "counts_per_revolution must be a positive integer"),
        ({"counts_per_revolution": 2.5}, "counts_per_revolution must be a positive integer"),
        ({"counts_per_revolution": True}, "counts_per_revolution must be a positive integer"),
        ({"counts_per_metre": 0}, "counts_per_metre must be a positive integer"),
        ({"velocity": "kalman"}, "velocity must be one of"),
        ({"velocity": "filtered"}, "needs cutoff_hz"),
        ({"velocity": "difference", "cutoff_hz": 50.0}, "cutoff_hz applies to velocity='filtered'"),
        ({"velocity": "filtered", "cutoff_hz": 0.0}, "cutoff_hz must be positive"),
        ({"velocity": "filtered", "cutoff_hz": math.inf}, "cutoff_hz must be positive"),
        ({"velocity": "filtered", "cutoff_hz": math.nan}, "cutoff_hz must be positive"),
        ({"delay_periods": -1}, "delay_periods must be a whole number"),
        ({"delay_periods": 1.5}, "delay_periods must be a whole number"),
        ({"control_rate": 0.0}, "control_rate must be positive"),
    ],
)
def test_bad_models_are_refused(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        Sensor(**kwargs)  # type: ignore[arg-type]


def test_numpy_integers_are_accepted() -> None:
    model = Sensor(counts_per_revolution=np.int64(4096), delay_periods=np.int32(2))
    assert type(model.counts_per_revolution) is int and type(model.delay_periods) is int


def test_bad_runs_are_refused() -> None:
    planar = load_arm("planar")
    with pytest.raises(ParameterError, match="below the Nyquist frequency 500 Hz"):
        Sensor(velocity="filtered", cutoff_hz=500.0).start(planar, 1e-3)
    with pytest.raises(ParameterError, match="dt must be a positive period"):
        Sensor().start(planar, 0.0)
    with pytest.raises(ParameterError, match="robot must be a RobotModel"):
        Sensor().start(planar.model, 1e-3)
    with pytest.raises(ParameterError, match="unknown sensor preset 'franka'; known: ideal, franka-like, ur-like"):
        sensor_preset("franka")
    with pytest.raises(ParameterError, match="sensor must be a Sensor"):
        as_sensor(8)  # type: ignore[arg-type]
    sensor = Sensor().start(planar, 1e-3)
    with pytest.raises(DimensionError):
        sensor.measure(np.zeros(3), np.zeros(2))
    with pytest.raises(DimensionError):
        sensor.measure(np.zeros(2), np.zeros(3))


# ------------------------------------------------------------------ in the closed loop
class _Probe:
    """A controller that holds a small torque and keeps what it was given (plain object, no last_step)."""

    def __init__(self, robot: RobotModel) -> None:
        self.period = 1e-3
        self.robot = robot
        self.seen: list[tuple[np.ndarray, np.ndarray]] = []
        self.nv = robot.nv

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.compute_from_velocity(q, p, t)

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        self.seen.append((np.array(q), np.array(v)))
        return 0.5 * np.sin(3.0 * t) * np.ones(self.nv)


def test_simulate_feeds_the_controller_quantized_delayed_measurements() -> None:
    from pbsmc_robot import simulate

    robot = load_arm("planar")
    counts = 4096
    model = Sensor(counts_per_revolution=counts, velocity="difference", delay_periods=2)
    probe = _Probe(robot)
    # the sensor's delivery itself: the sample at its own time (the "predict" policy moves it on)
    result = simulate(probe, 0.05, q0=np.array([0.3, -0.2]), v0=np.array([1.0, -2.0]), measurement=Measurement(sensor=model, latency_policy="sample"))  # fmt: skip
    step = 2.0 * np.pi / counts
    quantized = step * np.round(result.q / step)  # by hand from the true samples
    dt = 1e-3
    for k, (q_seen, v_seen) in enumerate(probe.seen):
        j = max(k - 2, 0)
        np.testing.assert_allclose(q_seen, quantized[j], atol=1e-15)
        expected_v = result.v[0] if j == 0 else (quantized[j] - quantized[j - 1]) / dt
        np.testing.assert_allclose(v_seen, expected_v, rtol=1e-9, atol=1e-9)
    # an ideal sensor is no sensor at all
    ideal = simulate(_Probe(robot), 0.05, q0=np.array([0.3, -0.2]), measurement=Measurement(sensor="ideal"))
    plain = simulate(_Probe(robot), 0.05, q0=np.array([0.3, -0.2]))
    np.testing.assert_array_equal(ideal.q, plain.q)
    with pytest.raises(ParameterError, match="feedback='velocity'"):
        simulate(_Probe(robot), 0.05, measurement=Measurement(sensor=model, feedback="momentum"))


def test_pbsmc_tracks_through_the_franka_like_sensor() -> None:
    import pbsmc_robot as pr
    from pbsmc_robot.bundled import PAPER_GAINS

    robot = load_arm("planar")
    ctrl = pr.PBSMCController(
        robot, pr.PlanarCircleTrajectory(), pr.LinearSurface(PAPER_GAINS), pr.NormPotential(2.0, 1.0, 2.0), discretization=ImplicitStep(period=1e-3),
    )  # fmt: skip
    exact = pr.simulate(ctrl, 6.0)  # the paper's slow surface (K = [[2, 0], [2, 2]]): 5 s to settle
    measured = pr.simulate(ctrl, 6.0, measurement=Measurement(sensor="franka-like"))
    assert measured.status == "ok"
    late = measured.t >= 5.0
    err_exact = float(np.abs(exact.tracking_error[late]).max())
    err_measured = float(np.abs(measured.tracking_error[late]).max())
    assert err_measured < 5e-3  # tracks (measured 1.0e-3 rad; 9.7e-5 with exact measurements)
    assert err_measured > err_exact  # and the sensor does cost accuracy
