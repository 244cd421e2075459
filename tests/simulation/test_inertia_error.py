"""Link inertial errors: every draw physically consistent and within its bounds; M(q) of the plant by RNEA."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.simulation.inertia_error import (
    draw_link_inertias,
    inertia_parameters,
    inertias_from_parameters,
    log_cholesky,
    perturb_inertia,
    radius_of_gyration,
    second_moment,
)
from pbsmc_robot.simulation.model_error import perturbed_model

ARMS = ("planar", "ur5", "panda")


def _principal(inertia: pin.Inertia) -> np.ndarray:
    return np.linalg.eigvalsh(np.asarray(inertia.inertia))


def test_log_cholesky_is_pinocchios_inverse_and_its_closed_form() -> None:
    """theta -> pin's inertia -> log_cholesky gives theta back; theta = 0 is the unit body (m 1, c 0, Sigma_c = 1)."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        theta = rng.normal(size=10)
        body = pin.LogCholeskyParameters(theta).toInertia()
        np.testing.assert_allclose(log_cholesky(body), theta, atol=1e-9)
        # closed form of Rucker and Wensing 2022: m = exp(2 alpha), c = t
        assert body.mass == pytest.approx(np.exp(2 * theta[0]))
        np.testing.assert_allclose(body.lever, theta[7:], atol=1e-12)
    unit = pin.LogCholeskyParameters(np.zeros(10)).toInertia()
    np.testing.assert_allclose(second_moment(unit), np.eye(3), atol=1e-12)
    with pytest.raises(ParameterError, match="not positive definite"):
        log_cholesky(pin.Inertia.Zero())


def test_radius_of_gyration_of_a_sphere() -> None:
    """A solid sphere of radius a: I = 2/5 m a^2 on each axis, so r_g^2 = 3/5 a^2 (the mean of |x|^2 in the ball)."""
    assert radius_of_gyration(pin.Inertia.FromSphere(3.0, 0.2)) == pytest.approx(np.sqrt(0.6) * 0.2)
    assert radius_of_gyration(pin.Inertia.Zero()) == 0.0


@pytest.mark.parametrize("name", ARMS)
def test_every_draw_is_consistent_and_within_its_bounds(name: str) -> None:
    robot = load_arm(name)
    size = 0.4
    for seed in range(12):
        bodies = draw_link_inertias(robot, size, seed)
        assert len(bodies) == robot.model.njoints - 1
        for jid, body in enumerate(bodies, start=1):
            nominal = robot.model.inertias[jid]
            if nominal.mass == 0.0:
                assert body.isApprox(nominal)
                continue
            pseudo = np.asarray(body.toPseudoInertia().toMatrix())
            nominal_pd = np.linalg.eigvalsh(np.asarray(nominal.toPseudoInertia().toMatrix())).min() > 0
            if nominal_pd:
                assert np.linalg.eigvalsh(pseudo).min() > 0.0
                a, b, c = _principal(body)
                assert a + b > c and a + c > b and b + c > a  # triangle inequalities of the principal moments
            assert (1 - size) * nominal.mass <= body.mass <= (1 + size) * nominal.mass
            shift = np.linalg.norm(body.lever - nominal.lever)
            assert shift <= size * radius_of_gyration(nominal) * (1 + 1e-12)
            # (1 - e) I_c <= I_c' <= (1 + e) I_c in the Loewner order
            ic, ic_new = np.asarray(nominal.inertia), np.asarray(body.inertia)
            assert np.linalg.eigvalsh(ic_new - (1 - size) * ic).min() >= -1e-12 * np.abs(ic).max()
            assert np.linalg.eigvalsh((1 + size) * ic - ic_new).min() >= -1e-12 * np.abs(ic).max()


def test_the_bounds_are_reached_not_only_respected() -> None:
    """Over many draws the mass, CoM and inertia errors fill most of their range: the draw is of size e."""
    robot = load_arm("planar")
    nominal = robot.model.inertias[1]
    rng = np.random.default_rng(0)
    draws = [perturb_inertia(nominal, 0.3, rng) for _ in range(400)]
    factors = np.array([d.mass for d in draws]) / nominal.mass
    assert factors.min() < 0.72 and factors.max() > 1.28
    shifts = np.array([np.linalg.norm(d.lever - nominal.lever) for d in draws]) / radius_of_gyration(nominal)
    assert shifts.max() > 0.28
    izz = np.array([d.inertia[2, 2] for d in draws]) / nominal.inertia[2, 2]
    assert izz.min() < 0.8 and izz.max() > 1.2


