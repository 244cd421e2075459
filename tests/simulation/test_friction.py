"""Coulomb/Stribeck joint friction and armature in the simulated plants: stiction, dissipation, closed forms, MuJoCo."""

from __future__ import annotations

import importlib.util
import pickle

import numpy as np
import pinocchio as pin
import pytest

import pbsmc_robot as pr
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.simulation.friction import JointFriction, dry_friction_step, joint_friction
from pbsmc_robot.simulation.model_error import PerturbedModel, perturbed_model
from pbsmc_robot.simulation.mujoco_plant import MujocoPlant
from pbsmc_robot.simulation.plant import PinocchioPlant, PinocchioStepper
from pbsmc_robot.simulation.simulator import simulate

HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None
STEP = 1e-3


def one_joint(kind: str = "revolute", damping: float = 0.0) -> pr.RobotModel:
    """One joint about/along a horizontal-plane axis, gravity off: a rotor (I_zz = 0.3) or a block (m = 2 kg)."""
    model = pin.Model()
    joint = pin.JointModelRZ() if kind == "revolute" else pin.JointModelPX()
    jid = model.addJoint(0, joint, pin.SE3.Identity(), "joint")
    inertia = pin.Inertia(0.5, np.array([0.2, 0.0, 0.0]), np.diag([0.01, 0.01, 0.28]))
    model.appendBodyToJoint(
        jid, inertia if kind == "revolute" else pin.Inertia.FromSphere(2.0, 0.05), pin.SE3.Identity()
    )
    model.lowerPositionLimit[:] = -10.0
    model.upperPositionLimit[:] = 10.0
    model.effortLimit[:] = 100.0
    model.damping[:] = damping
    model.gravity.setZero()
    return pr.RobotModel.from_pinocchio(model)


