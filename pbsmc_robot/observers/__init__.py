"""State observers: estimates of (q, p) from encoder readings and the commanded torque (docs/observer.md).

* :class:`StateObserver`: the frozen description (``bandwidth`` w_o), given to
  :class:`~pbsmc_robot.simulation.measurement.Measurement` (``observer=``);
* :class:`StateObserverRunner`: the running extended-state observer of one run (q, p and a joint
  disturbance d, triple error pole at w_o, the sensor's delay predicted over with the model);
* :class:`KinematicObserver` / :class:`KinematicObserverRunner`: the model-free one (a steady-state
  Kalman filter of q, v, a per joint on a white-jerk model, the delay predicted over with
  kinematics only; :func:`kinematic_gains`);
* :class:`Observer`: what both descriptions are (``start``, ``bandwidth_at``, ``gains_at``);
  :class:`ObserverRunner`: the runner interface both running estimators have (with
  ``sample_estimate``, ``snapshot`` and ``restore``);
* :data:`OBSERVERS`: the named ones (``"none"``, ``"eso"``, ``"kinematic"``); :func:`observer_gains`;
* :class:`LatencyRule` (:mod:`.prediction`): which state and time a controller is given for a
  delayed sample, the sample's own (``"sample"``) or predicted to the torque's (``"predict"``).

Nothing is re-exported here: import each name from the module that defines it (docs/architecture.md,
"Public names").
"""
