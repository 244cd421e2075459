"""The markdown report of a reproduction: setup, verdicts, rate dependence, figures.

Everything in it is formatted from the run records of ``metrics.json`` and the verdicts
computed from them (:mod:`pbsmc_robot.reproduction.verdicts`); no sentence about the
results is written ahead of the numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from pbsmc_robot.reproduction import verdicts as vd
from pbsmc_robot.reproduction.figures import FIGURE_FILES

FIGURE_CAPTIONS = {
    "angles": "Angles q (solid) and desired angles q^d (dashed), the paper's fig:angle",
    "sliding_variables": "Sliding variables sigma (fig:sliding_variable); bottom: reaching phase and times",
    "inputs": "Inputs u (fig:input); bottom: 50 ms at zero-order hold",
    "hamiltonians": "Hamiltonians H_smc (fig:Hamiltonian); bottom: log scale",
    "rate_dependence": "||sigma||_inf, H_smc and 20 ms of u_1 at each control rate",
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
        "| rate | potential | reaching t_1, t_2 [s] | bound [s] | sliding band | chattering [N m/s] "
        "| peak rate [N m/s] | H rises (largest) | first rise [s] | tracking RMSE [rad] | status | wall [s] |\n"
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    )
    rows = [head]
    for rec in sorted(records, key=lambda r: (float(r["control_rate"]), r["panel"])):
        m = rec["metrics"]
        rows.append(
            "| "
            + " | ".join(
                [
                    _rate(float(rec["control_rate"])),
                    f"({rec['panel']}) r={rec['r']:g}, s={rec['s']:g}",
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
        "below is computed from `metrics.json` by `pbsmc_robot.reproduction`.",
        "",
        "## Setup",
        "",
    ]
    lines += [f"- {key}: {value}" for key, value in setup.items()]
    lines += ["", "## The paper's claims against the simulation", "", "| claim | verdict |", "| --- | --- |"]
    lines += [f"| {_cell(v.claim)} | **{v.status}** |" for v in verdict_list]
    for v in verdict_list:
        lines += ["", f"### {v.claim}", "", f"Verdict: **{v.status}**.", "", v.evidence]
    lines += [
        "",
        "Thresholds of the verdicts: the paper's reaching time matches when within "
        f"{vd.PAPER_TIME_TOLERANCE:.0%} of it; simultaneous when the reaching times differ by at most "
        f"{vd.SIMULTANEOUS_FRACTION:.0%} of the later one; 'much less chattering' when the chattering "
        f"index of r = 1 is at least {vd.CHATTER_FACTOR:g} times that of r = 1.3; tracking when every "
        f"joint's largest error after the settling time is within {vd.TRACKING_FRACTION:.0%} of its "
        f"desired peak-to-peak range; sampled H_smc rises vanish with the period when the largest rise "
        f"shrinks at least {vd.RISE_SHRINK:g} times from the slowest to the fastest rate.",
        "",
        "## Dependence on the control rate (DESIGN.md erratum 3)",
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
        "(`reaching_time_bound`).",
        "",
        "## Figures",
        "",
    ]
    for key, name in FIGURE_FILES.items():
        lines += [f"![{FIGURE_CAPTIONS[key]}]({figure_prefix}{name})", "", f"*{FIGURE_CAPTIONS[key]}.*", ""]
    return "\n".join(lines).rstrip() + "\n"
