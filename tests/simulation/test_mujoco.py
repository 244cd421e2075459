"""MuJoCo as a second plant engine: its dynamics against Pinocchio's, closed loops on both, check-model.

Skipped with its reason when MuJoCo (the ``mujoco`` extra) cannot be imported.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from conftest import PANDA_FINGERS, PLANAR_URDF, load_arm
from numpy.typing import ArrayLike

import pbsmc_robot as pr
from pbsmc_apps import cli
from pbsmc_apps.exit_codes import exit_code
from pbsmc_apps.studies.simulation_options import plant_and_measurement
from pbsmc_robot.bundled import PAPER_GAINS
from pbsmc_robot.exceptions import ModelError, ParameterError, UnsupportedModelError
from pbsmc_robot.mujoco_model import MujocoOptions
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.mujoco_plant import MujocoPlant
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.simulator import simulate

mujoco = pytest.importorskip("mujoco", minversion="4", reason='MuJoCo >= 4 is not installed: pip install ".[mujoco]"')

from pbsmc_robot.discretization import ExplicitStep, ImplicitStep  # noqa: E402
from pbsmc_robot.mujoco_model import (  # noqa: E402
    DEFAULT_TOLERANCE,
    build_mujoco_model,
    compare_dynamics,
)

ARMS = ("planar", "ur5", "panda", "kinova", "z1")


class ConstantTorque:
    """A 'controller' that applies a fixed torque: isolates the plant."""

    def __init__(self, robot: pr.RobotModel, tau: ArrayLike, period: float = 1e-3) -> None:
        self.robot = robot
        self.tau = np.asarray(tau, dtype=float)
        self.period = period

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.tau.copy()


def _tangent_gap(robot: pr.RobotModel, a: np.ndarray, b: np.ndarray) -> float:
    """Largest joint difference between two runs' configurations, rad (tangent: continuous joints unwrapped)."""
    n = min(len(a), len(b))
    return max(float(np.max(np.abs(robot.difference(a[k], b[k])))) for k in range(n))


# ------------------------------------------------------------------ dynamics
@pytest.mark.parametrize("name", ARMS)
def test_mujoco_dynamics_match_pinocchio(name: str) -> None:
    """M and C(q, v) v + g(q) to 1e-9 relative at seeded random states; damping, friction, armature, gravity equal."""
    robot = load_arm(name)
    comparison = compare_dynamics(robot, samples=25, seed=1)
    assert comparison.passed, comparison.summary()
    assert comparison.inertia_error <= 1e-9 and comparison.bias_error <= 1e-9
    assert comparison.tolerance == DEFAULT_TOLERANCE and comparison.samples == 25
    assert comparison.summary().startswith("PASS")
    params = dict(comparison.parameters)
    np.testing.assert_array_equal(params["damping"], robot.damping)
    np.testing.assert_array_equal(params["friction loss"], robot.model.friction)
    np.testing.assert_array_equal(params["armature"], robot.model.armature)
    np.testing.assert_array_equal(params["gravity"], robot.model.gravity.linear)
    built = build_mujoco_model(robot)
    m = built.model
    # Constraints are off by default: the plant is M v_dot + n + D0 v = tau on both engines.
    assert m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    assert m.opt.integrator == int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    assert m.nv == robot.nv and m.neq == 0 and m.ngeom == 0  # visuals and collisions stripped
    assert [m.joint(int(i)).name for i in built.joint_ids] == robot.joint_names


def test_locked_joints_are_fixed_at_the_reference_configuration() -> None:
    """The Panda's fingers are frozen at example-robot-data's q0 (finger 1 at 1 mm), as in Pinocchio's reduced model."""
    panda = load_arm("panda")
    source = panda.urdf_source
    assert source is not None and tuple(source.reference) == PANDA_FINGERS
    assert source.reference["panda_finger_joint1"] == (pytest.approx(0.001),)
    built = build_mujoco_model(panda)
    assert any("panda_finger_joint1 = 0.001 m" in note for note in built.notes)
    assert any("mimic" in note for note in built.notes)
    # Locked at 0 instead, the hand's inertia moves by 1 mm and MuJoCo no longer matches to 1e-9.
    zero = dataclasses.replace(source, locked_positions=tuple((name, (0.0,)) for name, _ in source.locked_positions))
    moved = pr.RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
    moved.urdf_source = zero
    comparison = compare_dynamics(moved, samples=5)
    assert not comparison.passed and 1e-9 < comparison.inertia_error < 1e-3


