"""Closed-loop simulation of a controller on a plant object (Pinocchio's, MuJoCo's, or a user's).

* :func:`simulate`: zero-order-hold controller on a :class:`Plant`
  (:mod:`pbsmc_robot.simulation.engines`): :class:`PinocchioPlant`, integrated on the manifold
  with the URDF damping implicit (:mod:`pbsmc_robot.simulation.plant`), or :class:`MujocoPlant` on
  the same URDF (:mod:`pbsmc_robot.simulation.mujoco_plant`, the ``mujoco`` extra); disturbances
  (:class:`Disturbances`), the plant's saturation (``torque_limit``) and divergence bound (``max_velocity``);
* :class:`Measurement`: what the controller is given (feedback, noise and its seed, sensor, loop faults,
  an observer: :class:`StateObserver`, :data:`OBSERVERS`, docs/observer.md;
  :mod:`pbsmc_robot.simulation.measurement`);
* :class:`SimulationResult`, :class:`SimulationMetrics`, :func:`compute_metrics`;
* :class:`RunVerdict`, :func:`run_verdict`: whether a run tracked within a tolerance and the
  arm's limits (every result carries one);
* :class:`LoopFaults`, :func:`real_loop_faults`: the faults of a real control loop (clock
  jitter and offset, missed cycles, dropouts, velocity spikes) given to ``Measurement(faults=...)``;
* :func:`perturbed_model`: a plant with a payload, other viscous friction, Coulomb and Stribeck
  friction (:class:`JointFriction`), armature, other link inertias (:func:`draw_link_inertias`: a
  seeded, physically consistent relative error of every body, :mod:`pbsmc_robot.simulation.inertia_error`);
* :class:`StepDisturbance`, :class:`SineDisturbance`: picklable matched or unmatched
  disturbances ``d(t, q, p)``.

See docs/simulation.md and docs/engines.md.
"""

from pbsmc_robot.mujoco_model import MUJOCO_INTEGRATORS, MujocoOptions
from pbsmc_robot.observers import OBSERVERS, StateObserver
from pbsmc_robot.simulation.disturbances import Disturbances, SineDisturbance, StepDisturbance
from pbsmc_robot.simulation.engines import PLANT_ENGINES, Plant
from pbsmc_robot.simulation.faults import FaultSchedule, LoopFaults, real_loop_faults
from pbsmc_robot.simulation.friction import JointFriction
from pbsmc_robot.simulation.inertia_error import draw_link_inertias, perturb_inertia
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.metrics import SimulationMetrics, compute_metrics
from pbsmc_robot.simulation.model_error import PerturbedModel, perturbed_model
from pbsmc_robot.simulation.mujoco_plant import MujocoPlant
from pbsmc_robot.simulation.plant import INTEGRATORS, PinocchioPlant, PinocchioStepper
from pbsmc_robot.simulation.result import STATUSES, SimulationResult
from pbsmc_robot.simulation.sensors import SENSOR_PRESETS, Sensor, SensorRunner, sensor_preset
from pbsmc_robot.simulation.simulator import (
    CONTROLLER_ERROR_POLICIES,
    FEEDBACKS,
    simulate,
)
from pbsmc_robot.simulation.verdict import (
    CheckKind,
    Finding,
    PositionLimits,
    RunVerdict,
    VerdictStatus,
    run_verdict,
)

__all__ = [
    "JointFriction",
    "PerturbedModel",
    "CONTROLLER_ERROR_POLICIES",
    "Disturbances",
    "FaultSchedule",
    "Measurement",
    "OBSERVERS",
    "StateObserver",
    "PLANT_ENGINES",
    "PinocchioPlant",
    "LoopFaults",
    "PositionLimits",
    "real_loop_faults",
    "SENSOR_PRESETS",
    "SensorRunner",
    "Sensor",
    "sensor_preset",
    "FEEDBACKS",
    "INTEGRATORS",
    "MUJOCO_INTEGRATORS",
    "STATUSES",
    "CheckKind",
    "Finding",
    "MujocoOptions",
    "MujocoPlant",
    "PinocchioStepper",
    "RunVerdict",
    "Plant",
    "SimulationMetrics",
    "SimulationResult",
    "SineDisturbance",
    "StepDisturbance",
    "VerdictStatus",
    "compute_metrics",
    "draw_link_inertias",
    "perturb_inertia",
    "perturbed_model",
    "run_verdict",
    "simulate",
]
