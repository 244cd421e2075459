"""What a user reads after a tracking run: errors, reaching, chattering, torques against limits.

Used by ``pbsmc simulate`` and the example scripts: which discretization of the law ran,
joint and end-effector errors after the settling time, sigma reaching times, the chattering
index, peak torque and torque rate against the arm's limits, and the run's verdict
(:mod:`pbsmc_robot.simulation.verdict`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pbsmc_apps.exit_codes import verdict_record
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.model import RobotModel

PANDA_TORQUE_RATE_LIMIT = 1000.0
"""N m/s: the Panda's controller rejects commanded torque rates above this."""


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
    """
    step = getattr(controller, "discretization", None)
    implicit = step if isinstance(step, ImplicitStep) else None
    return {
        "discretization": None if step is None else step.name,
        "period_s": None if implicit is None else implicit.period,
        "horizon_s": None if implicit is None else implicit.horizon,
        "disturbance_gain": None if implicit is None else implicit.disturbance_gain,
    }


def law_line(law: dict) -> str:
    """One printable line of :func:`law_summary`."""
    if law["discretization"] == "implicit":
        return (
            f"law: implicit (proximal reaching step), h = {1e3 * law['period_s']:.4g} ms, "
            f"h' = {1e3 * law['horizon_s']:.4g} ms, disturbance gain alpha = {law['disturbance_gain']:g}"
        )
    if law["discretization"] == "explicit":
        return "law: explicit (grad U(sigma_k), the paper's law sampled as printed)"
    return f"law: {law['discretization']}"


def run_summary(
    robot: RobotModel,
    result: Any,
    torque_rate_limit: float | None = None,
    controller: Any = None,
) -> dict:
    """A JSON-ready summary with a ``lines`` entry of printable text (errors after settling).

    With ``controller``, the summary starts with its :func:`law_summary` (keys and a line).
    ``verdict`` is the result's :class:`~pbsmc_robot.simulation.RunVerdict` as a dictionary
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
    lines += [
        f"end-effector error after {m.settling_time:.2f} s: RMS {summary['ee_error_rms_mm']:.4g} mm, "
        f"max {summary['ee_error_max_mm']:.4g} mm",
        f"joint RMSE [rad]: {np.array2string(np.asarray(m.tracking_rmse), precision=3)}",
        f"sigma reaching time [s]: {np.array2string(np.asarray(m.reaching_time), precision=3)}",
        f"chattering index [N m/s]: {np.array2string(np.asarray(m.chattering_index), precision=3)}",
        f"peak torque [N m]: {np.array2string(peak, precision=3)}",
        f"effort limit [N m]: {np.array2string(limits, precision=3)}  (worst joint {robot.joint_names[worst]}: "
        f"{peak[worst]:.3g} of {limits[worst]:.3g})",
        f"peak torque rate [N m/s]: {np.array2string(rate, precision=3)}",
    ]
    if torque_rate_limit is not None:
        over = rate > torque_rate_limit
        lines.append(
            f"torque-rate limit {torque_rate_limit:g} N m/s: "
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
