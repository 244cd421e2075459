"""What ``pbsmc tune`` writes: ``tuning.json``, ``report.md``, ``pareto.png``, and the ``pbsmc simulate`` line.

With more than one family (``--family``) it also writes ``fronts.png``, and ``report.md`` and the
printout compare the families (:mod:`~pbsmc_apps.studies.law_tuning.family_report`); ``tuning.json``
always has ``families`` and ``winner``.

``tuning.json`` holds only what the inputs determine (no wall times, no host names), so two
tunings with the same inputs write the same bytes whichever executor ran them; the wall times
go to ``timing.json``. Numbers are JSON floats written by :func:`json.dumps` (shortest repr,
so exact); non-finite values are ``null``.
"""

from __future__ import annotations

import json
import math
import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pbsmc_apps.studies.law_tuning.candidates import Candidate
from pbsmc_apps.studies.law_tuning.evaluate import LAW_RATE_MARGIN, NOISE_Q, NOISE_V
from pbsmc_apps.studies.law_tuning.families import PBSMC
from pbsmc_apps.studies.law_tuning.family_report import (
    breaks_observer_rule,
    families_document,
    families_markdown,
    family_lines,
    plot_fronts,
    style_rate_rmse_axes,
)
from pbsmc_apps.studies.law_tuning.select import CandidateSummary, pareto_front
from pbsmc_apps.studies.law_tuning.study import TuningResult
from pbsmc_apps.studies.report_outline import report_outline
from pbsmc_robot._json import jsonable

FORMAT = "pbsmc-tune/1"
"""The ``format`` field of ``tuning.json``."""

MISSING_IN_SIMULATE = (
    "pbsmc simulate runs the nominal plant: it has no --payload, --friction-scale, --link-error, --armature, "
    "--damping or --coulomb, so its run is one plant, not the tuning's worst case"
)
"""What the printed ``pbsmc simulate`` line cannot reproduce of a tuning."""


def gains_text(K: np.ndarray) -> str:
    """K in the form ``pbsmc simulate --gains`` reads (6 significant digits)."""
    from pbsmc_robot.feasibility.gains_text import format_gains

    return format_gains(np.asarray(K, dtype=float))


def simulate_command(result: TuningResult, index: int, robot_flags: str, amplitude: float) -> str:
    """The ``pbsmc simulate`` command line that runs candidate ``index`` on the nominal arm.

    With the law's own torque-rate limit (:attr:`TuningSetup.law_torque_rate_limit`) the line
    carries it as ``--law-torque-rate-limit``; ``--torque-rate-limit`` is the limit the verdict checks.
    With an observer (:attr:`TuningSetup.observer`) it carries ``--observer NAME``.

    Args:
        result: The tuning.
        index: The candidate, an implicit PBSMC one (``pbsmc simulate`` runs that law only).
        robot_flags: ``--robot NAME`` or ``--urdf PATH``, with any ``--lock-joint J`` and ``--keep-gripper``.
        amplitude: The trajectory's amplitude, rad.

    Raises:
        ParameterError: A candidate of another family.
    """
    from pbsmc_robot.exceptions import ParameterError

    setup = result.setup
    c = result.candidates[index]
    if not isinstance(c, Candidate):
        raise ParameterError(f"candidate {index} ({c.label}) is not a PBSMC law: pbsmc simulate cannot run it")
    h = setup.control_period
    parts = [
        "pbsmc simulate", robot_flags,
        f"--duration {setup.duration:g}", f"--control-rate {setup.control_rate:g}", f"--amplitude {amplitude:g}",
        f"--gains {shlex.quote(gains_text(setup.gains(c)))}", f"--factor {setup.factor}",
        f"--k {c.k:g}", f"--r {c.r:g}", f"--s {c.s:g}", "--discretization implicit",
        f"--horizon {c.horizon(h):.6g}", f"--disturbance-gain {c.disturbance_gain:g}",
        f"--sensor {setup.sensor or 'ideal'}", f"--torque-rate-limit {result.limits.torque_rate:g}",
        "" if setup.law_torque_rate_limit is None else f"--law-torque-rate-limit {setup.law_torque_rate_limit:.9g}",
        "" if setup.observer is None else f"--observer {setup.observer}",
        "" if c.momentum_observer is None else f"--momentum-observer {c.momentum_observer:g}",
    ]  # fmt: skip
    return " ".join(p for p in parts if p)


