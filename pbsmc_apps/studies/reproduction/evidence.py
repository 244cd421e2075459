"""Numbers as text and the evidence of each verdict: the sentences of the reproduction's report.

:func:`evidence` writes one sentence per comparison of a verdict (:func:`check_sentence`) and
its closing lines; :func:`verdict_record` is the verdict as ``metrics.json`` holds it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from pbsmc_apps.studies.reproduction import verdicts as vd


# ---------------------------------------------------------------- numbers as text
def format_number(x: float | None, spec: str = ".3g") -> str:
    """``x`` formatted with ``spec``; ``"-"`` for None and non-finite values."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(float(x), spec)


def format_time(x: float) -> str:
    """A time of the evidence: ``"0.139 s"``, or ``"never"`` when not finite."""
    return "never" if not math.isfinite(x) else f"{x:.3f} s"


def rate_text(rate: float) -> str:
    """A control rate, Hz, as ``"500 Hz"`` or ``"10 kHz"``."""
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def _cell(text: str) -> str:
    """Text safe inside a markdown table cell (norm bars escaped)."""
    return text.replace("|", "\\|")


def _label(rec: vd.RunRecord) -> str:
    return f"({rec.panel}) r = {rec.r:g}, s = {rec.s:g}, {rate_text(rec.control_rate)}"


def _joined(values: Sequence[float], spec: str) -> str:
    return ", ".join(format(v, spec) for v in values)


# ---------------------------------------------------------------- the evidence of each verdict
def _finite_time_line(v: vd.Verdict, c: vd.Check) -> str:
    (rec,) = c.runs
    bound = c.measured["bound"]
    if c.conditions["within_bound"]:
        word = "within the bound"
    else:
        word = "later than the bound" if c.conditions["reached"] else "not reached"
    band = ", ".join("-" if math.isnan(b) else f"{b:.2g}" for b in rec.sliding_band)
    return (
        f"- {_label(rec)}: sigma_i on the surface from t = {', '.join(format_time(t) for t in rec.reaching_time)} "
        f"(bound {format_time(bound)}: {word}); then |sigma_i| <= {band}."
    )


def _finite_time_closing(v: vd.Verdict) -> list[str]:
    return [
        "- Bound: the finite-time estimate of Theorem 2, U(0)^(1-b) / ((1-b) lambda r^2 k^(2-b)) with "
        "b = 2(r-1)/r and lambda the smallest eigenvalue of Lambda~ along the run (`reaching_time_bound`)."
    ]


def _paper_time_line(v: vd.Verdict, c: vd.Check) -> str:
    (rec,) = c.runs
    last, paper = c.measured["reaching_time_max"], v.thresholds["paper_time"]
    ratio = f"{paper / last:.2g} times sooner" if math.isfinite(last) and last > 0 else "never"
    return f"- {_label(rec)}: last component on the surface at {format_time(last)} ({ratio} than {paper:g} s)."


def _paper_time_closing(v: vd.Verdict) -> list[str]:
    return [
        f"- Tolerance {v.thresholds['tolerance']:.0%} of {v.thresholds['paper_time']:g} s. The reaching time "
        "follows from sigma_dot = -Lambda~ grad U (DotSigma) with the model of Table 1; it is reported as "
        "simulated, not tuned (erratum 3 of docs/math.md)."
    ]


def _simultaneity_line(v: vd.Verdict, c: vd.Check) -> str:
    a, b = c.runs
    simultaneous = "simultaneous" if c.conditions["simultaneous"] else "not simultaneous"
    independent = "independent" if c.conditions["independent"] else "not independent"
    return (
        f"- {rate_text(a.control_rate)}: spread of the reaching times / later reaching time = "
        f"{c.measured['spread_a']:.1%} for s = {a.s:g} ({simultaneous}), "
        f"{c.measured['spread_b']:.1%} for s = {b.s:g} ({independent}); threshold {v.thresholds['fraction']:.0%}."
    )


