"""The records of a verdict: what was checked (:class:`CheckKind`), how it ended (:class:`VerdictStatus`), the values.

:class:`Finding` (one check), :class:`RunVerdict` (all of a run's) and :class:`PositionLimits`
(what the ``joint_limits`` check holds q_d and q to) are values without prose: their sentences
are :mod:`pbsmc_robot.simulation.verdict_text`'s, the checks :mod:`pbsmc_robot.simulation.verdict`'s,
which re-exports every name here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pbsmc_robot._enum import TextEnum
from pbsmc_robot._json import finite_or_none
from pbsmc_robot.exceptions import DimensionError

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
    """A :attr:`RunVerdict.status`: ``ok`` or the failure of a check; behaves as its value (``"ok"``...).

    The members, least severe first, are the table of the possible statuses (``tuple(VerdictStatus)``);
    the verdict names the most severe failure. ``incomplete``: the run stopped on a controller or
    integrator error.
    """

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
        """Rank in the members' order (least severe first): 0 for ``ok``, the higher the more severe."""
        return tuple(VerdictStatus).index(self)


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
        """One sentence naming what was measured and the threshold (:func:`.verdict_text.describe_finding`)."""
        from pbsmc_robot.simulation.verdict_text import describe_finding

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
        status: :attr:`VerdictStatus.OK` or the most severe failure (the members of :class:`VerdictStatus`).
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
        """Printable lines: the verdict, then one line per check (:func:`.verdict_text.verdict_lines`)."""
        from pbsmc_robot.simulation.verdict_text import verdict_lines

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


def _frozen(x: np.ndarray) -> np.ndarray:
    arr = np.array(x, dtype=float)
    arr.setflags(write=False)
    return arr
