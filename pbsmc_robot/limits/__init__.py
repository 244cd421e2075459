"""What a controller holds its command and its inputs to, in one place.

* :class:`Limits`: the one bundle every controller takes (``limits=``).
* :class:`TorqueLimits`: the torque and rate limits on an arm, applied by the one rule
  :func:`pbsmc_robot.kernels.limits.clamp_torque`.
* :class:`InputGuard`: the bounds on the measured state and what breaking one does.
* :class:`StaleHold`: the stale-sample test.
"""

from pbsmc_robot.limits.bundle import Limits, as_limits
from pbsmc_robot.limits.guard import GUARD_POLICIES, GuardBounds, InputGuard, as_input_guard, positive_vector
from pbsmc_robot.limits.stale import StaleHold
from pbsmc_robot.limits.torque import TorqueLimits

__all__ = [
    "GUARD_POLICIES",
    "GuardBounds",
    "InputGuard",
    "Limits",
    "StaleHold",
    "TorqueLimits",
    "as_input_guard",
    "as_limits",
    "positive_vector",
]
