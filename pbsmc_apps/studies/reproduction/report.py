"""The markdown report of a reproduction: setup, verdicts, the implicit law, rate dependence, figures.

Everything in it is formatted from the run records of ``metrics.json`` and the verdicts
computed from them (:mod:`pbsmc_apps.studies.reproduction.verdicts`, values without prose):
this module writes every sentence, the evidence of each verdict included (:func:`evidence`),
and no sentence about the results is written ahead of the numbers. What the example does not test (measurement
noise, model error, torque limits) is stated as such, with the gain the implicit law
would pass noise with.

The sentences of the evidence and the number formats are in
:mod:`~pbsmc_apps.studies.reproduction.evidence`, the tables and the implicit and rate
sections in :mod:`~pbsmc_apps.studies.reproduction.sections`; this module assembles the
report and re-exports their public names.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from pbsmc_apps.studies.reproduction import verdicts as vd
from pbsmc_apps.studies.reproduction.evidence import (
    _cell,
    check_sentence,
    evidence,
    format_number,
    format_time,
    rate_text,
    verdict_record,
)
from pbsmc_apps.studies.reproduction.sections import (
    comparison_table,
    implicit_section,
    rate_dependence,
    rises_cell,
    runs_table,
)

__all__ = [
    "FIGURE_CAPTIONS",
    "FIGURE_FILES",
    "check_sentence",
    "comparison_table",
    "evidence",
    "format_number",
    "format_time",
    "implicit_section",
    "rate_dependence",
    "rate_text",
    "render_report",
    "rises_cell",
    "runs_table",
    "verdict_record",
]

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
    paper = [v for v in verdict_list if not v.key.startswith("implicit_")]
    implicit = [v for v in verdict_list if v.key.startswith("implicit_")]
    runs = vd.as_runs(records)
    lines = _setup_lines(setup)
    lines += _claim_lines(paper, implicit)
    lines += ["", _thresholds_text(bool(implicit)), ""]
    lines += implicit_section(runs)
    lines += _rate_lines(runs)
    lines += _figure_lines(figure_prefix, bool(implicit))
    return "\n".join(lines).rstrip() + "\n"


def _setup_lines(setup: Mapping[str, object]) -> list[str]:
    """The title, the paper and the setup facts, one per line."""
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
    return lines + [f"- {key}: {value}" for key, value in setup.items()]


def _claim_lines(paper: Sequence[vd.Verdict], implicit: Sequence[vd.Verdict]) -> list[str]:
    """The verdict tables (the paper's claims; the implicit law's, if any), then each claim with its evidence."""
    lines = [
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
    for v in [*paper, *implicit]:
        lines += ["", f"### {v.claim}", "", f"Verdict: **{v.status.value}**.", "", evidence(v)]
    return lines


def _thresholds_text(implicit: bool) -> str:
    """The thresholds of the verdicts in a paragraph (the constants of :mod:`.verdicts`), the implicit ones if run."""
    return (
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
        )
    )


def _rate_lines(runs: Sequence[vd.RunRecord]) -> list[str]:
    """The dependence on the control rate: the runs' table, the slowest against the fastest rate, definitions."""
    lines = [
        "## Dependence on the control rate (erratum 3 of docs/math.md)",
        "",
        runs_table(runs),
        "",
    ]
    lines += rate_dependence(runs)
    return lines + [
        "",
        "Definitions (docs/simulation.md): reaching time = first sample from which sigma_i stays within "
        "twice the distance one step of the law moves it (2 dt |Lambda~| |grad U|); sliding band = max "
        "|sigma_i| after it; chattering index = total variation of u per second; H rises = sampled "
        "increases of H_smc above round-off; bound = the finite-time estimate of Theorem 2 "
        "(`reaching_time_bound`). The same definitions hold for both laws; with the implicit law "
        "grad U is the g of the implicit step.",
        "",
    ]


def _figure_lines(figure_prefix: str, implicit: bool) -> list[str]:
    """Each figure (:data:`FIGURE_FILES`, the implicit one only if run) with its caption."""
    lines = ["## Figures", ""]
    for key, name in FIGURE_FILES.items():
        if key == "implicit" and not implicit:
            continue
        lines += [f"![{FIGURE_CAPTIONS[key]}]({figure_prefix}{name})", "", f"*{FIGURE_CAPTIONS[key]}.*", ""]
    return lines