def test_continuous_joints_map_by_name() -> None:
    """Kinova: Pinocchio (cos, sin) is MuJoCo's hinge angle atan2(sin, cos); the maps are inverse."""
    kinova = load_arm("kinova")
    built = build_mujoco_model(kinova)
    assert kinova.nq == 9 and kinova.nv == 6 and built.model.nq == 6
    rng = np.random.default_rng(3)
    for _ in range(5):
        dq = rng.uniform(-4.0, 4.0, kinova.nv)  # beyond pi: the angle wraps, the configuration does not
        q = kinova.configuration_from_tangent(dq)
        qpos = built.qpos(q)
        np.testing.assert_allclose(built.configuration(qpos), q, atol=1e-15)
        for jid in range(1, kinova.model.njoints):
            joint = kinova.model.joints[jid]
            if joint.nq == 2:
                angle = qpos[built.model.jnt_qposadr[built.joint_ids[joint.idx_v]]]
                assert angle == pytest.approx(np.arctan2(q[joint.idx_q + 1], q[joint.idx_q]))
        v = rng.standard_normal(kinova.nv)
        np.testing.assert_array_equal(built.velocity(built.qvel(v)), v)


# ------------------------------------------------------------------ closed loops
def _panda_loop() -> tuple[pr.RobotModel, np.ndarray, Callable[[], pr.PBSMCController]]:
    panda = load_arm("panda")
    q_c = panda.configuration_from_tangent(np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]))
    traj = pr.SinusoidTrajectory(q_c, 0.2 * np.ones(panda.nv), 1.0, robot=panda)

    def controller() -> pr.PBSMCController:
        return pr.PBSMCController(
            panda, traj, pr.LinearSurface(5.0, n=panda.nv), pr.NormPotential(5.0, 1.3, 2.0),
            discretization=ImplicitStep(period=1e-3),
            factor="symmetric",
        )  # fmt: skip

    return panda, panda.integrate(q_c, 0.05 * np.ones(panda.nv)), controller


def test_closed_loop_agrees_on_both_engines() -> None:
    """1 kHz implicit PBSMC on a 5 kHz plant, 1 s: implicitfast is the semi-implicit scheme (1e-6 rad);
    RK4 is the exact flow (the adaptive solver's, 1e-7 rad), so it differs from both Euler runs by their own error."""
    panda, q0, controller = _panda_loop()
    pin_run = simulate(controller(), 1.0, q0=q0)
    fast = simulate(controller(), 1.0, q0=q0, plant=MujocoPlant(panda))
    rk4 = simulate(controller(), 1.0, q0=q0, plant=MujocoPlant(panda, integrator="rk4"))
    exact = simulate(controller(), 1.0, q0=q0, plant=PinocchioPlant(panda, integrator="scipy"))
    for res in (pin_run, fast, rk4, exact):
        assert res.ok and res.t.size == 1001
    assert fast.integrator == "mujoco:implicitfast" and rk4.integrator == "mujoco:rk4"
    assert fast.plant_rate == rk4.plant_rate == 5000.0
    assert _tangent_gap(panda, pin_run.q, fast.q) <= 1e-6
    np.testing.assert_allclose(fast.tau, pin_run.tau, atol=1e-6)
    np.testing.assert_allclose(fast.p, pin_run.p, atol=1e-6)
    assert _tangent_gap(panda, exact.q, rk4.q) <= 1e-7
    euler_error = _tangent_gap(panda, exact.q, pin_run.q)
    assert 1e-6 < euler_error < 1e-3
    assert 0.9 * euler_error <= _tangent_gap(panda, pin_run.q, rk4.q) <= 1.1 * euler_error
    # Metrics and verdicts are computed the same way on both engines.
    np.testing.assert_allclose(
        fast.metrics.tracking_max_error, pin_run.metrics.tracking_max_error, rtol=1e-6, atol=1e-9
    )
    assert fast.verdict is not None and pin_run.verdict is not None
    assert fast.verdict.passed == pin_run.verdict.passed


