"""Tables, plots and the written verdicts of a comparison campaign (:mod:`pbsmc_apps.studies.campaign`).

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
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pbsmc_apps.studies._figure import GRID_ALPHA, new_figure, save_figure
from pbsmc_apps.studies.campaign.runner import CampaignResult, RunRecord
from pbsmc_apps.studies.campaign.tuning import COMPUTED_TORQUE_FAMILY, KPES_FAMILY, PBSMC_FAMILY, SMC_FAMILY
from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN

RMSE_TARGET_SCENARIOS = ("matched step", "matched sine", "payload +20%")
"""Where implicit r = 1 should track at least :data:`RMSE_TARGET_FACTOR` x better than explicit r = 1."""
RMSE_TARGET_FACTOR = 10.0
SMOOTH_TARGET_FACTOR = 2.0
"""Implicit r = 1's torque variation within this factor of the smoothest controller's..."""
SMOOTH_TARGET_EXCLUDED = ("noise",)
"""...in every scenario except these."""
NOISE_SCENARIO_NAME = "noise"
ENCODER_SCENARIO_NAME = "encoders"
ENGINE_SCENARIO_NAME = "mujoco rk4"
EXACT_SCENARIO_NAME = "exact"
REAL_LOOP_SCENARIO_NAME = "real loop"
NOISE_TARGET_FACTOR = 10.0
"""Under noise: the horizon sweep's (h', alpha) that bring the variation within this factor of the smoothest."""
COST_SCENARIO_NAME = "matched step"
"""Where the horizon sweep's RMSE cost is also measured (the disturbance that alpha and h' reject)."""
TIE_BAND = 0.02
"""Chattering ratios within this of 1 count as the same (no win) in the equal-error comparison."""
BEST_TARGET_SCENARIOS = ("matched step", "payload +20%")
"""Where implicit PBSMC should have the lowest RMSE of all controllers."""


def table_markdown(result: CampaignResult) -> str:
    """Markdown table of ``result``: one row per controller and scenario, in record order."""
    head = (
        "| controller | scenario | status | RMSE [rad] | max err [rad] | chattering [N m/s] "
        "| RMS tau [N m] | peak tau [N m] |"
    )
    lines = [head, "|" + " --- |" * 8]
    for r in result.records:
        lines.append(
            f"| {r.controller} | {r.scenario} | {r.status} | {_fmt(r.rmse)} | {_fmt(r.max_error)} | "
            f"{_fmt(r.chattering)} | {_fmt(r.torque_rms)} | {_fmt(r.torque_peak)} |"
        )
    return "\n".join(lines)


def table_csv(result: CampaignResult) -> str:
    """CSV of every field of every record (``params`` as a JSON object)."""
    buffer = io.StringIO()
    names = list(asdict(result.records[0]).keys()) if result.records else []
    writer = csv.DictWriter(buffer, fieldnames=names)
    writer.writeheader()
    for r in result.records:
        writer.writerow({**asdict(r), "params": json.dumps(r.as_dict()["params"], allow_nan=False)})
    return buffer.getvalue()


def _fmt(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.3g}"


def _ok(records: Iterable[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.status == "ok" and math.isfinite(r.rmse)]


def _is_pbsmc(record: RunRecord, discretization: str | None = None) -> bool:
    return record.family == PBSMC_FAMILY and discretization in (None, record.discretization)


def _pbsmc(records: Iterable[RunRecord], discretization: str | None = None) -> list[RunRecord]:
    """The successful PBSMC runs (of ``discretization``, if given)."""
    return [r for r in _ok(records) if _is_pbsmc(r, discretization)]


def _family(records: Iterable[RunRecord], family: str) -> list[RunRecord]:
    return [r for r in _ok(records) if r.family == family]


def _same(a: float, b: float) -> bool:
    return math.isfinite(a) and math.isfinite(b) and abs(a - b) <= 1e-9 * max(1.0, abs(b))


def find_pbsmc(
    records: Iterable[RunRecord],
    discretization: str,
    r: float,
    s: float = 2.0,
    scenario: str | None = None,
    horizon_periods: float = 1.0,
    disturbance_gain: float | None = None,
) -> list[RunRecord]:
    """Successful PBSMC rows with these parameters (``disturbance_gain`` None: the default alpha).

    ``horizon_periods`` (h' / h) and ``disturbance_gain`` apply to ``"implicit"`` rows only.
    """
    gain = DEFAULT_DISTURBANCE_GAIN if disturbance_gain is None else disturbance_gain
    out = []
    for rec in _pbsmc(records, discretization):
        if not (_same(rec.r, r) and _same(rec.s, s)):
            continue
        if scenario is not None and rec.scenario != scenario:
            continue
        if discretization == "implicit" and not (
            _same(rec.horizon_periods, horizon_periods) and _same(rec.disturbance_gain, gain)
        ):
            continue
        out.append(rec)
    return out


def _one(records: Iterable[RunRecord], discretization: str, r: float, scenario: str) -> RunRecord | None:
    found = find_pbsmc(records, discretization, r, scenario=scenario)
    return found[0] if found else None


def smoothest(records: Iterable[RunRecord], scenario: str) -> RunRecord | None:
    """The successful run of ``scenario`` with the lowest torque variation."""
    runs = [r for r in _ok(records) if r.scenario == scenario and math.isfinite(r.chattering)]
    return min(runs, key=lambda r: r.chattering) if runs else None


@dataclass(frozen=True)
class Verdict:
    """One target checked against the records.

    Attributes:
        target: What was asked, in short.
        scenario: The scenario it was checked in.
        met: True / False; None when the rows it needs are not in the records.
        detail: The numbers behind it, as a sentence.
    """

    target: str
    scenario: str
    met: bool | None
    detail: str

    @property
    def word(self) -> str:
        """``met``, ``MISSED`` or ``not measured``."""
        return "not measured" if self.met is None else ("met" if self.met else "MISSED")


def rmse_verdicts(
    result: CampaignResult, scenarios: Sequence[str] = RMSE_TARGET_SCENARIOS, factor: float = RMSE_TARGET_FACTOR
) -> list[Verdict]:
    """Implicit r = 1 (h' = h, default alpha) tracks ``factor`` x better than explicit r = 1."""
    target = f"implicit r=1 RMSE at least {factor:g}x below explicit r=1"
    out = []
    for s in scenarios:
        imp, exp = _one(result.records, "implicit", 1.0, s), _one(result.records, "explicit", 1.0, s)
        if imp is None or exp is None:
            out.append(Verdict(target, s, None, "the implicit or the explicit r=1 row is not in this campaign"))
            continue
        ratio = exp.rmse / imp.rmse if imp.rmse > 0 else math.inf
        detail = f"implicit {imp.rmse:.3g} rad against explicit {exp.rmse:.3g} rad: {ratio:.3g}x lower"
        out.append(Verdict(target, s, ratio >= factor, detail))
    return out


def smoothness_verdicts(
    result: CampaignResult, factor: float = SMOOTH_TARGET_FACTOR, excluded: Sequence[str] = SMOOTH_TARGET_EXCLUDED
) -> list[Verdict]:
    """Implicit r = 1's torque variation within ``factor`` x of the smoothest run, per scenario."""
    target = f"implicit r=1 torque variation within {factor:g}x of the smoothest controller"
    out = []
    for s in dict.fromkeys(r.scenario for r in result.records):
        if s in excluded:
            continue
        imp, calm = _one(result.records, "implicit", 1.0, s), smoothest(result.records, s)
        if imp is None or calm is None:
            out.append(Verdict(target, s, None, "no successful implicit r=1 row in this scenario"))
            continue
        ratio = imp.chattering / calm.chattering if calm.chattering > 0 else math.inf
        detail = f"{imp.chattering:.3g} N m/s against {calm.chattering:.3g} by {calm.controller}: {ratio:.3g}x"
        kpes = [r for r in _family(result.records, KPES_FAMILY) if r.scenario == s]
        if ratio > factor and kpes:
            # the smooth law on the same surface and factor: does the excess come from the implicit step?
            detail += (f"; {kpes[0].controller}, the same surface and factor with a quadratic potential, varies "
                       f"{kpes[0].chattering:.3g} N m/s ({kpes[0].chattering / calm.chattering:.3g}x)")  # fmt: skip
        out.append(Verdict(target, s, ratio <= factor, detail))
    return out


def noise_verdict(result: CampaignResult, scenario: str = NOISE_SCENARIO_NAME) -> Verdict:
    """Under measurement noise, implicit r = 1 varies less than explicit r = 1."""
    target = "implicit r=1 torque variation below explicit r=1's"
    imp, exp = _one(result.records, "implicit", 1.0, scenario), _one(result.records, "explicit", 1.0, scenario)
    if imp is None or exp is None:
        return Verdict(target, scenario, None, "the implicit or the explicit r=1 row is not in this campaign")
    detail = (
        f"{imp.chattering:.3g} against {exp.chattering:.3g} N m/s ({exp.chattering / imp.chattering:.3g}x less); "
        f"RMSE {imp.rmse:.3g} against {exp.rmse:.3g} rad"
    )
    return Verdict(target, scenario, imp.chattering < exp.chattering, detail)


@dataclass(frozen=True)
class HorizonChoice:
    """The horizon sweep's answer under noise (:func:`horizon_choice`).

    Attributes:
        verdict: Whether some (h', alpha) brings the torque variation within the factor.
        reference: The smoothest run of the main campaign under noise.
        qualifying: Sweep rows under noise within the factor, lowest cost first.
        chosen: The first of them (None if none qualifies).
        default: The sweep's h' = h, default-alpha row under noise.
        chosen_cost: The chosen (h', alpha) in the cost scenario (None if not swept there).
        default_cost: The default row in the cost scenario.
    """

    verdict: Verdict
    reference: RunRecord | None
    qualifying: tuple[RunRecord, ...]
    chosen: RunRecord | None
    default: RunRecord | None
    chosen_cost: RunRecord | None
    default_cost: RunRecord | None


def _matching(records: Iterable[RunRecord], like: RunRecord, scenario: str) -> RunRecord | None:
    found = find_pbsmc(records, like.discretization, like.r, like.s, scenario, like.horizon_periods,
                       like.disturbance_gain)  # fmt: skip
    return found[0] if found else None


def horizon_choice(
    result: CampaignResult,
    horizon: CampaignResult,
    scenario: str = NOISE_SCENARIO_NAME,
    factor: float = NOISE_TARGET_FACTOR,
    cost_scenario: str = COST_SCENARIO_NAME,
) -> HorizonChoice:
    """The sweep's (h', alpha) whose torque variation under ``scenario`` is within ``factor`` x of the smoothest.

    The smoothest is the main campaign's (``result``) smoothest run under ``scenario``.
    Among the qualifying rows the one with the lowest RMSE in ``cost_scenario`` (when the
    sweep ran there; else in ``scenario``) is chosen; its cost is its RMSE against the
    sweep's h' = h, default-alpha row, in both scenarios.
    """
    target = f"some (h', alpha) brings implicit r=1 within {factor:g}x of the smoothest torque variation"
    calm = smoothest(result.records, scenario)
    runs = [r for r in _pbsmc(horizon.records, "implicit") if r.scenario == scenario]
    default_list = find_pbsmc(runs, "implicit", 1.0, scenario=scenario)
    default = default_list[0] if default_list else None
    default_cost = None if default is None else _matching(horizon.records, default, cost_scenario)
    if calm is None or not runs:
        verdict = Verdict(target, scenario, None, "no smoothest reference or no sweep rows under this scenario")
        return HorizonChoice(verdict, calm, (), None, default, None, default_cost)
    bound = factor * calm.chattering
    ok = [r for r in runs if r.chattering <= bound]

    def cost(rec: RunRecord) -> tuple[float, float]:
        other = _matching(horizon.records, rec, cost_scenario)
        return (other.rmse if other is not None else rec.rmse, rec.rmse)

    ok.sort(key=cost)
    if not ok:
        low = min(runs, key=lambda r: r.chattering)
        verdict = Verdict(target, scenario, False,
                          f"the smoothest sweep point, h'={low.horizon_periods:g}h alpha={low.disturbance_gain:g}, "
                          f"varies {low.chattering:.3g} N m/s, {low.chattering / calm.chattering:.3g}x the smoothest "
                          f"({calm.chattering:.3g} by {calm.controller})")  # fmt: skip
        return HorizonChoice(verdict, calm, (), None, default, None, default_cost)
    chosen = ok[0]
    chosen_cost = _matching(horizon.records, chosen, cost_scenario)
    detail = (
        f"h'={chosen.horizon_periods:g}h alpha={chosen.disturbance_gain:g}: {chosen.chattering:.3g} N m/s, "
        f"{chosen.chattering / calm.chattering:.3g}x the smoothest ({calm.chattering:.3g} by {calm.controller}); "
        f"RMSE {chosen.rmse:.3g} rad under {scenario}"
    )
    if default is not None:
        detail += f" against {default.rmse:.3g} at h'=h alpha={default.disturbance_gain:g}"
    if chosen_cost is not None and default_cost is not None:
        detail += (f", and {chosen_cost.rmse:.3g} against {default_cost.rmse:.3g} rad under {cost_scenario} "
                   f"({chosen_cost.rmse / default_cost.rmse:.3g}x)")  # fmt: skip
    verdict = Verdict(target, scenario, True, detail)
    return HorizonChoice(verdict, calm, tuple(ok), chosen, default, chosen_cost, default_cost)


def best_rmse_verdicts(result: CampaignResult, scenarios: Sequence[str] = BEST_TARGET_SCENARIOS) -> list[Verdict]:
    """Implicit PBSMC (any r) has the lowest RMSE of all controllers, or who beats it, by how much, and why."""
    target = "implicit PBSMC has the lowest RMSE of all controllers"
    out = []
    for s in scenarios:
        runs = [r for r in _ok(result.records) if r.scenario == s]
        implicit = _pbsmc(runs, "implicit")
        if not runs or not implicit:
            out.append(Verdict(target, s, None, "no successful implicit PBSMC row in this scenario"))
            continue
        best = min(runs, key=lambda r: r.rmse)
        mine = min(implicit, key=lambda r: r.rmse)
        if _is_pbsmc(best, "implicit"):
            others = [r for r in runs if not _is_pbsmc(r, "implicit")]
            runner = min(others, key=lambda r: r.rmse) if others else None
            detail = f"{best.controller}: {best.rmse:.3g} rad"
            if runner is not None:
                detail += f", next {runner.controller} {runner.rmse:.3g} rad ({runner.rmse / best.rmse:.3g}x)"
            out.append(Verdict(target, s, True, detail))
            continue
        out.append(Verdict(target, s, False, f"{best.controller} beats it: {best.rmse:.3g} rad against "
                           f"{mine.rmse:.3g} for {mine.controller}; " + _why(best, mine)))  # fmt: skip
    return out


def _why(winner: RunRecord, mine: RunRecord) -> str:
    """The reason the records give for ``winner`` tracking better than the implicit row ``mine``."""
    rough = winner.chattering / mine.chattering if mine.chattering > 0 else math.inf
    if _is_pbsmc(winner, "explicit"):
        return (f"the explicit law switches at the sampling rate, a high-gain feedback paid in torque variation "
                f"({winner.chattering:.3g} against {mine.chattering:.3g} N m/s, {rough:.3g}x)")  # fmt: skip
    if rough > SMOOTH_TARGET_FACTOR:
        return (f"it buys the error with {rough:.3g}x the torque variation ({winner.chattering:.3g} against "
                f"{mine.chattering:.3g} N m/s)")  # fmt: skip
    return (f"at a comparable torque variation ({winner.chattering:.3g} against {mine.chattering:.3g} N m/s): "
            "its feedback rejects this disturbance better than the implicit step's")  # fmt: skip


def best_per_scenario(result: CampaignResult) -> dict[str, RunRecord]:
    """The lowest-RMSE successful run of each scenario (status ok, finite RMSE; on a tie the first in record order)."""
    best: dict[str, RunRecord] = {}
    for r in _ok(result.records):
        if r.scenario not in best or r.rmse < best[r.scenario].rmse:
            best[r.scenario] = r
    return best


def chattering_at_equal_error(tradeoff: CampaignResult, scenario: str) -> list[dict]:
    """For each PBSMC point with r > 1: the SMC's chattering at the same RMSE (log-log interpolation).

    Returns dicts with ``controller``, ``discretization``, ``rmse``, ``chattering``,
    ``smc_chattering`` (nan when the PBSMC error is outside the range the SMC sweep covers)
    and ``ratio``.
    """
    runs = [r for r in _ok(tradeoff.records) if r.scenario == scenario]
    smc = sorted(_family(runs, SMC_FAMILY), key=lambda r: r.rmse)
    out: list[dict] = []
    if len(smc) < 2:
        return out
    log_e = np.log([r.rmse for r in smc])
    log_c = np.log([max(r.chattering, 1e-300) for r in smc])
    for r in _pbsmc(runs):
        if not r.r > 1.0:
            continue
        x = math.log(r.rmse)
        if log_e[0] <= x <= log_e[-1]:
            smc_chat = float(np.exp(np.interp(x, log_e, log_c)))
        else:
            smc_chat = float("nan")
        out.append(
            {"controller": r.controller, "discretization": r.discretization, "rmse": r.rmse,
             "chattering": r.chattering, "smc_chattering": smc_chat,
             "ratio": r.chattering / smc_chat if smc_chat == smc_chat else float("nan")}
        )  # fmt: skip
    return out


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
    records = {"campaign": [r.as_dict() for r in result.records]}
    if tradeoff is not None:
        records["tradeoff"] = [r.as_dict() for r in tradeoff.records]
    if horizon is not None:
        records["horizon"] = [r.as_dict() for r in horizon.records]
    (out / "records.json").write_text(json.dumps(records, indent=1, allow_nan=False))
    written += [out / "table.md", out / "table.csv", out / "records.json"]
    written += _plots(result, tradeoff, out)
    if horizon is not None:
        written.append(_horizon_plot(result, horizon, out))
    (out / "report.md").write_text(_report_text(result, tradeoff, robot_label, horizon))
    written.append(out / "report.md")
    return written


def _plots(result: CampaignResult, tradeoff: CampaignResult | None, out: Path) -> list[Path]:
    paths = []
    controllers = list(dict.fromkeys(r.controller for r in result.records))
    scenarios = list(dict.fromkeys(r.scenario for r in result.records))
    table = {(r.controller, r.scenario): r for r in result.records}
    for metric, label, name in (
        ("rmse", "joint tracking RMSE [rad]", "rmse.png"),
        ("chattering", "chattering index: total variation of tau [N m/s]", "chattering.png"),
    ):
        fig, axes = new_figure(1, 1, (12, 5.6))
        ax = axes[0, 0]
        ax.set_yscale("log")
        width = 0.8 / max(1, len(controllers))
        for i, c in enumerate(controllers):
            values = [getattr(table[(c, s)], metric) if (c, s) in table else np.nan for s in scenarios]
            failed = [(c, s) in table and table[(c, s)].status != "ok" for s in scenarios]
            xs = np.arange(len(scenarios)) + (i - (len(controllers) - 1) / 2) * width
            ax.bar(xs, [v if v == v and v > 0 else np.nan for v in values], width, label=c,
                   color=f"C{i % 10}")  # fmt: skip
            for x, bad in zip(xs, failed, strict=True):
                if bad:  # a red x at the foot of the axes where the run did not finish
                    ax.text(x, 0.01, "x", ha="center", color="red", transform=ax.get_xaxis_transform())
        ax.set_xticks(np.arange(len(scenarios)), scenarios, rotation=20)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", which="both", alpha=GRID_ALPHA)
        fig.legend(loc="outside lower center", fontsize=8, ncol=min(4, len(controllers)))
        paths.append(save_figure(fig, out / name))
    if tradeoff is not None:
        paths.append(_tradeoff_plot(tradeoff, out))
    return paths


def _tradeoff_plot(tradeoff: CampaignResult, out: Path) -> Path:
    scen = list(dict.fromkeys(r.scenario for r in tradeoff.records))
    fig, axes = new_figure(1, len(scen), (6.5 * len(scen), 5.4))
    styles = {
        ("explicit", 1.0): ("o-", "tab:blue"), ("explicit", 2.0): ("o-", "tab:orange"),
        ("implicit", 1.0): ("^--", "tab:green"), ("implicit", 2.0): ("^--", "tab:red"),
    }  # fmt: skip
    handles: dict[str, Any] = {}
    for ax, s in zip(axes[0], scen, strict=True):
        runs = [r for r in _ok(tradeoff.records) if r.scenario == s]
        groups: dict[tuple[str, float], list[RunRecord]] = {}
        for r in _pbsmc(runs):
            groups.setdefault((r.discretization, r.s), []).append(r)
        for key, items in groups.items():
            items.sort(key=lambda r: r.r)
            style, color = styles.get(key, ("x-", "tab:gray"))
            name = f"PBSMC {key[0]} s={key[1]:g}, r = {items[0].r:g} (large open marker) ... {items[-1].r:g}"
            (line,) = ax.plot([r.rmse for r in items], [r.chattering for r in items], style, color=color, label=name)
            handles.setdefault(line.get_label(), line)
            # the lowest r of the curve as a large open marker (point labels overlap where the runs cluster)
            ax.plot([items[0].rmse], [items[0].chattering], style[0], color=color, markersize=11,
                    markerfacecolor="none", markeredgewidth=1.5)  # fmt: skip
        smc = sorted(_family(runs, SMC_FAMILY), key=lambda r: r.rmse)
        if smc:
            (line,) = ax.plot([r.rmse for r in smc], [r.chattering for r in smc], "s:", color="black",
                              label=_smc_sweep_name(smc))  # fmt: skip
            handles.setdefault(line.get_label(), line)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("joint tracking RMSE [rad]")
        ax.set_ylabel("chattering index [N m/s]")
        ax.set_title(f"robustness vs chattering: {s}")
        ax.grid(True, which="both", alpha=GRID_ALPHA)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=min(3, len(handles)),
               fontsize=9)  # fmt: skip
    return save_figure(fig, out / "tradeoff.png")


def _smc_sweep_name(smc: Sequence[RunRecord]) -> str:
    """Legend of the SMC curve: the range of its boundary layers (``params``), in units of omega."""
    scales = [float(r.params["boundary_layer_scale"]) for r in smc if "boundary_layer_scale" in r.params]
    if not scales:
        return "SMC, boundary layer"
    return f"SMC, boundary layer phi = {min(scales):g} ... {max(scales):g} omega"


def _horizon_plot(result: CampaignResult, horizon: CampaignResult, out: Path) -> Path:
    scen = list(dict.fromkeys(r.scenario for r in horizon.records))
    runs = _pbsmc(horizon.records, "implicit")
    gains = sorted({r.disturbance_gain for r in runs}, reverse=True)
    panels = [(name, "chattering", "chattering index [N m/s]") for name in (NOISE_SCENARIO_NAME, ENCODER_SCENARIO_NAME)]
    panels += [(s, "rmse", "joint tracking RMSE [rad]") for s in scen]
    panels = [p for p in panels if p[0] in scen]

    def drawn(panel: tuple[str, str, str]) -> bool:  # a panel of failed runs only has nothing to draw
        values = [getattr(r, panel[1]) for r in runs if r.scenario == panel[0]]
        return any(math.isfinite(x) and x > 0 for x in values)

    panels = [p for p in panels if drawn(p)]
    if not panels:
        panels = [(NOISE_SCENARIO_NAME, "chattering", "chattering index [N m/s]")]
    fig, axes = new_figure(1, len(panels), (5.6 * len(panels), 4.9))
    horizons = sorted({r.horizon_periods for r in runs})
    handles: dict[str, Any] = {}
    for ax, (s, metric, ylabel) in zip(axes[0], panels, strict=True):
        for i, a in enumerate(gains):
            items = sorted((r for r in runs if r.scenario == s and _same(r.disturbance_gain, a)),
                           key=lambda r: r.horizon_periods)  # fmt: skip
            default = " (default)" if _same(a, DEFAULT_DISTURBANCE_GAIN) else (" (estimate off)" if a == 0 else "")
            (line,) = ax.plot([r.horizon_periods for r in items], [getattr(r, metric) for r in items], "o-",
                              color=f"C{i}", label=f"implicit r=1, alpha={a:g}{default}")  # fmt: skip
            handles.setdefault(line.get_label(), line)
        refs = [("explicit r=1", _one(result.records, "explicit", 1.0, s), "tab:gray", "--")]
        calm = smoothest(result.records, s)
        if calm is not None:
            refs.append(("the scenario's smoothest controller", calm, "black", ":"))
        for name, rec, color, dash in refs:
            if rec is not None:
                line = ax.axhline(getattr(rec, metric), color=color, linestyle=dash, label=name)
                handles.setdefault(name, line)
        if metric == "chattering" and calm is not None:
            line = ax.axhline(NOISE_TARGET_FACTOR * calm.chattering, color="tab:purple", linestyle="-.",
                              label=f"{NOISE_TARGET_FACTOR:g}x the smoothest")  # fmt: skip
            handles.setdefault(line.get_label(), line)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(horizons, [f"{x:g}" for x in horizons])
        ax.set_xlabel("horizon h' / h")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{'torque variation' if metric == 'chattering' else 'RMSE'}: {s}")
        ax.grid(True, which="both", alpha=GRID_ALPHA)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=3, fontsize=9)
    return save_figure(fig, out / "horizon.png")


