"""The checker's unit-cube decoding: the region's own mapping, bit for bit, without its per-call set-up.

The local minimisers (SLSQP, Powell) call the checker's objective ~10^5 times per gain search;
each call decodes a unit-cube point to tangent coordinates. That decoding is set up once per
problem (sampled joints, bounds, the middle of the box), not rebuilt from the region at every call.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_arm

from pbsmc_robot import LinearSurface
from pbsmc_robot.feasibility.budget import CheckBudget
from pbsmc_robot.feasibility.check import _Problem, check_surface
from pbsmc_robot.feasibility.region import JointRegion, joint_region


def _region_with_a_fixed_joint():
    """The UR5 box with its second joint pinned (lower == upper: not sampled, at the middle)."""
    robot = load_arm("ur5")
    lo, hi = robot.tangent_bounds()
    lo, hi = np.maximum(lo, -1.0), np.minimum(hi, 1.0)
    lo[1] = hi[1] = 0.4
    return robot, joint_region(robot, (lo, hi))


def test_decode_is_the_regions_mapping_bit_for_bit(rng: np.random.Generator) -> None:
    robot, region = _region_with_a_fixed_joint()
    assert 0 < region.dim < robot.nv  # some joints sampled, not all
    problem = _Problem(robot, region, LinearSurface(np.eye(robot.nv)), "symmetric", None, None)
    for u in [np.zeros(region.dim), np.ones(region.dim), *rng.uniform(size=(50, region.dim))]:
        dq, q_err, eta_err = problem.decode(u)
        expected = region.tangent(region.from_unit(u))
        assert q_err is None and eta_err is None
        np.testing.assert_array_equal(dq, expected)  # the same floats, not just close
        assert dq[1] == 0.4  # the pinned joint at the middle of its (empty) range


def test_the_local_minimisation_does_not_rebuild_the_mapping(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fails when every objective evaluation goes through ``JointRegion.from_unit`` again (~15 us each)."""
    robot, region = _region_with_a_fixed_joint()
    calls = {"from_unit": 0}
    original = JointRegion.from_unit

    def counted(self: JointRegion, u: np.ndarray) -> np.ndarray:
        calls["from_unit"] += 1
        return original(self, u)

    monkeypatch.setattr(JointRegion, "from_unit", counted)
    result = check_surface(robot, LinearSurface(np.eye(robot.nv)), "cholesky", region, certify=False, budget=CheckBudget(n_samples=64, n_refine=2))  # fmt: skip
    assert result.n_evaluated > 500  # the minimisers did evaluate many points ...
    assert calls["from_unit"] <= 5, calls  # ... without the region's per-call set-up