def test_model_error_is_carried_to_mujoco() -> None:
    """A perturbed plant has no URDF: MuJoCo takes the nominal's and the plant's inertias, damping by name."""
    ur5 = load_arm("ur5")
    plant = perturbed_model(ur5, payload=1.5, mass_scale=1.2, friction_scale=2.0)
    plant.model.damping = np.full(ur5.nv, 0.4)  # the UR5's URDF has none: give the plant some
    plant.damping = plant.model.damping.copy()
    plant.model.armature = np.full(ur5.nv, 0.01)
    assert plant.urdf_source is None
    comparison = compare_dynamics(ur5, samples=10, dynamics=plant)
    assert comparison.passed, comparison.summary()
    built = build_mujoco_model(ur5, dynamics=plant)
    assert {"damping"} <= set(built.overlaid) and any(o.startswith("inertia of") for o in built.overlaid)
    np.testing.assert_array_equal(built.model.dof_armature[built.dof], plant.model.armature)
    # Without the overlay the nominal URDF would be simulated: far from the plant.
    nominal = compare_dynamics(ur5, samples=3)
    assert nominal.passed
    q_c = ur5.neutral()
    traj = pr.SinusoidTrajectory(q_c, 0.2 * np.ones(ur5.nv), 1.0, robot=ur5)

    def controller() -> pr.PBSMCController:
        # The implicit law: the explicit one chatters and amplifies rounding (1e-14 rad in q0 gives 1e-4 rad).
        return pr.PBSMCController(
            ur5, traj, pr.LinearSurface(10.0, n=ur5.nv), pr.NormPotential(2.0, 1.3, 2.0), discretization=ImplicitStep(period=1e-3), factor="symmetric",
        )  # fmt: skip

    q0 = ur5.integrate(q_c, 0.1 * np.ones(ur5.nv))
    pin_run = simulate(controller(), 0.5, q0=q0, plant=PinocchioPlant(plant))
    mj_run = simulate(controller(), 0.5, q0=q0, plant=MujocoPlant(plant, source=ur5))
    exact_plant = simulate(controller(), 0.5, q0=q0)
    assert pin_run.ok and mj_run.ok
    assert _tangent_gap(ur5, pin_run.q, mj_run.q) <= 1e-6
    assert _tangent_gap(ur5, pin_run.q, exact_plant.q) > 1e-4  # the model error is real