def implicit_verdicts(result: CampaignResult, horizon: CampaignResult | None = None) -> list[Verdict]:
    """Every implicit-law verdict of the report, in its order (see the module docstring)."""
    verdicts = rmse_verdicts(result) + smoothness_verdicts(result) + [noise_verdict(result)]
    if horizon is not None:
        verdicts.append(horizon_choice(result, horizon).verdict)
    return verdicts + best_rmse_verdicts(result)


def _report_text(
    result: CampaignResult, tradeoff: CampaignResult | None, robot_label: str, horizon: CampaignResult | None = None
) -> str:
    setup = result.setup
    has_implicit = any(_is_pbsmc(r, "implicit") for r in result.records)
    law = (
        'PBSMC rows sampled implicit (the proximal reaching step of docs/math.md, "Sampled-time implementation: '
        "the implicit reaching step\": h = the control period, h' = h, default alpha) with explicit r = 1 "
        "as the reference"
        if has_implicit
        else "PBSMC rows sampled explicit (the paper's law as printed)"
    )
    lines = [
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
    failed = [r for r in result.records if r.status != "ok"]
    if failed:
        lines.append("Runs that did not finish normally (kept in the table): " + ", ".join(
            f"{r.controller} / {r.scenario} ({r.status})" for r in failed) + ".")  # fmt: skip
    else:
        lines.append("Every run finished (status ok).")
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
    smooth = {r.scenario: r for r in _family(result.records, COMPUTED_TORQUE_FAMILY)}
    for label in dict.fromkeys(r.controller for r in result.records if _is_pbsmc(r)):
        pb = {r.scenario: r for r in _ok(result.records) if r.controller == label}
        chat_loss = [s for s in pb if s in smooth and pb[s].chattering > 10 * smooth[s].chattering]
        lines.append(
            f"{label} varies its torque more than 10x as much as computed torque in: "
            + (", ".join(chat_loss) if chat_loss else "no scenario") + "."
        )  # fmt: skip
    lines.append("")
    lines += realistic_section(result, horizon)
    lines += real_loop_section(result)
    if has_implicit:
        lines += _implicit_section(result, horizon)
    if tradeoff is not None:
        lines += ["## Robustness against chattering", "", "![trade-off](tradeoff.png)", ""]
        for s in dict.fromkeys(r.scenario for r in tradeoff.records):
            rows = chattering_at_equal_error(tradeoff, s)
            comparable = [row for row in rows if row["ratio"] == row["ratio"]]
            lines.append(f"**{s}**: {len(comparable)} of {len(rows)} PBSMC runs with r > 1 fall inside the "
                         "error range of the SMC sweep.")  # fmt: skip
            for row in comparable:
                verdict = "less" if row["ratio"] < 1 - TIE_BAND else ("more" if row["ratio"] > 1 + TIE_BAND else "same")
                lines.append(
                    f"- {row['controller']}: RMSE {row['rmse']:.3g} rad, chattering {row['chattering']:.3g} N m/s "
                    f"against {row['smc_chattering']:.3g} for the SMC at the same error: {verdict} "
                    f"({row['ratio']:.3g}x)."
                )
            for law_name in ("explicit", "implicit"):
                mine = [row for row in comparable if row["discretization"] == law_name]
                if mine:
                    wins = [row for row in mine if row["ratio"] < 1.0 - TIE_BAND]
                    lines.append(
                        f"{law_name.capitalize()} PBSMC with r > 1 beats the boundary-layer SMC on chattering at "
                        f"equal error in {len(wins)} of {len(mine)} comparable points here (by more than "
                        f"{TIE_BAND:.0%})."
                    )
            below = [r for r in _pbsmc(tradeoff.records) if r.scenario == s]
            smc = [r for r in _family(tradeoff.records, SMC_FAMILY) if r.scenario == s]
            if smc and below:
                floor = min(r.rmse for r in smc)
                under = [r.controller for r in below if r.rmse < floor]
                lines.append(
                    f"Below the lowest error of the SMC sweep ({floor:.3g} rad): "
                    + (", ".join(under) if under else "no PBSMC run") + "."
                )  # fmt: skip
            lines.append("")
    return "\n".join(lines) + "\n"


def _ranking(records: Iterable[RunRecord], scenario: str) -> list[RunRecord]:
    """The finished runs of ``scenario``, lowest tracking RMSE first."""
    return sorted((r for r in _ok(records) if r.scenario == scenario and math.isfinite(r.rmse)), key=lambda r: r.rmse)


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
        ranked = _ranking(result.records, scenario)
        failed = [r for r in result.records if r.scenario == scenario and r.status != "ok"]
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
        "The exact plant behind the faults of a real 1 kHz loop (`pbsmc_robot.simulation.real_loop_faults`): "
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
