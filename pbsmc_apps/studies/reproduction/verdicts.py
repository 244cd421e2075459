r"""Section 6's claims checked against the simulated metrics: verdicts as values.

Each claim function takes the run records written to ``metrics.json`` (dictionaries of
:meth:`~pbsmc_apps.studies.reproduction.section6.PaperRun.as_dict`, or :class:`RunRecord`)
and returns a :class:`Verdict`: a :class:`Status`, the numbers measured, the thresholds they
were held against and one :class:`Check` per comparison behind the status, computed from
those numbers only. No sentence is written here: the report
(:mod:`~pbsmc_apps.studies.reproduction.report`) writes the evidence from the verdicts. The
thresholds that turn a number into a verdict are the constants below, quoted in the report.

Claims (Section 6):

1. sigma converges to zero in finite time, (1b) at t ~ 1.0;
2. with s = 2 the components converge simultaneously, with s = 1 independently;
3. the input chatters with r = 1 and much less with r = 1.3;
4. H_smc decreases monotonically (Theorem ``thm_tracking``);
5. the angles track the desired angles with both potentials.

These are checked on the runs of the paper's law sampled as printed
(``discretization == "explicit"``). When the records also hold implicit runs (the implicit
reaching step, ``docs/math.md``, "Sampled-time implementation: the implicit reaching
step"), three comparisons follow, each implicit run against the explicit run of the same
potential and rate:

6. its torque total variation per second is at most :data:`IMPLICIT_TV_FRACTION` of the
   explicit run's;
7. its sliding variables still reach zero: on the surface by the same reaching test as the
   explicit run, and from the settling time on within :data:`ZERO_FRACTION` of the
   explicit run's sliding band;
8. its reaching time is the explicit one's (within :data:`REACHING_MATCH`): the implicit
   step removes the chattering, it does not shorten the reaching phase; the dependence on
   the rate of both is reported.

The typed records are :mod:`~pbsmc_apps.studies.reproduction.records`, the value types
(:class:`Status`, :class:`Check`, :class:`Verdict`) :mod:`~pbsmc_apps.studies.reproduction.outcomes`;
both are re-exported here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from pbsmc_apps.studies.reproduction.outcomes import (
    CONFIRMED,
    NOT_CONFIRMED,
    PARTLY,
    Check,
    Status,
    Verdict,
    _extremes,
    _status,
)
from pbsmc_apps.studies.reproduction.records import (
    Record,
    RunRecord,
    as_runs,
    control_rates,
    discretization,
    explicit_records,
    find_run,
    implicit_pairs,
    number_or_nan,
    relative_change,
    time_or_inf,
)

__all__ = [
    "CHATTER_FACTOR",
    "CONFIRMED",
    "FINITE_TIME_CLAIM",
    "IMPLICIT_TV_FRACTION",
    "MONOTONE_CLAIM",
    "NOT_CONFIRMED",
    "PANELS",
    "PAPER_TIME_TOLERANCE",
    "PARTLY",
    "REACHING_MATCH",
    "RISE_SHRINK",
    "SIMULTANEOUS_FRACTION",
    "TRACKING_CLAIM",
    "TRACKING_FRACTION",
    "ZERO_FRACTION",
    "Check",
    "Record",
    "RunRecord",
    "Status",
    "Verdict",
    "all_verdicts",
    "as_runs",
    "chattering",
    "control_rates",
    "discretization",
    "explicit_records",
    "find_run",
    "finite_time",
    "implicit_chattering",
    "implicit_pairs",
    "implicit_reaches_zero",
    "implicit_reaching_time",
    "monotone_storage",
    "number_or_nan",
    "paper_reaching_time",
    "reaching_spread",
    "relative_change",
    "simultaneity",
    "time_or_inf",
    "tracking",
]

SIMULTANEOUS_FRACTION = 0.1
"""Components reach 'simultaneously' when their reaching times differ by at most this
fraction of the later one, 'independently' otherwise."""

CHATTER_FACTOR = 2.0
"""'Much less chattering': the chattering index of r = 1 at least this many times that of r = 1.3."""

TRACKING_FRACTION = 0.01
"""'Tracks': after the settling time, every joint's largest error is within this fraction
of the peak-to-peak range of its desired angle."""

PAPER_TIME_TOLERANCE = 0.3
"""The simulated reaching time matches the paper's t ~ 1.0 s when within this relative distance."""

