"""The tables of a comparison campaign and the queries of its records that the report shares.

:func:`table_markdown` and :func:`table_csv` are the campaign's tables. The queries pick rows
by the records' ``family`` and parameter fields (``discretization``, ``r``, ``s``, ``horizon``,
``disturbance_gain``, ``params``), never by their label, which is for display only: the
successful runs (:func:`_ok`), the PBSMC rows with given parameters (:func:`find_pbsmc`), the
smoothest run (:func:`smoothest`), the best per scenario (:func:`best_per_scenario`) and the
SMC's chattering at PBSMC's error (:func:`chattering_at_equal_error`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable
from dataclasses import asdict

import numpy as np

from pbsmc_apps.studies.campaign.runner import CampaignResult, RunRecord
from pbsmc_apps.studies.campaign.tuning import COMPUTED_TORQUE_FAMILY, PBSMC_FAMILY, SMC_FAMILY
from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN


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
    """The successful PBSMC runs (of ``discretization``, if given) without the momentum observer."""
    return [r for r in _ok(records) if _is_pbsmc(r, discretization) and "momentum_observer" not in r.params]


def observer_rows(records: Iterable[RunRecord]) -> list[RunRecord]:
    """The successful PBSMC runs with the momentum observer (``params["momentum_observer"]``, K_O in 1/s)."""
    return [r for r in _ok(records) if _is_pbsmc(r, None) and "momentum_observer" in r.params]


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


def _ranking(records: Iterable[RunRecord], scenario: str) -> list[RunRecord]:
    """The finished runs of ``scenario``, lowest tracking RMSE first."""
    return sorted((r for r in _ok(records) if r.scenario == scenario and math.isfinite(r.rmse)), key=lambda r: r.rmse)


def best_per_scenario(result: CampaignResult) -> dict[str, RunRecord]:
    """The lowest-RMSE successful run of each scenario (status ok, finite RMSE; on a tie the first in record order)."""
    best: dict[str, RunRecord] = {}
    for r in _ok(result.records):
        if r.scenario not in best or r.rmse < best[r.scenario].rmse:
            best[r.scenario] = r
    return best


def chattering_over_computed_torque(result: CampaignResult, factor: float = 10.0) -> dict[str, list[str]]:
    """Per PBSMC label (record order), the scenarios where its torque varies more than ``factor`` x computed torque's.

    Chattering is compared to computed torque's row of the same scenario (found by family); a
    scenario without one, or without a successful run of the label, is not listed.
    """
    smooth = {r.scenario: r for r in _family(result.records, COMPUTED_TORQUE_FAMILY)}
    losses = {}
    for label in dict.fromkeys(r.controller for r in result.records if _is_pbsmc(r)):
        pb = {r.scenario: r for r in _ok(result.records) if r.controller == label}
        losses[label] = [s for s in pb if s in smooth and pb[s].chattering > factor * smooth[s].chattering]
    return losses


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
