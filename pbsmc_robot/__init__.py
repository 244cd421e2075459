"""pbsmc_robot: passivity-based sliding mode control for fully-actuated URDF arms.

Implements Sakata, Fujimoto, Maruta, "Passivity-based sliding mode control for
mechanical port-Hamiltonian systems" on Pinocchio models. See ``docs/math.md`` for
the map from the paper's equation labels to the code.
"""

from pbsmc_robot.bundled import bundled_urdf
from pbsmc_robot.controllers import (
    Controller,
    ControllerBase,
    ControlStep,
    KPESController,
    NumpyLaw,
    ObservedController,
    PBSMCController,
    TrackingController,
)
from pbsmc_robot.discretization import DEFAULT_DISCRETIZATION, Discretization, ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import (
    ClockWarning,
    DimensionError,
    ImplausibleInputError,
    ImplausibleInputWarning,
    LambdaNotPositiveWarning,
    ModelError,
    NonFiniteError,
    ParameterError,
    PbsmcError,
    PbsmcWarning,
    SingularInertiaError,
    SurfaceError,
    TrajectoryError,
    UnsupportedModelError,
)
from pbsmc_robot.feasibility import (
    CheckBudget,
    FeasibilityResult,
    GainGoal,
    GainSearchResult,
    SearchBudget,
    check_surface,
    format_gains,
    parse_gains,
    search_gains,
)
from pbsmc_robot.limits import InputGuard, Limits
from pbsmc_robot.loop import (
    ControlLoop,
    FaultPolicy,
    LoopMeasurement,
    LoopReport,
    LoopStopReason,
    SafeTorque,
    StalePolicy,
)
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import L1L2Potential, NormPotential, Potential, QuadraticPotential
from pbsmc_robot.simulation import SimulationMetrics, SimulationResult, compute_metrics, perturbed_model, simulate
from pbsmc_robot.surfaces import LinearSurface, NonlinearSurface, SlidingSurface
from pbsmc_robot.trajectories import (
    ConstantTrajectory,
    PlanarCircleTrajectory,
    SinusoidTrajectory,
    SplineTrajectory,
    Trajectory,
)
from pbsmc_robot.transform import FACTORS, MomentumTransform

__version__ = "0.1.0"


__all__ = [
    "FACTORS",
    "ConstantTrajectory",
    "DEFAULT_DISCRETIZATION",
    "Discretization",
    "ExplicitStep",
    "ImplicitStep",
    "ControlLoop",
    "ControlStep",
    "Controller",
    "ControllerBase",
    "ClockWarning",
    "DimensionError",
    "ImplausibleInputError",
    "ImplausibleInputWarning",
    "InputGuard",
    "CheckBudget",
    "FeasibilityResult",
    "GainGoal",
    "SearchBudget",
    "GainSearchResult",
    "KPESController",
    "L1L2Potential",
    "Limits",
    "LambdaNotPositiveWarning",
    "LinearSurface",
    "FaultPolicy",
    "LoopMeasurement",
    "LoopReport",
    "LoopStopReason",
    "MomentumTransform",
    "ModelError",
    "NonFiniteError",
    "NonlinearSurface",
    "NumpyLaw",
    "NormPotential",
    "ObservedController",
    "PBSMCController",
    "ParameterError",
    "PbsmcError",
    "PbsmcWarning",
    "PlanarCircleTrajectory",
    "Potential",
    "QuadraticPotential",
    "RobotModel",
    "SafeTorque",
    "SimulationMetrics",
    "SimulationResult",
    "SingularInertiaError",
    "SinusoidTrajectory",
    "SlidingSurface",
    "SplineTrajectory",
    "StalePolicy",
    "SurfaceError",
    "TrackingController",
    "Trajectory",
    "TrajectoryError",
    "UnsupportedModelError",
    "__version__",
    "bundled_urdf",
    "check_surface",
    "format_gains",
    "parse_gains",
    "search_gains",
    "compute_metrics",
    "perturbed_model",
    "simulate",
]
