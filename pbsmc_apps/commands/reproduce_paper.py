"""``pbsmc reproduce-paper``: Section 6 of the paper, figures, metrics and a report.

The console output is one verdict per claim, the files written, then where the report is
and, for each claim not (or only partly) confirmed, one line with what was measured against
what the paper (or the claim's threshold) says; the report holds the full evidence. Its last
lines say that a claim not confirmed is a finding, not a failure, and what the exit code is
(:data:`EXIT_HELP`). Progress goes to stderr, one line per run and phase as it starts.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbsmc_apps.exit_codes import EXIT_CODES
from pbsmc_robot.simulation.verdict_records import VerdictStatus

if TYPE_CHECKING:
    from pbsmc_apps.studies.reproduction.verdicts import Check, Verdict

NAME = "reproduce-paper"
DEFAULT_OUT = "out/reproduce-paper"
"""The folder written without ``--out`` (checked by the command line before the run: ``--force``)."""
HELP = (
    "simulate the paper's Section 6 (planar arm, both potentials, two control rates, the paper's explicit law and "
    "the implicit one); write figures, metrics, report"
)
LAWS = ("explicit", "implicit")

EXIT_INCOMPLETE = EXIT_CODES[VerdictStatus.INCOMPLETE]
"""Exit code when a run did not complete (diverged, a controller or integrator error): 5, as ``pbsmc simulate``."""

EXIT_HELP = f"""\
verdicts and exit codes:
  A claim 'not confirmed' or 'partly confirmed' is a finding: what the simulation measured
  against what the paper states. It is not a failure of the command.
  0  every run completed, whatever the verdicts
  2  bad arguments or a library error (nothing reproduced)
  {EXIT_INCOMPLETE}  a run did not complete (diverged, controller or integrator error); the report is written
