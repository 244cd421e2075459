"""``default_gains``' sample budgets reach the search; without them it is ``search_gains``' own default search."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import load_arm

import pbsmc_robot.feasibility.search
from pbsmc_apps.studies.defaults import default_gains, default_joint_trajectory
from pbsmc_robot.feasibility.budget import SearchBudget


def test_the_sample_budgets_reach_the_search() -> None:
    robot = load_arm("planar")
    _, box = default_joint_trajectory(robot)
    small = default_gains(robot, box, n_samples=256, n_check=1024, exchange_rounds=0)
    assert small.budget is not None and (small.budget.n_samples, small.budget.exchange_rounds) == (256, 0)
    check = small.feasibility.budget  # the backing check's budget
    assert check is not None and check.n_samples == small.budget.n_check == 1024 and check.seed == small.budget.seed + 1
    assert small.feasible and not small.stopped_by_time_limit


def test_without_budgets_the_search_keeps_its_own_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    """None keeps the budget's own defaults (SearchBudget's, which the gain cache's key records)."""
    calls: list[dict[str, Any]] = []

    def recorded(robot: Any, **kwargs: Any) -> str:
        calls.append(kwargs)
        return "searched"

    monkeypatch.setattr(pbsmc_robot.feasibility.search, "search_gains", recorded)
    robot = load_arm("planar")
    _, box = default_joint_trajectory(robot)
    assert default_gains(robot, box) == "searched"
    assert default_gains(robot, box, n_check=2048) == "searched"
    assert calls[0]["budget"] == SearchBudget()
    assert calls[1]["budget"] == SearchBudget(n_check=2048)
    assert calls[1]["budget"].n_samples == SearchBudget().n_samples
