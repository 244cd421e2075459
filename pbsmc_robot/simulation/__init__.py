"""Closed-loop simulation of a controller on a (possibly perturbed) Pinocchio plant.

* :func:`simulate`: zero-order-hold controller, plant integrated on the manifold with
  the URDF damping implicit (:mod:`pbsmc_robot.simulation.plant`), or by MuJoCo on the
  same URDF (``engine="mujoco"``, :mod:`pbsmc_robot.simulation.mujoco_plant`, the ``mujoco``
  extra), disturbances, noise, saturation, divergence detection;
* :class:`SimulationResult`, :class:`SimulationMetrics`, :func:`compute_metrics`;
* :class:`RunVerdict`, :func:`run_verdict`: whether a run tracked within a tolerance and the
  arm's limits (every result carries one);
* :class:`LoopFaults`, :func:`real_loop_faults`: the faults of a real control loop (clock
  jitter and offset, missed cycles, dropouts, velocity spikes) given to ``simulate(faults=...)``;
* :func:`perturbed_model`: a plant with a payload, other friction, other masses;
* :class:`StepDisturbance`, :class:`SineDisturbance`: picklable matched or unmatched
  disturbances ``d(t, q, p)``.

See docs/simulation.md and docs/engines.md.
"""

from pbsmc_robot.mujoco_model import MUJOCO_INTEGRATORS, MujocoOptions
from pbsmc_robot.simulation.disturbances import SineDisturbance, StepDisturbance
from pbsmc_robot.simulation.faults import FaultSchedule, LoopFaults, real_loop_faults
from pbsmc_robot.simulation.metrics import SimulationMetrics, compute_metrics
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.mujoco_plant import MujocoPlant
from pbsmc_robot.simulation.plant import INTEGRATORS, Plant
from pbsmc_robot.simulation.result import STATUSES, SimulationResult
from pbsmc_robot.simulation.sensors import SENSOR_PRESETS, Sensor, SensorModel, sensor_preset
from pbsmc_robot.simulation.simulator import (
    CONTROLLER_ERROR_POLICIES,
    ENGINES,
    FEEDBACKS,
    SimulatedPlant,
    simulate,
)
from pbsmc_robot.simulation.verdict import (
    VERDICT_STATUSES,
    CheckKind,
    Finding,
    PositionLimits,
    RunVerdict,
    VerdictStatus,
    run_verdict,
)

__all__ = [
    "CONTROLLER_ERROR_POLICIES",
    "FaultSchedule",
    "LoopFaults",
    "PositionLimits",
    "real_loop_faults",
    "SENSOR_PRESETS",
    "Sensor",
    "SensorModel",
    "sensor_preset",
    "ENGINES",
    "FEEDBACKS",
    "INTEGRATORS",
    "MUJOCO_INTEGRATORS",
    "STATUSES",
    "VERDICT_STATUSES",
    "CheckKind",
    "Finding",
    "MujocoOptions",
    "MujocoPlant",
    "Plant",
    "RunVerdict",
    "SimulatedPlant",
    "SimulationMetrics",
    "SimulationResult",
    "SineDisturbance",
    "StepDisturbance",
    "VerdictStatus",
    "compute_metrics",
    "perturbed_model",
    "run_verdict",
    "simulate",
]
