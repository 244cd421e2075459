"""The implicit (proximal) reaching step, against routes that do not use its solvers.

- KKT conditions written out in numpy: x = w - h' Lambda~ g and g in dU(x), the latter
  checked through the subdifferential of each potential (or, for s < 2, the equivalent
  x = grad U*(g) through the convex conjugate, which is well conditioned there);
- optimality against scipy's general-purpose minimizer on the proximal objective;
- the proximal (descent) inequality, the limit h' -> 0 (the paper's law), and, along
  Pinocchio's ABA plant, the closed loop sigma_dot = -Lambda~ g, the O(h^2) prediction of
  the next sample and the convergence of the disturbance estimate.
"""

from __future__ import annotations

import warnings
from typing import cast

import numpy as np
import pinocchio as pin
import pytest
from conftest import ARMS, load_arm
from scipy.optimize import minimize
from test_controller import PythonPotential, along_plant, gains, random_state, trajectory

import pbsmc_robot as pr
from pbsmc_robot import (
    L1L2Potential,
    LinearSurface,
    NonlinearSurface,
    NormPotential,
    PBSMCController,
    QuadraticPotential,
    simulate,
)
from pbsmc_robot.discretization import DEFAULT_DISCRETIZATION, ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import ClockWarning, DimensionError, LambdaNotPositiveWarning, ParameterError
from pbsmc_robot.implicit import reaching_step
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.transform import MomentumTransform

INF = float("inf")
POTENTIALS = (
    NormPotential(2.0, 1.0, 2.0),
    NormPotential(3.0, 1.3, 2.0),
    NormPotential(2.0, 1.0, 1.0),
    NormPotential(2.0, 1.5, 1.0),
    NormPotential(2.0, 1.0, INF),
    NormPotential(2.0, 1.4, INF),
    NormPotential(2.0, 1.0, 3.0),
    NormPotential(1.0, 1.2, 8.0),
    NormPotential(2.0, 1.0, 1.5),
    NormPotential(2.0, 1.3, 1.5),
    NormPotential(1.0, 1.0, 1.1),
    L1L2Potential(1.0, 2.0),
    QuadraticPotential(3.0),
)
IDS = [repr(p) for p in POTENTIALS]
KKT_TOL = 1e-10


