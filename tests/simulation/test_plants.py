"""simulate composed of parts: plant objects (the protocol, a user's plant), the measurement chain, the shortcuts."""

from __future__ import annotations

import argparse
import importlib.util
import json
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.commands import simulate as simulate_command
from pbsmc_apps.studies.simulation_options import plant_and_measurement
from pbsmc_robot.bundled import PAPER_GAINS
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.simulation.disturbances import Disturbances
from pbsmc_robot.simulation.engines import PLANT_ENGINES, Plant, engine_class
from pbsmc_robot.simulation.faults import LoopFaults, real_loop_faults
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.mujoco_plant import MujocoPlant
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.sensors import sensor_preset
from pbsmc_robot.simulation.simulator import simulate

HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None
ARRAYS = ("t", "q", "v", "p", "q_d", "tracking_error", "tau", "tau_command", "sigma", "sigma_step", "hamiltonian",
          "lambda_min", "saturation_hits", "effort_limit", "desired_range")  # fmt: skip


def pbsmc(robot: pr.RobotModel, period: float = 1e-3) -> pr.PBSMCController:
    return pr.PBSMCController(robot, pr.PlanarCircleTrajectory(), pr.LinearSurface(PAPER_GAINS),
                              pr.NormPotential(2.0, 1.3, 2.0), discretization=ImplicitStep(period))  # fmt: skip


def assert_identical(a: SimulationResult, b: SimulationResult) -> None:
    for name in ARRAYS:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert (a.status, a.message, a.integrator, a.control_rate) == (b.status, b.message, b.integrator, b.control_rate)
    assert a.plant_rate == b.plant_rate or (np.isnan(a.plant_rate) and np.isnan(b.plant_rate))
    assert json.dumps(a.metrics.as_dict()) == json.dumps(b.metrics.as_dict())
    assert a.verdict is not None and b.verdict is not None
    assert json.dumps(a.verdict.as_dict()) == json.dumps(b.verdict.as_dict())