def steps(
    plant: PinocchioStepper, q: np.ndarray, v: np.ndarray, tau: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """``n + 1`` states ``(q, v)`` of single plant steps under the held torque."""
    qs, vs = [q], [v]
    for _ in range(n):
        q, v = plant.advance(0.0, q, v, tau, 1)
        qs.append(q)
        vs.append(v)
    return np.array(qs), np.array(vs)


# ------------------------------------------------------------------ (a) stiction and breakaway
def test_a_torque_below_breakaway_holds_the_joint_exactly_at_rest() -> None:
    """|tau| < F_s: v == 0 exactly at every step (no chattering, no sign flips), q never moves."""
    arm = perturbed_model(one_joint(damping=0.2), coulomb=1.0, stribeck=1.5, stribeck_velocity=0.05)
    plant = PinocchioStepper(arm, STEP)
    for tau in (1.49, -1.49, 0.0):
        qs, vs = steps(plant, arm.neutral(), np.zeros(1), np.array([tau]), 2000)
        assert np.all(vs == 0.0) and np.all(qs == arm.neutral())


def test_a_planar_arm_inside_its_friction_cones_stays_at_rest(planar: pr.RobotModel) -> None:
    """Coupled inertia, mixed signs: every |tau_i| < F_s,i keeps both joints at exactly zero velocity."""
    arm = perturbed_model(planar, coulomb=[1.0, 0.5], stribeck=[1.2, 0.6], armature=[0.05, 0.02])
    plant = PinocchioStepper(arm, STEP)
    q0 = planar.configuration_from_tangent(np.array([0.3, -0.8]))
    qs, vs = steps(plant, q0, np.zeros(2), np.array([1.19, -0.59]), 1000)
    assert np.all(vs == 0.0) and np.all(qs == q0)


def test_a_torque_above_breakaway_accelerates_at_the_coulomb_rate_once_moving() -> None:
    """|tau| > F_s breaks away; then (M + h b)(v+ - v) = h (tau - F(v) sign v - b v), F -> F_c beyond v_s."""
    b, fc, fs, vs_ = 0.2, 1.0, 1.5, 0.05
    arm = perturbed_model(one_joint(damping=b), coulomb=fc, stribeck=fs, stribeck_velocity=vs_, armature=0.1)
    plant = PinocchioStepper(arm, STEP)
    m_eff = float(plant.inertia(arm.neutral())[0, 0])
    assert m_eff == pytest.approx(0.28 + 0.5 * 0.2**2 + 0.1, rel=1e-12)  # I_zz + m r^2 + armature
    tau = 1.6
    _, vs = steps(plant, arm.neutral(), np.zeros(1), np.array([tau]), 1500)
    v = vs[:, 0]
    assert v[1] == pytest.approx(STEP * (tau - fs) / (m_eff + STEP * b), rel=1e-12)  # breakaway at F_s
    assert np.all(np.diff(v) > 0.0)
    moving = v[:-1] > 10 * vs_
    assert moving.sum() > 1000
    accel = np.diff(v)[moving] / STEP
    expected = (tau - fc - b * v[:-1][moving]) / (m_eff + STEP * b)
    np.testing.assert_allclose(accel, expected, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------ (b) friction only dissipates
@pytest.mark.parametrize("integrator", ["semi-implicit", "explicit"])
def test_coulomb_friction_never_adds_energy(planar: pr.RobotModel, integrator: str) -> None:
    """Unforced, undamped (b = 0) horizontal arm with Coulomb friction: 1/2 v'Mv non-increasing each step, to rest."""
    arm = perturbed_model(planar, friction_scale=0.0, coulomb=[1.5, 0.8], armature=[0.01, 0.01])
    plant = PinocchioStepper(arm, STEP, integrator)
    qs, vs = steps(plant, planar.neutral(), np.array([2.0, -3.0]), np.zeros(2), 3000)
    energy = np.array([0.5 * v @ plant.inertia(q) @ v for q, v in zip(qs, vs, strict=True)])
    assert np.all(np.diff(energy) <= 1e-15 * energy[0])
    assert energy[-1] == 0.0 and energy[0] > 1.0


def test_the_friction_step_is_the_convex_minimiser(rng: np.random.Generator) -> None:
    """dry_friction_step against its optimality conditions on random SPD problems (sliding signs, sticking cones)."""
    for _ in range(200):
        n = int(rng.integers(2, 7))
        root = rng.standard_normal((n, n))
        A = root @ root.T + 0.1 * np.eye(n)
        v_free = rng.standard_normal(n)
        c = rng.uniform(0.0, 1.5, n)
        w = dry_friction_step(v_free, A, c, rng.standard_normal(n))
        g = A @ (w - v_free)
        slide = w != 0.0
        np.testing.assert_allclose(g[slide], -c[slide] * np.sign(w[slide]), atol=1e-10)
        assert np.all(np.abs(g[~slide]) <= c[~slide] + 1e-10)
        assert 0.5 * w @ A @ w <= 0.5 * v_free @ A @ v_free + 1e-12  # never more kinetic energy than free


# ------------------------------------------------------------------ (c) sliding block closed form
def test_a_sliding_block_follows_the_closed_form() -> None:
    """Prismatic block, b = 0, constant tau > F_c = F_s: v(t) = (tau - F_c) t / m, x(t) by the Euler sum."""
    block = perturbed_model(one_joint("prismatic"), coulomb=3.0)
    mass, tau = 2.0, 5.0
    plant = PinocchioStepper(block, STEP)
    qs, vs = steps(plant, block.neutral(), np.zeros(1), np.array([tau]), 1000)
    t = STEP * np.arange(1001)
    np.testing.assert_allclose(vs[:, 0], (tau - 3.0) * t / mass, rtol=1e-12, atol=1e-15)
    k = np.arange(1001)
    np.testing.assert_allclose(qs[:, 0], (tau - 3.0) / mass * STEP**2 * k * (k + 1) / 2, rtol=1e-12, atol=1e-15)
    _, still = steps(plant, block.neutral(), np.zeros(1), np.array([2.999]), 200)
    assert np.all(still == 0.0)


# ------------------------------------------------------------------ (d) armature
def test_the_plant_inertia_is_crba_plus_the_armature(planar: pr.RobotModel, rng: np.random.Generator) -> None:
    """Pinocchio's crba/aba/rnea add model.armature; the plant's M is the nominal crba + diag(armature)."""
    armature = np.array([0.3, 0.07])
    arm = perturbed_model(planar, armature=armature)
    plant = PinocchioStepper(arm, STEP)
    np.testing.assert_array_equal(planar.model.armature, np.zeros(2))  # the controller's model keeps none
    for _ in range(5):
        q, v = planar.random_configuration(rng), rng.standard_normal(2)
        nominal = planar.inertia(q)
        np.testing.assert_allclose(plant.inertia(q), nominal + np.diag(armature), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(plant.momentum(q, v), (nominal + np.diag(armature)) @ v, rtol=1e-13, atol=1e-14)
        tau = rng.standard_normal(2)
        acc = pin.aba(arm.model, arm.model.createData(), q, v, tau)
        rhs = tau - pin.nonLinearEffects(planar.model, planar.model.createData(), q, v)
        np.testing.assert_allclose((nominal + np.diag(armature)) @ acc, rhs, atol=1e-12)


# ------------------------------------------------------------------ (e) validation and plumbing
@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"coulomb": -0.1}, ParameterError, "coulomb must be finite and >= 0"),
        ({"coulomb": [1.0, np.nan]}, ParameterError, "coulomb must be finite"),
        ({"coulomb": [1.0, 1.0, 1.0]}, DimensionError, "coulomb must have shape (2,)"),
        ({"coulomb": 1.0, "stribeck": 0.5}, ParameterError, "must be >= coulomb"),
        ({"stribeck": -1.0}, ParameterError, "stribeck must be finite and >= 0"),
        ({"coulomb": 1.0, "stribeck_velocity": 0.0}, ParameterError, "stribeck_velocity must be finite and > 0"),
        ({"armature": -0.01}, ParameterError, "armature must be finite and >= 0"),
        ({"armature": np.ones((2, 2))}, DimensionError, "armature must have shape (2,)"),
    ],
)
def test_perturbed_model_refuses_bad_friction_and_armature(
    planar: pr.RobotModel, kwargs: dict, error: type[Exception], words: str
) -> None:
    with pytest.raises(error, match=__import__("re").escape(words)):
        perturbed_model(planar, **kwargs)