def random_spd(rng: np.random.Generator, n: int, cond: float = 1e3) -> np.ndarray:
    """A symmetric positive definite matrix with eigenvalues spread over ``cond``."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.geomspace(1.0, cond, n) ** rng.uniform(0, 1, n)) @ Q.T * rng.uniform(0.5, 20.0)


def dual_exponent(s: float) -> float:
    return INF if s == 1.0 else (1.0 if s == INF else s / (s - 1.0))


def subdifferential_residual(potential: pr.Potential, x: np.ndarray, g: np.ndarray, w: np.ndarray) -> float:
    """Distance of g from dU(x), relative; components of x below 1e-10 |w| count as zero."""
    zero_tol = 1e-10 * max(np.abs(w).max(), np.abs(x).max())
    is_zero = np.abs(x) <= zero_tol
    if isinstance(potential, QuadraticPotential):
        return float(np.linalg.norm(g - potential.k * x) / max(np.linalg.norm(g), 1e-300))
    if isinstance(potential, L1L2Potential):
        z = (g - potential.beta * x) / potential.alpha
        on = np.abs(z[~is_zero] - np.sign(x[~is_zero])).max(initial=0.0)
        off = max(np.abs(z[is_zero]).max(initial=0.0) - 1.0, 0.0)
        return float(max(on, off))
    assert isinstance(potential, NormPotential)
    k, r, s = potential.k, potential.r, potential.s
    if r == 1.0 and np.all(is_zero):  # x = 0: g in dU(0) = k * (dual-norm ball)
        return max(float(np.linalg.norm(g, dual_exponent(s))) / k - 1.0, 0.0)
    if r > 1.0 and not np.any(x):  # U is differentiable at 0 with gradient 0
        return float(np.linalg.norm(g) / max(np.linalg.norm(w), 1e-300))
    rho = float(np.linalg.norm(x, s))
    if s in (1.0, INF):
        # g = c z with z in d||x||_s (dual norm 1) and c = k r rho^(r-1); the scalar condition is
        # checked as a backward error in rho relative to |w| (x can be far smaller than w).
        c = float(np.linalg.norm(g, dual_exponent(s)))
        z = g / c
        rho_of_c = (c / (k * r)) ** (1.0 / (r - 1.0)) if r > 1.0 else rho
        scalar = abs(c / k - 1.0) if r == 1.0 else abs(rho_of_c - rho) / max(float(np.linalg.norm(w, s)), rho)
        if s == 1.0:
            on = np.abs(z[~is_zero] - np.sign(x[~is_zero])).max(initial=0.0)
            off = max(np.abs(z[is_zero]).max(initial=0.0) - 1.0, 0.0)
            return float(max(on, off, scalar))
        top = np.abs(x) >= rho - zero_tol
        return float(
            max(
                scalar,
                np.abs(z[~top]).max(initial=0.0),
                np.abs(z[top] - np.sign(x[top]) * np.abs(z[top])).max(initial=0.0),
            )
        )
    if s < 2.0:  # x = grad U*(g): U*(g) = (1 - 1/r)(k r)^(-1/(r-1)) ||g||_{s*}^{r/(r-1)}, or the ball for r = 1
        sd = dual_exponent(s)
        gn = float(np.linalg.norm(g, sd))
        u = np.sign(g) * (np.abs(g) / gn) ** (sd - 1.0)  # grad of ||g||_{s*}
        if r > 1.0:
            rd = r / (r - 1.0)
            cd = (1.0 - 1.0 / r) * (k * r) ** (-1.0 / (r - 1.0))
            return float(np.linalg.norm(cd * rd * gn ** (rd - 1.0) * u - x) / np.linalg.norm(x))
        nu = float(x @ u / (u @ u))  # x in the normal cone of the ball at g: x = nu u, nu >= 0
        return max(abs(gn / k - 1.0), float(np.linalg.norm(x - nu * u) / np.linalg.norm(x)), max(-nu, 0.0))
    return float(np.linalg.norm(g - potential.gradient(x)) / np.linalg.norm(g))


def first_residual(x: np.ndarray, g: np.ndarray, w: np.ndarray, lam: np.ndarray, h: float) -> float:
    scale = max(np.abs(w).max(), np.abs(x).max(), h * np.abs(lam @ g).max(), 1e-300)
    return float(np.abs(x - (w - h * lam @ g)).max() / scale)


def prox_objective(potential: pr.Potential, w: np.ndarray, lam: np.ndarray, h: float):
    inv = np.linalg.inv(lam)
    return lambda y: 0.5 * (y - w) @ inv @ (y - w) + h * potential.value(y)


@pytest.mark.parametrize("potential", POTENTIALS, ids=IDS)
def test_kkt_on_random_problems(potential: pr.Potential, rng: np.random.Generator) -> None:
    """x = w - h' Lambda g and g in dU(x) to 1e-10 relative, over sizes, scales and horizons."""
    worst = (0.0, 0.0)
    for _ in range(150):
        n = int(rng.integers(1, 9))
        lam = random_spd(rng, n)
        w = rng.standard_normal(n) * 10.0 ** rng.uniform(-5, 1)
        h = 10.0 ** rng.uniform(-4, -1)
        step = reaching_step(potential, w, lam, h)
        assert step.exact and not step.positive_part
        worst = (
            max(worst[0], first_residual(step.x, step.g, w, lam, h)),
            max(worst[1], subdifferential_residual(potential, step.x, step.g, w)),
        )
    assert worst[0] < KKT_TOL and worst[1] < KKT_TOL, worst


@pytest.mark.parametrize("potential", [p for p in POTENTIALS if getattr(p, "r", 2.0) == 1.0 or isinstance(p, L1L2Potential)],
                         ids=lambda p: repr(p))  # fmt: skip
