r"""The verdict of a closed-loop run: did it track, and did it stay within the arm's limits?

:attr:`SimulationResult.status <pbsmc_robot.simulation.SimulationResult.status>` says whether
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
  ``effort``, or ``torque_limit`` of :func:`~pbsmc_robot.simulation.simulate`), N m (N for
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
(:data:`VERDICT_STATUSES`, most severe last), ``"ok"`` when every check passed, and
the exit code a command makes of it is the command's business (``pbsmc simulate``'s are in its
``--help``).

Findings and verdicts are values: a :class:`CheckKind` and a :class:`VerdictStatus` (enums that
compare, print and serialise as the strings above) with the measured numbers and thresholds.
The sentences are written in one place, :func:`describe_finding` and :func:`verdict_lines`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pbsmc_robot._enum import TextEnum
from pbsmc_robot._json import finite_or_none
from pbsmc_robot.exceptions import DimensionError, ParameterError

if TYPE_CHECKING:
    from pbsmc_robot.simulation.result import SimulationResult

DEFAULT_TOLERANCE_FRACTION = 0.01
"""Default tolerance: this fraction of each joint's peak-to-peak range of q_d over the run."""

DEFAULT_TOLERANCE_FLOOR = 1e-3
"""Smallest default tolerance, rad (m for prismatic joints): a still or slow q_d gets this."""

DECAY_FACTOR = 2.0
"""An error above the tolerance that fell by more than this factor between the two halves of
the settling window is still converging."""

JOINT_LIMIT_TOLERANCE = 1e-6
"""How far q_d or q may leave a joint's URDF range before the ``joint_limits`` check fails, rad
(m for prismatic joints): rounding, not a margin."""

MAX_LIMIT_RANGE = 1e6
"""A joint whose URDF range is wider than this has no position limits (as in
:meth:`~pbsmc_robot.model.RobotModel.tangent_bounds`)."""


class CheckKind(TextEnum):
    """What a :class:`Finding` checked; compares, hashes, prints and serialises as its value (``"tolerance"``...)."""

    TOLERANCE = "tolerance"
    CONVERGENCE = "convergence"
    EFFORT = "effort"
    TORQUE_RATE = "torque_rate"
    JOINT_LIMITS = "joint_limits"
    SATURATION = "saturation"
    COMPLETION = "completion"


class VerdictStatus(TextEnum):
    """A :attr:`RunVerdict.status`: ``ok`` or the failure of a check; behaves as its value (``"ok"``...)."""

    OK = "ok"
    MISSED_TOLERANCE = "missed_tolerance"
    STILL_CONVERGING = "still_converging"
    SATURATED = "saturated"
    EXCEEDED_TORQUE_RATE = "exceeded_torque_rate"
    EXCEEDED_EFFORT = "exceeded_effort"
    EXCEEDED_JOINT_LIMITS = "exceeded_joint_limits"
    INCOMPLETE = "incomplete"
    DIVERGED = "diverged"

    @property
    def severity(self) -> int:
        """Rank in :data:`VERDICT_STATUSES`: 0 for ``ok``, the higher the more severe."""
        return VERDICT_STATUSES.index(self)


VERDICT_STATUSES: tuple[VerdictStatus, ...] = tuple(VerdictStatus)
"""Possible :attr:`RunVerdict.status` values, least severe first; the verdict names the most
severe failure. ``incomplete``: the run stopped on a controller or integrator error."""

FAILURES: Mapping[CheckKind, VerdictStatus] = {
    CheckKind.TOLERANCE: VerdictStatus.MISSED_TOLERANCE,
    CheckKind.CONVERGENCE: VerdictStatus.STILL_CONVERGING,
    CheckKind.EFFORT: VerdictStatus.EXCEEDED_EFFORT,
    CheckKind.TORQUE_RATE: VerdictStatus.EXCEEDED_TORQUE_RATE,
    CheckKind.JOINT_LIMITS: VerdictStatus.EXCEEDED_JOINT_LIMITS,
    CheckKind.SATURATION: VerdictStatus.SATURATED,
    CheckKind.COMPLETION: VerdictStatus.DIVERGED,
}
"""The verdict status each check gives when it fails (``completion``: ``incomplete`` unless the run diverged)."""


