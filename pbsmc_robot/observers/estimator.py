"""What every state estimator of :mod:`pbsmc_robot.observers` is: its description and its running interface.

* :class:`Observer`: the frozen description (picklable, comparable) that
  :class:`~pbsmc_robot.simulation.measurement.Measurement` (``observer=``) and
  :class:`~pbsmc_robot.loop.ControlLoop` take; :meth:`Observer.start` runs it.
  :class:`~pbsmc_robot.observers.state.StateObserver` (the model-based ``"eso"``) and
  :class:`~pbsmc_robot.observers.kinematic.KinematicObserver` (the model-free ``"kinematic"``) are its two.
* :class:`ObserverRunner`: the running estimator of one run. The measurement chain and the loop
  drive it through these calls only: :meth:`ObserverRunner.reset` at a run's first sample, then
  every period :meth:`ObserverRunner.observe` and :meth:`ObserverRunner.command` (or, in a real
  loop, :meth:`ObserverRunner.command_stale` after a stale sample); the latency rule reads the
  present estimate or :attr:`ObserverRunner.sample_estimate`; the sampled-loop check its
  :meth:`ObserverRunner.snapshot` and :meth:`ObserverRunner.restore`
  (:mod:`pbsmc_robot.state_vector`). :class:`~pbsmc_robot.observers.state.StateObserverRunner` and
  :class:`~pbsmc_robot.observers.kinematic.KinematicObserverRunner` satisfy it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from pbsmc_robot.state_vector import StateSnapshot

if TYPE_CHECKING:
    from pbsmc_robot.model import RobotModel


class ObserverRunner(Protocol):
    """A running estimate of the present ``(q, p)`` from delayed encoder readings (docs/observer.md).

    Attributes:
        period: h, s.
        delay_periods: n: a reading is of the sample n periods ago.
    """

    period: float
    delay_periods: int

    def reset(self, q0: np.ndarray, v0: np.ndarray | None = None, *, p0: np.ndarray | None = None) -> None:
        """Start from ``q0 (nq,)`` and ``v0 (nv,)`` rad/s, or the momentum ``p0 (nv,)`` N m s (default at rest)."""
        ...

    def observe(self, q_meas: np.ndarray, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Read a measured q ``(nq,)`` (of ``delay_periods`` ago; at ``t`` s if given): ``(q_hat, p_hat)`` now."""
        ...

    def command(self, tau: np.ndarray) -> None:
        """The torque ``(nv,)`` N m commanded after the last :meth:`observe`."""
        ...

    def command_stale(self, tau: np.ndarray) -> None:
        """The torque ``(nv,)`` N m of a period without a fresh reading (timestamps only)."""
        ...

    @property
    def started(self) -> bool:
        """Whether :meth:`reset` has given the estimator a state."""
        ...

    @property
    def q_hat(self) -> np.ndarray:
        """The estimated configuration now, ``(nq,)``."""
        ...

    @property
    def p_hat(self) -> np.ndarray:
        """The estimated momentum now, ``(nv,)`` N m s."""
        ...

    @property
    def v_hat(self) -> np.ndarray:
        """The estimated velocity now, ``(nv,)`` rad/s."""
        ...

    @property
    def sample_estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The corrected estimate ``(q (nq,), p (nv,) N m s)`` at the last reading's sample time (copies)."""
        ...

    def snapshot(self) -> StateSnapshot:
        """The estimator's state on the fixed-period path (:mod:`pbsmc_robot.state_vector`)."""
        ...

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed)."""
        ...


@dataclass(frozen=True, kw_only=True)
class Observer(ABC):
    """The description of a state estimator (module docstring): what a run starts, at any period."""

    @abstractmethod
    def start(self, robot: RobotModel, period: float, delay_periods: int = 0) -> ObserverRunner:
        """The running estimator of one run on ``robot`` (the controller's model) at ``period`` s.

        ``delay_periods``: the sensor's delay n (a reading is of the sample n periods ago).

        Raises:
            ParameterError: A bad robot, period or delay, or a bandwidth the period does not admit.
        """

    @abstractmethod
    def bandwidth_at(self, period: float) -> float:
        """The bandwidth w_o (rad/s) the estimator runs at with the control period ``period`` s.

        Raises:
            ParameterError: A period that is not positive and finite.
        """

    @abstractmethod
    def gains_at(self, period: float) -> tuple[float, float, float]:
        """The correction gains ``(l_1, l_2 [1/s], l_3 [1/s^2])`` at the control period ``period`` s.

        Raises:
            ParameterError: A period that is not positive and finite, or one the bandwidth is too high for.
        """


__all__ = ["Observer", "ObserverRunner"]
