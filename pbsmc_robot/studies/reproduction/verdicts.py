r"""Section 6's claims checked against the simulated metrics.

Each function takes the run records written to ``metrics.json`` (dictionaries of
:meth:`~pbsmc_robot.studies.reproduction.section6.PaperRun.as_dict`) and returns a
:class:`Verdict` whose status and text are computed from those numbers only. The
thresholds that turn a number into a verdict are the constants below, quoted in the
report.

Claims (Section 6):

1. sigma converges to zero in finite time, (1b) at t ~ 1.0;
2. with s = 2 the components converge simultaneously, with s = 1 independently;
3. the input chatters with r = 1 and much less with r = 1.3;
4. H_smc decreases monotonically (Theorem ``thm_tracking``);
5. the angles track the desired angles with both potentials.

These are checked on the runs of the paper's law sampled as printed
(``discretization == "explicit"``). When the records also hold implicit runs (the implicit
reaching step, ``docs/math.md``, "Sampled-time implementation: the implicit reaching
step"), three comparisons follow, each implicit run against the explicit run of the same
potential and rate:

6. its torque total variation per second is at most :data:`IMPLICIT_TV_FRACTION` of the
   explicit run's;
7. its sliding variables still reach zero: on the surface by the same reaching test as the
   explicit run, and from the settling time on within :data:`ZERO_FRACTION` of the
   explicit run's sliding band;
8. its reaching time is the explicit one's (within :data:`REACHING_MATCH`): the implicit
   step removes the chattering, it does not shorten the reaching phase; the dependence on
   the rate of both is reported.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

SIMULTANEOUS_FRACTION = 0.1
"""Components reach 'simultaneously' when their reaching times differ by at most this
fraction of the later one, 'independently' otherwise."""

CHATTER_FACTOR = 2.0
"""'Much less chattering': the chattering index of r = 1 at least this many times that of r = 1.3."""

TRACKING_FRACTION = 0.01
"""'Tracks': after the settling time, every joint's largest error is within this fraction
of the peak-to-peak range of its desired angle."""

PAPER_TIME_TOLERANCE = 0.3
"""The simulated reaching time matches the paper's t ~ 1.0 s when within this relative distance."""

RISE_SHRINK = 2.0
"""H_smc rises 'vanish as the period shrinks' when the largest rise at the fastest rate is
at least this many times smaller than at the slowest, for every potential."""

IMPLICIT_TV_FRACTION = 0.01
"""The implicit law 'removes the chattering' when its torque total variation per second is at
most this fraction of the explicit law's, for every potential and rate."""

ZERO_FRACTION = 0.01
"""An implicit run's sigma 'reaches zero' when, from the settling time on, every |sigma_i| is
within this fraction of the explicit run's sliding band of sigma_i (same potential and rate)."""

REACHING_MATCH = 0.1
"""The implicit and explicit reaching times 'agree' when they differ by at most this fraction
of the explicit one."""

CONFIRMED, PARTLY, NOT_CONFIRMED = "confirmed", "partly confirmed", "not confirmed"

Record = Mapping[str, Any]
"""A run record of ``metrics.json``."""


@dataclass(frozen=True)
class Verdict:
    """A claim of the paper, its status and the numbers behind it.

    Attributes:
        key: Short identifier (``finite_time``, ``paper_reaching_time``, ``simultaneity``,
            ``chattering``, ``monotone_storage``, ``tracking``).
        claim: The claim as the paper states it.
        status: ``"confirmed"``, ``"partly confirmed"`` or ``"not confirmed"``.
        evidence: Sentences with the numbers (markdown).
    """

    key: str
    claim: str
    status: str
    evidence: str

    def as_dict(self) -> dict:
        """JSON-ready form."""
        return {"key": self.key, "claim": self.claim, "status": self.status, "evidence": self.evidence}


# ---------------------------------------------------------------- helpers
def _inf(x: float | None) -> float:
    return math.inf if x is None else float(x)


def discretization(record: Record) -> str:
    """The record's law, ``"explicit"`` for records written before the implicit runs existed."""
    return str(record.get("discretization", "explicit"))


def explicit_records(records: Sequence[Record]) -> list[Record]:
    """The runs of the paper's law sampled as printed."""
    return [r for r in records if discretization(r) == "explicit"]


