"""The report of a comparison campaign (:mod:`pbsmc_apps.studies.campaign`): ``report.md`` and its files.

:func:`table_markdown` and :func:`table_csv` are the campaign's tables; :func:`write_report`
writes them with the records (JSON), the plots and ``report.md``. Every sentence of the
report is computed from the records: which controller tracks best per scenario, where
computed torque wins, where PBSMC with r > 1 beats the boundary-layer SMC on chattering
at equal tracking error (interpolating the SMC's error-chattering curve, swept over its
boundary layer, at PBSMC's error), and the verdicts on the implicit law
(:class:`Verdict`: its RMSE against explicit r = 1, its torque variation against the
smoothest controller, the horizon and alpha that tame it under measurement noise). Rows
are found by the records' ``family`` and parameter fields (``discretization``, ``r``,
``s``, ``horizon``, ``disturbance_gain``, ``params``), never by their label, which is for
display only.

The parts live beside this module: :mod:`~pbsmc_apps.studies.campaign.tables` (the tables
and the queries of the records), :mod:`~pbsmc_apps.studies.campaign.verdicts` (the targets
and :class:`Verdict`), :mod:`~pbsmc_apps.studies.campaign.plots`; this module writes the text
and re-exports their public names.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

from pbsmc_apps.studies.campaign.joint_friction import report_lines as friction_report_lines
from pbsmc_apps.studies.campaign.plots import _horizon_plot, _plots
from pbsmc_apps.studies.campaign.runner import SKIPPED, CampaignResult, RunRecord
from pbsmc_apps.studies.campaign.tables import (
    _fmt,
    _is_pbsmc,
    _ok,
    _ranking,
    best_per_scenario,
    chattering_at_equal_error,
    chattering_over_computed_torque,
    find_pbsmc,
    smoothest,
    table_csv,
    table_markdown,
)
from pbsmc_apps.studies.campaign.tuning import COMPUTED_TORQUE_FAMILY
from pbsmc_apps.studies.campaign.verdicts import (
    BEST_TARGET_SCENARIOS,
    COST_SCENARIO_NAME,
    ENCODER_SCENARIO_NAME,
    ENGINE_SCENARIO_NAME,
    EXACT_SCENARIO_NAME,
    NOISE_SCENARIO_NAME,
    NOISE_TARGET_FACTOR,
    REAL_LOOP_SCENARIO_NAME,
    RMSE_TARGET_FACTOR,
    RMSE_TARGET_SCENARIOS,
    SMOOTH_TARGET_EXCLUDED,
    SMOOTH_TARGET_FACTOR,
    TIE_BAND,
    HorizonChoice,
    Verdict,
    _matching,
    best_rmse_verdicts,
    horizon_choice,
    implicit_verdicts,
    noise_verdict,
    rmse_verdicts,
    smoothness_verdicts,
    tradeoff_counts,
)
from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN

__all__ = [
    "BEST_TARGET_SCENARIOS",
    "COST_SCENARIO_NAME",
    "ENCODER_SCENARIO_NAME",
    "ENGINE_SCENARIO_NAME",
    "EXACT_SCENARIO_NAME",
    "NOISE_SCENARIO_NAME",
    "NOISE_TARGET_FACTOR",
    "REAL_LOOP_SCENARIO_NAME",
    "RMSE_TARGET_FACTOR",
    "RMSE_TARGET_SCENARIOS",
    "SMOOTH_TARGET_EXCLUDED",
    "SMOOTH_TARGET_FACTOR",
    "TIE_BAND",
    "HorizonChoice",
    "Verdict",
    "best_per_scenario",
    "best_rmse_verdicts",
    "chattering_at_equal_error",
    "chattering_over_computed_torque",
    "count_lines",
    "find_pbsmc",
    "findings_record",
    "horizon_choice",
    "implicit_verdicts",
    "noise_verdict",
    "real_loop_section",
    "realistic_findings",
    "realistic_section",
    "rmse_verdicts",
    "smoothest",
    "smoothness_verdicts",
    "table_csv",
    "table_markdown",
    "tradeoff_counts",
    "write_report",
]


def write_report(
    result: CampaignResult,
    out: Path,
    tradeoff: CampaignResult | None = None,
    robot_label: str = "",
    horizon: CampaignResult | None = None,
) -> list[Path]:
    """Write ``table.md``, ``table.csv``, ``records.json``, the plots and ``report.md`` into ``out``.

    ``tradeoff`` is the r / s and boundary-layer sweep, ``horizon`` the implicit law's
    horizon / alpha sweep (``horizon.png`` and its verdict).
    """
    out.mkdir(parents=True, exist_ok=True)
    written = []
    (out / "table.md").write_text(table_markdown(result) + "\n")
    (out / "table.csv").write_text(table_csv(result))
    records: dict[str, Any] = {"campaign": [r.as_dict() for r in result.records]}
    if tradeoff is not None:
        records["tradeoff"] = [r.as_dict() for r in tradeoff.records]
    if horizon is not None:
        records["horizon"] = [r.as_dict() for r in horizon.records]
    records["findings"] = findings_record(result, tradeoff, horizon)
    (out / "records.json").write_text(json.dumps(records, indent=1, allow_nan=False))
    written += [out / "table.md", out / "table.csv", out / "records.json"]
    ran = result.without_skipped()  # the plots show what ran; the table keeps the skipped rows
    written += _plots(ran, tradeoff, out)
    if horizon is not None:
        written.append(_horizon_plot(ran, horizon, out))
    (out / "report.md").write_text(_report_text(result, tradeoff, robot_label, horizon))
    written.append(out / "report.md")
    return written


def findings_record(
    result: CampaignResult, tradeoff: CampaignResult | None = None, horizon: CampaignResult | None = None
) -> dict[str, Any]:
    """What ``report.md``'s sentences state, as values (``records.json`` ``findings``).

    ``chattering_over_computed_torque``: per PBSMC label, the scenarios where it varies its torque
    more than 10x as much as computed torque; ``verdicts``: the implicit law's targets (the
    fields of each :class:`Verdict` and its ``word``; empty without an implicit row);
    ``realistic``: :func:`realistic_findings`; ``tradeoff``: :func:`tradeoff_counts` per scenario of
    the sweep (None without one).
    """
    has_implicit = any(_is_pbsmc(r, "implicit") for r in result.records)
    verdicts = implicit_verdicts(result, horizon) if has_implicit else []
    return {
        "chattering_over_computed_torque": chattering_over_computed_torque(result),
        "realistic": realistic_findings(result),
        "verdicts": [{**dataclasses.asdict(v), "word": v.word} for v in verdicts],
        "tradeoff": None
        if tradeoff is None
        else {s: tradeoff_counts(tradeoff, s) for s in dict.fromkeys(r.scenario for r in tradeoff.records)},
    }


def _report_text(
    result: CampaignResult, tradeoff: CampaignResult | None, robot_label: str, horizon: CampaignResult | None = None
) -> str:
    """``report.md``: set-up and table, who wins where, the realistic, real-loop and implicit sections, trade-off."""
    has_implicit = any(_is_pbsmc(r, "implicit") for r in result.records)
    lines = _setup_lines(result, robot_label, has_implicit)
    lines += _winner_lines(result)
    lines += realistic_section(result, horizon)
    lines += friction_report_lines(result)
    lines += real_loop_section(result)
    if has_implicit:
        lines += _implicit_section(result, horizon)
    if tradeoff is not None:
        lines += _tradeoff_section(tradeoff)
    return "\n".join(lines) + "\n"


def _setup_lines(result: CampaignResult, robot_label: str, has_implicit: bool) -> list[str]:
    """The title, the set-up in a paragraph (arm, duration, bandwidth, factor, law), the plots and the table."""
    setup = result.setup
    law = (
        'PBSMC rows sampled implicit (the proximal reaching step of docs/math.md, "Sampled-time implementation: '
        "the implicit reaching step\": h = the control period, h' = h, default alpha) with explicit r = 1 "
        "as the reference"
        if has_implicit
        else "PBSMC rows sampled explicit (the paper's law as printed)"
    )
    return [
        f"# PBSMC against the usual controllers{': ' + robot_label if robot_label else ''}",
        "",
        f"Arm `{setup.robot.name}`, joint sinusoids, {setup.duration:g} s per run, nominal bandwidth "
        f"omega = {setup.bandwidth:g} rad/s for every controller (gains in `pbsmc_apps/studies/campaign/tuning.py`), "
        f"PBSMC factor `{setup.factor}`, {law}. Metrics after half the run; chattering = total variation "
        "of the torque per second (docs/simulation.md).",
        "",
        "![tracking RMSE](rmse.png)",
        "",
        "![chattering](chattering.png)",
        "",
        "## Table",
        "",
        table_markdown(result),
        "",
        "## What the numbers say",
        "",
    ]


def _winner_lines(result: CampaignResult) -> list[str]:
    """The failed runs, then per scenario who tracks best, varies least and spends least torque.

    Then where computed torque wins, and where each PBSMC row varies its torque more than 10x
    as much as computed torque.
    """
    lines = []
    failed = [r for r in result.records if r.status not in ("ok", SKIPPED)]
    if failed:
        lines.append("Runs that did not finish normally (kept in the table): " + ", ".join(
            f"{r.controller} / {r.scenario} ({r.status})" for r in failed) + ".")  # fmt: skip
    else:
        ran = "that ran " if result.skipped else ""
        lines.append(f"Every run {ran}finished (status ok).")
    lines += _skipped_lines(result)
    lines.append("")
    best = best_per_scenario(result)
    ct_wins = [s for s, r in best.items() if r.family == COMPUTED_TORQUE_FAMILY]
    smooth_wins, torque_wins = [], []
    for s, r in best.items():
        runs = [x for x in _ok(result.records) if x.scenario == s]
        calm = min(runs, key=lambda x: x.chattering)
        light = min(runs, key=lambda x: x.torque_rms)
        if calm.family == COMPUTED_TORQUE_FAMILY:
            smooth_wins.append(s)
        if light.family == COMPUTED_TORQUE_FAMILY:
            torque_wins.append(s)
        lines.append(
            f"- **{s}**: lowest tracking RMSE {r.rmse:.3g} rad by {r.controller}; smoothest torque "
            f"{calm.chattering:.3g} N m/s by {calm.controller} (its RMSE {calm.rmse:.3g} rad); lowest RMS "
            f"torque {light.torque_rms:.3g} N m by {light.controller}."
        )
    lines.append("")
    lines.append(
        "Computed torque has the lowest tracking error in: " + (", ".join(ct_wins) if ct_wins else "no scenario")
        + "; the smoothest torque in: " + (", ".join(smooth_wins) if smooth_wins else "no scenario")
        + "; the lowest RMS torque in: " + (", ".join(torque_wins) if torque_wins else "no scenario") + "."
    )  # fmt: skip
    for label, chat_loss in chattering_over_computed_torque(result).items():
        lines.append(
            f"{label} varies its torque more than 10x as much as computed torque in: "
            + (", ".join(chat_loss) if chat_loss else "no scenario") + "."
        )  # fmt: skip
    lines.append("")
    return lines


def _skipped_lines(result: CampaignResult) -> list[str]:
    """One sentence per skipped scenario: its runs were not attempted, and why (a missing extra)."""
    reasons = dict.fromkeys((r.scenario, r.message) for r in result.skipped)
    return [
        f"Scenario {scenario} skipped ({sum(r.scenario == scenario for r in result.skipped)} runs, rows of status "
        f"'skipped', not failures): {message}."
        for scenario, message in reasons
    ]


def count_lines(name: str, part: CampaignResult, examples: int = 3) -> list[str]:
    """The end of ``pbsmc compare``'s stderr for one part of the campaign: its skipped and failed runs.

    Skipped runs are counted per scenario; failed ones grouped by message, each distinct
    message once with its count and up to ``examples`` of its rows. Empty when every run ran.
    """
    lines = []
    total = len(part.records)
    if part.skipped:
        scenarios = Counter(r.scenario for r in part.skipped)
        lines.append(
            f"{name}: {len(part.skipped)} of {total} runs skipped, not failed ("
            + ", ".join(f"scenario {s!r}: {n} runs" for s, n in scenarios.items())
            + "; its package is not installed)"
        )  # fmt: skip
    if part.failed:
        groups: dict[str, list[RunRecord]] = {}
        for r in part.failed:
            groups.setdefault(r.message, []).append(r)
        lines.append(f"{name}: {len(part.failed)} of {total} runs failed (rows of status 'failed'):")
        for message, rows in groups.items():
            shown = ", ".join(f"{r.controller} / {r.scenario}" for r in rows[:examples])
            more = f" and {len(rows) - examples} more" if len(rows) > examples else ""
            lines.append(f"  {len(rows)} x {message} ({shown}{more})")
    return lines


def _tradeoff_section(tradeoff: CampaignResult) -> list[str]:
    """Robustness against chattering: per scenario of the sweep, PBSMC with r > 1 against the SMC at equal error.

    Each comparable point's chattering ratio (:func:`chattering_at_equal_error`; within
    :data:`TIE_BAND` of 1 is the same), the wins per law, and the PBSMC runs below the SMC's
    lowest error.
    """
    lines = ["## Robustness against chattering", "", "![trade-off](tradeoff.png)", ""]
    for s in dict.fromkeys(r.scenario for r in tradeoff.records):
        rows = chattering_at_equal_error(tradeoff, s)
        comparable = [row for row in rows if row["ratio"] == row["ratio"]]
        counts = tradeoff_counts(tradeoff, s)
        lines.append(f"**{s}**: {counts['comparable']} of {counts['points']} PBSMC runs with r > 1 fall inside the "
                     "error range of the SMC sweep.")  # fmt: skip
        for row in comparable:
            verdict = "less" if row["ratio"] < 1 - TIE_BAND else ("more" if row["ratio"] > 1 + TIE_BAND else "same")
            lines.append(
                f"- {row['controller']}: RMSE {row['rmse']:.3g} rad, chattering {row['chattering']:.3g} N m/s "
                f"against {row['smc_chattering']:.3g} for the SMC at the same error: {verdict} "
                f"({row['ratio']:.3g}x)."
            )
        for law_name, won in counts["wins"].items():
            lines.append(
                f"{law_name.capitalize()} PBSMC with r > 1 beats the boundary-layer SMC on chattering at "
                f"equal error in {won['wins']} of {won['of']} comparable points here (by more than "
                f"{TIE_BAND:.0%})."
            )
        floor, under = counts["smc_floor"], counts["below_floor"]
        if floor is not None:
            lines.append(
                f"Below the lowest error of the SMC sweep ({floor:.3g} rad): "
                + (", ".join(under) if under else "no PBSMC run") + "."
            )  # fmt: skip
        lines.append("")
    return lines


def _realistic_runs(result: CampaignResult, scenario: str) -> tuple[list[RunRecord], list[RunRecord], list[RunRecord]]:
    """A realistic scenario's finished runs best first, its runs that did not finish, its skipped runs."""
    failed = [r for r in result.records if r.scenario == scenario and r.status not in ("ok", SKIPPED)]
    skipped = [r for r in result.skipped if r.scenario == scenario]
    return _ranking(result.records, scenario), failed, skipped


