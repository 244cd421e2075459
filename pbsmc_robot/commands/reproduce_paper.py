"""``pbsmc reproduce-paper``: Section 6 of the paper, figures, metrics and a report.

The console output is one verdict per claim, the files written, then where the report is
and, for each claim not (or only partly) confirmed, one line with what was measured against
what the paper (or the claim's threshold) says; the report holds the full evidence.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

NAME = "reproduce-paper"
HELP = (
    "simulate the paper's Section 6 (planar arm, both potentials, two control rates, the paper's explicit law and "
    "the implicit one); write figures, metrics, report"
)
LAWS = ("explicit", "implicit")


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


def _last_reaching(record: Mapping[str, Any]) -> float:
    return max(math.inf if t is None else float(t) for t in record["metrics"]["reaching_time"])


def _why_finite_time(records: Sequence[Mapping[str, Any]]) -> str:
    def bound_of(r: Mapping[str, Any]) -> float:
        return math.inf if r.get("reaching_time_bound") is None else float(r["reaching_time_bound"])

    worst = max(
        records, key=lambda r: _last_reaching(r) - bound_of(r) if math.isfinite(_last_reaching(r)) else math.inf
    )
    t, bound = _last_reaching(worst), bound_of(worst)
    when = "never" if not math.isfinite(t) else f"at {t:.3g} s"
    return (
        f"measured: sigma on the surface {when} in ({worst['panel']}) at {worst['control_rate']:g} Hz, against the "
        f"theorem's bound {bound:.3g} s; the paper: in finite time, within the bound"
    )


def _why_reaching_time(records: Sequence[Mapping[str, Any]]) -> str:
    from pbsmc_robot.studies.reproduction.section6 import PAPER_REACHING_TIME
    from pbsmc_robot.studies.reproduction.verdicts import PAPER_TIME_TOLERANCE

    return (
        f"measured: sigma reaches the surface at {_range([_last_reaching(r) for r in records], 's')}; the paper: "
        f"t ~ {PAPER_REACHING_TIME:.1f} s (tolerance {PAPER_TIME_TOLERANCE:.0%})"
    )


def _why_simultaneity(records: Sequence[Mapping[str, Any]]) -> str:
    from pbsmc_robot.studies.reproduction.verdicts import SIMULTANEOUS_FRACTION

    def spread(r: Mapping[str, Any]) -> float:
        times = [math.inf if t is None else float(t) for t in r["metrics"]["reaching_time"]]
        return (max(times) - min(times)) / max(times) if all(map(math.isfinite, times)) else math.nan

    parts = [
        f"{_range([100 * spread(r) for r in records if r['panel'] == panel], '%', '.3g')} with s = {s_value:g}"
        for panel, s_value in (("a", 2), ("b", 1))
    ]
    return (
        f"measured: the reaching times of the two components differ by {' and '.join(parts)}; the paper: "
        f"simultaneous with s = 2, independent with s = 1 (threshold {SIMULTANEOUS_FRACTION:.0%})"
    )


def _why_chattering(records: Sequence[Mapping[str, Any]]) -> str:
    from pbsmc_robot.studies.reproduction.verdicts import CHATTER_FACTOR

    ratios = []
    for rate in sorted({float(r["control_rate"]) for r in records}):
        pair = {r["panel"]: float(r["metrics"]["chattering_index_total"]) for r in records
                if float(r["control_rate"]) == rate}  # fmt: skip
        if "a" in pair and "b" in pair and pair["a"] > 0:
            ratios.append(pair["b"] / pair["a"])
    return (
        f"measured: the torque varies {_range(ratios, 'times')} as fast with r = 1 as with r = 1.3; the paper: "
        f"chattering with r = 1, alleviated with r = 1.3 (threshold {CHATTER_FACTOR:g} times)"
    )


def _why_monotone(records: Sequence[Mapping[str, Any]]) -> str:
    rises = [int(r["metrics"]["hamiltonian_increases"]) for r in records]
    largest = max(
        float(r["metrics"]["hamiltonian_max_increase"]) / float(r["metrics"]["hamiltonian_initial"]) for r in records
    )
    rates = sorted({float(r["control_rate"]) for r in records})
    shrink = ""
    if len(rates) >= 2:
        factors = []
        for panel in ("a", "b"):
            rise = {float(r["control_rate"]): float(r["metrics"]["hamiltonian_max_increase"]) for r in records
                    if r["panel"] == panel}  # fmt: skip
            if rates[0] in rise and rates[-1] in rise and rise[rates[-1]] > 0:
                factors.append(f"({panel}) {rise[rates[0]] / rise[rates[-1]]:.3g}")
        if factors:
            shrink = (
                f"; the largest rise is {' and '.join(factors)} times smaller at {rates[-1]:g} Hz than at "
                f"{rates[0]:g} Hz"
            )
    return (
        f"measured: H_smc rises at {_range(rises, 'sampled steps', 'd')} of a run, by at most {largest:.2g} H(0)"
        f"{shrink}; the paper: H_smc decreases monotonically"
    )


def _why_tracking(records: Sequence[Mapping[str, Any]]) -> str:
    from pbsmc_robot.studies.reproduction.verdicts import TRACKING_FRACTION

    share, err, settle = -1.0, math.nan, math.nan
    for r in records:
        for e, span in zip(r["metrics"]["tracking_max_error"], r["desired_range"], strict=True):
            value = math.inf if e is None else float(e)
            if value / float(span) > share:
                share, err, settle = value / float(span), value, float(r["metrics"]["settling_time"])
    return (
        f"measured: a joint error up to {err:.2g} rad after t = {settle:.3g} s, {share:.0%} of that joint's desired "
        f"range; the paper: the angles track (threshold {TRACKING_FRACTION:.0%} of the range)"
    )


_WHY: dict[str, tuple[str, Callable[[Sequence[Mapping[str, Any]]], str]]] = {
    "finite_time": ("finite-time convergence", _why_finite_time),
    "paper_reaching_time": ("reaching time", _why_reaching_time),
    "simultaneity": ("simultaneous / independent convergence", _why_simultaneity),
    "chattering": ("chattering", _why_chattering),
    "monotone_storage": ("monotone H_smc", _why_monotone),
    "tracking": ("tracking", _why_tracking),
}
"""The paper's claims: a short name, and the measured value against the paper's in one line."""


def why_not_confirmed(verdict: Any, records: Sequence[Mapping[str, Any]]) -> str:
    """One line: the claim's short name, its status, what was measured against what was claimed.

    The paper's claims are summarised from the explicit runs' records; the others (the implicit
    law's) by the first piece of their evidence that fails its threshold.
    """
    from pbsmc_robot.studies.reproduction.verdicts import explicit_records

    name, why = _WHY.get(verdict.key, (verdict.key.replace("_", " "), None))
    text = ""
    if why is not None:
        try:
            text = why(explicit_records(records))
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            text = ""
    if not text:
        bullets = [line[2:].strip() for line in verdict.evidence.splitlines() if line.startswith("- ")]
        failing = [b for b in bullets if any(word in b for word in ("not ", "more than", "never", "later than"))]
        text = "measured: " + ((failing or bullets or [verdict.claim])[0]).replace("`", "").split("; ")[0]
        text += f"; the claim: {verdict.claim}"
    return f"{name} ({verdict.status}): {text}"


def run(args: argparse.Namespace) -> int:
    """Run the reproduction and print the verdicts and the written files."""
    from pbsmc_robot.studies.reproduction import DEFAULT_DURATION, DEFAULT_OUT, reproduce_paper

    if args.plant_oversampling < 1:
        print("error: --plant-oversampling must be >= 1")
        return 2
    result = reproduce_paper(
        DEFAULT_OUT if args.out is None else args.out,
        args.duration,
        args.rates,
        args.plant_oversampling,
        args.laws,
    )
    for verdict in result.verdicts:
        print(f"{verdict.status:>17}: {verdict.claim}")
    for key, path in result.files.items():
        print(f"wrote {path}  ({key})")
    print(f"report: {result.files['report']} (the evidence behind every verdict, with the figures)")
    doubtful = [v for v in result.verdicts if v.status != "confirmed"]
    if doubtful:
        print("not confirmed: what was measured, against the paper's claim:")
        for verdict in doubtful:
            print(f"  {why_not_confirmed(verdict, result.records)}")
    if doubtful and args.duration < DEFAULT_DURATION:
        print(
            f"note: runs of {args.duration:g} s, shorter than the default {DEFAULT_DURATION:g} s: tracking and the "
            "sliding band are judged from the settling time (half the run) on"
        )
    return 0