def implicit_pairs(records: Sequence[Record]) -> list[tuple[Record, Record]]:
    """(explicit, implicit) records of the same potential and rate, ordered by (rate, panel)."""
    pairs = []
    for imp in records:
        if discretization(imp) != "implicit":
            continue
        twin = next(
            (r for r in explicit_records(records)
             if r["panel"] == imp["panel"] and float(r["control_rate"]) == float(imp["control_rate"])),
            None,
        )  # fmt: skip
        if twin is not None:
            pairs.append((twin, imp))
    return sorted(pairs, key=lambda pair: (float(pair[1]["control_rate"]), pair[1]["panel"]))


def _times(record: Record) -> list[float]:
    return [_inf(x) for x in record["metrics"]["reaching_time"]]


def _rate(record: Record) -> str:
    rate = float(record["control_rate"])
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def _fmt_t(x: float) -> str:
    return "never" if not math.isfinite(x) else f"{x:.3f} s"


def _rates(records: Sequence[Record]) -> list[float]:
    return sorted({float(r["control_rate"]) for r in records})


def _pair(records: Sequence[Record], rate: float) -> tuple[Record | None, Record | None]:
    """The explicit (r = 1.3, s = 2) and (r = 1, s = 1) records at one rate (panels a and b)."""
    records = explicit_records(records)
    a = next((r for r in records if float(r["control_rate"]) == rate and r["panel"] == "a"), None)
    b = next((r for r in records if float(r["control_rate"]) == rate and r["panel"] == "b"), None)
    return a, b


def _status(flags: Sequence[bool]) -> str:
    if flags and all(flags):
        return CONFIRMED
    return PARTLY if any(flags) else NOT_CONFIRMED


def _label(record: Record, law: bool = False) -> str:
    text = f"({record['panel']}) r = {record['r']:g}, s = {record['s']:g}, {_rate(record)}"
    return f"{text}, {discretization(record)}" if law else text


# ---------------------------------------------------------------- claims
def finite_time(records: Sequence[Record]) -> Verdict:
    """Claim 1: every component of sigma reaches the surface, within the theorem's bound.

    The bound is :func:`~pbsmc_robot.studies.reproduction.section6.reaching_time_bound` with the
    smallest eigenvalue of Lambda~ met along the run.
    """
    lines, flags = [], []
    for rec in explicit_records(records):
        times = _times(rec)
        bound = _inf(rec.get("reaching_time_bound"))
        reached = all(math.isfinite(t) for t in times)
        within = reached and max(times) <= bound
        flags.append(within)
        band = rec["metrics"]["sliding_band"]
        band_txt = ", ".join("-" if b is None else f"{b:.2g}" for b in band)
        verdict = "within the bound" if within else ("later than the bound" if reached else "not reached")
        lines.append(
            f"- {_label(rec)}: sigma_i on the surface from t = "
            f"{', '.join(_fmt_t(t) for t in times)} (bound {_fmt_t(bound)}: {verdict}); "
            f"then |sigma_i| <= {band_txt}."
        )
    lines.append(
        "- Bound: the finite-time estimate of Theorem 2, U(0)^(1-b) / ((1-b) lambda r^2 k^(2-b)) with "
        "b = 2(r-1)/r and lambda the smallest eigenvalue of Lambda~ along the run (`reaching_time_bound`)."
    )
    return Verdict(
        "finite_time",
        "The sliding variables converge to zero in a finite time.",
        _status(flags),
        "\n".join(lines),
    )


def paper_reaching_time(records: Sequence[Record], paper_time: float = 1.0) -> Verdict:
    """Claim 1b: the reaching time is about the paper's (within PAPER_TIME_TOLERANCE)."""
    lines, flags = [], []
    for rec in explicit_records(records):
        t_last = max(_times(rec))
        close = math.isfinite(t_last) and abs(t_last - paper_time) <= PAPER_TIME_TOLERANCE * paper_time
        flags.append(close)
        ratio = f"{paper_time / t_last:.2g} times sooner" if math.isfinite(t_last) and t_last > 0 else "never"
        lines.append(
            f"- {_label(rec)}: last component on the surface at {_fmt_t(t_last)} ({ratio} than {paper_time:g} s)."
        )
    lines.append(
        f"- Tolerance {PAPER_TIME_TOLERANCE:.0%} of {paper_time:g} s. The reaching time follows from "
        "sigma_dot = -Lambda~ grad U (DotSigma) with the model of Table 1; it is reported as simulated, "
        "not tuned (erratum 3 of docs/math.md)."
    )
    return Verdict(
        "paper_reaching_time",
        f"The sliding variables reach zero at t ~ {paper_time:.1f} s.",
        _status(flags),
        "\n".join(lines),
    )


