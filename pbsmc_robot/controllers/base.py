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

import warnings
from abc import abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pbsmc_robot import law
from pbsmc_robot._arrays import one_or_each
from pbsmc_robot.controllers.clock import StepClock, measured_interval
from pbsmc_robot.controllers.contract import ControllerBase
from pbsmc_robot.controllers.contract import Sample as _Sample
from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.dynamics_data import DynamicsTerms
from pbsmc_robot.exceptions import (
    DimensionError,
    LambdaNotPositiveWarning,
    ParameterError,
    PbsmcError,
    PbsmcWarning,
)
from pbsmc_robot.kernels.potentials import PYTHON
from pbsmc_robot.limits.bundle import Limits
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.balance import momentum_balance
from pbsmc_robot.observers.momentum_residual import MomentumResidual
from pbsmc_robot.potentials import Potential
from pbsmc_robot.state_vector import StateSnapshot, join_snapshots, split_values
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface
from pbsmc_robot.trajectories import Trajectory
from pbsmc_robot.transform import factor_code

_Timing = tuple[int, float, float]
"""A step's flags, the estimate's interval and the rate limit's (:meth:`~.clock.StepClock.plan`)."""

_cholesky_solve = pin.cholesky.solve


class TrackingController(ControllerBase):
    """The compiled momentum-coordinate tracking laws (PBSMC, KPES) on the :class:`.ControllerBase` contract.

    Subclasses fix the law code and its parameters. The compiled kernel applies the input guard
    and the torque and rate limits inside the step (the rule of
    :func:`~pbsmc_robot.kernels.limits.clamp_torque`), from the values :meth:`_fill_limits` writes
    into the workspace. Each controller owns its workspace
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
        limits: Limits | None = None,
        residual_gain: ArrayLike | None = None,
    ) -> None:
        """Shared set-up: ``period`` (s) is the control period h; ``implicit_step`` the implicit law's step.

        ``limits`` and ``residual_gain`` are those of :class:`~pbsmc_robot.controllers.pbsmc.PBSMCController`.
        """
        super().__init__(
            robot, trajectory, period=period if implicit_step is None else implicit_step.period, limits=limits
        )
        _check_parts(robot, surface, potential)
        self.surface = surface
        self.potential = potential
        self.factor = factor
        self._factor_code = factor_code(factor)
        self._implicit_step = implicit_step
        self._allocate_workspace()
        self._config = self._configuration()
        self._last_step = self._step_record()
        self._start_loop_state()
        self._bind_dynamics()
        self._bind_kernels()
        self._observer = None if residual_gain is None else MomentumResidual(robot, residual_gain, period=self._period)
        self._sample_trajectory(0.0)

    # ------------------------------------------------------------- set-up steps
    def _allocate_workspace(self) -> None:
        """The workspace (:mod:`pbsmc_robot.kernels.workspace`) with what is set once: D0, K, the limits, the guard."""
        robot, n = self.robot, self.robot.nv
        self._mats, self._vecs = law.allocate(n)
        ws = self._ws = law.views(self._mats, self._vecs)
        ws.momentum.damping[:] = robot.damping
        ws.phi_eta[:] = np.eye(n)
        self._fill_limits(ws)
        if isinstance(self.surface, LinearSurface):
            ws.phi_q[:] = self.surface.K
        self._fused = isinstance(self.surface, LinearSurface) and self.potential.kind != PYTHON
        self._python_reaching = self.potential.kind == PYTHON and self._implicit_step is not None
        self._saved_mats = self._mats.copy()
        self._saved_vecs = self._vecs.copy()
        self._saved_ws = law.views(self._saved_mats, self._saved_vecs)

    def _fill_limits(self, ws: Any) -> None:
        """Write the limits into ``ws`` (the law's workspace views): the one place the kernel reads them from.

        The torque and rate limits (:class:`~pbsmc_robot.limits.torque.TorqueLimits`) and the guard's bounds.
        """
        limits, bounds = self._torque_limits, self._bounds
        ws.torque_max[:] = limits.torque_max
        ws.torque_rate_max[:] = limits.rate_max
        ws.velocity_max[:] = bounds.velocity_max
        ws.position_lower[:] = bounds.position_lower
        ws.position_upper[:] = bounds.position_upper
        ws.position_index[:] = bounds.position_index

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
            torque_limited=self._torque_limits.torque_limited, rate_limited=self._torque_limits.rate_limited,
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

    def _start_loop_state(self) -> None:
        """The clock and the law's own counter (the shared ones are :class:`.ControllerBase`'s)."""
        self._clock = StepClock(self._period, estimates=self._implicit_step is not None)
        self.lambda_violations = 0
        """Number of control steps at which Lambda~ was found not positive definite."""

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
    def clock_restarts(self) -> int:
        """Calls that restarted the implicit law's estimate because of their timing (:mod:`.clock`)."""
        return self._clock.restarts

    def _set_damping_d(self, damping_d: np.ndarray) -> None:
        self._ws.damping_d[:] = damping_d
        self._saved_mats[:] = self._mats

    @property
    def momentum_residual(self) -> MomentumResidual | None:
        """The controller's generalized-momentum residual (:mod:`pbsmc_robot.observers.momentum_residual`), or None."""
        return self._observer

    @property
    def residual(self) -> np.ndarray | None:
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
    def _reset_law(self) -> None:
        """The estimates at zero, the clock fresh (the rate limit's reference g(q)), the residual at zero."""
        self._clock.reset()
        if self._observer is not None:
            self._observer.reset()

    def diagnostics(self, q: np.ndarray, p: np.ndarray, t: float) -> ControlStep:
        r""":meth:`compute` at these inputs, and a copy of its step record with D and the counters.

        A :class:`~pbsmc_robot.controllers.step.ControlStep` like ``last_step``, whose arrays are copies (they outlive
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

    def _step(self, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool) -> np.ndarray:
        q, x = self._inputs(q, x, t, velocity_given)
        q_d, qd_d, qdd_d = self._sample_trajectory(t)
        stale = self._stale
        if stale.enabled:
            sample = (x.tobytes(), q.tobytes())
            if stale.is_stale(sample, t, self._clock.t_command):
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
        if stale.enabled:
            stale.record(sample)
        return self._ws.tau

    def _observe(
        self, terms: DynamicsTerms, q: np.ndarray, x: np.ndarray, t: float, velocity_given: bool, flags: int
    ) -> DynamicsTerms:
        r"""Advance the momentum residual to this sample; ``terms`` with :math:`g - \hat r` in place of g.

        The residual (:class:`~pbsmc_robot.observers.momentum_residual.MomentumResidual`, its exact first-order step)
        reads :math:`p` (measured, or :math:`M v = U D U^\top v`) and :math:`\beta = C^\top v - g - D_0 v` from
        this step's terms and the torque held since the last committed step (``ws.tau``: the
        command after the limits, or the held one over stale samples). A repeat (same t) reuses
        the residual of the step it repeats; a restart of the clock (a gap or time going
        backwards) keeps the residual and starts the balance at this sample
        (:meth:`~pbsmc_robot.observers.momentum_residual.MomentumResidual.anchor`); a fresh start has r = 0.
        """
        observer = self._observer
        assert observer is not None
        if not flags & law.STEP_REPEAT:
            if flags == law.STEP_RESET:
                observer.anchor()
            v = x if velocity_given else _cholesky_solve(self._pin_model, self._dynamics.data, x)
            # p = M v from this step's U D U^T (2.6 us; np.triu to symmetrize M costs 14 us)
            p = terms.U @ (terms.D * (terms.U.T @ v)) if velocity_given else x.copy()
            beta = momentum_balance(terms.C, v, terms.g, self.robot.damping)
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
        if status & law.STATUS_FAILED or (status and self._limits.input_guard.policy == "raise"):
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
        self._check_finite(q, x, velocity_given, sample)
        if status & law.STATUS_SINGULAR:
            raise self._dynamics.singular_inertia_error()
        if status & law.STATUS_IMPLAUSIBLE:
            self._guard_violation(q, t)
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

    def _guard_violation(self, q: np.ndarray, t: float) -> None:
        """The kernel's guard flag: the bounds' error, raised or warned (:meth:`.ControllerBase._implausible`)."""
        error = self._bounds.violation(q, self._ws.momentum.v, self.robot.joint_names)
        if error is None:  # the same comparisons as the kernel's: unreachable
            raise PbsmcError("the input guard's kernel test and its numpy test disagree")
        self._implausible(error, t, stacklevel=5)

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
                "Check the gains with pbsmc_robot.feasibility.check.check_surface or use factor='symmetric'. "
                "Warned once per controller; the count is in controller.lambda_violations",
                LambdaNotPositiveWarning,
                stacklevel=5,
            )

    def _observer_repr(self) -> str:
        if self._observer is None:
            return ""
        return f", residual_gain={one_or_each(self._observer.gain)!r}"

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
        counters = [self.stale_samples, self.lambda_violations, self.implausible_inputs, self.limited_steps]
        parts = [
            StateSnapshot(vecs.ravel(), mask.ravel()), StateSnapshot.of([(matrices, False)]), self._clock.snapshot(),
            StateSnapshot.of([*self._stale.values(self.robot.nv, self.robot.nq),
                              (np.array(counters, dtype=float), False)]),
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
        self._stale.restore(pieces[3][0], pieces[4], pieces[5][0], nv)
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
        limited = self._torque_limits.active
        for name in self._DYNAMIC_FIELDS if limited else self._DYNAMIC_FIELDS[:-1]:
            view = getattr(self._saved_ws, name)
            rows.append((view.__array_interface__["data"][0] - start) // stride)
        return rows

    @abstractmethod
    def __repr__(self) -> str: ...


def _check_parts(robot: RobotModel, surface: SlidingSurface, potential: Potential) -> None:
    """The surface's and the potential's types and size (ParameterError, or DimensionError for the surface's size)."""
    if not isinstance(surface, SlidingSurface):
        raise ParameterError(f"surface must be a SlidingSurface, got {type(surface).__name__}")
    if not isinstance(potential, Potential):
        raise ParameterError(f"potential must be a Potential, got {type(potential).__name__}")
    if surface.n != robot.nv:
        raise DimensionError("surface", (robot.nv,), (surface.n,), "surface size must equal nv")