def test_zero_is_reached_exactly_inside_the_dual_ball(potential: pr.Potential, rng: np.random.Generator) -> None:
    """r = 1: x = 0 exactly iff ||Lambda^-1 w||_{s*} <= h' k; tested on both sides of the boundary."""
    n = 4
    lam = random_spd(rng, n, cond=30.0)
    direction = rng.standard_normal(n)
    h = 1e-3
    if isinstance(potential, L1L2Potential):
        k, sd = potential.alpha, INF
    else:
        norm = cast(NormPotential, potential)
        k, sd = norm.k, dual_exponent(norm.s)
    boundary = h * k / np.linalg.norm(np.linalg.solve(lam, direction), sd)  # w = t * direction on the boundary
    inside = reaching_step(potential, (1 - 1e-6) * boundary * direction, lam, h)
    outside = reaching_step(potential, (1 + 1e-3) * boundary * direction, lam, h)
    assert np.all(np.abs(inside.x) <= 1e-12 * boundary * np.abs(direction).max())
    np.testing.assert_allclose(inside.g, np.linalg.solve(lam, (1 - 1e-6) * boundary * direction) / h, rtol=1e-9)
    assert np.abs(outside.x).max() > 1e-6 * boundary * np.abs(direction).max()


@pytest.mark.parametrize("potential", [NormPotential(2.0, 1.0, 1.0), NormPotential(2.0, 1.5, 1.0), L1L2Potential(1.0, 0.5)],
                         ids=lambda p: repr(p))  # fmt: skip
def test_kinks_of_the_one_norm(potential: pr.Potential, rng: np.random.Generator) -> None:
    """s = 1 with Lambda diagonal-dominant: some components of x vanish, g stays in dU(x) there."""
    n = 6
    lam = np.diag(rng.uniform(1.0, 3.0, n)) + 0.05 * random_spd(rng, n, cond=2.0)
    h = 0.05
    w = np.array([1e-3, -2e-3, 0.5, -0.8, 1e-4, 0.3])  # small entries land on x_i = 0
    step = reaching_step(potential, w, lam, h)
    zero = np.abs(step.x) <= 1e-12
    assert zero.sum() >= 2 and (~zero).sum() >= 2, step.x
    assert first_residual(step.x, step.g, w, lam, h) < KKT_TOL
    assert subdifferential_residual(potential, step.x, step.g, w) < KKT_TOL


@pytest.mark.parametrize("potential", POTENTIALS, ids=IDS)
def test_optimal_against_scipy(potential: pr.Potential, rng: np.random.Generator) -> None:
    """No point found by a general-purpose minimizer has a lower proximal objective."""
    for _ in range(3):
        n = 3
        lam = random_spd(rng, n, cond=20.0)
        w = rng.standard_normal(n)
        h = 0.1
        step = reaching_step(potential, w, lam, h)
        objective = prox_objective(potential, w, lam, h)
        best = min(
            (minimize(objective, x0, method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-15, "maxiter": 20000})
             for x0 in (w, step.x + 1e-3, np.zeros(n))),
            key=lambda res: res.fun,
        )  # fmt: skip
        assert objective(step.x) <= best.fun + 1e-12 * max(1.0, abs(best.fun))


@pytest.mark.parametrize("potential", POTENTIALS, ids=IDS)
def test_descent_inequality(potential: pr.Potential, rng: np.random.Generator) -> None:
    """U(x) <= U(w) - ||w - x||^2_{Lambda^-1} / (2 h') (the proximal inequality)."""
    for _ in range(50):
        n = int(rng.integers(1, 8))
        lam = random_spd(rng, n)
        w = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 1)
        h = 10.0 ** rng.uniform(-4, -1)
        step = reaching_step(potential, w, lam, h)
        d = w - step.x
        bound = potential.value(w) - d @ np.linalg.solve(lam, d) / (2 * h)
        assert potential.value(step.x) <= bound + 1e-12 * max(1.0, potential.value(w))


@pytest.mark.parametrize("potential", POTENTIALS, ids=IDS)
def test_tends_to_the_paper_gradient_as_the_horizon_shrinks(potential: pr.Potential, rng: np.random.Generator) -> None:
    """g -> grad U(sigma) as h' -> 0 for sigma off the kinks (the explicit law is the limit)."""
    n = 5
    lam = random_spd(rng, n, cond=10.0)
    sigma = rng.uniform(0.5, 1.5, n) * rng.choice([-1.0, 1.0], n)
    sigma[0] *= 2.0  # a unique largest entry for s = inf
    grad = potential.gradient(sigma)
    errors = [np.linalg.norm(reaching_step(potential, sigma, lam, h).g - grad) for h in (1e-1, 1e-3, 1e-5, 1e-7)]
    scale = np.linalg.norm(grad)
    assert errors[-1] < 1e-5 * scale
    assert errors[0] > 1e-3 * scale  # a long horizon does differ from the paper's law
    assert errors[2] < 1e-3 * scale