def _paper_disturbances() -> tuple:
    def d_m(t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.array([0.3 * np.sin(3 * t), -0.2 + 0.1 * p[0]])

    def d_um(t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.array([0.1 * np.cos(q[1]), 0.05 * np.cos(2 * t)])

    return d_m, d_um


def test_disturbances_on_mujoco() -> None:
    """Matched: qfrc_applied, the same scheme (rounding). Unmatched: the fixed-momentum drift converges at first order."""
    planar = load_arm("planar")
    d_m, d_um = _paper_disturbances()
    tau = np.array([1.0, -0.5])
    matched = Disturbances(matched=d_m)
    a = simulate(ConstantTorque(planar, tau, 0.01), 0.5, disturbances=matched)
    b = simulate(ConstantTorque(planar, tau, 0.01), 0.5, plant=MujocoPlant(planar), disturbances=matched)
    np.testing.assert_allclose(b.q, a.q, atol=1e-10)
    both = Disturbances(matched=d_m, unmatched=d_um)
    scipy_plant = PinocchioPlant(planar, integrator="scipy", rtol=1e-11, atol=1e-12)
    exact = simulate(ConstantTorque(planar, tau, 0.01), 0.5, plant=scipy_plant, disturbances=both)
    errors = []
    for rate in (2000.0, 4000.0):
        run = simulate(
            ConstantTorque(planar, tau, 0.01), 0.5, plant=MujocoPlant(planar, plant_rate=rate), disturbances=both
        )
        errors.append(float(np.max(np.abs(run.q[-1] - exact.q[-1]))))
    assert errors[0] < 1e-3 and errors[1] / errors[0] == pytest.approx(0.5, abs=0.1)
    undisturbed = simulate(ConstantTorque(planar, tau, 0.01), 0.5, plant=MujocoPlant(planar))
    assert np.max(np.abs(undisturbed.q[-1] - exact.q[-1])) > 1e-3


def test_saturation_and_divergence_on_mujoco() -> None:
    planar = load_arm("planar")
    limit = np.array([5.0, 4.0])

    def controller(potential: pr.potentials.Potential, period: float = 1e-3) -> pr.PBSMCController:
        return pr.PBSMCController(
            planar,
            pr.PlanarCircleTrajectory(),
            pr.LinearSurface(PAPER_GAINS),
            potential,
            discretization=ExplicitStep(period),
        )

    a = simulate(
        controller(pr.NormPotential(2.0, 1.0, 1.0)),
        0.5,
        q0=np.zeros(2),
        plant=PinocchioPlant(planar, torque_limit=limit),
    )
    b = simulate(
        controller(pr.NormPotential(2.0, 1.0, 1.0)), 0.5, q0=np.zeros(2), plant=MujocoPlant(planar, torque_limit=limit)
    )
    assert b.saturation_count == a.saturation_count > 0
    np.testing.assert_array_equal(b.saturation_hits, a.saturation_hits)
    assert np.all(np.abs(b.tau) <= limit)
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)
    # The diverging sampled loop of test_simulation: same status, its samples kept, all finite.
    pin_run = simulate(controller(pr.QuadraticPotential(100.0), 1 / 50.0), 2.0, q0=np.zeros(2))
    mj_run = simulate(
        controller(pr.QuadraticPotential(100.0), 1 / 50.0), 2.0, q0=np.zeros(2), plant=MujocoPlant(planar)
    )
    assert pin_run.status == mj_run.status == "diverged"
    assert mj_run.t.size == pin_run.t.size and 1 <= mj_run.t.size < 101
    for name in ("q", "v", "p", "tau", "sigma"):
        assert np.all(np.isfinite(getattr(mj_run, name)))
    json.dumps(mj_run.summary(), allow_nan=False)
    assert mj_run.verdict is not None and exit_code(mj_run.verdict) == 5


def _link_urdf(
    path: Path, inertia: float, damping: float, collision: str = "", lower: float = -1e3, com: float = 0.0
) -> Path:
    path.write_text(
        f"""<?xml version="1.0"?>
<robot name="light_link">
  <link name="base"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="link"/><axis xyz="0 1 0"/>
    <limit lower="{lower}" upper="1e3" effort="10" velocity="100"/>
    <dynamics damping="{damping}"/>
  </joint>
  <link name="link">
    <inertial><origin xyz="{com} 0 0"/><mass value="0.01"/>
      <inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial>
    <visual><geometry><mesh filename="package://nowhere/meshes/link.dae"/></geometry></visual>
    {collision}
  </link>
</robot>
"""
    )
    return path


def test_implicitfast_integrates_damping_implicitly(tmp_path: Path) -> None:
    """A light link with heavy damping: time constant 1e-6 s, 200 times below the 5 kHz step.

    implicitfast keeps the exact terminal velocity tau / nu (and matches the Pinocchio plant); RK4,
    explicit, diverges and keeps its samples. The visual mesh's package:// path does not break the import."""
    robot = pr.RobotModel.from_urdf(_link_urdf(tmp_path / "link.urdf", 1e-5, 10.0))
    robot.model.gravity.setZero()
    tau, nu = 0.5, 10.0
    fast = simulate(ConstantTorque(robot, [tau]), 0.05, plant=MujocoPlant(robot, plant_rate=5000.0))
    assert fast.ok
    np.testing.assert_allclose(fast.v[-1], [tau / nu], rtol=1e-10)
    pin_run = simulate(ConstantTorque(robot, [tau]), 0.05, plant=PinocchioPlant(robot, plant_rate=5000.0))
    np.testing.assert_allclose(fast.q, pin_run.q, rtol=1e-9, atol=1e-14)
    rk4 = simulate(ConstantTorque(robot, [tau]), 0.05, plant=MujocoPlant(robot, "rk4", plant_rate=5000.0))
    assert rk4.status == "diverged" and rk4.t.size < fast.t.size and np.all(np.isfinite(rk4.v))


def test_joint_limits_and_floor_are_options(tmp_path: Path) -> None:
    """Off by default (both engines let the link fall through); MujocoOptions turn them on."""
    sphere = '<collision><origin xyz="1 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>'
    robot = pr.RobotModel.from_urdf(_link_urdf(tmp_path / "pendulum.urdf", 1e-3, 0.01, sphere, lower=-0.5, com=0.5))
    # The link starts horizontal (along x) and falls about y: the angle grows.
    free = simulate(ConstantTorque(robot, [0.0]), 1.0, plant=MujocoPlant(robot))
    assert free.ok and np.max(free.q[:, 0]) > 1.0
    limited = simulate(ConstantTorque(robot, [0.0]), 1.0, plant=MujocoPlant(robot, options=MujocoOptions(joint_limits=True)))  # fmt: skip
    assert limited.ok and np.max(limited.q[:, 0]) < 1e3  # no upper limit reached: same as free
    np.testing.assert_allclose(limited.q, free.q, atol=1e-12)
    pushed = simulate(ConstantTorque(robot, [-0.2]), 1.0, plant=MujocoPlant(robot, options=MujocoOptions(joint_limits=True)))  # fmt: skip
    assert np.min(pushed.q[:, 0]) > -0.6 and pushed.q[-1, 0] == pytest.approx(-0.5, abs=0.005)  # soft limit
    through = simulate(ConstantTorque(robot, [-0.2]), 1.0, plant=MujocoPlant(robot))
    assert np.min(through.q[:, 0]) < -1.0
    # A floor 0.5 m below the axis: the sphere at the tip (1 m out) stops on it at angle asin(0.45).
    floor = simulate(ConstantTorque(robot, [0.0]), 1.0, plant=MujocoPlant(robot, options=MujocoOptions(floor=-0.5)))
    assert floor.ok and np.max(floor.q[:, 0]) < np.arcsin(0.45) + 0.02
    assert floor.q[-1, 0] == pytest.approx(np.arcsin(0.45), abs=0.02)
    with pytest.raises(ModelError, match="collision meshes"):
        build_mujoco_model(_meshed(tmp_path), options=MujocoOptions(floor=0.0))


def _meshed(tmp_path: Path) -> pr.RobotModel:
    missing = '<collision><geometry><mesh filename="package://nowhere/meshes/link.stl"/></geometry></collision>'
    return pr.RobotModel.from_urdf(_link_urdf(tmp_path / "meshed.urdf", 1e-3, 0.01, missing))


# ------------------------------------------------------------------ refusals
_TWO_LINKS = """<?xml version="1.0"?>
<robot name="two_links">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="l1">{l1}</link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="{ixx}" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""
_L1 = '<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>'


def test_urdfs_mujoco_imports_differently_are_explained(tmp_path: Path) -> None:
    massless = tmp_path / "massless.urdf"
    massless.write_text(_TWO_LINKS.format(l1="", ixx="0.1"))
    robot = pr.RobotModel.from_urdf(massless)  # Pinocchio accepts it: l2's mass keeps M invertible
    with pytest.raises(UnsupportedModelError, match=r"link 'l1' \(moved by joint 'j1'\) has no mass"):
        build_mujoco_model(robot)
    unphysical = tmp_path / "unphysical.urdf"
    unphysical.write_text(_TWO_LINKS.format(l1=_L1, ixx="1.0"))
    with pytest.raises(UnsupportedModelError, match=r"<inertia> of link 'l2'.*A \+ B >= C"):
        build_mujoco_model(pr.RobotModel.from_urdf(unphysical))
    with pytest.raises(UnsupportedModelError, match="no URDF"):
        build_mujoco_model(pr.RobotModel.from_pinocchio(load_arm("planar").model))
    # A URDF that no longer says what Pinocchio loaded: the comparison fails and names the body.
    planar = pr.RobotModel.from_urdf(PLANAR_URDF)
    assert planar.urdf_source is not None
    planar.urdf_source = dataclasses.replace(
        planar.urdf_source, text=planar.urdf_source.text.replace('<mass value="1.0"/>', '<mass value="1.2"/>', 1)
    )
    comparison = compare_dynamics(planar, samples=4)
    assert not comparison.passed and comparison.summary().startswith("FAIL")
    assert any("body of joint joint1" in cause and "mass 1.2 kg in MuJoCo, 1 kg in Pinocchio" in cause
               for cause in comparison.mismatches)  # fmt: skip
    with pytest.raises(ModelError, match="does not reproduce Pinocchio's dynamics"):
        build_mujoco_model(planar)
    with pytest.raises(ModelError, match="does not reproduce"):
        simulate(ConstantTorque(planar, [0.0, 0.0]), 0.01, plant=MujocoPlant(planar))


def test_options_and_missing_mujoco_are_clear_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    planar = load_arm("planar")
    # The apps' flat options (the engine registry): an engine's options refused on the other one.
    with pytest.raises(ParameterError, match="engine must be one of"):
        plant_and_measurement(planar, engine="bullet")
    with pytest.raises(ParameterError, match="apply to engine='mujoco'"):
        plant_and_measurement(planar, mujoco_integrator="rk4")
    with pytest.raises(ParameterError, match="Pinocchio plant's"):
        plant_and_measurement(planar, engine="mujoco", integrator="scipy")
    with pytest.raises(ParameterError, match="mujoco_integrator must be one of"):
        MujocoPlant(planar, "leapfrog")
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(ParameterError, match=r'pip install "\.\[mujoco\]"'):
        simulate(ConstantTorque(planar, [0.0, 0.0]), 0.01, plant=MujocoPlant(planar))


# ------------------------------------------------------------------ commands
def test_check_model_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import pbsmc_robot.mujoco_model as mujoco_model
    from pbsmc_apps.commands import check_model

    comparisons: list = []
    compare = mujoco_model.compare_dynamics

    def recorded(*args: object, **kwargs: object) -> object:
        comparisons.append(compare(*args, **kwargs))  # type: ignore[arg-type]
        return comparisons[-1]

    monkeypatch.setattr(mujoco_model, "compare_dynamics", recorded)
    assert cli.main(["check-model", "--robot", "planar", "--samples", "5"]) == 0
    out = capsys.readouterr().out
    [passed] = comparisons
    assert passed.passed and (passed.robot, passed.samples) == ("planar_2dof", 5)
    assert passed.inertia_error <= passed.tolerance and passed.bias_error <= passed.tolerance
    assert passed.mismatches == ()
    assert out.strip().splitlines()[-1] == passed.lines()[0]  # the result, last
    massless = tmp_path / "massless.urdf"
    massless.write_text(_TWO_LINKS.format(l1="", ixx="0.1"))
    assert cli.main(["check-model", "--urdf", str(massless)]) == 2
    err = capsys.readouterr().err
    assert "'l1'" in err and "'j1'" in err  # the massless link and its joint, named for the user
    # A model MuJoCo imports but with other dynamics: FAIL and exit 1, with the cause.

    tampered = pr.RobotModel.from_urdf(PLANAR_URDF)
    assert tampered.urdf_source is not None
    tampered.urdf_source = dataclasses.replace(
        tampered.urdf_source, text=tampered.urdf_source.text.replace('xyz="1 0 0"', 'xyz="1.1 0 0"', 1)
    )
    monkeypatch.setattr(check_model, "load_robot", lambda args: tampered)
    assert cli.main(["check-model", "--robot", "planar", "--samples", "3"]) == 1
    out = capsys.readouterr().out
    failed = comparisons[-1]
    assert not failed.passed and max(failed.inertia_error, failed.bias_error) > failed.tolerance
    assert out.strip().splitlines()[-1] == failed.lines()[0]
    # The cause found: joint2's anchor, at 1.1 m in MuJoCo against 1.0 m in Pinocchio.
    [cause] = [m for m in failed.mismatches if "joint2" in m]
    assert "1.1" in cause and "1.0" in cause


def test_simulate_command_on_mujoco(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["simulate", "--robot", "planar", "--gains", "[[2, 0], [2, 2]]", "--duration", "0.3", "--no-html",
            "--out", str(tmp_path), "--force", "--engine", "mujoco"]  # fmt: skip
    assert cli.main(args) == 0
    capsys.readouterr()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["engine"] == "mujoco" and metrics["integrator"] == "mujoco:implicitfast"
    assert metrics["status"] == "ok"
    assert cli.main([*args, "--mujoco-integrator", "rk4"]) == 0
    capsys.readouterr()
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["engine"] == "mujoco" and metrics["integrator"] == "mujoco:rk4"
    args_pin = [a for a in args if a not in ("--engine", "mujoco")]
    assert cli.main([*args_pin, "--mujoco-integrator", "rk4"]) == 2
    err = capsys.readouterr().err
    assert "--mujoco-integrator" in err and "--engine" in err  # the two options that disagree
