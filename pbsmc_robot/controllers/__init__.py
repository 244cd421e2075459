"""Controllers: one contract (:class:`ControllerBase`), the compiled laws (PBSMC, KPES) and the numpy laws.

A new controller subclasses :class:`NumpyLaw` (a law written in numpy: only ``_torque`` is
abstract) or, for the compiled momentum-coordinate laws, :class:`TrackingController`; both are
:class:`ControllerBase` s. The baselines, one module per law family:
:mod:`~pbsmc_robot.controllers.computed_torque` (computed torque, ct-integral, ct-gmo),
:mod:`~pbsmc_robot.controllers.pd_gravity`, :mod:`~pbsmc_robot.controllers.slotine_li`,
:mod:`~pbsmc_robot.controllers.boundary_layer`.
"""

from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController, ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.contract import ControllerBase
from pbsmc_robot.controllers.kpes import KPESController
from pbsmc_robot.controllers.numpy_law import NumpyLaw, TrackingErrors
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.controllers.pd_gravity import PDGravityController, pd_gravity_gains, sample_inertias
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.controllers.step import Controller, ControlStep, ObservedController

__all__ = [
    "BoundaryLayerSMC",
    "ComputedTorqueController",
    "ComputedTorqueGMO",
    "ComputedTorqueIntegral",
    "ControlStep",
    "Controller",
    "ControllerBase",
    "KPESController",
    "NumpyLaw",
    "ObservedController",
    "PBSMCController",
    "PDGravityController",
    "SlotineLiController",
    "TrackingController",
    "TrackingErrors",
    "pd_gravity_gains",
    "sample_inertias",
]
