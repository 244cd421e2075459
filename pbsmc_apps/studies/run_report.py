"""What a user reads after a tracking run: errors, reaching, chattering, torques against limits.

Used by ``pbsmc simulate`` and the example scripts: which discretization of the law ran,
joint and end-effector errors after the settling time, sigma reaching times, the chattering
index, peak torque and torque rate against the arm's limits, and the run's verdict
(:mod:`pbsmc_robot.simulation.verdict`). Every printed number goes through
:func:`format_number` (three significant digits: a non-zero value never prints as 0), with
its unit on its line.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbsmc_apps.exit_codes import verdict_record
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.model import RobotModel

PANDA_TORQUE_RATE_LIMIT = 1000.0
"""N m/s: the Panda's controller rejects commanded torque rates above this."""


def format_number(x: float, digits: int = 3) -> str:
    """``x`` to at least ``digits`` significant digits: a non-zero value never prints as 0.

    ``%.3g`` (``0.000243``, ``2.43e-05``, ``-1.5``), except that a value whose integer part
    already has ``digits`` digits, below 1e6, prints as a whole number (``1000``, ``43981``, not
    ``1e+03``, ``4.4e+04``); ``inf``, ``-inf`` and ``nan`` as such, ``-0`` as ``0``.
    """
    x = float(x)
    if x == 0.0:
        return "0"
    if 10.0**digits <= abs(x) < 1e6:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def format_values(values: Any, digits: int = 3, inf: str | None = None) -> str:
    """Per-joint values ``(n,)`` as ``[a, b, ...]``, each by :func:`format_number`.

    Args:
        values: The values.
        digits: Significant digits of each.
        inf: Printed instead of ``inf`` (e.g. ``"none"`` for a missing limit).
    """
    return "[" + ", ".join(inf if inf is not None and x == np.inf else format_number(x, digits)
                           for x in np.asarray(values, dtype=float).ravel()) + "]"  # fmt: skip


def reaching_lines(result: Any) -> list[str]:
    """The sigma reaching times (s) with their special values in words, then their definition.

    The definition is the test of :func:`~pbsmc_robot.simulation.metrics.compute_metrics` that the run
    used: the band ``sigma_tolerance``, the law's step ``beta`` (``result.sigma_step``), or the
    sampled step of sigma.
    """
    m = result.metrics
    times = np.asarray(m.reaching_time, dtype=float)
    notes = []
    if np.any(np.isinf(times)):
        notes.append("inf: not reached, |sigma_i| did not stay within the band to the end of the run")
    if np.any(times == 0.0):
        notes.append("0: within the band at every sample, from t = 0 on")
    last = np.isfinite(times) & (times > 0.0) & (times >= m.duration - 0.5 * m.control_period)
    if np.any(last):
        notes.append(f"{format_number(m.duration)}: only the last sample is within it, not a settled reach")
    head = f"sigma reaching time [s]: {format_values(times)}"
    return [
        head + (f"  ({'; '.join(notes)})" if notes else ""),
        f"  reaching time = the first t from which {_reaching_band(result)} to the end of the run",
    ]


def _reaching_band(result: Any) -> str:
    """The reaching test of the run's metrics in words (docs/simulation.md, Metrics)."""
    tolerance = result.metrics.sigma_tolerance
    if np.isfinite(tolerance):
        return f"|sigma_i| <= eps = {format_number(tolerance)} (sigma_tolerance)"
    step = getattr(result, "sigma_step", None)
    if step is not None and np.all(np.isfinite(step)):
        return "|sigma_i| <= 2 dt (|Lambda~| |grad U|)_i (within one step of the law of 0)"
    return "|sigma_i| <= its sampled step |sigma_i(t_k) - sigma_i(t_k-1)|"


def end_effector_error(robot: RobotModel, result: Any, frame: str | None = None) -> np.ndarray:
    """End-effector position error ``(N,)`` (m) between the actual and the desired configuration."""
    from pbsmc_robot.visualization import end_effector_positions

    actual = end_effector_positions(robot, result.q, frame)
    desired = end_effector_positions(robot, result.q_d, frame)
    return np.linalg.norm(actual - desired, axis=1)


def law_summary(controller: Any) -> dict:
    """Which discretization of the law ``controller`` runs, JSON-ready.

    Keys: ``discretization`` (``"explicit"`` or ``"implicit"``), ``period_s`` (h),
    ``horizon_s`` (h') and ``disturbance_gain`` (alpha); the last three are None for the
    explicit law, and for controllers without a discretization (the baselines).
    ``momentum_observer_per_s``: the PBSMC law's momentum-observer gain K_O (1/s, one per joint),
    or None without one.
    """
    step = getattr(controller, "discretization", None)
    implicit = step if isinstance(step, ImplicitStep) else None
    return {
        "discretization": None if step is None else step.name,
        "period_s": None if implicit is None else implicit.period,
        "horizon_s": None if implicit is None else implicit.horizon,
        "disturbance_gain": None if implicit is None else implicit.disturbance_gain,
        "momentum_observer_per_s": _observer_gain(controller),
    }


def _observer_gain(controller: Any) -> list[float] | None:
    """K_O (1/s) per joint of the controller's momentum residual (``momentum_residual``), or None."""
    observer = getattr(controller, "momentum_residual", None)
    return None if observer is None else [float(x) for x in observer.gain]


