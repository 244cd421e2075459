r"""The record of one control step, and the protocol :func:`pbsmc_robot.simulation.simulator.simulate` drives.

:class:`ControlStep` is the one record of a step. A controller's ``last_step`` holds
read-only views of its own arrays: reading it costs nothing in the control step, and it shows
the next step's values once that step runs. :meth:`ControlStep.copy` (what
``controller.diagnostics(q, p, t)`` returns) is the same record with copies that outlive the
next step, plus what is not formed in the control step: D and the controller's counters.
Quantities a controller does not have are ``None``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from pbsmc_robot.model import RobotModel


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
        D: :math:`D(q, \eta)` (``Square_PH_sys``), ``(nv, nv)``: in copies from ``diagnostics()``, else None.
        clock_restarts: Calls so far that restarted the estimate because of their timing (copies from
            ``diagnostics()``, else None).
        implausible_inputs: Steps so far whose state broke the input guard (``"warn"`` policy; copies, else None).
        limited_steps: Steps so far whose torque the limits changed (copies, else None).

    Derived: :attr:`potential`, :attr:`hamiltonian`, :attr:`lambda_min`.
    """

    # tau, q_d and q_err are always arrays. Every other quantity is an ndarray, or None where a
    # controller does not have it (a baseline's sigma, the explicit law's estimate): typed Any so
    # that a tracking controller's record reads as arrays without a cast at each use.
    tau: np.ndarray
    q_d: np.ndarray
    q_err: np.ndarray
    sigma: Any
    grad_potential: Any
    eta: Any
    eta_d: Any
    eta_err: Any
    Lambda: Any
    T: Any
    sigma_predicted: Any
    disturbance_estimate: Any
    torque_delta: Any
    D: Any
    clock_restarts: int | None
    implausible_inputs: int | None
    limited_steps: int | None

    __slots__ = (
        "D",
        "Lambda",
        "T",
        "_potential",
        "clock_restarts",
        "disturbance_estimate",
        "eta",
        "eta_d",
        "eta_err",
        "grad_potential",
        "implausible_inputs",
        "limited_steps",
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
        D: np.ndarray | None = None,
        clock_restarts: int | None = None,
        implausible_inputs: int | None = None,
        limited_steps: int | None = None,
    ) -> None:
        """``potential`` is a ``(1,)`` array holding U(sigma); every array is stored as a read-only view."""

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
        self.D = ro(D)
        self.clock_restarts = clock_restarts
        self.implausible_inputs = implausible_inputs
        self.limited_steps = limited_steps

    @property
    def potential(self) -> float | None:
        r""":math:`U(\sigma)` of the step, or None."""
        return None if self._potential is None else float(self._potential[0])

    @property
    def hamiltonian(self) -> float:
        r""":math:`\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)` (``SMC_Error_PH_sys``); NaN without them."""
        potential = self.potential
        if potential is None or self.eta_err is None:
            return math.nan
        return 0.5 * float(self.eta_err @ self.eta_err) + potential

    @property
    def lambda_min(self) -> float:
        r"""Smallest eigenvalue of :math:`\tilde\Lambda`; NaN without it."""
        return math.nan if self.Lambda is None else float(np.linalg.eigvalsh(self.Lambda)[0])

    def copy(self, **extra: Any) -> ControlStep:
        """The same record with copies of its arrays (they outlive the next step); ``extra`` sets D and the counters."""

        def cp(x: np.ndarray | None) -> np.ndarray | None:
            return None if x is None else np.array(x)

        fields: dict[str, Any] = {name: getattr(self, name) for name in ("clock_restarts", "implausible_inputs",
                                                                          "limited_steps")}  # fmt: skip
        fields.update(extra)
        return ControlStep(
            np.array(self.tau), np.array(self.q_d), np.array(self.q_err), sigma=cp(self.sigma),
            grad_potential=cp(self.grad_potential), potential=cp(self._potential), eta=cp(self.eta),
            eta_d=cp(self.eta_d), eta_err=cp(self.eta_err), Lambda=cp(self.Lambda), T=cp(self.T),
            sigma_predicted=cp(self.sigma_predicted), disturbance_estimate=cp(self.disturbance_estimate),
            torque_delta=cp(self.torque_delta), D=fields.pop("D", cp(self.D)), **fields,
        )  # fmt: skip

    def __repr__(self) -> str:
        have = [name for name in self.__slots__ if not name.startswith("_") and getattr(self, name) is not None]
        return f"ControlStep({', '.join(have)})"


@runtime_checkable
class Controller(Protocol):
    """What :func:`~.simulator.simulate` drives: anything with ``compute(q, p, t)``, a ``period`` and a ``robot``.

    The library's controllers and baselines are :class:`ObservedController` s as well; the
    simulator records their steps through ``last_step``. A plain controller is simulated
    too, with its internal quantities recorded as NaN.
    """

    @property
    def period(self) -> float:
        """Control period h, s: the simulator calls :meth:`compute` every h and holds its torque."""
        ...

    @property
    def robot(self) -> RobotModel:
        """The controller's model of the arm: the simulator's default plant and the arm of its records."""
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