def missing_options(result: TuningResult) -> list[str]:
    """What of the tuning the ``pbsmc simulate`` line leaves out, one sentence each."""
    missing = [MISSING_IN_SIMULATE]
    if result.setup.noise:
        missing.append(f"pbsmc simulate has no --noise (the tuning added {NOISE_Q:g} rad on q, {NOISE_V:g} rad/s on v)")
    return missing


def _candidate_entry(result: TuningResult, index: int | None, robot_flags: str, amplitude: float) -> Any:
    if index is None:
        return None
    setup = result.setup
    summary = result.summaries[index]
    entry = summary.as_dict(setup.control_period)
    candidate = result.candidates[index]
    if not isinstance(candidate, Candidate):  # a baseline: its gains are its params
        entry.update(gains=None, gains_text=None, simulate_command=None)
        return entry
    K = setup.gains(candidate)
    entry["gains"] = jsonable(K)
    entry["gains_text"] = gains_text(K)
    entry["simulate_command"] = simulate_command(result, index, robot_flags, amplitude)
    return entry


def observer_record(result: TuningResult) -> dict[str, Any]:
    """``tuning.json``'s observer: its name (``"none"`` without one) and the bandwidth w_o it ran at, rad/s.

    ``observer_bandwidth`` is ``bandwidth_at(h)`` of the description at the tuning's control period h
    (the ``kinematic`` preset's ``1 / h``), None without an observer.
    """
    observer = result.setup.state_observer
    return {
        "observer": result.setup.observer or "none",
        "observer_bandwidth": None if observer is None else observer.bandwidth_at(result.setup.control_period),
    }


def observer_text(result: TuningResult) -> str:
    """``", observer eso (w_o = 150 rad/s)"`` for the report (w_o at the control period), ``""`` without one."""
    observer = result.setup.state_observer
    if observer is None:
        return ""
    return f", observer {result.setup.observer} (w_o = {observer.bandwidth_at(result.setup.control_period):g} rad/s)"


def uncertainty_record(result: TuningResult) -> dict[str, Any]:
    """``tuning.json``'s uncertainty: the ranges, their units, and with a Coulomb range the arm's table it scales."""
    record: dict[str, Any] = dict(result.uncertainty.as_dict())
    tables = [s.table for s in result.samples if s.table is not None]
    record["joint_friction"] = tables[0].as_dict() if tables else None
    record["units"] = UNCERTAINTY_UNITS
    return record


UNCERTAINTY_UNITS = {
    "payload": "kg at the end-effector frame",
    "friction_scale": "factor on each joint's URDF damping",
    "link_error": "relative error e of each link: mass x(1 +- e), CoM within e radii of gyration, inertia about "
    "the CoM within (1 +- e) on every axis",
    "armature": "kg m^2 added to each joint's (URDF armature 0)",
    "damping": "N m s/rad added to each joint's URDF damping",
    "coulomb_scale": "factor on each joint's dry friction of the arm's table",
}
"""What each range of ``tuning.json``'s ``uncertainty`` is, in words (its ``units``)."""


def validation_document(result: TuningResult, robot_flags: str, amplitude: float) -> dict[str, Any] | None:
    """``tuning.json``'s ``validation`` (:func:`~pbsmc_apps.studies.law_tuning.validation.validation_record`)."""
    from pbsmc_apps.studies.law_tuning.validation import validation_record

    if result.validation is None:
        return None
    return validation_record(
        result.validation, lambda i: _candidate_entry(result, i, robot_flags, amplitude), result.setup.control_period
    )