def realistic_findings(result: CampaignResult) -> dict[str, dict[str, Any]]:
    """What :func:`realistic_section` says of each realistic scenario present (encoders, MuJoCo), as values.

    Per scenario: ``best`` (the label with the lowest RMSE, None when no run finished),
    ``best_rmse`` (rad), ``exact_best`` (the exact scenario's, None without one), ``failed``
    (runs that did not finish) and ``skipped`` (runs not attempted).
    """
    exact = _ranking(result.records, EXACT_SCENARIO_NAME)
    names = {r.scenario for r in result.records}
    found = {}
    for scenario in (ENCODER_SCENARIO_NAME, ENGINE_SCENARIO_NAME):
        if scenario in names:
            ranked, failed, skipped = _realistic_runs(result, scenario)
            found[scenario] = {"best": ranked[0].controller if ranked else None,
                               "best_rmse": ranked[0].rmse if ranked else None,
                               "exact_best": exact[0].controller if exact else None,
                               "failed": len(failed), "skipped": len(skipped)}  # fmt: skip
    return found


def realistic_section(result: CampaignResult, horizon: CampaignResult | None) -> list[str]:
    """Which controller stays best with realistic sensors and in a second engine, and the encoder horizon sweep."""
    names = {r.scenario for r in result.records}
    if ENCODER_SCENARIO_NAME not in names and ENGINE_SCENARIO_NAME not in names:
        return []
    lines = ["## Realistic measurements and a second engine", ""]
    exact = _ranking(result.records, EXACT_SCENARIO_NAME)
    for scenario, what in (
        (ENCODER_SCENARIO_NAME, "measured by the franka-like sensor (quantized q, velocity from filtered "
                                "differences, one period of delay; the controller gets (q, v))"),
        (ENGINE_SCENARIO_NAME, "simulated in MuJoCo with RK4 instead of the library's own integration"),
    ):  # fmt: skip
        if scenario not in names:
            continue
        ranked, failed, skipped = _realistic_runs(result, scenario)
        if skipped and not ranked and not failed:
            lines.append(f"- **{scenario}** ({what}): skipped, not run here: {skipped[0].message}.")
            continue
        if not ranked:
            lines.append(f"- **{scenario}** ({what}): no run finished ({len(failed)} failed).")
            continue
        best = ranked[0]
        before = exact[0] if exact else None
        stays = before is not None and before.controller == best.controller
        order = ", ".join(f"{r.controller} {r.rmse:.3g}" for r in ranked[:4])
        lines.append(
            f"- **{scenario}** ({what}): lowest RMSE {best.rmse:.3g} rad by {best.controller}"
            + ("" if before is None else (
                f", the same controller as with exact measurements ({before.rmse:.3g} rad)" if stays
                else f"; with exact measurements it was {before.controller} ({before.rmse:.3g} rad)"))
            + f". Best four [rad]: {order}."
            + (f" {len(failed)} run(s) did not finish." if failed else "")
        )  # fmt: skip
    lines.append("")
    if horizon is not None:
        rows = [r for r in _ok(horizon.records) if r.scenario == ENCODER_SCENARIO_NAME]
        if rows:
            calm = smoothest(result.records, ENCODER_SCENARIO_NAME)
            lines += [
                "### Horizon sweep under the encoder scenario",
                "",
                "Implicit r = 1 over h' and alpha with the franka-like sensor (the noise sweep's rows, "
                "measured by encoders instead of white noise):",
                "",
                "| h' / h | alpha | chattering [N m/s] | RMSE [rad] |",
                "| --- | --- | --- | --- |",
            ]
            for r in sorted(rows, key=lambda r: (-r.disturbance_gain, r.horizon_periods)):
                lines.append(f"| {r.horizon_periods:g} | {r.disturbance_gain:g} | {r.chattering:.3g} | {r.rmse:.3g} |")
            lines.append("")
            low = min(rows, key=lambda r: r.rmse)
            quiet = min(rows, key=lambda r: r.chattering)
            text = (
                f"Lowest RMSE {low.rmse:.3g} rad at h'={low.horizon_periods:g}h alpha={low.disturbance_gain:g} "
                f"({low.chattering:.3g} N m/s); smoothest {quiet.chattering:.3g} N m/s at "
                f"h'={quiet.horizon_periods:g}h alpha={quiet.disturbance_gain:g} (RMSE {quiet.rmse:.3g} rad)."
            )
            if calm is not None:
                text += (f" The smoothest controller of the main campaign under encoders is {calm.controller} "
                         f"({calm.chattering:.3g} N m/s, RMSE {calm.rmse:.3g} rad).")  # fmt: skip
            lines += [text, ""]
    return lines