def test_joint_friction_validates_itself() -> None:
    with pytest.raises(ParameterError, match="static"):
        JointFriction(np.ones(2), np.zeros(2), np.ones(2))
    with pytest.raises(DimensionError, match="static"):
        JointFriction(np.ones(2), np.ones(3), np.ones(2))
    with pytest.raises(ParameterError, match="Stribeck velocity"):
        JointFriction(np.ones(2), np.ones(2), -np.ones(2))


def test_the_copy_carries_its_friction_through_pickle_and_the_nominal_is_untouched(planar: pr.RobotModel) -> None:
    arm = perturbed_model(planar, coulomb=[1.0, 0.5], stribeck=[1.5, 0.5], armature=0.1)
    assert isinstance(arm, PerturbedModel) and isinstance(arm, pr.RobotModel)
    friction = joint_friction(arm)
    assert friction is not None and friction.has_stribeck
    np.testing.assert_array_equal(arm.model.friction, [1.0, 0.5])
    np.testing.assert_array_equal(arm.model.armature, [0.1, 0.1])
    back = pickle.loads(pickle.dumps(arm))
    restored = joint_friction(back)
    assert restored is not None
    np.testing.assert_array_equal(restored.static, [1.5, 0.5])
    np.testing.assert_array_equal(back.model.armature, [0.1, 0.1])
    np.testing.assert_array_equal(planar.model.friction, [0.0, 0.0])
    assert joint_friction(planar) is None and joint_friction(perturbed_model(planar, payload=1.0)) is None


def test_the_scipy_integrator_refuses_dry_friction(planar: pr.RobotModel) -> None:
    arm = perturbed_model(planar, coulomb=0.5)
    with pytest.raises(ParameterError, match="'scipy' integrator cannot integrate dry"):
        PinocchioPlant(arm, integrator="scipy")
    with pytest.raises(ParameterError, match="'scipy' integrator cannot integrate dry"):
        PinocchioStepper(arm, STEP, "scipy")
    PinocchioPlant(perturbed_model(planar, coulomb=0.0), integrator="scipy")  # zero friction: nothing to refuse


class ConstantTorque:
    """A 'controller' that applies a fixed torque: isolates the plant."""

    def __init__(self, robot: pr.RobotModel, tau: list[float], period: float = 1e-3) -> None:
        self.robot = robot
        self.tau = np.asarray(tau, dtype=float)
        self.period = period

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.tau.copy()


def test_simulate_holds_a_sticking_arm_and_zero_friction_is_bit_identical(planar: pr.RobotModel) -> None:
    """Through simulate: a torque inside the cones gives v == 0 throughout; coulomb=0 changes nothing."""
    held = simulate(
        ConstantTorque(planar, [0.3, -0.2]), 0.2, plant=PinocchioPlant(perturbed_model(planar, coulomb=[0.5, 0.3]))
    )
    assert held.status == "ok" and np.all(np.asarray(held.v) == 0.0)
    plain = simulate(ConstantTorque(planar, [0.3, -0.2]), 0.2, plant=PinocchioPlant(perturbed_model(planar)))
    zero = simulate(
        ConstantTorque(planar, [0.3, -0.2]), 0.2, plant=PinocchioPlant(perturbed_model(planar, coulomb=0.0))
    )
    for name in ("q", "v", "p", "tau"):
        assert np.asarray(getattr(plain, name)).tobytes() == np.asarray(getattr(zero, name)).tobytes(), name
    assert np.any(np.asarray(plain.v) != 0.0)


