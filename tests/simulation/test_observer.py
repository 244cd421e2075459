"""The extended-state observer in momentum coordinates (pbsmc_robot.observers, docs/observer.md).

Real arms and real Pinocchio only. The true states come from the library's plant integrated ten
times finer than the observer's period; the expected values come from another route: the error
matrix's eigenvalues built here, Pinocchio's gravity of the perturbed model, the sensor's own
velocity, a closed-loop run without the observer.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.observers.balance import momentum_balance
from pbsmc_robot.observers.state import MAX_BANDWIDTH_PERIOD, OBSERVERS, StateObserver, observer_gains
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import PinocchioPlant, PinocchioStepper
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.sensors import sensor_preset
from pbsmc_robot.simulation.simulator import simulate

SUBSTEPS = 10


def _drive(robot, plant_model, observer, sensor, q0, v0, steps, h, torque):
    """Run the plant under ``torque(k, q)`` and the observer on the sensor's readings; arrays per step."""
    plant = PinocchioStepper(plant_model, h / SUBSTEPS)
    q, v = q0.copy(), v0.copy()
    rows = {"q": [], "v": [], "q_hat": [], "v_hat": [], "v_sensor": [], "d_hat": []}
    for k in range(steps):
        q_meas, v_meas = (q, v) if sensor is None else sensor.measure(q, v)
        if k == 0 and observer.delay_periods == 0 and not observer.started:
            observer.reset(q_meas, v_meas)
        observer.observe(q_meas)
        for name, value in (("q", q), ("v", v), ("q_hat", observer.q_hat), ("v_hat", observer.v_hat),
                            ("v_sensor", v_meas), ("d_hat", observer.d_hat)):  # fmt: skip
            rows[name].append(np.array(value))
        tau = torque(k, q)
        observer.command(tau)
        q, v = plant.advance(k * h, q, v, tau, SUBSTEPS)
    return {name: np.array(value) for name, value in rows.items()}


# ------------------------------------------------------------------------ gains and checks
@pytest.mark.parametrize("w_h", [0.01, 0.15, 0.5])
def test_the_gains_put_a_triple_error_pole_at_exp_minus_w_h(w_h: float) -> None:
    h = 1e-3
    l1, l2, l3 = observer_gains(w_h / h, h)
    A = np.array([[1.0, h, h * h], [0.0, 1.0, h], [0.0, 0.0, 1.0]])  # symplectic Euler with a constant f
    F = (np.eye(3) - np.outer([l1, l2, l3], [1.0, 0.0, 0.0])) @ A
    # the characteristic polynomial of F, not its (ill-conditioned) triple eigenvalue
    np.testing.assert_allclose(np.poly(F), np.poly([math.exp(-w_h)] * 3), rtol=0, atol=1e-12)
    if w_h == 0.01:  # one period of the continuous ESO's gains 3 w, 3 w^2, w^3 for small w h
        w = w_h / h
        np.testing.assert_allclose([l1 / h, l2 / h, l3 / h], [3 * w, 3 * w**2, w**3], rtol=0.02)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_momentum_balance_is_m_dot_v_minus_the_bias_and_damping(name: str) -> None:
    """beta = C^T v - g - D v against dM/dt v - (C v + g) - D v, with dM/dt by central differences of crba."""
    arm = load_arm(name)
    model, data = arm.model, arm.model.createData()
    rng = np.random.default_rng(27)
    damping = rng.uniform(0.1, 2.0, arm.nv)
    q = pin.randomConfiguration(model, -np.ones(arm.nq), np.ones(arm.nq))
    v = rng.uniform(-1.0, 1.0, arm.nv)

    def inertia(x: np.ndarray) -> np.ndarray:
        upper = np.triu(pin.crba(model, data, x))
        return upper + np.triu(upper, 1).T

    eps = 1e-6
    m_dot = (inertia(pin.integrate(model, q, eps * v)) - inertia(pin.integrate(model, q, -eps * v))) / (2 * eps)
    bias = pin.rnea(model, data, q, v, np.zeros(arm.nv))  # C(q, v) v + g(q)
    expected = m_dot @ v - bias - damping * v
    coriolis = pin.computeCoriolisMatrix(model, data, q, v).copy()
    gravity = pin.computeGeneralizedGravity(model, data, q).copy()
    beta = momentum_balance(coriolis, v, gravity, damping)
    np.testing.assert_allclose(beta, expected, rtol=0, atol=1e-7 * (1.0 + np.max(np.abs(expected))))