def law_line(law: dict) -> str:
    """One printable line of :func:`law_summary`."""
    gains = law.get("momentum_observer_per_s")
    observer = ""
    if gains:
        shown = format_number(gains[0], 4) if len(set(gains)) == 1 else ",".join(format_number(g, 4) for g in gains)
        observer = f", momentum observer K_O = {shown} 1/s"
    if law["discretization"] == "implicit":
        return (
            f"law: implicit (proximal reaching step), h = {format_number(1e3 * law['period_s'], 4)} ms, "
            f"h' = {format_number(1e3 * law['horizon_s'], 4)} ms, "
            f"disturbance gain alpha = {format_number(law['disturbance_gain'], 4)}{observer}"
        )
    if law["discretization"] == "explicit":
        return f"law: explicit (grad U(sigma_k), the paper's law sampled as printed){observer}"
    return f"law: {law['discretization']}{observer}"


def run_summary(
    robot: RobotModel,
    result: Any,
    torque_rate_limit: float | None = None,
    controller: Any = None,
) -> dict:
    """A JSON-ready summary with a ``lines`` entry of printable text (errors after settling).

    With ``controller``, the summary starts with its :func:`law_summary` (keys and a line).
    ``verdict`` is the result's :class:`~pbsmc_robot.simulation.verdict_records.RunVerdict` as a dictionary
    (None for a result without one); with ``torque_rate_limit`` and a verdict that did not
    check the torque rate, the verdict is recomputed with that limit and its other thresholds.
    """
    m = result.metrics
    verdict = _verdict(result, torque_rate_limit)
    settle = result.t >= m.settling_time
    ee = end_effector_error(robot, result)
    ee_after = ee[settle] if np.any(settle) else ee
    limits = robot.effort_limit
    peak = np.asarray(m.peak_torque)
    rate = np.asarray(m.peak_torque_rate)
    worst = (
        int(np.argmax(peak / np.where(np.isfinite(limits), limits, np.inf)))
        if np.any(np.isfinite(limits))
        else int(np.argmax(peak))
    )
    law = law_summary(controller) if controller is not None else None
    summary = {
        **(law or {}),
        "status": result.status,
        "settling_time_s": float(m.settling_time),
        "ee_error_rms_mm": float(1e3 * np.sqrt(np.mean(ee_after**2))),
        "ee_error_max_mm": float(1e3 * ee_after.max()),
        "joint_rmse_rad": [float(x) for x in m.tracking_rmse],
        "joint_max_error_rad": [float(x) for x in m.tracking_max_error],
        "reaching_time_s": [None if not np.isfinite(x) else float(x) for x in m.reaching_time],
        "chattering_index_Nm_per_s": [float(x) for x in m.chattering_index],
        "peak_torque_Nm": [float(x) for x in peak],
        "effort_limit_Nm": [None if not np.isfinite(x) else float(x) for x in limits],
        "peak_torque_rate_Nm_per_s": [float(x) for x in rate],
        "saturation_count": int(result.saturation_count),
        "wall_time_s": float(result.wall_time),
        "verdict": None if verdict is None else verdict_record(verdict),
    }
    lines = [] if law is None else [law_line(law)]
    limit_text = "none" if not np.isfinite(limits[worst]) else f"{format_number(limits[worst])} N m"
    lines += [
        f"end-effector error after {format_number(m.settling_time)} s: "
        f"RMS {format_number(summary['ee_error_rms_mm'])} mm, max {format_number(summary['ee_error_max_mm'])} mm",
        f"joint RMSE [rad]: {format_values(m.tracking_rmse)}",
        *reaching_lines(result),
        f"chattering index [N m/s]: {format_values(m.chattering_index)}",
        f"peak torque [N m]: {format_values(peak)}",
        f"effort limit [N m]: {format_values(limits, inf='none')}  (worst joint {robot.joint_names[worst]}: "
        f"{format_number(peak[worst])} N m of {limit_text})",
        f"peak torque rate [N m/s]: {format_values(rate)}",
    ]
    if torque_rate_limit is not None:
        over = rate > torque_rate_limit
        lines.append(
            f"torque-rate limit {format_number(torque_rate_limit)} N m/s: "
            + (
                "exceeded on joints " + ", ".join(robot.joint_names[i] for i in np.flatnonzero(over))
                if over.any()
                else "respected"
            )
        )
        summary["torque_rate_limit_Nm_per_s"] = torque_rate_limit
        summary["torque_rate_limit_exceeded"] = bool(over.any())
    summary["lines"] = lines
    return summary


def _verdict(result: Any, torque_rate_limit: float | None) -> Any:
    """The result's verdict; recomputed with ``torque_rate_limit`` if it did not check one."""
    verdict = getattr(result, "verdict", None)
    if verdict is None or torque_rate_limit is None or verdict.torque_rate_limit is not None:
        return verdict
    from pbsmc_robot.simulation.verdict import run_verdict

    return run_verdict(
        result,
        tolerance=None if verdict.default_tolerance else verdict.tolerance,
        torque_rate_limit=torque_rate_limit,
        effort_limit=verdict.effort_limit,
        settling_time=verdict.settling_time,
    )
