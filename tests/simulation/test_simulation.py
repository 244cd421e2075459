"""The closed-loop simulator: plant integration, sampling, options, divergence, metrics."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm
from numpy.typing import ArrayLike
from scipy.integrate import solve_ivp

import pbsmc_robot as pr
from pbsmc_apps.exit_codes import exit_code
from pbsmc_robot.bundled import PAPER_GAINS
from pbsmc_robot.discretization import ExplicitStep
from pbsmc_robot.exceptions import DimensionError, ParameterError, SingularInertiaError
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.metrics import compute_metrics
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.simulator import simulate
from pbsmc_robot.simulation.verdict import run_verdict
from pbsmc_robot.transform import MomentumTransform


class ConstantTorque:
    """A 'controller' that applies a fixed torque: isolates the plant."""

    def __init__(self, robot: pr.RobotModel, tau: ArrayLike, period: float = 1e-3) -> None:
        self.robot = robot
        self.tau = np.asarray(tau, dtype=float)
        self.period = period

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.tau.copy()


def paper_controller(robot: pr.RobotModel, r: float, s: float, period: float = 1e-3) -> pr.PBSMCController:
    return pr.PBSMCController(
        robot,
        pr.PlanarCircleTrajectory(),
        pr.LinearSurface(PAPER_GAINS),
        pr.NormPotential(2.0, r, s),
        discretization=ExplicitStep(period),
    )


def lambda_tilde(robot: pr.RobotModel, q: np.ndarray, K: np.ndarray, factor: str = "cholesky") -> np.ndarray:
    """def:Lambda_tilde for a linear surface, from the model layer (independent of the law kernel)."""
    T = MomentumTransform(robot, factor).factor_at(q).T
    return K @ T + T.T @ K.T


# ------------------------------------------------------------------ result layout
def test_result_layout_and_recorded_quantities(planar: pr.RobotModel) -> None:
    controller = paper_controller(planar, 1.3, 2.0, period=1 / 500.0)
    q0 = np.array([0.1, -0.2])
    res = simulate(controller, 0.2, q0=q0)
    n = 0.2 * 500 + 1
    assert isinstance(res, SimulationResult) and res.ok and res.status == "ok"
    assert res.t.shape == (n,) and res.t[0] == 0.0 and res.t[-1] == pytest.approx(0.2)
    assert np.array_equal(res.q[0], q0) and np.array_equal(res.v[0], np.zeros(2))
    for name in ("q", "v", "p", "q_d", "tracking_error", "tau", "tau_command", "sigma", "sigma_step"):
        assert getattr(res, name).shape == (n, 2), name
        assert not getattr(res, name).flags.writeable
    assert res.hamiltonian.shape == res.lambda_min.shape == (n,)
    assert res.plant_rate == 5 * res.control_rate
    # Recorded values agree with an independent evaluation at the recorded states.
    for k in (0, 37, int(n) - 1):
        p = planar.momentum_from_velocity(res.q[k], res.v[k])
        np.testing.assert_allclose(res.p[k], p, rtol=1e-12, atol=1e-14)
        diag = controller.diagnostics(res.q[k], res.p[k], res.t[k])
        np.testing.assert_allclose(res.sigma[k], diag.sigma, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(res.tau[k], diag.tau, rtol=1e-12, atol=1e-12)
        assert res.hamiltonian[k] == pytest.approx(diag.hamiltonian, rel=1e-12)
        lam = lambda_tilde(planar, res.q[k], PAPER_GAINS)
        assert res.lambda_min[k] == pytest.approx(np.linalg.eigvalsh(lam)[0], rel=1e-10)
        q_d = controller.trajectory(res.t[k])[0]
        np.testing.assert_allclose(res.q_d[k], q_d, atol=1e-12)
        np.testing.assert_allclose(res.tracking_error[k], res.q[k] - q_d, atol=1e-12)
    # Every result carries its verdict with the default thresholds.
    assert res.verdict is not None and res.verdict.default_tolerance
    np.testing.assert_array_equal(res.effort_limit, planar.effort_limit)
    assert res.effort_limit is not None and res.desired_range is not None
    np.testing.assert_allclose(res.desired_range, np.ptp(res.q_d, axis=0))
    np.testing.assert_allclose(res.verdict.tolerance, np.maximum(0.01 * np.ptp(res.q_d, axis=0), 1e-3))
    assert res.verdict.settling_time == res.metrics.settling_time
    assert [f.kind for f in res.verdict.findings] == [
        "tolerance", "convergence", "effort", "joint_limits", "saturation", "completion",
    ]  # fmt: skip
    assert not res.effort_limit.flags.writeable and not res.desired_range.flags.writeable
    summary = json.loads(json.dumps(res.summary(), allow_nan=False))
    assert summary["verdict"]["status"] == res.verdict.status


def test_input_errors_are_clear(planar: pr.RobotModel) -> None:
    controller = paper_controller(planar, 1.3, 2.0)
    with pytest.raises(DimensionError, match="q0"):
        simulate(controller, 0.1, q0=np.zeros(3))
    with pytest.raises(ParameterError, match="compute"):
        simulate(object(), 0.1)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="control period"):
        simulate(controller, 1e-5)
    with pytest.raises(ParameterError, match="integrator"):
        simulate(controller, 0.1, plant=PinocchioPlant(planar, integrator="rk4"))
    with pytest.raises(ParameterError, match="noise_v"):
        simulate(controller, 0.1, measurement=Measurement(noise_v=0.1))
    with pytest.raises(DimensionError, match="plant"):
        simulate(controller, 0.1, plant=PinocchioPlant(load_arm("ur5")))


# ----------------------------------------------------------- sliding and tracking
@pytest.mark.parametrize(("r", "s"), [(1.0, 1.0), (1.3, 2.0)])
def test_sigma_stays_in_a_band_that_shrinks_with_the_period(planar: pr.RobotModel, r: float, s: float) -> None:
    """After reaching, |sigma_i| <= 2 dt |Lambda~| |grad U| (one law step each way), and the band
    shrinks like dt for r = 1 (|grad U| = k) and like dt^(1/(2-r)) for r > 1 (fixed point of
    sigma -> sigma - dt lambda k r |sigma|^(r-1) sign sigma with a period-2 sign flip)."""
    bands = []
    rates = (1000.0, 4000.0)
    for rate in rates:
        res = simulate(paper_controller(planar, r, s, 1.0 / rate), 1.0, q0=np.zeros(2))
        m = res.metrics
        assert m.reached and m.reaching_time_max < 0.5
        dt = 1.0 / rate
        after = res.t >= m.reaching_time_max
        lam_inf = max(np.abs(lambda_tilde(planar, q, PAPER_GAINS)).sum(axis=1).max() for q in res.q[after][::25])
        grad_max = 2.0 * r * max(1.0, float(np.max(np.abs(res.sigma[after]))) ** (r - 1.0))
        assert np.all(np.abs(res.sigma[after]) <= 2.0 * dt * lam_inf * grad_max)
        bands.append(float(np.max(m.sliding_band)))
    expected_ratio = (rates[0] / rates[1]) ** (1.0 / (2.0 - r))
    assert bands[1] / bands[0] <= 2.0 * expected_ratio


def test_planar_arm_tracks_the_circle(planar: pr.RobotModel) -> None:
    res = simulate(paper_controller(planar, 1.3, 2.0), 3.0, q0=np.zeros(2)).with_metrics(settling_time=2.5)
    initial = np.max(np.abs(res.tracking_error[0]))
    assert res.ok and np.all(res.metrics.tracking_max_error <= 1e-2 * initial)
    # In the sliding mode sigma = 0 gives q~_dot = -T K q~: the error keeps decaying.
    late = np.max(np.abs(res.tracking_error[res.t >= 2.5]))
    mid = np.max(np.abs(res.tracking_error[(res.t >= 1.0) & (res.t < 1.5)]))
    assert late < mid


def test_with_metrics_recomputes_the_windows_from_the_result_arrays(planar: pr.RobotModel) -> None:
    """The tracking window from t = 0.8 s: RMSE and max of the recorded error there; the default is the run's."""
    res = simulate(paper_controller(planar, 1.3, 2.0), 1.0, q0=np.zeros(2))
    late = res.with_metrics(settling_time=0.8)
    window = np.abs(res.tracking_error[res.t >= 0.8])
    np.testing.assert_array_equal(late.metrics.tracking_max_error, window.max(axis=0))
    np.testing.assert_allclose(late.metrics.tracking_rmse, np.sqrt(np.mean(window**2, axis=0)), rtol=1e-15)
    assert late.metrics.settling_time == 0.8 and res.metrics.settling_time == pytest.approx(0.5)
    assert json.dumps(res.with_metrics().metrics.as_dict()) == json.dumps(res.metrics.as_dict())
    banded = res.with_metrics(sigma_tolerance=1e-3)
    assert banded.metrics.sigma_tolerance == 1e-3 and np.isnan(res.metrics.sigma_tolerance)
    assert late.verdict is not None and late.verdict.settling_time == 0.8
    expected = run_verdict(replace(res, metrics=late.metrics))
    assert late.verdict.status == expected.status and late.verdict.findings == expected.findings


