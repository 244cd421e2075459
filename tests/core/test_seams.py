"""The public seams between the layers: dynamics terms, the momentum transform, last_step."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController
from pbsmc_robot.controllers.step import ObservedController
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.transform import FACTORS, MomentumTransform


def _sinusoid(robot: pr.RobotModel) -> pr.SinusoidTrajectory:
    n = robot.nv
    return pr.SinusoidTrajectory(robot.neutral(), 0.2 * np.ones(n), 0.7 * np.ones(n), robot=robot)


@pytest.mark.parametrize("name", ["ur5", "kinova"])
def test_update_terms_returns_read_only_views_of_pinocchio(name: str, rng: np.random.Generator) -> None:
    robot = load_arm(name)
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    terms = robot.update_terms(q, v, True)
    assert terms is robot.terms
    for array in terms:
        assert not array.flags.writeable
        with pytest.raises(ValueError):
            array[...] = 0.0
    model, data = robot.model, robot.model.createData()  # an independent pin.Data
    np.testing.assert_allclose(np.triu(terms.M), np.triu(pin.crba(model, data, q)), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(terms.C, pin.computeCoriolisMatrix(model, data, q, v), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(terms.g, pin.computeGeneralizedGravity(model, data, q), rtol=1e-13, atol=1e-13)
    M = np.triu(terms.M) + np.triu(terms.M, 1).T
    U = np.asarray(terms.U)
    np.testing.assert_allclose(U @ np.diag(terms.D) @ U.T, M, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("factor", FACTORS)
def test_momentum_transform_against_numpy(factor: str, rng: np.random.Generator) -> None:
    robot = load_arm("panda")
    transform = MomentumTransform(robot, factor)
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    M = robot.inertia(q)
    result = transform.factor_at(q)
    np.testing.assert_allclose(result.T @ result.T.T, np.linalg.inv(M), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(result.T_inv @ result.T, np.eye(robot.nv), atol=1e-10)
    if factor == "cholesky":
        np.testing.assert_allclose(result.T, np.linalg.cholesky(np.linalg.inv(M)), rtol=1e-9, atol=1e-12)
    else:
        w, V = np.linalg.eigh(M)
        np.testing.assert_allclose(result.T, V @ np.diag(w**-0.5) @ V.T, rtol=1e-9, atol=1e-12)
    state = transform.state(q, v)
    p = M @ v
    np.testing.assert_allclose(state.eta, result.T.T @ p, rtol=1e-10, atol=1e-12)
    # T_dot against a central difference of T along v.
    h = 1e-6
    plus = transform.factor_at(pin.integrate(robot.model, q, h * v)).T
    minus = transform.factor_at(pin.integrate(robot.model, q, -h * v)).T
    np.testing.assert_allclose(state.T_dot, (plus - minus) / (2 * h), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(state.D + state.D.T, 2 * result.T.T @ np.diag(robot.damping) @ result.T, atol=1e-9)
    for array in (state.T, state.T_dot, state.D, result.T):
        assert not array.flags.writeable
    with pytest.raises(ParameterError, match="factor"):
        MomentumTransform(robot, "qr")


@pytest.mark.parametrize("discretization", ["explicit", "implicit"])
def test_last_step_is_a_read_only_view_without_copies(discretization: str, rng: np.random.Generator) -> None:
    robot = load_arm("kinova")  # continuous joints: q_d has nq != nv entries
    ctrl = pr.PBSMCController(
        robot, _sinusoid(robot), pr.LinearSurface(4.0, robot.nv), pr.NormPotential(2.0, 1.3, 2.0),
        factor="symmetric", limits=pr.Limits(guard="off"),
        discretization=pr.ImplicitStep(1e-3) if discretization == "implicit" else pr.ExplicitStep(1e-3),
    )  # fmt: skip
    step = ctrl.last_step
    views = [step.tau, step.sigma, step.grad_potential, step.eta_err, step.q_err, step.Lambda, step.T]
    for t in (0.0, 1e-3):
        q = robot.random_configuration(rng)
        p = rng.normal(size=robot.nv)
        tau = ctrl.compute(q, p, t)
        assert ctrl.last_step is step  # the same object, its views updated in place
        d = ctrl.diagnostics(q, p, t)  # the same time: the step is recomputed from the same prior state
        # the symmetric factor's Jacobi sweep is warm-started: the recomputed step agrees to rounding
        np.testing.assert_allclose(step.tau, tau, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(step.tau, d.tau)
        np.testing.assert_array_equal(step.sigma, d.sigma)
        np.testing.assert_array_equal(step.grad_potential, d.grad_potential)
        np.testing.assert_array_equal(step.eta_err, d.eta_err)
        np.testing.assert_array_equal(step.q_err, pin.difference(robot.model, step.q_d, q))
        np.testing.assert_array_equal(step.q_d, ctrl.trajectory(t)[0])
        np.testing.assert_array_equal(step.Lambda, d.Lambda)
        assert step.potential == pytest.approx(d.potential)
    for view in views:
        assert view is not None and not view.flags.writeable
    assert (step.sigma_predicted is None) == (discretization == "explicit")


def test_baselines_show_their_step_and_reset(rng: np.random.Generator) -> None:
    robot = load_arm("ur5")
    trajectory = _sinusoid(robot)
    for ctrl in (
        ComputedTorqueController(robot, trajectory, 100.0, 20.0),
        BoundaryLayerSMC(robot, trajectory, 5.0, 10.0, 0.1),
    ):
        assert isinstance(ctrl, ObservedController)
        ctrl.reset()
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.nv)
        tau = ctrl.compute_from_velocity(q, v, 0.25)
        step = ctrl.last_step
        np.testing.assert_array_equal(step.tau, tau)
        np.testing.assert_array_equal(step.q_d, trajectory(0.25)[0])
        np.testing.assert_allclose(step.q_err, q - trajectory(0.25)[0], atol=1e-15)
        assert step.sigma is None and step.Lambda is None and step.potential is None


def test_simulation_records_the_baselines_desired_path() -> None:
    robot = load_arm("ur5")
    trajectory = _sinusoid(robot)
    ctrl = ComputedTorqueController(robot, trajectory, 400.0, 40.0)
    result = pr.simulate(ctrl, 0.05, q0=trajectory(0.0)[0])
    expected = np.array([trajectory(t)[0] for t in result.t])
    np.testing.assert_array_equal(result.q_d, expected)
    assert np.all(np.isnan(result.sigma))
