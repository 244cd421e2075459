"""The faults of a real control loop in simulate: checked against the samples a recording controller got."""

from __future__ import annotations

import math
import pickle
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.studies import campaign
from pbsmc_apps.studies.campaign.report import real_loop_section
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.simulation.faults import (
    REAL_LOOP_DROPOUT_CYCLES,
    REAL_LOOP_JITTER,
    REAL_LOOP_MISSED_CYCLE_EVERY,
    REAL_LOOP_SPIKE,
    LoopFaults,
    real_loop_faults,
)
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.simulator import simulate

DT = 1e-3
Q_REF = np.array([0.4, -0.3])


class Recording:
    """A PD about Q_REF (time-invariant) that stores every (q, x, t) it is called with.

    It has no ``trajectory``, so the result's q_d is nan and only the mechanism is tested.
    """

    def __init__(self, fail: tuple[float, float] | None = None) -> None:
        self.robot = load_arm("planar")
        self.period = 1e-3
        self.calls: list[tuple[np.ndarray, np.ndarray, float]] = []
        self.fail = fail

    def _tau(self, q: np.ndarray, x: np.ndarray, t: float) -> np.ndarray:
        self.calls.append((np.array(q), np.array(x), float(t)))
        if self.fail is not None and self.fail[0] <= t <= self.fail[1]:
            raise ParameterError(f"refused at t = {t:.4f}")
        return 30.0 * (Q_REF - q) - 8.0 * x

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self._tau(q, p, t)

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return self._tau(q, v, t)

    @property
    def times(self) -> np.ndarray:
        return np.array([c[2] for c in self.calls])


class HeldByHand(Recording):
    """The same PD called at every step, returning its previous torque at the given steps."""

    def __init__(self, held: set[int]) -> None:
        super().__init__()
        self.held = held
        self.last = np.zeros(2)

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        k = int(round(t / DT))
        if k not in self.held:
            self.last = self._tau(q, v, t)
        return self.last.copy()


def run(
    controller: Recording, duration: float = 0.1, faults: object = None, on_error: str = "stop"
) -> SimulationResult:
    measurement = Measurement(feedback="velocity", faults=faults)  # type: ignore[arg-type]
    return simulate(controller, duration, q0=np.zeros(2), measurement=measurement, on_error=on_error)


# ------------------------------------------------------------------------ clock
def test_jittered_times_stay_in_the_band_are_seeded_and_leave_the_plant_sampling_alone() -> None:
    exact, jittered = Recording(), Recording()
    reference = run(exact)
    res = run(jittered, faults=LoopFaults(clock_jitter=0.1, seed=4))
    k = np.arange(res.t.size)
    u = jittered.times - k * DT
    assert np.all(np.abs(u) <= 0.1 * DT) and np.ptp(u) > 0.15 * DT  # fills the band, within it
    assert np.all(np.diff(jittered.times) > 0.0)
    np.testing.assert_array_equal(res.t, k * DT)  # the plant is sampled at k h
    # The PD ignores t: the same torques and states as the perfect loop, bit for bit.
    np.testing.assert_array_equal(res.q, reference.q)
    np.testing.assert_array_equal(res.tau, reference.tau)
    again, other = Recording(), Recording()
    run(again, faults=LoopFaults(clock_jitter=0.1, seed=4))
    run(other, faults=LoopFaults(clock_jitter=0.1, seed=5))
    np.testing.assert_array_equal(again.times, jittered.times)
    assert not np.array_equal(other.times, jittered.times)
    assert res.faults == LoopFaults(clock_jitter=0.1, seed=4) and res.summary()["faults"]["clock_jitter"] == 0.1


def test_the_offset_is_on_every_timestamp_and_the_wrapped_trajectory_is_tracked_in_real_time() -> None:
    offset = 1.7e9
    rec = Recording()
    run(rec, faults=LoopFaults(clock_offset=offset))
    np.testing.assert_allclose(rec.times - offset, np.arange(rec.times.size) * DT, rtol=0, atol=5e-7)
    # A controller with a trajectory: wrapped as traj(t - offset), it tracks the same motion.
    robot = load_arm("planar")
    traj = pr.PlanarCircleTrajectory()

    class PD:
        def __init__(self, trajectory) -> None:
            self.period = 1e-3
            self.robot = robot
            self.trajectory = trajectory

        def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
            q_d, v_d, _ = self.trajectory(t)
            return 400.0 * (q_d - q) + 40.0 * (v_d - v)

        compute = compute_from_velocity

    q0 = traj(0.0)[0]
    plain = simulate(PD(traj), 0.2, q0=q0, measurement=Measurement(feedback="velocity"))
    shifted = simulate(PD(lambda t: traj(t - offset)), 0.2, q0=q0, measurement=Measurement(feedback="velocity", faults=LoopFaults(clock_offset=offset)))  # fmt: skip
    # q_d is the trajectory at the true times (plus the offset): traj(k h) up to the clock's rounding.
    np.testing.assert_allclose(shifted.q_d, plain.q_d, atol=1e-6)
    np.testing.assert_allclose(shifted.q, plain.q, atol=1e-5)