def real_loop_section(result: CampaignResult, scenario: str = REAL_LOOP_SCENARIO_NAME) -> list[str]:
    """Every controller's RMSE and peak torque rate behind a real control loop against the exact scenario.

    One table row per controller with a run in ``scenario``: RMSE and peak torque rate in the
    exact scenario and in ``scenario``, and the control steps at which the controller raised and
    its previous torque was held; a run that did not finish shows its status. Empty without
    ``scenario`` in the records.
    """
    rows = [r for r in result.records if r.scenario == scenario]
    if not rows:
        return []
    exact = {r.controller: r for r in result.records if r.scenario == EXACT_SCENARIO_NAME}
    lines = [
        "## A real control loop",
        "",
        "The exact plant behind the faults of a real 1 kHz loop (`pbsmc_robot.simulation.faults.real_loop_faults`): "
        "the controller reads a clock jittered by +-10% of the period, one call in 200 is missed (the previous "
        "torque is held two periods), one 5-cycle dropout at 40% of the run repeats the sample before it, and "
        "one sample at 70% carries a +100 rad/s velocity spike on the first joint; a controller error holds "
        'the previous torque and is counted (docs/simulation.md, "Loop faults").',
        "",
        "| controller | RMSE exact [rad] | RMSE real loop [rad] | peak torque rate exact [N m/s] "
        "| peak torque rate real loop [N m/s] | controller errors |",
        "| --- | --- | --- | --- | --- | --- |",
    ]

    def cell(value: float, record: RunRecord | None) -> str:
        if record is None:
            return "-"
        if record.status != "ok":
            return f"{_fmt(value)} ({record.status})"
        return _fmt(value)

    for r in rows:
        ref = exact.get(r.controller)
        lines.append(
            f"| {r.controller} | {cell(ref.rmse, ref) if ref else '-'} | {cell(r.rmse, r)} | "
            f"{cell(ref.torque_rate_peak, ref) if ref else '-'} | {cell(r.torque_rate_peak, r)} | "
            f"{r.controller_errors} |"
        )
    lines.append("")
    done = [r for r in _ok(rows) if r.controller in exact and math.isfinite(exact[r.controller].rmse)]
    if done:
        worst = max(done, key=lambda r: r.rmse / exact[r.controller].rmse if exact[r.controller].rmse > 0 else 0.0)
        ref = exact[worst.controller]
        ranked = _ranking(result.records, scenario)
        text = (
            f"Lowest RMSE behind the real loop: {ranked[0].controller} ({ranked[0].rmse:.3g} rad). The largest "
            f"loss against the exact loop: {worst.controller}, {worst.rmse:.3g} against {ref.rmse:.3g} rad "
            f"({worst.rmse / ref.rmse:.3g}x)."
            if ref.rmse > 0
            else f"Lowest RMSE behind the real loop: {ranked[0].controller} ({ranked[0].rmse:.3g} rad)."
        )
        erring = [r.controller for r in rows if r.controller_errors]
        if not erring:
            text += " No controller raised."
        elif len(erring) == len(rows):
            text += " Every controller raised at least once (its previous torque held there)."
        else:
            text += " Controllers that raised (their previous torque held there): " + ", ".join(erring) + "."
        lines += [text, ""]
    failed = [r for r in rows if r.status != "ok"]
    if failed:
        lines += [
            "Runs that did not finish: " + ", ".join(f"{r.controller} ({r.status}: {r.message})" for r in failed) + ".",
            "",
        ]
    return lines


