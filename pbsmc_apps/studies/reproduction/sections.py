"""The tables and sections of the reproduction's report: the runs, the implicit law, the rate dependence."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from pbsmc_apps.studies.reproduction import verdicts as vd
from pbsmc_apps.studies.reproduction.evidence import format_number, format_time, rate_text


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