def test_positive_part_where_lambda_is_not_positive_definite(rng: np.random.Generator) -> None:
    """An indefinite Lambda: the step uses V max(lambda, eps) V^T, stays finite and exact there."""
    n = 4
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = (Q * np.array([-2.0, 0.0, 1.0, 5.0])) @ Q.T
    w = rng.standard_normal(n)
    step = reaching_step(NormPotential(2.0, 1.0, 2.0), w, lam, 1e-3)
    eig = np.linalg.eigvalsh(step.metric)
    assert step.positive_part and step.exact
    assert eig.min() == pytest.approx(1e-6 * 5.0, rel=1e-6) and eig.max() == pytest.approx(5.0, rel=1e-12)
    assert np.all(np.isfinite(step.g)) and first_residual(step.x, step.g, w, step.metric, 1e-3) < KKT_TOL


def test_reaching_step_refuses_bad_input() -> None:
    with pytest.raises(ParameterError, match="needs a Potential"):
        reaching_step(object(), np.ones(2), np.eye(2), 1e-3)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="horizon"):
        reaching_step(NormPotential(1.0), np.ones(2), np.eye(2), 0.0)
    with pytest.raises(DimensionError, match="Lambda"):
        reaching_step(NormPotential(1.0), np.ones(2), np.eye(3), 1e-3)


# ------------------------------------------------------------------ the controller


def implicit(robot: pr.RobotModel, factor: str = "symmetric", potential: pr.Potential | None = None, **options):
    step = ImplicitStep(options.pop("period", 1e-3), options.pop("horizon", None), options.pop("disturbance_gain", 0.3))
    options.setdefault("limits", pr.Limits(guard="off"))  # random states: identities, not plausible samples
    return PBSMCController(
        robot,
        trajectory(robot),
        LinearSurface(gains(robot, factor)),
        potential or NormPotential(2.0, 1.0, 2.0),
        factor=factor,
        discretization=step,
        **options,
    )


