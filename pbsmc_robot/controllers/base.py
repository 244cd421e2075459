r"""Controller base: one control step from (q, p, t) to joint torques.

The data flow of every controller in this package:

.. code-block:: text

    (q, p, t) -> RobotModel: M, U D U^T, C(q, v), g(q)         v = M^-1 p
              -> trajectory: q_d, qd_d, qdd_d
              -> error: q~ = q (-) q_d (pin.difference)
              -> momentum kernel: R, T, Z, D, eta = T^T p, eta_d = R qd_d, eta~
              -> surface: sigma, dphi/dq~, dphi/deta~
              -> potential: grad U(sigma)
              -> law kernel: v, u (Feedback_Org2Err), tau = u + g

A linear surface with a compiled potential runs the last four arrows in one
compiled call (:func:`pbsmc_robot.law.linear_surface_torque`); any other surface or
potential takes the general path through the same kernels with the surface and
the potential evaluated in Python in between. Both paths give the same torque.
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pbsmc_robot import law, momentum
from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.exceptions import (
    DimensionError,
    LambdaNotPositiveWarning,
    NonFiniteError,
    ParameterError,
    PbsmcError,
    PbsmcWarning,
)
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import PYTHON, Potential
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface
from pbsmc_robot.trajectories import Trajectory
from pbsmc_robot.transform import factor_code


@dataclass(frozen=True)
class ControllerDiagnostics:
    r"""Internal quantities of one control step (all copies).

    Attributes:
        q_err: :math:`\tilde q = q \ominus q^d`, ``(nv,)``.
        eta: :math:`\eta = T^\top p`, ``(nv,)``.
        eta_d: :math:`\eta^d = T^{-1}\dot q^d`, ``(nv,)``.
        eta_err: :math:`\tilde\eta = \eta - \eta^d`, ``(nv,)``.
        sigma: Sliding variable :math:`\sigma = \phi(\tilde q, \tilde\eta)`, ``(nv,)``.
        grad_potential: :math:`\nabla_\sigma U(\sigma)`, ``(nv,)``.
        potential: :math:`U(\sigma)`.
        hamiltonian: :math:`\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)` (``SMC_Error_PH_sys``).
        Lambda: :math:`\tilde\Lambda` (``def:Lambda_tilde``), ``(nv, nv)``.
        lambda_min: Smallest eigenvalue of :math:`\tilde\Lambda`.
        T: Momentum factor :math:`T(q)`, ``(nv, nv)``.
        D: :math:`D(q, \eta)`, ``(nv, nv)``.
        tau: Joint torque, ``(nv,)``, N m.
        sigma_predicted: Implicit law only (else None): the sigma predicted for the next
            sample, :math:`\sigma_k + h(\hat d_k - \tilde\Lambda g)`, ``(nv,)``.
        disturbance_estimate: Implicit law only (else None): :math:`\hat d_k`, the
            disturbance seen in sigma coordinates, ``(nv,)``, 1/s.
    """

    q_err: np.ndarray
    eta: np.ndarray
    eta_d: np.ndarray
    eta_err: np.ndarray
    sigma: np.ndarray
    grad_potential: np.ndarray
    potential: float
    hamiltonian: float
    Lambda: np.ndarray
    lambda_min: float
    T: np.ndarray
    D: np.ndarray
    tau: np.ndarray
    sigma_predicted: np.ndarray | None = None
    disturbance_estimate: np.ndarray | None = None


class TrackingController(ABC):
    """Shared machinery of the momentum-coordinate tracking laws (PBSMC, KPES).

    Subclasses fix the law code and its parameters. Not thread-safe: each
    controller owns a workspace (and uses its robot's ``pin.Data``).
    """

    _law_code: int = law.PBSMC

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        surface: SlidingSurface,
        potential: Potential,
        factor: str = "cholesky",
        *,
        implicit_step: tuple[float, float, float] | None = None,
    ) -> None:
        """Shared set-up; ``implicit_step`` is ``(period, horizon, disturbance_gain)`` or None."""
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if not isinstance(surface, SlidingSurface):
            raise ParameterError(f"surface must be a SlidingSurface, got {type(surface).__name__}")
        if not isinstance(potential, Potential):
            raise ParameterError(f"potential must be a Potential, got {type(potential).__name__}")
        if not callable(trajectory):
            raise ParameterError("trajectory must be callable: t -> (q_d, qd_d, qdd_d)")
        if surface.n != robot.nv:
            raise DimensionError("surface", (robot.nv,), (surface.n,), "surface size must equal nv")
        self.robot = robot
        self.trajectory = trajectory
        self.surface = surface
        self.potential = potential
        self.factor = factor
        self._factor_code = factor_code(factor)
        n = robot.nv
        self._mats, self._vecs = law.allocate(n)
        ws = self._ws = law.views(self._mats, self._vecs)
        ws.momentum.damping[:] = robot.damping
        ws.phi_eta[:] = np.eye(n)
        self._fused = isinstance(surface, LinearSurface) and potential.kind != PYTHON
        phi_q_diagonal = False
        if isinstance(surface, LinearSurface):
            ws.phi_q[:] = surface.K
            phi_q_diagonal = bool(np.all(surface.K == np.diag(np.diag(surface.K))))
        self._implicit_step = implicit_step
        period, horizon, gain = implicit_step if implicit_step is not None else (0.0, 0.0, 0.0)
        self._period = period
        self._config = law.configuration(
            self._factor_code, self._law_code, potential.kind, potential.params, phi_q_diagonal, robot.is_euclidean,
            implicit_step is not None, period, horizon, gain,
        )  # fmt: skip
        mws = ws.momentum
        implicit_law = implicit_step is not None
        self._last_step = ControlStep(
            ws.tau, np.full(robot.nq, np.nan), ws.q_err, sigma=ws.sigma, grad_potential=ws.grad,
            potential=ws.potential, eta=mws.eta, eta_d=mws.eta_d, eta_err=mws.eta_err, Lambda=ws.Lambda, T=mws.T,
            sigma_predicted=ws.sigma_pred if implicit_law else None,
            disturbance_estimate=ws.dhat if implicit_law else None,
        )  # fmt: skip
        self._t_last: float | None = None
        self._repeat_mode = law.STEP_RESET
        self._euclidean = robot.is_euclidean
        self.lambda_violations = 0
        """Number of control steps at which Lambda~ was found not positive definite."""
        self._shape_q = (robot.nq,)
        self._shape_v = (robot.nv,)
        self._pin_model = robot.model
        self._difference = pin.difference
        self._terms = robot.terms
        self._sample_trajectory(0.0)

    def _set_damping_d(self, damping_d: np.ndarray) -> None:
        self._ws.damping_d[:] = damping_d

    @property
    def last_step(self) -> ControlStep:
        """Read-only views of the last control step's quantities (no copies; the next step overwrites them)."""
        return self._last_step

    # ---------------------------------------------------------------- public
    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` (N m) at configuration q, momentum p (``p = M v``), time t.

        Raises:
            DimensionError: q not ``(nq,)``, p not ``(nv,)``, or a trajectory sample of wrong shape.
            NonFiniteError: NaN or inf in the inputs.
            SingularInertiaError: M(q) not positive definite.
        """
        return self._step(q, p, t, velocity_given=False).copy()

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` from joint velocities v (rad/s) instead of momenta."""
        return self._step(q, v, t, velocity_given=True).copy()

    def reset(self) -> None:
        """Forget the previous step: the implicit law's estimate starts again at zero."""
        self._t_last = None
        self._repeat_mode = law.STEP_RESET

    def diagnostics(self, q: np.ndarray, p: np.ndarray, t: float) -> ControllerDiagnostics:
        """The internal quantities of :meth:`compute` at the same inputs.

        Called at the time of the previous call, it recomputes that step from the same prior
        state (the implicit law's estimate does not advance twice).
        """
        tau = self._step(q, p, t, velocity_given=False).copy()
        ws = self._ws
        mws = ws.momentum
        implicit_law = self._implicit_step is not None
        lam = ws.Lambda.copy()
        eta_err = mws.eta_err.copy()
        potential = float(ws.potential[0])
        return ControllerDiagnostics(
            q_err=ws.q_err.copy(),
            eta=mws.eta.copy(),
            eta_d=mws.eta_d.copy(),
            eta_err=eta_err,
            sigma=ws.sigma.copy(),
            grad_potential=ws.grad.copy(),
            potential=potential,
            hamiltonian=0.5 * float(eta_err @ eta_err) + potential,
            Lambda=lam,
            lambda_min=float(np.linalg.eigvalsh(lam)[0]),
            T=mws.T.copy(),
            D=self._damping_matrix(),
            tau=tau,
            sigma_predicted=ws.sigma_pred.copy() if implicit_law else None,
            disturbance_estimate=ws.dhat.copy() if implicit_law else None,
        )

    # --------------------------------------------------------------- internal
    def _damping_matrix(self) -> np.ndarray:
        out = np.zeros((self.robot.nv, self.robot.nv))
        momentum.d_matrix(self._factor_code, self._ws.momentum, self._terms.C, out)
        return out

    def _sample_trajectory(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        try:
            q_d, qd_d, qdd_d = self.trajectory(t)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"a trajectory must return (q_d, qd_d, qdd_d): {exc}") from exc
        q_d = np.asarray(q_d, dtype=float)
        qd_d = np.asarray(qd_d, dtype=float)
        qdd_d = np.asarray(qdd_d, dtype=float)
        if q_d.shape != self._shape_q or qd_d.shape != self._shape_v or qdd_d.shape != self._shape_v:
            for name, arr, shape in (
                ("trajectory q_d", q_d, self._shape_q),
                ("trajectory qd_d", qd_d, self._shape_v),
                ("trajectory qdd_d", qdd_d, self._shape_v),
            ):
                if arr.shape != shape:
                    raise DimensionError(name, shape, arr.shape)
        return q_d, qd_d, qdd_d

    def _step(self, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        x = np.asarray(x, dtype=float)
        if q.shape != self._shape_q:
            raise DimensionError("q", self._shape_q, q.shape)
        if x.shape != self._shape_v:
            raise DimensionError("v" if velocity_given else "p", self._shape_v, x.shape)
        if not math.isfinite(t):
            raise NonFiniteError("t", [0])
        q_d, qd_d, qdd_d = self._sample_trajectory(t)
        mode = self._step_mode(t) if self._implicit_step is not None else law.STEP_RESET
        self._last_step.q_d = q_d
        self.robot.update_terms(q, x, velocity_given)
        if self._fused:
            # The kernel forms q~ = q - q_d itself on Euclidean arms (q~ by pin.difference otherwise).
            q_ref = q_d if self._euclidean else self._difference(self._pin_model, q_d, q)
            status = law.linear_surface_torque(
                *self._terms, x, velocity_given, q, q_ref, qd_d, qdd_d, mode, self._config, self._mats, self._vecs
            )
        else:
            q_err = self._difference(self._pin_model, q_d, q)
            self._ws.q_err[:] = q_err
            status = self._general_step(q_err, x, velocity_given, qd_d, qdd_d, mode)
        if status:
            self._handle_status(status, q, x, t, velocity_given, (q_d, qd_d, qdd_d))
        if self._implicit_step is not None:
            self._t_last = t
            if mode != law.STEP_REPEAT:
                self._repeat_mode = law.STEP_RESET if mode == law.STEP_RESET else law.STEP_REPEAT
        return self._ws.tau

    def _step_mode(self, t: float) -> int:
        """How the implicit law's estimate moves at time t (one period on, a repeat, or a restart)."""
        t_last = self._t_last
        if t_last is None:
            return law.STEP_RESET
        if t == t_last:
            return self._repeat_mode
        period = self._period
        if abs(t - t_last - period) <= 1e-6 * period:
            return law.STEP_ADVANCE
        return law.STEP_RESET

    def _general_step(
        self, q_err: np.ndarray, x: np.ndarray, velocity_given: bool, qd_d: np.ndarray, qdd_d: np.ndarray, mode: int
    ) -> int:
        terms, ws = self._terms, self._ws
        mats, vecs, config = self._mats, self._vecs, self._config
        status = law.general_momentum(terms.M, terms.U, terms.D, terms.C, x, velocity_given, qd_d, config, mats, vecs)
        if status != momentum.STATUS_OK:
            return int(status)
        eta_err = ws.momentum.eta_err
        if not (np.all(np.isfinite(q_err)) and np.all(np.isfinite(eta_err))):
            return momentum.STATUS_NONFINITE
        sigma, phi_q, phi_eta = self.surface.evaluate(q_err, eta_err.copy())
        ws.sigma[:] = sigma
        ws.phi_q[:] = phi_q
        ws.phi_eta[:] = phi_eta
        grad = np.asarray(self.potential.gradient(ws.sigma.copy()), dtype=float)
        if grad.shape != (self.robot.nv,):
            raise DimensionError("potential gradient", (self.robot.nv,), grad.shape)
        ws.grad[:] = grad
        ws.potential[0] = float(self.potential.value(ws.sigma.copy()))
        identity = isinstance(self.surface, LinearSurface)
        return int(law.general_torque(terms.g, qdd_d, identity, mode, config, mats, vecs))

    def _handle_status(
        self,
        status: int,
        q: np.ndarray,
        x: np.ndarray,
        t: float,
        velocity_given: bool,
        sample: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> None:
        if status == momentum.STATUS_LAMBDA_NOT_PD:  # the common case, kept cheap (flat timing)
            self._count_lambda_violation(t)
            return
        robot = self.robot
        inputs = [("q", q), ("v" if velocity_given else "p", x)]
        inputs += list(zip(("trajectory q_d", "trajectory qd_d", "trajectory qdd_d"), sample, strict=True))
        for name, arr in inputs:
            arr = np.asarray(arr, dtype=float)
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr)))
        if status & momentum.STATUS_SINGULAR:
            raise robot.singular_inertia_error()
        if status & momentum.STATUS_NONFINITE:
            raise PbsmcError(
                f"the control law produced a non-finite torque at t = {t} from finite inputs "
                "(overflow in the potential or a nearly singular M(q))"
            )
        if status & momentum.STATUS_PROX_INEXACT:
            warnings.warn(
                f"the implicit reaching step did not meet its tolerance at t = {t:.6g}; the torque uses "
                "the solver's last iterate (finite). Please report the potential and Lambda~",
                PbsmcWarning,
                stacklevel=4,
            )
        if status & momentum.STATUS_LAMBDA_NOT_PD:
            self._count_lambda_violation(t)

    def _count_lambda_violation(self, t: float) -> None:
        self.lambda_violations += 1
        if self.lambda_violations == 1:
            lam_min = float(np.linalg.eigvalsh(self._ws.Lambda)[0])
            remedy = (
                "the implicit law used the positive part of Lambda~ in its step and torque"
                if self._implicit_step is not None
                else "sigma may not converge"
            )
            warnings.warn(
                f"Lambda~ is not positive definite at t = {t:.6g} (smallest eigenvalue {lam_min:.4g}): "
                f"Assumption asm_positive_Lambda_Tracking fails here; {remedy}. "
                "Check the gains with pbsmc_robot.check_surface or use factor='symmetric'. "
                "Warned once per controller; the count is in controller.lambda_violations",
                LambdaNotPositiveWarning,
                stacklevel=5,
            )

    @abstractmethod
    def __repr__(self) -> str: ...


def as_damping_matrix(damping: np.ndarray | float, n: int) -> np.ndarray:
    """Coerce a scalar, vector or matrix to an ``(n, n)`` damping matrix."""
    return as_square_matrix(damping, "damping", n)
