"""The markdown report of a reproduction: setup, verdicts, the implicit law, rate dependence, figures.

Everything in it is formatted from the run records of ``metrics.json`` and the verdicts
computed from them (:mod:`pbsmc_apps.studies.reproduction.verdicts`, values without prose):
this module writes every sentence, the evidence of each verdict included (:func:`evidence`),
and no sentence about the results is written ahead of the numbers. What the example does not test (measurement
noise, model error, torque limits) is stated as such, with the gain the implicit law
would pass noise with.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from pbsmc_apps.studies.reproduction import verdicts as vd

FIGURE_FILES = {
    "angles": "fig_angles.png",
    "sliding_variables": "fig_sliding_variables.png",
    "inputs": "fig_inputs.png",
    "hamiltonians": "fig_hamiltonians.png",
    "rate_dependence": "fig_rate_dependence.png",
    "implicit": "fig_implicit_vs_explicit.png",
}
"""File name of each figure in the output folder."""

FIGURE_CAPTIONS = {
    "angles": "Angles q (solid) and desired angles q^d (dotted), the paper's fig:angle; bottom: tracking errors "
    "of both laws",
    "sliding_variables": "Sliding variables sigma (fig:sliding_variable); middle: reaching phase and times of "
    "both laws; bottom: |sigma_i| of both laws, log scale",
    "inputs": "Inputs u (fig:input) of the explicit law (top) and the implicit law (middle); bottom: 50 ms of "
    "both at zero-order hold",
    "hamiltonians": "Hamiltonians H_smc (fig:Hamiltonian) of both laws; bottom: log scale",
    "rate_dependence": "||sigma||_inf, H_smc and 20 ms of u_1 at each control rate and law",
    "implicit": "Torque total variation per second and reaching times, explicit against implicit law",
}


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


# ---------------------------------------------------------------- tables and the implicit section
def rises_cell(rec: vd.RunRecord) -> str:
    """``"4757 (1.7e-05)"``: sampled rises of H_smc and the largest, J."""
    return f"{rec.hamiltonian_increases} ({format_number(rec.hamiltonian_max_increase, '.2g')})"


def runs_table(records: Sequence[vd.Record]) -> str:
    """Markdown table of the runs' main metrics."""
    head = (
        "| rate | potential | law | reaching t_1, t_2 [s] | bound [s] | sliding band | chattering [N m/s] "
        "| peak rate [N m/s] | H rises (largest) | first rise [s] | tracking RMSE [rad] | status | wall [s] |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    rows = [head]
    for rec in sorted(vd.as_runs(records), key=lambda r: (r.control_rate, r.discretization, r.panel)):
        cells = [
            rate_text(rec.control_rate),
            f"({rec.panel}) r={rec.r:g}, s={rec.s:g}",
            rec.discretization,
            ", ".join(format_number(t, ".4f") for t in rec.reaching_time),
            format_number(rec.reaching_time_bound),
            ", ".join(format_number(b, ".2g") for b in rec.sliding_band),
            format_number(rec.chattering_index_total, ".4g"),
            format_number(max(rec.peak_torque_rate), ".4g"),
            rises_cell(rec),
            format_number(rec.hamiltonian_first_increase_time, ".3f"),
            ", ".join(format_number(e, ".2g") for e in rec.tracking_rmse),
            rec.status,
            format_number(rec.wall_time, ".2f"),
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _pair_values(
    exp: vd.RunRecord, imp: vd.RunRecord, get: Callable[[vd.RunRecord], Sequence[float] | float | None], spec: str
) -> str:
    def one(rec: vd.RunRecord) -> str:
        value = get(rec)
        if value is None or isinstance(value, float | int):
            return format_number(value, spec)
        return ", ".join(format_number(v, spec) for v in value)

    return f"{one(exp)} / {one(imp)}"


def comparison_table(records: Sequence[vd.Record]) -> str:
    """Markdown table: each implicit run against the explicit run of the same potential and rate."""
    head = (
        "| rate | potential | TV/s of u, explicit / implicit [N m/s] | implicit / explicit "
        "| TV/s after t_s [N m/s] | reaching t_1, t_2 [s] | implicit within 1% of the band from [s] "
        "| max abs(sigma_i) after t_s | abs(sigma_i(T)) | H rises (largest [J]) | tracking RMSE [rad] |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    rows = [head.replace("1%", f"{vd.ZERO_FRACTION:.0%}")]
    for exp, imp in vd.implicit_pairs(records):
        te, ti = exp.chattering_index_total, imp.chattering_index_total
        to_zero = imp.reaching_time_to_zero
        cells = [
            rate_text(imp.control_rate),
            f"({imp.panel}) r={imp.r:g}, s={imp.s:g}",
            f"{te:.4g} / {ti:.4g}",
            f"{ti / te:.3%}" if te > 0 else "-",
            _pair_values(exp, imp, lambda r: r.torque_variation_settled, ".4g"),
            _pair_values(exp, imp, lambda r: r.reaching_time, ".4f"),
            "-" if to_zero is None else ", ".join(format_number(t, ".4f") for t in to_zero),
            _pair_values(exp, imp, lambda r: r.sigma_residual, ".2g"),
            _pair_values(exp, imp, lambda r: r.sigma_final, ".2g"),
            " / ".join(rises_cell(r) for r in (exp, imp)),
            _pair_values(exp, imp, lambda r: r.tracking_rmse, ".2g"),
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _span(values: Sequence[float], spec: str) -> str:
    lo, hi = min(values), max(values)
    return format(lo, spec) if format(lo, spec) == format(hi, spec) else f"{format(lo, spec)} to {format(hi, spec)}"


def _residual(rec: vd.RunRecord) -> float:
    return max(rec.sigma_residual) if rec.sigma_residual else math.nan


def implicit_section(records: Sequence[vd.Record]) -> list[str]:
    """Markdown lines: what the implicit law changes and where it does not help, with the numbers."""
    runs = vd.as_runs(records)
    pairs = vd.implicit_pairs(runs)
    if not pairs:
        return []
    tv_ratio = [i.chattering_index_total / e.chattering_index_total for e, i in pairs]
    res_e = [_residual(e) for e, _ in pairs]
    res_i = [_residual(i) for _, i in pairs]
    reach_change = [
        change
        for e, i in pairs
        if math.isfinite(change := vd.relative_change(e.reaching_time_max, i.reaching_time_max))
    ]
    lines = [
        "## The implicit law side by side",
        "",
        "The explicit law is the paper's, sampled as printed: it holds the torque computed with "
        "grad U(sigma_k) over the period, so once sigma is within one step of zero every step overshoots "
        "it and sigma chatters in a band set by the period (r = 1: the torque switches by its full "
        "amplitude; r = 1.3: grad U is continuous but not Lipschitz at zero). The implicit law changes "
        "one thing: in the same torque it replaces grad U(sigma_k) by the g of the backward-Euler "
        "(proximal) step x = w - h' Lambda~ g, g in dU(x), w = sigma_k + h' dhat_k, with the one-sample "
        "disturbance estimate dhat_k (derivation, solvers and properties in docs/math.md, 'Sampled-time "
        "implementation: the implicit reaching step'). Far from the surface g equals grad U at the "
        "predicted point, so the reaching phase is the same; near it g is the element of the "
        "subdifferential that lands the prediction on sigma = 0 instead of across it.",
        "",
        comparison_table(runs),
        "",
        "t_s: the settling time (half the run); TV/s: total variation of u per second, both joints "
        "(the chattering index); explicit / implicit in every cell with two values.",
        "",
        "What it changes, measured:",
        "",
        f"- the torque's total variation per second is {_span_percent(tv_ratio)} of the explicit law's "
        f"(threshold {vd.IMPLICIT_TV_FRACTION:.0%});",
        f"- after the settling time max |sigma_i| is {_span(res_i, '.2g')} against {_span(res_e, '.2g')} "
        f"with the explicit law ({_span([e / i for e, i in zip(res_e, res_i, strict=True) if i > 0], '.2g')} "
        "times smaller), where the explicit law keeps chattering in its band;",
        "- sampled rises of H_smc per run: "
        + "; ".join(
            f"({i.panel}) {rate_text(i.control_rate)} {_rises(e)} explicit, {_rises(i)} implicit" for e, i in pairs
        )
        + ";",
        "- with the implicit law the choice of the potential no longer decides the chattering: "
        + "; ".join(_potential_ratio(runs, rate) for rate in sorted({i.control_rate for _, i in pairs}))
        + ".",
        "",
        "Where it does not help, and what this example does not test:",
        "",
        f"- the reaching phase is not faster: the reaching times differ from the explicit ones by "
        f"{_span([100 * c for c in reach_change], '+.1f')}% (verdict below); {_reach_rate_words(runs)}; "
        "the time to the surface is set by sigma_dot = -Lambda~ grad U, which both laws sample alike;",
        "- tracking after the settling time: the largest joint RMSE with the implicit law over the explicit "
        "law's is " + "; ".join(_rmse_text(e, i) for e, i in pairs) + " (a ratio within a factor 2 counts as "
        "about the same): where it is about the same, the explicit band did not limit the tracking and the "
        "implicit law does not improve it;",
        "- single torque jumps: the total variation counts every step, the peak torque rate only the "
        "largest one. Where U is not differentiable at sigma_i = 0 (r = 1) the continuous-time law itself "
        "switches when a component reaches the surface, from the saturated to the equivalent value; the "
        "implicit law makes that switch once, within one period, so its peak torque rate is the jump times "
        "the rate: " + "; ".join(_jump_text(imp) for _, imp in pairs) + ";",
        "- measurement noise: the example measures q and p exactly. The implicit law passes noise on "
        "sigma into the torque with a gain of order 1/h' ("
        + ", ".join(f"{1.0 / h:g} 1/s at {rate_text(i.control_rate)}" for h, i in _horizons(pairs))
        + "), which a noisy sensor would need a longer horizon h' against; not tested here;",
        "- model error and disturbances: the controller's model is the plant, so the disturbance "
        "estimate dhat only absorbs the sampling drift of the tracking terms; rejection of a real "
        "disturbance or of model error is not tested here, nor are torque limits (none are set) or a "
        f"Lambda~ near singular (its smallest eigenvalue along the runs is "
        f"{min(r.lambda_min_along_run for r in runs):.3g}, so the positive part of the "
        "step is never used).",
        "",
    ]
    return lines


def _jump_text(rec: vd.RunRecord) -> str:
    """'(b) 1 kHz: largest jump 12.2 N m at t = 0.121 s (last reaching 0.119 s), peak rate 1.22e+04 N m/s'."""
    at = rec.torque_jump_time
    where = (
        f" at t = {at:.4f} s (last component on the surface at {format_time(rec.reaching_time_max)})"
        if at is not None
        else ""
    )
    return (
        f"({rec.panel}) {rate_text(rec.control_rate)}: largest one-step change "
        f"{format_number(rec.torque_jump_max, '.3g')} N m{where}, peak rate "
        f"{format_number(max(rec.peak_torque_rate), '.3g')} N m/s"
    )


def _horizons(pairs: Sequence[tuple[vd.RunRecord, vd.RunRecord]]) -> list[tuple[float, vd.RunRecord]]:
    out, seen = [], set()
    for _, imp in pairs:
        if imp.horizon is not None and imp.control_rate not in seen:
            seen.add(imp.control_rate)
            out.append((imp.horizon, imp))
    return out


def _reach_rate_words(runs: Sequence[vd.RunRecord]) -> str:
    """'from 1 kHz to 10 kHz the reaching time changes by +4.7%, +3.5% (explicit) and ... (implicit)'."""
    rates = vd.control_rates(runs)
    if len(rates) < 2:
        return "one control rate only, so its dependence on the rate is not measured"
    parts = []
    for law in ("explicit", "implicit"):
        changes = []
        for panel in vd.PANELS:
            slow, fast = vd.find_run(runs, panel, rates[0], law), vd.find_run(runs, panel, rates[-1], law)
            if slow is not None and fast is not None:
                change = vd.relative_change(slow.reaching_time_max, fast.reaching_time_max)
                if math.isfinite(change):
                    changes.append(f"({panel}) {change:+.1%}")
        if changes:
            parts.append(f"{', '.join(changes)} {law}")
    return f"from {rate_text(rates[0])} to {rate_text(rates[-1])} the reaching time changes by {'; '.join(parts)}"


def _potential_ratio(runs: Sequence[vd.RunRecord], rate: float) -> str:
    """'at 1 kHz TV/s of (b) / (a) 8.1 explicit, 1.0 implicit'."""
    parts = []
    for law in ("explicit", "implicit"):
        a, b = vd.find_run(runs, "a", rate, law), vd.find_run(runs, "b", rate, law)
        if a is not None and b is not None:
            ca, cb = a.chattering_index_total, b.chattering_index_total
            parts.append(f"{cb / ca:.3g} {law}" if ca > 0 else f"- {law}")
    return f"at {rate_text(rate)} the TV/s of (b) r = 1 over (a) r = 1.3 is {', '.join(parts)}"


def _rmse_text(exp: vd.RunRecord, imp: vd.RunRecord) -> str:
    """'(a) 1 kHz 1 (about the same)': largest joint RMSE, implicit over explicit."""
    e, i = max(exp.tracking_rmse), max(imp.tracking_rmse)
    where = f"({imp.panel}) {rate_text(imp.control_rate)}"
    if not e > 0:
        return f"{where} -"
    ratio = i / e
    words = "about the same" if 0.5 <= ratio <= 2.0 else ("lower" if ratio < 0.5 else "higher")
    return f"{where} {ratio:.3g} ({words})"


def _rises(rec: vd.RunRecord) -> str:
    """'4757 (largest 1.7e-05, first at 1.087 s)' or 'none'."""
    n = rec.hamiltonian_increases
    if n == 0:
        return "none"
    return (
        f"{n} (largest {rec.hamiltonian_max_increase:.2g} J, "
        f"first at {format_time(rec.hamiltonian_first_increase_time)})"
    )


def _span_percent(values: Sequence[float]) -> str:
    texts = [f"{100 * v:.2g}%" for v in (min(values), max(values))]
    return texts[0] if texts[0] == texts[1] else f"{texts[0]} to {texts[1]}"


# ---------------------------------------------------------------- the rate dependence
def rate_dependence(records: Sequence[vd.Record]) -> list[str]:
    """Sentences comparing the slowest and the fastest control rate for each potential and law."""
    runs = vd.as_runs(records)
    rates = vd.control_rates(runs)
    if len(rates) < 2:
        return ["Only one control rate was simulated."]
    lines = []
    for law in (d for d in ("explicit", "implicit") if any(r.discretization == d for r in runs)):
        for panel in vd.PANELS:
            slow, fast = vd.find_run(runs, panel, rates[0], law), vd.find_run(runs, panel, rates[-1], law)
            if slow is not None and fast is not None:
                lines.append(_rate_line(slow, fast))
    return lines


def _largest_band(rec: vd.RunRecord) -> float:
    return max((b for b in rec.sliding_band if not math.isnan(b)), default=math.nan)


def _rate_line(slow: vd.RunRecord, fast: vd.RunRecord) -> str:
    t_s, t_f = slow.reaching_time_max, fast.reaching_time_max
    band_s, band_f = _largest_band(slow), _largest_band(fast)
    ci_s, ci_f = slow.chattering_index_total, fast.chattering_index_total
    residual = (
        f"max |sigma| from the settling time on {max(slow.sigma_residual):.3g} -> {max(fast.sigma_residual):.3g}; "
        if slow.sigma_residual is not None and fast.sigma_residual is not None
        else ""
    )
    return (
        f"- ({slow.panel}) r = {slow.r:g}, s = {slow.s:g}, {slow.discretization}, {rate_text(slow.control_rate)} -> "
        f"{rate_text(fast.control_rate)}: reaching time {format_time(t_s)} -> {format_time(t_f)} "
        f"({vd.relative_change(t_s, t_f):+.1%}); sliding band {band_s:.3g} -> {band_f:.3g} "
        f"({_ratio(band_s, band_f)} smaller); {residual}"
        f"chattering index {ci_s:.4g} -> {ci_f:.4g} N m/s ({_ratio(ci_f, ci_s)} of the slower rate's); "
        f"H_smc rises {slow.hamiltonian_increases} -> {fast.hamiltonian_increases} "
        f"(largest {slow.hamiltonian_max_increase:.3g} -> {fast.hamiltonian_max_increase:.3g}); first rise at "
        f"{format_time(slow.hamiltonian_first_increase_time)} -> {format_time(fast.hamiltonian_first_increase_time)}."
    )


def _ratio(num: float, den: float) -> str:
    if not (math.isfinite(num) and math.isfinite(den)) or den == 0:
        return "n/a"
    return f"{num / den:.3g}x"


# ---------------------------------------------------------------- the report
def render_report(
    records: Sequence[vd.Record],
    verdict_list: Sequence[vd.Verdict],
    setup: Mapping[str, object],
    figure_prefix: str = "",
) -> str:
    """The report as markdown.

    Args:
        records: Run records (``metrics.json`` ``runs``).
        verdict_list: Verdicts computed from ``records``.
        setup: Setup facts (duration, rates, versions) to list.
        figure_prefix: Path prefix of the figure links (``""``: same folder).
    """
    lines = [
        "# Section 6 of the paper, reproduced",
        "",
        "Sakata, Fujimoto, Maruta, *Passivity-based sliding mode control for mechanical port-Hamiltonian "
        "systems*, Section 6 (numerical example), simulated with `pbsmc_robot`. Every number and verdict "
        "below is computed from `metrics.json` by `pbsmc_apps.studies.reproduction`.",
        "",
        "## Setup",
        "",
    ]
    lines += [f"- {key}: {value}" for key, value in setup.items()]
    paper = [v for v in verdict_list if not v.key.startswith("implicit_")]
    implicit = [v for v in verdict_list if v.key.startswith("implicit_")]
    lines += [
        "",
        "## The paper's claims against the simulation",
        "",
        "Checked on the runs of the paper's law sampled as printed (explicit).",
        "",
        "| claim | verdict |",
        "| --- | --- |",
    ]
    lines += [f"| {_cell(v.claim)} | **{v.status.value}** |" for v in paper]
    if implicit:
        lines += ["", "The implicit law against the explicit one (same potential and rate):", ""]
        lines += ["| claim | verdict |", "| --- | --- |"]
        lines += [f"| {_cell(v.claim)} | **{v.status.value}** |" for v in implicit]
    for v in paper + implicit:
        lines += ["", f"### {v.claim}", "", f"Verdict: **{v.status.value}**.", "", evidence(v)]
    lines += [
        "",
        "Thresholds of the verdicts: the paper's reaching time matches when within "
        f"{vd.PAPER_TIME_TOLERANCE:.0%} of it; simultaneous when the reaching times differ by at most "
        f"{vd.SIMULTANEOUS_FRACTION:.0%} of the later one; 'much less chattering' when the chattering "
        f"index of r = 1 is at least {vd.CHATTER_FACTOR:g} times that of r = 1.3; tracking when every "
        f"joint's largest error after the settling time is within {vd.TRACKING_FRACTION:.0%} of its "
        f"desired peak-to-peak range; sampled H_smc rises vanish with the period when the largest rise "
        f"shrinks at least {vd.RISE_SHRINK:g} times from the slowest to the fastest rate"
        + (
            f"; the implicit law removes the chattering when its torque total variation per second is at "
            f"most {vd.IMPLICIT_TV_FRACTION:.0%} of the explicit law's, its sigma reaches zero when every "
            f"component passes the reaching test and stays within {vd.ZERO_FRACTION:.0%} of the explicit "
            f"sliding band from the settling time on, and the reaching times agree when within "
            f"{vd.REACHING_MATCH:.0%} of the explicit ones."
            if implicit
            else "."
        ),
        "",
    ]
    runs = vd.as_runs(records)
    lines += implicit_section(runs)
    lines += [
        "## Dependence on the control rate (erratum 3 of docs/math.md)",
        "",
        runs_table(runs),
        "",
    ]
    lines += rate_dependence(runs)
    lines += [
        "",
        "Definitions (docs/simulation.md): reaching time = first sample from which sigma_i stays within "
        "twice the distance one step of the law moves it (2 dt |Lambda~| |grad U|); sliding band = max "
        "|sigma_i| after it; chattering index = total variation of u per second; H rises = sampled "
        "increases of H_smc above round-off; bound = the finite-time estimate of Theorem 2 "
        "(`reaching_time_bound`). The same definitions hold for both laws; with the implicit law "
        "grad U is the g of the implicit step.",
        "",
        "## Figures",
        "",
    ]
    for key, name in FIGURE_FILES.items():
        if key == "implicit" and not implicit:
            continue
        lines += [f"![{FIGURE_CAPTIONS[key]}]({figure_prefix}{name})", "", f"*{FIGURE_CAPTIONS[key]}.*", ""]
    return "\n".join(lines).rstrip() + "\n"