# ------------------------------------------------------------------ missed cycles
def test_a_missed_cycle_holds_the_previous_torque_for_two_periods() -> None:
    every = 7
    rec = Recording()
    res = run(rec, faults=LoopFaults(missed_cycle_every=every))
    n = res.t.size
    skipped = [k for k in range(n) if (k + 1) % every == 0]
    called = np.rint(rec.times / DT).astype(int)
    assert sorted(set(range(n)) - set(called.tolist())) == skipped and called.size == n - len(skipped)
    for k in skipped:
        np.testing.assert_array_equal(res.tau[k], res.tau[k - 1])
        np.testing.assert_array_equal(res.tau_command[k], res.tau_command[k - 1])
    # The plant under those torques: a perfect-loop run whose controller holds them by hand.
    by_hand = run(HeldByHand(set(skipped)))
    np.testing.assert_array_equal(res.tau, by_hand.tau)
    np.testing.assert_allclose(res.q, by_hand.q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(res.v, by_hand.v, rtol=0, atol=1e-14)
    assert res.controller_errors == 0 and res.status == "ok"


# ----------------------------------------------------------------------- dropouts
def test_a_dropout_repeats_the_sample_before_while_time_advances() -> None:
    rec = Recording()
    res = run(rec, faults=LoopFaults(dropouts=[(0.05, 5)]))
    assert len(rec.calls) == res.t.size
    for k in range(45, 60):
        q, v, t = rec.calls[k]
        source = 49 if 50 <= k < 55 else k
        np.testing.assert_array_equal(q, res.q[source])
        np.testing.assert_array_equal(v, res.v[source])
        assert t == pytest.approx(k * DT, abs=1e-15)
    assert not np.array_equal(res.q[49], res.q[54])  # the arm moved on meanwhile


def test_a_velocity_spike_is_in_one_sample_only() -> None:
    rec = Recording()
    res = run(rec, faults=LoopFaults(velocity_spikes=[(0.03, 1, 100.0)]))
    given = np.array([c[1] for c in rec.calls])
    differs = np.flatnonzero(np.any(given != res.v, axis=1))
    assert differs.tolist() == [30]
    np.testing.assert_allclose(given[30] - res.v[30], [0.0, 100.0], rtol=0, atol=1e-12)
    # With momentum feedback the spike goes through the plant's inertia: p + M(q) dv.
    robot = load_arm("planar")
    rec_p = Recording()
    res_p = simulate(
        rec_p, 0.1, q0=np.zeros(2), measurement=Measurement(faults=LoopFaults(velocity_spikes=[(0.03, 1, 100.0)]))
    )
    spike = rec_p.calls[30][1] - res_p.p[30]
    np.testing.assert_allclose(spike, robot.inertia(res_p.q[30]) @ np.array([0.0, 100.0]), rtol=1e-12)
    np.testing.assert_array_equal(rec_p.calls[31][1], res_p.p[31])


# ------------------------------------------------------------- controller errors
def test_hold_keeps_the_previous_torque_through_a_controller_error_and_counts_it() -> None:
    window = (0.0195, 0.0225)  # steps 20, 21 and 22
    stop = run(Recording(fail=window))
    assert stop.status == "controller_error" and stop.t.size == 20 and stop.controller_errors == 0
    held = run(Recording(fail=window), on_error="hold")
    assert held.status == "ok" and held.t.size == 101 and held.controller_errors == 3
    assert held.first_controller_error.startswith("t = 0.02 s: refused at t = 0.0200")
    assert held.summary()["controller_errors"] == 3  # the record the message words
    for k in (20, 21, 22):
        np.testing.assert_array_equal(held.tau[k], held.tau[19])
    assert not np.array_equal(held.tau[23], held.tau[19])
    assert held.verdict is not None and held.verdict.finding("completion").passed  # type: ignore[union-attr]
    # An error at the first step is raised whatever the policy.
    with pytest.raises(ParameterError, match="refused"):
        run(Recording(fail=(0.0, 0.0)), on_error="hold")


# --------------------------------------------------------------------- the checks
def test_no_fault_is_the_perfect_loop_and_bad_faults_are_refused() -> None:
    plain, empty = run(Recording()), run(Recording(), faults=LoopFaults(seed=9))
    np.testing.assert_array_equal(plain.q, empty.q)
    assert empty.faults is None and LoopFaults().is_none
    cases: list[tuple[dict[str, Any], str]] = [
        ({"clock_jitter": 0.5}, "clock_jitter must be in"),
        ({"clock_jitter": -0.1}, "clock_jitter must be in"),
        ({"clock_offset": math.inf}, "clock_offset must be"),
        ({"missed_cycle_every": 1}, "missed_cycle_every must be 0"),
        ({"missed_cycle_every": 2.5}, "missed_cycle_every must be"),
        ({"dropouts": [(0.0, 3)]}, "must start after t = 0"),
        ({"dropouts": [(0.1, 0)]}, "at least 1 control period"),
        ({"dropouts": [0.1]}, "sequence of"),
        ({"velocity_spikes": [(0.1, -1, 3.0)]}, "velocity index"),
        ({"velocity_spikes": [(0.1, 0)]}, "tuple"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ParameterError, match=message):
            LoopFaults(**kwargs)
    with pytest.raises(ParameterError, match="joint 2, but the arm has 2 joints"):
        run(Recording(), faults=LoopFaults(velocity_spikes=[(0.01, 2, 1.0)]))
    with pytest.raises(ParameterError, match="after the last control instant"):
        run(Recording(), faults=LoopFaults(dropouts=[(0.2, 1)]))
    with pytest.raises(ParameterError, match="on_error"):
        run(Recording(), on_error="ignore")
    with pytest.raises(ParameterError, match="LoopFaults"):
        run(Recording(), faults="real")


def test_the_real_loop_preset_and_its_schedule() -> None:
    faults = real_loop_faults(4.0, spike_joint=1)
    assert faults.clock_jitter == REAL_LOOP_JITTER == 0.1 and faults.missed_cycle_every == REAL_LOOP_MISSED_CYCLE_EVERY
    assert faults.dropouts == ((1.6, REAL_LOOP_DROPOUT_CYCLES),)
    assert faults.velocity_spikes == ((pytest.approx(2.8), 1, REAL_LOOP_SPIKE),)
    assert pickle.loads(pickle.dumps(faults)) == faults and hash(faults) == hash(replace(faults))
    plan = faults.schedule(4001, DT, 2)
    assert plan.skipped_count == 20 and plan.skipped[199] and not plan.skipped[200]
    assert np.flatnonzero(plan.stale).tolist() == [1600, 1601, 1602, 1603, 1604]
    assert list(plan.spikes) == [2800] and plan.spikes[2800].tolist() == [0.0, 100.0]
    with pytest.raises(ParameterError, match="duration"):
        real_loop_faults(0.0)


# ----------------------------------------------------------------------- campaign
def test_the_real_loop_scenario_runs_on_the_planar_arm_and_reports() -> None:
    setup = campaign.default_setup(load_arm("planar"), duration=1.0)
    scenario = campaign.REAL_LOOP_SCENARIO
    assert scenario in campaign.FULL_SCENARIOS and scenario in campaign.QUICK_SCENARIOS
    options = scenario.simulation_options(setup)
    assert options == {"faults": real_loop_faults(1.0), "on_controller_error": "hold"}
    factory = campaign.controller_specs()["PD + gravity"]
    exact = campaign.run_one(setup, "PD + gravity", factory, campaign.Scenario("exact"))
    real = campaign.run_one(setup, "PD + gravity", factory, scenario)
    assert exact.status == real.status == "ok" and real.scenario == "real loop"
    assert math.isfinite(real.rmse) and real.rmse != exact.rmse and real.controller_errors in (0, 1)
    # The spike of 100 rad/s through Kd reaches the torque (unless an input guard refused it and the
    # torque was held): its rate is far above the exact loop's.
    assert real.controller_errors == 1 or real.torque_rate_peak > 10 * exact.torque_rate_peak
    assert pickle.loads(pickle.dumps(scenario)) == scenario
    lines = real_loop_section(campaign.CampaignResult((exact, real), setup))
    assert lines[0] == "## A real control loop"
    row = next(line for line in lines if line.startswith("| PD + gravity |"))
    assert row.endswith(f"| {real.controller_errors} |") and f"{real.torque_rate_peak:.3g}" in row
    assert [c.strip() for c in row.split("|")[2:4]] == [f"{exact.rmse:.3g}", f"{real.rmse:.3g}"]
    assert real_loop_section(campaign.CampaignResult((exact,), setup)) == []