def test_bad_input_is_refused_with_a_clear_error() -> None:
    planar = load_arm("planar")
    for bad in (0.0, -1.0, math.inf, "fast", True):
        with pytest.raises(ParameterError, match="bandwidth"):
            StateObserver(bandwidth=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"w_o h = 1 > 0.5: use a bandwidth of at most 500 rad/s"):
        StateObserver(bandwidth=1000.0).start(planar, 1e-3)
    assert MAX_BANDWIDTH_PERIOD == 0.5
    with pytest.raises(ParameterError, match="delay_periods"):
        StateObserver().start(planar, 1e-3, -1)
    running = StateObserver().start(planar, 1e-3)
    with pytest.raises(ParameterError, match="reset"):
        running.observe(np.zeros(2))
    with pytest.raises(DimensionError):
        running.reset(np.zeros(3))
    running.reset(np.zeros(2))
    with pytest.raises(DimensionError):
        running.observe(np.zeros(3))
    running.observe(np.zeros(2))
    with pytest.raises(DimensionError):
        running.command(np.zeros(3))
    running.command(np.zeros(2))
    with pytest.raises(ParameterError, match="once per observe"):
        running.command(np.zeros(2))
    running.observe(np.zeros(2))
    with pytest.raises(ParameterError, match="after every observe"):
        running.observe(np.zeros(2))
    with pytest.raises(ParameterError, match="unknown observer 'kalman'; known: none, eso"):
        Measurement(observer="kalman")


# ------------------------------------------------------------------------ the estimate
def test_a_wrong_initial_state_decays_at_the_rate_of_the_pole() -> None:
    """Exact plant (the planar arm without its URDF damping), exact q, no delay, w_o = 150 rad/s.

    The error of an observer started wrong minus that of one started right (which removes the
    floor of the model's 1 kHz discretization) decays as ``k^2 exp(-w_o k h)``, a triple pole.
    The fitted rate is within 10% of w_o (measured 146 rad/s). With the URDF damping kept it is
    about 60% of w_o at 100 rad/s: the damping's term in the error dynamics, which the gains do not
    cancel, moves a triple pole by its cube root (docs/observer.md).
    """
    arm = perturbed_model(load_arm("planar"), friction_scale=0.0)
    h, w = 1e-3, 150.0
    q0, v0 = np.array([0.3, -0.4]), np.zeros(2)
    wrong, right = StateObserver(bandwidth=w).start(arm, h), StateObserver(bandwidth=w).start(arm, h)
    wrong.reset(q0 + [0.02, -0.01], v0 + [0.3, 0.2])
    right.reset(q0, v0)
    torque = lambda k, q: arm.gravity_torque(q) + np.array([0.5, 0.2]) * math.sin(5 * k * h)  # noqa: E731
    a = _drive(arm, arm, wrong, None, q0, v0, 160, h, torque)
    b = _drive(arm, arm, right, None, q0, v0, 160, h, torque)
    gap = np.linalg.norm(a["q_hat"] - b["q_hat"], axis=1)
    k1, k2 = 60, 150
    rate = -(math.log(gap[k2] / gap[k1]) - 2.0 * math.log(k2 / k1)) / ((k2 - k1) * h)
    assert gap[0] > 1e-2 and gap[k2] < 1e-6
    assert abs(rate - w) < 0.1 * w, rate