def test_the_plant_bound_ends_a_run_beyond_its_velocity(planar: pr.RobotModel) -> None:
    """A constant torque accelerates the arm: the plant's max_velocity ends the run there, its samples kept."""
    free = simulate(ConstantTorque(planar, [5.0, 0.0]), 1.0)
    speed = np.max(np.abs(free.v), axis=1)
    bound = 0.5 * float(speed[-1])
    bounded = simulate(ConstantTorque(planar, [5.0, 0.0]), 1.0, plant=PinocchioPlant(planar, max_velocity=bound))
    assert free.status == "ok" and bounded.status == "diverged"
    first_over = int(np.argmax(speed > bound))  # the sample the plant reached beyond the bound
    assert bounded.t.size == first_over
    np.testing.assert_array_equal(bounded.q, free.q[:first_over])


def test_a_run_still_converging_is_reported_as_such(planar: pr.RobotModel) -> None:
    """From rest at q = 0, off the circle: a 3 s run ends inside the transient, a 6 s run settles."""
    short = simulate(paper_controller(planar, 1.3, 2.0), 3.0, q0=np.zeros(2))
    assert short.ok and short.verdict is not None
    assert short.verdict.status == "still_converging" and exit_code(short.verdict) == 3
    finding = short.verdict.finding("convergence")
    assert finding is not None and not finding.passed and finding.measured < finding.reference / 2
    assert finding.measured > finding.threshold
    long = simulate(paper_controller(planar, 1.3, 2.0), 6.0, q0=np.zeros(2))
    assert long.verdict is not None and long.verdict.passed and exit_code(long.verdict) == 0
    # The same short run with a window opened after the transient, and a loose tolerance, passes.
    assert short.with_verdict(tolerance=0.1).verdict.passed  # type: ignore[union-attr]


