r"""What a controller shows of its last step, and the protocol :func:`pbsmc_robot.simulate` drives.

:class:`ControlStep` holds read-only views of the controller's own arrays: reading it
costs nothing in the control step, and it shows the next step's values once that step
runs (copy what you keep). Quantities a controller does not have are ``None``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


def read_only(x: np.ndarray) -> np.ndarray:
    """A read-only view of ``x`` (the owner keeps writing through ``x``)."""
    view = x.view()
    view.flags.writeable = False
    return view


class ControlStep:
    r"""The last control step of a controller (read-only views, no copies).

    Attributes:
        tau: Joint torque, ``(nv,)``, N m.
        q_d: Desired configuration sampled at that step, ``(nq,)`` (the trajectory's array).
        q_err: :math:`\tilde q = q \ominus q^d`, ``(nv,)``.
        sigma: Sliding variable :math:`\sigma`, ``(nv,)``, or None.
        grad_potential: The gradient the torque used: :math:`\nabla U(\sigma)`, or the
            implicit step's g, ``(nv,)``, or None.
        eta: :math:`\eta = T^\top p`, ``(nv,)``, or None.
        eta_d: :math:`\eta^d = T^{-1}\dot q^d`, ``(nv,)``, or None.
        eta_err: :math:`\tilde\eta = \eta - \eta^d`, ``(nv,)``, or None.
        Lambda: :math:`\tilde\Lambda` (``def:Lambda_tilde``), ``(nv, nv)``, or None.
        T: The momentum factor :math:`T(q)`, ``(nv, nv)``, or None.
        sigma_predicted: Implicit law: the sigma predicted for the next sample, or None.
        disturbance_estimate: Implicit law: :math:`\hat d_k` (1/s), or None.
        torque_delta: What the controller's torque and rate limits changed (commanded less the
            law's torque), ``(nv,)``, N m, or None.
    """

    __slots__ = (
        "Lambda",
        "T",
        "_potential",
        "disturbance_estimate",
        "eta",
        "eta_d",
        "eta_err",
        "grad_potential",
        "q_d",
        "q_err",
        "sigma",
        "sigma_predicted",
        "tau",
        "torque_delta",
    )

    def __init__(
        self,
        tau: np.ndarray,
        q_d: np.ndarray,
        q_err: np.ndarray,
        *,
        sigma: np.ndarray | None = None,
        grad_potential: np.ndarray | None = None,
        potential: np.ndarray | None = None,
        eta: np.ndarray | None = None,
        eta_d: np.ndarray | None = None,
        eta_err: np.ndarray | None = None,
        Lambda: np.ndarray | None = None,
        T: np.ndarray | None = None,
        sigma_predicted: np.ndarray | None = None,
        disturbance_estimate: np.ndarray | None = None,
        torque_delta: np.ndarray | None = None,
    ) -> None:
        """``potential`` is a ``(1,)`` view holding U(sigma); every array is stored as a read-only view."""

        def ro(x: np.ndarray | None) -> np.ndarray | None:
            return None if x is None else read_only(x)

        self.tau = read_only(tau)
        self.q_d = q_d
        self.q_err = read_only(q_err)
        self.sigma = ro(sigma)
        self.grad_potential = ro(grad_potential)
        self._potential = ro(potential)
        self.eta = ro(eta)
        self.eta_d = ro(eta_d)
        self.eta_err = ro(eta_err)
        self.Lambda = ro(Lambda)
        self.T = ro(T)
        self.sigma_predicted = ro(sigma_predicted)
        self.disturbance_estimate = ro(disturbance_estimate)
        self.torque_delta = ro(torque_delta)

    @property
    def potential(self) -> float | None:
        r""":math:`U(\sigma)` of the step, or None."""
        return None if self._potential is None else float(self._potential[0])

    def __repr__(self) -> str:
        have = [name for name in self.__slots__ if not name.startswith("_") and getattr(self, name) is not None]
        return f"ControlStep({', '.join(have)})"


@runtime_checkable
class Controller(Protocol):
    """What :func:`pbsmc_robot.simulate` drives: anything with ``compute(q, p, t)`` and a ``period``.

    The library's controllers and baselines are :class:`ObservedController` s as well; the
    simulator records their steps through ``last_step``. A plain controller is simulated
    too, with its internal quantities recorded as NaN.
    """

    @property
    def period(self) -> float:
        """Control period h, s: the simulator calls :meth:`compute` every h and holds its torque."""
        ...

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` (N m) at configuration q, momentum p = M v, time t."""
        ...


@runtime_checkable
class ObservedController(Controller, Protocol):
    """A :class:`Controller` with velocity feedback, a reset and a view of its last step."""

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` from joint velocities v (``feedback="velocity"``)."""
        ...

    def reset(self) -> None:
        """Forget the previous step (a simulation starts with it)."""
        ...

    @property
    def last_step(self) -> ControlStep:
        """Read-only views of the last step's quantities."""
        ...
