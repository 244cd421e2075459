"""What a run records at each control instant: the state, the torques, the controller's quantities.

:class:`Trace` holds the plant's samples and the torques (commanded and applied, with the
saturation counts); :class:`StepRecorder` copies the controller's
:class:`~pbsmc_robot.controllers.step.ControlStep` (sigma, grad U, eta~, U, q_d, Lambda~ by chunks);
:func:`desired` and :func:`desired_range` give the result's q_d and tracking error.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.controllers.step import ControlStep
from pbsmc_robot.model import RobotModel

_LAMBDA_CHUNK = 1024


class Trace:
    """The plant's samples and the torques of one run, ``n_samples`` rows each.

    Attributes:
        q, v, p: The true state ``(n, nq)``, ``(n, nv)``, ``(n, nv)``.
        tau_command: The torque commanded (held over a skipped or failed call) ``(n, nv)``.
        tau: The torque applied: ``tau_command`` clipped to ``limit`` (the same array without one).
        limit: The saturation's limits ``(nv,)``, or None (no saturation).
        saturation_count: Control steps at which a limit bound.
        hits: Per-joint count of those steps ``(nv,)``.
    """

    def __init__(self, n_samples: int, nq: int, nv: int, limit: np.ndarray | None) -> None:
        self.q = np.empty((n_samples, nq))
        self.v = np.empty((n_samples, nv))
        self.p = np.empty((n_samples, nv))
        self.tau_command = np.empty((n_samples, nv))
        self.tau = np.empty((n_samples, nv)) if limit is not None else self.tau_command
        self.limit = limit
        self.hits = np.zeros(nv, dtype=np.int64)
        self.saturation_count = 0

    def record(self, k: int, q: np.ndarray, v: np.ndarray, p: np.ndarray, tau: np.ndarray) -> None:
        """Sample k: the state and the torque commanded."""
        self.q[k] = q
        self.v[k] = v
        self.p[k] = p
        self.tau_command[k] = tau

    def saturate(self, k: int, tau: np.ndarray) -> np.ndarray:
        """The torque applied at step k: ``tau`` clipped to the limits (counted), recorded."""
        limit = self.limit
        if limit is None:
            return tau
        over = np.abs(tau) > limit
        if over.any():
            self.saturation_count += 1
            self.hits += over
            tau = np.clip(tau, -limit, limit)
        self.tau[k] = tau
        return tau


class StepRecorder:
    """Copies each step's quantities from the controller's :class:`~pbsmc_robot.controllers.step.ControlStep`.

    The step holds read-only views of the controller's arrays, so a sample is a copy of a
    few rows (no recomputation). A controller without ``last_step`` (or a quantity its
    step does not have) leaves NaN; q_d then comes from its ``trajectory`` if it has one.
    """

    def __init__(self, controller: Any, n_samples: int, nq: int, nv: int, dt: float) -> None:
        self.dt = dt
        self.sigma = np.full((n_samples, nv), np.nan)
        self.grad = np.full((n_samples, nv), np.nan)
        self.sigma_step = np.full((n_samples, nv), np.nan)
        self.eta_err = np.full((n_samples, nv), np.nan)
        self.potential = np.full(n_samples, np.nan)
        self.q_d = np.full((n_samples, nq), np.nan)
        self.lambda_min = np.full(n_samples, np.nan)
        step = getattr(controller, "last_step", None)
        self.step: ControlStep | None = step if isinstance(step, ControlStep) else None
        self.has_q_d = self.step is not None
        self._pairs: list[tuple[np.ndarray, np.ndarray]] = []
        self._lam: np.ndarray | None = None
        self._lam_start = 0
        if self.step is not None:
            for dest, src in ((self.sigma, self.step.sigma), (self.grad, self.step.grad_potential),
                              (self.eta_err, self.step.eta_err)):  # fmt: skip
                if src is not None:
                    self._pairs.append((dest, src))
            if self.step.Lambda is not None:
                self._lam = np.zeros((_LAMBDA_CHUNK, nv, nv))

    def record(self, k: int) -> None:
        step = self.step
        if step is None:
            return
        for dest, src in self._pairs:
            dest[k] = src
        self.q_d[k] = step.q_d
        potential = step.potential
        if potential is not None:
            self.potential[k] = potential
        if self._lam is not None and step.Lambda is not None:
            j = k - self._lam_start
            if j == _LAMBDA_CHUNK:
                self._flush(k)
                j = 0
            self._lam[j] = step.Lambda

    def hold(self, k: int) -> None:
        """Sample k repeats sample k-1's quantities: the controller was not called (or failed) at k."""
        if self.step is None:
            return
        for dest, _ in self._pairs:
            dest[k] = dest[k - 1]
        self.q_d[k] = self.q_d[k - 1]
        self.potential[k] = self.potential[k - 1]
        if self._lam is not None:
            j = k - self._lam_start
            if j == _LAMBDA_CHUNK:
                self._flush(k)
                j = 0
            self._lam[j] = self._lam[(j - 1) % _LAMBDA_CHUNK]  # after a flush, k-1's is still the last row

    def _flush(self, stop: int) -> None:
        count = stop - self._lam_start
        if count > 0 and self._lam is not None:
            sl = slice(self._lam_start, stop)
            lam = self._lam[:count]
            self.lambda_min[sl] = np.linalg.eigvalsh(lam)[:, 0]
            self.sigma_step[sl] = self.dt * np.einsum("kij,kj->ki", np.abs(lam), np.abs(self.grad[sl]))
        self._lam_start = stop

    def finish(self, n_kept: int) -> None:
        self._flush(n_kept)


def desired_range(robot: RobotModel, q_d: np.ndarray) -> np.ndarray:
    """Peak-to-peak range of q_d per joint ``(nv,)`` in tangent coordinates (continuous joints unwrapped)."""
    n = q_d.shape[0]
    if n == 0 or not np.all(np.isfinite(q_d)):
        return np.full(robot.nv, np.nan)
    if robot.is_euclidean:
        return np.ptp(q_d, axis=0)
    model = robot.model
    steps = np.zeros((n, robot.nv))
    for k in range(1, n):
        steps[k] = pin.difference(model, q_d[k - 1], q_d[k])
    return np.ptp(np.cumsum(steps, axis=0), axis=0)


def desired(
    robot: RobotModel,
    controller: Any,
    recorder: StepRecorder,
    q: np.ndarray,
    t: np.ndarray,
    clock: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """q_d as the controller sampled it (or from its trajectory) and the true tracking error q (-) q_d.

    With loop faults or held controller errors (``clock``: the true sample times on the
    controller's clock, without the jitter) q_d is the controller's trajectory at those times
    when it has one: the error is then the arm's against the trajectory in real time, not
    against the jittered or held samples.
    """
    n = q.shape[0]
    model = robot.model
    trajectory = getattr(controller, "trajectory", None)
    if recorder.has_q_d and (clock is None or not callable(trajectory)):
        q_d = recorder.q_d[:n].copy()
    else:
        if not callable(trajectory):
            return np.full((n, robot.nq), np.nan), np.full((n, robot.nv), np.nan)
        times = t if clock is None else clock
        q_d = np.array([np.asarray(trajectory(tk)[0], dtype=float) for tk in times]).reshape(n, robot.nq)
    if robot.is_euclidean:
        return q_d, q - q_d
    return q_d, np.array([pin.difference(model, q_d[k], q[k]) for k in range(n)]).reshape(n, robot.nv)
