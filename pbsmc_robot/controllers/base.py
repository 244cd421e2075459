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
from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import (
    DimensionError,
    LambdaNotPositiveWarning,
    NonFiniteError,
    ParameterError,
    PbsmcError,
    PbsmcWarning,
)
from pbsmc_robot.model import RobotModel, factor_code
from pbsmc_robot.potentials import PYTHON, Potential
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface
from pbsmc_robot.trajectories import Trajectory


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
        self._mats, self._vecs = law.workspace(n)
        self._vecs[momentum.DAMPING] = robot.damping
        self._mats[law.PHI_ETA] = np.eye(n)
        self._fused = isinstance(surface, LinearSurface) and potential.kind != PYTHON
        phi_q_diagonal = False
        if isinstance(surface, LinearSurface):
            self._mats[law.PHI_Q] = surface.K
            phi_q_diagonal = bool(np.all(surface.K == np.diag(np.diag(surface.K))))
        self._implicit_step = implicit_step
        period, horizon, gain = implicit_step if implicit_step is not None else (0.0, 0.0, 0.0)
        self._config = law.configuration(
            self._factor_code, self._law_code, potential.kind, potential.params, phi_q_diagonal, robot.is_euclidean,
            implicit_step is not None, period, horizon, gain,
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
        self._buffers = (robot._M, robot._U, robot._D, robot._C, robot._g)
        self._sample_trajectory(0.0)

    def _set_damping_d(self, damping_d: np.ndarray) -> None:
        self._mats[law.DAMPING_D] = damping_d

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
        mats, vecs = self._mats, self._vecs
        implicit_law = self._implicit_step is not None
        lam = mats[law.LAMBDA].copy()
        eta_err = vecs[momentum.ETA_ERR].copy()
        potential = float(vecs[law.POTENTIAL, 0])
        return ControllerDiagnostics(
            q_err=vecs[law.Q_ERR].copy(),
            eta=vecs[momentum.ETA].copy(),
            eta_d=vecs[momentum.ETA_D].copy(),
            eta_err=eta_err,
            sigma=vecs[law.SIGMA].copy(),
            grad_potential=vecs[law.GRAD_U].copy(),
            potential=potential,
            hamiltonian=0.5 * float(eta_err @ eta_err) + potential,
            Lambda=lam,
            lambda_min=float(np.linalg.eigvalsh(lam)[0]),
            T=mats[momentum.T].copy(),
            D=self._damping_matrix(),
            tau=tau,
            sigma_predicted=vecs[law.SIGMA_PRED].copy() if implicit_law else None,
            disturbance_estimate=vecs[law.DHAT].copy() if implicit_law else None,
        )

    # --------------------------------------------------------------- internal
    def _damping_matrix(self) -> np.ndarray:
        out = np.zeros((self.robot.nv, self.robot.nv))
        momentum.d_matrix(self._factor_code, self._mats, self.robot._C, self.robot.damping, out)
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
        if self._implicit_step is not None:
            mode = self._step_mode(t)
            self._config[law.CFG_STEP_MODE] = mode
        self.robot.update_terms(q, x, velocity_given)
        if self._fused:
            # The kernel forms q~ = q - q_d itself on Euclidean arms (q~ by pin.difference otherwise).
            q_ref = q_d if self._euclidean else self._difference(self._pin_model, q_d, q)
            status = law.linear_surface_torque(
                *self._buffers, x, velocity_given, q, q_ref, qd_d, qdd_d, self._config, self._mats, self._vecs
            )
        else:
            q_err = self._difference(self._pin_model, q_d, q)
            self._vecs[law.Q_ERR] = q_err
            status = self._general_step(q_err, x, velocity_given, qd_d, qdd_d)
        if status:
            self._handle_status(status, q, x, t, velocity_given, (q_d, qd_d, qdd_d))
        if self._implicit_step is not None:
            self._t_last = t
            if mode != law.STEP_REPEAT:
                self._repeat_mode = law.STEP_RESET if mode == law.STEP_RESET else law.STEP_REPEAT
        return self._vecs[law.TAU]

    def _step_mode(self, t: float) -> float:
        """How the implicit law's estimate moves at time t (one period on, a repeat, or a restart)."""
        t_last = self._t_last
        if t_last is None:
            return law.STEP_RESET
        if t == t_last:
            return self._repeat_mode
        period = self._config[law.CFG_PERIOD]
        if abs(t - t_last - period) <= 1e-6 * period:
            return law.STEP_ADVANCE
        return law.STEP_RESET

    def _general_step(
        self, q_err: np.ndarray, x: np.ndarray, velocity_given: bool, qd_d: np.ndarray, qdd_d: np.ndarray
    ) -> int:
        robot = self.robot
        mats, vecs = self._mats, self._vecs
        status = momentum.momentum_state(
            robot._M, robot._U, robot._D, robot._C, x, velocity_given, qd_d, self._factor_code,
            self._law_code == law.KPES, mats, vecs,
        )  # fmt: skip
        if status != momentum.STATUS_OK:
            return int(status)
        if not (np.all(np.isfinite(q_err)) and np.all(np.isfinite(vecs[momentum.ETA_ERR]))):
            return momentum.STATUS_NONFINITE
        sigma, phi_q, phi_eta = self.surface.evaluate(q_err, vecs[momentum.ETA_ERR].copy())
        vecs[law.SIGMA] = sigma
        mats[law.PHI_Q] = phi_q
        mats[law.PHI_ETA] = phi_eta
        grad = np.asarray(self.potential.gradient(vecs[law.SIGMA].copy()), dtype=float)
        if grad.shape != (robot.nv,):
            raise DimensionError("potential gradient", (robot.nv,), grad.shape)
        vecs[law.GRAD_U] = grad
        vecs[law.POTENTIAL, 0] = float(self.potential.value(vecs[law.SIGMA].copy()))
        identity = isinstance(self.surface, LinearSurface)
        return int(law.tracking_torque(mats, vecs, qdd_d, robot._g, identity, self._config))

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
        robot.raise_for_status(status & momentum.STATUS_SINGULAR)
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
            lam_min = float(np.linalg.eigvalsh(self._mats[law.LAMBDA])[0])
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
    arr = np.asarray(damping, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    elif arr.ndim == 1:
        arr = np.diag(as_vector(arr, "damping", n))
    if arr.shape != (n, n):
        raise DimensionError("damping", (n, n), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError("damping", np.flatnonzero(~np.isfinite(arr.ravel())))
    return np.ascontiguousarray(arr)