def simultaneity(records: Sequence[Record]) -> Verdict:
    """Claim 2: s = 2 simultaneous, s = 1 independent (relative spread of reaching times)."""
    lines, flags = [], []
    for rate in _rates(records):
        a, b = _pair(records, rate)
        if a is None or b is None:
            continue
        spreads = []
        for rec in (a, b):
            times = _times(rec)
            if all(math.isfinite(t) for t in times) and max(times) > 0:
                spreads.append((max(times) - min(times)) / max(times))
            else:
                spreads.append(math.nan)
        simultaneous = spreads[0] <= SIMULTANEOUS_FRACTION
        independent = spreads[1] > SIMULTANEOUS_FRACTION
        flags.append(bool(simultaneous and independent))
        lines.append(
            f"- {_rate(a)}: spread of the reaching times / later reaching time = "
            f"{spreads[0]:.1%} for s = {a['s']:g} ({'simultaneous' if simultaneous else 'not simultaneous'}), "
            f"{spreads[1]:.1%} for s = {b['s']:g} ({'independent' if independent else 'not independent'}); "
            f"threshold {SIMULTANEOUS_FRACTION:.0%}."
        )
    return Verdict(
        "simultaneity",
        "With U = 2||sigma||_2^1.3 the sliding variables converge simultaneously, with U = 2||sigma||_1 independently.",
        _status(flags),
        "\n".join(lines),
    )


def chattering(records: Sequence[Record]) -> Verdict:
    """Claim 3: chattering index of r = 1 at least CHATTER_FACTOR times that of r = 1.3."""
    lines, flags = [], []
    for rate in _rates(records):
        a, b = _pair(records, rate)
        if a is None or b is None:
            continue
        ca = float(a["metrics"]["chattering_index_total"])
        cb = float(b["metrics"]["chattering_index_total"])
        ratio = cb / ca if ca > 0 else math.inf
        flags.append(ratio >= CHATTER_FACTOR)
        ra = max(a["metrics"]["peak_torque_rate"])
        rb = max(b["metrics"]["peak_torque_rate"])
        lines.append(
            f"- {_rate(a)}: total variation of u per second {cb:.4g} N m/s with r = {b['r']:g} against "
            f"{ca:.4g} N m/s with r = {a['r']:g}: {ratio:.2f} times (threshold {CHATTER_FACTOR:g}); "
            f"peak torque rate {rb:.4g} against {ra:.4g} N m/s."
        )
    return Verdict(
        "chattering",
        "There is chattering in the input with r = 1, alleviated with r = 1.3.",
        _status(flags),
        "\n".join(lines),
    )


