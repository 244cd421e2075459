"""The PBSMC and KPES laws against the closed loops they claim, along Pinocchio's plant.

The plant is stepped by Pinocchio's forward dynamics (ABA, an algorithm independent of the
momentum formalism) with the URDF's joint damping as friction and gravity on; time
derivatives along it are central differences.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from conftest import ARMS, load_arm, section6_lambda

import pbsmc_robot as pr
from pbsmc_robot import (
    KPESController,
    LinearSurface,
    NonlinearSurface,
    NormPotential,
    PBSMCController,
    Potential,
    RobotModel,
)
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.discretization import ExplicitStep
from pbsmc_robot.exceptions import DimensionError, LambdaNotPositiveWarning, NonFiniteError, ParameterError
from pbsmc_robot.transform import MomentumTransform

FACTORS = ("cholesky", "symmetric")
SECTION6_POTENTIALS = (NormPotential(2.0, 1.3, 2.0), NormPotential(2.0, 1.0, 1.0))
H = 1e-6


def gains(robot: RobotModel, factor: str) -> np.ndarray:
    """Section 6's K on the planar arm; elsewhere 2 T(q0)^-1 (Lambda~ = 4 I at q0)."""
    if robot.nv == 2:
        return np.array([[2.0, 0.0], [2.0, 2.0]])
    return 2.0 * MomentumTransform(robot, factor).factor_at(robot.neutral()).T_inv


def trajectory(robot: RobotModel) -> pr.SinusoidTrajectory:
    n = robot.nv
    return pr.SinusoidTrajectory(robot.neutral(), 0.3 * np.ones(n), np.linspace(0.7, 1.3, n), 0.2, robot=robot)


class PythonPotential(Potential):
    """A potential the kernels do not know: forces the general (Python) path."""

    def __init__(self, inner: Potential) -> None:
        self.inner = inner

    def value(self, sigma: np.ndarray) -> float:
        return self.inner.value(sigma)

    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        return self.inner.gradient(sigma)


def along_plant(robot: RobotModel, controller: TrackingController, q: np.ndarray, v: np.ndarray, t: float):
    """Diagnostics now, and d/dt of any diagnostics field along the closed-loop plant (ABA)."""

    def diag_at(qs: np.ndarray, vs: np.ndarray, ts: float) -> ControlStep:
        return controller.diagnostics(qs, robot.momentum_from_velocity(qs, vs), ts)

    now = diag_at(q, v, t)
    a = pin.aba(robot.model, robot.data, q, v, now.tau - robot.damping * v)

    def state(s: float) -> ControlStep:
        return diag_at(robot.integrate(q, s * v + 0.5 * s * s * a), v + s * a, t + s)

    plus, minus = state(H), state(-H)

    def rate(field: str) -> np.ndarray:
        return (np.asarray(getattr(plus, field)) - np.asarray(getattr(minus, field))) / (2 * H)

    return now, rate


def random_state(robot: RobotModel, rng: np.random.Generator, spread: float = 1.0):
    lo, hi = robot.tangent_bounds()
    dq = spread * rng.uniform(np.maximum(lo, -1.5), np.minimum(hi, 1.5))
    return robot.integrate(robot.neutral(), dq), rng.normal(size=robot.nv), float(rng.uniform(0.0, 10.0))


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("potential", SECTION6_POTENTIALS, ids=["2|s|_2^1.3", "2|s|_1"])
@pytest.mark.parametrize("name", ARMS)
def test_closed_loop_identity_sigma_dot(name: str, potential: Potential, factor: str, rng: np.random.Generator) -> None:
    """DotSigma: sigma_dot = -Lambda~ grad U(sigma) along the plant, gravity on."""
    robot = load_arm(name)
    ctrl = PBSMCController(
        robot,
        trajectory(robot),
        LinearSurface(gains(robot, factor)),
        potential,
        discretization=ExplicitStep(),
        factor=factor,
        limits=pr.Limits(guard="off"),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)  # the identity holds regardless
        for _ in range(4):
            q, v, t = random_state(robot, rng)
            now, rate = along_plant(robot, ctrl, q, v, t)
            predicted = -now.Lambda @ now.grad_potential
            err = np.linalg.norm(rate("sigma") - predicted) / np.linalg.norm(predicted)
            assert err < 1e-4, f"{name} {factor}: relative error {err:.2e}"


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("name", ARMS)
def test_storage_decreases_as_theorem_2_says(name: str, factor: str, rng: np.random.Generator) -> None:
    """dH_smc/dt = -|eta~ + 2 grad U|^2_Lambda / 4 - |eta~|^2_Lambda / 4 <= 0 (continuous time)."""
    robot = load_arm(name)
    ctrl = PBSMCController(
        robot,
        trajectory(robot),
        LinearSurface(gains(robot, factor)),
        SECTION6_POTENTIALS[0],
        factor,
        discretization=ExplicitStep(),
        limits=pr.Limits(guard="off"),
    )
    checked = 0
    for _ in range(8):
        q, v, t = random_state(robot, rng, spread=0.15)
        now, rate = along_plant(robot, ctrl, q, v, t)
        if now.lambda_min <= 0:
            continue
        lam, e, g = now.Lambda, now.eta_err, now.grad_potential
        closed_form = -0.25 * (e + 2 * g) @ lam @ (e + 2 * g) - 0.25 * e @ lam @ e
        h_dot = float(rate("hamiltonian"))
        assert h_dot <= 0.0
        assert abs(h_dot - closed_form) <= 1e-5 * max(1.0, abs(closed_form))
        checked += 1
    assert checked >= 4


