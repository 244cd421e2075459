"""Comparison campaign: PBSMC against the controllers users would pick instead (see ``docs/compare.md``)."""

from pbsmc_robot.studies.campaign.runner import *  # noqa: F403
from pbsmc_robot.studies.campaign.runner import __all__  # noqa: F401