def test_a_matched_disturbance_counts_against_the_friction_cone(planar: pr.RobotModel) -> None:
    """tau + d_m inside the cone sticks; pushed outside by d_m, the arm slides (the disturbed step is projected too)."""
    plant = perturbed_model(planar, coulomb=[0.5, 0.3])
    inside = simulate(ConstantTorque(planar, [0.3, 0.1]), 0.1, plant=PinocchioPlant(plant), disturbances=Disturbances(matched=lambda t, q, p: np.array([0.15, -0.35])))  # fmt: skip
    assert np.all(np.asarray(inside.v) == 0.0)
    outside = simulate(ConstantTorque(planar, [0.3, 0.1]), 0.1, plant=PinocchioPlant(plant), disturbances=Disturbances(matched=lambda t, q, p: np.array([0.25, 0.0])))  # fmt: skip
    v = np.asarray(outside.v)
    assert np.all(v[1:, 0] > 0.0)


# ------------------------------------------------------------------ (f) MuJoCo's friction loss
def _profile(t: float) -> np.ndarray:
    """Push, hold inside the friction cones (the arm decelerates and sticks), break away the other way."""
    if t < 0.3:
        return np.array([3.0, -1.5])
    if t < 1.2:
        return np.array([0.3, 0.15])
    return np.array([-2.5, 1.2])


def _run(stepper: object, arm: pr.RobotModel) -> tuple[np.ndarray, np.ndarray]:
    q, v, t = arm.neutral(), np.zeros(arm.nv), 0.0
    qs, vs = [q], [v]
    for _ in range(1500):
        q, v = stepper.advance(t, q, v, _profile(t), 5)  # type: ignore[attr-defined]
        t += 1e-3
        qs.append(q)
        vs.append(v)
    return np.array(qs), np.array(vs)


@pytest.mark.skipif(not HAS_MUJOCO, reason='MuJoCo is not installed: pip install ".[mujoco]"')
def test_mujoco_friction_loss_agrees_with_the_library_plant(planar: pr.RobotModel) -> None:
    """Same Coulomb friction and armature, 5 kHz, push / hold / breakaway: trajectories agree to 5e-4 rad.

    Measured: max |dq| 3.4e-4 rad over 1.5 s (q spans 0.6 rad), 1e-15 while both slide; in the hold the
    library's arm is at exactly v = 0 from t = 0.959 s, MuJoCo's soft friction loss creeps 1.0e-5 rad.
    """
    from pbsmc_robot.simulation.mujoco_plant import MujocoStepper

    arm = perturbed_model(planar, coulomb=[1.0, 0.5], armature=[0.05, 0.02])
    stepper = MujocoStepper(arm, 2e-4, source=planar)
    m = stepper.model
    np.testing.assert_array_equal(m.dof_frictionloss, [1.0, 0.5])
    np.testing.assert_array_equal(m.dof_armature, [0.05, 0.02])
    assert m.opt.noslip_iterations >= 10
    qp, vp = _run(PinocchioStepper(arm, 2e-4), planar)
    qm, vm = _run(stepper, planar)
    assert np.max(np.abs(qp - qm)) < 5e-4
    assert np.max(np.abs(qp[:301] - qm[:301])) < 1e-12  # both sliding: the friction loss sits on its bound
    stuck = np.all(vp == 0.0, axis=1)
    first = 300 + int(np.argmax(stuck[300:]))
    assert 900 < first < 1100 and np.all(stuck[first:1201])
    assert np.max(np.abs(qm[1200] - qm[first])) < 1e-4  # MuJoCo's creep while the library's arm sticks


@pytest.mark.skipif(not HAS_MUJOCO, reason='MuJoCo is not installed: pip install ".[mujoco]"')
def test_mujoco_refuses_stribeck_friction(planar: pr.RobotModel) -> None:

    arm = perturbed_model(planar, coulomb=1.0, stribeck=1.5)
    with pytest.raises(ParameterError, match="no Stribeck bump"):
        MujocoPlant(arm, source=planar)
    with pytest.raises(ParameterError, match="no Stribeck bump"):
        simulate(ConstantTorque(planar, [0.0, 0.0]), 0.01, plant=MujocoPlant(arm, source=planar))
