"""The verdict of a run on synthetic results: every check, both sides of every threshold."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import load_arm

import pbsmc_robot as pr
from pbsmc_apps.exit_codes import EXIT_CODES, exit_code
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.simulation.metrics import compute_metrics
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.simulator import simulate
from pbsmc_robot.simulation.verdict import default_tolerance, run_verdict
from pbsmc_robot.simulation.verdict_records import (
    DECAY_FACTOR,
    DEFAULT_TOLERANCE_FLOOR,
    JOINT_LIMIT_TOLERANCE,
    CheckKind,
    Finding,
    PositionLimits,
    RunVerdict,
    VerdictStatus,
)
from pbsmc_robot.simulation.verdict_text import describe_finding, verdict_lines

DT = 1e-3


def synthetic(
    error: np.ndarray,
    tau: np.ndarray | None = None,
    *,
    q_d: np.ndarray | None = None,
    status: str = "ok",
    effort_limit: np.ndarray | None = None,
    tau_command: np.ndarray | None = None,
    saturation_hits: np.ndarray | None = None,
    desired_range: np.ndarray | None = None,
) -> SimulationResult:
    """A SimulationResult built from arrays (no simulation): tracking error (N, nv), torque (N, nv)."""
    error = np.asarray(error, dtype=float)
    n, nv = error.shape
    t = np.arange(n) * DT
    tau = np.zeros((n, nv)) if tau is None else np.asarray(tau, dtype=float)
    q_d = np.zeros((n, nv)) if q_d is None else np.asarray(q_d, dtype=float)
    tau_command = tau if tau_command is None else np.asarray(tau_command, dtype=float)
    hits = np.zeros(nv, dtype=np.int64) if saturation_hits is None else np.asarray(saturation_hits)
    saturated = int(np.count_nonzero(np.any(tau != tau_command, axis=1)))
    nan = np.full((n, nv), np.nan)
    metrics = compute_metrics(t, error, nan, tau, np.zeros(n), DT)
    return SimulationResult(
        t=t, q=q_d + error, v=nan, p=nan, q_d=q_d, tracking_error=error, tau=tau, tau_command=tau_command,
        sigma=nan, sigma_step=nan, hamiltonian=np.zeros(n), lambda_min=np.full(n, np.nan), status=status,
        message=status, saturation_count=saturated, saturation_hits=hits, control_rate=1 / DT, plant_rate=5 / DT,
        integrator="semi-implicit", wall_time=0.1, metrics=metrics, effort_limit=effort_limit,
        desired_range=desired_range,
    )  # fmt: skip


def constant(value: float, n: int = 1001, nv: int = 2) -> np.ndarray:
    return np.full((n, nv), value)


# ------------------------------------------------------------------------ tolerance
def test_tracking_error_against_a_given_tolerance_both_sides() -> None:
    error = constant(1e-3)
    error[:, 1] = 2e-3  # joint 1 is the worst
    error[:500] = 0.5  # before the settling time (t < 0.5 s): not counted
    result = synthetic(error)
    below = run_verdict(result, tolerance=2.5e-3)
    assert below.passed and below.status is VerdictStatus.OK and exit_code(below) == 0
    tol = below.finding("tolerance")
    assert tol is not None and tol.passed and tol.measured == pytest.approx(2e-3) and tol.joint == 1
    above = run_verdict(result, tolerance=1.5e-3)
    assert not above.passed and above.status is VerdictStatus.MISSED_TOLERANCE and exit_code(above) == 3
    tol = above.finding("tolerance")
    assert tol is not None and not tol.passed
    assert tol.measured == pytest.approx(2e-3) and tol.threshold == 1.5e-3 and tol.joint == 1
    assert tol.count == 501 and tol.time == pytest.approx(0.5) and tol.ratio == pytest.approx(2e-3 / 1.5e-3)
    text = tol.describe(["shoulder", "elbow"], "--tolerance")
    assert (
        "tracking error 0.002 rad on joint elbow" in text
        and "exceeds the tolerance 0.0015 rad (--tolerance): 1.33 times it" in text
    )
    # Per-joint tolerances and a later settling time.
    assert run_verdict(result, tolerance=np.array([0.9e-3, 2.5e-3])).status == "missed_tolerance"
    late = synthetic(np.where(np.arange(1001)[:, None] < 800, 0.5, 1e-4) * np.ones((1, 2)))
    assert run_verdict(late, tolerance=1e-3).status == "missed_tolerance"
    assert run_verdict(late, tolerance=1e-3, settling_time=0.8).passed


def test_default_tolerance_is_one_percent_of_the_range_with_a_floor() -> None:
    t = np.arange(1001) * DT
    q_d = np.stack([0.3 * np.sin(2 * np.pi * t), np.full_like(t, 0.7)], axis=1)  # peak-to-peak 0.6 and 0
    np.testing.assert_allclose(default_tolerance(np.array([0.6, 0.0])), [6e-3, DEFAULT_TOLERANCE_FLOOR])
    error = np.stack([np.full_like(t, 5e-3), np.full_like(t, 5e-4)], axis=1)
    verdict = run_verdict(synthetic(error, q_d=q_d))
    assert verdict.default_tolerance and verdict.passed
    np.testing.assert_allclose(verdict.tolerance, [0.01 * np.ptp(q_d[:, 0]), DEFAULT_TOLERANCE_FLOOR])
    error[:, 1] = 2e-3  # above the 1e-3 floor of the still joint
    verdict = run_verdict(synthetic(error, q_d=q_d))
    finding = verdict.finding("tolerance")
    assert verdict.status == "missed_tolerance" and finding is not None and finding.joint == 1
    # The range recorded by simulate (tangent coordinates) takes precedence over q_d's.
    assert run_verdict(synthetic(error, q_d=q_d, desired_range=np.array([0.6, 0.3]))).passed


def test_no_desired_trajectory_means_no_tracking_checks() -> None:
    verdict = run_verdict(synthetic(constant(np.nan), q_d=constant(np.nan)))
    assert verdict.passed and verdict.finding("tolerance") is None and verdict.finding("convergence") is None


# ---------------------------------------------------------------------- convergence
def _decaying(rate: float, amplitude: float = 1.0) -> np.ndarray:
    t = np.arange(1001) * DT
    return amplitude * np.exp(-rate * t)[:, None] * np.ones((1, 2))


def test_still_converging_both_sides_of_the_decay_factor() -> None:
    # Window [0.5, 1] s cut at 0.75 s: the later half's max over the earlier half's is exp(-0.25 rate).
    fast = _decaying(rate=4.0 * math.log(DECAY_FACTOR) * 1.2)  # fell by more than the factor
    slow = _decaying(rate=4.0 * math.log(DECAY_FACTOR) * 0.8)  # by less
    converging = run_verdict(synthetic(fast), tolerance=1e-3)
    assert converging.status is VerdictStatus.STILL_CONVERGING and exit_code(converging) == 3
    assert converging.failure_names == (VerdictStatus.STILL_CONVERGING, VerdictStatus.MISSED_TOLERANCE)
    finding = converging.finding("convergence")
    assert finding is not None and not finding.passed and finding.count == 2
    assert finding.measured == pytest.approx(fast[750, 0]) and finding.reference == pytest.approx(fast[500, 0])
    assert finding.measured > finding.threshold and finding.measured * DECAY_FACTOR < finding.reference
    settled_above = run_verdict(synthetic(slow), tolerance=1e-3)
    assert settled_above.status == "missed_tolerance"
    finding = settled_above.finding("convergence")
    assert finding is not None and finding.passed
    # Decaying fast but already within the tolerance at the end: not "still converging".
    tol = 1.01 * fast[750, 0]
    verdict = run_verdict(synthetic(fast), tolerance=tol)
    finding = verdict.finding("convergence")
    assert finding is not None and finding.passed and verdict.status == "missed_tolerance"  # the window's max is above
    assert run_verdict(synthetic(fast), tolerance=1.01 * fast[500, 0]).passed


def test_a_growing_error_is_not_converging() -> None:
    verdict = run_verdict(synthetic(_decaying(rate=-3.0, amplitude=1e-2)), tolerance=1e-3)
    finding = verdict.finding("convergence")
    assert verdict.status == "missed_tolerance" and finding is not None and finding.passed
    assert finding.measured >= finding.reference > finding.threshold  # not decaying, above the tolerance


# --------------------------------------------------------------------------- limits
def test_effort_limit_both_sides() -> None:
    tau = constant(0.0)
    tau[:, 0] = 4.0
    tau[300:310, 1] = -9.0  # joint 1: 9 N m against 8 for 10 samples
    error = constant(0.0)
    under = run_verdict(synthetic(error, tau, effort_limit=np.array([5.0, 10.0])))
    finding = under.finding("effort")
    assert under.passed and finding is not None and finding.passed and finding.joint == 1  # 0.9 of its limit
    over = run_verdict(synthetic(error, tau, effort_limit=np.array([5.0, 8.0])))
    finding = over.finding("effort")
    assert over.status is VerdictStatus.EXCEEDED_EFFORT and exit_code(over) == 4
    assert finding is not None and not finding.passed and finding.joint == 1 and finding.count == 10
    assert finding.measured == 9.0 and finding.threshold == 8.0 and finding.time == pytest.approx(0.3)
    assert finding.as_dict()["failure"] == "exceeded_effort" and finding.unit == "N m" and finding.ratio == 9.0 / 8.0
    # A limit given to run_verdict replaces the result's; no limit anywhere: no failure.
    assert run_verdict(synthetic(error, tau, effort_limit=np.array([5.0, 8.0])), effort_limit=100.0).passed
    assert run_verdict(synthetic(error, tau)).passed
    at_limit = run_verdict(synthetic(error, tau, effort_limit=np.array([4.0, 9.0])))
    assert at_limit.passed  # exactly at the limit (a clipped torque) is not over it


def test_torque_rate_limit_both_sides() -> None:
    tau = constant(0.0)
    tau[400:, 0] = 0.5  # one step of 0.5 N m in 1 ms: 500 N m/s
    result = synthetic(constant(0.0), tau)
    assert run_verdict(result).finding("torque_rate") is None  # not checked by default
    ok = run_verdict(result, torque_rate_limit=600.0)
    finding = ok.finding("torque_rate")
    assert ok.passed and finding is not None and finding.measured == pytest.approx(500.0)
    bad = run_verdict(result, torque_rate_limit=400.0)
    finding = bad.finding("torque_rate")
    assert bad.status is VerdictStatus.EXCEEDED_TORQUE_RATE and exit_code(bad) == 4
    assert finding is not None and finding.count == 1 and finding.joint == 0 and finding.time == pytest.approx(0.399)
    assert (
        finding.threshold == 400.0
        and finding.unit == "N m/s"
        and finding.as_dict()["failure"] == "exceeded_torque_rate"
    )


def test_saturated_steps_fail_the_verdict() -> None:
    tau_command = constant(0.0)
    tau_command[100:120, 1] = 12.0
    tau = np.clip(tau_command, -10.0, 10.0)
    verdict = run_verdict(
        synthetic(constant(0.0), tau, tau_command=tau_command, saturation_hits=np.array([0, 20]),
                  effort_limit=np.array([10.0, 10.0]))
    )  # fmt: skip
    finding = verdict.finding("saturation")
    assert verdict.status is VerdictStatus.SATURATED and exit_code(verdict) == 4
    assert finding is not None and finding.count == 20 and finding.joint == 1 and finding.time == pytest.approx(0.1)
    assert verdict.finding("effort").passed  # type: ignore[union-attr]
    assert run_verdict(synthetic(constant(0.0), tau)).finding("saturation").passed  # type: ignore[union-attr]


# ---------------------------------------------------------------------- completion
@pytest.mark.parametrize(("status", "verdict_status"), [("diverged", "diverged"), ("controller_error", "incomplete"),
                                                        ("integrator_failed", "incomplete")])  # fmt: skip
def test_an_incomplete_run_fails_whatever_its_error(status: str, verdict_status: str) -> None:
    verdict = run_verdict(synthetic(constant(0.0, n=40), status=status), tolerance=1.0)
    finding = verdict.finding("completion")
    assert verdict.status is VerdictStatus(verdict_status) and exit_code(verdict) == 5
    assert finding is not None and not finding.passed and finding.measured == pytest.approx(0.039)
    assert run_verdict(synthetic(constant(0.0, n=40)), tolerance=1.0).finding("completion").passed  # type: ignore[union-attr]


def test_the_most_severe_failure_names_the_verdict() -> None:
    tau = constant(20.0, n=100)
    verdict = run_verdict(
        synthetic(constant(1.0, n=100), tau, status="diverged", effort_limit=np.array([10.0, 10.0])),
        tolerance=1e-3, torque_rate_limit=1.0,
    )  # fmt: skip
    assert verdict.status is VerdictStatus.DIVERGED and exit_code(verdict) == 5
    assert verdict.failure_names == (
        VerdictStatus.DIVERGED,
        VerdictStatus.EXCEEDED_EFFORT,
        VerdictStatus.MISSED_TOLERANCE,
    )
    lines = verdict.lines()
    assert lines[0] == "verdict: FAIL (diverged, exceeded_effort, missed_tolerance)"
    assert [line.split()[0] for line in lines[1:]] == ["FAIL"] * 3 + ["pass"] * 3
    assert set(EXIT_CODES) == set(VerdictStatus)


# -------------------------------------------------------------------- the result API
def test_with_verdict_recomputes_and_everything_is_json() -> None:
    result = synthetic(constant(2e-3), effort_limit=np.array([1.0, 1.0]))
    assert result.verdict is None and not result.passed  # computed on the fly: 2e-3 > the 1e-3 floor
    redone = result.with_verdict(tolerance=0.01, torque_rate_limit=1000.0)
    assert isinstance(redone.verdict, RunVerdict) and redone.verdict.passed and redone.passed
    assert not redone.verdict.default_tolerance and redone.verdict.torque_rate_limit is not None
    np.testing.assert_array_equal(redone.tracking_error, result.tracking_error)
    json.dumps(redone.summary(), allow_nan=False)
    as_dict = redone.summary()["verdict"]
    assert as_dict["status"] == "ok" and len(as_dict["findings"]) == 6
    assert redone.verdict.status is VerdictStatus.OK and redone.summary()["verdict"]["passed"] is True


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tolerance": 0.0}, "tolerance must be positive"),
        ({"tolerance": math.nan}, "tolerance must be positive"),
        ({"torque_rate_limit": -1.0}, "torque_rate_limit must be positive"),
        ({"effort_limit": 0.0}, "effort_limit must be positive"),
        ({"settling_time": -1.0}, "settling_time must be >= 0"),
    ],
)
def test_bad_thresholds_are_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        run_verdict(synthetic(constant(0.0)), **kwargs)
    with pytest.raises(DimensionError, match="tolerance"):
        run_verdict(synthetic(constant(0.0)), tolerance=np.ones(3))


# ------------------------------------------------------------- findings as values
def test_statuses_and_kinds_are_enums_that_read_as_their_strings() -> None:
    assert [s.value for s in VerdictStatus] == ["ok", "missed_tolerance", "still_converging", "saturated",
                                                   "exceeded_torque_rate", "exceeded_effort", "exceeded_joint_limits",
                                                   "incomplete", "diverged"]  # fmt: skip
    assert [s.severity for s in VerdictStatus] == list(range(9))
    assert EXIT_CODES["missed_tolerance"] == 3 and VerdictStatus("diverged") is VerdictStatus.DIVERGED  # type: ignore[index]
    assert {CheckKind.EFFORT: 1}["effort"] == 1 and f"{CheckKind.TORQUE_RATE}" == "torque_rate"  # type: ignore[index]
    assert repr(VerdictStatus.OK) == "'ok'"  # so SimulationResult's repr reads as before
    # A kind given by its string becomes the enum: the prose and the failure read it by identity.
    finding = Finding("effort", passed=False, measured=9.0, threshold=8.0, joint=1, count=2, unit="N m", time=0.3)  # type: ignore[arg-type]
    assert finding.kind is CheckKind.EFFORT and finding.failure is VerdictStatus.EXCEEDED_EFFORT
    assert finding.as_dict()["kind"] == "effort" and finding.as_dict()["failure"] == "exceeded_effort"
    assert describe_finding(finding) == finding.describe()
    incomplete = Finding(
        CheckKind.COMPLETION, passed=False, measured=0.2, threshold=math.nan, status="controller_error"
    )
    assert incomplete.failure is VerdictStatus.INCOMPLETE


def test_the_verdict_numbers_come_from_the_arrays_and_the_lines_from_those_numbers() -> None:
    """Each finding's numbers recomputed by loops over the samples; the printed lines are verdict_lines'."""
    rng = np.random.default_rng(3)
    error = np.abs(rng.normal(0.0, 1e-3, size=(1001, 3)))
    tau = rng.normal(0.0, 3.0, size=(1001, 3))
    limit = np.array([8.0, 9.0, np.inf])
    verdict = run_verdict(synthetic(error, tau, effort_limit=limit), tolerance=2.5e-3, torque_rate_limit=4000.0)
    # Tolerance: the worst joint by peak / tolerance over t >= 0.5 s, the samples with any joint over.
    after = [k for k in range(1001) if k * DT >= 0.5 - 1e-12]
    peaks = [max(error[k, j] for k in after) for j in range(3)]
    over = [k for k in after if any(error[k, j] > 2.5e-3 for j in range(3))]
    tol = verdict.finding(CheckKind.TOLERANCE)
    assert tol is not None and tol.joint == int(np.argmax(peaks)) and tol.measured == max(peaks)
    assert tol.count == len(over) and tol.passed is (not over)
    # Effort: the worst joint among those with a finite limit.
    eff = verdict.finding(CheckKind.EFFORT)
    ratios = [max(abs(tau[k, j]) for k in range(1001)) / limit[j] for j in range(2)]
    assert eff is not None and eff.joint == int(np.argmax(ratios)) and eff.ratio == pytest.approx(max(ratios))
    assert eff.count == sum(1 for k in range(1001) if abs(tau[k, 0]) > 8.0 or abs(tau[k, 1]) > 9.0)
    # Torque rate: the control steps over the limit, from the step they start at.
    rate = verdict.finding(CheckKind.TORQUE_RATE)
    steps = [k for k in range(1000) if any(abs(tau[k + 1, j] - tau[k, j]) / DT > 4000.0 for j in range(3))]
    assert rate is not None and rate.count == len(steps) and rate.time == pytest.approx(steps[0] * DT)
    assert verdict.lines() == verdict_lines(verdict)
    assert verdict.lines()[0] == "verdict: FAIL (" + ", ".join(s.value for s in verdict.failure_names) + ")"


def test_a_nan_error_is_no_peak_and_never_over_the_tolerance() -> None:
    error = constant(1e-4)
    error[700, 0] = np.nan
    finding = run_verdict(synthetic(error), tolerance=1e-3).finding(CheckKind.TOLERANCE)
    assert finding is not None and finding.passed and finding.measured == pytest.approx(1e-4)


# ------------------------------------------------------------------- joint limits
class Still:
    """Zero torque, holding a constant q_d: the horizontal planar arm stays where it starts."""

    def __init__(self, robot: pr.RobotModel, q_d: np.ndarray) -> None:
        self.period = 1e-3
        self.robot = robot
        self.q_d = np.asarray(q_d, dtype=float)

    def trajectory(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.q_d, np.zeros(2), np.zeros(2)

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return np.zeros(2)


def test_joint_limits_from_the_urdf_as_the_model_reads_them() -> None:
    planar = load_arm("planar")
    limits = PositionLimits.from_model(planar.model)
    np.testing.assert_array_equal(limits.lower, [-math.pi, -math.pi])
    np.testing.assert_array_equal(limits.upper, [math.pi, math.pi])
    assert limits.column.tolist() == [0, 1] and not limits.lower.flags.writeable
    panda = load_arm("panda")
    lo, hi = panda.tangent_bounds()  # the Panda's neutral is 0: its bounds are its URDF limits
    got = PositionLimits.from_model(panda.model)
    np.testing.assert_allclose(got.lower, lo)
    np.testing.assert_allclose(got.upper, hi)
    kinova = load_arm("kinova")  # continuous joints (cos, sin): no range; the others map to their column
    got = PositionLimits.from_model(kinova.model)
    for jid, kind in enumerate(kinova.joint_types, start=1):
        joint = kinova.model.joints[jid]
        if kind == "continuous":
            assert got.column[joint.idx_v] == -1 and got.upper[joint.idx_v] == math.inf
        else:
            assert got.column[joint.idx_v] == joint.idx_q
            assert got.lower[joint.idx_v] == kinova.model.lowerPositionLimit[joint.idx_q]
    assert got.as_dict()["upper"].count(None) == int(np.count_nonzero(~got.limited))


def test_a_desired_trajectory_or_a_state_past_a_joint_limit_fails_both_sides() -> None:
    planar = load_arm("planar")
    names = planar.joint_names
    inside = np.array([math.pi - 1e-7, -1.0])
    within_tol = np.array([math.pi + 0.5 * JOINT_LIMIT_TOLERANCE, -1.0])
    outside = np.array([math.pi + 2e-6, -1.0])
    for q in (inside, within_tol):
        res = simulate(Still(planar, q), 0.05, q0=q)
        finding = res.verdict.finding("joint_limits")  # type: ignore[union-attr]
        assert res.verdict.passed and finding is not None and finding.passed, finding  # type: ignore[union-attr]
        assert finding.joint == 0 and finding.measured == pytest.approx(q[0] - math.pi, abs=1e-12)
    assert finding is not None and finding.passed and finding.measured <= finding.threshold == JOINT_LIMIT_TOLERANCE
    res = simulate(Still(planar, outside), 0.05, q0=outside)
    verdict = res.verdict
    finding = verdict.finding(CheckKind.JOINT_LIMITS)  # type: ignore[union-attr]
    assert verdict.status is VerdictStatus.EXCEEDED_JOINT_LIMITS and exit_code(verdict) == 4  # type: ignore[union-attr, arg-type]
    assert finding is not None and not finding.passed and finding.source == "q_d" and finding.joint == 0
    assert finding.measured == pytest.approx(2e-6, rel=1e-6) and finding.count == 51 and finding.time == 0.0
    assert finding.limits == (-math.pi, math.pi) and finding.reference == pytest.approx(2e-6, rel=1e-6)
    assert finding.as_dict()["source"] == "q_d" and names[finding.joint] == "joint1" and finding.unit == "rad"
    assert finding.as_dict()["count"] == 51 and finding.as_dict()["time"] == 0.0
    assert (
        finding.as_dict()["limits"] == [-math.pi, math.pi] and finding.as_dict()["failure"] == "exceeded_joint_limits"
    )
    # The state past the lower limit of joint 2, the trajectory inside: the state is named.
    q0 = np.array([0.0, -math.pi - 3e-6])
    res = simulate(Still(planar, np.zeros(2)), 0.05, q0=q0)
    finding = res.verdict.finding("joint_limits")  # type: ignore[union-attr]
    assert finding is not None and not finding.passed and finding.source == "q" and finding.joint == 1
    assert finding.measured == pytest.approx(3e-6, rel=1e-6)
    assert finding.reference < 0 and finding.as_dict()["failure"] == "exceeded_joint_limits"  # q_d stays within it
    assert "exceeded_joint_limits" in res.verdict.failure_names  # type: ignore[union-attr]


def test_joint_limit_findings_on_arrays_and_no_check_without_limits() -> None:
    planar = load_arm("planar")
    limits = PositionLimits.from_model(planar.model)
    q_d = np.zeros((1001, 2))
    q_d[600:610, 1] = -math.pi - 1e-3  # ten samples of q_d past joint 2's lower limit
    result = replace(synthetic(constant(0.0), q_d=q_d), position_limits=limits)
    verdict = run_verdict(result, tolerance=1.0)
    finding = verdict.finding("joint_limits")
    assert finding is not None and finding.count == 10 and finding.time == pytest.approx(0.6)
    assert finding.joint == 1 and finding.limits == (-math.pi, math.pi) and finding.measured == pytest.approx(1e-3)
    assert [f.kind for f in verdict.findings] == ["tolerance", "convergence", "effort", "joint_limits", "saturation",
                                                  "completion"]  # fmt: skip
    assert run_verdict(synthetic(constant(0.0), q_d=q_d), tolerance=1.0).finding("joint_limits") is None
    none = PositionLimits(np.full(2, -math.inf), np.full(2, math.inf), np.full(2, -1))
    assert run_verdict(replace(result, position_limits=none), tolerance=1.0).finding("joint_limits") is None
    json.dumps(run_verdict(result, tolerance=1.0).as_dict(), allow_nan=False)
    with pytest.raises(DimensionError, match="position limits"):
        PositionLimits(np.zeros(2), np.ones(3), np.zeros(2))
