"""Closed-loop simulation of a controller on a plant object (Pinocchio's, MuJoCo's, or a user's).

* :func:`simulate`: zero-order-hold controller on a :class:`Plant`
  (:mod:`pbsmc_robot.simulation.engines`): :class:`PinocchioPlant`, integrated on the manifold
  with the URDF damping implicit (:mod:`pbsmc_robot.simulation.plant`), or :class:`MujocoPlant` on
  the same URDF (:mod:`pbsmc_robot.simulation.mujoco_plant`, the ``mujoco`` extra); disturbances
  (:class:`Disturbances`), the plant's saturation (``torque_limit``) and divergence bound (``max_velocity``);
* :class:`Measurement`: what the controller is given (feedback, noise and its seed, sensor, loop faults,
  an observer: :class:`StateObserver`, :data:`OBSERVERS`, docs/observer.md;
  :mod:`pbsmc_robot.simulation.measurement`);
* :class:`SimulationResult`, :class:`SimulationMetrics`, :func:`compute_metrics`;
* :class:`RunVerdict`, :func:`run_verdict`: whether a run tracked within a tolerance and the
  arm's limits (every result carries one);
* :class:`LoopFaults`, :func:`real_loop_faults`: the faults of a real control loop (clock
  jitter and offset, missed cycles, dropouts, velocity spikes) given to ``Measurement(faults=...)``;
* :func:`perturbed_model`: a plant with a payload, other viscous friction, Coulomb and Stribeck
  friction (:class:`JointFriction`), armature, other link inertias (:func:`draw_link_inertias`: a
  seeded, physically consistent relative error of every body, :mod:`pbsmc_robot.simulation.inertia_error`);
* :class:`StepDisturbance`, :class:`SineDisturbance`: picklable matched or unmatched
  disturbances ``d(t, q, p)``.

See docs/simulation.md and docs/engines.md.

Nothing is re-exported here: import each name from the module that defines it (docs/architecture.md,
"Public names").
"""