# ------------------------------------------------------------------ a plant written only here
class EulerAbaPlant:
    """The arm integrated with Pinocchio's ABA by symplectic Euler, damping explicit: a user's plant."""

    def __init__(self, robot: pr.RobotModel, steps: int) -> None:
        self.robot = robot
        self.integrator = f"test-euler-{steps}"
        self.rate = float("nan")
        self.steps = steps
        self.resets = 0

    def reset(self, q0: np.ndarray, v0: np.ndarray, period: float, disturbances: Disturbances) -> None:
        assert not disturbances.any, "this plant has no disturbances"
        self.h = period / self.steps
        self.rate = self.steps / period
        self.data = self.robot.model.createData()
        self.resets += 1

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        M = pin.crba(self.robot.model, self.data, q)  # the upper triangle
        return (np.triu(M) + np.triu(M, 1).T) @ v

    def advance(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model, data, h = self.robot.model, self.data, self.h
        for _ in range(self.steps):
            v = v + h * pin.aba(model, data, q, v, tau - self.robot.damping * v)
            q = pin.integrate(model, q, h * v)
        return q, v


def test_a_plant_written_in_the_test_runs_like_the_library_plant_of_the_same_scheme(planar: pr.RobotModel) -> None:
    """The user's ABA/Euler plant against PinocchioPlant(integrator='explicit') at the same rate: the same trajectory."""
    mine = EulerAbaPlant(planar, steps=4)
    assert isinstance(mine, Plant)  # the protocol is structural: nothing to inherit
    q0 = np.array([0.1, -0.2])
    ours = simulate(pbsmc(planar), 0.5, q0=q0, plant=mine)
    library = simulate(pbsmc(planar), 0.5, q0=q0, plant=PinocchioPlant(planar, "explicit", plant_rate=4000.0))
    assert ours.ok and library.ok and mine.resets == 1
    assert ours.integrator == "test-euler-4" and ours.plant_rate == pytest.approx(4000.0) == library.plant_rate
    np.testing.assert_allclose(ours.q, library.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours.v, library.v, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.p, library.p, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.tau, library.tau, rtol=0, atol=1e-8)
    assert ours.verdict is not None and ours.verdict.status == library.verdict.status  # type: ignore[union-attr]


SLIDER_URDF = """<?xml version="1.0"?>
<robot name="slider">
  <link name="base"/>
  <joint name="x" type="prismatic">
    <parent link="base"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="50" velocity="10"/>
  </joint>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>
"""


class DoubleIntegrator:
    """m x'' = u, advanced exactly over each period under the held u (a closed-form plant)."""

    integrator = "closed-form"

    def __init__(self, robot: pr.RobotModel, mass: float) -> None:
        self.robot, self.mass, self.rate = robot, mass, float("nan")

    def reset(self, q0: np.ndarray, v0: np.ndarray, period: float, disturbances: Disturbances) -> None:
        self.h = period

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.mass * v

    def advance(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, h = tau / self.mass, self.h
        return q + h * v + 0.5 * h * h * a, v + h * a


def test_a_closed_form_plant_gives_the_sampled_loop_in_closed_form(tmp_path: Path) -> None:
    """A 1-DoF double integrator under the library's PD: x_k - x* = Phi^k (x_0 - x*), and the adaptive library plant."""
    path = tmp_path / "slider.urdf"
    path.write_text(SLIDER_URDF)
    slider = pr.RobotModel.from_urdf(path)
    mass, kp, kd, h, target = 2.0, 40.0, 6.0, 1e-2, 0.5
    pd = PDGravityController(slider, pr.ConstantTrajectory(np.array([target]), 1), kp, kd, period=h)
    result = simulate(pd, 2.0, q0=np.array([0.0]), plant=DoubleIntegrator(slider, mass))
    assert result.ok and result.integrator == "closed-form" and np.isnan(result.plant_rate)
    A = np.array([[1.0, h], [0.0, 1.0]])
    B = np.array([[0.5 * h * h / mass], [h / mass]])
    phi = A - B @ np.array([[kp, kd]])
    x_star = np.array([target, 0.0])
    expected = np.array([x_star + np.linalg.matrix_power(phi, k) @ (np.array([0.0, 0.0]) - x_star)
                         for k in range(result.t.size)])  # fmt: skip
    np.testing.assert_allclose(result.q[:, 0], expected[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.v[:, 0], expected[:, 1], rtol=0, atol=1e-12)
    adaptive = simulate(
        pd, 2.0, q0=np.array([0.0]), plant=PinocchioPlant(slider, integrator="scipy", rtol=1e-11, atol=1e-12)
    )
    np.testing.assert_allclose(adaptive.q, result.q, rtol=0, atol=1e-8)
    assert result.effort_limit is not None and result.effort_limit[0] == 50.0  # the plant's model's limits


# ------------------------------------------------------------------ the apps' flat options == objects, bit for bit
def test_the_flat_engine_options_and_the_plant_objects_give_identical_runs(planar: pr.RobotModel) -> None:
    """The apps' builder (plant_and_measurement, the --engine registry) gives the plant the object gives."""
    q0 = np.zeros(2)
    plant, chain = plant_and_measurement(planar, integrator="explicit", plant_rate=3000.0)
    a = simulate(pbsmc(planar), 0.3, q0=q0, plant=plant, measurement=chain)
    b = simulate(pbsmc(planar), 0.3, q0=q0, plant=PinocchioPlant(planar, "explicit", plant_rate=3000.0))
    assert_identical(a, b)
    heavy = perturbed_model(planar, payload=0.5, friction_scale=2.0)
    a = simulate(
        pbsmc(planar), 0.1, q0=q0, plant=plant_and_measurement(planar, heavy, integrator="scipy", rtol=1e-9)[0]
    )
    b = simulate(pbsmc(planar), 0.1, q0=q0, plant=PinocchioPlant(heavy, "scipy", rtol=1e-9))
    assert_identical(a, b)
    assert np.isnan(a.plant_rate) and a.integrator == "scipy"
    limited = plant_and_measurement(planar, saturate=True)[0]
    assert isinstance(limited, PinocchioPlant) and limited.torque_limit is not None
    np.testing.assert_array_equal(limited.torque_limit, planar.effort_limit)
    plain = simulate(pbsmc(planar), 0.2, q0=q0)
    again = PinocchioPlant(planar)
    first = simulate(pbsmc(planar), 0.2, q0=q0, plant=again)
    second = simulate(pbsmc(planar), 0.2, q0=q0, plant=again)  # reset: nothing carried over
    assert_identical(plain, first)
    assert_identical(first, second)


@pytest.mark.skipif(not HAS_MUJOCO, reason='MuJoCo not installed (pip install ".[mujoco]")')
def test_the_flat_mujoco_options_and_the_mujoco_plant_give_identical_runs(planar: pr.RobotModel) -> None:
    q0 = np.zeros(2)
    plant = plant_and_measurement(planar, engine="mujoco", mujoco_integrator="rk4", plant_rate=4000.0)[0]
    a = simulate(pbsmc(planar), 0.2, q0=q0, plant=plant)
    b = simulate(pbsmc(planar), 0.2, q0=q0, plant=MujocoPlant(planar, "rk4", plant_rate=4000.0))
    assert_identical(a, b)
    assert a.integrator == "mujoco:rk4"
    heavy = perturbed_model(planar, payload=0.3)
    a = simulate(pbsmc(planar), 0.2, q0=q0, plant=plant_and_measurement(planar, heavy, engine="mujoco")[0])
    b = simulate(pbsmc(planar), 0.2, q0=q0, plant=MujocoPlant(heavy, source=planar))
    assert_identical(a, b)


def test_the_flat_measurement_options_and_the_measurement_object_give_identical_runs(planar: pr.RobotModel) -> None:
    q0 = np.zeros(2)
    faults = real_loop_faults(0.3)
    flat = plant_and_measurement(planar, sensor="franka-like", noise_v=1e-3, noise_q=1e-5, faults=faults, seed=4)[1]
    chain = Measurement(sensor="franka-like", noise_v=1e-3, noise_q=1e-5, faults=faults, seed=4)
    assert flat == chain
    a = simulate(pbsmc(planar), 0.3, q0=q0, measurement=flat)
    b = simulate(pbsmc(planar), 0.3, q0=q0, measurement=chain)
    assert_identical(a, b)
    assert chain.feedback == "velocity" and a.faults == faults
    other = simulate(pbsmc(planar), 0.3, q0=q0, measurement=replace(chain, seed=5))
    assert not np.array_equal(other.q, a.q)  # the seed is the noise's
    a = simulate(pbsmc(planar), 0.2, q0=q0, measurement=Measurement(noise_q=1e-4, noise_p=np.array([1e-3, 2e-3])))
    b = simulate(pbsmc(planar), 0.2, q0=q0, measurement=Measurement(noise_q=1e-4, noise_p=[1e-3, 2e-3]))
    assert_identical(a, b)
    velocity = plant_and_measurement(planar, feedback="velocity")[1]
    a = simulate(pbsmc(planar), 0.2, q0=q0, measurement=velocity)
    b = simulate(pbsmc(planar), 0.2, q0=q0, measurement=Measurement(feedback="velocity"))
    assert_identical(a, b)


def test_a_measurement_is_a_value() -> None:
    chain = Measurement(sensor="ur-like", noise_v=[1e-3, 2e-3])
    assert chain == Measurement(sensor=sensor_preset("ur-like"), noise_v=(1e-3, 2e-3))
    assert hash(chain) == hash(pickle.loads(pickle.dumps(chain)))
    assert Measurement().feedback == "momentum" and Measurement(faults=LoopFaults()).faults is None
    with pytest.raises(ParameterError, match="noise_v applies to feedback='velocity'"):
        Measurement(noise_v=0.1)
    with pytest.raises(ParameterError, match="noise_p applies to feedback='momentum'"):
        Measurement(feedback="velocity", noise_p=0.1)
    with pytest.raises(ParameterError, match="a sensor measures"):
        Measurement(sensor="franka-like", feedback="momentum")
    with pytest.raises(ParameterError, match="finite and >= 0"):
        Measurement(noise_q=-1.0)


# ------------------------------------------------------------------ what simulate refuses
def test_simulate_takes_objects_only(planar: pr.RobotModel) -> None:
    """A RobotModel as the plant, a sensor name as the measurement, a callable as the disturbances are refused."""
    c = pbsmc(planar)
    with pytest.raises(ParameterError, match="got a RobotModel"):
        simulate(c, 0.01, plant=planar)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="measurement must be a Measurement"):
        simulate(c, 0.01, measurement="franka-like")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="disturbances must be a Disturbances"):
        simulate(c, 0.01, disturbances=lambda t, q, p: np.zeros(2))  # type: ignore[arg-type]

    class NoArm:
        period = 1e-3

        def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
            return np.zeros(2)

    with pytest.raises(ParameterError, match="'robot' attribute"):
        simulate(NoArm(), 0.01)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="unknown run options"):
        plant_and_measurement(planar, noise=0.1)
    with pytest.raises(ParameterError, match="torque_limit must be positive"):
        PinocchioPlant(planar, torque_limit=[1.0, -1.0])
    with pytest.raises(DimensionError):
        PinocchioPlant(planar, torque_limit=[1.0])
    with pytest.raises(ParameterError, match="max_velocity must be positive"):
        PinocchioPlant(planar, max_velocity=0.0)


