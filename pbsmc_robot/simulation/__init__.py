"""Closed-loop simulation of a controller on a (possibly perturbed) Pinocchio plant.

* :func:`simulate`: zero-order-hold controller, plant integrated on the manifold with
  the URDF damping implicit (:mod:`pbsmc_robot.simulation.plant`), disturbances,
  noise, saturation, divergence detection;
* :class:`SimulationResult`, :class:`SimulationMetrics`, :func:`compute_metrics`;
* :func:`perturbed_model`: a plant with a payload, other friction, other masses.

See docs/simulation.md.
"""

from pbsmc_robot.simulation.metrics import SimulationMetrics, compute_metrics
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import INTEGRATORS, Plant
from pbsmc_robot.simulation.result import STATUSES, SimulationResult
from pbsmc_robot.simulation.simulator import FEEDBACKS, simulate

__all__ = [
    "FEEDBACKS",
    "INTEGRATORS",
    "STATUSES",
    "Plant",
    "SimulationMetrics",
    "SimulationResult",
    "compute_metrics",
    "perturbed_model",
    "simulate",
]
