"""Model layer against independent routes: the paper's closed forms, finite differences,
Pinocchio identities, and every error path."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_FINGERS, PLANAR_URDF, load_arm

from pbsmc_robot import RobotModel
from pbsmc_robot.exceptions import (
    DimensionError,
    ModelError,
    NonFiniteError,
    ParameterError,
    SingularInertiaError,
    UnsupportedModelError,
)
from pbsmc_robot.transform import MomentumTransform

FACTORS = ("cholesky", "symmetric")
M1, M2, M3 = 4.0 / 3.0, 1.0 / 3.0, 0.5  # Section 6, Table 1


def paper_inertia(q2: float) -> np.ndarray:
    c = np.cos(q2)
    return np.array([[M1 + M2 + 2 * M3 * c, M2 + M3 * c], [M2 + M3 * c, M2]])


def paper_factor(q2: float) -> np.ndarray:
    c = np.cos(q2)
    root = np.sqrt(M1 * M2 - M3**2 * c**2)
    return np.array([[np.sqrt(M2) / root, 0.0], [-(M2 + M3 * c) / (np.sqrt(M2) * root), 1.0 / np.sqrt(M2)]])


def random_state(robot: RobotModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return robot.random_configuration(rng), rng.normal(size=robot.nv)


# --------------------------------------------------------------- closed forms (planar)
def test_planar_inertia_and_factor_match_the_paper(planar: RobotModel, rng: np.random.Generator) -> None:
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        np.testing.assert_allclose(planar.inertia(q), paper_inertia(q[1]), atol=1e-12, rtol=0)
        np.testing.assert_allclose(
            MomentumTransform(planar, "cholesky").factor_at(q).T, paper_factor(q[1]), atol=1e-12, rtol=0
        )


def test_planar_arm_has_paper_damping_and_no_gravity(planar: RobotModel, rng: np.random.Generator) -> None:
    np.testing.assert_array_equal(planar.damping, [0.5, 0.5])
    np.testing.assert_allclose(planar.gravity_torque(rng.uniform(-3, 3, 2)), 0.0, atol=1e-14)


# ------------------------------------------------------------ factor identities (all)
@pytest.mark.parametrize("factor", FACTORS)
def test_factor_inverts_the_inertia(arm: RobotModel, factor: str, rng: np.random.Generator) -> None:
    for _ in range(5):
        q = arm.random_configuration(rng)
        M = arm.inertia(q)
        T = MomentumTransform(arm, factor).factor_at(q).T
        R = MomentumTransform(arm, factor).factor_at(q).T_inv
        np.testing.assert_allclose(T @ T.T @ M, np.eye(arm.nv), atol=1e-9)
        np.testing.assert_allclose(R @ T, np.eye(arm.nv), atol=1e-9)
        np.testing.assert_allclose(R.T @ R, M, atol=1e-10 * np.abs(M).max())
        if factor == "cholesky":
            np.testing.assert_array_equal(np.triu(T, 1), 0.0)
            np.testing.assert_allclose(T, np.linalg.cholesky(np.linalg.inv(M)), rtol=1e-7, atol=1e-9 * np.abs(T).max())
        else:
            np.testing.assert_allclose(T, T.T, atol=1e-12 * np.abs(T).max())
            w, V = np.linalg.eigh(M)
            np.testing.assert_allclose(T, V @ np.diag(w**-0.5) @ V.T, rtol=1e-8, atol=1e-9 * np.abs(T).max())


def test_momentum_transform_round_trip(arm: RobotModel, rng: np.random.Generator) -> None:
    q, v = random_state(arm, rng)
    p = arm.momentum_from_velocity(q, v)
    np.testing.assert_allclose(arm.velocity_from_momentum(q, p), v, rtol=1e-9, atol=1e-12)
    for factor in FACTORS:
        eta = MomentumTransform(arm, factor).eta(q, p)
        np.testing.assert_allclose(eta @ eta, v @ p, rtol=1e-9)  # H0 = |eta|^2 / 2 = p^T M^-1 p / 2
        np.testing.assert_allclose(MomentumTransform(arm, factor).momentum(q, eta), p, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(MomentumTransform(arm, factor).factor_at(q).T @ eta, v, rtol=1e-8, atol=1e-10)


def test_coriolis_identities(arm: RobotModel, rng: np.random.Generator) -> None:
    q, v = random_state(arm, rng)
    C = arm.coriolis(q, v)
    nle = pin.rnea(arm.model, arm.data, q, v, np.zeros(arm.nv))
    np.testing.assert_allclose(C @ v, nle - arm.gravity_torque(q), atol=1e-9)
    h = 1e-6
    Mdot = (arm.inertia(arm.integrate(q, h * v)) - arm.inertia(arm.integrate(q, -h * v))) / (2 * h)
    np.testing.assert_allclose(C + C.T, Mdot, atol=1e-6 * max(1.0, np.abs(Mdot).max()))


# ---------------------------------------------------------- rates: finite differences
@pytest.mark.parametrize("factor", FACTORS)
def test_factor_rate_matches_finite_differences(arm: RobotModel, factor: str, rng: np.random.Generator) -> None:
    for _ in range(3):
        q, v = random_state(arm, rng)
        h = 1e-6
        fd = (
            MomentumTransform(arm, factor).factor_at(arm.integrate(q, h * v)).T
            - MomentumTransform(arm, factor).factor_at(arm.integrate(q, -h * v)).T
        ) / (2 * h)
        Tdot = MomentumTransform(arm, factor).rate(q, v)
        assert np.abs(Tdot - fd).max() <= 1e-5 * max(1.0, np.abs(fd).max())


@pytest.mark.parametrize("factor", FACTORS)
def test_eta_damping_definition_and_symmetric_part(arm: RobotModel, factor: str, rng: np.random.Generator) -> None:
    q, v = random_state(arm, rng)
    T = MomentumTransform(arm, factor).factor_at(q).T
    eta = np.linalg.solve(T, v)
    D = MomentumTransform(arm, factor).damping(q, eta)
    D0 = arm.damping_matrix
    np.testing.assert_allclose(D + D.T, 2 * T.T @ D0 @ T, atol=1e-9 * max(1.0, np.abs(D).max()))
    # Definition from Square_PH_sys: D = T^T D0 T - T^T C^T T - Tdot^T T^-T, Tdot by finite differences.
    h = 1e-6
    Tdot = (
        MomentumTransform(arm, factor).factor_at(arm.integrate(q, h * v)).T
        - MomentumTransform(arm, factor).factor_at(arm.integrate(q, -h * v)).T
    ) / (2 * h)
    C = arm.coriolis(q, v)
    expected = T.T @ D0 @ T - T.T @ C.T @ T - Tdot.T @ np.linalg.inv(T).T
    np.testing.assert_allclose(D, expected, atol=1e-5 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("factor", FACTORS)
def test_eta_dynamics_along_the_plant(arm: RobotModel, factor: str, rng: np.random.Generator) -> None:
    """Square_PH_sys: eta_dot = -D eta + T^T (tau - g) along Pinocchio's ABA, with the URDF damping."""
    q, v = random_state(arm, rng)
    tau = rng.normal(size=arm.nv)
    h = 1e-6

    def eta_at(s: float) -> np.ndarray:
        a = pin.aba(arm.model, arm.data, q, v, tau - arm.damping * v)
        qs, vs = arm.integrate(q, s * v + 0.5 * s * s * a), v + s * a
        return MomentumTransform(arm, factor).eta(qs, arm.momentum_from_velocity(qs, vs))

    fd = (eta_at(h) - eta_at(-h)) / (2 * h)
    T = MomentumTransform(arm, factor).factor_at(q).T
    eta = np.linalg.solve(T, v)
    D = MomentumTransform(arm, factor).damping(q, eta)
    expected = -D @ eta + T.T @ (tau - arm.gravity_torque(q))
    np.testing.assert_allclose(fd, expected, atol=1e-5 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("factor", FACTORS)
def test_error_term_is_rate_times_desired_velocity(arm: RobotModel, factor: str, rng: np.random.Generator) -> None:
    """(d eta_d / dq) T eta = Z eta_d with eta_d(q) = T(q)^-1 qd_d (Feedback_Org2Err)."""
    q, v = random_state(arm, rng)
    qd_d = rng.normal(size=arm.nv)
    h = 1e-6
    fd = (
        MomentumTransform(arm, factor).factor_at(arm.integrate(q, h * v)).T_inv @ qd_d
        - MomentumTransform(arm, factor).factor_at(arm.integrate(q, -h * v)).T_inv @ qd_d
    ) / (2 * h)
    terms = MomentumTransform(arm, factor).state(q, v, qd_d)
    np.testing.assert_allclose(terms.Z @ terms.eta_d, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))