def test_a_plant_without_the_protocol_or_with_other_joints_is_refused(planar: pr.RobotModel) -> None:
    c = pbsmc(planar)

    class Half:
        robot = planar

        def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
            return v

    with pytest.raises(ParameterError, match="Half has no integrator, rate, reset, advance"):
        simulate(c, 0.01, plant=Half())  # type: ignore[arg-type]
    with pytest.raises(DimensionError):
        simulate(c, 0.01, plant=EulerAbaPlant(load_arm("ur5"), 2))
    with pytest.raises(DimensionError):
        simulate(c, 0.01, plant=PinocchioPlant(load_arm("ur5")))
    with pytest.raises(ParameterError, match="integrator must be one of"):
        PinocchioPlant(planar, "rk4")
    with pytest.raises(ParameterError, match="plant_rate must be positive"):
        PinocchioPlant(planar, plant_rate=-1.0)
    with pytest.raises(ParameterError, match="call reset"):
        PinocchioPlant(planar).momentum(np.zeros(2), np.zeros(2))


def test_the_registry_names_the_engines_and_the_command_line_reads_it() -> None:
    assert tuple(PLANT_ENGINES) == ("pinocchio", "mujoco")
    parser = argparse.ArgumentParser()
    simulate_command.add_arguments(parser)
    (engine,) = [action for action in parser._actions if "--engine" in action.option_strings]
    assert tuple(engine.choices or ()) == tuple(PLANT_ENGINES)
    for name in PLANT_ENGINES:
        cls = engine_class(name)
        assert callable(getattr(cls, "from_shortcuts", None))
    with pytest.raises(ParameterError, match="engine must be one of"):
        engine_class("bullet")