def tuning_document(result: TuningResult, context: dict[str, Any], robot_flags: str, amplitude: float) -> dict:
    """The content of ``tuning.json`` (deterministic: module docstring).

    Args:
        result: The tuning.
        context: JSON-ready facts of the caller (e.g. ``robot``, ``gain_search``), stored as they are.
        robot_flags: The arm's command-line options (for the ``pbsmc simulate`` line).
        amplitude: The trajectory's amplitude, rad.

    ``report`` is the outline of ``report.md``
    (:func:`~pbsmc_apps.studies.report_outline.report_outline`: its sections and figures).
    """
    setup = result.setup
    sel = result.selection
    return {
        "format": FORMAT,
        **context,
        "settings": {
            "duration": setup.duration,
            "control_rate": setup.control_rate,
            "control_period": setup.control_period,
            "sensor": setup.sensor or "ideal",
            "noise": {"q": NOISE_Q, "v": NOISE_V} if setup.noise else None,
            "amplitude": amplitude,
            "factor": setup.factor,
            "base_gains": jsonable(np.asarray(setup.base_gains, dtype=float)),
            "base_gains_text": gains_text(setup.base_gains),
            "feedback": "velocity",
            "law_rate_limit": setup.law_torque_rate_limit is not None,
            "law_torque_rate_limit": setup.law_torque_rate_limit,
            **observer_record(result),
        },
        "limits": result.limits.as_dict(),
        "uncertainty": uncertainty_record(result),
        "seed": result.seed,
        "samples": [s.as_dict() for s in result.samples],
        "grid": result.grid.as_dict(),
        "selection": {
            "found": sel.found,
            "chosen": sel.chosen,
            "closest": sel.closest,
            "feasible": len(sel.feasible),
            "candidates": len(result.candidates),
            "rule": "lowest worst-case RMSE (to 3 significant digits) among the candidates that ran every sample and "
            "never exceeded a torque limit or the torque-rate limit; ties: lower worst-case peak torque rate, then "
            "grid order; each family's choice must survive validation (else its next candidate), the overall one is "
            "the best validated choice",
        },
        "chosen": _candidate_entry(result, sel.chosen, robot_flags, amplitude),
        "closest": _candidate_entry(result, sel.closest, robot_flags, amplitude),
        **families_document(result, lambda index: _candidate_entry(result, index, robot_flags, amplitude)),
        "simulate_missing": missing_options(result),
        "validation": validation_document(result, robot_flags, amplitude),
        "runs": {
            "total": len(result.results),
            "not_completed": result.failed_runs,
            "raised": result.raised_runs,
            "lost": result.lost_runs,
            "screened_candidates": len(result.screened),
            "validation": 0 if result.validation is None else result.validation.runs,
        },  # fmt: skip
        "pareto_front": pareto_front(result.summaries),
        "candidates": [s.as_dict(setup.control_period) for s in result.summaries],
        "results": [r.as_dict() for r in result.results],
        # report.md's outline (its title, the one line that depends on the arm's label, is no section)
        "report": report_outline(report_markdown(result, "", robot_flags, amplitude)),
    }


def dumps(document: dict) -> str:
    """``document`` as the text of ``tuning.json`` (indented, no NaN)."""
    return json.dumps(document, indent=1, allow_nan=False) + "\n"


# ------------------------------------------------------------------------------ the plot