def test_ur5_with_gravity_tracks_with_the_symmetric_factor() -> None:
    """K = k I with T = M^-1/2: on the surface q~_dot = -k M^-1/2 q~ decays at least at k / sqrt(lambda_max(M))."""
    ur5 = load_arm("ur5")
    assert np.linalg.norm(ur5.gravity_torque(ur5.neutral())) > 1.0
    q_c = ur5.neutral()
    traj = pr.SinusoidTrajectory(q_c, 0.2 * np.ones(ur5.nv), 1.0, robot=ur5)
    k = 10.0
    controller = pr.PBSMCController(
        ur5,
        traj,
        pr.LinearSurface(k, n=ur5.nv),
        pr.NormPotential(2.0, 1.3, 2.0),
        discretization=ExplicitStep(),
        factor="symmetric",
    )
    q0 = ur5.integrate(q_c, 0.1 * np.ones(ur5.nv))
    res = simulate(controller, 2.0, q0=q0).with_metrics(settling_time=1.5)
    assert res.ok and res.metrics.reached
    assert np.nanmin(res.lambda_min) > 0
    error = np.max(np.abs(res.tracking_error), axis=1)
    assert np.max(res.metrics.tracking_max_error) <= 1e-2 * error[0]
    rate = k / np.sqrt(max(np.linalg.eigvalsh(ur5.inertia(q))[-1] for q in res.q[::100]))
    t_r = res.metrics.reaching_time_max
    i_r, i_1 = np.searchsorted(res.t, t_r), np.searchsorted(res.t, 1.0)
    assert error[i_1] <= error[i_r] * np.exp(-0.5 * rate * (res.t[i_1] - res.t[i_r]))


def test_storage_decreases_monotonically_while_reaching(planar: pr.RobotModel) -> None:
    """Theorem 2: H_smc decreases; sampled, rises appear only near the floor set by the band."""
    res = simulate(paper_controller(planar, 1.3, 2.0), 1.5, q0=np.zeros(2))
    m = res.metrics
    first = m.hamiltonian_first_increase_time
    assert first > m.reaching_time_max
    h_at_first = res.hamiltonian[np.searchsorted(res.t, first)] if math.isfinite(first) else res.hamiltonian[-1]
    assert h_at_first < 1e-2 * res.hamiltonian[0]