def _chattering_line(v: vd.Verdict, c: vd.Check) -> str:
    a, b = c.runs
    m = c.measured
    return (
        f"- {rate_text(a.control_rate)}: total variation of u per second {m['chattering_b']:.4g} N m/s with "
        f"r = {b.r:g} against {m['chattering_a']:.4g} N m/s with r = {a.r:g}: {m['ratio']:.2f} times (threshold "
        f"{v.thresholds['factor']:g}); peak torque rate {m['peak_rate_b']:.4g} against {m['peak_rate_a']:.4g} N m/s."
    )


def _monotone_line(v: vd.Verdict, c: vd.Check) -> str:
    (rec,) = c.runs
    m = c.measured
    falls = f"H falls from {m['initial']:.4g} to {m['final']:.3g}"
    if c.conditions["no_rise"]:
        return f"- {_label(rec)}: no rise in {rec.samples} samples; {falls}."
    return (
        f"- {_label(rec)}: {falls}, monotonically until t = {format_time(m['first_increase_time'])}; then "
        f"{rec.hamiltonian_increases} sampled rises (largest {m['max_increase']:.3g} = "
        f"{m['max_increase'] / m['initial']:.2g} H(0), total {m['total_increase']:.3g})."
    )


def _monotone_closing(v: vd.Verdict) -> list[str]:
    if v.status is vd.Status.CONFIRMED:
        return []
    shrink = v.thresholds["shrink"]
    lines = [
        f"- ({slow.panel}) from {rate_text(slow.control_rate)} to {rate_text(fast.control_rate)} the largest rise "
        f"shrinks {t.measured['shrink']:.3g} times (threshold {shrink:g})."
        for t in v.trends
        for slow, fast in [t.runs]
    ]
    if v.status is vd.Status.PARTLY:
        lines.append(
            "- Sampled with a zero-order hold, sigma chatters in its band and U(sigma) with it, so H_smc rises "
            "at every rate tried; the rises shrink with the period, as a monotone decrease in continuous time "
            "(Theorem 2) predicts ('partly confirmed')."
        )
    elif v.measured["control_rates"] < 2:
        lines.append("- One control rate only: whether the rises vanish with the period is not tested.")
    else:
        steady = ", ".join(f"({t.runs[0].panel})" for t in v.trends if not t.passed)
        lines.append(
            f"- The largest rise does not shrink at least {shrink:g} times for {steady}: "
            "for the sampled loop the claim is not confirmed."
        )
    return lines


def _tracking_line(v: vd.Verdict, c: vd.Check) -> str:
    (rec,) = c.runs
    return (
        f"- {_label(rec)}: for t >= {rec.settling_time:.3g} s, RMSE {_joined(rec.tracking_rmse, '.2g')} rad, max "
        f"error {_joined(rec.tracking_max_error, '.2g')} rad against desired ranges "
        f"{_joined(rec.desired_range, '.3g')} rad ({'tracks' if c.passed else 'does not track'}, "
        f"threshold {v.thresholds['fraction']:.0%} of the range)."
    )


def _implicit_chattering_line(v: vd.Verdict, c: vd.Check) -> str:
    exp, imp = c.runs
    m = c.measured
    settled = (
        f"; from the settling time on {imp.torque_variation_settled:.4g} against {exp.torque_variation_settled:.4g} "
        "N m/s"
        if exp.torque_variation_settled is not None and imp.torque_variation_settled is not None
        else ""
    )
    return (
        f"- {_label(imp)}: total variation of u per second {m['implicit']:.4g} N m/s implicit against "
        f"{m['explicit']:.4g} N m/s explicit, {m['ratio']:.3%} ({'at most' if c.passed else 'more than'} "
        f"{v.thresholds['fraction']:.0%}){settled}; peak torque rate {m['peak_rate_implicit']:.4g} against "
        f"{m['peak_rate_explicit']:.4g} N m/s."
    )