# ------------------------------------------------------------------- loading & locking
def test_locked_fingers_and_example_robot_data() -> None:
    panda = load_arm("panda")
    assert (panda.nq, panda.nv) == (7, 7)
    assert "panda_finger_joint1" not in panda.joint_names
    assert [(lock.name, lock.reason) for lock in panda.locked_joints] == [(j, "requested") for j in PANDA_FINGERS]
    kinova = load_arm("kinova")
    assert (kinova.nq, kinova.nv) == (9, 6) and not kinova.is_euclidean


def test_from_pinocchio_copies_and_gravity_switch(rng: np.random.Generator) -> None:
    model = pin.buildModelFromUrdf(str(PLANAR_URDF))
    robot = RobotModel.from_pinocchio(model, gravity=False)
    assert robot.model is not model
    ur5 = RobotModel.from_example_robot_data("ur5", gravity=False)
    np.testing.assert_allclose(ur5.gravity_torque(ur5.random_configuration(rng)), 0.0, atol=1e-12)
    assert np.abs(load_arm("ur5").gravity_torque(ur5.random_configuration(rng))).max() > 1.0


def test_missing_and_unparseable_urdf(tmp_path) -> None:
    with pytest.raises(ModelError, match="not found"):
        RobotModel.from_urdf(tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ModelError, match=r"could not parse URDF .*bad\.urdf': unclosed token: line 1, column 31"):
        RobotModel.from_urdf(bad)


