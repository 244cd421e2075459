"""The fixed-rate control loop (pbsmc_robot.loop): scheduling, stale data, errors, watchdog, safe stop.

Faster than real time: a fake clock whose ``sleep`` advances fake time and steps the library's
``PinocchioStepper`` synchronously (a real arm whose sensor, driver and clock the test controls). Real time:
the ``PinocchioStepper`` stepped in another thread at 1 kHz against ``time.monotonic()``.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_arm, loop_keywords

import pbsmc_robot as pr
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.loop import ControlLoop
from pbsmc_robot.loop_records import FaultPolicy, LoopReport, LoopStopReason, SafeTorque, StalePolicy
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.plant import PinocchioPlant, PinocchioStepper
from pbsmc_robot.simulation.simulator import simulate

PERIOD = 1e-3
PLANT_STEP = 1e-4

# Stale stretches, missed cycles and late wake-ups space the controller's calls by more (or less)
# than a period: the implicit law restarts its estimate and warns (ClockWarning), as it should.
pytestmark = pytest.mark.filterwarnings("ignore::pbsmc_robot.exceptions.ClockWarning")


def implicit_controller(robot: pr.RobotModel, trajectory: Any, k: float = 10.0) -> pr.PBSMCController:
    return pr.PBSMCController(
        robot,
        trajectory,
        pr.LinearSurface(k * np.eye(robot.nv)),
        pr.NormPotential(5.0, 1.0, 2.0),
        discretization=ImplicitStep(period=PERIOD),
        factor="symmetric",
    )


def ur5_setup() -> tuple[pr.RobotModel, pr.SinusoidTrajectory, pr.PBSMCController]:
    ur5 = load_arm("ur5")
    trajectory = pr.SinusoidTrajectory(ur5.neutral(), 0.2 * np.ones(ur5.nv), 2.0, robot=ur5, ramp=0.3)
    return ur5, trajectory, implicit_controller(ur5, trajectory)


def gravity(robot: pr.RobotModel, q: np.ndarray) -> np.ndarray:
    """g(q) from a fresh pin.Data (independent of the loop's)."""
    return np.array(pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q))