def test_the_seeded_draw_is_reproducible() -> None:
    ur5 = load_arm("ur5")
    first, again, other = (
        draw_link_inertias(ur5, 0.3, 7),
        draw_link_inertias(ur5, 0.3, 7),
        draw_link_inertias(ur5, 0.3, 8),
    )
    assert inertia_parameters(first) == inertia_parameters(again) != inertia_parameters(other)
    back = inertias_from_parameters(inertia_parameters(first))
    assert all(a.isApprox(b, 1e-12) for a, b in zip(first, back, strict=True))
    np.testing.assert_allclose(
        inertia_parameters(draw_link_inertias(ur5, 0.0, 3)), inertia_parameters(ur5.model.inertias[1:]), atol=1e-12
    )


def _mass_matrix_by_rnea(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """M(q) column by column: tau = RNEA(q, 0, e_j) with gravity off (no CRBA, no armature)."""
    plain = pin.Model(model)
    plain.gravity.setZero()
    plain.armature = np.zeros(model.nv)
    data = plain.createData()
    return np.column_stack([pin.rnea(plain, data, q, np.zeros(model.nv), e) for e in np.eye(model.nv)])


@pytest.mark.parametrize("name", ARMS)
def test_the_plant_mass_matrix_is_the_perturbed_bodies_plus_the_armature(name: str) -> None:
    robot = load_arm(name)
    bodies = draw_link_inertias(robot, 0.3, 2)
    armature = np.linspace(0.02, 0.15, robot.nv)
    damping = np.linspace(0.1, 1.5, robot.nv)
    plant = perturbed_model(robot, inertias=bodies, armature=armature, damping=damping)
    reference = pin.Model(robot.model)
    for jid, body in enumerate(bodies, start=1):
        reference.inertias[jid] = body
    rng = np.random.default_rng(1)
    lower = np.clip(robot.model.lowerPositionLimit, -np.pi, np.pi)
    upper = np.clip(robot.model.upperPositionLimit, -np.pi, np.pi)
    for _ in range(3):
        q = rng.uniform(lower, upper)
        expected = _mass_matrix_by_rnea(reference, q) + np.diag(robot.model.armature + armature)
        np.testing.assert_allclose(plant.inertia(q), expected, rtol=1e-10, atol=1e-10)
        assert not np.allclose(plant.inertia(q), robot.inertia(q), rtol=1e-3)
    np.testing.assert_allclose(plant.damping, robot.damping + damping)
    # gravity follows the new masses and centres: g(q) = RNEA(q, 0, 0) on the reference
    q = pin.neutral(robot.model)
    np.testing.assert_allclose(
        plant.gravity_torque(q),
        pin.rnea(reference, reference.createData(), q, np.zeros(robot.nv), np.zeros(robot.nv)),
        atol=1e-10,
    )


def test_armature_and_damping_add_to_the_nominal() -> None:
    planar = load_arm("planar")
    once = perturbed_model(planar, armature=0.1, damping=0.4)
    twice = perturbed_model(once, armature=0.05, damping=[0.1, 0.2], friction_scale=2.0)
    np.testing.assert_allclose(twice.model.armature, [0.15, 0.15])
    np.testing.assert_allclose(twice.damping, 2.0 * (planar.damping + 0.4) + [0.1, 0.2])


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"damping": -1.0}, ParameterError, "damping"),
        ({"damping": [1.0, 2.0, 3.0]}, DimensionError, "damping"),
        ({"inertias": (pin.Inertia.Zero(),)}, DimensionError, "inertias"),
        ({"inertias": (pin.Inertia.Zero(), "body")}, ParameterError, "pin.Inertia"),
        ({"armature": -0.1}, ParameterError, "armature"),
    ],
)
def test_perturbed_model_refuses_bad_inertias_and_damping(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        perturbed_model(load_arm("planar"), **kwargs)


def test_the_draw_refuses_bad_sizes_and_seeds() -> None:
    planar = load_arm("planar")
    for size in (-0.1, 0.95, float("nan")):
        with pytest.raises(ParameterError, match="relative inertia error"):
            draw_link_inertias(planar, size, 0)
    with pytest.raises(ParameterError, match="seed"):
        draw_link_inertias(planar, 0.3, -1)
    with pytest.raises(DimensionError):
        inertias_from_parameters([(1.0, 2.0)])


def test_a_semidefinite_body_keeps_its_class() -> None:
    """A point mass (no rotational inertia): the mass and CoM errors apply, the inertia stays zero and PSD."""
    point = pin.Inertia(2.0, np.array([0.1, 0.0, 0.0]), np.zeros((3, 3)))
    rng = np.random.default_rng(5)
    for _ in range(10):
        body = perturb_inertia(point, 0.3, rng)
        assert 1.4 <= body.mass <= 2.6 and np.allclose(body.lever, point.lever)  # r_g = 0: the CoM stays
        assert np.allclose(body.inertia, 0.0)
        assert np.linalg.eigvalsh(np.asarray(body.toPseudoInertia().toMatrix())).min() >= -1e-12
    assert perturb_inertia(pin.Inertia.Zero(), 0.3, rng).isApprox(pin.Inertia.Zero())