@dataclass(frozen=True)
class Finding:
    """One check of a run: what was measured against which threshold, and whether it passed.

    A value without prose: :func:`describe_finding` writes its sentence.

    Attributes:
        kind: What was checked (:class:`CheckKind`).
        passed: Whether the check passed.
        measured: The measured value of the worst joint: ``tolerance``: its largest error after
            settling; ``convergence``: its largest error in the later half of the window;
            ``effort``: its peak torque; ``torque_rate``: its peak torque rate;
            ``joint_limits``: the largest excursion of ``source`` beyond the joint's range
            (negative: the smallest margin inside it); ``saturation``: the saturated control
            steps; ``completion``: the simulated time covered, s.
        threshold: What ``measured`` was held against: the joint's tolerance (``tolerance``,
            ``convergence``), its effort limit (``inf``: none), the torque-rate limit,
            :data:`JOINT_LIMIT_TOLERANCE`, 0 saturated steps; ``nan`` for ``completion``.
        joint: Index of the worst joint (largest measured/threshold; ``joint_limits``: largest
            excursion), None if not per joint.
        count: How many broke the check: samples after settling with an error above the
            tolerance; still-converging joints; samples with a torque above its limit;
            control steps above the torque-rate limit; samples with q_d or q out of a range;
            saturated control steps; 1 for an incomplete run.
        unit: Unit of ``measured`` and ``threshold``.
        time: First time the check broke, s (``nan`` if it did not, or for ``convergence``).
        reference: ``convergence``: the worst joint's largest error in the earlier half of the
            window; ``tolerance``: the start of the window :math:`t_s`; ``joint_limits``: the
            largest excursion of the other signal (q when ``source`` is q_d, and the reverse) on
            that joint; else ``nan``.
        status: ``completion``: the result's status; else ``""``.
        limits: ``joint_limits``: the worst joint's range ``(lower, upper)``; else None.
        source: ``joint_limits``: ``"q_d"`` when the desired trajectory leaves the worst joint's
            range by more than the tolerance (it asks for it), else ``"q"`` (the state); else ``""``.
    """

    kind: CheckKind
    passed: bool
    measured: float
    threshold: float
    joint: int | None = None
    count: int = 0
    unit: str = ""
    time: float = math.nan
    reference: float = math.nan
    status: str = ""
    limits: tuple[float, float] | None = None
    source: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", CheckKind(self.kind))  # a kind given by its value

    @property
    def failure(self) -> VerdictStatus:
        """The verdict status this check gives when it fails."""
        if self.kind is CheckKind.COMPLETION and self.status != "diverged":
            return VerdictStatus.INCOMPLETE
        return FAILURES[self.kind]

    @property
    def ratio(self) -> float:
        """How far: ``measured / threshold`` (``nan`` without a finite positive threshold)."""
        if not (math.isfinite(self.threshold) and self.threshold > 0):
            return math.nan
        return self.measured / self.threshold

    def describe(self, joint_names: Sequence[str] | None = None, hint: str | None = None) -> str:
        """One sentence naming what was measured and the threshold (:func:`describe_finding`)."""
        return describe_finding(self, joint_names, hint)

    def as_dict(self) -> dict:
        """JSON-ready dictionary (``inf``/``nan`` as ``None``)."""
        return {
            "kind": self.kind.value,
            "passed": self.passed,
            "failure": None if self.passed else self.failure.value,
            "measured": finite_or_none(self.measured),
            "threshold": finite_or_none(self.threshold),
            "ratio": finite_or_none(self.ratio),
            "joint": self.joint,
            "count": self.count,
            "unit": self.unit,
            "time": finite_or_none(self.time),
            "reference": finite_or_none(self.reference),
            "status": self.status or None,
            "limits": None if self.limits is None else [finite_or_none(x) for x in self.limits],
            "source": self.source or None,
        }


