"""The feasibility tools' budgets and goal (feasibility/budget.py, goal.py): checked values that reach the tools."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pbsmc_robot.bundled import PAPER_GAINS, planar_arm
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.feasibility.budget import CheckBudget, SearchBudget
from pbsmc_robot.feasibility.check import check_surface
from pbsmc_robot.feasibility.goal import GainGoal
from pbsmc_robot.feasibility.search import search_gains
from pbsmc_robot.surfaces import LinearSurface


def test_the_check_budget_is_what_the_check_spends() -> None:
    """Without refinement or certificate, twice the budget's Sobol samples is that many more states; the seed moves them."""
    robot = planar_arm()
    surface = LinearSurface(PAPER_GAINS)
    first = check_surface(robot, surface, certify=False, budget=CheckBudget(n_samples=512, n_refine=0, seed=1))
    again = check_surface(robot, surface, certify=False, budget=CheckBudget(n_samples=512, n_refine=0, seed=1))
    other = check_surface(robot, surface, certify=False, budget=CheckBudget(n_samples=512, n_refine=0, seed=2))
    double = check_surface(robot, surface, certify=False, budget=CheckBudget(n_samples=1024, n_refine=0, seed=1))
    assert double.n_evaluated - first.n_evaluated == 512 and other.n_evaluated == first.n_evaluated
    np.testing.assert_array_equal(first.worst_q, again.worst_q)
    assert not np.array_equal(first.worst_q, other.worst_q)
    rounded = check_surface(robot, surface, certify=False, budget=CheckBudget(n_samples=300, n_refine=0))
    assert rounded.n_evaluated == first.n_evaluated  # rounded up to a power of two
    # each result carries the budget it ran with, as given (300, not the 512 it rounded to)
    assert first.budget == CheckBudget(n_samples=512, n_refine=0, seed=1)
    assert other.budget == CheckBudget(n_samples=512, n_refine=0, seed=2)
    assert rounded.budget == CheckBudget(n_samples=300, n_refine=0)


@pytest.mark.parametrize(
    ("kind", "options", "match"),
    [
        (CheckBudget, {"n_samples": 0}, "n_samples must be a positive integer"),
        (CheckBudget, {"n_refine": -1}, "n_refine must be a non-negative integer"),
        (CheckBudget, {"max_boxes": 0}, "max_boxes must be a positive integer"),
        (CheckBudget, {"time_budget": 0.0}, "time_budget must be a positive number"),
        (CheckBudget, {"certificate_rtol": 0.0}, "certificate_rtol must be a positive number"),
        (SearchBudget, {"n_check": 2.5}, "n_check must be a positive integer"),
        (SearchBudget, {"exchange_rounds": -1}, "exchange_rounds must be a non-negative integer"),
        (SearchBudget, {"time_budget": float("inf")}, "time_budget must be a positive number"),
        (GainGoal, {"objective": "speed"}, "objective must be one of"),
        (GainGoal, {"step_ratio": 0.0}, "step_ratio must be a positive number"),
        (GainGoal, {"required_margin": -1.0}, "required_margin must be a positive number"),
    ],
)
def test_a_bad_value_is_refused_when_the_record_is_built(kind: type, options: dict[str, Any], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        kind(**options)


def test_the_tools_take_only_their_records() -> None:
    robot = planar_arm()
    with pytest.raises(ParameterError, match="budget must be a CheckBudget"):
        check_surface(robot, LinearSurface(PAPER_GAINS), budget=SearchBudget())  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="budget must be a SearchBudget"):
        search_gains(robot, budget=CheckBudget())  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="goal must be a GainGoal"):
        search_gains(robot, goal="rate")  # type: ignore[arg-type]