def plot_pareto(result: TuningResult, path: Path, title: str = "") -> Path:
    """Worst-case RMSE against worst-case peak torque rate, log-log, one point per candidate.

    Feasible candidates are filled circles, those rejected by the torque rate only red crosses,
    those over a torque limit orange squares; the chosen one is a large star, the closest (when
    none is feasible) a large diamond; the dashed vertical line is the torque-rate limit (with
    the law's own rate limit on, the candidates it holds sit on it), the grey steps the Pareto
    front. Candidates with a sample that did not run are left out (counted
    in the legend).
    """
    from pbsmc_apps.studies._figure import new_figure, save_figure

    fig, axes = new_figure(1, 1, (8.0, 5.4), title or "pbsmc tune: worst case over the samples")
    ax = axes[0, 0]
    shown = [s for s in result.summaries if s.completed and s.worst_rmse > 0 and s.worst_torque_rate > 0]
    groups = (
        ("feasible", [s for s in shown if s.feasible], {"marker": "o", "color": "tab:blue"}),
        ("rejected: torque rate", [s for s in shown if not s.feasible and s.torque_exceeded == 0],
         {"marker": "x", "color": "tab:red"}),
        ("rejected: torque limit", [s for s in shown if s.torque_exceeded > 0],
         {"marker": "s", "facecolors": "none", "edgecolors": "tab:orange"}),
    )  # fmt: skip
    for name, members, style in groups:
        if members:
            ax.scatter([s.worst_torque_rate for s in members], [s.worst_rmse for s in members], s=28,
                       label=f"{name} ({len(members)})", zorder=3, **style)  # fmt: skip
    front = [result.summaries[i] for i in pareto_front(result.summaries)]
    if len(front) > 1:
        ax.step([s.worst_torque_rate for s in front], [s.worst_rmse for s in front], where="post", color="0.5",
                lw=1, zorder=2, label="Pareto front")  # fmt: skip
    law = result.setup.law_torque_rate_limit
    own = "" if law is None else f" (the law's own: {law:.9g})"
    ax.axvline(result.limits.torque_rate, color="red", ls="--", lw=1,
               label=f"torque-rate limit {result.limits.torque_rate:g} N m/s{own}")  # fmt: skip
    sel = result.selection
    for index, marker, word in ((sel.chosen, "*", "chosen"), (sel.closest, "D", "closest (none feasible)")):
        if index is None:
            continue
        s = result.summaries[index]
        if s in shown:
            ax.scatter([s.worst_torque_rate], [s.worst_rmse], marker=marker, s=260, facecolors="gold",
                       edgecolors="black", zorder=4, label=f"{word}: {s.candidate.label}")  # fmt: skip
    left_out = len(result.summaries) - len(shown)
    if left_out:
        ax.plot([], [], " ", label=f"not shown: {left_out} with a sample that did not run")
    style_rate_rmse_axes(ax)
    return save_figure(fig, path)


# ---------------------------------------------------------------------------- the report


def _fmt(x: float, spec: str = ".3g") -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def law_limit_text(result: TuningResult) -> str:
    """Whether the candidates ran with the law's own torque-rate limit, in words."""
    law = result.setup.law_torque_rate_limit
    if law is None:
        return (
            "the law ran without a torque-rate limit of its own (--no-law-rate-limit): "
            f"{result.limits.torque_rate:g} N m/s was only checked"
        )
    return (
        f"the law ran with its own torque-rate limit, {law:.9g} N m/s (the {result.limits.torque_rate:g} N m/s "
        f"checked, less {LAW_RATE_MARGIN:g} relative for the rounding of the sample times); no torque limit of its "
        "own: the URDF effort limits are checked"
    )


def _figures(s: CandidateSummary) -> str:
    return (
        f"worst-case RMSE {_fmt(s.worst_rmse)} rad (median {_fmt(s.median_rmse)}), peak torque rate "
        f"{_fmt(s.worst_torque_rate)} N m/s (median {_fmt(s.median_torque_rate)}), peak torque "
        f"{_fmt(s.worst_torque_ratio, '.2f')} x its limit"
    )


def outcome_lines(result: TuningResult, robot_flags: str, amplitude: float) -> list[str]:
    """What the command prints: the choice (or the refusal and the closest) and the ``pbsmc simulate`` line."""
    sel = result.selection
    n, m = len(result.samples), len(result.candidates)
    lines = [law_limit_text(result)]
    if len(result.families) > 1:
        lines += family_lines(result)
    lines += validation_lines(result)
    if sel.chosen is not None:
        s = result.summaries[sel.chosen]
        lines += [
            f"chosen: candidate {s.index} ({s.candidate.label}), {len(sel.feasible)}/{m} candidates within the "
            f"limits in all {n} samples",
            f"  {_figures(s)}",
        ]
        if result.validation is not None:
            v = result.validation.summaries[sel.chosen]
            lines.append(f"  validation: worst-case RMSE {_fmt(v.worst_rmse)} rad on {len(result.validation.samples)} "
                         f"fresh plants with {result.validation.widening:g}x the model errors (tuning "
                         f"{_fmt(s.worst_rmse)} rad)")  # fmt: skip
            if breaks_observer_rule(result, s.family):
                lines.append(f"  not meeting the observer rule: {observer_line(result, s.family).split(': ', 1)[1]}")
        lines += _run_lines(result, sel.chosen, robot_flags, amplitude)
    elif sel.feasible:
        assert sel.closest is not None
        s = result.summaries[sel.closest]
        lines += [
            f"no candidate survived validation: {len(sel.feasible)}/{m} candidates were within the limits in all "
            f"{n} samples, and every one validated failed to run a validation plant to the end",
            f"tuning's choice: candidate {s.index} ({s.candidate.label})",
            f"  {_figures(s)}",
        ]
    else:
        assert sel.closest is not None
        s = result.summaries[sel.closest]
        lines += [
            f"no candidate meets the limits: none of the {m} candidates stays within the torque limits and "
            f"{result.limits.torque_rate:g} N m/s in all {n} samples",
            f"closest: candidate {s.index} ({s.candidate.label}), normalized violation {_fmt(s.violation)}",
            f"  {_figures(s)}",
            f"  rejected: {'; '.join(s.reasons)}",
        ]
        if isinstance(s.candidate, Candidate):
            lines += ["it would run with (it breaks the limits):",
                      f"  {simulate_command(result, sel.closest, robot_flags, amplitude)}"]  # fmt: skip
    lines += [f"  note: {text}" for text in missing_options(result)]
    if result.failed_runs:
        lines.append(
            f"warning: {result.failed_runs} of {len(result.results)} runs did not complete "
            f"({result.lost_runs} lost with their worker); their candidates are rejected"
        )
    return lines