"""


def _rates(text: str) -> tuple[float, ...]:
    try:
        rates = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"rates must be comma-separated numbers in Hz, got {text!r}") from exc
    if not rates or any(not r > 0 for r in rates):
        raise argparse.ArgumentTypeError(f"rates must be positive, got {text!r}")
    return rates


def _laws(text: str) -> tuple[str, ...]:
    laws = tuple(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
    if not laws or any(law not in LAWS for law in laws):
        raise argparse.ArgumentTypeError(f"laws must be comma-separated among {', '.join(LAWS)}, got {text!r}")
    return laws


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options: output folder, duration, control rates, plant oversampling, laws."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXIT_HELP
    parser.add_argument("--out", default=None, help="output folder (default out/reproduce-paper)")
    parser.add_argument("--duration", type=_positive, default=10.0, help="simulated time of each run, s (default 10)")
    parser.add_argument(
        "--rates",
        type=_rates,
        default=(1000.0, 10000.0),
        help="control rates in Hz, comma-separated; the four figures use the slowest (default 1000,10000)",
    )
    parser.add_argument("--plant-oversampling", type=int, default=5, help="plant steps per control period (default 5)")
    parser.add_argument(
        "--laws",
        type=_laws,
        default=LAWS,
        help="discretizations of the law, comma-separated: explicit (the paper's, as printed) and implicit "
        "(the implicit reaching step, period 1/rate); default explicit,implicit",
    )


def _range(values: Sequence[float], unit: str, digits: str = ".3g") -> str:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "never"
    lo, hi = min(finite), max(finite)
    text = f"{lo:{digits}} {unit}" if lo == hi else f"{lo:{digits}} to {hi:{digits}} {unit}"
    return text + (" (and never in some runs)" if len(finite) < len(values) else "")


def _why_finite_time(verdict: Verdict) -> str:
    def excess(check: Check) -> float:
        if not check.conditions["reached"]:
            return math.inf
        return check.measured["reaching_time_max"] - check.measured["bound"]

    worst = max(verdict.checks, key=excess)
    t, bound, (rec,) = worst.measured["reaching_time_max"], worst.measured["bound"], worst.runs
    when = "never" if not math.isfinite(t) else f"at {t:.3g} s"
    return (
        f"measured: sigma on the surface {when} in ({rec.panel}) at {rec.control_rate:g} Hz, against the "
        f"theorem's bound {bound:.3g} s; the paper: in finite time, within the bound"
    )


def _why_reaching_time(verdict: Verdict) -> str:
    times = [c.measured["reaching_time_max"] for c in verdict.checks]
    return (
        f"measured: sigma reaches the surface at {_range(times, 's')}; the paper: "
        f"t ~ {verdict.thresholds['paper_time']:.1f} s (tolerance {verdict.thresholds['tolerance']:.0%})"
    )


def _why_simultaneity(verdict: Verdict) -> str:
    parts = [
        f"{_range([100 * c.measured['spread_' + panel] for c in verdict.checks], '%', '.3g')} with s = {s_value:g}"
        for panel, s_value in (("a", 2), ("b", 1))
    ]
    return (
        f"measured: the reaching times of the two components differ by {' and '.join(parts)}; the paper: "
        f"simultaneous with s = 2, independent with s = 1 (threshold {verdict.thresholds['fraction']:.0%})"
    )


def _why_chattering(verdict: Verdict) -> str:
    ratios = [c.measured["ratio"] for c in verdict.checks if c.measured["chattering_a"] > 0]
    return (
        f"measured: the torque varies {_range(ratios, 'times')} as fast with r = 1 as with r = 1.3; the paper: "
        f"chattering with r = 1, alleviated with r = 1.3 (threshold {verdict.thresholds['factor']:g} times)"
    )


def _why_monotone(verdict: Verdict) -> str:
    rises = [c.runs[0].hamiltonian_increases for c in verdict.checks]
    factors = [f"({t.runs[0].panel}) {t.measured['shrink']:.3g}" for t in verdict.trends
               if math.isfinite(t.measured["shrink"])]  # fmt: skip
    shrink = ""
    if factors:
        slow, fast = verdict.trends[0].runs
        shrink = (
            f"; the largest rise is {' and '.join(factors)} times smaller at {fast.control_rate:g} Hz than at "
            f"{slow.control_rate:g} Hz"
        )
    return (
        f"measured: H_smc rises at {_range(rises, 'sampled steps', 'd')} of a run, by at most "
        f"{verdict.measured['max_increase_fraction']:.2g} H(0){shrink}; the paper: H_smc decreases monotonically"
    )


def _why_tracking(verdict: Verdict) -> str:
    m = verdict.measured
    return (
        f"measured: a joint error up to {m['error']:.2g} rad after t = {m['settling_time']:.3g} s, "
        f"{m['error_share_max']:.0%} of that joint's desired range; the paper: the angles track (threshold "
        f"{verdict.thresholds['fraction']:.0%} of the range)"
    )


_WHY: dict[str, tuple[str, Callable[[Verdict], str]]] = {
    "finite_time": ("finite-time convergence", _why_finite_time),
    "paper_reaching_time": ("reaching time", _why_reaching_time),
    "simultaneity": ("simultaneous / independent convergence", _why_simultaneity),
    "chattering": ("chattering", _why_chattering),
    "monotone_storage": ("monotone H_smc", _why_monotone),
    "tracking": ("tracking", _why_tracking),
}
"""The paper's claims: a short name, and the measured value against the paper's in one line."""


def why_not_confirmed(verdict: Verdict) -> str:
    """One line: the claim's short name, its status, what was measured against what was claimed.

    The paper's claims are summarised from the verdict's checks (the explicit runs); the others
    (the implicit law's, or a claim without checks) by the evidence sentence of their first
    failed check (else the first of their evidence), up to its first semicolon.
    """
    from pbsmc_apps.studies.reproduction.report import check_sentence, evidence

    name, why = _WHY.get(verdict.key, (verdict.key.replace("_", " "), None))
    if why is not None and verdict.checks:
        text = why(verdict)
    else:
        failed = [check_sentence(verdict, c) for c in verdict.failed]
        bullets = failed or [line for line in evidence(verdict).splitlines() if line.startswith("- ")]
        first = bullets[0][2:].strip() if bullets else verdict.claim
        text = f"measured: {first.replace('`', '').split('; ')[0]}; the claim: {verdict.claim}"
    return f"{name} ({verdict.status.value}): {text}"


def incomplete_runs(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """The runs of ``records`` (``metrics.json`` ``runs``) that did not complete, one phrase each.

    A run completed when its ``status`` is ``"ok"``; the others (``diverged``,
    ``controller_error``, ``integrator_failed``) stopped before their duration.
    """
    phrases = []
    for r in records:
        if r.get("status") != "ok":
            why = f" ({r['message']})" if r.get("message") else ""
            phrases.append(f"({r.get('panel')}) {r.get('potential')}, {r.get('discretization')} law, "
                           f"{float(r.get('control_rate', math.nan)):g} Hz: {r.get('status')}{why}")  # fmt: skip
    return phrases


def exit_code(records: Sequence[Mapping[str, Any]]) -> int:
    """0 when every run completed, whatever the verdicts; :data:`EXIT_INCOMPLETE` otherwise."""
    return EXIT_INCOMPLETE if incomplete_runs(records) else 0


def summary_lines(
    verdicts: Sequence[Verdict],
    files: Mapping[str, Path],
    records: Sequence[Mapping[str, Any]],
    duration: float,
) -> list[str]:
    """What ``pbsmc reproduce-paper`` prints on stdout after the runs.

    One verdict per claim, the files written, the report, one line per claim not (or partly)
    confirmed with what was measured, then the closing lines: a claim not confirmed is a finding,
    not a failure; the runs that did not complete, if any; the exit code (:func:`exit_code`).
    """
    from pbsmc_apps.studies.reproduction import DEFAULT_DURATION, Status

    lines = [f"{verdict.status.value:>17}: {verdict.claim}" for verdict in verdicts]
    lines += [f"wrote {path}  ({key})" for key, path in files.items()]
    if "report" in files:
        lines.append(f"report: {files['report']} (the evidence behind every verdict, with the figures)")
    doubtful = [v for v in verdicts if v.status is not Status.CONFIRMED]
    if doubtful:
        lines.append("not confirmed: what was measured, against the paper's claim:")
        lines += [f"  {why_not_confirmed(verdict)}" for verdict in doubtful]
    if doubtful and duration < DEFAULT_DURATION:
        lines.append(
            f"note: runs of {duration:g} s, shorter than the default {DEFAULT_DURATION:g} s: tracking and the "
            "sliding band are judged from the settling time (half the run) on"
        )
    if doubtful:
        found = ", ".join(
            f"{sum(v.status is status for v in verdicts)} {status.value}"
            for status in Status
            if status is not Status.CONFIRMED and any(v.status is status for v in verdicts)
        )
        lines.append(
            f"findings, not failures: {found} of {len(verdicts)} claims. A claim not confirmed is what the "
            "simulation measured against what the paper states; it does not fail the command."
        )
    else:
        lines.append(f"all {len(verdicts)} claims confirmed.")
    incomplete = incomplete_runs(records)
    if incomplete:
        lines.append(f"{len(incomplete)} of {len(records)} runs did not complete, so the verdicts that read them "
                     "are on partial runs: " + "; ".join(incomplete))  # fmt: skip
    code = exit_code(records)
    lines.append(
        f"exit code {code}: "
        + ("every run completed" if code == 0 else "a run did not complete")
        + f" (0: every run completed, whatever the verdicts; {EXIT_INCOMPLETE}: a run did not complete; "
        "2: bad arguments or a library error)."
    )  # fmt: skip
    return lines


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Run the reproduction, print the verdicts, the files and the closing lines; the exit code of :func:`exit_code`.

    Progress goes to stderr as each phase starts: the kernels' compilation on a fresh install,
    each run, the figures, the metrics and report.
    """
    from pbsmc_apps.studies.executors import announce_compile
    from pbsmc_apps.studies.reproduction import DEFAULT_OUT, reproduce_paper

    if args.plant_oversampling < 1:
        print("error: --plant-oversampling must be >= 1")
        return 2
    start = time.perf_counter()
    announce_compile()
    result = reproduce_paper(
        DEFAULT_OUT if args.out is None else args.out,
        args.duration,
        args.rates,
        args.plant_oversampling,
        args.laws,
        progress=_say,
    )
    _say(f"done in {time.perf_counter() - start:.0f} s")
    for line in summary_lines(result.verdicts, result.files, result.records, args.duration):
        print(line)
    return exit_code(result.records)
