r"""The run records of ``metrics.json``, typed: :class:`RunRecord`, and the queries the verdicts share.

A record is a dictionary of
:meth:`~pbsmc_apps.studies.reproduction.section6.PaperRun.as_dict` or its :class:`RunRecord`
(:data:`Record`); :func:`as_runs` types them, :func:`explicit_records`,
:func:`implicit_pairs`, :func:`control_rates` and :func:`find_run` select them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any


def time_or_inf(x: float | None) -> float:
    """A time of a record, s: ``inf`` for None (``metrics.json`` writes 'never' as null)."""
    return math.inf if x is None else float(x)


def number_or_nan(x: float | None) -> float:
    """A number of a record: ``nan`` for None (``metrics.json`` writes non-finite numbers as null)."""
    return math.nan if x is None else float(x)


def _times(values: Iterable[float | None]) -> tuple[float, ...]:
    return tuple(time_or_inf(x) for x in values)


def _numbers(values: Iterable[float | None]) -> tuple[float, ...]:
    return tuple(number_or_nan(x) for x in values)


def _optional(values: Iterable[float | None] | None) -> tuple[float, ...] | None:
    return None if values is None else _numbers(values)


def _optional_number(x: float | None) -> float | None:
    return None if x is None else float(x)


@dataclass(frozen=True)
class RunRecord:
    r"""The numbers of one run record of ``metrics.json`` that the verdicts and the report read.

    Built by :meth:`from_dict`. Per-component tuples have one entry per sliding variable (or
    joint), ``(n,)``. Times that ``metrics.json`` writes as null ('never') are ``inf``,
    other missing numbers ``nan``; fields the record may lack (older files, explicit runs)
    are None.

    Attributes:
        panel: ``"a"`` or ``"b"``.
        discretization: ``"explicit"`` or ``"implicit"`` (``"explicit"`` when absent).
        r, s: The potential's power and norm.
        control_rate: Hz.
        samples: Samples of the run.
        status: The simulation's status (``"ok"``...).
        wall_time: Wall time of the run, s.
        reaching_time: Per component, s (``inf``: never).
        reaching_time_max: The last of them, s.
        reaching_time_bound: The finite-time bound of Theorem 2, s (``inf``: none).
        sliding_band: Per component, max ``|sigma_i|`` after reaching (``nan``: not reached).
        chattering_index_total: Total variation of u per second, summed over the joints, N m/s.
        peak_torque_rate: Per joint, N m/s.
        hamiltonian_increases: Sampled rises of H_smc.
        hamiltonian_initial, hamiltonian_final: H_smc(0), H_smc(T), J.
        hamiltonian_max_increase, hamiltonian_total_increase: Largest and summed rise, J.
        hamiltonian_first_increase_time: s (``inf``: none).
        tracking_rmse, tracking_max_error: Per joint after the settling time, rad.
        settling_time: Start of the settled window, s.
        desired_range: Per joint, peak-to-peak range of q_d, rad.
        lambda_min_along_run: Smallest eigenvalue of Lambda~ along the run, 1/s.
        sigma_residual, sigma_final: Per component, max ``|sigma_i|`` after the settling time
            and ``|sigma_i(T)|``.
        torque_variation_settled: TV/s of u after the settling time, N m/s.
        torque_jump_max, torque_jump_time: Largest one-step torque change, N m, and when, s.
        horizon: h' of the implicit law, s.
        reaching_time_to_zero: Implicit runs, per component: from when within
            :data:`~pbsmc_apps.studies.reproduction.verdicts.ZERO_FRACTION` of the explicit band, s (``inf``: never).
    """

    panel: str
    discretization: str
    r: float
    s: float
    control_rate: float
    samples: int
    status: str
    wall_time: float
    reaching_time: tuple[float, ...]
    reaching_time_max: float
    reaching_time_bound: float
    sliding_band: tuple[float, ...]
    chattering_index_total: float
    peak_torque_rate: tuple[float, ...]
    hamiltonian_increases: int
    hamiltonian_initial: float
    hamiltonian_final: float
    hamiltonian_max_increase: float
    hamiltonian_total_increase: float
    hamiltonian_first_increase_time: float
    tracking_rmse: tuple[float, ...]
    tracking_max_error: tuple[float, ...]
    settling_time: float
    desired_range: tuple[float, ...]
    lambda_min_along_run: float
    sigma_residual: tuple[float, ...] | None = None
    sigma_final: tuple[float, ...] | None = None
    torque_variation_settled: float | None = None
    torque_jump_max: float | None = None
    torque_jump_time: float | None = None
    horizon: float | None = None
    reaching_time_to_zero: tuple[float, ...] | None = None

    @classmethod
    def from_dict(cls, record: Mapping[str, Any]) -> RunRecord:
        """The typed view of one record of ``metrics.json`` (``runs``)."""
        m = record["metrics"]
        to_zero = record.get("reaching_time_to_zero")
        return cls(
            panel=str(record["panel"]),
            discretization=str(record.get("discretization", "explicit")),
            r=float(record["r"]),
            s=float(record["s"]),
            control_rate=float(record["control_rate"]),
            samples=int(record.get("samples", 0)),
            status=str(record.get("status", "")),
            wall_time=number_or_nan(record.get("wall_time")),
            reaching_time=_times(m["reaching_time"]),
            reaching_time_max=time_or_inf(m.get("reaching_time_max", max(_times(m["reaching_time"])))),
            reaching_time_bound=time_or_inf(record.get("reaching_time_bound")),
            sliding_band=_numbers(m["sliding_band"]),
            chattering_index_total=float(m["chattering_index_total"]),
            peak_torque_rate=_numbers(m["peak_torque_rate"]),
            hamiltonian_increases=int(m["hamiltonian_increases"]),
            hamiltonian_initial=number_or_nan(m.get("hamiltonian_initial")),
            hamiltonian_final=number_or_nan(m.get("hamiltonian_final")),
            hamiltonian_max_increase=number_or_nan(m.get("hamiltonian_max_increase")),
            hamiltonian_total_increase=number_or_nan(m.get("hamiltonian_total_increase")),
            hamiltonian_first_increase_time=time_or_inf(m.get("hamiltonian_first_increase_time")),
            tracking_rmse=_numbers(m["tracking_rmse"]),
            tracking_max_error=_times(m["tracking_max_error"]),
            settling_time=number_or_nan(m.get("settling_time")),
            desired_range=_numbers(record["desired_range"]),
            lambda_min_along_run=number_or_nan(record.get("lambda_min_along_run")),
            sigma_residual=_optional(record.get("sigma_residual")),
            sigma_final=_optional(record.get("sigma_final")),
            torque_variation_settled=_optional_number(record.get("torque_variation_settled")),
            torque_jump_max=_optional_number(record.get("torque_jump_max")),
            torque_jump_time=_optional_number(record.get("torque_jump_time")),
            horizon=_optional_number(record.get("horizon")),
            reaching_time_to_zero=None if to_zero is None else _times(to_zero),
        )


Record = Mapping[str, Any] | RunRecord
"""A run record: a dictionary of ``metrics.json`` or its :class:`RunRecord`."""


def as_runs(records: Iterable[Record]) -> list[RunRecord]:
    """The records as :class:`RunRecord` (those already typed pass through)."""
    return [r if isinstance(r, RunRecord) else RunRecord.from_dict(r) for r in records]


def discretization(record: Record) -> str:
    """The record's law, ``"explicit"`` for records written before the implicit runs existed."""
    if isinstance(record, RunRecord):
        return record.discretization
    return str(record.get("discretization", "explicit"))