def validation_lines(result: TuningResult) -> list[str]:
    """The printed validation: the plants, the cost, and per family its validated choice against the tuning's."""
    v = result.validation
    if v is None:
        return ["no validation (--validation-samples 0): the choice is the tuning's"]
    lines = [f"validation: each family's choice on {len(v.samples)} fresh plants (own seeds) with {v.widening:g}x the "
             f"model errors, {v.runs} runs (tuning: {len(result.results)})"]  # fmt: skip
    for family in result.families:
        fv = v.families[family]
        if not fv.tried:
            lines.append(f"  {family}: nothing to validate (no candidate within the limits)")
            continue
        failed = [i for i in fv.tried if i != fv.chosen]
        dropped = "" if not failed else f"; not stable: {', '.join(str(i) for i in failed)}"
        if fv.chosen is None:
            lines.append(
                f"  {family}: no choice: none of {len(fv.tried)} candidate(s) validated ran every plant{dropped}"
            )
            continue
        tuned, held = result.summaries[fv.chosen], v.summaries[fv.chosen]
        lines.append(f"  {family}: candidate {fv.chosen} ({tuned.candidate.label}): worst-case RMSE "
                     f"{_fmt(tuned.worst_rmse)} rad tuning, {_fmt(held.worst_rmse)} rad validation"
                     f"{dropped}")  # fmt: skip
    if v.observer is not None:
        lines.append(f"the observer rule: each family's choice also ran without the observer {v.observer} on the "
                     f"same {len(v.samples)} plants ({len(v.without_observer)} of the {v.runs} runs)")  # fmt: skip
        lines += [f"  {observer_line(result, family)}" for family in result.families if family in v.observer_checks]
    return lines


def observer_line(result: TuningResult, family: str) -> str:
    """``family``'s observer check in words (:class:`~pbsmc_apps.studies.law_tuning.validation.ObserverCheck`).

    E.g. ``ct-gmo: the observer eso is worse than none on 3 of 8 validation plants (worst 0.00041 against
    0.00022 rad): the choice does not meet the observer rule (plant(s) 1, 4, 6); tune this family with
    --observer none (--family ct-gmo --observer none)``; the worst figures are the choice's worst-case
    validation RMSE with and without the observer (each over its runs that completed; how many without it
    did not is said).

    Raises:
        ParameterError: No observer check for ``family`` (no observer, or the family has no choice).
    """
    from pbsmc_robot.exceptions import ParameterError

    v = result.validation
    check = None if v is None else v.observer_checks.get(family)
    if v is None or check is None:
        raise ParameterError(f"the tuning has no observer check for the family {family!r}")
    n = len(v.samples)
    figures = (f"(worst {_fmt(v.summaries[check.index].worst_rmse)} against {_fmt(check.without.worst_rmse)} "
               "rad)")  # fmt: skip
    failed = len(check.without.failures)
    if failed:  # the worst without it is over the runs that completed
        figures = f"{figures[:-1]}; without it {failed} of {n} runs did not complete)"
    if check.observer_helps:
        return (f"{family}: the observer {v.observer} is no worse than none on any of the {n} validation plants "
                f"{figures}: the choice meets the observer rule")  # fmt: skip
    plants = ", ".join(str(i) for i in check.worse_on)
    return (f"{family}: the observer {v.observer} is worse than none on {len(check.worse_on)} of {n} validation "
            f"plants {figures}: the choice does not meet the observer rule (plant(s) {plants}); tune this family "
            f"with --observer none (--family {family} --observer none)")  # fmt: skip


