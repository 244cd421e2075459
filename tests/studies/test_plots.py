"""torques.png: the effort limit on every joint's panel and in the legend."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies.defaults import default_joint_trajectory
from pbsmc_apps.studies.plots import LIMIT_LABEL, LIMIT_TO_SCALE, plot_torques, torques_figure
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.simulator import simulate

PANDA_GAINS = np.diag([3.48867, 6.87993, 3.06554, 3.10266, 1.18864, 2.0626, 0.475192])
"""The surface gains (symmetric factor) of ``pbsmc simulate --robot panda``'s gain search."""


@pytest.fixture(scope="module")
def panda_run() -> tuple[list[str], np.ndarray, SimulationResult]:
    robot = load_arm("panda")
    trajectory, _ = default_joint_trajectory(robot)
    ctrl = pr.PBSMCController(robot, trajectory, pr.LinearSurface(PANDA_GAINS), pr.NormPotential(2.0, 1.3, 2.0),
                              factor="symmetric")  # fmt: skip
    result = simulate(ctrl, 0.3, q0=trajectory(0.0)[0])
    assert result.status == "ok"
    return list(robot.joint_names), np.asarray(robot.effort_limit), result


def _limit_artists(ax: Any) -> list[Any]:
    return [a for a in ax.get_children() if a.get_gid() == LIMIT_LABEL]


def test_every_joint_panel_shows_its_effort_limit(panda_run: tuple[list[str], np.ndarray, SimulationResult]) -> None:
    names, limits, result = panda_run
    fig = torques_figure(result, limits, names)
    panels = [ax for ax in fig.axes if ax.axison]
    assert [ax.get_title() for ax in panels] == names
    peaks = np.max(np.abs(result.tau), axis=0)
    drawn = set()
    for ax, limit, peak in zip(panels, limits, peaks, strict=True):
        artists = _limit_artists(ax)
        assert artists, ax.get_title()
        kind = type(artists[0]).__name__
        drawn.add(kind)
        if limit <= LIMIT_TO_SCALE * peak:  # to scale: +-limit lines, both them and the torque in view
            assert sorted(a.get_ydata()[0] for a in artists) == [-limit, limit]
            low, high = ax.get_ylim()
            assert low < -max(limit, peak) and high > max(limit, peak)
        else:  # far above the torque: written on the panel, the torque keeps its scale
            (note,) = artists
            assert f"{limit:g} N m" in note.get_text() and "off scale" in note.get_text()
            assert ax.get_ylim()[1] < limit
    assert drawn == {"Line2D", "Text"}  # the Panda's torques are near some limits and far from others
    (legend,) = fig.legends
    assert LIMIT_LABEL in [text.get_text() for text in legend.get_texts()]


def test_a_joint_without_a_limit_says_so(
    panda_run: tuple[list[str], np.ndarray, SimulationResult], tmp_path: Path
) -> None:
    names, limits, result = panda_run
    limits = limits.copy()
    limits[0] = math.inf
    fig = torques_figure(result, limits, names)
    (note,) = _limit_artists(fig.axes[0])
    assert note.get_text() == "no effort limit"
    path = plot_torques(result, tmp_path / "torques.png", limits, names, "panda: torques")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_zero_torque_panel_still_shows_its_limit(panda_run: tuple[list[str], np.ndarray, SimulationResult]) -> None:
    names, limits, result = panda_run
    tau = result.tau.copy()
    tau[:, 0] = 0.0
    fig = torques_figure(dataclasses.replace(result, tau=tau), limits, names)
    (note,) = _limit_artists(fig.axes[0])
    assert note.get_text() == f"effort limit \u00b1{limits[0]:g} N m (tau = 0, off scale)"
