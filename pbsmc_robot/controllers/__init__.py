"""Controllers: the PBSMC law, the KPES law, and their shared step machinery."""

from pbsmc_robot.controllers.base import ControllerDiagnostics, TrackingController
from pbsmc_robot.controllers.kpes import KPESController
from pbsmc_robot.controllers.pbsmc import PBSMCController

__all__ = ["ControllerDiagnostics", "KPESController", "PBSMCController", "TrackingController"]