def test_fused_and_general_paths_agree(arm: RobotModel, rng: np.random.Generator) -> None:
    for factor in FACTORS:
        K = gains(arm, factor)
        fast = PBSMCController(
            arm,
            trajectory(arm),
            LinearSurface(K),
            NormPotential(2.0, 1.3, 2.0),
            factor,
            discretization=ExplicitStep(),
            limits=pr.Limits(guard="off"),
        )
        slow = PBSMCController(
            arm,
            trajectory(arm),
            LinearSurface(K),
            PythonPotential(NormPotential(2.0, 1.3, 2.0)),
            factor,
            discretization=ExplicitStep(),
            limits=pr.Limits(guard="off"),
        )
        assert fast._fused and not slow._fused
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LambdaNotPositiveWarning)
            q, v, t = random_state(arm, rng)
            p = arm.momentum_from_velocity(q, v)
            np.testing.assert_allclose(fast.compute(q, p, t), slow.compute(q, p, t), rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(fast.compute_from_velocity(q, v, t), fast.compute(q, p, t), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("factor", FACTORS)
def test_regulation_is_feedback_genPBSMC(arm: RobotModel, factor: str, rng: np.random.Generator) -> None:
    """Theorem 1 by a direct numpy evaluation: u = -G^-1 Lambda grad U + G^-1 (D - K T) eta + g."""
    K = gains(arm, factor)
    potential = NormPotential(2.0, 1.3, 2.0)
    q_target = arm.integrate(arm.neutral(), 0.1 * np.ones(arm.nv))
    ctrl = PBSMCController.regulation(
        arm, q_target, LinearSurface(K), potential, factor, discretization=ExplicitStep(), limits=pr.Limits(guard="off")
    )
    q, v, _ = random_state(arm, rng, spread=0.2)
    p = arm.momentum_from_velocity(q, v)
    T = MomentumTransform(arm, factor).factor_at(q).T
    eta = T.T @ p
    sigma = K @ arm.difference(q_target, q) + eta
    lam = K @ T + T.T @ K.T
    D = MomentumTransform(arm, factor).damping(q, eta)
    G_inv = np.linalg.inv(T.T)
    expected = -G_inv @ lam @ potential.gradient(sigma) + G_inv @ (D - K @ T) @ eta + arm.gravity_torque(q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        np.testing.assert_allclose(ctrl.compute(q, p, 3.0), expected, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", ARMS)
def test_kpes_closed_loop(name: str, rng: np.random.Generator) -> None:
    """General_KPES_sys on the error system: eta~_dot = -T^T K^T grad U - D_d (eta~ + grad U),
    and (negative_Jd) dH_d/dt = -grad U^T Lambda~ grad U / 2 - w^T D_d w, w = eta~ + grad U."""
    robot = load_arm(name)
    damping_d = np.diag(np.linspace(1.0, 2.0, robot.nv))
    potential = pr.QuadraticPotential(3.0)
    ctrl = KPESController(
        robot,
        trajectory(robot),
        LinearSurface(gains(robot, "cholesky")),
        potential,
        damping=damping_d,
        limits=pr.Limits(guard="off"),
    )
    for _ in range(3):
        q, v, t = random_state(robot, rng)
        now, rate = along_plant(robot, ctrl, q, v, t)
        K = gains(robot, "cholesky")
        expected = -now.T.T @ K.T @ now.grad_potential - damping_d @ (now.eta_err + now.grad_potential)
        np.testing.assert_allclose(rate("eta_err"), expected, atol=1e-5 * max(1.0, np.abs(expected).max()))
        w = now.eta_err + now.grad_potential
        g = now.grad_potential
        closed_form = -0.5 * g @ now.Lambda @ g - w @ damping_d @ w
        h_dot = float(rate("hamiltonian"))
        assert abs(h_dot - closed_form) <= 1e-5 * max(1.0, abs(closed_form))


def test_kpes_rejects_indefinite_damping(planar: RobotModel) -> None:
    with pytest.raises(ParameterError, match="condition_thm1_posDd"):
        KPESController(planar, trajectory(planar), LinearSurface(np.eye(2)), pr.QuadraticPotential(1.0), damping=-1.0)


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("name", ["planar", "kinova"])
def test_nonlinear_surface_closed_loop(name: str, factor: str, rng: np.random.Generator) -> None:
    """Erratum 2: with dphi/deta~ != I the law still gives sigma_dot = -Lambda~ grad U."""
    robot = load_arm(name)
    n = robot.nv
    K = gains(robot, factor)

    def phi(qe: np.ndarray, ee: np.ndarray) -> np.ndarray:
        return K @ qe + 0.2 * np.sin(qe) + ee + 0.3 * np.tanh(ee)

    surface = NonlinearSurface(
        phi,
        lambda qe, ee: K + 0.2 * np.diag(np.cos(qe)),
        lambda qe, ee: np.eye(n) + 0.3 * np.diag(1.0 - np.tanh(ee) ** 2),
        n,
    )
    ctrl = PBSMCController(
        robot,
        trajectory(robot),
        surface,
        NormPotential(2.0, 1.3, 2.0),
        factor,
        discretization=ExplicitStep(),
        limits=pr.Limits(guard="off"),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        for _ in range(3):
            q, v, t = random_state(robot, rng)
            now, rate = along_plant(robot, ctrl, q, v, t)
            np.testing.assert_allclose(now.sigma, phi(now.q_err, now.eta_err), atol=1e-12)
            predicted = -now.Lambda @ now.grad_potential
            assert np.linalg.norm(rate("sigma") - predicted) <= 1e-4 * np.linalg.norm(predicted)


def test_diagnostics_are_consistent(planar: RobotModel) -> None:
    ctrl = PBSMCController(
        planar,
        pr.PlanarCircleTrajectory(),
        LinearSurface(gains(planar, "cholesky")),
        NormPotential(2.0, 1.3, 2.0),
        discretization=ExplicitStep(),
    )
    d = ctrl.diagnostics(np.zeros(2), np.zeros(2), 0.0)
    q_d = pr.PlanarCircleTrajectory()(0.0)[0]
    np.testing.assert_allclose(d.q_err, -q_d)
    np.testing.assert_allclose(d.sigma, gains(planar, "cholesky") @ d.q_err + d.eta_err)
    assert d.hamiltonian == pytest.approx(0.5 * d.eta_err @ d.eta_err + 2.0 * np.linalg.norm(d.sigma) ** 1.3)
    # Lambda~ and its smallest eigenvalue against the paper's arm in closed form (erratum 1), at
    # q2 = 0 and at a second configuration; tau against a second call.
    for q in (np.zeros(2), np.array([0.3, -1.1])):
        d = ctrl.diagnostics(q, np.zeros(2), 0.0)
        closed = section6_lambda(float(q[1]))
        np.testing.assert_allclose(d.Lambda, closed, atol=1e-12)
        assert d.lambda_min == pytest.approx(float(np.linalg.eigvalsh(closed)[0]), abs=1e-12)
        assert ctrl.last_step.Lambda is not None
        np.testing.assert_array_equal(ctrl.last_step.Lambda, d.Lambda)
    np.testing.assert_allclose(d.tau, ctrl.compute(np.array([0.3, -1.1]), np.zeros(2), 0.0))


# ------------------------------------------------------------------------ error paths
@pytest.fixture
def planar_controller(planar: RobotModel) -> PBSMCController:
    return PBSMCController(
        planar,
        pr.PlanarCircleTrajectory(),
        LinearSurface(gains(planar, "cholesky")),
        NormPotential(2.0, 1.3, 2.0),
        discretization=ExplicitStep(),
    )


def test_bad_state_shapes_and_values(planar_controller: PBSMCController) -> None:
    c = planar_controller
    with pytest.raises(DimensionError, match=r"q must have shape \(2,\), got \(3,\)"):
        c.compute(np.zeros(3), np.zeros(2), 0.0)
    with pytest.raises(DimensionError, match=r"p must have shape \(2,\), got \(2, 1\)"):
        c.compute(np.zeros(2), np.zeros((2, 1)), 0.0)
    with pytest.raises(DimensionError, match=r"v must have shape"):
        c.compute_from_velocity(np.zeros(2), np.zeros(5), 0.0)
    with pytest.raises(NonFiniteError, match=r"q must be finite, got NaN or inf at indices \[1\]"):
        c.compute(np.array([0.0, np.nan]), np.zeros(2), 0.0)
    with pytest.raises(NonFiniteError, match=r"p must be finite.*\[0\]"):
        c.compute(np.zeros(2), np.array([np.inf, 0.0]), 0.0)
    with pytest.raises(NonFiniteError, match="t must be finite"):
        c.compute(np.zeros(2), np.zeros(2), float("nan"))


def test_bad_trajectories(planar: RobotModel) -> None:
    K = LinearSurface(np.eye(2))
    U = NormPotential(1.0)
    with pytest.raises(DimensionError, match=r"trajectory q_d must have shape \(2,\), got \(3,\)"):
        PBSMCController(planar, lambda t: (np.zeros(3), np.zeros(2), np.zeros(2)), K, U, discretization=ExplicitStep())
    with pytest.raises(ParameterError, match="must return"):
        PBSMCController(planar, lambda t: np.zeros(2), K, U, discretization=ExplicitStep())  # type: ignore[arg-type, return-value]
    with pytest.raises(ParameterError, match="callable"):
        PBSMCController(planar, np.zeros(2), K, U, discretization=ExplicitStep())  # type: ignore[arg-type]
    nan_late = PBSMCController(
        planar,
        lambda t: (np.full(2, np.nan if t > 1 else 0.0), np.zeros(2), np.zeros(2)),
        K,
        U,
        discretization=ExplicitStep(),
    )
    with pytest.raises(NonFiniteError, match="trajectory q_d must be finite"):
        nan_late.compute(np.zeros(2), np.zeros(2), 2.0)


def test_bad_construction(planar: RobotModel) -> None:
    with pytest.raises(DimensionError, match="surface size must equal nv"):
        PBSMCController(
            planar,
            pr.PlanarCircleTrajectory(),
            LinearSurface(np.eye(3)),
            NormPotential(1.0),
            discretization=ExplicitStep(),
        )
    with pytest.raises(ParameterError, match="factor must be one of"):
        PBSMCController(
            planar,
            pr.PlanarCircleTrajectory(),
            LinearSurface(np.eye(2)),
            NormPotential(1.0),
            discretization=ExplicitStep(),
            factor="lu",
        )
    with pytest.raises(ParameterError, match="potential must be a Potential"):
        PBSMCController(
            planar,
            pr.PlanarCircleTrajectory(),
            LinearSurface(np.eye(2)),
            lambda s: s,  # type: ignore[arg-type]
            discretization=ExplicitStep(),
        )
    with pytest.raises(ParameterError, match="robot must be a RobotModel"):
        PBSMCController(
            "planar",  # type: ignore[arg-type]
            pr.PlanarCircleTrajectory(),
            LinearSurface(np.eye(2)),
            NormPotential(1.0),
            discretization=ExplicitStep(),
        )


def test_lambda_not_positive_warns_once_with_value(planar: RobotModel) -> None:
    bad = LinearSurface(np.array([[-2.0, 0.0], [0.0, 2.0]]))
    ctrl = PBSMCController(planar, pr.PlanarCircleTrajectory(), bad, NormPotential(1.0), discretization=ExplicitStep())
    with pytest.warns(LambdaNotPositiveWarning, match=r"smallest eigenvalue -\d"):
        tau = ctrl.compute(np.zeros(2), np.zeros(2), 0.0)
    assert np.all(np.isfinite(tau))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ctrl.compute(np.zeros(2), np.zeros(2), 0.1)
    assert ctrl.lambda_violations == 2


def test_compute_returns_a_fresh_array(planar_controller: PBSMCController) -> None:
    a = planar_controller.compute(np.zeros(2), np.zeros(2), 0.0)
    b = planar_controller.compute(np.ones(2), np.zeros(2), 0.3)
    assert not np.shares_memory(a, b) and not np.allclose(a, b)
