"""The default pipeline on arms nobody tuned for (examples/arm_table.py, docs/bring-your-own-urdf.md).

Every robot example-robot-data ships is tried: those that load as fully-actuated fixed-base
serial arms with their grippers locked run the default pipeline (default trajectory started at
rest, ``defaults.default_gains``, the implicit law, 2 s at 1 kHz); the others are skipped with
the reason. The arm URDFs of PyBullet's data folder run too when ``pybullet`` is installed (a
test-only dependency). The largest joint error after 1 s must stay below 1e-2 rad and the
run's verdict must pass.

The gain search runs with the default policy at a fixed, smaller sample budget
(:data:`SEARCH_BUDGET`; bravo7_gripper: 25 s of CPU against 39 s at ``search_gains``' own
budget, kernel loading included): the budget only steers the gain's direction, K is scaled to
the same speed bound (5 % of the control rate) whatever it is, and the full-budget table of docs/bring-your-own-urdf.md tracks to 1.4e-4 rad or
better, 70x inside the bound (on the UR5 this budget gives surface modes 5.92 to 24.4 1/s, the
full one 5.94 to 24.3). A pipeline that stops tracking, or a search whose gains fail, still fails.
"""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

from pbsmc_robot.exceptions import ModelError, UnsupportedModelError

TABLE = runpy.run_path(str(Path(__file__).resolve().parents[2] / "examples" / "arm_table.py"))

SEARCH_BUDGET = {"n_samples": 1024, "n_check": 8192, "exchange_rounds": 1}
"""Sample budgets of the table's gain searches (``search_gains``' defaults: 4096, 32768, 5); module docstring."""

try:
    import pybullet_data  # noqa: F401

    PYBULLET = [pytest.param(name, id=name) for name in TABLE["PYBULLET_ARMS"]]
except ImportError:
    PYBULLET = [
        pytest.param(name, id=name, marks=pytest.mark.skip(reason="pybullet not installed (pip install '.[test]')"))
        for name in TABLE["PYBULLET_ARMS"]
    ]


@pytest.mark.slow
@pytest.mark.parametrize("name", [*TABLE["example_robot_data_arms"](), *PYBULLET])
def test_default_pipeline_tracks(name: str) -> None:
    try:
        robot = TABLE["load"](name)
    except UnsupportedModelError as exc:
        pytest.skip(f"not a fully-actuated fixed-base arm: {str(exc).splitlines()[0][:120]}")
    except ModelError as exc:  # example-robot-data lists it but cannot load it here
        pytest.skip(f"example-robot-data cannot load it: {str(exc).splitlines()[0][:120]}")
    if not TABLE["serial_chain"](robot):
        pytest.skip(f"not a serial arm: its {robot.nv} joints branch")
    row = TABLE["run_arm"](robot, search_budget=SEARCH_BUDGET)
    assert row.max_error < TABLE["ERROR_BOUND"], row.markdown()
    assert row.verdict not in ("diverged", "incomplete"), row.markdown()  # a limit exceeded is reported, not hidden
    # A slow surface mode (modes.SLOW_MODE_SPREAD, SLOW_TIME_CONSTANT) is in the gain search's verdict, with the
    # joint it mostly moves.
    if row.modes.slow:
        assert row.modes.slowest_joint in robot.joint_names
        assert row.modes.slow_reason in row.gains_verdict, row.gains_verdict
