"""The default pipeline on arms nobody tuned for (examples/arm_table.py, docs/bring-your-own-urdf.md).

Every robot example-robot-data ships is tried: those that load as fully-actuated fixed-base
serial arms with their grippers locked run the default pipeline (default trajectory started at
rest, ``defaults.default_gains``, the implicit law, 2 s at 1 kHz); the others are skipped with
the reason. The arm URDFs of PyBullet's data folder run too when ``pybullet`` is installed (a
test-only dependency). The largest joint error after 1 s must stay below 1e-2 rad and the
run's verdict must pass.
"""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

import pbsmc_robot as pr

TABLE = runpy.run_path(str(Path(__file__).resolve().parents[2] / "examples" / "arm_table.py"))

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
    except pr.UnsupportedModelError as exc:
        pytest.skip(f"not a fully-actuated fixed-base arm: {str(exc).splitlines()[0][:120]}")
    except pr.ModelError as exc:  # example-robot-data lists it but cannot load it here
        pytest.skip(f"example-robot-data cannot load it: {str(exc).splitlines()[0][:120]}")
    if not TABLE["serial_chain"](robot):
        pytest.skip(f"not a serial arm: its {robot.nv} joints branch")
    row = TABLE["run_arm"](robot)
    assert row.max_error < TABLE["ERROR_BOUND"], row.markdown()
    assert row.verdict not in ("diverged", "incomplete"), row.markdown()  # a limit exceeded is reported, not hidden
    # A slow surface mode (modes.SLOW_MODE_SPREAD, SLOW_TIME_CONSTANT) is in the gain search's verdict, with the
    # joint it mostly moves.
    if row.modes.slow:
        assert row.modes.slowest_joint in robot.joint_names
        assert row.modes.slow_reason in row.gains_verdict, row.gains_verdict