def _run_lines(result: TuningResult, index: int, robot_flags: str, amplitude: float) -> list[str]:
    """The lines after a choice: ``run it with:`` and its ``pbsmc simulate`` line for a PBSMC candidate.

    For a baseline: where its gains are, and the best PBSMC candidate's line when the tuning had that
    family and it has a choice.
    """
    if isinstance(result.candidates[index], Candidate):
        return ["run it with:", f"  {simulate_command(result, index, robot_flags, amplitude)}"]
    lines = ["  its gains: tuning.json, chosen.params (pbsmc simulate runs the PBSMC law only)"]
    if PBSMC in result.families:
        best = result.family_choice(PBSMC)
        if best is not None:
            lines += [f"the best PBSMC candidate, {best} ({result.candidates[best].label}), runs with:",
                      f"  {simulate_command(result, best, robot_flags, amplitude)}"]  # fmt: skip
    return lines


def _row(s: CandidateSummary, chosen: int | None, closest: int | None) -> str:
    mark = " **chosen**" if s.index == chosen else (" **closest**" if s.index == closest else "")
    verdict = "feasible" if s.feasible else "; ".join(s.reasons)
    return (
        f"| {s.index}{mark} | {s.candidate.label} | {_fmt(s.worst_rmse)} | {_fmt(s.median_rmse)} | "
        f"{_fmt(s.worst_torque_ratio, '.2f')} | {_fmt(s.worst_torque_rate)} | {_fmt(s.median_torque_rate)} | "
        f"{verdict} |"
    )


def _markdown(line: str) -> str:
    """An outcome line as markdown: the command as a code block, the rest as list items."""
    if line.startswith("  pbsmc "):
        return f"\n```\n{line.strip()}\n```\n"
    return f"- {line.strip()}"


