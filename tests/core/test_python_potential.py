"""A potential written in Python under the implicit law: its proximal step runs between the compiled kernels.

Independent routes: a Python copy of NormPotential through the general prox path (scipy) against
the compiled law's torques; a potential that exists only here, log cosh, in a closed-loop
simulation, checked against the step's own equation (x = w - h' Lambda g, g = grad U(x), written
out in numpy) and against the closed loop sigma_dot = -Lambda~ g along Pinocchio's ABA plant.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import load_arm
from test_controller import along_plant, gains, random_state, trajectory

import pbsmc_robot as pr
from pbsmc_robot import ImplicitStep, LinearSurface, NormPotential, PBSMCController, Potential
from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.exceptions import ClockWarning
from pbsmc_robot.implicit import reaching_step


class PythonNorm(Potential):
    """U = k ||sigma||^r, written in Python (the compiled NormPotential(k, r, 2), copied)."""

    def __init__(self, k: float, r: float) -> None:
        self.k, self.r = k, r

    def value(self, sigma: np.ndarray) -> float:
        return self.k * float(np.linalg.norm(sigma)) ** self.r

    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        norm = float(np.linalg.norm(sigma))
        return np.zeros_like(sigma) if norm == 0.0 else self.k * self.r * norm ** (self.r - 2.0) * sigma


class LogCosh(Potential):
    """U = k log cosh(|sigma|): smooth and convex, quadratic near 0 and linear far away (not in the library)."""

    def __init__(self, k: float) -> None:
        self.k = k

    def value(self, sigma: np.ndarray) -> float:
        norm = float(np.linalg.norm(sigma))
        return self.k * (norm + np.log1p(np.exp(-2.0 * norm)) - np.log(2.0))

    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        norm = float(np.linalg.norm(sigma))
        return np.zeros_like(sigma) if norm == 0.0 else self.k * np.tanh(norm) / norm * sigma

    @property
    def is_smooth(self) -> bool:
        return True


def test_the_default_proximal_step_solves_the_compiled_solvers_problem(rng: np.random.Generator) -> None:
    """PythonNorm.proximal (scipy) against the compiled s = 2 solver on random well-posed problems."""
    for n in (1, 2, 6, 7):
        for _ in range(5):
            Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
            lam = (Q * rng.uniform(0.5, 20.0, n)) @ Q.T
            w = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 0)
            compiled = reaching_step(NormPotential(2.0, 1.3, 2.0), w, lam, 1e-3)
            general = reaching_step(PythonNorm(2.0, 1.3), w, lam, 1e-3)
            assert general.exact and not general.positive_part
            np.testing.assert_allclose(general.x, compiled.x, rtol=1e-9, atol=1e-12 * np.abs(w).max())
            np.testing.assert_allclose(general.g, compiled.g, rtol=1e-7, atol=1e-9 * np.abs(compiled.g).max())


@pytest.mark.parametrize("name", ("planar", "ur5"))
def test_a_python_copy_of_norm_potential_gives_the_compiled_torques(name: str, rng: np.random.Generator) -> None:
    """Same states, same times (the estimate advances): the general prox path and the fused kernel agree."""
    robot = load_arm(name)
    K = LinearSurface(gains(robot, "symmetric"))
    make = lambda potential: PBSMCController(  # noqa: E731
        robot, trajectory(robot), K, potential, "symmetric", ImplicitStep(1e-3), limits=pr.Limits(guard="off")
    )
    compiled, general = make(NormPotential(2.0, 1.3, 2.0)), make(PythonNorm(2.0, 1.3))
    assert compiled._fused and not general._fused and general._python_reaching
    q, v, _ = random_state(robot, rng, 0.3)
    for k in range(6):
        p = robot.momentum_from_velocity(q, v + 0.05 * k)
        t = 1.0 + k * 1e-3
        tau = compiled.compute(q, p, t)
        np.testing.assert_allclose(general.compute(q, p, t), tau, rtol=1e-8, atol=1e-8 * np.abs(tau).max())
        np.testing.assert_allclose(
            general.last_step.disturbance_estimate, compiled.last_step.disturbance_estimate, rtol=1e-6, atol=1e-9
        )
    assert general.lambda_violations == compiled.lambda_violations == 0


def _step_equation_residual(potential: Potential, d: ControlStep, horizon: float) -> float:
    """|g - grad U(x)| / |g| with x = w - h' Lambda~ g, w = sigma + h' dhat: the step's equation in numpy."""
    assert d.sigma is not None and d.disturbance_estimate is not None and d.Lambda is not None
    g = np.asarray(d.grad_potential)
    x = d.sigma + horizon * d.disturbance_estimate - horizon * d.Lambda @ g
    return float(np.linalg.norm(g - potential.gradient(x)) / max(np.linalg.norm(g), 1e-300))


def test_a_potential_written_in_the_test_runs_the_implicit_law_in_simulate() -> None:
    """log cosh under ImplicitStep(1e-3) in pbsmc_robot.simulation.simulator.simulate: it tracks, and each step solves its equation."""
    robot = load_arm("planar")
    potential = LogCosh(20.0)
    ctrl = PBSMCController(robot, trajectory(robot), LinearSurface(gains(robot, "symmetric")), potential,
                           "symmetric", discretization=ImplicitStep(1e-3))  # fmt: skip
    q0 = robot.integrate(trajectory(robot)(0.0)[0], np.array([0.1, -0.1]))
    result = pr.simulate(ctrl, 0.3, q0=q0)
    assert result.status == "ok"
    sigma = np.linalg.norm(result.sigma, axis=1)
    assert sigma[-1] < 0.2 * sigma[0]
    assert np.all(np.isfinite(result.tau)) and np.all(np.isfinite(result.hamiltonian))
    # The last sample again (the same time: recomputed, not advanced): the step's equation, in numpy.
    last = ctrl.diagnostics(result.q[-1], result.p[-1], float(result.t[-1]))
    assert _step_equation_residual(potential, last, 1e-3) < 1e-9


def test_the_closed_loop_of_a_python_potential_is_sigma_dot_equals_minus_lambda_g(rng: np.random.Generator) -> None:
    """Along ABA, sigma_dot = -Lambda~ g with g the Python proximal step's (UR5, gravity on)."""
    robot = load_arm("ur5")
    potential = LogCosh(5.0)
    ctrl = PBSMCController(robot, trajectory(robot), LinearSurface(gains(robot, "symmetric")), potential,
                           "symmetric", discretization=ImplicitStep(1e-3), limits=pr.Limits(guard="off"))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClockWarning)  # along_plant calls at t and t +- 1e-6
        for _ in range(2):
            q, v, t = random_state(robot, rng, 0.3)
            now, rate = along_plant(robot, ctrl, q, v, t)
            assert now.lambda_min is not None and now.lambda_min > 0.0 and now.Lambda is not None
            predicted = -now.Lambda @ now.grad_potential
            assert np.linalg.norm(rate("sigma") - predicted) <= 1e-4 * np.linalg.norm(predicted)
            assert _step_equation_residual(potential, now, 1e-3) < 1e-9