def test_unknown_joint_and_robot() -> None:
    with pytest.raises(ModelError, match="cannot lock unknown joint 'nope'"):
        RobotModel.from_urdf(PLANAR_URDF, locked_joints=["nope"])
    with pytest.raises(ModelError, match="unknown example-robot-data robot"):
        RobotModel.from_example_robot_data("no_such_robot_xyz")


def test_floating_base_is_refused() -> None:
    with pytest.raises(UnsupportedModelError, match="floating base"):
        RobotModel.from_example_robot_data("solo12")


def test_multi_dof_joint_is_refused() -> None:
    model = pin.Model()
    inertia = pin.Inertia.FromSphere(1.0, 0.1)
    jid = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    with pytest.raises(UnsupportedModelError, match="ball.*3 degrees of freedom"):
        RobotModel.from_pinocchio(model)


def test_active_mimic_joint_is_refused() -> None:
    with pytest.raises(UnsupportedModelError, match=r"panda_finger_joint2 \(mimic of panda_finger_joint1\)"):
        RobotModel.from_example_robot_data("panda")


def test_zero_mass_chain_is_refused(tmp_path) -> None:
    text = PLANAR_URDF.read_text()
    start = text.index('<link name="link2">')
    end = text.index("</link>", start) + len("</link>")
    massless = text[:start] + '<link name="link2"/>' + text[end:]
    path = tmp_path / "massless.urdf"
    path.write_text(massless)
    with pytest.raises(SingularInertiaError, match="singular"):
        RobotModel.from_urdf(path)


def test_bad_inputs_to_model_queries(planar: RobotModel) -> None:
    with pytest.raises(DimensionError, match=r"q must have shape \(2,\), got \(3,\)"):
        planar.inertia(np.zeros(3))
    with pytest.raises(NonFiniteError, match="q must be finite"):
        planar.inertia(np.array([0.0, np.nan]))
    with pytest.raises(ParameterError, match="factor must be one of"):
        MomentumTransform(planar, "qr")
    with pytest.raises(ModelError, match="expected a pinocchio.Model"):
        RobotModel.from_pinocchio("ur5")


def test_tangent_bounds_cover_continuous_joints() -> None:
    kinova = load_arm("kinova")
    lo, hi = kinova.tangent_bounds()
    assert lo.shape == hi.shape == (6,)
    continuous = [
        kinova.model.joints[j].idx_v for j in range(1, kinova.model.njoints) if kinova.model.joints[j].nq == 2
    ]
    assert continuous and np.all(lo[continuous] == -np.pi) and np.all(hi[continuous] == np.pi)


def test_pickle_round_trip_keeps_the_dynamics(rng: np.random.Generator) -> None:
    import pickle

    robot = load_arm("panda")
    copy = pickle.loads(pickle.dumps(robot))
    q, v = random_state(robot, rng)
    np.testing.assert_allclose(copy.inertia(q), robot.inertia(q), atol=1e-14)
    np.testing.assert_allclose(copy.coriolis(q, v), robot.coriolis(q, v), atol=1e-14)
    np.testing.assert_allclose(copy.gravity_torque(q), robot.gravity_torque(q), atol=1e-14)
    assert copy.name == robot.name and copy.data is not robot.data
    assert copy.locked_joints == robot.locked_joints
