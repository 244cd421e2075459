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
compiled call (the law's ``linear`` kernel, :class:`pbsmc_robot.law.LawKernels`); any other
surface or potential takes the general path through the same kernels with the surface and
the potential evaluated in Python in between. Both paths give the same torque. Under the
implicit law a potential written in Python also solves its reaching step in Python
(:meth:`~pbsmc_robot.potentials.Potential.proximal`), between two compiled calls.
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pbsmc_robot import law
from pbsmc_robot.controllers.clock import StepClock, measured_interval
from pbsmc_robot.controllers.disturbance_observer import MomentumResidual
from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.discretization import ImplicitStep, positive_seconds
from pbsmc_robot.dynamics_data import DynamicsTerms
from pbsmc_robot.exceptions import (
    DimensionError,
    ImplausibleInputWarning,
    LambdaNotPositiveWarning,
    NonFiniteError,
    ParameterError,
    PbsmcError,
    PbsmcWarning,
)
from pbsmc_robot.guards import InputGuard, as_input_guard, as_limit
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import PYTHON, Potential
from pbsmc_robot.state_vector import StateSnapshot, join_snapshots, split_values
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface
from pbsmc_robot.trajectories import Trajectory
from pbsmc_robot.transform import factor_code

_Limit = float | np.ndarray | None
_Guard = InputGuard | str | None
_Sample = tuple[np.ndarray, np.ndarray, np.ndarray]
"""A trajectory sample ``(q_d, qd_d, qdd_d)``."""
_Timing = tuple[int, float, float]
"""A step's flags, the estimate's interval and the rate limit's (:meth:`~.clock.StepClock.plan`)."""

_cholesky_solve = pin.cholesky.solve

_as_float = np.asarray
"""``np.asarray(x, float)`` with the dtype positional: 70 ns against 250 ns as a keyword (measured, numpy 2)."""


class TrackingController(ABC):
    """Shared machinery of the momentum-coordinate tracking laws (PBSMC, KPES).

    Subclasses fix the law code and its parameters. Each controller owns its workspace
    and its own ``pin.Data`` (:meth:`~pbsmc_robot.model.RobotModel.dynamics_data`), so
    controllers on one :class:`RobotModel` can run in different threads; one controller
    must not be called from two threads at once.

    A step is all or nothing: a call that raises leaves the controller exactly as it was
    before it (the estimate, the prediction, the last time, the counters and ``last_step``).
    """

    _law: int = law.PBSMC
    """The subclass's law (:data:`pbsmc_robot.law.PBSMC` or ``KPES``), the configuration's ``law``."""

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        surface: SlidingSurface,
        potential: Potential,
        factor: str = "cholesky",
        *,
        period: float,
        implicit_step: ImplicitStep | None = None,
        torque_limit: float | np.ndarray | None = None,
        torque_rate_limit: float | np.ndarray | None = None,
        input_guard: InputGuard | str | None = None,
        hold_stale: bool = True,
        momentum_observer: ArrayLike | None = None,
    ) -> None:
        """Shared set-up: ``period`` (s) is the control period h; ``implicit_step`` the implicit law's step.

        The limits, the guard, ``hold_stale`` and ``momentum_observer`` are those of
        :class:`~pbsmc_robot.PBSMCController`.
        """
        _check_parts(robot, trajectory, surface, potential)
        self.robot = robot
        self.trajectory = trajectory
        self.surface = surface
        self.potential = potential
        self.factor = factor
        self._factor_code = factor_code(factor)
        self._implicit_step = implicit_step
        self._period = positive_seconds("period", period if implicit_step is None else implicit_step.period)
        self._set_limits_and_guard(torque_limit, torque_rate_limit, input_guard)
        self._allocate_workspace()
        self._config = self._configuration()
        self._last_step = self._step_record()
        self._start_loop_state(hold_stale)
        self._bind_dynamics()
        self._bind_kernels()
        self._observer = (
            None if momentum_observer is None else MomentumResidual(robot, momentum_observer, period=self._period)
        )
        self._sample_trajectory(0.0)

    # ------------------------------------------------------------- set-up steps
    def _set_limits_and_guard(self, torque_limit: _Limit, torque_rate_limit: _Limit, guard: _Guard) -> None:
        n = self.robot.nv
        self.torque_limit = as_limit(torque_limit, "torque_limit", n, "N m")
        """Torque limit ``(nv,)`` (N m) the commanded torque never exceeds, or None."""
        self.torque_rate_limit = as_limit(torque_rate_limit, "torque_rate_limit", n, "N m/s")
        """Torque-rate limit ``(nv,)`` (N m/s) between consecutive commands, or None."""
        self.input_guard = as_input_guard(guard)
        """The :class:`~pbsmc_robot.guards.InputGuard` of the measured state."""
        self._bounds = self.input_guard.bounds(self.robot)

    def _allocate_workspace(self) -> None:
        """The workspace (:mod:`pbsmc_robot.kernels.workspace`) with what is set once: D0, K, the limits, the guard."""
        robot, bounds, n = self.robot, self._bounds, self.robot.nv
        self._mats, self._vecs = law.allocate(n)
        ws = self._ws = law.views(self._mats, self._vecs)
        ws.momentum.damping[:] = robot.damping
        ws.phi_eta[:] = np.eye(n)
        ws.torque_max[:] = np.inf if self.torque_limit is None else self.torque_limit
        ws.torque_rate_max[:] = np.inf if self.torque_rate_limit is None else self.torque_rate_limit
        ws.velocity_max[:] = bounds.velocity_max
        ws.position_lower[:] = bounds.position_lower
        ws.position_upper[:] = bounds.position_upper
        ws.position_index[:] = bounds.position_index
        if isinstance(self.surface, LinearSurface):
            ws.phi_q[:] = self.surface.K
        self._fused = isinstance(self.surface, LinearSurface) and self.potential.kind != PYTHON
        self._python_reaching = self.potential.kind == PYTHON and self._implicit_step is not None
        self._saved_mats = self._mats.copy()
        self._saved_vecs = self._vecs.copy()
        self._saved_ws = law.views(self._saved_mats, self._saved_vecs)

    def _configuration(self) -> np.ndarray:
        """The kernels' record (:data:`pbsmc_robot.law.CONFIG`) of this controller's choices."""
        surface, step, guard, bounds = self.surface, self._implicit_step, self.input_guard, self._bounds
        guarded = guard.policy != "off"
        diagonal = isinstance(surface, LinearSurface) and bool(np.all(surface.K == np.diag(np.diag(surface.K))))
        horizon, gain = (0.0, 0.0) if step is None else (step.horizon, step.disturbance_gain)
        return law.configuration(
            self._law, self._factor_code, self.potential.record,
            phi_q_diagonal=diagonal, euclidean=self.robot.is_euclidean, implicit=step is not None, period=self._period,
            horizon=horizon, disturbance_gain=gain,
            torque_limited=self.torque_limit is not None, rate_limited=self.torque_rate_limit is not None,
            guard_velocity=guarded and bounds.checks_velocity, guard_position=guarded and bounds.checks_position,
            guard_raise=guard.policy == "raise",
        )  # fmt: skip

    def _bind_kernels(self) -> None:
        """The workspace record (:func:`pbsmc_robot.law.record`) and the compiled entries of this controller's path."""
        self._record = law.record(self._config, self._mats, self._vecs, self._saved_mats, self._saved_vecs)
        self._kernels = law.kernels(
            self._record, self._terms.M, fused=self._fused, python_reaching=self._python_reaching
        )
        self._linear_kernel = self._kernels.linear

    def _step_record(self) -> ControlStep:
        """``last_step``: read-only views of the workspace's step quantities."""
        ws, mws, implicit_law = self._ws, self._ws.momentum, self._implicit_step is not None
        return ControlStep(
            ws.tau, np.full(self.robot.nq, np.nan), ws.q_err, sigma=ws.sigma, grad_potential=ws.grad,
            potential=ws.potential, eta=mws.eta, eta_d=mws.eta_d, eta_err=mws.eta_err, Lambda=ws.Lambda, T=mws.T,
            sigma_predicted=ws.sigma_pred if implicit_law else None,
            disturbance_estimate=ws.dhat if implicit_law else None, torque_delta=ws.limit_delta,
        )  # fmt: skip

    def _start_loop_state(self, hold_stale: bool) -> None:
        """The clock, the stale-sample test and the counters."""
        self._clock = StepClock(self._period, estimates=self._implicit_step is not None)
        self._hold_stale = bool(hold_stale)
        self._last_sample = (b"", b"")
        self._zero_sample = bytes(8 * self.robot.nv)
        self._moving = False
        self.stale_samples = 0
        """Calls whose sample repeated the previous one bit for bit while moving (held, ``hold_stale``)."""
        self.lambda_violations = 0
        """Number of control steps at which Lambda~ was found not positive definite."""
        self.implausible_inputs = 0
        """Steps whose measured state broke the input guard (``"warn"`` policy; ``"raise"`` fails them)."""
        self.limited_steps = 0
        """Steps whose torque the torque or rate limit changed."""

    def _bind_dynamics(self) -> None:
        """The controller's own ``pin.Data`` and what the step reads of the model."""
        robot = self.robot
        self._euclidean = robot.is_euclidean
        self._shape_q = (robot.nq,)
        self._shape_v = (robot.nv,)
        self._pin_model = robot.model
        self._difference = pin.difference
        self._dynamics = robot.dynamics_data()
        self._terms = self._dynamics.terms
        self._update_terms = self._dynamics.update

    @property
    def period(self) -> float:
        """Control period h, s: the interval the simulator and a real loop call the controller at."""
        return self._period

    @property
    def clock_restarts(self) -> int:
        """Calls that restarted the implicit law's estimate because of their timing (:mod:`.clock`)."""
        return self._clock.restarts

    def _set_damping_d(self, damping_d: np.ndarray) -> None:
        self._ws.damping_d[:] = damping_d
        self._saved_mats[:] = self._mats

    @property
    def momentum_observer(self) -> MomentumResidual | None:
        """The controller's generalized-momentum observer (:mod:`.disturbance_observer`), or None (off)."""
        return self._observer

    @property
    def momentum_residual(self) -> np.ndarray | None:
        r"""The last step's :math:`\hat r \approx \tau_{ext}` ``(nv,)``, N m (a copy), or None without the observer.

        The law ran with :math:`g(q) - \hat r` in place of :math:`g(q)`, so the command carries
        :math:`-\hat r` (docs/math.md, "The momentum observer as the estimate").
        """
        return None if self._observer is None else self._observer.residual.copy()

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
        """Forget the previous step: a fresh start (the estimates at zero, the rate limit's reference g(q))."""
        self._clock.reset()
        self._last_sample = (b"", b"")
        if self._observer is not None:
            self._observer.reset()

    def diagnostics(self, q: np.ndarray, p: np.ndarray, t: float) -> ControlStep:
        r""":meth:`compute` at these inputs, and a copy of its step record with D and the counters.

        A :class:`~pbsmc_robot.ControlStep` like ``last_step``, whose arrays are copies (they outlive
        the next step), with ``D`` (:math:`D(q, \eta)`) and ``clock_restarts``,
        ``implausible_inputs``, ``limited_steps`` filled. Called at the time of the previous call,
        it recomputes that step from the same prior state (the implicit law's estimate does not
        advance twice).
        """
        self._step(q, p, t, velocity_given=False)
        return self._last_step.copy(
            D=self._damping_matrix(),
            clock_restarts=self.clock_restarts,
            implausible_inputs=self.implausible_inputs,
            limited_steps=self.limited_steps,
        )

    # --------------------------------------------------------------- internal
    def _damping_matrix(self) -> np.ndarray:
        out = np.zeros((self.robot.nv, self.robot.nv))
        law.d_matrix(self._factor_code, self._ws.momentum, self._terms.C, out)
        return out

    def _sample_trajectory(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        try:
            q_d, qd_d, qdd_d = self.trajectory(t)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"a trajectory must return (q_d, qd_d, qdd_d): {exc}") from exc
        q_d = _as_float(q_d, float)
        qd_d = _as_float(qd_d, float)
        qdd_d = _as_float(qdd_d, float)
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
        q = _as_float(q, float)
        x = _as_float(x, float)
        if q.shape != self._shape_q:
            raise DimensionError("q", self._shape_q, q.shape)
        if x.shape != self._shape_v:
            raise DimensionError("v" if velocity_given else "p", self._shape_v, x.shape)
        if not math.isfinite(t):
            raise NonFiniteError("t", [0])
        q_d, qd_d, qdd_d = self._sample_trajectory(t)
        if self._hold_stale:
            sample = (x.tobytes(), q.tobytes())
            if self._moving and sample == self._last_sample and t > self._clock.t_command:  # type: ignore[operator]
                self.stale_samples += 1
                self._clock.hold(t)
                return self._ws.tau
        clock = self._clock
        t_last = clock.t_last
        if t_last is not None and t_last == clock.t_command and clock.advance_low <= t - t_last <= clock.advance_high:
            # the common case, one step on (StepClock.plan's first rule)
            flags, dt = law.STEP_ADVANCE, measured_interval(t, t_last, self._period)
            dt_command = dt
        else:
            flags, dt, dt_command = clock.plan(t)
        terms = self._update_terms(q, x, velocity_given)
        observer, observed = self._observer, None
        if observer is not None:
            observed = observer.state()
            terms = self._observe(terms, q, x, t, velocity_given, flags)
        try:
            if self._fused:
                # The kernel forms q~ = q - q_d itself on Euclidean arms (q~ by pin.difference otherwise).
                q_ref = q_d if self._euclidean else self._difference(self._pin_model, q_d, q)
                status = self._linear_kernel(
                    *terms, x, velocity_given, q, q_ref, qd_d, qdd_d, flags, dt, dt_command, self._record
                )
            else:
                status = self._general_step(q, x, velocity_given, (q_d, qd_d, qdd_d), (flags, dt, dt_command), terms)
            if status:
                try:
                    self._handle_status(status, q, x, t, velocity_given, (q_d, qd_d, qdd_d))
                except BaseException:
                    self._roll_back()
                    raise
        except BaseException:
            if observer is not None and observed is not None:
                observer.restore(observed)
            raise
        clock.commit(t, flags, dt, dt_command)
        self._last_step.q_d = q_d
        if self._hold_stale:
            self._last_sample = sample
            self._moving = sample[0] != self._zero_sample  # bytes, not x.any(): a numpy reduction costs 1 us
        return self._ws.tau

    def _observe(
        self, terms: DynamicsTerms, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool, flags: int
    ) -> DynamicsTerms:
        r"""Advance the momentum observer to this sample; ``terms`` with :math:`g - \hat r` in place of g.

        The observer (:class:`~.disturbance_observer.MomentumResidual`, its exact first-order step)
        reads :math:`p` (measured, or :math:`M v = U D U^\top v`) and :math:`\beta = C^\top v - g - D_0 v` from
        this step's terms and the torque held since the last committed step (``ws.tau``: the
        command after the limits, or the held one over stale samples). A repeat (same t) reuses
        the residual of the step it repeats; a restart of the clock (a gap or time going
        backwards) keeps the residual and starts the balance at this sample
        (:meth:`~.disturbance_observer.MomentumResidual.anchor`); a fresh start has r = 0.
        """
        observer = self._observer
        assert observer is not None
        if not flags & law.STEP_REPEAT:
            if flags == law.STEP_RESET:
                observer.anchor()
            v = x if velocity_given else _cholesky_solve(self._pin_model, self._dynamics.data, x)
            # p = M v from this step's U D U^T (2.6 us; np.triu to symmetrize M costs 14 us)
            p = terms.U @ (terms.D * (terms.U.T @ v)) if velocity_given else x.copy()
            beta = terms.C.T @ v - terms.g - self.robot.damping * v
            observer.advance(t, p, beta, self._ws.tau)
        return terms._replace(g=terms.g - observer.residual)

    def _roll_back(self) -> None:
        """Restore what the last committed step left (a failed call leaves no trace)."""
        self._vecs[:] = self._saved_vecs
        for target, source in zip(
            law.committed_matrices(self._ws), law.committed_matrices(self._saved_ws), strict=True
        ):
            target[:] = source

    def _general_step(
        self,
        q: np.ndarray,
        x: np.ndarray,
        velocity_given: bool,
        sample: _Sample,
        timing: _Timing,
        terms: DynamicsTerms,
    ) -> int:
        """The general path: the compiled momentum terms, the surface and potential in Python, the compiled torque.

        ``terms``: this step's M, U, D, C and the g the law compensates (g - r with the observer).
        """
        (q_d, qd_d, qdd_d), (flags, dt, dt_command), kernels = sample, timing, self._kernels
        record = self._record
        status = int(kernels.momentum(terms.M, terms.U, terms.D, terms.C, q, x, velocity_given, qd_d, record))
        if status & law.STATUS_FAILED or (status and self.input_guard.policy == "raise"):
            return status
        try:
            if not self._surface_and_potential(q, q_d):
                return status | law.STATUS_NONFINITE
        except BaseException:
            self._roll_back()
            raise
        identity = isinstance(self.surface, LinearSurface)
        if self._python_reaching:
            return status | self._python_reaching_step(terms.g, qdd_d, identity, timing)
        return status | int(kernels.torque(terms.g, qdd_d, identity, flags, dt, dt_command, record))

    def _surface_and_potential(self, q: np.ndarray, q_d: np.ndarray) -> bool:
        """q~, the surface (sigma and its Jacobians) and U, grad U into the workspace; False on a non-finite error."""
        ws = self._ws
        q_err = self._difference(self._pin_model, q_d, q)
        ws.q_err[:] = q_err
        eta_err = ws.momentum.eta_err
        if not (np.all(np.isfinite(q_err)) and np.all(np.isfinite(eta_err))):
            return False
        sigma, phi_q, phi_eta = self.surface.evaluate(q_err, eta_err.copy())
        ws.sigma[:] = sigma
        ws.phi_q[:] = phi_q
        ws.phi_eta[:] = phi_eta
        grad = np.asarray(self.potential.gradient(ws.sigma.copy()), dtype=float)
        if grad.shape != (self.robot.nv,):
            raise DimensionError("potential gradient", (self.robot.nv,), grad.shape)
        ws.grad[:] = grad
        ws.potential[0] = float(self.potential.value(ws.sigma.copy()))
        return True

    def _python_reaching_step(self, g: np.ndarray, qdd_d: np.ndarray, identity: bool, timing: _Timing) -> int:
        """The implicit law with a potential written in Python: its ``proximal`` between two compiled calls.

        The first kernel forms the bases, Lambda~, the estimate, w and the metric; the potential's
        :meth:`~pbsmc_robot.potentials.Potential.proximal` solves ``x = w - h' L g, g in dU(x)``;
        the second kernel forms the torque from that g (docs/architecture.md).
        """
        (flags, dt, dt_command), ws, kernels = timing, self._ws, self._kernels
        status = int(kernels.reaching_start(g, identity, flags, dt, self._record))
        if status & law.STATUS_NONFINITE:
            return status
        step = self._implicit_step
        assert step is not None  # _python_reaching is set only under the implicit law
        try:
            x, grad = self.potential.proximal(ws.prox_start.copy(), ws.implicit.metric.copy(), step.horizon)
            x, grad = np.asarray(x, dtype=float), np.asarray(grad, dtype=float)
            for name, value in (("proximal point", x), ("proximal gradient", grad)):
                if value.shape != (self.robot.nv,):
                    raise DimensionError(f"potential {name}", (self.robot.nv,), value.shape)
            ws.prox_point[:] = x
            ws.grad[:] = grad
        except BaseException:
            self._roll_back()
            raise
        return int(kernels.torque_from_step(g, qdd_d, identity, dt_command, status, self._record))

    def _handle_status(
        self, status: int, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool, sample: _Sample
    ) -> None:
        if status == law.STATUS_LAMBDA_NOT_PD:  # the common cases, kept cheap (flat timing)
            self._count_lambda_violation(t)
            return
        if status == law.STATUS_LIMITED:
            self.limited_steps += 1
            return
        inputs = [("q", q), ("v" if velocity_given else "p", x)]
        inputs += list(zip(("trajectory q_d", "trajectory qd_d", "trajectory qdd_d"), sample, strict=True))
        for name, arr in inputs:
            arr = np.asarray(arr, dtype=float)
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr)))
        if status & law.STATUS_SINGULAR:
            raise self._dynamics.singular_inertia_error()
        if status & law.STATUS_IMPLAUSIBLE:
            self._implausible(q, t)
        if status & law.STATUS_NONFINITE:
            raise PbsmcError(
                f"the control law produced a non-finite torque at t = {t} from finite inputs "
                "(overflow in the potential or a nearly singular M(q))"
            )
        if status & law.STATUS_PROX_INEXACT:
            warnings.warn(
                f"the implicit reaching step did not meet its tolerance at t = {t:.6g}; the torque uses "
                "the solver's last iterate (finite). Please report the potential and Lambda~",
                PbsmcWarning,
                stacklevel=4,
            )
        if status & law.STATUS_LAMBDA_NOT_PD:
            self._count_lambda_violation(t)
        if status & law.STATUS_LIMITED:
            self.limited_steps += 1

    def _implausible(self, q: np.ndarray, t: float) -> None:
        """Raise :class:`ImplausibleInputError` (policy ``"raise"``), or warn once and count (``"warn"``)."""
        error = self._bounds.violation(q, self._ws.momentum.v, self.robot.joint_names)
        if error is None:  # the same comparisons as the kernel's: unreachable
            raise PbsmcError("the input guard's kernel test and its numpy test disagree")
        if self.input_guard.policy == "raise":
            raise error
        self.implausible_inputs += 1
        if self.implausible_inputs == 1:
            warnings.warn(
                f"{error} at t = {t:.6g}; the torque was computed from it ({self.input_guard!r}). Warned once per "
                "controller; the count is in controller.implausible_inputs",
                ImplausibleInputWarning,
                stacklevel=5,
            )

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

    def _limits_repr(self) -> str:
        parts = []
        for name, value in (("torque_limit", self.torque_limit), ("torque_rate_limit", self.torque_rate_limit)):
            if value is not None:
                parts.append(f", {name}={value.tolist() if np.ptp(value) else float(value[0])!r}")
        if self.input_guard != InputGuard():
            parts.append(f", input_guard={self.input_guard!r}")
        return "".join(parts)

    def _observer_repr(self) -> str:
        if self._observer is None:
            return ""
        gain = self._observer.gain
        return f", momentum_observer={gain.tolist() if np.ptp(gain) else float(gain[0])!r}"

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    _DYNAMIC_FIELDS = ("dhat", "sigma", "sigma_rate", "tau")
    """The committed step's vectors the next step of the implicit law reads as its bases (kernels.tracking.bases);
    the torque only as the limits' reference (dynamic only with a limit)."""

    def snapshot(self) -> StateSnapshot:
        """Everything a step carries to the next: the committed workspace, the clock, the stale test, the observer.

        Layout: ``[committed vectors (rows * nv), committed matrices, clock, last sample, counters,
        momentum residual]``. Dynamic: under the implicit law the committed estimate, sigma and
        predicted rate, and the torque with a limit (:attr:`_DYNAMIC_FIELDS`); the momentum residual's state.
        """
        vecs = self._saved_vecs
        mask = np.zeros(vecs.shape, dtype=bool)
        if self._implicit_step is not None:  # the explicit law reads none of them
            mask[self._dynamic_rows()] = True
        matrices = np.concatenate([m.ravel() for m in law.committed_matrices(self._saved_ws)])
        x_bytes, q_bytes = self._last_sample
        sample = np.concatenate([np.frombuffer(x_bytes), np.frombuffer(q_bytes)]) if x_bytes else np.zeros(0)
        blank = np.full(self.robot.nv + self.robot.nq, np.nan)
        counters = [self.stale_samples, self.lambda_violations, self.implausible_inputs, self.limited_steps]
        parts = [
            StateSnapshot(vecs.ravel(), mask.ravel()), StateSnapshot.of([(matrices, False)]), self._clock.snapshot(),
            StateSnapshot.of([(float(bool(x_bytes)), False), (sample if x_bytes else blank, False),
                              (float(self._moving), False), (np.array(counters, dtype=float), False)]),
        ]  # fmt: skip
        if self._observer is not None:
            parts.append(self._observer.snapshot())
        return join_snapshots(parts)[0]

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed): saved and current copies."""
        nv, nq = self.robot.nv, self.robot.nq
        matrices = law.committed_matrices(self._saved_ws)
        sizes = [self._saved_vecs.size, sum(m.size for m in matrices), 9, 1, nv + nq, 1, 4]
        if self._observer is not None:
            sizes.append(4 * nv + 3)
        pieces = split_values(values, sizes)
        self._saved_vecs[:] = pieces[0].reshape(self._saved_vecs.shape)
        offset = 0
        for target in matrices:
            target[:] = pieces[1][offset : offset + target.size].reshape(target.shape)
            offset += target.size
        self._roll_back()  # the current workspace from the saved copy
        self._clock.restore(pieces[2])
        sample = pieces[4]
        self._last_sample = (sample[:nv].tobytes(), sample[nv:].tobytes()) if pieces[3][0] != 0.0 else (b"", b"")
        self._moving = bool(pieces[5][0])
        self.stale_samples, self.lambda_violations, self.implausible_inputs, self.limited_steps = (
            int(c) for c in pieces[6]
        )
        if self._observer is not None:
            self._observer.restore(pieces[7])

    @property
    def proximal_point(self) -> np.ndarray | None:
        r"""The implicit law's last proximal point :math:`x = w - h'\tilde\Lambda g` ``(nv,)`` (a copy), or None.

        None under the explicit law.

        For r = 1 it is exactly zero on the sliding piece (sigma reaches the surface in the step) and
        nonzero on the reaching piece (docs/stability.md).
        """
        return None if self._implicit_step is None else self._ws.prox_point.copy()

    def _dynamic_rows(self) -> list[int]:
        """The rows of the vector storage that hold :attr:`_DYNAMIC_FIELDS` (found by their memory)."""
        vecs, rows = self._saved_vecs, []
        stride = vecs.strides[0]
        start = vecs.__array_interface__["data"][0]
        limited = self.torque_limit is not None or self.torque_rate_limit is not None
        for name in self._DYNAMIC_FIELDS if limited else self._DYNAMIC_FIELDS[:-1]:
            view = getattr(self._saved_ws, name)
            rows.append((view.__array_interface__["data"][0] - start) // stride)
        return rows

    @abstractmethod
    def __repr__(self) -> str: ...


def _check_parts(robot: RobotModel, trajectory: Trajectory, surface: SlidingSurface, potential: Potential) -> None:
    """The types and sizes a controller is built from (ParameterError, or DimensionError for the surface's size)."""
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