class FakeArm:
    """Fake time plus the library's PinocchioStepper: ``sleep`` (and any ``elapse``) integrates the arm.

    The sensor publishes ``(q, v, t)`` with ``t`` the plant's own time on its step grid. Hooks
    keyed by the read (or write) index inject faults: ``freeze`` (the sensor stops updating: stale
    samples), ``nan`` (an implausible velocity), ``raise`` (the driver fails), ``block`` (the read
    blocks for ``block_time``), ``jump`` (the write takes ``jump_time``: a slow cycle).
    """

    def __init__(self, robot: pr.RobotModel, q0: np.ndarray, start: float = 100.0) -> None:
        self.robot = robot
        self.plant = PinocchioStepper(robot, PLANT_STEP, integrator="semi-implicit")
        self.start = start  # the fake clock's origin: the loop must not assume it is zero
        self.elapsed = 0.0
        self.steps = 0
        self.q, self.v = q0.copy(), np.zeros(robot.nv)
        self.tau = np.zeros(robot.nv)
        self.written: list[np.ndarray] = []
        self.read_times: list[float] = []
        self.samples: list[tuple[np.ndarray, np.ndarray, float]] = []
        self.sample: tuple[np.ndarray, np.ndarray, float] | None = None
        self.read_hooks: dict[int, str] = {}
        self.write_hooks: dict[int, str] = {}
        self.block_time = 0.06
        self.jump_time = 2.5 * PERIOD
        self.oversleep: dict[int, float] = {}  # sleep call index -> extra seconds
        self.sleeps = 0
        self.on_write: Callable[[int], None] | None = None

    # the loop's clock and sleep
    def clock(self) -> float:
        return self.start + self.elapsed

    def sleep(self, seconds: float) -> None:
        extra = self.oversleep.get(self.sleeps, 0.0)
        self.sleeps += 1
        self.elapse(seconds + extra)

    def elapse(self, seconds: float) -> None:
        self.elapsed += seconds
        target = math.floor(self.elapsed / PLANT_STEP + 1e-6)
        if target > self.steps:
            self.q, self.v = self.plant.advance(self.steps * PLANT_STEP, self.q, self.v, self.tau, target - self.steps)
            self.steps = target

    # the arm's driver
    def read_state(self) -> tuple[np.ndarray, np.ndarray, float]:
        index = len(self.read_times)
        self.read_times.append(self.clock())
        hook = self.read_hooks.get(index)
        if hook == "raise":
            raise ConnectionError("the arm's driver lost the link")
        if hook == "block":
            self.elapse(self.block_time)
        if hook in ("freeze", "block") and self.sample is not None:
            return self.sample  # the same timestamp: stale
        self.sample = (self.q.copy(), self.v.copy(), self.steps * PLANT_STEP)
        self.samples.append(self.sample)
        if hook == "nan":
            return self.sample[0], np.full(self.robot.nv, np.nan), self.sample[2]
        return self.sample

    def write_torque(self, tau: np.ndarray) -> None:
        index = len(self.written)
        self.written.append(np.array(tau, dtype=float))
        hook = self.write_hooks.get(index)
        if hook == "raise":
            raise OSError("the torque command was refused")
        self.tau = np.array(tau, dtype=float)
        if self.on_write is not None:
            self.on_write(index)
        if hook == "jump":
            self.elapse(self.jump_time)

    def loop(self, controller: Any, **options: Any) -> ControlLoop:
        options.setdefault("warm_up", False)  # read i is cycle i (test_the_warm_up_is_invisible checks True)
        return ControlLoop(
            controller,
            self.read_state,
            self.write_torque,
            clock=self.clock,
            sleep=self.sleep,
            **loop_keywords(**options),
        )


def freeze(arm: FakeArm, first: int, count: int, how: str = "freeze") -> None:
    for i in range(first, first + count):
        arm.read_hooks[i] = how


# ------------------------------------------------------------------ faster than real time
def test_tracks_in_fake_time_exactly_like_the_simulator() -> None:
    """1 s at 1 kHz: every count exact, the implicit PBSMC tracks, the trajectory equals simulate's ZOH."""
    ur5, trajectory, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    report = arm.loop(controller).run(duration=1.0)
    assert isinstance(report, LoopReport) and report.ok and report.stop_reason == "completed"
    assert report.stop_reason is LoopStopReason.COMPLETED
    assert (report.cycles, report.missed, report.overruns, report.late, report.stale) == (1000, 0, 0, 0, 0)
    assert report.controller_errors == 0 and report.first_error is None and report.exception is None
    assert report.worst_cycle_time == 0.0 and report.worst_lateness < 1e-9  # fake time: the work takes none
    assert report.wall_time == pytest.approx(1.0 - PERIOD)
    # Absolute deadlines: cycle k read at t0 + k * period.
    np.testing.assert_allclose(np.array(arm.read_times) - arm.start, PERIOD * np.arange(1000), atol=1e-9)
    # 1000 controller torques, then the safe stop's g(q) at the last measured q, written last.
    assert len(arm.written) == 1001
    last_q = arm.samples[-1][0]
    np.testing.assert_array_equal(arm.written[-1], gravity(ur5, last_q))
    np.testing.assert_array_equal(report.safe_torque, arm.written[-1])
    assert np.linalg.norm(arm.written[-1]) > 10.0  # the UR5's shoulder carries its links
    errors = [np.max(np.abs(ur5.difference(trajectory(t)[0], q))) for q, _, t in arm.samples]
    assert max(errors) < 1e-3, max(errors)
    # The loop in fake time is the simulator's zero-order hold: same plant, same samples.
    res = simulate(
        controller,
        0.999,
        q0=ur5.neutral(),
        plant=PinocchioPlant(ur5, plant_rate=1.0 / PLANT_STEP),
        measurement=Measurement(feedback="velocity"),
    )
    np.testing.assert_allclose(np.array([s[0] for s in arm.samples]), res.q, atol=1e-9)
    np.testing.assert_allclose(np.array(arm.written[:-1]), res.tau, atol=1e-6)


