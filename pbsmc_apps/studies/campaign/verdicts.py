"""The written verdicts of a comparison campaign: each target checked against the records.

The targets (the constants below) and their checks (:class:`Verdict`): the implicit law's RMSE
against explicit r = 1, its torque variation against the smoothest controller and under
measurement noise, the horizon and alpha that tame it (:func:`horizon_choice`), and whether
implicit PBSMC tracks best of all.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from pbsmc_apps.studies.campaign.runner import CampaignResult, RunRecord
from pbsmc_apps.studies.campaign.tables import (
    _family,
    _is_pbsmc,
    _ok,
    _one,
    _pbsmc,
    chattering_at_equal_error,
    find_pbsmc,
    smoothest,
)
from pbsmc_apps.studies.campaign.tuning import KPES_FAMILY, SMC_FAMILY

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


def tradeoff_counts(tradeoff: CampaignResult, scenario: str) -> dict[str, Any]:
    """What the trade-off section says of one scenario of the sweep, as numbers.

    Returns ``points`` (PBSMC runs with r > 1, :func:`chattering_at_equal_error`),
    ``comparable`` (those inside the SMC sweep's error range), ``wins`` (per discretization
    with a comparable point: ``{"wins", "of"}``, a win a ratio below 1 - :data:`TIE_BAND`),
    ``smc_floor`` (the SMC sweep's lowest RMSE, rad) and ``below_floor`` (the PBSMC labels
    under it); the last two None without both SMC and PBSMC runs.
    """
    rows = chattering_at_equal_error(tradeoff, scenario)
    comparable = [row for row in rows if row["ratio"] == row["ratio"]]
    wins = {}
    for law in ("explicit", "implicit"):
        mine = [row for row in comparable if row["discretization"] == law]
        if mine:
            wins[law] = {"wins": sum(row["ratio"] < 1.0 - TIE_BAND for row in mine), "of": len(mine)}
    below = [r for r in _pbsmc(tradeoff.records) if r.scenario == scenario]
    smc = [r for r in _family(tradeoff.records, SMC_FAMILY) if r.scenario == scenario]
    floor = min(r.rmse for r in smc) if smc and below else None
    under = None if floor is None else [r.controller for r in below if r.rmse < floor]
    return {"points": len(rows), "comparable": len(comparable), "wins": wins, "smc_floor": floor, "below_floor": under}


def implicit_verdicts(result: CampaignResult, horizon: CampaignResult | None = None) -> list[Verdict]:
    """Every implicit-law verdict of the report, in its order (see the module docstring)."""
    verdicts = rmse_verdicts(result) + smoothness_verdicts(result) + [noise_verdict(result)]
    if horizon is not None:
        verdicts.append(horizon_choice(result, horizon).verdict)
    return verdicts + best_rmse_verdicts(result)