@dataclass(frozen=True)
class PositionLimits:
    """The URDF position limits the ``joint_limits`` check holds q_d and q against, per joint (velocity order).

    Only joints with finite, sane limits are checked: one configuration coordinate (revolute,
    prismatic, helical; not continuous), ``upper > lower`` and a range of at most
    :data:`MAX_LIMIT_RANGE` (what :meth:`~pbsmc_robot.model.RobotModel.tangent_bounds` reads).
    Read-only arrays.

    Attributes:
        lower: Lower limit ``(nv,)``, rad (m for prismatic joints); ``-inf`` for a joint without limits.
        upper: Upper limit ``(nv,)``; ``inf`` for a joint without limits.
        column: Column of ``q`` and ``q_d`` holding each joint's position ``(nv,)``; -1 for a
            joint without limits.
    """

    lower: np.ndarray
    upper: np.ndarray
    column: np.ndarray

    def __post_init__(self) -> None:
        lower = _frozen(self.lower)
        upper = _frozen(self.upper)
        column = np.array(self.column, dtype=np.int64)
        if not (lower.ndim == 1 and lower.shape == upper.shape == column.shape):
            raise DimensionError("position limits", ("nv",), (lower.shape, upper.shape, column.shape),
                                 "(lower, upper, column) of the same length")  # fmt: skip
        column.setflags(write=False)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "column", column)

    @classmethod
    def from_model(cls, model: Any) -> PositionLimits:
        """The limits of a ``pinocchio.Model``'s joints (``lowerPositionLimit``, ``upperPositionLimit``)."""
        nv = int(model.nv)
        lower, upper = np.full(nv, -math.inf), np.full(nv, math.inf)
        column = np.full(nv, -1, dtype=np.int64)
        for jid in range(1, int(model.njoints)):
            joint = model.joints[jid]
            if joint.nq != 1 or joint.nv != 1:
                continue  # continuous (cos, sin) and multi-dof joints: no position range
            iq, iv = int(joint.idx_q), int(joint.idx_v)
            low, up = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            if math.isfinite(low) and math.isfinite(up) and up > low and up - low <= MAX_LIMIT_RANGE:
                lower[iv], upper[iv], column[iv] = low, up, iq
        return cls(lower, upper, column)

    @property
    def limited(self) -> np.ndarray:
        """Which joints have a range the check holds them to ``(nv,)`` bool."""
        return self.column >= 0

    def as_dict(self) -> dict:
        """JSON-ready dictionary (no limit as None)."""
        return {
            "lower": [finite_or_none(x) for x in self.lower],
            "upper": [finite_or_none(x) for x in self.upper],
            "column": [int(c) for c in self.column],
        }


@dataclass(frozen=True)
class RunVerdict:
    """Whether a run was good, from :func:`run_verdict`.

    Attributes:
        status: :attr:`VerdictStatus.OK` or the most severe failure (:data:`VERDICT_STATUSES`).
        findings: One :class:`Finding` per check made, in the order tolerance, convergence,
            effort, torque rate, joint limits, saturation, completion.
        tolerance: Per-joint tolerance used ``(nv,)``, rad (m for prismatic joints).
        default_tolerance: Whether ``tolerance`` is the default rule (else it was given).
        settling_time: Start :math:`t_s` of the window of the tracking checks, s.
        effort_limit: Per-joint effort limit used ``(nv,)``, N m (``inf``: none).
        torque_rate_limit: Per-joint torque-rate limit ``(nv,)``, N m/s, or None (not checked).
    """

    status: VerdictStatus
    findings: tuple[Finding, ...]
    tolerance: np.ndarray
    default_tolerance: bool
    settling_time: float
    effort_limit: np.ndarray
    torque_rate_limit: np.ndarray | None

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", VerdictStatus(self.status))  # a status given by its value

    @property
    def passed(self) -> bool:
        """Whether every check passed."""
        return self.status is VerdictStatus.OK

    @property
    def failed(self) -> tuple[Finding, ...]:
        """The findings that failed."""
        return tuple(f for f in self.findings if not f.passed)

    @property
    def failures(self) -> tuple[VerdictStatus, ...]:
        """The failure of every failed finding, in the order of :attr:`findings`."""
        return tuple(f.failure for f in self.failed)

    @property
    def failure_names(self) -> tuple[VerdictStatus, ...]:
        """The distinct failures, most severe first (the first is :attr:`status`)."""
        return tuple(sorted(set(self.failures), key=lambda s: s.severity, reverse=True))

    def finding(self, kind: CheckKind | str) -> Finding | None:
        """The finding of one check, None if it was not made."""
        return next((f for f in self.findings if f.kind == kind), None)

    def lines(self, joint_names: Sequence[str] | None = None, hints: Mapping[str, str] | None = None) -> list[str]:
        """Printable lines: the verdict, then one line per check (:func:`verdict_lines`)."""
        return verdict_lines(self, joint_names, hints)

    def as_dict(self) -> dict:
        """JSON-ready dictionary (arrays as lists, ``inf``/``nan`` as ``None``)."""
        return {
            "status": self.status.value,
            "passed": self.passed,
            "failures": [s.value for s in self.failure_names],
            "tolerance": [finite_or_none(x) for x in self.tolerance],
            "default_tolerance": self.default_tolerance,
            "settling_time": finite_or_none(self.settling_time),
            "effort_limit": [finite_or_none(x) for x in self.effort_limit],
            "torque_rate_limit": None
            if self.torque_rate_limit is None
            else [finite_or_none(x) for x in self.torque_rate_limit],
            "findings": [f.as_dict() for f in self.findings],
        }


