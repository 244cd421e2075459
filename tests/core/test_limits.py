"""The limits package's small objects against independent routes, and the computed-torque expression.

* :meth:`TorqueLimits.clamp` (the one rule, ``kernels.limits.clamp_torque``) against the box
  written with numpy: ``[max(-cap, ref - step), min(cap, ref + step)]``, and where it is empty
  the reference clipped to the torque box.
* :class:`Limits`: its checks, and that each controller resolves it the same way.
* :class:`StaleHold`: the stale test's four conditions one at a time.
* :func:`computed_torque` against Pinocchio's RNEA (inverse dynamics) plus the URDF damping;
  :func:`momentum_balance` against a finite difference of p = M(q) v along the free motion.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_robot.controllers.computed_torque import computed_torque
from pbsmc_robot.controllers.pd_gravity import PDGravityController
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.kernels.status import STATUS_LIMITED
from pbsmc_robot.limits.bundle import Limits, as_limits
from pbsmc_robot.limits.guard import InputGuard
from pbsmc_robot.limits.stale import StaleHold
from pbsmc_robot.limits.torque import TorqueLimits
from pbsmc_robot.observers.balance import momentum_balance


def _numpy_rule(tau, reference, cap, rate, dt):
    lo = np.maximum(-cap, reference - rate * dt)
    hi = np.minimum(cap, reference + rate * dt)
    empty = lo > hi
    lo = np.where(empty, np.clip(reference, -cap, cap), lo)
    hi = np.where(empty, lo, hi)
    return np.minimum(np.maximum(tau, lo), hi)


@pytest.mark.parametrize(("torque", "rate"), [(True, True), (True, False), (False, True), (False, False)])
def test_clamp_is_the_box_of_both_limits(torque: bool, rate: bool, rng: np.random.Generator) -> None:
    nv = 6
    for _ in range(200):
        cap = rng.uniform(0.5, 5.0, nv)
        speed = rng.uniform(10.0, 500.0, nv)
        limits = TorqueLimits(cap if torque else None, speed if rate else None, nv)
        reference = rng.uniform(-8.0, 8.0, nv)  # some beyond the torque box
        tau = rng.uniform(-8.0, 8.0, nv)
        dt = float(rng.uniform(1e-4, 3e-3))
        expected = _numpy_rule(tau, reference, cap if torque else np.inf, speed if rate else np.inf, dt)
        out, delta = tau.copy(), np.zeros(nv)
        status = limits.clamp(out, reference, dt, delta)
        np.testing.assert_array_equal(out, expected)
        np.testing.assert_array_equal(delta, expected - tau)
        assert status == (STATUS_LIMITED if np.any(expected != tau) else 0)
    assert limits.torque_limited == torque and limits.rate_limited == rate and limits.active == (torque or rate)


def test_torque_limits_resolve_scalars_and_refuse_bad_values() -> None:
    limits = TorqueLimits(2.0, [10.0, np.inf], 2)
    np.testing.assert_array_equal(limits.torque, [2.0, 2.0])
    np.testing.assert_array_equal(limits.rate_max, [10.0, np.inf])
    np.testing.assert_array_equal(TorqueLimits(None, None, 3).torque_max, np.full(3, np.inf))
    for torque, rate in ((-1.0, None), (None, 0.0), ([1.0, np.nan], None), (np.ones(3), None)):
        with pytest.raises(ParameterError):
            TorqueLimits(torque, rate, 2)


def test_limits_checks_and_resolves_its_parts() -> None:
    assert Limits().input_guard == InputGuard() and Limits().hold_stale
    assert Limits(guard="warn").input_guard == InputGuard(policy="warn")
    guard = InputGuard(policy="off", velocity_factor=3.0)
    assert Limits(guard=guard).input_guard is guard
    assert isinstance(as_limits(None), Limits)
    given = Limits(rate=5.0)
    assert as_limits(given) is given
    for bad in (
        lambda: Limits(guard="ignore"),
        lambda: Limits(guard=3),  # type: ignore[arg-type]
        lambda: Limits(torque=np.ones((2, 2))),
        lambda: Limits(hold_stale="yes"),  # type: ignore[arg-type]
        lambda: as_limits({"torque": 1.0}),  # type: ignore[arg-type]
        lambda: Limits(torque=[1.0, 2.0, 3.0]).torque_limits(2),
    ):
        with pytest.raises(ParameterError):
            bad()


def test_every_controller_reads_the_same_limits() -> None:
    """The compiled law's workspace and a numpy law hold the same resolved arrays."""
    robot = load_arm("planar")
    traj = pr.ConstantTrajectory(np.array([0.3, 0.5]))
    limits = Limits(torque=[3.0, 2.0], rate=50.0, guard="warn", hold_stale=False)
    law = pr.PBSMCController(robot, traj, pr.LinearSurface(np.eye(2)), pr.NormPotential(1.0, 1.0, 2.0), limits=limits)
    baseline = PDGravityController(robot, traj, 10.0, 1.0, limits=limits)
    for ctrl in (law, baseline):
        np.testing.assert_array_equal(ctrl.torque_limit, [3.0, 2.0])
        np.testing.assert_array_equal(ctrl.torque_rate_limit, [50.0, 50.0])
        assert ctrl.input_guard.policy == "warn" and ctrl.limits is limits
    np.testing.assert_array_equal(law._ws.torque_max, [3.0, 2.0])
    np.testing.assert_array_equal(law._ws.torque_rate_max, [50.0, 50.0])
    assert "limits=Limits(torque=[3.0, 2.0], rate=50.0" in repr(law)