def monotone_storage(records: Sequence[Record]) -> Verdict:
    """Claim 4: no sampled rise of H_smc; else whether the rises shrink with the period."""
    records = explicit_records(records)
    lines = []
    any_rise = False
    for rec in records:
        m = rec["metrics"]
        n_up = int(m["hamiltonian_increases"])
        h0 = float(m["hamiltonian_initial"])
        if n_up == 0:
            lines.append(f"- {_label(rec)}: no rise in {rec['samples']} samples; H falls from {h0:.4g} to "
                         f"{m['hamiltonian_final']:.3g}.")  # fmt: skip
            continue
        any_rise = True
        lines.append(
            f"- {_label(rec)}: H falls from {h0:.4g} to {m['hamiltonian_final']:.3g}, monotonically until "
            f"t = {_fmt_t(_inf(m['hamiltonian_first_increase_time']))}; then {n_up} sampled rises "
            f"(largest {m['hamiltonian_max_increase']:.3g} = {m['hamiltonian_max_increase'] / h0:.2g} H(0), "
            f"total {m['hamiltonian_total_increase']:.3g})."
        )
    if not any_rise:
        return Verdict("monotone_storage", _H_CLAIM, CONFIRMED, "\n".join(lines))
    rates = _rates(records)
    shrinking: list[str] = []
    steady: list[str] = []
    if len(rates) >= 2:
        for panel in ("a", "b"):
            slow = next((r for r in records if r["panel"] == panel and float(r["control_rate"]) == rates[0]), None)
            fast = next((r for r in records if r["panel"] == panel and float(r["control_rate"]) == rates[-1]), None)
            if slow is None or fast is None:
                continue
            rise_slow = float(slow["metrics"]["hamiltonian_max_increase"])
            rise_fast = float(fast["metrics"]["hamiltonian_max_increase"])
            factor = rise_slow / rise_fast if rise_fast > 0 else math.inf
            (shrinking if factor >= RISE_SHRINK else steady).append(f"({panel})")
            lines.append(
                f"- ({panel}) from {_rate(slow)} to {_rate(fast)} the largest rise shrinks {factor:.3g} times "
                f"(threshold {RISE_SHRINK:g})."
            )
    status = PARTLY if shrinking and not steady else NOT_CONFIRMED
    if status == PARTLY:
        lines.append(
            "- Sampled with a zero-order hold, sigma chatters in its band and U(sigma) with it, so H_smc rises "
            "at every rate tried; the rises shrink with the period, as a monotone decrease in continuous time "
            "(Theorem 2) predicts ('partly confirmed')."
        )
    elif len(rates) < 2:
        lines.append("- One control rate only: whether the rises vanish with the period is not tested.")
    else:
        lines.append(
            f"- The largest rise does not shrink at least {RISE_SHRINK:g} times for {', '.join(steady)}: "
            "for the sampled loop the claim is not confirmed."
        )
    return Verdict("monotone_storage", _H_CLAIM, status, "\n".join(lines))


_H_CLAIM = "The Hamiltonians H_smc decrease monotonically (Theorem 2)."


def tracking(records: Sequence[Record]) -> Verdict:
    """Claim 5: after the settling time every joint error within TRACKING_FRACTION of its range."""
    lines, flags = [], []
    for rec in explicit_records(records):
        m = rec["metrics"]
        ranges = rec["desired_range"]
        max_err = m["tracking_max_error"]
        rmse = m["tracking_rmse"]
        ok = all(e is not None and e <= TRACKING_FRACTION * span for e, span in zip(max_err, ranges, strict=True))
        flags.append(ok)
        lines.append(
            f"- {_label(rec)}: for t >= {m['settling_time']:.3g} s, RMSE "
            f"{', '.join(f'{e:.2g}' for e in rmse)} rad, max error "
            f"{', '.join(f'{e:.2g}' for e in max_err)} rad against desired ranges "
            f"{', '.join(f'{s:.3g}' for s in ranges)} rad ({'tracks' if ok else 'does not track'}, "
            f"threshold {TRACKING_FRACTION:.0%} of the range)."
        )
    return Verdict(
        "tracking",
        "The angles track the desired trajectory with both potential functions.",
        _status(flags),
        "\n".join(lines),
    )


def _tv(record: Record) -> float:
    return float(record["metrics"]["chattering_index_total"])


def implicit_chattering(records: Sequence[Record]) -> Verdict:
    """Claim 6: implicit TV/s at most IMPLICIT_TV_FRACTION of the explicit TV/s, each potential and rate."""
    lines, flags = [], []
    for exp, imp in implicit_pairs(records):
        te, ti = _tv(exp), _tv(imp)
        ratio = ti / te if te > 0 else math.inf
        ok = ratio <= IMPLICIT_TV_FRACTION
        flags.append(ok)
        settled_e = exp.get("torque_variation_settled")
        settled_i = imp.get("torque_variation_settled")
        settled = (
            f"; from the settling time on {settled_i:.4g} against {settled_e:.4g} N m/s"
            if settled_e is not None and settled_i is not None
            else ""
        )
        lines.append(
            f"- {_label(imp)}: total variation of u per second {ti:.4g} N m/s implicit against {te:.4g} N m/s "
            f"explicit, {ratio:.3%} ({'at most' if ok else 'more than'} {IMPLICIT_TV_FRACTION:.0%}){settled}; "
            f"peak torque rate {max(imp['metrics']['peak_torque_rate']):.4g} against "
            f"{max(exp['metrics']['peak_torque_rate']):.4g} N m/s."
        )
    return Verdict(
        "implicit_chattering",
        f"The implicit law's torque total variation per second is at most {IMPLICIT_TV_FRACTION:.0%} of the "
        "explicit law's, for each potential and rate.",
        _status(flags),
        "\n".join(lines),
    )


