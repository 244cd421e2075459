"""Controllers: the PBSMC law, the KPES law, the baselines' protocol and their shared step machinery."""

from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.controllers.kpes import KPESController
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.controllers.step import Controller, ControlStep, ObservedController

__all__ = [
    "ControlStep",
    "Controller",
    "KPESController",
    "ObservedController",
    "PBSMCController",
    "TrackingController",
]
