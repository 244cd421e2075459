"""The result of :func:`pbsmc_robot.simulation.simulator.simulate`: sampled time series, status and metrics."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pbsmc_robot._json import jsonable
from pbsmc_robot.simulation.faults import LoopFaults
from pbsmc_robot.simulation.metrics import SimulationMetrics, compute_metrics
from pbsmc_robot.simulation.verdict import run_verdict
from pbsmc_robot.simulation.verdict_records import PositionLimits, RunVerdict

STATUSES = ("ok", "diverged", "controller_error", "integrator_failed")
"""Possible :attr:`SimulationResult.status` values.

``ok``: the run covered the whole duration. ``diverged``: the plant state became
non-finite or exceeded the velocity bound. ``controller_error``: the controller raised a
library error at a finite state (singular inertia, non-finite torque) and
``on_error="stop"`` (the default; with ``"hold"`` the run goes on under the previous
torque and counts the error, :attr:`SimulationResult.controller_errors`). ``integrator_failed``:
the adaptive integrator gave up. In every case the samples before the event are kept.
Whether a completed run was *good* is its :attr:`SimulationResult.verdict`
(:mod:`pbsmc_robot.simulation.verdict`).
"""


@dataclass(frozen=True)
class SimulationResult:
    r"""Samples of a closed-loop run at the control instants, time along axis 0.

    ``N`` is the number of samples kept (``duration * control_rate + 1`` for a complete
    run, fewer if it stopped early); ``t[0] = 0`` and ``q[0] = q0``. The torque at
    sample k is the one held over :math:`[t_k, t_{k+1})` (zero-order hold). All arrays
    are read-only. With loop faults (``Measurement(faults=...)``) the arrays keep their meaning:
    ``t``, ``q``, ``v``, ``p`` are the true plant samples, ``tau`` the torque applied (held over
    a skipped call or a held controller error), whatever the controller was given.

    Attributes:
        t: Times ``(N,)``, s.
        q: Plant configuration ``(N, nq)``.
        v: Plant joint velocity ``(N, nv)``, rad/s.
        p: Plant momentum :math:`p = M(q) v` ``(N, nv)``, N m s.
        q_d: Desired configuration ``(N, nq)`` (nan if the controller has none). With loop faults
            and a controller with a ``trajectory``, the trajectory at the true sample times
            (plus the clock offset), not at the jittered times the controller read.
        tracking_error: :math:`\tilde q = q \ominus q^d` of the true state ``(N, nv)``.
        tau: Applied torque (after saturation) ``(N, nv)``, N m.
        tau_command: Torque the controller asked for ``(N, nv)``, N m.
        sigma: Sliding variable ``(N, nv)`` as the controller computed it (nan if none).
        sigma_step: :math:`\beta = \Delta t\,|\tilde\Lambda||\nabla U(\sigma)|` ``(N, nv)``: how far one
            control step of the law moves sigma (the reaching test of the metrics; nan if unknown).
        hamiltonian: :math:`\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)` ``(N,)`` (``SMC_Error_PH_sys``).
        lambda_min: Smallest eigenvalue of :math:`\tilde\Lambda` (``def:Lambda_tilde``) ``(N,)``.
        status: One of :data:`STATUSES`.
        message: Human-readable account of the status.
        saturation_count: Number of control steps at which a torque limit bound.
        saturation_hits: Per-joint number of control steps at its limit ``(nv,)``.
        control_rate: Controller sampling rate, Hz.
        plant_rate: Plant integration rate, Hz (``nan`` for the adaptive integrator).
        integrator: Plant integrator name.
        wall_time: Wall-clock time of the run, s.
        metrics: :class:`~pbsmc_robot.simulation.metrics.SimulationMetrics` of the kept samples.
        effort_limit: Effort limits of the verdict's effort check ``(nv,)``, N m (``inf``: none):
            the plant's URDF limits, or ``torque_limit`` of :func:`~pbsmc_robot.simulation.simulator.simulate`;
            None if unknown (no effort check).
        desired_range: Peak-to-peak range of :math:`q^d` over the run per joint ``(nv,)``, in
            tangent coordinates, rad or m (the scale of the default tolerance); None if unknown.
        verdict: :class:`~pbsmc_robot.simulation.verdict_records.RunVerdict` with the default thresholds
            (:func:`~pbsmc_robot.simulation.verdict.run_verdict`); :meth:`with_verdict` recomputes it
            with others. None only for a result built without one.
        position_limits: The plant's URDF position limits the verdict's ``joint_limits`` check
            holds ``q_d`` and ``q`` to (:class:`~pbsmc_robot.simulation.verdict.PositionLimits`);
            None: no check.
        controller_errors: Control steps at which the controller raised a library error and the
            previous torque was held (``simulate(..., on_error="hold")``); 0 otherwise.
        first_controller_error: The first such error's message (``""`` if none).
        faults: The :class:`~pbsmc_robot.simulation.faults.LoopFaults` of the run (None: a perfect loop).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    p: np.ndarray
    q_d: np.ndarray
    tracking_error: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    sigma: np.ndarray
    sigma_step: np.ndarray
    hamiltonian: np.ndarray
    lambda_min: np.ndarray
    status: str
    message: str
    saturation_count: int
    saturation_hits: np.ndarray
    control_rate: float
    plant_rate: float
    integrator: str
    wall_time: float
    metrics: SimulationMetrics
    effort_limit: np.ndarray | None = None
    desired_range: np.ndarray | None = None
    verdict: RunVerdict | None = None
    position_limits: PositionLimits | None = None
    controller_errors: int = 0
    first_controller_error: str = ""
    faults: LoopFaults | None = None

    @property
    def ok(self) -> bool:
        """Whether the run covered its whole duration (not whether it was good: see :attr:`verdict`)."""
        return self.status == "ok"

    @property
    def passed(self) -> bool:
        """Whether the run's verdict passed (computed with the defaults if the result has none)."""
        verdict = self.verdict if self.verdict is not None else run_verdict(self)
        return verdict.passed

    def with_verdict(
        self,
        tolerance: float | np.ndarray | None = None,
        torque_rate_limit: float | np.ndarray | None = None,
        effort_limit: float | np.ndarray | None = None,
        settling_time: float | None = None,
    ) -> SimulationResult:
        """A copy of this result whose verdict uses these thresholds (None: the default).

        The arguments are those of :func:`~pbsmc_robot.simulation.verdict.run_verdict`: tolerance (rad,
        m for prismatic joints), torque-rate limit (N m/s; default not checked), effort limit
        (N m; default :attr:`effort_limit`), settling time (s; default the metrics').
        """
        verdict = run_verdict(self, tolerance, torque_rate_limit, effort_limit, settling_time)
        return replace(self, verdict=verdict)

    def with_metrics(
        self, settling_time: float | None = None, sigma_tolerance: float | None = None
    ) -> SimulationResult:
        """A copy of this result whose metrics use these windows (None: the default), and its verdict.

        The arguments are those of :func:`~pbsmc_robot.simulation.metrics.compute_metrics`: the start of the
        tracking-error window, s (default half the run) and the band of the reaching-time metric
        (default the step-based test), recomputed from this result's arrays; the verdict is
        :func:`~pbsmc_robot.simulation.verdict.run_verdict` of the new metrics with the default thresholds.
        """
        metrics = compute_metrics(self.t, self.tracking_error, self.sigma, self.tau, self.hamiltonian,
                                  1.0 / self.control_rate, settling_time, sigma_tolerance, self.sigma_step)  # fmt: skip
        result = replace(self, metrics=metrics)
        return replace(result, verdict=run_verdict(result))

    @property
    def duration(self) -> float:
        """Simulated time covered by the samples, s."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time (> 1: faster than real time)."""
        return self.duration / self.wall_time if self.wall_time > 0 else float("inf")

    def summary(self) -> dict:
        """JSON-ready summary: status, rates, timing, the metrics and the verdict."""
        return {
            "status": self.status,
            "message": self.message,
            "samples": int(self.t.size),
            "duration": self.duration,
            "control_rate": self.control_rate,
            "plant_rate": jsonable(self.plant_rate),
            "integrator": self.integrator,
            "saturation_count": self.saturation_count,
            "saturation_hits": [int(x) for x in self.saturation_hits],
            "controller_errors": self.controller_errors,
            "first_controller_error": self.first_controller_error or None,
            "faults": None if self.faults is None else self.faults.as_dict(),
            "wall_time": self.wall_time,
            "real_time_factor": jsonable(self.real_time_factor),
            "lambda_min_min": jsonable(float(np.nanmin(self.lambda_min)))
            if np.any(np.isfinite(self.lambda_min))
            else None,
            "metrics": self.metrics.as_dict(),
            "verdict": None if self.verdict is None else self.verdict.as_dict(),
        }

    def __repr__(self) -> str:
        return (
            f"SimulationResult(status={self.status!r}, samples={self.t.size}, duration={self.duration:g} s, "
            f"control_rate={self.control_rate:g} Hz, integrator={self.integrator!r}, "
            f"verdict={None if self.verdict is None else self.verdict.status!r})"
        )