RISE_SHRINK = 2.0
"""H_smc rises 'vanish as the period shrinks' when the largest rise at the fastest rate is
at least this many times smaller than at the slowest, for every potential."""

IMPLICIT_TV_FRACTION = 0.01
"""The implicit law 'removes the chattering' when its torque total variation per second is at
most this fraction of the explicit law's, for every potential and rate."""

ZERO_FRACTION = 0.01
"""An implicit run's sigma 'reaches zero' when, from the settling time on, every |sigma_i| is
within this fraction of the explicit run's sliding band of sigma_i (same potential and rate)."""

REACHING_MATCH = 0.1
"""The implicit and explicit reaching times 'agree' when they differ by at most this fraction
of the explicit one."""

PANELS = ("a", "b")
"""The panels of Section 6: (a) r = 1.3, s = 2 and (b) r = 1, s = 1."""


# ---------------------------------------------------------------- claims
FINITE_TIME_CLAIM = "The sliding variables converge to zero in a finite time."
MONOTONE_CLAIM = "The Hamiltonians H_smc decrease monotonically (Theorem 2)."
TRACKING_CLAIM = "The angles track the desired trajectory with both potential functions."


def finite_time(records: Iterable[Record]) -> Verdict:
    """Claim 1: every component of sigma reaches the surface, within the theorem's bound.

    The bound is :func:`~pbsmc_apps.studies.reproduction.section6.reaching_time_bound` with the
    smallest eigenvalue of Lambda~ met along the run. A check per explicit run: measured
    ``reaching_time_max`` and ``bound`` (s), conditions ``reached`` and ``within_bound``.
    Measured: ``excess_max``, the largest ``reaching_time_max - bound``, s (``inf``: a run never
    reached).
    """
    checks = []
    for rec in explicit_records(records):
        last, bound = max(rec.reaching_time), rec.reaching_time_bound
        reached = all(math.isfinite(t) for t in rec.reaching_time)
        checks.append(
            Check(
                (rec,),
                {"reaching_time_max": last, "bound": bound},
                {"reached": reached, "within_bound": reached and last <= bound},
            )
        )
    excess = [c.measured["reaching_time_max"] - c.measured["bound"] if c.conditions["reached"] else math.inf
              for c in checks]  # fmt: skip
    return Verdict(
        "finite_time",
        FINITE_TIME_CLAIM,
        _status(checks),
        {"excess_max": max(excess, default=math.nan)},
        {},
        tuple(checks),
    )


def paper_reaching_time(records: Iterable[Record], paper_time: float = 1.0) -> Verdict:
    """Claim 1b: the reaching time is about the paper's (within :data:`PAPER_TIME_TOLERANCE`).

    A check per explicit run: measured ``reaching_time_max`` (s), condition ``close``.
    Measured: ``reaching_time_min``/``_max`` over the runs that reached, s.
    """
    checks = []
    for rec in explicit_records(records):
        last = max(rec.reaching_time)
        close = math.isfinite(last) and abs(last - paper_time) <= PAPER_TIME_TOLERANCE * paper_time
        checks.append(Check((rec,), {"reaching_time_max": last}, {"close": close}))
    return Verdict(
        "paper_reaching_time",
        f"The sliding variables reach zero at t ~ {paper_time:.1f} s.",
        _status(checks),
        _extremes("reaching_time", (c.measured["reaching_time_max"] for c in checks)),
        {"paper_time": paper_time, "tolerance": PAPER_TIME_TOLERANCE},
        tuple(checks),
    )


def reaching_spread(rec: RunRecord) -> float:
    """(latest - earliest reaching time) / latest reaching time; ``nan`` if a component never reaches."""
    times = rec.reaching_time
    if all(math.isfinite(t) for t in times) and max(times) > 0:
        return (max(times) - min(times)) / max(times)
    return math.nan


def _panel_pairs(records: Iterable[Record]) -> list[tuple[RunRecord, RunRecord]]:
    """The explicit (a, b) records at each rate where both exist, slowest rate first."""
    runs = explicit_records(records)
    pairs = []
    for rate in control_rates(runs):
        a, b = find_run(runs, "a", rate), find_run(runs, "b", rate)
        if a is not None and b is not None:
            pairs.append((a, b))
    return pairs


