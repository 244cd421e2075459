r"""Section 6's claims checked against the simulated metrics.

Each function takes the run records written to ``metrics.json`` (dictionaries of
:meth:`~pbsmc_robot.reproduction.section6.PaperRun.as_dict`) and returns a
:class:`Verdict` whose status and text are computed from those numbers only. The
thresholds that turn a number into a verdict are the constants below, quoted in the
report.

Claims (Section 6):

1. sigma converges to zero in finite time, (1b) at t ~ 1.0;
2. with s = 2 the components converge simultaneously, with s = 1 independently;
3. the input chatters with r = 1 and much less with r = 1.3;
4. H_smc decreases monotonically (Theorem ``thm_tracking``);
5. the angles track the desired angles with both potentials.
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
    """The (r = 1.3, s = 2) and (r = 1, s = 1) records at one rate (panels a and b)."""
    a = next((r for r in records if float(r["control_rate"]) == rate and r["panel"] == "a"), None)
    b = next((r for r in records if float(r["control_rate"]) == rate and r["panel"] == "b"), None)
    return a, b


def _status(flags: Sequence[bool]) -> str:
    if flags and all(flags):
        return CONFIRMED
    return PARTLY if any(flags) else NOT_CONFIRMED


def _label(record: Record) -> str:
    return f"({record['panel']}) r = {record['r']:g}, s = {record['s']:g}, {_rate(record)}"


# ---------------------------------------------------------------- claims
def finite_time(records: Sequence[Record]) -> Verdict:
    """Claim 1: every component of sigma reaches the surface, within the theorem's bound.

    The bound is :func:`~pbsmc_robot.reproduction.section6.reaching_time_bound` with the
    smallest eigenvalue of Lambda~ met along the run.
    """
    lines, flags = [], []
    for rec in records:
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
    for rec in records:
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
        "not tuned (DESIGN.md erratum 3)."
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
    for rec in records:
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


def all_verdicts(records: Sequence[Record], paper_time: float = 1.0) -> list[Verdict]:
    """The claims, in the paper's order."""
    return [
        finite_time(records),
        paper_reaching_time(records, paper_time),
        simultaneity(records),
        chattering(records),
        monotone_storage(records),
        tracking(records),
    ]


def rate_dependence(records: Sequence[Record]) -> list[str]:
    """Sentences comparing the slowest and the fastest control rate for each potential."""
    rates = _rates(records)
    if len(rates) < 2:
        return ["Only one control rate was simulated."]
    lines = []
    for panel in ("a", "b"):
        slow = next((r for r in records if r["panel"] == panel and float(r["control_rate"]) == rates[0]), None)
        fast = next((r for r in records if r["panel"] == panel and float(r["control_rate"]) == rates[-1]), None)
        if slow is None or fast is None:
            continue
        ms, mf = slow["metrics"], fast["metrics"]
        t_s, t_f = _inf(ms["reaching_time_max"]), _inf(mf["reaching_time_max"])
        band_s = max((b for b in ms["sliding_band"] if b is not None), default=math.nan)
        band_f = max((b for b in mf["sliding_band"] if b is not None), default=math.nan)
        ci_s, ci_f = float(ms["chattering_index_total"]), float(mf["chattering_index_total"])
        up_s, up_f = float(ms["hamiltonian_max_increase"]), float(mf["hamiltonian_max_increase"])
        change = (t_f - t_s) / t_s if math.isfinite(t_s) and math.isfinite(t_f) and t_s > 0 else math.nan
        lines.append(
            f"- ({panel}) r = {slow['r']:g}, s = {slow['s']:g}, {_rate(slow)} -> {_rate(fast)}: "
            f"reaching time {_fmt_t(t_s)} -> {_fmt_t(t_f)} ({change:+.1%}); "
            f"sliding band {band_s:.3g} -> {band_f:.3g} ({_ratio(band_s, band_f)} smaller); "
            f"chattering index {ci_s:.4g} -> {ci_f:.4g} N m/s ({_ratio(ci_f, ci_s)} of the slower rate's); "
            f"H_smc rises {int(ms['hamiltonian_increases'])} -> {int(mf['hamiltonian_increases'])} "
            f"(largest {up_s:.3g} -> {up_f:.3g}); first rise at {_fmt_t(_inf(ms['hamiltonian_first_increase_time']))} "
            f"-> {_fmt_t(_inf(mf['hamiltonian_first_increase_time']))}."
        )
    return lines


def _ratio(num: float, den: float) -> str:
    if not (math.isfinite(num) and math.isfinite(den)) or den == 0:
        return "n/a"
    return f"{num / den:.3g}x"
