r"""Which state and time a controller is given for a delayed sample: the latency rule.

A sample measured at :math:`t_s` reaches the controller, and its torque the arm, a latency
:math:`L` later: :math:`t_a = t_s + L`. In :func:`~pbsmc_robot.simulation.simulator.simulate`, :math:`L`
is the sensor's ``delay_periods * h``; in :class:`~pbsmc_robot.loop.ControlLoop` its
``delay_periods * period`` argument. One :class:`LatencyRule` serves both, with one of two
policies (:data:`LATENCY_POLICIES`):

* ``"sample"``: the sample at its own time, ``(q, v, t_s)``: the law compares it with
  :math:`q_d(t_s)`, so the tracking error it sees is the arm's error at :math:`t_s` (exact for
  any delay, but the torque acts :math:`L` later).
* ``"predict"``: the state predicted to the time the torque is applied, at :math:`t_a`. Without
  an observer, kinematically on the configuration manifold with the velocity held,

  .. math:: \hat q(t_a) = q \oplus L\,v, \qquad \hat v(t_a) = v,

  (``pin.integrate``: the exact flow of a constant tangent velocity, the first-order Taylor step
  of :math:`q(t_s + L)`; no acceleration term: its contribution :math:`\tfrac12 a L^2` is
  5e-7 s^2 times a at 1 ms, about 1e-6 rad at the default trajectories' few rad/s^2, below the
  tracking errors of docs/simulation.md, and the only acceleration a velocity-only rule has is the
  difference of the filtered velocity, whose encoder noise times L is larger). With a state
  estimator (:class:`~pbsmc_robot.observers.estimator.ObserverRunner`, which already predicts over the
  delay: :class:`~pbsmc_robot.observers.state.StateObserverRunner` with the model and the torques
  commanded, :class:`~pbsmc_robot.observers.kinematic.KinematicObserverRunner` with kinematics alone), its
  estimate of the present, at :math:`t_a`.

With an estimator and ``"sample"`` the controller gets its corrected estimate at the sample's
time (:attr:`~pbsmc_robot.observers.estimator.ObserverRunner.sample_estimate`) at :math:`t_s`.
With :math:`L = 0` both policies give the sample itself.
"""

from __future__ import annotations

import numbers

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.estimator import ObserverRunner

LATENCY_POLICIES = ("sample", "predict")
"""How a controller handles a sample's latency (module docstring)."""

DEFAULT_LATENCY_POLICY = "predict"
"""The policy of :func:`~pbsmc_robot.simulation.simulator.simulate` and :class:`~pbsmc_robot.loop.ControlLoop`
without ``latency_policy=`` (docs/simulation.md, "The time a sample carries": measured)."""


def latency_policy(value: object) -> str:
    """``value`` checked as one of :data:`LATENCY_POLICIES` (None: :data:`DEFAULT_LATENCY_POLICY`).

    Raises:
        ParameterError: Anything else.
    """
    if value is None:
        return DEFAULT_LATENCY_POLICY
    if not isinstance(value, str) or value not in LATENCY_POLICIES:
        raise ParameterError(f"latency_policy must be one of {LATENCY_POLICIES}, got {value!r}")
    return value


class LatencyRule:
    """The latency rule of one run (module docstring).

    Args:
        robot: The controller's arm (the kinematic prediction integrates on it).
        policy: One of :data:`LATENCY_POLICIES` (None: :data:`DEFAULT_LATENCY_POLICY`).
        delay_periods: The latency L in whole control periods (>= 0).
        period: The control period h, s.

    Attributes:
        policy: The policy.
        latency: L = ``delay_periods * period``, s.

    Raises:
        ParameterError: An unknown policy, a negative or non-integer delay, a bad robot.
    """

    def __init__(self, robot: RobotModel, policy: str | None, delay_periods: int, period: float) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if isinstance(delay_periods, bool) or not isinstance(delay_periods, numbers.Integral) or delay_periods < 0:
            raise ParameterError(f"delay_periods must be a whole number of periods >= 0, got {delay_periods!r}")
        self.policy: str = latency_policy(policy)
        self.latency: float = int(delay_periods) * float(period)
        self._model: pin.Model = robot.model
        self._nq: int = robot.nq
        self._nv: int = robot.nv
        self._predicts: bool = self.policy == "predict" and self.latency > 0.0

    @property
    def is_identity(self) -> bool:
        """True when the rule gives every sample unchanged (no latency, or the ``"sample"`` policy without observer)."""
        return not self._predicts

    def applied_time(self, t_sample: float) -> float:
        """:math:`t_a = t_s + L`, s: the time the torque of a sample of ``t_sample`` is applied (the present)."""
        return t_sample + self.latency

    def velocity_sample(self, q: np.ndarray, v: np.ndarray, t_sample: float) -> tuple[np.ndarray, np.ndarray, float]:
        """What the controller gets of a measured ``(q (nq,), v (nv,) rad/s)`` of ``t_sample`` s, no observer.

        ``"sample"``: the sample itself. ``"predict"``: ``(q (+) L v, v, t_s + L)``.

        Raises:
            DimensionError: Under ``"predict"``, a q or v of the wrong shape.
            NonFiniteError: Under ``"predict"``, a non-finite q or v (the controller checks the rest).
        """
        if not self._predicts:
            return q, v, t_sample
        q_now = pin.integrate(self._model, as_vector(q, "q", self._nq), self.latency * as_vector(v, "v", self._nv))
        return q_now, v, t_sample + self.latency

    def observed(self, observer: ObserverRunner, t_sample: float) -> tuple[np.ndarray, np.ndarray, float]:
        """What the controller gets after ``observer.observe`` read a sample of ``t_sample`` s: ``(q, p, t)``.

        ``"predict"``: the estimator's estimate of the present ``(q_hat, p_hat)`` at ``t_s + L``;
        ``"sample"``: its estimate at the sample's time (``sample_estimate``) at ``t_s``. Any
        :class:`~pbsmc_robot.observers.estimator.ObserverRunner` (``"eso"`` or ``"kinematic"``).
        """
        if self.policy == "predict":
            return observer.q_hat, observer.p_hat, t_sample + self.latency
        q, p = observer.sample_estimate
        return q, p, t_sample


__all__ = ["DEFAULT_LATENCY_POLICY", "LATENCY_POLICIES", "LatencyRule", "latency_policy"]
