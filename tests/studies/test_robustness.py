"""Section 5 bounds: the Lyapunov inequality behind B_1, checked along the disturbed plant."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies.robustness import section5_bounds
from pbsmc_robot import LinearSurface, NormPotential, PBSMCController
from pbsmc_robot.discretization import ExplicitStep
from pbsmc_robot.exceptions import DimensionError
from pbsmc_robot.transform import MomentumTransform

H = 1e-6


@pytest.mark.parametrize(("name", "factor"), [("planar", "cholesky"), ("ur5", "symmetric"), ("kinova", "symmetric")])
def test_matched_disturbance_obeys_the_B1_inequality(name: str, factor: str, rng: np.random.Generator) -> None:
    """dH/dt <= -(lambda_min / 4) (|(grad U, grad U + eta~)|^2 - gamma_1 |d|^2) with d = d_m only."""
    robot = load_arm(name)
    K = np.array([[2.0, 0.0], [2.0, 2.0]]) if robot.nv == 2 else 2.0 * np.eye(robot.nv)
    traj = pr.SinusoidTrajectory(robot.neutral(), 0.2 * np.ones(robot.nv), 1.0, robot=robot)
    ctrl = PBSMCController(
        robot,
        traj,
        LinearSurface(K),
        NormPotential(1.0, 1.3, 2.0),
        factor,
        discretization=ExplicitStep(),
        limits=pr.Limits(guard="off"),
    )
    for _ in range(6):
        q = robot.integrate(robot.neutral(), rng.uniform(-1, 1, robot.nv))
        v = rng.normal(size=robot.nv)
        t = float(rng.uniform(0, 5))
        d_m = rng.normal(size=robot.nv)
        d_m *= rng.uniform(0.1, 3.0) / np.linalg.norm(d_m)
        now = ctrl.diagnostics(q, robot.momentum_from_velocity(q, v), t)
        a = pin.aba(robot.model, robot.data, q, v, now.tau + d_m - robot.damping * v)

        def storage(s: float) -> float:
            qs, vs = robot.integrate(q, s * v + 0.5 * s * s * a), v + s * a
            return ctrl.diagnostics(qs, robot.momentum_from_velocity(qs, vs), t + s).hamiltonian

        h_dot = (storage(H) - storage(-H)) / (2 * H)
        bounds = section5_bounds(robot, q, K, factor)
        assert bounds.lambda_min > 0
        bound = (
            -0.25 * bounds.lambda_min * bounds.b1_residual(now.grad_potential, now.eta_err, float(np.linalg.norm(d_m)))
        )
        assert h_dot <= bound + 1e-6 * max(1.0, abs(bound))
        # and exactly: the closed-loop decrease plus the supplied power (grad_eta H)^T T^T d_m
        lam, e, g = now.Lambda, now.eta_err, now.grad_potential
        exact = -0.25 * (e + 2 * g) @ lam @ (e + 2 * g) - 0.25 * e @ lam @ e + (e + g) @ now.T.T @ d_m
        assert h_dot == pytest.approx(exact, rel=1e-5, abs=1e-6)


def test_bounds_formulas_and_indefinite_lambda() -> None:
    robot = load_arm("planar")
    q = np.array([0.3, 0.9])
    K = np.array([[2.0, 0.0], [2.0, 2.0]])
    b = section5_bounds(robot, q, K)
    T = MomentumTransform(robot).factor_at(q).T
    lam = np.linalg.eigvalsh(K @ T + T.T @ K.T)
    assert b.lambda_min == pytest.approx(lam[0])
    assert b.gamma_2 <= b.gamma_1
    assert b.b2_residual(np.zeros(2), 1.0) < 0 < b.b2_residual(np.ones(2) * 1e3, 1.0)
    assert b.in_b2(np.zeros(2), np.zeros(2), 1.0) and not b.in_b2(np.ones(2), np.zeros(2), 1.0)
    # B_1 boundary from both sides: grad U = 0, eta = e with |eta|^2 = gamma_1 |d|^2 exactly
    d = 0.3
    e = np.array([np.sqrt(b.gamma_1) * d, 0.0])
    assert b.in_b1(np.zeros(2), e * (1 - 1e-9), d) and not b.in_b1(np.zeros(2), e * (1 + 1e-9), d)
    assert b.nonzero_delU_margin(np.ones(2), np.zeros(2), np.zeros(2)) == pytest.approx(lam[0] * np.sqrt(2))
    bad = section5_bounds(robot, q, -K)
    assert bad.gamma_1 == float("inf")
    with pytest.raises(DimensionError, match="psi_jacobian"):
        section5_bounds(robot, q, np.eye(3))