@pytest.mark.parametrize(("preset", "bandwidth"), [("franka-like", 150.0), ("ur-like", 150.0)])
def test_the_velocity_estimate_is_closer_than_the_sensors_filtered_difference(preset: str, bandwidth: float) -> None:
    """Planar arm on a 2 Hz swing through the preset (grid, filtered difference, one period of delay).

    RMS over 0.1..1 s of v_hat - v_true against v_sensor - v_true, both of the present sample
    (measured, rad/s: franka-like 3.8e-4 vs 2.5e-3; ur-like 9.2e-4 vs 3.7e-3): the sensor's error is
    mostly its lag (filter plus delay), which the model's prediction removes.
    """
    arm = load_arm("planar")
    sensor_model = sensor_preset(preset)
    assert sensor_model.control_rate is not None
    h = 1.0 / sensor_model.control_rate
    sensor = sensor_model.start(arm, h)
    observer = StateObserver(bandwidth=bandwidth).start(arm, h, sensor_model.delay_periods)
    q0 = np.array([0.3, -0.4])
    observer.reset(sensor.quantize(q0), np.zeros(2))
    steps = int(round(1.0 / h))
    torque = lambda k, q: arm.gravity_torque(q) + np.array([3.0, 1.0]) * math.sin(4 * math.pi * k * h)  # noqa: E731
    run = _drive(arm, arm, observer, sensor, q0, np.zeros(2), steps, h, torque)
    late = slice(int(round(0.1 / h)), steps)
    observed = float(np.sqrt(np.mean((run["v_hat"][late] - run["v"][late]) ** 2)))
    measured = float(np.sqrt(np.mean((run["v_sensor"][late] - run["v"][late]) ** 2)))
    assert observed < 0.35 * measured, (observed, measured)


def test_the_disturbance_state_converges_to_the_payloads_gravity_torque() -> None:
    """UR5 with a 2 kg payload the model lacks, held still by the plant's own gravity torque.

    Then d_hat -> g_model(q) - g_plant(q) (Pinocchio's gravity of the two models), through the
    franka-like sensor (grid and delay): within 0.1% after 0.5 s.
    """
    arm = load_arm("ur5")
    plant = perturbed_model(arm, payload=2.0)
    h, q0 = 1e-3, np.array([0.3, -1.2, 1.0, -0.8, 0.5, 0.2])
    sensor = sensor_preset("franka-like").start(arm, h)
    observer = StateObserver(bandwidth=80.0).start(arm, h, 1)
    observer.reset(sensor.quantize(q0), np.zeros(arm.nv))
    hold = plant.gravity_torque(q0)
    run = _drive(arm, plant, observer, sensor, q0, np.zeros(arm.nv), 500, h, lambda k, q: hold)
    expected = arm.gravity_torque(q0) - plant.gravity_torque(q0)
    assert np.linalg.norm(expected) > 1.0  # a payload worth estimating (N m)
    np.testing.assert_allclose(run["d_hat"][-1], expected, rtol=1e-3, atol=1e-3 * np.linalg.norm(expected))
    np.testing.assert_allclose(run["q"][-1], q0, atol=1e-12)  # the plant did not move


# ------------------------------------------------------------------------ in simulate
def _panda_pbsmc(robot: pr.RobotModel, horizon: float) -> pr.PBSMCController:
    from pbsmc_apps.studies.defaults import default_joint_trajectory

    trajectory, _ = default_joint_trajectory(robot)
    return pr.PBSMCController(
        robot, trajectory, pr.LinearSurface(10.0 * np.eye(robot.nv)), pr.NormPotential(10.0, 1.0, 2.0),
        factor="symmetric", discretization=pr.ImplicitStep(1e-3, horizon=horizon, disturbance_gain=0.3),
    )  # fmt: skip