def simultaneity(records: Iterable[Record]) -> Verdict:
    """Claim 2: s = 2 simultaneous, s = 1 independent (relative spread of the reaching times).

    A check per rate with both panels: measured ``spread_a``, ``spread_b``
    (:func:`reaching_spread`), conditions ``simultaneous`` (a within
    :data:`SIMULTANEOUS_FRACTION`) and ``independent`` (b beyond it). Measured:
    ``spread_a_min``/``_max`` and ``spread_b_min``/``_max``.
    """
    checks = []
    for a, b in _panel_pairs(records):
        sa, sb = reaching_spread(a), reaching_spread(b)
        checks.append(
            Check(
                (a, b),
                {"spread_a": sa, "spread_b": sb},
                {"simultaneous": sa <= SIMULTANEOUS_FRACTION, "independent": sb > SIMULTANEOUS_FRACTION},
            )
        )
    measured = _extremes("spread_a", (c.measured["spread_a"] for c in checks))
    measured.update(_extremes("spread_b", (c.measured["spread_b"] for c in checks)))
    return Verdict(
        "simultaneity",
        "With U = 2||sigma||_2^1.3 the sliding variables converge simultaneously, with U = 2||sigma||_1 independently.",
        _status(checks),
        measured,
        {"fraction": SIMULTANEOUS_FRACTION},
        tuple(checks),
    )


def chattering(records: Iterable[Record]) -> Verdict:
    """Claim 3: chattering index of r = 1 at least :data:`CHATTER_FACTOR` times that of r = 1.3.

    A check per rate with both panels: measured ``chattering_a``, ``chattering_b`` (N m/s),
    ``ratio`` (b over a; ``inf`` if a's is 0), ``peak_rate_a``, ``peak_rate_b`` (N m/s),
    condition ``much_less``. Measured: ``ratio_min``/``_max``.
    """
    checks = []
    for a, b in _panel_pairs(records):
        ca, cb = a.chattering_index_total, b.chattering_index_total
        ratio = cb / ca if ca > 0 else math.inf
        measured = {
            "chattering_a": ca,
            "chattering_b": cb,
            "ratio": ratio,
            "peak_rate_a": max(a.peak_torque_rate),
            "peak_rate_b": max(b.peak_torque_rate),
        }
        checks.append(Check((a, b), measured, {"much_less": ratio >= CHATTER_FACTOR}))
    return Verdict(
        "chattering",
        "There is chattering in the input with r = 1, alleviated with r = 1.3.",
        _status(checks),
        _extremes("ratio", (c.measured["ratio"] for c in checks)),
        {"factor": CHATTER_FACTOR},
        tuple(checks),
    )


def monotone_storage(records: Iterable[Record]) -> Verdict:
    """Claim 4: no sampled rise of H_smc; else whether the rises shrink with the period.

    A check per explicit run: measured ``rises`` (count), ``initial``, ``final``,
    ``max_increase``, ``total_increase`` (J), ``first_increase_time`` (s), condition ``no_rise``.
    With rises and at least two rates, a trend per panel (slowest, fastest rate): measured
    ``shrink`` (largest rise at the slowest over the fastest; ``inf`` if the fastest has none),
    condition ``shrinks`` (:data:`RISE_SHRINK`). Confirmed without a rise; partly confirmed when
    every panel's rises shrink; else not confirmed. Measured: ``rises_min``/``_max``,
    ``max_increase_fraction`` (largest rise over H(0)), ``control_rates`` (count), and
    ``shrink_a``/``shrink_b`` where measured.
    """
    runs = explicit_records(records)
    checks = tuple(
        Check(
            (rec,),
            {
                "rises": float(rec.hamiltonian_increases),
                "initial": rec.hamiltonian_initial,
                "final": rec.hamiltonian_final,
                "max_increase": rec.hamiltonian_max_increase,
                "total_increase": rec.hamiltonian_total_increase,
                "first_increase_time": rec.hamiltonian_first_increase_time,
            },
            {"no_rise": rec.hamiltonian_increases == 0},
        )
        for rec in runs
    )
    rates = control_rates(runs)
    measured = _extremes("rises", (c.measured["rises"] for c in checks))
    measured["max_increase_fraction"] = max((c.measured["max_increase"] / c.measured["initial"] for c in checks),
                                            default=math.nan)  # fmt: skip
    measured["control_rates"] = float(len(rates))
    thresholds = {"shrink": RISE_SHRINK}
    if all(c.passed for c in checks):
        return Verdict("monotone_storage", MONOTONE_CLAIM, Status.CONFIRMED, measured, thresholds, checks)
    trends = []
    if len(rates) >= 2:
        for panel in PANELS:
            slow, fast = find_run(runs, panel, rates[0]), find_run(runs, panel, rates[-1])
            if slow is None or fast is None:
                continue
            rise_slow, rise_fast = slow.hamiltonian_max_increase, fast.hamiltonian_max_increase
            factor = rise_slow / rise_fast if rise_fast > 0 else math.inf
            trends.append(Check((slow, fast), {"shrink": factor}, {"shrinks": factor >= RISE_SHRINK}))
            measured[f"shrink_{panel}"] = factor
    status = Status.PARTLY if trends and all(t.passed for t in trends) else Status.NOT_CONFIRMED
    return Verdict("monotone_storage", MONOTONE_CLAIM, status, measured, thresholds, checks, tuple(trends))


