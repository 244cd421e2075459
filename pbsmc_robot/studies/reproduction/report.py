"""The markdown report of a reproduction: setup, verdicts, the implicit law, rate dependence, figures.

Everything in it is formatted from the run records of ``metrics.json`` and the verdicts
computed from them (:mod:`pbsmc_robot.studies.reproduction.verdicts`); no sentence about the
results is written ahead of the numbers. What the example does not test (measurement
noise, model error, torque limits) is stated as such, with the gain the implicit law
would pass noise with.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from pbsmc_robot.studies.reproduction import verdicts as vd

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


def _fmt(x: float | None, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(float(x), spec)


def _cell(text: str) -> str:
    """Text safe inside a markdown table cell (norm bars escaped)."""
    return text.replace("|", "\\|")


def _rate(rate: float) -> str:
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def runs_table(records: Sequence[Mapping]) -> str:
    """Markdown table of the runs' main metrics."""
    head = (
        "| rate | potential | law | reaching t_1, t_2 [s] | bound [s] | sliding band | chattering [N m/s] "
        "| peak rate [N m/s] | H rises (largest) | first rise [s] | tracking RMSE [rad] | status | wall [s] |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    rows = [head]
    for rec in sorted(records, key=lambda r: (float(r["control_rate"]), vd.discretization(r), r["panel"])):
        m = rec["metrics"]
        rows.append(
            "| "
            + " | ".join(
                [
                    _rate(float(rec["control_rate"])),
                    f"({rec['panel']}) r={rec['r']:g}, s={rec['s']:g}",
                    vd.discretization(rec),
                    ", ".join(_fmt(t, ".4f") for t in m["reaching_time"]),
                    _fmt(rec.get("reaching_time_bound")),
                    ", ".join(_fmt(b, ".2g") for b in m["sliding_band"]),
                    _fmt(m["chattering_index_total"], ".4g"),
                    _fmt(max(m["peak_torque_rate"]), ".4g"),
                    f"{int(m['hamiltonian_increases'])} ({_fmt(m['hamiltonian_max_increase'], '.2g')})",
                    _fmt(m["hamiltonian_first_increase_time"], ".3f"),
                    ", ".join(_fmt(e, ".2g") for e in m["tracking_rmse"]),
                    rec["status"],
                    _fmt(rec["wall_time"], ".2f"),
                ]
            )
            + " |"
        )
    return "\n".join(rows)


def _pair_values(exp: Mapping, imp: Mapping, get: Callable[[Mapping], object], spec: str) -> str:
    def one(rec: Mapping) -> str:
        value = get(rec)
        if isinstance(value, list | tuple):
            return ", ".join(_fmt(v, spec) for v in value)
        return _fmt(value if value is None else float(value), spec)  # type: ignore[arg-type]

    return f"{one(exp)} / {one(imp)}"


def comparison_table(records: Sequence[Mapping]) -> str:
    """Markdown table: each implicit run against the explicit run of the same potential and rate."""
    head = (
        "| rate | potential | TV/s of u, explicit / implicit [N m/s] | implicit / explicit "
        "| TV/s after t_s [N m/s] | reaching t_1, t_2 [s] | implicit within 1% of the band from [s] "
        "| max abs(sigma_i) after t_s | abs(sigma_i(T)) | H rises (largest [J]) | tracking RMSE [rad] |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    rows = [head.replace("1%", f"{vd.ZERO_FRACTION:.0%}")]
    for exp, imp in vd.implicit_pairs(records):
        te = float(exp["metrics"]["chattering_index_total"])
        ti = float(imp["metrics"]["chattering_index_total"])
        to_zero = imp.get("reaching_time_to_zero")
        cells = [
            _rate(float(imp["control_rate"])),
            f"({imp['panel']}) r={imp['r']:g}, s={imp['s']:g}",
            f"{te:.4g} / {ti:.4g}",
            f"{ti / te:.3%}" if te > 0 else "-",
            _pair_values(exp, imp, lambda r: r.get("torque_variation_settled"), ".4g"),
            _pair_values(exp, imp, lambda r: r["metrics"]["reaching_time"], ".4f"),
            "-" if to_zero is None else ", ".join(_fmt(t, ".4f") for t in to_zero),
            _pair_values(exp, imp, lambda r: r["sigma_residual"], ".2g"),
            _pair_values(exp, imp, lambda r: r["sigma_final"], ".2g"),
            " / ".join(_rises_cell(r["metrics"]) for r in (exp, imp)),
            _pair_values(exp, imp, lambda r: r["metrics"]["tracking_rmse"], ".2g"),
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _rises_cell(m: Mapping) -> str:
    return f"{int(m['hamiltonian_increases'])} ({_fmt(m['hamiltonian_max_increase'], '.2g')})"


def _span(values: Sequence[float], spec: str) -> str:
    lo, hi = min(values), max(values)
    return format(lo, spec) if format(lo, spec) == format(hi, spec) else f"{format(lo, spec)} to {format(hi, spec)}"


def implicit_section(records: Sequence[Mapping]) -> list[str]:
    """Markdown lines: what the implicit law changes and where it does not help, with the numbers."""
    pairs = vd.implicit_pairs(records)
    if not pairs:
        return []
    tv_ratio = [float(i["metrics"]["chattering_index_total"]) / float(e["metrics"]["chattering_index_total"])
                for e, i in pairs]  # fmt: skip
    res_e = [max(e["sigma_residual"]) for e, _ in pairs]
    res_i = [max(i["sigma_residual"]) for _, i in pairs]
    reach_change = []
    for e, i in pairs:
        te, ti = vd._inf(e["metrics"]["reaching_time_max"]), vd._inf(i["metrics"]["reaching_time_max"])
        if math.isfinite(te) and math.isfinite(ti) and te > 0:
            reach_change.append((ti - te) / te)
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
        comparison_table(records),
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
            f"({i['panel']}) {_rate(float(i['control_rate']))} {_rises(e)} explicit, {_rises(i)} implicit"
            for e, i in pairs
        )
        + ";",
        "- with the implicit law the choice of the potential no longer decides the chattering: "
        + "; ".join(_potential_ratio(records, rate) for rate in sorted({float(i["control_rate"]) for _, i in pairs}))
        + ".",
        "",
        "Where it does not help, and what this example does not test:",
        "",
        f"- the reaching phase is not faster: the reaching times differ from the explicit ones by "
        f"{_span([100 * c for c in reach_change], '+.1f')}% (verdict below); {_reach_rate_words(records)}; "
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
        + ", ".join(
            f"{1.0 / float(h):g} 1/s at {_rate(float(i['control_rate']))}" for h, i in _horizons(pairs)
        )  # fmt: skip
        + "), which a noisy sensor would need a longer horizon h' against; not tested here;",
        "- model error and disturbances: the controller's model is the plant, so the disturbance "
        "estimate dhat only absorbs the sampling drift of the tracking terms; rejection of a real "
        "disturbance or of model error is not tested here, nor are torque limits (none are set) or a "
        f"Lambda~ near singular (its smallest eigenvalue along the runs is "
        f"{min(float(r['lambda_min_along_run']) for r in records):.3g}, so the positive part of the "
        "step is never used).",
        "",
    ]
    return lines


def _jump_text(rec: Mapping) -> str:
    """'(b) 1 kHz: largest jump 12.2 N m at t = 0.121 s (last reaching 0.119 s), peak rate 1.22e+04 N m/s'."""
    jump, at = rec.get("torque_jump_max"), rec.get("torque_jump_time")
    reach = vd._inf(rec["metrics"]["reaching_time_max"])
    where = f" at t = {at:.4f} s (last component on the surface at {vd._fmt_t(reach)})" if at is not None else ""
    return (
        f"({rec['panel']}) {_rate(float(rec['control_rate']))}: largest one-step change {_fmt(jump, '.3g')} N m"
        f"{where}, peak rate {_fmt(max(rec['metrics']['peak_torque_rate']), '.3g')} N m/s"
    )


def _horizons(pairs: Sequence[tuple[Mapping, Mapping]]) -> list[tuple[float, Mapping]]:
    out, seen = [], set()
    for _, imp in pairs:
        rate = float(imp["control_rate"])
        h = imp.get("horizon")
        if h is not None and rate not in seen:
            seen.add(rate)
            out.append((float(h), imp))
    return out


def _reach_rate_words(records: Sequence[Mapping]) -> str:
    """'from 1 kHz to 10 kHz the reaching time changes by +4.7%, +3.5% (explicit) and ... (implicit)'."""
    rates = sorted({float(r["control_rate"]) for r in records})
    if len(rates) < 2:
        return "one control rate only, so its dependence on the rate is not measured"
    parts = []
    for law in ("explicit", "implicit"):
        changes = []
        for panel in ("a", "b"):
            same = {float(r["control_rate"]): r for r in records if vd.discretization(r) == law and r["panel"] == panel}
            if rates[0] in same and rates[-1] in same:
                t0 = vd._inf(same[rates[0]]["metrics"]["reaching_time_max"])
                t1 = vd._inf(same[rates[-1]]["metrics"]["reaching_time_max"])
                if math.isfinite(t0) and math.isfinite(t1) and t0 > 0:
                    changes.append(f"({panel}) {(t1 - t0) / t0:+.1%}")
        if changes:
            parts.append(f"{', '.join(changes)} {law}")
    return f"from {_rate(rates[0])} to {_rate(rates[-1])} the reaching time changes by {'; '.join(parts)}"


def _potential_ratio(records: Sequence[Mapping], rate: float) -> str:
    """'at 1 kHz TV/s of (b) / (a) 8.1 explicit, 1.0 implicit'."""
    parts = []
    for law in ("explicit", "implicit"):
        same = {r["panel"]: r for r in records if vd.discretization(r) == law and float(r["control_rate"]) == rate}
        if "a" in same and "b" in same:
            a = float(same["a"]["metrics"]["chattering_index_total"])
            b = float(same["b"]["metrics"]["chattering_index_total"])
            parts.append(f"{b / a:.3g} {law}" if a > 0 else f"- {law}")
    return f"at {_rate(rate)} the TV/s of (b) r = 1 over (a) r = 1.3 is {', '.join(parts)}"


def _rmse_text(exp: Mapping, imp: Mapping) -> str:
    """'(a) 1 kHz 1 (about the same)': largest joint RMSE, implicit over explicit."""
    e, i = max(exp["metrics"]["tracking_rmse"]), max(imp["metrics"]["tracking_rmse"])
    where = f"({imp['panel']}) {_rate(float(imp['control_rate']))}"
    if not e > 0:
        return f"{where} -"
    ratio = i / e
    words = "about the same" if 0.5 <= ratio <= 2.0 else ("lower" if ratio < 0.5 else "higher")
    return f"{where} {ratio:.3g} ({words})"


def _rises(rec: Mapping) -> str:
    """'4757 (largest 1.7e-05, first at 1.087 s)' or 'none'."""
    m = rec["metrics"]
    n = int(m["hamiltonian_increases"])
    if n == 0:
        return "none"
    first = vd._inf(m["hamiltonian_first_increase_time"])
    return f"{n} (largest {float(m['hamiltonian_max_increase']):.2g} J, first at {vd._fmt_t(first)})"


def _span_percent(values: Sequence[float]) -> str:
    texts = [f"{100 * v:.2g}%" for v in (min(values), max(values))]
    return texts[0] if texts[0] == texts[1] else f"{texts[0]} to {texts[1]}"


def render_report(
    records: Sequence[Mapping],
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
        "below is computed from `metrics.json` by `pbsmc_robot.studies.reproduction`.",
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
    lines += [f"| {_cell(v.claim)} | **{v.status}** |" for v in paper]
    if implicit:
        lines += ["", "The implicit law against the explicit one (same potential and rate):", ""]
        lines += ["| claim | verdict |", "| --- | --- |"]
        lines += [f"| {_cell(v.claim)} | **{v.status}** |" for v in implicit]
    for v in paper + implicit:
        lines += ["", f"### {v.claim}", "", f"Verdict: **{v.status}**.", "", v.evidence]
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
    lines += implicit_section(records)
    lines += [
        "## Dependence on the control rate (erratum 3 of docs/math.md)",
        "",
        runs_table(records),
        "",
    ]
    lines += vd.rate_dependence(records)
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