@pytest.mark.parametrize("factor", ("cholesky", "symmetric"))
@pytest.mark.parametrize("name", ARMS)
def test_closed_loop_identity_with_the_implicit_gradient(name: str, factor: str, rng: np.random.Generator) -> None:
    """sigma_dot = -Lambda~+ g along ABA: the torque carries the implicit g (both factors, all arms)."""
    robot = load_arm(name)
    ctrl = implicit(robot, factor, NormPotential(2.0, 1.3, 2.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        for _ in range(3):
            q, v, t = random_state(robot, rng)
            now, rate = along_plant(robot, ctrl, q, v, t)
            predicted = -positive_part(now.Lambda) @ now.grad_potential
            err = np.linalg.norm(rate("sigma") - predicted) / np.linalg.norm(predicted)
            assert err < 1e-4, f"{name} {factor}: relative error {err:.2e}"


def positive_part(lam: np.ndarray) -> np.ndarray:
    """V max(lambda, 1e-6 max|lambda|) V^T by numpy's eigh (the documented metric)."""
    w, V = np.linalg.eigh(lam)
    return (V * np.maximum(w, 1e-6 * np.abs(w).max())) @ V.T


@pytest.mark.parametrize("factor", ("cholesky", "symmetric"))
@pytest.mark.parametrize("name", ("planar", "kinova"))
def test_closed_loop_identity_nonlinear_surface(name: str, factor: str, rng: np.random.Generator) -> None:
    """dphi/deta~ != I (general path, erratum 2) with the implicit g: sigma_dot = -Lambda~+ g."""
    robot = load_arm(name)
    n = robot.nv
    K = gains(robot, factor)
    surface = NonlinearSurface(
        lambda qe, ee: K @ qe + 0.2 * np.sin(qe) + ee + 0.3 * np.tanh(ee),
        lambda qe, ee: K + 0.2 * np.diag(np.cos(qe)),
        lambda qe, ee: np.eye(n) + 0.3 * np.diag(1.0 - np.tanh(ee) ** 2),
        n,
    )
    ctrl = PBSMCController(robot, trajectory(robot), surface, NormPotential(2.0, 1.0, 1.0), factor, discretization=ImplicitStep(period=1e-3), limits=pr.Limits(guard="off"))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        for _ in range(3):
            q, v, t = random_state(robot, rng)
            now, rate = along_plant(robot, ctrl, q, v, t)
            predicted = -positive_part(now.Lambda) @ now.grad_potential
            assert np.linalg.norm(rate("sigma") - predicted) <= 1e-4 * np.linalg.norm(predicted)


@pytest.mark.parametrize("name", ("planar", "kinova"))
def test_general_path_matches_the_fused_kernel(name: str, rng: np.random.Generator) -> None:
    """A NonlinearSurface equal to K q~ + eta~ (general path) gives the fused kernel's torque."""
    robot = load_arm(name)
    K = gains(robot, "cholesky")
    surface = NonlinearSurface(
        lambda qe, ee: K @ qe + ee,
        jacobian_q=lambda qe, ee: K,
        jacobian_eta=lambda qe, ee: np.eye(robot.nv),
        n=robot.nv,
    )
    fused = implicit(robot, "cholesky")
    general = PBSMCController(robot, trajectory(robot), surface, NormPotential(2.0, 1.0, 2.0), discretization=ImplicitStep(period=1e-3), factor="cholesky", limits=pr.Limits(guard="off"))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        q, v, _ = random_state(robot, rng, 0.3)
        p = robot.momentum_from_velocity(q, v)
        for k in range(3):  # the estimate advances identically
            t = 0.5 + k * 1e-3
            np.testing.assert_allclose(general.compute(q, p, t), fused.compute(q, p, t), rtol=1e-10, atol=1e-10)


def _aba_step(
    robot: pr.RobotModel, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float, d: np.ndarray | None = None
):
    """Hold tau for h on the ABA plant (RK4, 200 substeps), optional matched disturbance d."""
    model, data = robot.model, robot.data
    extra = np.zeros(robot.nv) if d is None else d

    def f(qs: np.ndarray, vs: np.ndarray) -> np.ndarray:
        return pin.aba(model, data, qs, vs, tau + extra - robot.damping * vs)

    dt = h / 200
    for _ in range(200):
        a1 = f(q, v)
        a2 = f(pin.integrate(model, q, 0.5 * dt * v), v + 0.5 * dt * a1)
        a3 = f(pin.integrate(model, q, 0.5 * dt * (v + 0.5 * dt * a1)), v + 0.5 * dt * a2)
        a4 = f(pin.integrate(model, q, dt * (v + 0.5 * dt * a2)), v + dt * a3)
        q = pin.integrate(model, q, dt * (v + dt * (a1 + a2 + a3) / 6))
        v = v + dt * (a1 + 2 * a2 + 2 * a3 + a4) / 6
    return q, v


@pytest.mark.parametrize("name", ("planar", "ur5"))
def test_prediction_of_the_next_sample_is_second_order(name: str, rng: np.random.Generator) -> None:
    """Exact plant, estimate off: |sigma_{k+1} - sigma_predicted| = O(h^2) (ratio ~4 per halving)."""
    robot = load_arm(name)
    q, v, t = random_state(robot, rng, 0.3)
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        ctrl = implicit(robot, period=h, disturbance_gain=0.0)
        now = ctrl.diagnostics(q, robot.momentum_from_velocity(q, v), t)
        q1, v1 = _aba_step(robot, q, v, now.tau, h)
        later = ctrl.diagnostics(q1, robot.momentum_from_velocity(q1, v1), t + h)
        errors.append(np.linalg.norm(later.sigma - now.sigma_predicted))
    ratios = errors[0] / errors[1], errors[1] / errors[2]
    assert all(3.0 < ratio < 5.0 for ratio in ratios), (errors, ratios)


@pytest.mark.parametrize("factor", ("cholesky", "symmetric"))
@pytest.mark.parametrize("name", ("planar", "ur5"))
def test_estimate_converges_to_the_disturbance_in_sigma_coordinates(name: str, factor: str) -> None:
    """Regulation under a constant matched disturbance d: dhat -> T(q)^T d (linear surface), sigma -> 0.

    At the equilibrium the held torque balances d, so the sampled and the continuous closed loops
    agree: sigma_dot = -Lambda~ g + T^T d = 0, and the prediction is exact.
    """
    robot = load_arm(name)
    d = np.linspace(0.5, 1.5, robot.nv) * (3.0 if robot.nv == 2 else 1.0)
    q_target = robot.integrate(robot.neutral(), np.full(robot.nv, 0.2))
    # r = 1 bounds |g| by k: k lambda_min(Lambda~) must exceed |T^T d| for sliding (here by 3x or more).
    ctrl = PBSMCController.regulation(robot, q_target, LinearSurface(gains(robot, factor)), NormPotential(20.0, 1.0, 2.0),
                                      factor,
                                      discretization=ImplicitStep(period=1e-3))  # fmt: skip
    result = simulate(ctrl, 3.0, q0=robot.neutral(), disturbances=Disturbances(matched=lambda t, q, p: d))
    assert result.status == "ok" and np.abs(result.v[-1]).max() < 1e-2
    q, p, t = result.q[-1], result.p[-1], float(result.t[-1])
    last = ctrl.diagnostics(q, p, t)  # same time as the last step: recomputed, not advanced
    assert last.disturbance_estimate is not None
    expected = MomentumTransform(robot, factor).factor_at(q).T.T @ d
    np.testing.assert_allclose(last.disturbance_estimate, expected, rtol=1e-4, atol=1e-6 * np.abs(expected).max())
    assert np.abs(result.sigma[-100:]).max() < 1e-6 * np.abs(result.sigma[0]).max()


def test_repeated_calls_do_not_advance_the_estimate(rng: np.random.Generator) -> None:
    """A second call at the same time gives the same torque; the next period is unaffected."""
    robot = load_arm("ur5")
    a, b = implicit(robot), implicit(robot)
    q, v, _ = random_state(robot, rng, 0.3)
    p = robot.momentum_from_velocity(q, v)
    for k in range(4):
        t = 1.0 + k * 1e-3
        tau_a = a.compute(q, p + 0.01 * k, t)
        # equal up to the rounding of the warm-started eigenvectors
        np.testing.assert_allclose(a.compute(q, p + 0.01 * k, t), tau_a, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b.compute(q, p + 0.01 * k, t), tau_a, rtol=1e-12, atol=1e-12)
    assert np.abs(a.diagnostics(q, p + 0.03, 1.003).disturbance_estimate).max() > 0.0


def test_estimate_restarts_after_a_gap_and_on_reset(rng: np.random.Generator) -> None:
    robot = load_arm("ur5")
    ctrl = implicit(robot)
    q, v, _ = random_state(robot, rng, 0.3)
    p = robot.momentum_from_velocity(q, v)
    ctrl.compute(q, p, 0.0)
    assert np.abs(ctrl.diagnostics(q, p + 0.1, 0.001).disturbance_estimate).max() > 0.0
    with pytest.warns(ClockWarning, match="restarted"):  # 10.5 periods on: outside the band
        assert np.all(ctrl.diagnostics(q, p + 0.2, 0.0115).disturbance_estimate == 0.0)
    assert ctrl.clock_restarts == 1
    ctrl.compute(q, p, 0.0125)
    ctrl.reset()
    assert np.all(ctrl.diagnostics(q, p, 0.0135).disturbance_estimate == 0.0)
    assert ctrl.clock_restarts == 1  # a fresh start after reset() is not a restart


def test_indefinite_lambda_warns_and_keeps_the_torque_finite(rng: np.random.Generator) -> None:
    """Cholesky factor with K = 3 I on the Panda: Lambda~ indefinite on much of the joint space."""
    robot = load_arm("panda")
    ctrl = PBSMCController(robot, trajectory(robot), LinearSurface(3.0, n=robot.nv), NormPotential(2.0, 1.0, 2.0),
                           discretization=ImplicitStep(period=1e-3),
                           factor="cholesky")  # fmt: skip
    with pytest.warns(LambdaNotPositiveWarning, match="positive part"):
        for _ in range(30):
            q, v, t = random_state(robot, rng)
            assert np.all(np.isfinite(ctrl.compute(q, robot.momentum_from_velocity(q, v), t)))
    assert ctrl.lambda_violations > 0


def test_explicit_law_is_unchanged(rng: np.random.Generator) -> None:
    """With the default discretization, grad_potential is grad U(sigma) and no estimate is kept."""
    robot = load_arm("ur5")
    ctrl = PBSMCController(robot, trajectory(robot), LinearSurface(gains(robot, "symmetric")),
                           NormPotential(2.0, 1.3, 2.0), discretization=ExplicitStep(), factor="symmetric")  # fmt: skip
    q, v, t = random_state(robot, rng, 0.3)
    diag = ctrl.diagnostics(q, robot.momentum_from_velocity(q, v), t)
    np.testing.assert_allclose(diag.grad_potential, NormPotential(2.0, 1.3, 2.0).gradient(diag.sigma), rtol=1e-14)
    assert diag.sigma_predicted is None and diag.disturbance_estimate is None


def test_the_implicit_step_is_one_validated_value() -> None:
    """ImplicitStep checks h, h' and alpha once; h' defaults to h; in_periods is h' = n h."""
    step = ImplicitStep(1e-3)
    assert (step.period, step.horizon, step.disturbance_gain) == (1e-3, 1e-3, 0.3) and step.horizon_periods == 1.0
    assert ImplicitStep.in_periods(2e-3, 5.0, 0.1) == ImplicitStep(2e-3, 1e-2, 0.1)
    assert ExplicitStep().period == DEFAULT_DISCRETIZATION.period == 1e-3
    for bad in (dict(period=-1.0), dict(period=0.0), dict(period=float("nan")), dict(period=1e-3, horizon=0.0),
                dict(period=1e-3, horizon=float("inf")), dict(period=1e-3, disturbance_gain=1.5),
                dict(period=1e-3, disturbance_gain=float("nan"))):  # fmt: skip
        with pytest.raises(ParameterError, match="period|horizon|disturbance_gain"):
            ImplicitStep(**bad)
    with pytest.raises(ParameterError, match="horizon_periods"):
        ImplicitStep.in_periods(1e-3, 0.0)
    with pytest.raises(ParameterError, match="period"):
        ExplicitStep(-1e-3)


def test_the_controller_takes_the_step_as_it_is_and_refuses_anything_else() -> None:
    robot = load_arm("planar")
    surface, potential, traj = LinearSurface(2.0, n=2), NormPotential(2.0), trajectory(robot)
    for text in ("implicit", "explicit", "trapezoidal"):
        with pytest.raises(ParameterError, match="ExplicitStep|ImplicitStep"):
            PBSMCController(robot, traj, surface, potential, discretization=text)  # type: ignore[arg-type]
    python = PBSMCController(
        robot, traj, surface, PythonPotential(QuadraticPotential(3.0)), discretization=ImplicitStep(1e-3)
    )
    assert python._python_reaching  # a potential written in Python: its own proximal step (test_python_potential.py)
    step = ImplicitStep(5e-4, 2e-3, 0.1)
    ctrl = PBSMCController(robot, traj, surface, potential, factor="symmetric", discretization=step)
    assert ctrl.discretization is step and ctrl.period == 5e-4 and "ImplicitStep(period=0.0005" in repr(ctrl)
    record = ctrl._config[0]  # the kernel's record holds the same numbers, unchanged
    assert (float(record["period"]), float(record["horizon"]), float(record["disturbance_gain"])) == (5e-4, 2e-3, 0.1)
    default = PBSMCController(robot, traj, surface, potential)
    assert default.discretization == DEFAULT_DISCRETIZATION and isinstance(default.discretization, ImplicitStep)
    # One owner of the period: the simulation samples the controller at its own period.
    result = simulate(ctrl, 0.01)
    assert result.control_rate == pytest.approx(2000.0) and np.allclose(np.diff(result.t), 5e-4)


def test_implicit_law_removes_the_chattering_of_the_sampled_law() -> None:
    """1 kHz ZOH on the UR5: the implicit law varies its torque orders of magnitude less, tracks better."""
    robot = load_arm("ur5")
    figures = {}
    for discretization in ("explicit", "implicit"):
        step = ImplicitStep(1e-3) if discretization == "implicit" else ExplicitStep(1e-3)
        ctrl = PBSMCController(robot, trajectory(robot), LinearSurface(5.0, n=robot.nv), NormPotential(5.0, 1.0, 2.0),
                               factor="symmetric", discretization=step)  # fmt: skip
        result = simulate(ctrl, 1.0, q0=ctrl.trajectory(0.0)[0])
        tau_rate = np.abs(np.diff(result.tau, axis=0)).sum(axis=0).max() / 1.0
        figures[discretization] = (tau_rate, np.abs(result.tracking_error[500:]).max())
    assert figures["implicit"][0] < 1e-2 * figures["explicit"][0], figures
    assert figures["implicit"][1] < 0.1 * figures["explicit"][1], figures