# ------------------------------------------------------------------------ the prose
def verdict_lines(
    verdict: RunVerdict, joint_names: Sequence[str] | None = None, hints: Mapping[str, str] | None = None
) -> list[str]:
    """Printable lines: ``verdict: PASS`` or ``verdict: FAIL (...)``, then one line per check.

    Failed checks come first, marked ``FAIL``; passed ones are marked ``pass``.

    Args:
        verdict: The verdict.
        joint_names: Names of the joints.
        hints: Per :class:`CheckKind` (its value), text appended after the threshold (e.g. the
            option that sets it).
    """
    hints = hints or {}
    if verdict.passed:
        head = "verdict: PASS"
    else:
        head = f"verdict: FAIL ({', '.join(s.value for s in verdict.failure_names)})"
    ordered = list(verdict.failed) + [f for f in verdict.findings if f.passed]
    return [head] + [
        f"  {'FAIL' if not f.passed else 'pass'}  {describe_finding(f, joint_names, hints.get(f.kind.value))}"
        for f in ordered
    ]


def describe_finding(finding: Finding, joint_names: Sequence[str] | None = None, hint: str | None = None) -> str:
    """One sentence naming what was measured and the threshold, e.g. for a console.

    Args:
        finding: The finding.
        joint_names: Names of the joints (default ``joint 0``, ``joint 1``...).
        hint: Appended in parentheses after the threshold (e.g. the option that sets it).
    """
    f = finding
    where = "" if f.joint is None else f" on {_joint(f.joint, joint_names)}"
    note = f" ({hint})" if hint else ""
    u = f.unit
    if f.kind is CheckKind.TOLERANCE:
        head = f"tracking error {f.measured:.3g} {u}{where} after settling (t >= {f.reference:.3g} s)"
        if f.passed:
            return f"{head} within the tolerance {f.threshold:.3g} {u}{note}"
        return (
            f"{head} exceeds the tolerance {f.threshold:.3g} {u}{note}: {f.ratio:.3g} times it, "
            f"{_n(f.count, 'sample')} over from t = {f.time:.3g} s"
        )
    if f.kind is CheckKind.CONVERGENCE:
        if not math.isfinite(f.measured):
            return "convergence not assessed (too few samples after settling)"
        halves = f"max error {f.reference:.3g} then {f.measured:.3g} {u}{where} in the two halves of the window"
        if f.passed:
            if f.measured <= f.threshold:
                return f"settled: {halves}, within the tolerance {f.threshold:.3g} {u}{note}"
            if f.measured >= f.reference:
                return f"error not decaying: {halves}"
            return f"error settled or decaying slowly: {halves} (fell by less than a factor {DECAY_FACTOR:g})"
        return (
            f"still converging: {halves}, a fall by more than a factor {DECAY_FACTOR:g}, still above the "
            f"tolerance {f.threshold:.3g} {u}{note}, on {_n(f.count, 'joint')}: run longer or start closer to q_d"
        )
    if f.kind is CheckKind.EFFORT:
        if not math.isfinite(f.threshold):
            return f"peak torque {f.measured:.3g} {u}{where}; no effort limit{note}"
        if f.passed:
            return f"peak torque {f.measured:.3g} {u}{where} within its effort limit {f.threshold:.3g} {u}{note}"
        return (
            f"torque {f.measured:.3g} {u}{where} exceeds its effort limit {f.threshold:.3g} {u}{note} "
            f"by {f.measured - f.threshold:.3g} {u} ({f.ratio:.3g} times it), "
            f"{_n(f.count, 'sample')} over from t = {f.time:.3g} s"
        )
    if f.kind is CheckKind.TORQUE_RATE:
        if f.passed:
            return f"peak torque rate {f.measured:.4g} {u}{where} within the limit {f.threshold:.4g} {u}{note}"
        return (
            f"torque rate {f.measured:.4g} {u}{where} exceeds the limit {f.threshold:.4g} {u}{note}: "
            f"{f.ratio:.3g} times it, {_n(f.count, 'control step')} over from t = {f.time:.3g} s"
        )
    if f.kind is CheckKind.JOINT_LIMITS:
        return _describe_joint_limits(f, where, note)
    if f.kind is CheckKind.SATURATION:
        if f.passed:
            return f"no torque clipped at a limit{note}"
        return (
            f"torque clipped at its limit at {_n(f.count, 'control step')} (most{where}) from "
            f"t = {f.time:.3g} s: the controller asked for more than the limit{note}"
        )
    if f.passed:
        return f"run completed ({f.measured:.4g} s)"
    return f"run {f.status}: stopped at t = {f.measured:.4g} s{note}"