def tracking(records: Iterable[Record]) -> Verdict:
    """Claim 5: after the settling time every joint error within :data:`TRACKING_FRACTION` of its range.

    A check per explicit run: measured ``error_share`` (the largest joint error over its desired
    range), ``settling_time`` (s), condition ``tracks``. Measured: ``error_share_max``, and the
    ``error`` (rad) and ``settling_time`` (s) of that joint and run.
    """
    checks = []
    for rec in explicit_records(records):
        pairs = list(zip(rec.tracking_max_error, rec.desired_range, strict=True))
        ok = all(e <= TRACKING_FRACTION * span for e, span in pairs)
        share, error = math.nan, math.nan
        for e, span in pairs:  # the first joint with the largest share
            value = e / span if span > 0 else math.inf
            if math.isnan(share) or value > share:
                share, error = value, e
        checks.append(
            Check((rec,), {"error_share": share, "error": error, "settling_time": rec.settling_time}, {"tracks": ok})
        )
    worst = None
    for c in checks:  # the first run with the largest share
        if worst is None or c.measured["error_share"] > worst.measured["error_share"]:
            worst = c
    measured = {
        "error_share_max": math.nan if worst is None else worst.measured["error_share"],
        "error": math.nan if worst is None else worst.measured["error"],
        "settling_time": math.nan if worst is None else worst.measured["settling_time"],
    }
    return Verdict(
        "tracking", TRACKING_CLAIM, _status(checks), measured, {"fraction": TRACKING_FRACTION}, tuple(checks)
    )


def implicit_chattering(records: Iterable[Record]) -> Verdict:
    """Claim 6: implicit TV/s at most :data:`IMPLICIT_TV_FRACTION` of the explicit TV/s, each potential and rate.

    A check per (explicit, implicit) pair: measured ``explicit``, ``implicit`` (TV/s, N m/s),
    ``ratio`` (implicit over explicit; ``inf`` if the explicit is 0), ``peak_rate_explicit``,
    ``peak_rate_implicit`` (N m/s), condition ``at_most``. Measured: ``ratio_min``/``_max``.
    """
    checks = []
    for exp, imp in implicit_pairs(records):
        te, ti = exp.chattering_index_total, imp.chattering_index_total
        ratio = ti / te if te > 0 else math.inf
        measured = {
            "explicit": te,
            "implicit": ti,
            "ratio": ratio,
            "peak_rate_explicit": max(exp.peak_torque_rate),
            "peak_rate_implicit": max(imp.peak_torque_rate),
        }
        checks.append(Check((exp, imp), measured, {"at_most": ratio <= IMPLICIT_TV_FRACTION}))
    return Verdict(
        "implicit_chattering",
        f"The implicit law's torque total variation per second is at most {IMPLICIT_TV_FRACTION:.0%} of the "
        "explicit law's, for each potential and rate.",
        _status(checks),
        _extremes("ratio", (c.measured["ratio"] for c in checks)),
        {"fraction": IMPLICIT_TV_FRACTION},
        tuple(checks),
    )