def report_markdown(result: TuningResult, robot_label: str, robot_flags: str, amplitude: float) -> str:
    """``report.md``: the setup, the outcome, the runs that failed, every candidate and why it was rejected."""
    setup = result.setup
    sel = result.selection
    n = len(result.samples)
    lines = [
        f"# pbsmc tune: {robot_label}",
        "",
        f"{_candidates_text(result)} x {n} perturbed plants = {len(result.results)} runs of "
        f"{setup.duration:g} s at {setup.control_rate:g} Hz, sensor {setup.sensor or 'ideal'}"
        f"{', with measurement noise' if setup.noise else ''}{observer_text(result)}, velocity feedback"
        f"{' into the observer (the law gets its q and p)' if setup.observer else ''}.",
        f"Plants: {ranges_text(result.uncertainty)}{_dry_text(result)}, drawn with seed {result.seed}.",
        *(
            []
            if result.validation is None
            else [
                f"Validation plants: {ranges_text(result.validation.uncertainty)} ({result.validation.widening:g}x "
                f"every model error about its nominal), {len(result.validation.samples)} plants of their own "
                "seeds."
            ]  # fmt: skip
        ),
        f"Limits: torque {', '.join(_fmt(x, 'g') for x in result.limits.effort)} N m (URDF effort limits), "
        f"torque rate {result.limits.torque_rate:g} N m/s.",
        f"Surface: K = b K_0, K_0 = `{gains_text(setup.base_gains)}` ({setup.factor} factor).",
        "",
        "## Outcome",
        "",
        *[_markdown(line) for line in outcome_lines(result, robot_flags, amplitude)],
        "",
        f"Runs: {len(result.results)}, not completed: {result.failed_runs} (raised: {result.raised_runs}, "
        f"lost with their worker: {result.lost_runs}); rejected before simulation: {len(result.screened)} "
        f"candidate(s); validation runs: {0 if result.validation is None else result.validation.runs}.",
        "",
        *validation_markdown(result),
        "![worst-case RMSE against peak torque rate](pareto.png)",
        "",
        *(families_markdown(result) if len(result.families) > 1 else []),
        "## Candidates",
        "",
        "Worst and median over the samples; torque as a fraction of the joint's limit (largest joint).",
        "",
        "| # | candidate | worst RMSE [rad] | median RMSE [rad] | torque / limit | worst torque rate [N m/s] "
        "| median torque rate [N m/s] | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    feasible = sorted((s for s in result.summaries if s.feasible), key=lambda s: (s.worst_rmse, s.index))
    rejected = sorted(
        (s for s in result.summaries if not s.feasible),
        key=lambda s: (len(s.failures), math.inf if math.isnan(s.violation) else s.violation, s.index),
    )
    lines += [_row(s, sel.chosen, sel.closest) for s in [*feasible, *rejected]]
    lines += ["", "## Samples", ""]
    lines += samples_table(result.samples, result.setup.robot)
    if result.validation is not None:
        lines += ["", "## Validation samples", "", *samples_table(result.validation.samples, result.setup.robot)]
    return "\n".join(lines) + "\n"


def ranges_text(u: Any) -> str:
    """An :class:`~pbsmc_apps.studies.law_tuning.plants.Uncertainty`'s ranges in words."""
    return (f"payload {u.payload[0]:.3g} to {u.payload[1]:.3g} kg at the end effector, URDF damping "
            f"x{u.friction_scale[0]:g} to x{u.friction_scale[1]:g}, links +-{100 * u.link_error:.3g}% (mass, CoM in "
            f"radii of gyration, inertia), armature +{u.armature[0]:g} to +{u.armature[1]:g} kg m^2 and damping "
            f"+{u.damping[0]:g} to +{u.damping[1]:g} N m s/rad per joint")  # fmt: skip


def samples_table(samples: Sequence[Any], robot: Any) -> list[str]:
    """The plants as a markdown table: seed, payload, damping factors, link mass factors, armature, damping, Coulomb."""
    dry = any(s.table is not None for s in samples)
    lines = [
        "| sample | seed | payload [kg] | damping factor per joint | link mass factor per body | armature [kg m^2] "
        "| added damping [N m s/rad] |" + (" Coulomb scale per joint |" if dry else ""),
        "| --- | --- | --- | --- | --- | --- | --- |" + (" --- |" if dry else ""),
    ]
    lines += [
        f"| {s.index} | {s.seed} | {s.payload:.4g} | {_listed(s.friction_scale)} | {_listed(s.mass_factors(robot))} "
        f"| {_listed(s.armature) or '0'} | {_listed(s.damping) or '0'} |"
        + (f" {_listed(s.coulomb_scale)} |" if dry else "")
        for s in samples
    ]
    return lines


def validation_markdown(result: TuningResult) -> list[str]:
    """``report.md``'s section "Validation": the rule, the cost, and each family's candidates tried."""
    from pbsmc_apps.studies.law_tuning.validation import survived

    v = result.validation
    if v is None:
        return ["## Validation", "", "None (`--validation-samples 0`): the choice is the tuning's.", ""]
    lines = [
        "## Validation",
        "",
        f"Each family's choice ran on {len(v.samples)} fresh plants (their own seeds) with {v.widening:g}x every model "
        "error; it survives when every run completes (limits are reported, not required), else the family's next "
        f"candidate in the selection order is validated. {v.runs} validation runs."
        + (
            ""
            if v.observer is None
            else f" With the observer {v.observer}, each family's choice also ran without "
            f"it on the same plants ({len(v.without_observer)} of those runs): it meets the observer rule when on no "
            "plant the observer's RMSE is larger than without it (nor its run fails where the one without "
            "completes)."
        ),
        "",
        "| family | candidate | tuning worst RMSE [rad] | validation worst RMSE [rad] | validation torque / limit "
        "| validation worst torque rate [N m/s] | verdict |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for family in result.families:
        fv = v.families[family]
        if not fv.tried:
            lines.append(f"| {family} | none within the limits | - | - | - | - | - |")
        for index in fv.tried:
            held, tuned = v.summaries[index], result.summaries[index]
            verdict = ("**the choice**" if index == fv.chosen else "survived") if survived(held) else (
                "not stable: " + "; ".join(r for r in held.reasons if r.startswith("sample"))[:300])  # fmt: skip
            notes = [r for r in held.reasons if not r.startswith("sample")]
            if notes and survived(held):
                verdict += " (" + "; ".join(notes) + ")"
            if index == fv.chosen and breaks_observer_rule(result, family):
                worse = v.observer_checks[family].worse_on
                verdict += (f", **not meeting the observer rule** (the observer {v.observer} is worse than none on "
                            f"plant(s) {', '.join(str(i) for i in worse)})")  # fmt: skip
            lines.append(f"| {family} | {index}: {tuned.candidate.label} | {_fmt(tuned.worst_rmse)} | "
                         f"{_fmt(held.worst_rmse)} | {_fmt(held.worst_torque_ratio, '.2f')} | "
                         f"{_fmt(held.worst_torque_rate)} | {verdict} |")  # fmt: skip
        if fv.tried and fv.chosen is None:
            lines.append(f"| {family} | no choice: none survived | - | - | - | - | - |")
    return [*lines, ""]


def _candidates_text(result: TuningResult) -> str:
    """``48 implicit PBSMC candidates`` or, with several families, ``80 candidates of 7 families (pbsmc 48, ...)``."""
    if result.families == (PBSMC,):
        return f"{len(result.candidates)} implicit PBSMC candidates"
    counts = ", ".join(f"{f} {len(result.family_summaries(f))}" for f in result.families)
    return f"{len(result.candidates)} candidates of {len(result.families)} families ({counts})"


def _listed(values: Sequence[float]) -> str:
    return ", ".join(f"{x:.3g}" for x in values)


def _dry_text(result: TuningResult) -> str:
    """The plants' dry friction in words ("" when the tuning drew none)."""
    u = result.uncertainty
    tables = [s.table for s in result.samples if s.table is not None]
    if not tables:
        return ""
    return (f", dry friction x{u.coulomb_scale[0]:g} to x{u.coulomb_scale[1]:g} per joint on the arm's table "
            f"({tables[0].summary()}; its armature is not used: --armature is absolute)")  # fmt: skip


def write_outputs(
    result: TuningResult,
    out: Path,
    *,
    context: dict[str, Any],
    robot_label: str,
    robot_flags: str,
    amplitude: float,
    timing: dict[str, Any] | None = None,
) -> list[Path]:
    """Write ``tuning.json``, ``report.md``, ``pareto.png`` into ``out``.

    Also ``fronts.png`` with several families, and ``timing.json`` if given.
    """
    out.mkdir(parents=True, exist_ok=True)
    document = tuning_document(result, context, robot_flags, amplitude)
    paths = [out / "tuning.json", out / "report.md"]
    paths[0].write_text(dumps(document))
    paths[1].write_text(report_markdown(result, robot_label, robot_flags, amplitude))
    paths.append(
        plot_pareto(result, out / "pareto.png", f"{robot_label}: worst case over {len(result.samples)} plants")
    )
    if len(result.families) > 1:
        title = f"{robot_label}: each family's front, worst case over {len(result.samples)} plants"
        paths.append(plot_fronts(result, out / "fronts.png", title))
    if timing is not None:
        (out / "timing.json").write_text(json.dumps(timing, indent=1) + "\n")
        paths.append(out / "timing.json")
    return paths


def summary_table(summaries: Sequence[CandidateSummary]) -> str:
    """A plain-text table of the candidates (index, label, worst RMSE, worst torque rate, verdict)."""
    rows = [f"{'#':>3}  {'candidate':<42} {'worst RMSE':>10} {'rate N m/s':>10}  verdict"]
    for s in summaries:
        verdict = (
            "feasible" if s.feasible else s.reasons[0] + (f" (+{len(s.reasons) - 1})" if len(s.reasons) > 1 else "")
        )
        rows.append(f"{s.index:>3}  {s.candidate.label:<42} {_fmt(s.worst_rmse):>10} {_fmt(s.worst_torque_rate):>10}  "
                    f"{verdict}")  # fmt: skip
    return "\n".join(rows)