def implicit_reaches_zero(records: Sequence[Record]) -> Verdict:
    """Claim 7: the implicit sigma reaches the surface and stays within ZERO_FRACTION of the explicit band."""
    lines, flags = [], []
    for exp, imp in implicit_pairs(records):
        times = _times(imp)
        band = [_inf(b) if b is not None else math.nan for b in exp["metrics"]["sliding_band"]]
        residual = [float(x) for x in imp["sigma_residual"]]
        reached = all(math.isfinite(t) for t in times)
        small = all(
            math.isfinite(b) and x <= ZERO_FRACTION * b for x, b in zip(residual, band, strict=True)
        )  # fmt: skip
        flags.append(reached and small)
        to_zero = imp.get("reaching_time_to_zero")
        zero_txt = (
            f"; within {ZERO_FRACTION:.0%} of that band from t = {', '.join(_fmt_t(_inf(t)) for t in to_zero)}"
            if to_zero is not None
            else ""
        )
        lines.append(
            f"- {_label(imp)}: on the surface from t = {', '.join(_fmt_t(t) for t in times)}"
            f"{zero_txt}; max |sigma_i| from t = {imp['metrics']['settling_time']:.3g} s on "
            f"{', '.join(f'{x:.2g}' for x in residual)} against the explicit sliding band "
            f"{', '.join(f'{b:.2g}' for b in band)} ({'within' if small else 'not within'} {ZERO_FRACTION:.0%} "
            f"of it); |sigma(T)| = {', '.join(f'{x:.2g}' for x in imp['sigma_final'])} "
            f"(explicit {', '.join(f'{x:.2g}' for x in exp['sigma_final'])})."
        )
    lines.append(
        f"- Tolerance: reached when every sigma_i passes the reaching test of the explicit runs and, from the "
        f"settling time (half the run) on, stays within {ZERO_FRACTION:.0%} of the sliding band of the explicit "
        "run of the same potential and rate (the explicit law cannot get below its band)."
    )
    return Verdict(
        "implicit_reaches_zero",
        "With the implicit law the sliding variables still reach zero.",
        _status(flags),
        "\n".join(lines),
    )


def implicit_reaching_time(records: Sequence[Record]) -> Verdict:
    """Claim 8: the implicit reaching time equals the explicit one within REACHING_MATCH, at every rate."""
    lines, flags = [], []
    pairs = implicit_pairs(records)
    for exp, imp in pairs:
        te, ti = max(_times(exp)), max(_times(imp))
        change = (ti - te) / te if math.isfinite(te) and math.isfinite(ti) and te > 0 else math.nan
        same = math.isfinite(change) and abs(change) <= REACHING_MATCH
        flags.append(same)
        lines.append(
            f"- {_label(imp)}: last component on the surface at {_fmt_t(ti)} implicit, {_fmt_t(te)} explicit "
            f"({change:+.1%}; {'the same' if same else 'not the same'} within {REACHING_MATCH:.0%})."
        )
    rates = sorted({float(imp["control_rate"]) for _, imp in pairs})
    if len(rates) >= 2:
        for panel in ("a", "b"):
            by_rate = {float(i["control_rate"]): (e, i) for e, i in pairs if i["panel"] == panel}
            if rates[0] not in by_rate or rates[-1] not in by_rate:
                continue
            (e0, i0), (e1, i1) = by_rate[rates[0]], by_rate[rates[-1]]
            parts = []
            for name, slow, fast in (("explicit", e0, e1), ("implicit", i0, i1)):
                t0, t1 = max(_times(slow)), max(_times(fast))
                rel = (t1 - t0) / t0 if math.isfinite(t0) and math.isfinite(t1) and t0 > 0 else math.nan
                parts.append(f"{name} {_fmt_t(t0)} -> {_fmt_t(t1)} ({rel:+.1%})")
            lines.append(f"- ({panel}) from {_rate(i0)} to {_rate(i1)}: reaching time {'; '.join(parts)}.")
    else:
        lines.append("- One control rate only: the dependence on the rate is not measured.")
    lines.append(
        "- The reaching phase is the continuous-time dynamics sigma_dot = -Lambda~ grad U, which both laws "
        "sample; the implicit step only changes what happens once sigma is within one step of zero."
    )
    return Verdict(
        "implicit_reaching_time",
        f"The implicit law does not shorten the reaching phase: its reaching time is the explicit law's within "
        f"{REACHING_MATCH:.0%} at every rate.",
        _status(flags),
        "\n".join(lines),
    )


