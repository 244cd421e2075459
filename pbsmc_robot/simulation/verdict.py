r"""The verdict of a closed-loop run: did it track, and did it stay within the arm's limits?

:attr:`SimulationResult.status <pbsmc_robot.simulation.result.SimulationResult.status>` says whether
the run *completed*; the verdict says whether it was *good*. :func:`run_verdict` computes it
from the result's arrays alone (no model, no re-simulation) with these checks, each giving
one :class:`Finding` (docs/simulation.md has the same definitions):

* ``tolerance``: the largest :math:`|\tilde q_i|` over the settling window
  :math:`t \ge t_s` (the metrics' window, default the second half of the run) against the
  tolerance :math:`\varepsilon_i`, rad (m for prismatic joints). Default per joint
  :math:`\varepsilon_i = \max(0.01\,\Delta_i,\ 10^{-3})` with :math:`\Delta_i` the peak-to-peak
  range of :math:`q^d_i` over the run, in tangent coordinates
  (:data:`DEFAULT_TOLERANCE_FRACTION`, :data:`DEFAULT_TOLERANCE_FLOOR`). Fails when some
  joint's error exceeds its tolerance.
* ``convergence``: the settling window is cut in two halves at
  :math:`t_m = (t_s + T)/2`; with :math:`A_i` and :math:`B_i` the largest :math:`|\tilde q_i|`
  in the earlier and the later half, joint i is *still converging* when
  :math:`B_i > \varepsilon_i` and :math:`B_i < A_i / 2` (:data:`DECAY_FACTOR`): its error is
  above the tolerance and fell by more than half over the last part of the run. A longer run
  would tell whether it settles; the window opened inside the transient.
* ``effort``: the applied torque :math:`|\tau_i|` against the effort limit (the plant's URDF
  ``effort``, or ``torque_limit`` of :func:`~pbsmc_robot.simulation.simulator.simulate`), N m (N for
  prismatic joints). Fails when a sample exceeds a limit; counts those samples and names the
  joint with the largest peak/limit ratio.
* ``torque_rate`` (only with a limit): :math:`|\tau_i(t_{k+1}) - \tau_i(t_k)|/\Delta t`
  against ``torque_rate_limit``, N m/s; counts the control steps above it.
* ``joint_limits`` (only for an arm with position limits, :class:`PositionLimits`): the desired
  :math:`q^d_i` and the state :math:`q_i` against the URDF range :math:`[l_i, u_i]` of each joint
  with finite, sane limits (one configuration coordinate, :math:`u_i > l_i`, a range of at most
  :math:`10^6`; continuous joints have none). Fails when either leaves its range by more than
  :data:`JOINT_LIMIT_TOLERANCE` (rad, m for prismatic joints); names the joint, its range, the
  worst excursion and whether it was :math:`q^d` (the trajectory asks for it) or :math:`q`.
* ``saturation``: fails when the torque was clipped at a limit (``saturate=True``) at any
  control step: the controller asked for more than the arm can give.
* ``completion``: fails when the run did not cover its duration (status ``diverged``,
  ``controller_error`` or ``integrator_failed``).

A controller without a desired trajectory (``q_d`` all nan) gets no ``tolerance`` or
``convergence`` finding. The verdict's :attr:`RunVerdict.status` is the most severe failure
(:class:`VerdictStatus`, its members in order of severity, most severe last), ``"ok"`` when every check passed, and
the exit code a command makes of it is the command's business (``pbsmc simulate``'s are in its
``--help``).

Findings and verdicts are values: a :class:`CheckKind` and a :class:`VerdictStatus` (enums that
compare, print and serialise as the strings above) with the measured numbers and thresholds.
The sentences are written in one place, :func:`describe_finding` and :func:`verdict_lines`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.simulation.verdict_records import (
    DECAY_FACTOR,
    DEFAULT_TOLERANCE_FLOOR,
    DEFAULT_TOLERANCE_FRACTION,
    FAILURES,
    JOINT_LIMIT_TOLERANCE,
    MAX_LIMIT_RANGE,
    CheckKind,
    Finding,
    PositionLimits,
    RunVerdict,
    VerdictStatus,
    _frozen,
)
from pbsmc_robot.simulation.verdict_text import describe_finding, verdict_lines

if TYPE_CHECKING:
    from pbsmc_robot.simulation.result import SimulationResult

__all__ = [
    "DECAY_FACTOR",
    "DEFAULT_TOLERANCE_FLOOR",
    "DEFAULT_TOLERANCE_FRACTION",
    "FAILURES",
    "JOINT_LIMIT_TOLERANCE",
    "MAX_LIMIT_RANGE",
    "CheckKind",
    "Finding",
    "PositionLimits",
    "RunVerdict",
    "VerdictStatus",
    "default_tolerance",
    "describe_finding",
    "run_verdict",
    "verdict_lines",
]


def default_tolerance(desired_range: np.ndarray) -> np.ndarray:
    """Per-joint default tolerance: ``max(0.01 * range, 1e-3)`` (rad or m; nan range: the floor)."""
    span = np.asarray(desired_range, dtype=float)
    span = np.where(np.isfinite(span), span, 0.0)
    return np.maximum(DEFAULT_TOLERANCE_FRACTION * span, DEFAULT_TOLERANCE_FLOOR)


def run_verdict(
    result: SimulationResult,
    tolerance: float | np.ndarray | None = None,
    torque_rate_limit: float | np.ndarray | None = None,
    effort_limit: float | np.ndarray | None = None,
    settling_time: float | None = None,
) -> RunVerdict:
    r"""The verdict of a run from its arrays (module docstring for the checks).

    Args:
        result: The run (its ``t``, ``tracking_error``, ``tau``, ``status``,
            ``saturation_count``/``saturation_hits``, ``metrics.control_period``, and for the
            ``joint_limits`` check ``q``, ``q_d`` and ``position_limits``: no check without them).
        tolerance: Tracking tolerance, rad (m for prismatic joints), a number or ``(nv,)``;
            default ``max(0.01 * peak-to-peak range of q_d, 1e-3)`` per joint, the range from
            ``result.desired_range`` (or from ``q_d`` when ``nq == nv``).
        torque_rate_limit: N m/s, a number or ``(nv,)``; default none (not checked).
        effort_limit: N m, a number or ``(nv,)`` (``inf``: none); default
            ``result.effort_limit`` (the plant's URDF limits, or ``torque_limit``).
        settling_time: Start of the window of the tracking checks, s; default the metrics'
            (``result.metrics.settling_time``).

    Raises:
        ParameterError: A tolerance or a limit that is not positive, a negative settling time.
        DimensionError: A per-joint argument of the wrong length.
    """
    t = np.asarray(result.t, dtype=float)
    tau = np.asarray(result.tau, dtype=float)
    nv = tau.shape[1]
    settle = float(result.metrics.settling_time) if settling_time is None else float(settling_time)
    if not settle >= 0.0:
        raise ParameterError(f"settling_time must be >= 0, got {settling_time!r}")
    tol = default_tolerance(_desired_range(result, nv)) if tolerance is None else _per_joint(tolerance, "tolerance", nv)
    t = t - (float(t[0]) if t.size else 0.0)
    findings = _tracking_check(result, t, tol, settle)
    eff, rate_limit, limit_findings = _limit_checks(result, t, tau, effort_limit, torque_rate_limit)
    findings += limit_findings
    findings += _run_checks(result, t)
    failures = [f.failure for f in findings if not f.passed]
    return RunVerdict(
        status=max(failures, key=lambda s: s.severity, default=VerdictStatus.OK),
        findings=tuple(findings),
        tolerance=_frozen(tol),
        default_tolerance=tolerance is None,
        settling_time=settle,
        effort_limit=_frozen(eff),
        torque_rate_limit=None if rate_limit is None else _frozen(rate_limit),
    )


def _tracking_check(result: SimulationResult, t: np.ndarray, tol: np.ndarray, settle: float) -> list[Finding]:
    """The ``tolerance`` and ``convergence`` findings; none without a finite tracking error."""
    error = np.asarray(result.tracking_error, dtype=float)
    if t.size and np.any(np.isfinite(error)):
        return _tracking_findings(t, np.abs(error), tol, settle)
    return []


def _limit_checks(
    result: SimulationResult,
    t: np.ndarray,
    tau: np.ndarray,
    effort_limit: float | np.ndarray | None,
    torque_rate_limit: float | np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray | None, list[Finding]]:
    """The effort limits and torque-rate limits used, and the ``effort``, ``torque_rate``, ``joint_limits`` findings."""
    nv = tau.shape[1]
    limits = getattr(result, "effort_limit", None) if effort_limit is None else effort_limit
    eff = np.full(nv, math.inf) if limits is None else _per_joint(limits, "effort_limit", nv, allow_inf=True)
    findings = [_limit_finding(CheckKind.EFFORT, t, np.abs(tau), eff, "N m")]
    rate_limit = None if torque_rate_limit is None else _per_joint(torque_rate_limit, "torque_rate_limit", nv)
    if rate_limit is not None:
        rate = np.abs(np.diff(tau, axis=0)) / float(result.metrics.control_period)
        findings.append(_limit_finding(CheckKind.TORQUE_RATE, t, rate, rate_limit, "N m/s"))
    position_limits = getattr(result, "position_limits", None)
    if position_limits is not None:
        limit_finding = _joint_limit_finding(t, result.q, result.q_d, position_limits)
        if limit_finding is not None:
            findings.append(limit_finding)
    return eff, rate_limit, findings


def _run_checks(result: SimulationResult, t: np.ndarray) -> list[Finding]:
    """The ``saturation`` and ``completion`` findings."""
    count = int(result.saturation_count)
    saturation = Finding(
        CheckKind.SATURATION,
        passed=count == 0,
        measured=float(count),
        threshold=0.0,
        joint=int(np.argmax(np.asarray(result.saturation_hits, dtype=float))) if count else None,
        count=count,
        unit="control steps",
        time=_first_saturation(result, t) if count else math.nan,
    )
    done = result.status == "ok"
    covered = float(t[-1]) if t.size else 0.0
    completion = Finding(
        CheckKind.COMPLETION,
        passed=done,
        measured=covered,
        threshold=math.nan,
        count=0 if done else 1,
        unit="s",
        time=math.nan if done else covered,
        status=result.status,
    )
    return [saturation, completion]


def _limit_finding(
    kind: CheckKind,
    t: np.ndarray,
    values: np.ndarray,
    limit: np.ndarray,
    unit: str,
    *,
    peak: np.ndarray | None = None,
    reference: float = math.nan,
) -> Finding:
    """A finding of per-joint values against per-joint limits: passed when no sample exceeds its limit.

    Args:
        kind: The check.
        t: Sample times ``(N,)``, s from the start; row k of ``values`` is at ``t[k]``.
        values: Non-negative values ``(M, nv)``, ``M <= N`` (``|q~|``, ``|tau|``, ``|dtau/dt|``).
        limit: Per-joint limits ``(nv,)`` (``inf``: none), in ``unit``.
        unit: Unit of values and limits.
        peak: Per-joint peaks ``(nv,)`` to report (default the largest value of each column).
        reference: :attr:`Finding.reference`.

    Returns:
        The worst joint's peak (largest peak/limit among the finite limits, else the largest peak)
        against its limit, the number of rows with a value over its limit and the first one's time.
    """
    if peak is None:
        peak = np.max(values, axis=0) if values.shape[0] else np.zeros(limit.size)
    with np.errstate(invalid="ignore"):
        rows = np.flatnonzero((values > limit).any(axis=1))
    if np.any(np.isfinite(limit)):
        worst = int(np.argmax(np.where(np.isfinite(limit), peak / limit, -np.inf)))
    else:
        worst = int(np.argmax(peak))
    return Finding(
        kind,
        passed=rows.size == 0,
        measured=float(peak[worst]),
        threshold=float(limit[worst]),
        joint=worst,
        count=int(rows.size),
        unit=unit,
        time=float(t[rows[0]]) if rows.size else math.nan,
        reference=reference,
    )


def _joint_limit_finding(t: np.ndarray, q: np.ndarray, q_d: np.ndarray, limits: PositionLimits) -> Finding | None:
    """The ``joint_limits`` finding of q_d and q ``(N, nq)`` against ``limits``; None without a limited joint."""
    joints = np.flatnonzero(limits.limited)
    q = np.asarray(q, dtype=float)
    q_d = np.asarray(q_d, dtype=float)
    if joints.size == 0 or t.size == 0 or q.ndim != 2 or q.shape[1] <= int(limits.column.max()):
        return None
    cols = limits.column[joints]
    low, up = limits.lower[joints], limits.upper[joints]

    def excursion(x: np.ndarray) -> np.ndarray:  # (N, joints): how far outside the range; nan: -inf
        with np.errstate(invalid="ignore"):
            e = np.maximum(low - x[:, cols], x[:, cols] - up)
        return np.where(np.isnan(e), -np.inf, e)

    out_q = excursion(q)
    out_d = excursion(q_d) if q_d.shape == q.shape else np.full_like(out_q, -np.inf)
    tol = JOINT_LIMIT_TOLERANCE
    rows = np.flatnonzero(((out_q > tol) | (out_d > tol)).any(axis=1))
    peak_q, peak_d = out_q.max(axis=0), out_d.max(axis=0)
    peak = np.maximum(peak_q, peak_d)
    if not np.any(np.isfinite(peak)):
        return Finding(CheckKind.JOINT_LIMITS, passed=True, measured=math.nan, threshold=tol, unit="rad")
    w = int(np.argmax(peak))
    desired = bool(peak_d[w] > tol) or (rows.size == 0 and peak_d[w] >= peak_q[w])
    measured, other = (peak_d[w], peak_q[w]) if desired else (peak_q[w], peak_d[w])
    return Finding(
        CheckKind.JOINT_LIMITS,
        passed=rows.size == 0,
        measured=float(measured),
        threshold=tol,
        joint=int(joints[w]),
        count=int(rows.size),
        unit="rad",
        time=float(t[rows[0]]) if rows.size else math.nan,
        reference=float(other) if math.isfinite(other) else math.nan,
        limits=(float(low[w]), float(up[w])),
        source="q_d" if desired else "q",
    )


def _tracking_findings(t: np.ndarray, err: np.ndarray, tol: np.ndarray, settle: float) -> list[Finding]:
    """The ``tolerance`` and ``convergence`` findings of ``|q~|`` ``(N, nv)`` after ``settle``."""
    after = t >= settle
    if not np.any(after):
        after = t >= t[-1]
    t_window = t[after]
    window = err[after]
    peak = np.max(np.where(np.isfinite(window), window, -np.inf), axis=0)  # nan (a joint without q_d): no peak
    findings = [
        _limit_finding(CheckKind.TOLERANCE, t_window, window, tol, "rad", peak=peak, reference=float(t_window[0]))
    ]
    t_mid = 0.5 * (float(t_window[0]) + float(t[-1]))
    early, late = window[t_window < t_mid], window[t_window >= t_mid]
    if early.shape[0] == 0 or late.shape[0] == 0:
        findings.append(Finding(CheckKind.CONVERGENCE, passed=True, measured=math.nan, threshold=math.nan, unit="rad"))
        return findings
    a = np.max(np.where(np.isfinite(early), early, 0.0), axis=0)
    b = np.max(np.where(np.isfinite(late), late, 0.0), axis=0)
    still = (b > tol) & (b * DECAY_FACTOR < a)
    candidates = np.flatnonzero(still) if still.any() else np.arange(b.size)
    j = int(candidates[np.argmax(b[candidates] / tol[candidates])])
    findings.append(
        Finding(
            CheckKind.CONVERGENCE,
            passed=not still.any(),
            measured=float(b[j]),
            threshold=float(tol[j]),
            joint=j,
            count=int(np.count_nonzero(still)),
            unit="rad",
            reference=float(a[j]),
        )
    )
    return findings


def _first_saturation(result: SimulationResult, t: np.ndarray) -> float:
    clipped = np.flatnonzero(np.any(np.asarray(result.tau) != np.asarray(result.tau_command), axis=1))
    return float(t[clipped[0]]) if clipped.size else math.nan


def _desired_range(result: SimulationResult, nv: int) -> np.ndarray:
    """Peak-to-peak range of q_d per joint: ``result.desired_range``, else from q_d when nq == nv."""
    given = getattr(result, "desired_range", None)
    if given is not None:
        return np.asarray(given, dtype=float)
    q_d = np.asarray(result.q_d, dtype=float)
    if q_d.ndim == 2 and q_d.shape[1] == nv and q_d.shape[0] and np.all(np.isfinite(q_d)):
        return np.ptp(q_d, axis=0)
    return np.full(nv, math.nan)


def _per_joint(value: float | np.ndarray, name: str, nv: int, allow_inf: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise DimensionError(name, (nv,), arr.shape)
    ok = (arr > 0) & (np.isfinite(arr) | (allow_inf & (arr == math.inf)))
    if not np.all(ok):
        raise ParameterError(f"{name} must be positive{'' if allow_inf else ' and finite'}, got {arr.tolist()}")
    return arr