def _describe_joint_limits(f: Finding, where: str, note: str) -> str:
    u = f.unit
    span = "" if f.limits is None else f" [{f.limits[0]:.6g}, {f.limits[1]:.6g}] {u}"
    if not math.isfinite(f.measured):
        return f"joint limits not assessed (no finite position){note}"
    if f.passed:
        if f.measured <= 0.0:
            return f"q_d and q within the joint ranges: closest{where}, {-f.measured:.3g} {u} inside{span}{note}"
        return (
            f"q_d and q within the joint ranges up to the tolerance {f.threshold:.3g} {u}: {f.measured:.3g} {u} "
            f"outside{span}{where}{note}"
        )
    who = "desired trajectory q_d" if f.source == "q_d" else "state q"
    other = "q" if f.source == "q_d" else "q_d"
    if not math.isfinite(f.reference):
        also = ""
    elif f.reference > f.threshold:
        also = f"; {other} leaves it by {f.reference:.3g} {u}"
    else:
        also = f"; {other} stays within it"
    return (
        f"{who}{where} leaves its range{span} by {f.measured:.3g} {u} (tolerance {f.threshold:.3g} {u}){note}, "
        f"{_n(f.count, 'sample')} out from t = {f.time:.3g} s{also}"
    )


# ------------------------------------------------------------------------ the checks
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
    error = np.asarray(result.tracking_error, dtype=float)
    tau = np.asarray(result.tau, dtype=float)
    nv = tau.shape[1]
    t0 = float(t[0]) if t.size else 0.0
    settle = float(result.metrics.settling_time) if settling_time is None else float(settling_time)
    if not settle >= 0.0:
        raise ParameterError(f"settling_time must be >= 0, got {settling_time!r}")

    if tolerance is None:
        tol = default_tolerance(_desired_range(result, nv))
    else:
        tol = _per_joint(tolerance, "tolerance", nv)
    findings: list[Finding] = []
    t = t - t0

    if t.size and np.any(np.isfinite(error)):
        findings += _tracking_findings(t, np.abs(error), tol, settle)

    limits = getattr(result, "effort_limit", None) if effort_limit is None else effort_limit
    eff = np.full(nv, math.inf) if limits is None else _per_joint(limits, "effort_limit", nv, allow_inf=True)
    findings.append(_limit_finding(CheckKind.EFFORT, t, np.abs(tau), eff, "N m"))

    rate_limit = None if torque_rate_limit is None else _per_joint(torque_rate_limit, "torque_rate_limit", nv)
    if rate_limit is not None:
        rate = np.abs(np.diff(tau, axis=0)) / float(result.metrics.control_period)
        findings.append(_limit_finding(CheckKind.TORQUE_RATE, t, rate, rate_limit, "N m/s"))

    position_limits = getattr(result, "position_limits", None)
    if position_limits is not None:
        limit_finding = _joint_limit_finding(t, result.q, result.q_d, position_limits)
        if limit_finding is not None:
            findings.append(limit_finding)

    count = int(result.saturation_count)
    findings.append(
        Finding(
            CheckKind.SATURATION,
            passed=count == 0,
            measured=float(count),
            threshold=0.0,
            joint=int(np.argmax(np.asarray(result.saturation_hits, dtype=float))) if count else None,
            count=count,
            unit="control steps",
            time=_first_saturation(result, t) if count else math.nan,
        )
    )
    done = result.status == "ok"
    covered = float(t[-1]) if t.size else 0.0
    findings.append(
        Finding(
            CheckKind.COMPLETION,
            passed=done,
            measured=covered,
            threshold=math.nan,
            count=0 if done else 1,
            unit="s",
            time=math.nan if done else covered,
            status=result.status,
        )
    )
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


def _n(count: int, word: str) -> str:
    return f"{count} {word}" + ("" if count == 1 else "s")


def _joint(index: int, names: Sequence[str] | None) -> str:
    if names is not None and 0 <= index < len(names):
        return f"joint {names[index]}"
    return f"joint {index}"


def _frozen(x: np.ndarray) -> np.ndarray:
    arr = np.array(x, dtype=float)
    arr.setflags(write=False)
    return arr