def implicit_reaches_zero(records: Iterable[Record]) -> Verdict:
    """Claim 7: the implicit sigma reaches the surface and stays within :data:`ZERO_FRACTION` of the explicit band.

    A check per (explicit, implicit) pair: measured ``residual_share`` (the largest
    ``sigma_residual_i`` of the implicit run over the explicit ``sliding_band_i``; ``inf``
    where a band is not finite), conditions ``reached`` (every component passes the reaching
    test) and ``within`` (every residual within the fraction of its band). Measured:
    ``residual_share_max``.
    """
    checks = []
    for exp, imp in implicit_pairs(records):
        residual, band = imp.sigma_residual, exp.sliding_band
        if residual is None:
            within, shares = False, [math.nan]
        else:
            within = all(math.isfinite(b) and x <= ZERO_FRACTION * b for x, b in zip(residual, band, strict=True))
            shares = [x / b if math.isfinite(b) and b > 0 else math.inf for x, b in zip(residual, band, strict=True)]
        checks.append(
            Check(
                (exp, imp),
                {"residual_share": max(shares, default=math.nan)},
                {"reached": all(math.isfinite(t) for t in imp.reaching_time), "within": within},
            )
        )
    return Verdict(
        "implicit_reaches_zero",
        "With the implicit law the sliding variables still reach zero.",
        _status(checks),
        {"residual_share_max": max((c.measured["residual_share"] for c in checks), default=math.nan)},
        {"fraction": ZERO_FRACTION},
        tuple(checks),
    )


def implicit_reaching_time(records: Iterable[Record]) -> Verdict:
    """Claim 8: the implicit reaching time equals the explicit one within :data:`REACHING_MATCH`, at every rate.

    A check per (explicit, implicit) pair: measured ``explicit``, ``implicit`` (the last
    reaching times, s) and ``change`` (relative, :func:`relative_change`), condition ``same``.
    With two rates or more, a trend per panel of the implicit runs, (slowest, fastest):
    measured ``explicit_slow``, ``explicit_fast``, ``explicit_change`` and the same for
    ``implicit_``. Measured: ``change_min``/``_max``, ``control_rates`` (count).
    """
    pairs = implicit_pairs(records)
    checks = []
    for exp, imp in pairs:
        te, ti = max(exp.reaching_time), max(imp.reaching_time)
        change = relative_change(te, ti)
        same = math.isfinite(change) and abs(change) <= REACHING_MATCH
        checks.append(Check((exp, imp), {"explicit": te, "implicit": ti, "change": change}, {"same": same}))
    rates = sorted({imp.control_rate for _, imp in pairs})
    trends = []
    if len(rates) >= 2:
        for panel in PANELS:
            by_rate = {i.control_rate: (e, i) for e, i in pairs if i.panel == panel}
            if rates[0] not in by_rate or rates[-1] not in by_rate:
                continue
            (e0, i0), (e1, i1) = by_rate[rates[0]], by_rate[rates[-1]]
            measured: dict[str, float] = {}
            for name, slow, fast in (("explicit", e0, e1), ("implicit", i0, i1)):
                t0, t1 = max(slow.reaching_time), max(fast.reaching_time)
                measured.update({f"{name}_slow": t0, f"{name}_fast": t1, f"{name}_change": relative_change(t0, t1)})
            trends.append(Check((i0, i1), measured))
    summary = _extremes("change", (c.measured["change"] for c in checks))
    summary["control_rates"] = float(len(rates))
    return Verdict(
        "implicit_reaching_time",
        f"The implicit law does not shorten the reaching phase: its reaching time is the explicit law's within "
        f"{REACHING_MATCH:.0%} at every rate.",
        _status(checks),
        summary,
        {"match": REACHING_MATCH},
        tuple(checks),
        tuple(trends),
    )


def all_verdicts(records: Iterable[Record], paper_time: float = 1.0) -> list[Verdict]:
    """The paper's claims in its order (explicit runs), then the implicit comparisons if there are implicit runs."""
    runs = as_runs(records)
    out = [
        finite_time(runs),
        paper_reaching_time(runs, paper_time),
        simultaneity(runs),
        chattering(runs),
        monotone_storage(runs),
        tracking(runs),
    ]
    if implicit_pairs(runs):
        out += [implicit_chattering(runs), implicit_reaches_zero(runs), implicit_reaching_time(runs)]
    return out