# --------------------------------------------------------------- plant integration
def _stiff_link_urdf(path: Path, inertia: float, damping: float) -> Path:
    path.write_text(
        f"""<?xml version="1.0"?>
<robot name="light_link">
  <link name="base"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="link"/><axis xyz="0 0 1"/>
    <limit lower="-1e3" upper="1e3" effort="10" velocity="100"/>
    <dynamics damping="{damping}"/>
  </joint>
  <link name="link">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial>
  </link>
</robot>
"""
    )
    return path


def test_implicit_damping_is_stable_on_a_stiff_light_link(tmp_path: Path) -> None:
    """I = 1e-4 kg m^2, nu = 10 N m s/rad: time constant 1e-5 s, 20 times below the 5 kHz step.

    Explicit damping multiplies v by 1 - h nu / I = -19 per step; the semi-implicit step by
    1 / (1 + h nu / I) and keeps the exact terminal velocity tau/nu and the exact asymptote
    q(t) = (tau/nu) (t - I/nu) of the continuous solution."""
    inertia, nu, tau = 1e-4, 10.0, 0.5
    link = pr.RobotModel.from_urdf(_stiff_link_urdf(tmp_path / "link.urdf", inertia, nu))
    assert link.inertia(link.neutral())[0, 0] == pytest.approx(inertia)
    res = simulate(ConstantTorque(link, [tau]), 0.05, plant=PinocchioPlant(link, plant_rate=5000.0))
    assert res.ok
    v_end = tau / nu
    np.testing.assert_allclose(res.v[-1], [v_end], rtol=1e-10)
    t_end = res.t[-1]
    np.testing.assert_allclose(res.q[-1], [v_end * (t_end - inertia / nu)], rtol=1e-9)
    explicit = simulate(
        ConstantTorque(link, [tau]), 0.05, plant=PinocchioPlant(link, integrator="explicit", plant_rate=5000.0)
    )
    assert explicit.status == "diverged"
    assert explicit.t.size < res.t.size and np.all(np.isfinite(explicit.v))