def all_verdicts(records: Sequence[Record], paper_time: float = 1.0) -> list[Verdict]:
    """The paper's claims in its order (explicit runs), then the implicit comparisons if there are implicit runs."""
    out = [
        finite_time(records),
        paper_reaching_time(records, paper_time),
        simultaneity(records),
        chattering(records),
        monotone_storage(records),
        tracking(records),
    ]
    if implicit_pairs(records):
        out += [implicit_chattering(records), implicit_reaches_zero(records), implicit_reaching_time(records)]
    return out


def rate_dependence(records: Sequence[Record]) -> list[str]:
    """Sentences comparing the slowest and the fastest control rate for each potential and law."""
    rates = _rates(records)
    if len(rates) < 2:
        return ["Only one control rate was simulated."]
    lines = []
    laws = [d for d in ("explicit", "implicit") if any(discretization(r) == d for r in records)]
    for law in laws:
        for panel in ("a", "b"):
            lines += _rate_line(records, law, panel, rates)
    return lines


def _rate_line(records: Sequence[Record], law: str, panel: str, rates: list[float]) -> list[str]:
    same = [r for r in records if discretization(r) == law and r["panel"] == panel]
    slow = next((r for r in same if float(r["control_rate"]) == rates[0]), None)
    fast = next((r for r in same if float(r["control_rate"]) == rates[-1]), None)
    if slow is None or fast is None:
        return []
    ms, mf = slow["metrics"], fast["metrics"]
    t_s, t_f = _inf(ms["reaching_time_max"]), _inf(mf["reaching_time_max"])
    band_s = max((b for b in ms["sliding_band"] if b is not None), default=math.nan)
    band_f = max((b for b in mf["sliding_band"] if b is not None), default=math.nan)
    ci_s, ci_f = float(ms["chattering_index_total"]), float(mf["chattering_index_total"])
    up_s, up_f = float(ms["hamiltonian_max_increase"]), float(mf["hamiltonian_max_increase"])
    change = (t_f - t_s) / t_s if math.isfinite(t_s) and math.isfinite(t_f) and t_s > 0 else math.nan
    return [
        f"- ({panel}) r = {slow['r']:g}, s = {slow['s']:g}, {law}, {_rate(slow)} -> {_rate(fast)}: "
        f"reaching time {_fmt_t(t_s)} -> {_fmt_t(t_f)} ({change:+.1%}); "
        f"sliding band {band_s:.3g} -> {band_f:.3g} ({_ratio(band_s, band_f)} smaller); "
        f"{_residual_change(slow, fast)}"
        f"chattering index {ci_s:.4g} -> {ci_f:.4g} N m/s ({_ratio(ci_f, ci_s)} of the slower rate's); "
        f"H_smc rises {int(ms['hamiltonian_increases'])} -> {int(mf['hamiltonian_increases'])} "
        f"(largest {up_s:.3g} -> {up_f:.3g}); first rise at {_fmt_t(_inf(ms['hamiltonian_first_increase_time']))} "
        f"-> {_fmt_t(_inf(mf['hamiltonian_first_increase_time']))}."
    ]


def _residual_change(slow: Record, fast: Record) -> str:
    """'max |sigma| from the settling time on a -> b; ' if both records have it, else ''."""
    if "sigma_residual" not in slow or "sigma_residual" not in fast:
        return ""
    r_s, r_f = max(slow["sigma_residual"]), max(fast["sigma_residual"])
    return f"max |sigma| from the settling time on {r_s:.3g} -> {r_f:.3g}; "


def _ratio(num: float, den: float) -> str:
    if not (math.isfinite(num) and math.isfinite(den)) or den == 0:
        return "n/a"
    return f"{num / den:.3g}x"
