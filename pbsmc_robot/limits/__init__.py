"""What a controller holds its command and its inputs to, in one place.

* :class:`Limits`: the one bundle every controller takes (``limits=``).
* :class:`TorqueLimits`: the torque and rate limits on an arm, applied by the one rule
  :func:`pbsmc_robot.kernels.limits.clamp_torque`.
* :class:`InputGuard`: the bounds on the measured state and what breaking one does.
* :class:`StaleHold`: the stale-sample test.

Nothing is re-exported here: import each name from the module that defines it (docs/architecture.md,
"Public names").
"""