def test_the_stale_test_needs_all_four_conditions() -> None:
    stale = StaleHold(True, 2)
    moving = (np.array([0.1, 0.0]).tobytes(), np.array([0.2, 0.3]).tobytes())
    assert not stale.is_stale(moving, 1.0, 0.5)  # nothing recorded yet
    stale.record(moving)
    assert stale.moving and stale.is_stale(moving, 1.0, 0.5)
    assert not stale.is_stale(moving, 0.5, 0.5)  # not later than the last command
    assert not stale.is_stale(moving, 1.0, None)  # no command yet
    other = (np.array([0.1, 1e-12]).tobytes(), moving[1])
    assert not stale.is_stale(other, 1.0, 0.5)  # a different sample
    rest = (np.zeros(2).tobytes(), moving[1])
    stale.record(rest)
    assert not stale.moving and not stale.is_stale(rest, 1.0, 0.5)  # at rest a repeat is expected
    stale.record(moving)
    stale.reset()
    assert not stale.is_stale(moving, 1.0, 0.5)
    assert not StaleHold(False, 2).is_stale(moving, 1.0, 0.5)
    assert stale.values(2, 2)[0] == (0.0, False)  # after the reset: no sample
    copy = StaleHold(True, 2)
    copy.record(moving)
    (has, _), (sample, _), (flag, _) = copy.values(2, 2)
    restored = StaleHold(True, 2)
    restored.restore(has, sample, flag, 2)
    assert restored.last == moving and restored.moving


@pytest.mark.parametrize("arm", ["planar", "ur5"])
def test_computed_torque_is_pinocchio_inverse_dynamics(arm: str, rng: np.random.Generator) -> None:
    robot = load_arm(arm)
    data = robot.model.createData()
    for _ in range(5):
        q = robot.random_configuration(rng)
        v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        pin.crba(robot.model, data, q)
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        coriolis = pin.computeCoriolisMatrix(robot.model, data, q, v).copy()
        gravity = pin.computeGeneralizedGravity(robot.model, data, q).copy()
        tau = computed_torque(mass, coriolis, gravity, robot.damping, v, a)
        expected = pin.rnea(robot.model, robot.model.createData(), q, v, a) + robot.damping * v
        np.testing.assert_allclose(tau, expected, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(expected).max()))


def test_momentum_balance_is_the_rate_of_p_along_the_free_motion(rng: np.random.Generator) -> None:
    """With tau = 0 and no external torque, p_dot = beta: central differences of p = M v along the plant."""
    robot = load_arm("ur5")
    data = robot.model.createData()
    q = robot.random_configuration(rng)
    v = rng.normal(size=robot.nv)
    eps = 1e-6

    def state(s: float) -> tuple[np.ndarray, np.ndarray]:
        a = pin.aba(robot.model, data, q, v, -robot.damping * v)  # the free arm's acceleration
        return robot.integrate(q, s * v), v + s * a

    def momentum(qs: np.ndarray, vs: np.ndarray) -> np.ndarray:
        pin.crba(robot.model, data, qs)
        return (np.triu(data.M) + np.triu(data.M, 1).T) @ vs

    rate = (momentum(*state(eps)) - momentum(*state(-eps))) / (2 * eps)
    coriolis = pin.computeCoriolisMatrix(robot.model, data, q, v).copy()
    gravity = pin.computeGeneralizedGravity(robot.model, data, q).copy()
    beta = momentum_balance(coriolis, v, gravity, robot.damping)
    np.testing.assert_allclose(beta, rate, rtol=1e-5, atol=1e-5 * np.abs(rate).max())
