"""Sensible defaults for a new arm: a joint trajectory inside the limits, gains from the checker.

Used by ``pbsmc simulate``, the example scripts and the comparison campaign, so that every
default gain in the library comes from :func:`pbsmc_robot.feasibility.search.search_gains` over
the region the arm will actually visit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import SinusoidTrajectory

DEFAULT_TORQUE_RATE_LIMIT = 1000.0
"""N m/s per joint: the torque-rate limit ``pbsmc simulate`` checks by default, on every arm.

Franka Emika's documented limit of the commanded torque's rate on each Panda joint
(1000 N m/s; its controller rejects faster commands). A URDF carries no torque-rate limit, so
this one value stands for every arm unless ``--torque-rate-limit N`` (or ``none``) is given."""

DEFAULT_TORQUE_RATE_SOURCE = "default: Franka's documented per-joint limit, used for every arm"
"""Where :data:`DEFAULT_TORQUE_RATE_LIMIT` comes from, in words (the command's output and metrics.json)."""

MARGIN = 0.2
"""Extra tangent margin (rad or m) around a trajectory's box when gains are checked."""


@dataclass(frozen=True)
class JointBox:
    """A box in tangent coordinates around the neutral configuration, ``(nv,)`` each, rad or m."""

    lower: np.ndarray
    upper: np.ndarray

    def widened(self, robot: RobotModel, margin: float = MARGIN) -> tuple[np.ndarray, np.ndarray]:
        """The box grown by ``margin``, clipped to the joint limits, as ``(lower, upper)``."""
        lo, hi = robot.tangent_bounds()
        return np.maximum(self.lower - margin, lo), np.minimum(self.upper + margin, hi)


RAMP = 1.0
"""Start-up of the default trajectory, s: it starts at rest with zero acceleration."""


def default_joint_trajectory(
    robot: RobotModel, amplitude: float = 0.3, period: float = 4.0, fraction: float = 0.25, ramp: float = RAMP
) -> tuple[SinusoidTrajectory, JointBox]:
    """Joint sinusoids about the middle of the joint range, inside the limits, started at rest.

    Each joint moves by ``min(amplitude, fraction * range / 2)`` about the centre of its
    range (continuous joints: about zero), with periods spread around ``period`` so the
    joints do not move in lock-step. Over the first ``ramp`` seconds the motion rises from
    rest (zero velocity and acceleration at t = 0), so an arm started at rest on
    ``trajectory(0)`` has no initial error to absorb.

    Returns:
        The trajectory and the tangent box it spans.
    """
    if not (amplitude > 0 and period > 0 and 0 < fraction <= 1):
        raise ParameterError("amplitude, period must be positive and 0 < fraction <= 1")
    lo, hi = robot.tangent_bounds()
    center = 0.5 * (lo + hi)
    amp = np.minimum(amplitude, fraction * (hi - lo) / 2)
    omega = 2 * np.pi / period * np.linspace(0.8, 1.2, robot.nv)
    q_center = robot.integrate(robot.neutral(), center)
    trajectory = SinusoidTrajectory(q_center, amp, omega, 0.0, robot=robot, ramp=ramp)
    return trajectory, JointBox(center - amp, center + amp)


def default_gains(
    robot: RobotModel,
    box: JointBox | None = None,
    *,
    factor: str | None = None,
    control_rate: float = 1000.0,
    time_budget: float | None = None,
    seed: int = 0,
    n_samples: int | None = None,
    n_check: int | None = None,
    exchange_rounds: int | None = None,
):
    """Surface gains from :func:`pbsmc_robot.feasibility.search.search_gains` over ``box`` (widened).

    The same policy as ``search_gains(robot)``
    (:data:`~pbsmc_robot.feasibility.search.DEFAULT_POLICY`), over the region the arm will visit.
    Deterministic for a given seed unless ``time_budget`` (s) stops it (then said in the verdict).
    ``n_samples``, ``n_check`` and ``exchange_rounds``: ``search_gains``' sample budgets (None: its
    defaults, which the gain cache's key records); smaller ones give a quicker, coarser search.

    Returns:
        The :class:`~pbsmc_robot.feasibility.search_result.GainSearchResult` (``K``, ``factor``, margin, surface
        modes, and how it was established). Check ``feasible`` before use.
    """
    from pbsmc_robot.feasibility.budget import SearchBudget
    from pbsmc_robot.feasibility.search import search_gains

    region = None if box is None else box.widened(robot)
    given = {"n_samples": n_samples, "n_check": n_check, "exchange_rounds": exchange_rounds}
    sizes: dict[str, Any] = {name: value for name, value in given.items() if value is not None}
    budget = SearchBudget(time_budget=time_budget, seed=seed, **sizes)
    return search_gains(robot, factor=factor, control_rate=control_rate, region=region, budget=budget)
