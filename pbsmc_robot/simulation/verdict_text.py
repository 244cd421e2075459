"""The sentences of a verdict, written in one place: :func:`verdict_lines` and :func:`describe_finding`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from pbsmc_robot.simulation.verdict_records import DECAY_FACTOR, CheckKind, Finding, RunVerdict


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


def _n(count: int, word: str) -> str:
    return f"{count} {word}" + ("" if count == 1 else "s")


def _joint(index: int, names: Sequence[str] | None) -> str:
    if names is not None and 0 <= index < len(names):
        return f"joint {names[index]}"
    return f"joint {index}"
