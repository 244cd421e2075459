"""Controllers: one contract (:class:`ControllerBase`), the compiled laws (PBSMC, KPES) and the numpy laws.

A new controller subclasses :class:`NumpyLaw` (a law written in numpy: only ``_torque`` is
abstract) or, for the compiled momentum-coordinate laws, :class:`TrackingController`; both are
:class:`ControllerBase` s. The baselines, one module per law family:
:mod:`~pbsmc_robot.controllers.computed_torque` (computed torque, ct-integral, ct-gmo),
:mod:`~pbsmc_robot.controllers.pd_gravity`, :mod:`~pbsmc_robot.controllers.slotine_li`,
:mod:`~pbsmc_robot.controllers.boundary_layer`.

Nothing is re-exported here: import each name from the module that defines it (docs/architecture.md,
"Public names").
"""