def test_the_observer_tracks_the_panda_with_an_unknown_payload_better_than_the_sensor_alone() -> None:
    """Panda, 3 kg payload unknown to the controller, franka-like sensor, implicit PBSMC r = 1,
    k = 10, K = 10 I (symmetric factor), alpha = 0.3; 1 s runs, RMSE over 0.5..1 s.

    Here (1 s): h' = 20 ms, 4.9e-4 rad and 9957 N m/s without, 1.8e-4 rad and 3180 N m/s with w_o = 250.

    Measured (2 s runs, docs/observer.md): with h' = h the sensor alone diverges within 0.04 s and
    the observer (w_o = 150) tracks to 1.7e-4 rad RMSE; with h' = 20 ms both track, 4.1e-4 rad and
    9957 N m/s peak torque rate without, 1.3e-4 rad and 3180 N m/s with w_o = 250.
    """
    robot = load_arm("panda")
    plant = perturbed_model(robot, payload=3.0)
    eso = StateObserver(bandwidth=150.0)

    def run(horizon: float, observer: StateObserver | None) -> SimulationResult:
        ctrl = _panda_pbsmc(robot, horizon)
        return simulate(ctrl, 1.0, q0=ctrl.trajectory(0.0)[0], plant=PinocchioPlant(plant), measurement=Measurement(sensor="franka-like", observer=observer))  # fmt: skip

    def rmse(result: SimulationResult) -> float:
        return float(np.sqrt(np.mean(result.tracking_error[result.t >= 0.5] ** 2)))

    def peak_rate(result: SimulationResult) -> float:
        return float(np.max(np.abs(np.diff(result.tau, axis=0)))) / 1e-3

    alone, observed = run(1e-3, None), run(1e-3, eso)
    assert alone.status == "diverged" and observed.status == "ok"
    assert rmse(observed) < 5e-4
    alone, observed = run(2e-2, None), run(2e-2, StateObserver(bandwidth=250.0))
    assert alone.status == observed.status == "ok"
    assert rmse(observed) < rmse(alone)
    assert peak_rate(observed) < 0.5 * peak_rate(alone)


def test_observer_none_is_todays_run_and_a_measurement_with_an_observer_is_a_value() -> None:
    planar = load_arm("planar")
    from pbsmc_robot.bundled import PAPER_GAINS

    def ctrl() -> pr.PBSMCController:
        return pr.PBSMCController(planar, pr.PlanarCircleTrajectory(), pr.LinearSurface(PAPER_GAINS),
                                  pr.NormPotential(2.0, 1.0, 2.0), discretization=pr.ImplicitStep(1e-3))  # fmt: skip

    q0 = np.array([0.1, -0.2])
    plain = simulate(ctrl(), 0.2, q0=q0, measurement=Measurement(sensor="franka-like"))
    for none in (None, "none"):
        same = simulate(ctrl(), 0.2, q0=q0, measurement=Measurement(sensor="franka-like", observer=none))
        np.testing.assert_array_equal(same.q, plain.q)
        np.testing.assert_array_equal(same.tau, plain.tau)
    chain = Measurement(sensor="franka-like", observer="eso")
    assert chain.observer == OBSERVERS["eso"] == StateObserver(bandwidth=150.0)
    assert chain.momentum_feedback and chain.feedback == "velocity"
    assert hash(chain) == hash(pickle.loads(pickle.dumps(chain)))
    a = simulate(ctrl(), 0.2, q0=q0, measurement=Measurement(sensor="franka-like", observer="eso"))
    b = simulate(ctrl(), 0.2, q0=q0, measurement=chain)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.tau, plain.tau)
    # with the ideal sensor (momentum feedback, no delay) the observer runs on the exact q
    ideal = simulate(ctrl(), 0.5, q0=q0, measurement=Measurement(observer=StateObserver(bandwidth=100.0)))
    exact = simulate(ctrl(), 0.5, q0=q0)
    assert ideal.status == "ok"
    assert np.max(np.abs(ideal.tracking_error - exact.tracking_error)) < 1e-3


def test_pbsmc_simulate_takes_an_observer_by_name() -> None:
    import argparse

    from pbsmc_apps.commands import simulate as command

    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    assert parser.parse_args([]).observer == "none"
    assert parser.parse_args(["--sensor", "franka-like", "--observer", "eso"]).observer == "eso"
    with pytest.raises(SystemExit):
        parser.parse_args(["--observer", "kalman"])
