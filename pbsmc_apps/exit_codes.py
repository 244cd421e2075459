"""Exit codes of the ``pbsmc`` commands: what a command makes of a run's verdict.

The library's verdict (:class:`pbsmc_robot.simulation.verdict_records.RunVerdict`) names the failures; the exit
code is the command line's convention and lives here, beside the commands.
"""

from __future__ import annotations

from collections.abc import Mapping

from pbsmc_robot.simulation.verdict_records import RunVerdict, VerdictStatus

EXIT_CODES: Mapping[VerdictStatus, int] = {
    VerdictStatus.OK: 0,
    VerdictStatus.MISSED_TOLERANCE: 3,
    VerdictStatus.STILL_CONVERGING: 3,
    VerdictStatus.SATURATED: 4,
    VerdictStatus.EXCEEDED_TORQUE_RATE: 4,
    VerdictStatus.EXCEEDED_EFFORT: 4,
    VerdictStatus.EXCEEDED_JOINT_LIMITS: 4,
    VerdictStatus.INCOMPLETE: 5,
    VerdictStatus.DIVERGED: 5,
}
"""Exit code of ``pbsmc simulate`` per verdict status: 0 pass, 3 tracking (missed tolerance,
still converging), 4 a limit (effort, torque rate, saturation, joint limits), 5 the run did not complete
(2 stays: bad arguments or a library error)."""

EXIT_OVER_BUDGET = 4
"""Exit code of ``pbsmc bench`` when a measured figure misses its speed budget (0 when every one is within)."""


def exit_code(verdict: RunVerdict) -> int:
    """Exit code of ``pbsmc simulate`` for ``verdict``: the highest over its failures, 0 when it passed."""
    return max((EXIT_CODES[s] for s in verdict.failures), default=0)


def verdict_record(verdict: RunVerdict) -> dict:
    """The verdict as written to ``metrics.json``: :meth:`RunVerdict.as_dict` with the ``exit_code``."""
    record = verdict.as_dict()
    ordered = {key: record[key] for key in ("status", "passed")}
    ordered["exit_code"] = exit_code(verdict)
    ordered.update(record)
    return ordered


EXIT_UNSTABLE_LOOP = 3
"""Exit code of ``pbsmc check-loop`` when the linearized sampled loop is unstable (0 when stable, 2 bad arguments)."""