def test_the_warm_up_is_invisible() -> None:
    """warm_up=True (the default) reads one sample and calls the controller before the clock starts,
    then resets it: nothing is written, and the run's torques are those of a run without it."""
    runs = []
    for warm_up in (False, True):
        ur5, _, controller = ur5_setup()
        arm = FakeArm(ur5, ur5.neutral())
        report = arm.loop(controller, warm_up=warm_up).run(duration=0.1)
        assert report.ok and report.cycles == 100 and len(arm.written) == 101
        assert len(arm.read_times) == 100 + warm_up
        runs.append(np.array(arm.written))
    # A reset controller repeats a fresh one's torques to about 1e-12 N m, not bit for bit.
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("policy", ["hold", "ramp"])
def test_a_stale_stretch_holds_or_ramps_as_documented(policy: str) -> None:
    """Five stale samples at cycles 300..304: the controller is not called; hold or ramp over 4 cycles."""
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    freeze(arm, 300, 5)
    report = arm.loop(controller, stale_policy=StalePolicy(policy), ramp_cycles=4).run(duration=0.4)
    assert report.ok and report.stale == 5 and report.cycles == 400 and report.controller_errors == 0
    held = arm.written[299]
    stale = np.array(arm.written[300:305])
    if policy == "hold":
        np.testing.assert_array_equal(stale, np.tile(held, (5, 1)))
    else:
        safe = gravity(ur5, arm.samples[299][0])  # g at the last accepted q
        expected = [held + min(j / 4, 1.0) * (safe - held) for j in range(1, 6)]
        np.testing.assert_allclose(stale, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(stale[3], safe, atol=1e-12)  # reached after ramp_cycles, then held
    # A fresh sample resumes the controller.
    assert not np.array_equal(arm.written[305], arm.written[304])


@pytest.mark.parametrize("policy", ["hold", "ramp"])
def test_stale_beyond_the_limit_stops_with_gravity_at_the_last_q(policy: str) -> None:
    """Default limit: 20 ms of stale cycles (20 at 1 kHz) by the policy, the 21st stops with g(q)."""
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    freeze(arm, 300, 10_000)
    loop = arm.loop(controller, stale_policy=policy)
    assert loop.max_stale_cycles == 20 and loop.ramp_cycles == 20
    report = loop.run(duration=1.0)
    assert report.stop_reason == "stale data" and not report.ok
    assert (report.cycles, report.stale, report.missed) == (321, 21, 0)
    assert len(arm.written) == 321  # 300 controller torques, 20 by the policy, the safe torque
    last_q = arm.samples[299][0]
    expected = np.array(pin.computeGeneralizedGravity(ur5.model, ur5.model.createData(), last_q))
    np.testing.assert_array_equal(arm.written[-1], expected)
    np.testing.assert_array_equal(report.safe_torque, expected)
    if policy == "ramp":  # the ramp ends on the safe torque: the stop writes it without a step
        np.testing.assert_allclose(arm.written[-2], expected, atol=1e-12)
    else:
        np.testing.assert_array_equal(arm.written[-2], arm.written[299])


def test_a_sequence_number_must_move_too() -> None:
    """``(q, v, t, seq)``: a sample is fresh only when t grows and seq changes."""
    planar = load_arm("planar")
    controller = implicit_controller(planar, pr.ConstantTrajectory(np.zeros(2), 2))
    seqs = [0, 1, 1, 2, 3, 4]  # read 2 repeats seq 1 with a new t
    times = [0.0, 1e-3, 2e-3, 3e-3, 3e-3, 5e-3]  # read 4 repeats t with a new seq
    reads: list[int] = []

    def read() -> tuple[np.ndarray, np.ndarray, float, int]:
        i = len(reads)
        reads.append(i)
        return np.zeros(2), np.zeros(2), times[i], seqs[i]

    written: list[np.ndarray] = []
    clock = FakeArm(planar, np.zeros(2))
    loop = ControlLoop(controller, read, written.append, clock=clock.clock, sleep=clock.sleep, warm_up=False)
    report = loop.run(cycles=6)
    assert report.ok and report.cycles == 6 and report.stale == 2
    assert written[2] is written[1] and written[4] is written[3]  # held: the same torque again


def test_a_controller_error_holds_the_torque_and_a_streak_stops() -> None:
    """A NaN velocity (NonFiniteError, a PbsmcError): held for that cycle; 4 in a row (default 3) stop."""
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    arm.read_hooks[200] = "nan"
    report = arm.loop(controller).run(duration=0.3)
    assert report.ok and report.cycles == 300 and report.controller_errors == 1 and report.stale == 0
    assert report.first_error is not None and report.first_error.startswith("NonFiniteError")
    np.testing.assert_array_equal(arm.written[200], arm.written[199])

    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    freeze(arm, 200, 4, "nan")
    report = arm.loop(controller).run(duration=0.3)
    assert report.stop_reason == "controller errors" and report.exception is None  # reported, not raised
    assert (report.cycles, report.controller_errors) == (204, 4)
    assert len(arm.written) == 204  # 200 torques, 3 held, the safe torque
    np.testing.assert_array_equal(np.array(arm.written[200:203]), np.tile(arm.written[199], (3, 1)))
    np.testing.assert_array_equal(arm.written[-1], gravity(ur5, arm.samples[199][0]))


class FaultyTrajectory:
    """A user's trajectory with a bug: ZeroDivisionError from t = 0.15 s on (not a library error)."""

    def __init__(self, inner: pr.SinusoidTrajectory) -> None:
        self.inner = inner

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t >= 0.15:
            raise ZeroDivisionError("a bug in the user's trajectory")
        return self.inner(t)


@pytest.mark.parametrize("source", ["controller", "read_state", "write_torque"])
def test_any_other_exception_stops_safely_then_is_re_raised(source: str) -> None:
    ur5, trajectory, controller = ur5_setup()
    if source == "controller":
        controller = implicit_controller(ur5, FaultyTrajectory(trajectory))
    arm = FakeArm(ur5, ur5.neutral())
    arm.read_hooks[150] = "raise" if source == "read_state" else ""
    arm.write_hooks[150] = "raise" if source == "write_torque" else ""
    loop = arm.loop(controller)
    expected = {"controller": ZeroDivisionError, "read_state": ConnectionError, "write_torque": OSError}[source]
    with pytest.raises(expected):
        loop.run(duration=0.3)
    report = loop.last_report
    assert report is not None and report.stop_reason == "exception" and isinstance(report.exception, expected)
    assert report.cycles == 151 and report.controller_errors == 0
    # The safe torque is written once, last: g(q) at the last q the controller accepted (the failed
    # write's sample 150 was accepted; a failed read or controller call leaves sample 149).
    assert len(arm.written) == (152 if source == "write_torque" else 151)
    accepted = 150 if source == "write_torque" else 149
    np.testing.assert_array_equal(arm.written[-1], gravity(ur5, arm.samples[accepted][0]))


def test_ctrl_c_stops_safely_then_propagates() -> None:
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    fake_sleep = arm.sleep

    def sleep(seconds: float) -> None:
        if arm.sleeps == 40:
            raise KeyboardInterrupt
        fake_sleep(seconds)

    loop = ControlLoop(
        controller,
        arm.read_state,
        arm.write_torque,
        clock=arm.clock,
        sleep=sleep,
        faults=FaultPolicy(safe_torque=SafeTorque.GRAVITY),
    )
    with pytest.raises(KeyboardInterrupt):
        loop.run(duration=1.0)
    assert loop.last_report is not None and loop.last_report.stop_reason == "exception"
    np.testing.assert_array_equal(arm.written[-1], gravity(ur5, arm.samples[-1][0]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        loop.last_report.cycles = 0  # type: ignore[misc]


def test_a_failed_safe_stop_is_raised() -> None:
    planar = load_arm("planar")
    controller = implicit_controller(planar, pr.ConstantTrajectory(np.zeros(2), 2))
    arm = FakeArm(planar, np.zeros(2))
    for i in range(5, 10):
        arm.write_hooks[i] = "raise"
    loop = arm.loop(controller)
    with pytest.raises(OSError) as info:
        loop.run(cycles=20)
    assert isinstance(info.value.__cause__, OSError)  # chained to the failure that stopped the loop
    assert loop.last_report is not None and loop.last_report.safe_torque is None


def test_a_slow_cycle_is_an_overrun_and_skips_the_passed_deadlines() -> None:
    """The write at cycle 100 takes 2.5 periods: one overrun, 2 deadlines missed, no drift after."""
    ur5, trajectory, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    arm.write_hooks[100] = "jump"
    report = arm.loop(controller).run(duration=0.5)
    assert report.ok and (report.overruns, report.missed, report.cycles) == (1, 2, 498)
    assert report.cycles + report.missed == 500
    assert report.worst_cycle_time == pytest.approx(2.5 * PERIOD) and report.late == 0
    times = np.array(arm.read_times) - arm.start
    np.testing.assert_allclose(times[:101], PERIOD * np.arange(101), atol=1e-9)
    np.testing.assert_allclose(times[101:], PERIOD * np.arange(103, 500), atol=1e-9)  # 101, 102 skipped
    errors = [np.max(np.abs(ur5.difference(trajectory(t)[0], q))) for q, _, t in arm.samples]
    assert max(errors) < 1e-3


def test_a_late_wake_up_is_counted_and_does_not_drift() -> None:
    """Sleep overshoots by 0.6 ms once: one late cycle, the next ones on their absolute deadlines."""
    planar = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.zeros(2), 0.2 * np.ones(2), 2.0, robot=planar, ramp=0.3)
    arm = FakeArm(planar, np.zeros(2))
    arm.oversleep[50] = 0.6 * PERIOD
    report = arm.loop(implicit_controller(planar, trajectory)).run(duration=0.2)
    assert report.ok and (report.cycles, report.late, report.missed, report.overruns) == (200, 1, 0, 0)
    assert report.worst_lateness == pytest.approx(0.6 * PERIOD) and report.late_tolerance == 0.25 * PERIOD
    times = np.array(arm.read_times) - arm.start
    late = times - PERIOD * np.arange(200)
    assert np.count_nonzero(np.abs(late) > 1e-9) == 1 and late[np.argmax(np.abs(late))] == pytest.approx(6e-4)


def test_the_watchdog_stops_a_loop_whose_read_blocks() -> None:
    """A read that blocks 60 ms and returns the old sample: one stale cycle, but the watchdog (50 ms) fires."""
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    arm.read_hooks[100] = "block"
    report = arm.loop(controller).run(duration=0.5)
    assert report.stop_reason == "watchdog" and (report.cycles, report.stale) == (101, 1)
    assert len(arm.written) == 101
    np.testing.assert_array_equal(arm.written[-1], gravity(ur5, arm.samples[99][0]))
    # A shorter block (30 ms) is within the watchdog: the cycle overruns and 30 deadlines are missed.
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    arm.read_hooks[100] = "block"
    arm.block_time = 0.0305
    report = arm.loop(controller).run(duration=0.5)
    assert report.ok and report.stale == 1 and report.overruns == 1 and report.missed == 30
    assert report.cycles + report.missed == 500


def test_stop_zero_safe_torque_and_cycle_counts() -> None:
    ur5, _, controller = ur5_setup()
    arm = FakeArm(ur5, ur5.neutral())
    loop = arm.loop(controller, safe_torque="zero")
    arm.on_write = lambda i: loop.stop() if i == 49 else None
    report = loop.run()
    assert report.stop_reason == "stopped" and report.cycles == 50
    np.testing.assert_array_equal(arm.written[-1], np.zeros(ur5.nv))
    arm.on_write = None
    assert loop.run(cycles=7).cycles == 7
    report = loop.run(duration=10.5 * PERIOD)
    assert report.cycles == 11 and report.ok
    assert report.stop_reason == "completed" and report.missed == 0


# ----------------------------------------------------------------------------- real time
def test_real_time_against_a_plant_thread() -> None:
    """The loop at 1 kHz in this thread, the PinocchioStepper at 1 kHz in another, for 0.6 s of wall time."""
    planar = load_arm("planar")
    trajectory = pr.SinusoidTrajectory(np.zeros(2), 0.2 * np.ones(2), 3.0, robot=planar, ramp=0.2)
    controller = implicit_controller(planar, trajectory)
    plant = PinocchioStepper(planar, PERIOD / 5, integrator="semi-implicit")
    lock = threading.Lock()
    state: dict[str, Any] = {"q": np.zeros(2), "v": np.zeros(2), "tau": np.zeros(2), "tick": 0}
    running = threading.Event()
    running.set()

    def arm() -> None:  # the arm's own clock: sample t = tick * period on its grid
        start = time.monotonic()
        tick = 0
        while running.is_set():
            now = time.monotonic()
            due = math.floor((now - start) / PERIOD)  # catch up in plant time when this thread was late
            while tick < due:  # one period at a time, each under the torque last written
                with lock:
                    q, v, tau = state["q"], state["v"], state["tau"]
                q, v = plant.advance(tick * PERIOD, q, v, tau, 5)
                tick += 1
                with lock:
                    state["q"], state["v"], state["tick"] = q, v, tick
            time.sleep(max(0.0, start + (tick + 1) * PERIOD - time.monotonic()))

    samples: list[tuple[np.ndarray, float]] = []

    def read_state() -> tuple[np.ndarray, np.ndarray, float, int]:
        with lock:
            q, v, tick = state["q"], state["v"], state["tick"]
        samples.append((q, tick * PERIOD))
        return q, v, tick * PERIOD, tick

    def write_torque(tau: np.ndarray) -> None:
        with lock:
            state["tau"] = tau

    # The trajectory's time is the arm's: load the controller's compiled kernels (tens of ms on the
    # first call) before the arm's clock starts, or the arm would run that long without a controller.
    controller.compute_from_velocity(np.zeros(2), np.zeros(2), 0.0)
    controller.reset()
    thread = threading.Thread(target=arm, daemon=True)
    thread.start()
    try:
        faults = FaultPolicy(max_stale_cycles=200, watchdog_timeout=0.25)
        loop = ControlLoop(controller, read_state, write_torque, faults=faults)
        report = loop.run(duration=0.6)
    finally:
        running.clear()
        thread.join(timeout=2.0)
    # What holds on a loaded machine, where this process may be descheduled for a hundred ms.
    summary = report.summary()
    assert report.ok and report.controller_errors == 0, summary
    assert report.cycles + report.missed == 600, summary  # every deadline run or missed
    assert report.cycles >= 120, summary  # at least a fifth of the deadlines
    assert 0.6 - PERIOD <= report.wall_time < 1.2, summary
    assert 0.0 < report.mean_cycle_time <= report.worst_cycle_time < report.wall_time, summary
    assert report.overruns <= report.cycles and report.late <= report.cycles and report.stale < report.cycles, summary
    assert len(samples) == report.cycles + 1, summary  # and the warm-up's read
    # Typically about 1e-4 rad, even with both cores busy; a stall holds the torque while the arm
    # moves on, so the worst sample is only bounded (the motion's amplitude is 0.2 rad).
    errors = [np.max(np.abs(q - trajectory(t)[0])) for q, t in samples]
    assert np.median(errors) < 2e-3 and max(errors) < 0.1, (np.median(errors), max(errors), summary)
    np.testing.assert_array_equal(state["tau"], np.zeros(2))  # the planar arm is horizontal: g(q) = 0


# -------------------------------------------------------------------------- bad arguments
class _WithPeriod:
    """A controller whose period is the test's (the loop runs at the controller's period)."""

    def __init__(self, period: Any) -> None:
        self.robot = load_arm("planar")
        self.period = period

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return np.zeros(2)


def _loop(**options: Any) -> ControlLoop:
    planar = load_arm("planar")
    controller: Any = implicit_controller(planar, pr.ConstantTrajectory(np.zeros(2), 2))
    if "period" in options:
        controller = _WithPeriod(options.pop("period"))
    read = options.pop("read_state", lambda: (np.zeros(2), np.zeros(2), 0.0))
    return ControlLoop(options.pop("controller", controller), read, lambda tau: None, **loop_keywords(**options))


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"period": 0.0}, r"the controller's period must be a positive, finite number of seconds, got 0\.0"),
        ({"period": -1e-3}, r"period must be a positive"),
        ({"period": math.nan}, r"period must be a positive"),
        ({"period": "1e-3"}, r"period must be a positive.*got '1e-3'"),
        ({"period": None}, r"the controller's period must be a positive.*got None"),
        ({"faults": "hold"}, r"faults must be a FaultPolicy or None, got str"),
        ({"measurement": {"delay_periods": 1}}, r"measurement must be a LoopMeasurement or None, got dict"),
        ({"safe_torque": "brake"}, r"safe_torque must be one of \['gravity', 'zero'\], got 'brake'"),
        ({"stale_policy": "freeze"}, r"stale_policy must be one of \['hold', 'ramp'\], got 'freeze'"),
        ({"max_stale_cycles": -1}, r"max_stale_cycles must be an integer >= 0, got -1"),
        ({"max_stale_cycles": 2.5}, r"max_stale_cycles must be an integer >= 0, got 2\.5"),
        ({"ramp_cycles": 0}, r"ramp_cycles must be an integer >= 1, got 0"),
        ({"max_consecutive_errors": True}, r"max_consecutive_errors must be an integer"),
        ({"watchdog_timeout": 1e-3}, r"watchdog_timeout must exceed the period \(0\.001 s\), got 0\.001 s"),
        ({"watchdog_timeout": -1.0}, r"watchdog_timeout must be a positive"),
        ({"late_tolerance": -1e-4}, r"late_tolerance must be a >= 0, finite number of seconds"),
        ({"read_state": None}, r"read_state must be callable, got NoneType"),
        ({"clock": 3.0}, r"clock must be callable, got float"),
        ({"controller": object()}, r"controller must have a method compute_from_velocity\(q, v, t\), got object"),
    ],
)
def test_bad_arguments_are_parameter_errors(options: dict[str, Any], match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        _loop(**options)


def test_bad_run_arguments_and_a_malformed_sample() -> None:
    loop = _loop()
    with pytest.raises(ParameterError, match=r"duration must be a positive, finite number of seconds, got -1"):
        loop.run(duration=-1)
    with pytest.raises(ParameterError, match=r"cycles must be an integer >= 1, got 0"):
        loop.run(cycles=0)

    class NoRobot:
        robot = None

        def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
            return np.zeros(2)

    with pytest.raises(ParameterError, match=r"controller\.robot must be a RobotModel, got NoneType"):
        _loop(controller=NoRobot())
    bad = _loop(read_state=lambda: (np.zeros(2), np.zeros(2)), sleep=lambda s: None)
    with pytest.raises(ParameterError, match=r"read_state must return \(q, v, t\) or \(q, v, t, seq\), got 2 values"):
        bad.run(cycles=3)
    assert bad.last_report is not None and bad.last_report.stop_reason == "exception"
