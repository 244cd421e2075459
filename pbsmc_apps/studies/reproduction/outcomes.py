"""Verdicts as values: a claim's :class:`Status`, the :class:`Check` of each comparison, the :class:`Verdict`.

The claim functions of :mod:`~pbsmc_apps.studies.reproduction.verdicts` build them; the
report (:mod:`~pbsmc_apps.studies.reproduction.report`) writes their evidence.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pbsmc_apps.studies.reproduction.records import RunRecord
from pbsmc_robot._enum import TextEnum
from pbsmc_robot._json import finite_or_none


class Status(TextEnum):
    """How far the simulation confirms a claim; compares, hashes, prints and serialises as the report's word."""

    CONFIRMED = "confirmed"
    PARTLY = "partly confirmed"
    NOT_CONFIRMED = "not confirmed"

    @classmethod
    def of(cls, passed: Sequence[bool]) -> Status:
        """Confirmed when every comparison passed (and there is one), partly when some did, else not."""
        if passed and all(passed):
            return cls.CONFIRMED
        return cls.PARTLY if any(passed) else cls.NOT_CONFIRMED


CONFIRMED, PARTLY, NOT_CONFIRMED = Status.CONFIRMED, Status.PARTLY, Status.NOT_CONFIRMED


@dataclass(frozen=True)
class Check:
    """One comparison behind a verdict.

    Attributes:
        runs: The records compared: one run; panels (a, b) at one rate; the (explicit,
            implicit) runs of one potential and rate; or the (slowest, fastest) rate of one
            panel and law.
        measured: The numbers measured, by name (units in each claim function's docstring).
        conditions: Each condition the claim asks of these runs and whether it holds; empty
            for a comparison that is only reported.
    """

    runs: tuple[RunRecord, ...]
    measured: dict[str, float]
    conditions: dict[str, bool] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """Whether every condition holds."""
        return all(self.conditions.values())


@dataclass(frozen=True)
class Verdict:
    """A claim of the paper, its status and the numbers behind it.

    Attributes:
        key: Short identifier (``finite_time``, ``paper_reaching_time``, ``simultaneity``,
            ``chattering``, ``monotone_storage``, ``tracking``, ``implicit_chattering``,
            ``implicit_reaches_zero``, ``implicit_reaching_time``).
        claim: The claim as the paper states it.
        status: :class:`Status`.
        measured: The claim's numbers over all its comparisons (extremes, counts), by name;
            ``nan`` where none.
        thresholds: What they were held against, by name (the module's constants).
        checks: The comparisons that decide the status.
        trends: Comparisons of the slowest and the fastest control rate (one per panel);
            they decide the status of ``monotone_storage`` only, and are reported elsewhere.
    """

    key: str
    claim: str
    status: Status
    measured: dict[str, float]
    thresholds: dict[str, float]
    checks: tuple[Check, ...] = ()
    trends: tuple[Check, ...] = ()

    @property
    def failed(self) -> tuple[Check, ...]:
        """The checks that did not pass."""
        return tuple(c for c in self.checks if not c.passed)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready key, claim, status, measured and thresholds (non-finite numbers as None)."""
        return {
            "key": self.key,
            "claim": self.claim,
            "status": self.status.value,
            "measured": {k: finite_or_none(v) for k, v in self.measured.items()},
            "thresholds": {k: finite_or_none(v) for k, v in self.thresholds.items()},
        }


def _extremes(name: str, values: Iterable[float]) -> dict[str, float]:
    """``{name_min, name_max}`` over the finite values (``nan`` if none)."""
    finite = [v for v in values if math.isfinite(v)]
    return {f"{name}_min": min(finite, default=math.nan), f"{name}_max": max(finite, default=math.nan)}


def _status(checks: Sequence[Check]) -> Status:
    return Status.of([c.passed for c in checks])