def explicit_records(records: Iterable[Record]) -> list[RunRecord]:
    """The runs of the paper's law sampled as printed."""
    return [r for r in as_runs(records) if r.discretization == "explicit"]


def implicit_pairs(records: Iterable[Record]) -> list[tuple[RunRecord, RunRecord]]:
    """(explicit, implicit) records of the same potential and rate, ordered by (rate, panel)."""
    runs = as_runs(records)
    explicit = [r for r in runs if r.discretization == "explicit"]
    pairs = []
    for imp in runs:
        if imp.discretization != "implicit":
            continue
        twin = next((r for r in explicit if r.panel == imp.panel and r.control_rate == imp.control_rate), None)
        if twin is not None:
            pairs.append((twin, imp))
    return sorted(pairs, key=lambda pair: (pair[1].control_rate, pair[1].panel))


def control_rates(records: Iterable[Record]) -> list[float]:
    """The distinct control rates of the records, Hz, slowest first."""
    return sorted({r.control_rate for r in as_runs(records)})


def find_run(records: Iterable[RunRecord], panel: str, rate: float, law: str = "explicit") -> RunRecord | None:
    """The record of one panel, control rate and law, None if absent."""
    return next((r for r in records if r.panel == panel and r.control_rate == rate and r.discretization == law), None)


def relative_change(before: float, after: float) -> float:
    """``(after - before) / before``; ``nan`` unless both are finite and ``before > 0``."""
    if math.isfinite(before) and math.isfinite(after) and before > 0:
        return (after - before) / before
    return math.nan