def _paper_disturbances() -> tuple:
    def d_m(t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.array([0.3 * np.sin(3 * t), -0.2 + 0.1 * p[0]])

    def d_um(t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.array([0.1 * np.cos(q[1]), 0.05 * np.cos(2 * t)])

    return d_m, d_um


def _reference_qp(planar: pr.RobotModel, tau: np.ndarray, d_m, d_um, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    """Original_PH_sys_with_disturbance in (q, p), with grad_q H0 by central differences of H0."""
    model, data = planar.model, planar.model.createData()
    damping = planar.damping

    def inertia(q: np.ndarray) -> np.ndarray:
        M = pin.crba(model, data, q).copy()
        return np.triu(M) + np.triu(M, 1).T

    def h0(q: np.ndarray, p: np.ndarray) -> float:
        return float(0.5 * p @ np.linalg.solve(inertia(q), p))

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, p = y[:2], y[2:]
        v = np.linalg.solve(inertia(q), p)
        eps = 1e-6
        grad_q = np.array([(h0(q + eps * e, p) - h0(q - eps * e, p)) / (2 * eps) for e in np.eye(2)])
        return np.concatenate([v + d_um(t, q, p), -grad_q - damping * v + tau + d_m(t, q, p)])

    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(4), rtol=1e-11, atol=1e-12)
    return sol.y[:2, -1], sol.y[2:, -1]


def test_disturbances_enter_as_in_the_paper(planar: pr.RobotModel) -> None:
    """q_dot = v + d_um, p_dot = -grad_q H0 - D0 v + u + d_m (Original_PH_sys_with_disturbance)."""
    d_m, d_um = _paper_disturbances()
    tau = np.array([1.0, -0.5])
    q_ref, p_ref = _reference_qp(planar, tau, d_m, d_um, 0.5)
    both = Disturbances(matched=d_m, unmatched=d_um)
    scipy_plant = PinocchioPlant(planar, integrator="scipy", rtol=1e-11, atol=1e-12)
    adaptive = simulate(ConstantTorque(planar, tau, 0.01), 0.5, plant=scipy_plant, disturbances=both)
    np.testing.assert_allclose(adaptive.q[-1], q_ref, atol=1e-7)
    np.testing.assert_allclose(adaptive.p[-1], p_ref, atol=1e-7)
    # The fixed-step scheme converges to it at first order.
    errors = []
    for rate in (2000.0, 4000.0):
        fixed = simulate(
            ConstantTorque(planar, tau, 0.01), 0.5, plant=PinocchioPlant(planar, plant_rate=rate), disturbances=both
        )
        errors.append(np.max(np.abs(fixed.q[-1] - q_ref)))
    assert errors[1] / errors[0] == pytest.approx(0.5, abs=0.1)
    undisturbed = simulate(ConstantTorque(planar, tau, 0.01), 0.5, plant=PinocchioPlant(planar, integrator="scipy"))
    assert np.max(np.abs(undisturbed.q[-1] - q_ref)) > 1e-3


# ----------------------------------------------------------------------- options
def test_torque_saturation_is_honoured(planar: pr.RobotModel) -> None:
    limit = np.array([5.0, 4.0])
    res = simulate(
        paper_controller(planar, 1.0, 1.0), 0.5, q0=np.zeros(2), plant=PinocchioPlant(planar, torque_limit=limit)
    )
    assert np.all(np.abs(res.tau) <= limit)
    assert res.saturation_count > 0 and np.all(res.saturation_hits > 0)
    assert np.any(np.abs(res.tau_command) > limit)
    bound = np.abs(res.tau_command) > limit
    np.testing.assert_array_equal(
        res.tau[bound], np.sign(res.tau_command[bound]) * np.broadcast_to(limit, bound.shape)[bound]
    )
    assert res.saturation_count == np.count_nonzero(bound.any(axis=1))
    # The verdict: clipped, not exceeded (the torque_limit is also the effort check's limit).
    assert res.verdict is not None and "saturated" in res.verdict.failure_names
    assert "exceeded_effort" not in res.verdict.failure_names and exit_code(res.verdict) == 4
    np.testing.assert_array_equal(res.effort_limit, limit)
    urdf = simulate(
        paper_controller(planar, 1.0, 1.0),
        0.5,
        q0=np.zeros(2),
        plant=PinocchioPlant(planar, torque_limit=planar.effort_limit),
    )
    assert urdf.saturation_count == 0  # the URDF's 100 N m never binds here
    free = simulate(paper_controller(planar, 1.0, 1.0), 0.5, q0=np.zeros(2))
    assert free.saturation_count == 0 and np.array_equal(free.tau, free.tau_command)
    assert free.verdict is not None and free.verdict.finding("effort").passed  # type: ignore[union-attr]
    # Without saturation a limit is only the verdict's (with_verdict): the same run exceeds it.
    unclipped = free.with_verdict(effort_limit=limit)
    assert unclipped.verdict is not None and "exceeded_effort" in unclipped.verdict.failure_names
    effort = unclipped.verdict.finding("effort")
    assert effort is not None and effort.measured == pytest.approx(np.max(np.abs(free.tau[:, effort.joint])))
    assert effort.threshold == limit[effort.joint] and effort.count == np.count_nonzero(
        np.any(np.abs(free.tau) > limit, axis=1)
    )
    with pytest.raises(ParameterError, match="torque_limit must be positive"):
        PinocchioPlant(planar, torque_limit=np.array([1.0, 0.0]))


def test_diverging_setup_ends_with_its_samples(planar: pr.RobotModel) -> None:
    """A quadratic potential with dt k lambda_max(Lambda~) > 2 makes the sampled loop unstable."""
    controller = pr.PBSMCController(
        planar,
        pr.PlanarCircleTrajectory(),
        pr.LinearSurface(PAPER_GAINS),
        pr.QuadraticPotential(100.0),
        discretization=ExplicitStep(1.0 / 50.0),
        limits=pr.Limits(guard="off"),
    )
    lam_max = max(np.linalg.eigvalsh(lambda_tilde(planar, planar.neutral(), PAPER_GAINS)))
    rate = 50.0
    assert (1.0 / rate) * 100.0 * lam_max > 2.0
    res = simulate(controller, 2.0, q0=np.zeros(2))
    assert res.status == "diverged" and "diverged" in res.message
    assert 1 <= res.t.size < 2.0 * rate + 1
    assert res.t[-1] < 2.0 and np.array_equal(res.q[0], np.zeros(2))
    for name in ("q", "v", "p", "tau", "sigma"):
        assert getattr(res, name).shape[0] == res.t.size and np.all(np.isfinite(getattr(res, name)))
    json.dumps(res.summary(), allow_nan=False)
    assert res.verdict is not None and res.verdict.status == "diverged" and exit_code(res.verdict) == 5
    completion = res.verdict.finding("completion")
    assert completion is not None and not completion.passed and completion.measured == pytest.approx(res.t[-1])


def test_a_failing_controller_ends_the_run_with_its_samples(planar: pr.RobotModel) -> None:
    class FailsLater(ConstantTorque):
        def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
            if t >= 0.05:
                raise SingularInertiaError("M(q) singular", 0.0)
            return super().compute(q, p, t)

    res = simulate(FailsLater(planar, [0.1, 0.0]), 0.2)
    assert res.status == "controller_error" and "singular" in res.message
    assert res.t.size == 50 and res.t[-1] == pytest.approx(0.049)
    assert res.verdict is not None and res.verdict.status == "incomplete" and exit_code(res.verdict) == 5
    assert res.verdict.finding("tolerance") is None  # a constant torque has no desired trajectory
    with pytest.raises(DimensionError, match="controller torque"):
        simulate(ConstantTorque(planar, [1.0, 2.0, 3.0]), 0.1)


def test_mismatched_plant_is_really_used(planar: pr.RobotModel) -> None:
    plant = perturbed_model(planar, payload=0.5, friction_scale=2.0)
    exact = simulate(paper_controller(planar, 1.3, 2.0), 1.0, q0=np.zeros(2))
    mismatched = simulate(paper_controller(planar, 1.3, 2.0), 1.0, q0=np.zeros(2), plant=PinocchioPlant(plant))
    assert mismatched.ok
    assert np.max(np.abs(mismatched.q - exact.q)) > 1e-3
    # p is the plant's own momentum.
    k = 400
    np.testing.assert_allclose(
        mismatched.p[k], plant.momentum_from_velocity(mismatched.q[k], mismatched.v[k]), rtol=1e-12
    )


def test_perturbed_model_changes_what_it_says(planar: pr.RobotModel, rng: np.random.Generator) -> None:
    q = planar.random_configuration(rng)
    M = planar.inertia(q)
    doubled = perturbed_model(planar, mass_scale=2.0)
    np.testing.assert_allclose(doubled.inertia(q), 2.0 * M, rtol=1e-12)  # M is linear in masses and inertias
    assert np.array_equal(perturbed_model(planar, friction_scale=3.0).damping, 3.0 * planar.damping)
    # A point mass m at the tip adds m J^T J (J: translational Jacobian of the tip).
    mass = 0.7
    loaded = perturbed_model(planar, payload=mass)
    assert planar.end_effector_frame() == "tip"
    model, data = planar.model, planar.model.createData()
    J = pin.computeFrameJacobian(model, data, q, model.getFrameId("tip"), pin.LOCAL_WORLD_ALIGNED)[:3]
    np.testing.assert_allclose(loaded.inertia(q) - M, mass * J.T @ J, atol=1e-12)
    np.testing.assert_array_equal(planar.inertia(q), M)  # the nominal model is untouched
    with pytest.raises(ParameterError, match="payload"):
        perturbed_model(planar, payload=-1.0)
    with pytest.raises(DimensionError, match="friction_scale"):
        perturbed_model(planar, friction_scale=np.array([1.0, 2.0, 3.0]))


def test_measurement_noise_is_seeded_and_feedback_modes_agree(planar: pr.RobotModel) -> None:
    def noisy(seed: int) -> Measurement:
        return Measurement(noise_q=1e-3, noise_p=1e-3, seed=seed)

    a = simulate(paper_controller(planar, 1.3, 2.0, 1 / 500.0), 0.3, q0=np.zeros(2), measurement=noisy(1))
    b = simulate(paper_controller(planar, 1.3, 2.0, 1 / 500.0), 0.3, q0=np.zeros(2), measurement=noisy(1))
    c = simulate(paper_controller(planar, 1.3, 2.0, 1 / 500.0), 0.3, q0=np.zeros(2), measurement=noisy(2))
    clean = simulate(paper_controller(planar, 1.3, 2.0, 1 / 500.0), 0.3, q0=np.zeros(2))
    np.testing.assert_array_equal(a.q, b.q)
    assert np.max(np.abs(a.q - c.q)) > 0 and np.max(np.abs(a.tau - clean.tau)) > 0
    # The recorded q_d is the trajectory's, whatever the measurement noise.
    q_d = np.array([pr.PlanarCircleTrajectory()(t)[0] for t in a.t[::30]])
    np.testing.assert_allclose(a.q_d[::30], q_d, atol=1e-12)
    by_velocity = simulate(paper_controller(planar, 1.3, 2.0, 1 / 500.0), 0.3, q0=np.zeros(2),
                           measurement=Measurement(feedback="velocity"))  # fmt: skip
    np.testing.assert_allclose(by_velocity.q, clean.q, atol=1e-9)


def test_continuous_joints_are_integrated_on_the_manifold() -> None:
    kinova = load_arm("kinova")
    assert kinova.nq != kinova.nv
    q_c = kinova.neutral()
    traj = pr.SinusoidTrajectory(q_c, 0.1 * np.ones(kinova.nv), 1.0, robot=kinova)
    controller = pr.PBSMCController(
        kinova,
        traj,
        pr.LinearSurface(3.0, n=kinova.nv),
        pr.NormPotential(2.0, 1.3, 2.0),
        discretization=ExplicitStep(),
        factor="symmetric",
        limits=pr.Limits(guard="off"),
    )
    res = simulate(controller, 0.3, q0=q_c)
    assert res.ok and res.q.shape[1] == kinova.nq and res.v.shape[1] == kinova.nv
    # Continuous joints stay on the unit circle (cos, sin) under pin.integrate.
    for jid in range(1, kinova.model.njoints):
        joint = kinova.model.joints[jid]
        if joint.nq == 2:
            np.testing.assert_allclose(np.linalg.norm(res.q[:, joint.idx_q : joint.idx_q + 2], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(res.q_d[10], traj(res.t[10])[0], atol=1e-12)
    # The default tolerance's range is in tangent coordinates (about q_c, no wrap at 0.1 rad).
    tangent = np.array([pin.difference(kinova.model, q_c, traj(t)[0]) for t in res.t])
    assert np.all(np.ptp(tangent, axis=0) > 0.02)
    assert res.desired_range is not None
    np.testing.assert_allclose(res.desired_range, np.ptp(tangent, axis=0), rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------------- metrics
def test_metrics_definitions_on_synthetic_signals() -> None:
    dt, n = 1e-3, 1001
    t = np.arange(n) * dt
    amplitude = 2.0
    tau = np.where(np.arange(n) % 2 == 0, amplitude, -amplitude)[:, None] * np.ones((1, 2))
    tau[:, 1] = np.sin(t)
    # sigma_1: linear reaching to 0 at t = 0.3, then a period-2 band; sigma_2: exponential (never reaches).
    sigma = np.zeros((n, 2))
    sigma[:, 0] = np.where(t < 0.3, 0.3 - t, 1e-4 * (-1.0) ** np.arange(n))
    sigma[:, 1] = np.exp(-t)
    step = np.stack([np.full(n, dt), 0.5 * dt * np.abs(sigma[:, 1])], axis=1)  # beta of |grad U| = 1 and of k = 1/2
    h = np.exp(-t)
    h[500] += 0.1
    error = np.stack([np.exp(-5 * t), np.zeros(n)], axis=1)
    m = compute_metrics(t, error, sigma, tau, h, dt, settling_time=0.5, sigma_step=step)
    total_time = t[-1]
    assert m.chattering_index[0] == pytest.approx((n - 1) * 2 * amplitude / total_time)
    assert m.chattering_index[1] == pytest.approx(np.sum(np.abs(np.diff(np.sin(t)))) / total_time)
    assert m.peak_torque[0] == amplitude and m.peak_torque_rate[0] == pytest.approx(2 * amplitude / dt)
    assert m.reaching_time[0] == pytest.approx(0.3, abs=2 * dt) and math.isinf(m.reaching_time[1])
    assert m.sliding_band[0] <= 2 * dt and not m.reached
    assert m.hamiltonian_increases == 1 and m.hamiltonian_first_increase_time == pytest.approx(t[499])
    assert m.hamiltonian_max_increase == pytest.approx(h[500] - h[499])
    after = t >= 0.5
    assert m.tracking_rmse[0] == pytest.approx(np.sqrt(np.mean(np.exp(-10 * t[after]))))
    assert m.tracking_max_error[0] == pytest.approx(np.exp(-5 * t[after][0]))
    assert json.dumps(m.as_dict(), allow_nan=False)
