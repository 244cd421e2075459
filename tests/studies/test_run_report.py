"""The printed run summary: every number to three significant digits, units, the reaching time in words."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies.run_report import format_number, format_values, reaching_lines, run_summary
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.simulator import simulate


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (2.43e-4, "0.000243"),
        (-2.43e-4, "-0.000243"),
        (2.43e-5, "2.43e-05"),
        (0.0, "0"),
        (-0.0, "0"),
        (math.inf, "inf"),
        (-math.inf, "-inf"),
        (math.nan, "nan"),
        (1e4, "10000"),
        (1000.0, "1000"),
        (43980.755, "43981"),
        (-1.5, "-1.5"),
        (123.456, "123"),
        (1e6, "1e+06"),
    ],
)
def test_format_number(value: float, text: str) -> None:
    assert format_number(value) == text


def test_format_number_never_rounds_a_nonzero_value_to_zero() -> None:
    for x in np.concatenate([np.geomspace(1e-300, 1e300, 601), -np.geomspace(1e-12, 1e12, 97)]):
        printed = float(format_number(x))
        assert printed != 0.0 and math.isclose(printed, x, rel_tol=5e-3), (x, printed)


def test_format_values_joins_the_entries() -> None:
    assert format_values([2.43e-4, 4.53e-4]) == "[0.000243, 0.000453]"
    assert format_values(np.array([0.0, math.inf, -3.0])) == "[0, inf, -3]"
    assert format_values([87.0, math.inf], inf="none") == "[87, none]"


PLANAR_GAIN = 12.0
"""A surface gain at which a 0.5 s run from 0.01 rad off q_d tracks to a few 1e-4 rad: the
numbers numpy's three fixed decimals printed as ``[0. 0.]``."""


@pytest.fixture(scope="module")
def planar_run() -> tuple[pr.RobotModel, SimulationResult, dict]:
    robot = load_arm("planar")
    surface = pr.LinearSurface(np.diag([PLANAR_GAIN, PLANAR_GAIN]))
    ctrl = pr.PBSMCController(robot, pr.PlanarCircleTrajectory(), surface, pr.NormPotential(2.0, 1.3, 2.0))
    q_d0, qd_d0, _ = ctrl.trajectory(0.0)
    result = simulate(ctrl, 0.5, q0=q_d0 + 0.01, v0=qd_d0)
    assert result.status == "ok"
    return robot, result, run_summary(robot, result, controller=ctrl)


def _printed(lines: list[str], prefix: str) -> list[float]:
    """The numbers of the ``[...]`` after ``prefix`` (comma- or space-separated, as numpy printed them)."""
    line = next(line for line in lines if line.startswith(prefix))
    inside = line[len(prefix) :].split("[", 1)[1].split("]", 1)[0]
    return [float(x) for x in re.split(r"[,\s]+", inside.strip())]


@pytest.mark.parametrize(
    ("prefix", "key"),
    [
        ("joint RMSE [rad]:", "joint_rmse_rad"),
        ("sigma reaching time [s]:", "reaching_time_s"),
        ("chattering index [N m/s]:", "chattering_index_Nm_per_s"),
        ("peak torque [N m]:", "peak_torque_Nm"),
        ("effort limit [N m]:", "effort_limit_Nm"),
        ("peak torque rate [N m/s]:", "peak_torque_rate_Nm_per_s"),
    ],
)
def test_every_printed_number_is_the_metric_to_three_significant_digits(
    planar_run: tuple[pr.RobotModel, SimulationResult, dict], prefix: str, key: str
) -> None:
    _, _, summary = planar_run
    printed = _printed(summary["lines"], prefix)
    expected = [math.inf if x is None else x for x in summary[key]]
    assert len(printed) == len(expected)
    for shown, value in zip(printed, expected, strict=True):
        assert (shown == 0.0) == (value == 0.0), (prefix, printed, expected)
        assert math.isclose(shown, value, rel_tol=5e-3), (prefix, printed, expected)


def test_the_summary_of_a_small_error_run_shows_it(planar_run: tuple[pr.RobotModel, SimulationResult, dict]) -> None:
    _, result, summary = planar_run
    lines = summary["lines"]
    assert 1e-4 < max(result.metrics.tracking_rmse) < 5e-4  # the values numpy printed as [0. 0.]
    assert not any("0. " in line or "0.]" in line for line in lines), lines
    ee = next(line for line in lines if line.startswith("end-effector error"))
    assert ee == (
        f"end-effector error after {format_number(result.metrics.settling_time)} s: RMS "
        f"{format_number(summary['ee_error_rms_mm'])} mm, max {format_number(summary['ee_error_max_mm'])} mm"
    )
    assert all(line in lines for line in reaching_lines(result))  # the reaching time and its definition


def _with_reaching(result: SimulationResult, times: list[float], sigma_tolerance: float = math.nan) -> SimulationResult:
    m = dataclasses.replace(result.metrics, reaching_time=np.array(times), sigma_tolerance=sigma_tolerance)
    return dataclasses.replace(result, metrics=m)


def test_reaching_time_special_values_in_words(planar_run: tuple[pr.RobotModel, SimulationResult, dict]) -> None:
    _, result, _ = planar_run
    duration = result.metrics.duration
    head, definition = reaching_lines(_with_reaching(result, [math.inf, 0.0]))
    assert head.startswith("sigma reaching time [s]: [inf, 0]  (")
    assert "inf: not reached, |sigma_i| did not stay within the band to the end of the run" in head
    assert "0: within the band at every sample, from t = 0 on" in head
    assert definition.startswith("  reaching time = the first t from which |sigma_i| <= 2 dt")
    head, _ = reaching_lines(_with_reaching(result, [0.25, duration]))
    assert head == (
        f"sigma reaching time [s]: [0.25, {format_number(duration)}]  "
        f"({format_number(duration)}: only the last sample is within it, not a settled reach)"
    )
    head, definition = reaching_lines(_with_reaching(result, [0.25, 0.1], sigma_tolerance=1e-3))
    assert head == "sigma reaching time [s]: [0.25, 0.1]"
    assert (
        definition
        == "  reaching time = the first t from which |sigma_i| <= eps = 0.001 (sigma_tolerance) to the end of the run"
    )
    no_beta = dataclasses.replace(_with_reaching(result, [0.25, 0.1]), sigma_step=np.full_like(result.sigma, np.nan))
    assert "sampled step |sigma_i(t_k) - sigma_i(t_k-1)|" in reaching_lines(no_beta)[1]
