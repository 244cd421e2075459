"""pbsmc_robot: passivity-based sliding mode control for fully-actuated URDF arms.

Implements Sakata, Fujimoto, Maruta, "Passivity-based sliding mode control for
mechanical port-Hamiltonian systems" on Pinocchio models. See ``docs/math.md`` for
the map from the paper's equation labels to the code.

The top level holds what an example writes (a model, a controller and its parts, a
trajectory, the limits, a run, a loop, the gain check); every other name is imported from the
module that defines it (docs/architecture.md, "Public names").
"""

from pbsmc_robot.bundled import bundled_urdf
from pbsmc_robot.controllers.kpes import KPESController
from pbsmc_robot.controllers.numpy_law import NumpyLaw
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.discretization import ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import PbsmcError
from pbsmc_robot.feasibility.check import check_surface
from pbsmc_robot.feasibility.search import search_gains
from pbsmc_robot.limits.bundle import Limits
from pbsmc_robot.loop import ControlLoop
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import L1L2Potential, NormPotential, Potential, QuadraticPotential
from pbsmc_robot.simulation.simulator import simulate
from pbsmc_robot.surfaces import LinearSurface, NonlinearSurface
from pbsmc_robot.trajectories import ConstantTrajectory, PlanarCircleTrajectory, SinusoidTrajectory, SplineTrajectory

__version__ = "0.1.0"

__all__ = [
    "ConstantTrajectory",
    "ControlLoop",
    "ExplicitStep",
    "ImplicitStep",
    "KPESController",
    "L1L2Potential",
    "Limits",
    "LinearSurface",
    "NonlinearSurface",
    "NormPotential",
    "NumpyLaw",
    "PBSMCController",
    "PbsmcError",
    "PlanarCircleTrajectory",
    "Potential",
    "QuadraticPotential",
    "RobotModel",
    "SinusoidTrajectory",
    "SplineTrajectory",
    "__version__",
    "bundled_urdf",
    "check_surface",
    "search_gains",
    "simulate",
]