def _implicit_section(result: CampaignResult, horizon: CampaignResult | None) -> list[str]:
    lines = [
        "## The implicit law against the explicit one",
        "",
        "Each target checked against the records above (implicit r=1 is the h' = h row with the default "
        f"alpha = {DEFAULT_DISTURBANCE_GAIN:g}):",
        "",
    ]
    for v in implicit_verdicts(result, horizon):
        lines.append(f"- {v.word}: {v.target}, {v.scenario}: {v.detail}.")
    lines.append("")
    missed = [v for v in implicit_verdicts(result, horizon) if v.met is False]
    lines.append(
        f"{len(missed)} target(s) missed"
        + (": " + "; ".join(f"{v.target} ({v.scenario})" for v in missed) if missed else "")
        + "."
    )  # fmt: skip
    lines.append("")
    if horizon is None:
        return lines
    choice = horizon_choice(result, horizon)
    lines += [
        "### Horizon sweep under measurement noise",
        "",
        "![horizon sweep](horizon.png)",
        "",
        "Implicit r = 1 over the horizon h' and the estimate gain alpha. Near sigma = 0 the step's gain is "
        "1/h': measurement noise on sigma goes into the torque through it, so the explicit law's switching "
        "is gone but the noise stays; a longer h' and a smaller alpha pass less of it, and reject a "
        "disturbance more slowly.",
        "",
        "| h' / h | alpha | chattering, noise [N m/s] | RMSE, noise [rad] | RMSE, "
        f"{COST_SCENARIO_NAME} [rad] | within {NOISE_TARGET_FACTOR:g}x of the smoothest |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    bound = NOISE_TARGET_FACTOR * choice.reference.chattering if choice.reference is not None else math.nan
    noise_rows = [r for r in _ok(horizon.records) if r.scenario == NOISE_SCENARIO_NAME]
    for r in sorted(noise_rows, key=lambda r: (-r.disturbance_gain, r.horizon_periods)):
        other = _matching(horizon.records, r, COST_SCENARIO_NAME)
        lines.append(
            f"| {r.horizon_periods:g} | {r.disturbance_gain:g} | {r.chattering:.3g} | {r.rmse:.3g} | "
            f"{other.rmse if other is not None else math.nan:.3g} | {'yes' if r.chattering <= bound else 'no'} |"
        )
    lines.append("")
    if choice.reference is not None:
        lines.append(
            f"Smoothest run of the campaign under {NOISE_SCENARIO_NAME}: {choice.reference.controller}, "
            f"{choice.reference.chattering:.3g} N m/s (RMSE {choice.reference.rmse:.3g} rad); "
            f"{NOISE_TARGET_FACTOR:g}x is {bound:.3g} N m/s. {len(choice.qualifying)} of {len(noise_rows)} sweep "
            "points are within it."
        )
    lines.append(f"{choice.verdict.word}: {choice.verdict.detail}.")
    lines.append("")
    return lines