def _reaches_zero_line(v: vd.Verdict, c: vd.Check) -> str:
    exp, imp = c.runs
    fraction = v.thresholds["fraction"]
    to_zero = imp.reaching_time_to_zero
    zero_txt = (
        f"; within {fraction:.0%} of that band from t = {', '.join(format_time(t) for t in to_zero)}"
        if to_zero is not None
        else ""
    )
    return (
        f"- {_label(imp)}: on the surface from t = {', '.join(format_time(t) for t in imp.reaching_time)}"
        f"{zero_txt}; max |sigma_i| from t = {imp.settling_time:.3g} s on {_joined(imp.sigma_residual or (), '.2g')} "
        f"against the explicit sliding band {_joined(exp.sliding_band, '.2g')} "
        f"({'within' if c.conditions['within'] else 'not within'} {fraction:.0%} of it); "
        f"|sigma(T)| = {_joined(imp.sigma_final or (), '.2g')} (explicit {_joined(exp.sigma_final or (), '.2g')})."
    )


def _reaches_zero_closing(v: vd.Verdict) -> list[str]:
    return [
        "- Tolerance: reached when every sigma_i passes the reaching test of the explicit runs and, from the "
        f"settling time (half the run) on, stays within {v.thresholds['fraction']:.0%} of the sliding band of the "
        "explicit run of the same potential and rate (the explicit law cannot get below its band)."
    ]


def _reaching_time_line(v: vd.Verdict, c: vd.Check) -> str:
    _, imp = c.runs
    m = c.measured
    return (
        f"- {_label(imp)}: last component on the surface at {format_time(m['implicit'])} implicit, "
        f"{format_time(m['explicit'])} explicit ({m['change']:+.1%}; {'the same' if c.passed else 'not the same'} "
        f"within {v.thresholds['match']:.0%})."
    )


def _reaching_time_closing(v: vd.Verdict) -> list[str]:
    lines = []
    for t in v.trends:
        slow, fast = t.runs
        parts = [
            f"{law} {format_time(t.measured[law + '_slow'])} -> {format_time(t.measured[law + '_fast'])} "
            f"({t.measured[law + '_change']:+.1%})"
            for law in ("explicit", "implicit")
        ]
        lines.append(
            f"- ({slow.panel}) from {rate_text(slow.control_rate)} to {rate_text(fast.control_rate)}: "
            f"reaching time {'; '.join(parts)}."
        )
    if v.measured["control_rates"] < 2:
        lines.append("- One control rate only: the dependence on the rate is not measured.")
    lines.append(
        "- The reaching phase is the continuous-time dynamics sigma_dot = -Lambda~ grad U, which both laws "
        "sample; the implicit step only changes what happens once sigma is within one step of zero."
    )
    return lines


def _nothing(v: vd.Verdict) -> list[str]:
    return []


_WRITERS: dict[str, tuple[Callable[[vd.Verdict, vd.Check], str], Callable[[vd.Verdict], list[str]]]] = {
    "finite_time": (_finite_time_line, _finite_time_closing),
    "paper_reaching_time": (_paper_time_line, _paper_time_closing),
    "simultaneity": (_simultaneity_line, _nothing),
    "chattering": (_chattering_line, _nothing),
    "monotone_storage": (_monotone_line, _monotone_closing),
    "tracking": (_tracking_line, _nothing),
    "implicit_chattering": (_implicit_chattering_line, _nothing),
    "implicit_reaches_zero": (_reaches_zero_line, _reaches_zero_closing),
    "implicit_reaching_time": (_reaching_time_line, _reaching_time_closing),
}
"""Per verdict key: the sentence of one check, and the sentences after the checks."""


def check_sentence(verdict: vd.Verdict, check: vd.Check) -> str:
    """The evidence line (markdown bullet) of one check of ``verdict``."""
    return _WRITERS[verdict.key][0](verdict, check)


def evidence(verdict: vd.Verdict) -> str:
    """The evidence of a verdict, markdown bullets with the numbers: one per check, then the rate trends and notes."""
    line, closing = _WRITERS[verdict.key]
    return "\n".join([line(verdict, c) for c in verdict.checks] + closing(verdict))


def verdict_record(verdict: vd.Verdict) -> dict:
    """The verdict as written to ``metrics.json``: key, claim, status, evidence, measured, thresholds."""
    out = verdict.as_dict()
    return {"key": out.pop("key"), "claim": out.pop("claim"), "status": out.pop("status"),
            "evidence": evidence(verdict), **out}  # fmt: skip
