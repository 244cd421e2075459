"""Tests of pbsmc_robot.feasibility: check_surface, search_gains, the certificates, the CLI.

Every claim is checked against an independent route: the paper's closed-form T(q) for the
planar arm (erratum 1 of docs/math.md), numpy's Cholesky of inv(M) and eigh of M, finite
differences of M, fresh denser Sobol sets with another scrambling.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import PLANAR_URDF, load_arm
from scipy.optimize import brentq, minimize_scalar

from pbsmc_apps import cli
from pbsmc_robot import LinearSurface, NonlinearSurface, RobotModel
from pbsmc_robot.bundled import PAPER_GAINS
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.feasibility import certificate, check, cutting_plane, search
from pbsmc_robot.feasibility.budget import CheckBudget, SearchBudget
from pbsmc_robot.feasibility.certificate import CertificateStatus, SkipReason, StopReason
from pbsmc_robot.feasibility.check import check_surface
from pbsmc_robot.feasibility.gains_text import format_gains, parse_gains
from pbsmc_robot.feasibility.goal import GainGoal
from pbsmc_robot.feasibility.inertia_bounds import inertia_bound
from pbsmc_robot.feasibility.region import AXISYMMETRIC_REASON, joint_region
from pbsmc_robot.feasibility.search import search_gains
from pbsmc_robot.transform import MomentumTransform

ALL_ARMS = ("planar", "ur5", "panda", "kinova", "z1")
SQ3 = math.sqrt(3.0)
M1, M2, M3 = 4.0 / 3.0, 1.0 / 3.0, 0.5  # Section 6, Table 1


# ------------------------------------------------------------------ independent routes


def paper_T(q2: float) -> np.ndarray:
    """The paper's closed-form lower-triangular factor of Section 6."""
    c = math.cos(q2)
    delta = math.sqrt(M1 * M2 - M3**2 * c**2)
    return np.array([[math.sqrt(M2) / delta, 0.0], [-(M2 + M3 * c) / (math.sqrt(M2) * delta), 1.0 / math.sqrt(M2)]])


def erratum_lambda(q2: float) -> np.ndarray:
    """Erratum 1 (docs/math.md): Lambda~ of Section 6 from the definition, K = [[2, 0], [2, 2]]."""
    c = math.cos(q2)
    s = math.sqrt(16.0 - 9.0 * c * c)
    off = -6.0 * SQ3 * c / s
    return np.array([[8.0 * SQ3 / s, off], [off, 4.0 * SQ3]])


def min_over_q2(f) -> float:
    """min over q2 in [-pi, pi] of f(q2): dense grid, then a bounded scalar minimisation."""
    grid = np.linspace(-math.pi, math.pi, 20001)
    vals = np.array([f(x) for x in grid])
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
    return float(min(res.fun, vals[i]))


def planar_lambda_min(K: np.ndarray, q2: float) -> float:
    T = paper_T(q2)
    return float(np.linalg.eigvalsh(K @ T + T.T @ K.T)[0])


def numpy_lambda_min(robot: RobotModel, K: np.ndarray, q: np.ndarray, factor: str) -> float:
    """lambda_min of K T + T^T K^T with T from numpy (no Pinocchio factorization)."""
    M = robot.inertia(q)
    if factor == "cholesky":
        T = np.linalg.cholesky(np.linalg.inv(M))
    else:
        w, V = np.linalg.eigh(M)
        T = V @ np.diag(w**-0.5) @ V.T
    return float(np.linalg.eigvalsh(K @ T + T.T @ K.T)[0])


def random_tangents(robot: RobotModel, rng: np.random.Generator, count: int) -> np.ndarray:
    lo, hi = robot.tangent_bounds()
    return rng.uniform(lo, hi, size=(count, robot.nv))


# ------------------------------------------------------------------------- planar arm


def test_planar_paper_gains_feasible_certified_and_match_erratum_closed_form() -> None:
    robot = load_arm("planar")
    result = check_surface(robot, LinearSurface(PAPER_GAINS))
    expected = min_over_q2(lambda x: float(np.linalg.eigvalsh(erratum_lambda(x))[0]))
    assert result.feasible
    assert abs(result.margin - expected) <= 1e-9
    assert result.certified and result.status is CertificateStatus.CERTIFIED and result.status_text == "certified"
    assert 0 < result.lower_bound <= result.margin
    assert result.lower_bound >= 0.98 * result.margin  # certificate_rtol = 1e-2
    assert result.verify() == pytest.approx(result.margin, abs=1e-12)
    q2 = float(result.worst_angles[1])
    assert float(np.linalg.eigvalsh(erratum_lambda(q2))[0]) == pytest.approx(result.margin, abs=1e-9)
    # The erratum's matrix is the definition's (paper T, paper K) at the worst pose.
    np.testing.assert_allclose(
        erratum_lambda(q2), PAPER_GAINS @ paper_T(q2) + paper_T(q2).T @ PAPER_GAINS.T, atol=1e-12
    )
    assert [j.name for j in result.region.inactive] == ["joint1"]  # the base joint is not sampled
    assert result.region.sampled == (1,)
    assert result.n_evaluated > 8192 and result.time_s > 0


def _boundary_gain(b: float) -> np.ndarray:
    return np.array([[2.0, 0.0], [b, 2.0]])


def _planar_boundary() -> float:
    """b* where min_q lambda_min of K(b) = [[2, 0], [b, 2]] crosses zero, from the paper's T."""
    return brentq(lambda b: min_over_q2(lambda x: planar_lambda_min(_boundary_gain(b), x)), 2.0, 40.0, xtol=1e-13)


@pytest.mark.parametrize("side", [-1.0, 1.0], ids=["inside", "outside"])
def test_planar_feasibility_boundary_from_both_sides(side: float) -> None:
    robot = load_arm("planar")
    b_star = _planar_boundary()
    b = b_star * (1.0 + side * 1e-3)
    expected = min_over_q2(lambda x: planar_lambda_min(_boundary_gain(b), x))
    assert np.sign(expected) == -side  # the independent route puts b on the intended side
    result = check_surface(robot, LinearSurface(_boundary_gain(b)))
    assert result.margin == pytest.approx(expected, abs=1e-9)
    assert result.feasible is (side < 0)
    if side < 0:
        assert result.certified and 0 < result.lower_bound <= result.margin
    else:
        assert result.verify() <= 0
        assert result.status is CertificateStatus.NOT_ATTEMPTED and result.certificate.skip is SkipReason.INFEASIBLE
        assert planar_lambda_min(_boundary_gain(b), float(result.worst_angles[1])) <= 0


def test_scaling_k_scales_the_margin_and_keeps_the_sign() -> None:
    robot = load_arm("planar")
    base = check_surface(robot, LinearSurface(PAPER_GAINS), certify=False)
    for scale in (0.25, 4.0):
        scaled = check_surface(robot, LinearSurface(scale * PAPER_GAINS), certify=False)
        assert scaled.margin == pytest.approx(scale * base.margin, rel=1e-9)
        assert scaled.largest_eigenvalue == pytest.approx(scale * base.largest_eigenvalue, rel=1e-9)


# ------------------------------------------------------------------- infeasible gains


@pytest.mark.parametrize("name", ["panda", "kinova", "z1"])
def test_identity_gain_with_cholesky_factor_is_reported_infeasible(name: str) -> None:
    robot = load_arm(name)
    K = np.eye(robot.nv)
    result = check_surface(robot, LinearSurface(K), "cholesky", budget=CheckBudget(n_samples=2048))
    assert not result.feasible and result.margin < 0
    assert result.verify() == pytest.approx(result.margin, abs=1e-12)
    assert numpy_lambda_min(robot, K, result.worst_q, "cholesky") == pytest.approx(result.margin, rel=1e-8)
    assert result.status is CertificateStatus.NOT_ATTEMPTED and result.certificate.skip is SkipReason.INFEASIBLE
    assert result.status_text == f"not attempted: {result.status_detail}"  # the text and JSON form
    assert math.isinf(result.lower_bound)
    assert result.as_dict()["feasible"] is False and result.as_dict()["lower_bound"] is None


def test_infeasible_result_of_a_7dof_arm_has_a_sensible_worst_pose() -> None:
    robot = load_arm("panda")
    result = check_surface(robot, LinearSurface(np.eye(7)), budget=CheckBudget(n_samples=1024))
    lo, hi = result.region.lower, result.region.upper
    assert np.all(result.worst_angles >= lo - 1e-12) and np.all(result.worst_angles <= hi + 1e-12)
    np.testing.assert_allclose(robot.configuration_from_tangent(result.worst_angles), result.worst_q, atol=1e-12)


# ---------------------------------------------------------- symmetric factor, K = k I


@pytest.mark.parametrize("name", ALL_ARMS)
def test_symmetric_factor_scalar_gain_is_certified_on_every_arm(name: str, rng: np.random.Generator) -> None:
    robot = load_arm(name)
    k = 1.7
    result = check_surface(robot, LinearSurface(k, n=robot.nv), "symmetric", budget=CheckBudget(n_samples=2048))
    assert result.feasible and result.certified
    assert 0 < result.lower_bound <= result.margin
    assert result.certificate.n_boxes == 0 and result.certificate.max_boxes == 0  # the closed form, no boxes
    # Independent route: lambda_min = 2k / sqrt(lambda_max(M)) from eigh of Pinocchio's M.
    expected = 2 * k / math.sqrt(np.linalg.eigvalsh(robot.inertia(result.worst_q))[-1])
    assert result.verify() == pytest.approx(expected, rel=1e-10)
    assert result.margin == pytest.approx(expected, rel=1e-10)
    # No random configuration does better than the reported worst case by more than rounding.
    for dq in random_tangents(robot, rng, 200):
        q = robot.configuration_from_tangent(dq)
        assert numpy_lambda_min(robot, k * np.eye(robot.nv), q, "symmetric") >= result.margin - 1e-9


@pytest.mark.parametrize("name", ALL_ARMS)
def test_inertia_bounds_hold(name: str, rng: np.random.Generator) -> None:
    robot = load_arm(name)
    region = joint_region(robot)
    bound = inertia_bound(robot, region)
    assert bound is not None
    for dq in random_tangents(robot, rng, 30):
        q = robot.configuration_from_tangent(dq)
        assert np.linalg.eigvalsh(robot.inertia(q))[-1] <= bound.lambda_max
        for j in range(robot.nv):
            e = np.zeros(robot.nv)
            e[j] = 1e-6
            dM = (robot.inertia(robot.integrate(q, e)) - robot.inertia(robot.integrate(q, -e))) / 2e-6
            assert np.linalg.norm(dM, 2) <= bound.derivative[j] + 1e-6


def test_any_factor_any_gain_is_bounded_by_the_symmetric_scalar_optimum(rng: np.random.Generator) -> None:
    """lambda_min(K T + T^T K^T) <= 2 ||K|| / sqrt(lambda_max(M)), the search's optimality argument."""
    for name in ("ur5", "panda"):
        robot = load_arm(name)
        for dq in random_tangents(robot, rng, 20):
            q = robot.configuration_from_tangent(dq)
            cap = 2.0 / math.sqrt(np.linalg.eigvalsh(robot.inertia(q))[-1])
            for factor in ("cholesky", "symmetric"):
                K = rng.standard_normal((robot.nv, robot.nv)) + 3 * np.eye(robot.nv)
                value = numpy_lambda_min(robot, K, q, factor)
                assert value <= cap * np.linalg.norm(K, 2) + 1e-9


# ------------------------------------------------------------------- region, inactive


@pytest.mark.parametrize("name", ALL_ARMS)
def test_joints_reported_inactive_do_not_move_the_inertia(name: str, rng: np.random.Generator) -> None:
    robot = load_arm(name)
    region = joint_region(robot)
    first = robot.model.joints[1].idx_v
    assert first in region.structural_inactive  # the base joint of a serial arm
    for joint in region.inactive:
        for dq in random_tangents(robot, rng, 5):
            moved = dq.copy()
            moved[joint.index] += 1.234
            M0 = robot.inertia(robot.configuration_from_tangent(dq))
            M1_ = robot.inertia(robot.configuration_from_tangent(moved))
            np.testing.assert_allclose(M1_, M0, atol=1e-12 * np.abs(M0).max())
    # Every sampled joint does move M.
    for j in region.sampled:
        dq = region.middle.copy()
        moved = dq.copy()
        moved[j] += 0.5
        assert not np.allclose(
            robot.inertia(robot.configuration_from_tangent(dq)), robot.inertia(robot.configuration_from_tangent(moved))
        )


def _axisymmetric_wrist_arm() -> RobotModel:
    model = pin.Model()
    rod = pin.Inertia(1.0, np.array([0.5, 0.0, 0.0]), np.diag([0.01, 0.08, 0.08]))
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, rod, pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([1.0, 0, 0])), "j2")
    model.appendBodyToJoint(j2, rod, pin.SE3.Identity())
    j3 = model.addJoint(j2, pin.JointModelRX(), pin.SE3(np.eye(3), np.array([1.0, 0, 0])), "j3")
    # Centre of mass on the x axis, inertia symmetric about it: the wrist roll does not move M.
    model.appendBodyToJoint(
        j3, pin.Inertia(0.5, np.array([0.3, 0, 0]), np.diag([0.02, 0.05, 0.05])), pin.SE3.Identity()
    )
    return RobotModel.from_pinocchio(model)


def test_axisymmetric_last_body_is_recognised_structurally(rng: np.random.Generator) -> None:
    robot = _axisymmetric_wrist_arm()
    region = joint_region(robot)
    assert region.structural_inactive == (0, 2)
    assert [j.reason for j in region.inactive if j.index == 2] == [AXISYMMETRIC_REASON]
    for dq in random_tangents(robot, rng, 5):
        moved = dq.copy()
        moved[2] += 2.0
        np.testing.assert_allclose(
            robot.inertia(robot.configuration_from_tangent(moved)),
            robot.inertia(robot.configuration_from_tangent(dq)),
            atol=1e-13,
        )
    result = check_surface(robot, LinearSurface(np.diag([3.0, 2.0, 1.0])), budget=CheckBudget(n_samples=256))
    assert result.region.sampled == (1,)


def test_wide_revolute_ranges_are_folded_to_one_turn() -> None:
    robot = load_arm("ur5")
    lo, hi = robot.tangent_bounds()
    region = joint_region(robot)
    wide = tuple(j for j in range(robot.nv) if hi[j] - lo[j] > 2 * np.pi)
    assert wide and region.folded == wide
    np.testing.assert_allclose((region.upper - region.lower)[list(wide)], 2 * np.pi)


def test_user_region_and_its_errors() -> None:
    robot = load_arm("planar")
    region = joint_region(robot, (np.array([0.0, 0.5]), np.array([0.0, 1.0])))
    result = check_surface(robot, LinearSurface(PAPER_GAINS), region=region)
    assert 0.5 - 1e-12 <= result.worst_angles[1] <= 1.0 + 1e-12
    expected = min_over_q2(lambda x: planar_lambda_min(PAPER_GAINS, float(np.clip(x, 0.5, 1.0))))
    assert result.margin == pytest.approx(expected, abs=1e-9)
    with pytest.raises(DimensionError, match="region lower"):
        joint_region(robot, (np.zeros(3), np.ones(2)))
    with pytest.raises(ParameterError, match="lower > upper"):
        joint_region(robot, (np.ones(2), np.zeros(2)))


# --------------------------------------------------------------------- certificates


def test_cholesky_certificate_on_a_7dof_arm_says_honestly_why_not() -> None:
    robot = load_arm("panda")
    K = np.diag([4.7, 4.7, 1.4, 1.1, 0.14, 0.2, 0.077])  # a feasible diagonal gain (search below)
    result = check_surface(robot, LinearSurface(K), budget=CheckBudget(n_samples=2048))
    assert result.feasible
    assert result.status is CertificateStatus.INCOMPLETE and result.status_text == "incomplete: budget"
    # Not started: the estimated number of boxes is far beyond the budget (no clock decides it).
    cert = result.certificate
    assert cert.stop is StopReason.NOT_STARTED and cert.n_boxes == 0
    assert cert.boxes_needed > 30 * cert.max_boxes and cert.max_boxes == 50000
    assert result.certificate.skip is None and math.isinf(result.lower_bound)
    assert not result.certified


def _tanh_surface(K: np.ndarray, alpha: float) -> NonlinearSurface:
    n = K.shape[0]
    return NonlinearSurface(
        phi=lambda qe, ee: K @ qe + alpha * np.tanh(qe) + ee,
        jacobian_q=lambda qe, ee: K + alpha * np.diag(1.0 - np.tanh(qe) ** 2),
        jacobian_eta=lambda qe, ee: np.eye(n),
        n=n,
    )


@pytest.mark.parametrize("alpha", [0.0, 1.0, -1.5])
def test_nonlinear_surface_checked_over_the_error_box(alpha: float) -> None:
    robot = load_arm("planar")
    surface = _tanh_surface(PAPER_GAINS, alpha)
    result = check_surface(robot, surface, q_err_bounds=0.5, eta_err_bounds=1.0, budget=CheckBudget(n_samples=1024))
    assert result.status is CertificateStatus.NOT_ATTEMPTED
    assert result.certificate.skip is SkipReason.NONLINEAR_SURFACE
    assert result.worst_q_err is not None and np.all(np.abs(result.worst_q_err) <= 0.5 + 1e-12)
    assert result.verify() == pytest.approx(result.margin, abs=1e-12)
    # Independent route: Phi_q = K + alpha diag(sech^2 q~) with the paper's T.
    phi_q = PAPER_GAINS + alpha * np.diag(1 - np.tanh(result.worst_q_err) ** 2)
    T = paper_T(float(result.worst_angles[1]))
    assert float(np.linalg.eigvalsh(phi_q @ T + T.T @ phi_q.T)[0]) == pytest.approx(result.margin, abs=1e-9)
    # Over |q~| <= 0.5 the added diagonal d_i = alpha sech^2(q~_i) spans alpha [sech^2(0.5), 1];
    # lambda_min is concave in d, so the minimum over the box sits at one of its four corners.
    ends = (alpha, alpha / math.cosh(0.5) ** 2)
    expected = min(
        min_over_q2(lambda x, d=(d1, d2): planar_lambda_min(PAPER_GAINS + np.diag(d), x)) for d1 in ends for d2 in ends
    )
    assert result.margin == pytest.approx(expected, abs=1e-8)
    if alpha == 0.0:
        linear = check_surface(robot, LinearSurface(PAPER_GAINS), certify=False)
        assert result.margin == pytest.approx(linear.margin, abs=1e-9)


def test_nonlinear_surface_needs_its_error_box() -> None:
    robot = load_arm("planar")
    with pytest.raises(ParameterError, match="q_err_bounds"):
        check_surface(robot, _tanh_surface(PAPER_GAINS, 1.0))


def test_bad_arguments_are_rejected_with_their_names() -> None:
    robot = load_arm("planar")
    with pytest.raises(ParameterError, match="factor"):
        check_surface(robot, LinearSurface(PAPER_GAINS), factor="qr")
    with pytest.raises(DimensionError, match="surface size"):
        check_surface(robot, LinearSurface(np.eye(3)))
    with pytest.raises(ParameterError, match="time_budget"):
        check_surface(robot, LinearSurface(PAPER_GAINS), budget=CheckBudget(time_budget=0.0))
    with pytest.raises(ParameterError, match="n_samples"):
        check_surface(robot, LinearSurface(PAPER_GAINS), budget=CheckBudget(n_samples=0))
    with pytest.raises(ParameterError, match="structure"):
        search_gains(robot, structure="banded")
    with pytest.raises(ParameterError, match="required_margin"):
        search_gains(robot, goal=GainGoal(required_margin=-1.0))
    with pytest.raises(ParameterError, match="control_rate"):
        search_gains(robot, control_rate=0.0)


# ------------------------------------------------------------------------ gain search

SEARCHES = [
    ("ur5", "cholesky", "diagonal"),
    ("ur5", None, "diagonal"),
    ("panda", "cholesky", "lower"),
    ("panda", None, "diagonal"),
    ("z1", "cholesky", "lower"),
    ("z1", None, "diagonal"),
    ("kinova", "cholesky", "lower"),
    ("kinova", None, "diagonal"),
]


def confirm_with_fresh_samples(robot: RobotModel, K: np.ndarray, factor: str, claimed: float) -> float:
    """The sampled worst case of K on a fresh, 8x denser Sobol set (another scrambling, no optimizer)."""
    fresh = check_surface(
        robot, LinearSurface(K), factor, certify=False, budget=CheckBudget(n_samples=65536, seed=2718, n_refine=0)
    )
    assert fresh.feasible
    assert fresh.margin >= claimed * (1 - 1e-3), (fresh.margin, claimed)
    return fresh.margin


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "factor", "structure"), SEARCHES, ids=[f"{a}-{b or 'auto'}-{c}" for a, b, c in SEARCHES]
)
def test_gain_search_ends_feasible_and_is_confirmed(name: str, factor: str | None, structure: str) -> None:
    """The default search's claimed margin survives a fresh, 8x denser sample set.

    The claim rests on the backing check's ``n_check`` states plus local minimisation; the
    confirmation samples 65536 other states. It runs at ``search_gains``' default budget, the one
    users get: at 1024 samples, 8192 check states and 2 exchange rounds the z1's claim (Cholesky,
    lower) was 1.2% above its fresh worst case (1.457 against 1.439), beyond the 0.1% allowed.
    """
    robot = load_arm(name)
    result = search_gains(robot, factor, structure, goal=GainGoal(objective="norm"))
    assert result.feasible and result.margin > 0 and not result.stopped_by_time_limit
    assert result.verify() == pytest.approx(result.margin, abs=1e-12)
    assert result.normalized_margin == pytest.approx(result.margin / np.linalg.norm(result.K, 2))
    assert not result.too_fast and result.fastest_mode_ratio <= result.step_ratio * (1 + 1e-3)
    K = np.asarray(result.K)
    if structure == "lower":
        assert np.all(np.triu(K, 1) == 0)
    if structure == "diagonal":
        assert np.all(K == np.diag(np.diag(K)))
    if factor is None:
        # The symmetric factor with K = kI is optimal for eps/||K|| on every arm.
        assert result.factor == "symmetric" and "no gain of any factor can do better" in result.factor_reason
        assert np.all(K == K[0, 0] * np.eye(robot.nv))
        assert result.feasibility.certified  # the closed-form inertia bound
        chol = next(c for c in result.candidates if c.factor == "cholesky")
        assert chol.feasible and chol.normalized_margin <= result.normalized_margin
        confirm_with_fresh_samples(robot, chol.K, "cholesky", chol.normalized_margin * np.linalg.norm(chol.K, 2))
    else:
        assert result.factor == factor and result.feasibility.status is CertificateStatus.INCOMPLETE
    confirm_with_fresh_samples(robot, K, result.factor, result.margin)


def test_infeasible_search_returns_a_clear_result() -> None:
    robot = load_arm("panda")
    result = search_gains(robot, "cholesky", "scalar", budget=SearchBudget(n_samples=1024, n_check=2048))
    assert not result.feasible and result.margin < 0 and not result.stopped_by_time_limit
    assert result.as_dict()["feasible"] is False and len(result.as_dict()["feasibility"]["worst_q"]) == robot.nq
    assert result.verify() <= 0
    assert numpy_lambda_min(robot, np.asarray(result.K), result.feasibility.worst_q, "cholesky") < 0


def test_search_meets_a_required_margin_with_the_least_gain() -> None:
    robot = load_arm("planar")
    free = search_gains(robot, "cholesky", "lower")
    asked = search_gains(robot, "cholesky", "lower", goal=GainGoal(required_margin=1.0))
    assert asked.margin == pytest.approx(1.0, rel=1e-6)
    np.testing.assert_allclose(asked.K, free.K * (1.0 / free.margin), rtol=1e-6)  # homogeneity
    assert asked.normalized_margin == pytest.approx(free.normalized_margin, rel=1e-6)
    # The paper's K is a lower-triangular gain too: the search does at least as well per unit gain.
    paper = check_surface(robot, LinearSurface(PAPER_GAINS), certify=False)
    assert free.normalized_margin >= paper.margin / np.linalg.norm(PAPER_GAINS, 2)
    assert free.feasibility.certified


def test_search_says_when_the_margin_is_too_fast_for_the_rate() -> None:
    robot = load_arm("planar")
    slow_rate = search_gains(robot, "cholesky", "diagonal", control_rate=100.0, goal=GainGoal(required_margin=50.0))
    assert slow_rate.feasible and slow_rate.too_fast
    assert slow_rate.fastest_mode_ratio > slow_rate.step_ratio
    assert slow_rate.verdict.startswith("too fast")
    fast_rate = search_gains(robot, "cholesky", "diagonal", control_rate=1e5, goal=GainGoal(required_margin=50.0))
    assert not fast_rate.too_fast and fast_rate.fastest_mode_ratio == pytest.approx(slow_rate.fastest_mode_ratio / 1e3)


def test_rate_objective_improves_margin_per_fastest_mode() -> None:
    robot = load_arm("planar")
    by_norm = search_gains(robot, "cholesky", "lower", goal=GainGoal(objective="norm"))
    by_rate = search_gains(robot, "cholesky", "lower", goal=GainGoal(objective="rate"))
    assert by_rate.margin_per_rate >= by_norm.margin_per_rate * (1 - 2e-3)
    assert by_norm.normalized_margin >= by_rate.normalized_margin * (1 - 2e-3)


# ----------------------------------------------------------------------- text of K


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("2.5", 2.5 * np.eye(3)),
        ("scalar:2.5", 2.5 * np.eye(3)),
        ("diag:1,2,3", np.diag([1.0, 2.0, 3.0])),
        ("[1, 2, 3]", np.diag([1.0, 2.0, 3.0])),
        ("[[2,0,0],[2,2,0],[0,1,1]]", np.array([[2.0, 0, 0], [2, 2, 0], [0, 1, 1]])),
        ("((2,0,0),(2,2,0),(0,1,1))", np.array([[2.0, 0, 0], [2, 2, 0], [0, 1, 1]])),
    ],
)
def test_gains_text_round_trip(text: str, expected: np.ndarray) -> None:
    K = parse_gains(text, 3)
    np.testing.assert_array_equal(K, expected)
    np.testing.assert_array_equal(parse_gains(format_gains(K), 3), K)


def test_gains_text_errors_name_the_forms() -> None:
    with pytest.raises(ParameterError, match="diag:1,2,3"):
        parse_gains("diag:1,x", 2)
    with pytest.raises(ParameterError, match=r"the arm needs \(2, 2\)"):
        parse_gains("[1,2,3]", 2)


# ------------------------------------------------------------------------------ CLI


def test_cli_checks_the_paper_gains(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["check-gains", "--robot", "planar", "--gains", "[[2,0],[2,2]]", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    data = json.loads((tmp_path / "check_gains.json").read_text())
    assert len(data["worst_q"]) == 2 and data["gains"] == [[2.0, 0.0], [2.0, 2.0]]
    expected = min_over_q2(lambda x: float(np.linalg.eigvalsh(erratum_lambda(x))[0]))
    assert data["mode"] == "check" and data["feasible"] is True
    assert abs(data["margin"] - expected) <= 1e-9
    assert data["lower_bound"] <= data["margin"] and data["status"] == "certified"
    assert data["status"] == CertificateStatus.CERTIFIED.value


def test_cli_locks_the_panda_gripper_and_reports_infeasible(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["check-gains", "--robot", "panda", "--samples", "512", "--out", str(tmp_path)]) == 1
    captured = capsys.readouterr()
    locked = json.loads((tmp_path / "check_gains.json").read_text())["locked_joints"]  # the joints the notice names
    assert captured.err and locked == ["panda_finger_joint1", "panda_finger_joint2"]
    data = json.loads((tmp_path / "check_gains.json").read_text())
    # The fingers locked: seven joints, checked with K = I (no --gains), infeasible.
    assert data["joint_names"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert data["gains"] == np.eye(7).tolist() and data["feasible"] is False and data["margin"] < 0


def test_cli_search_prints_gains_the_check_accepts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        cli.main(
            [
                "check-gains",
                "--robot",
                "planar",
                "--search",
                "--structure",
                "lower",
                "--factor",
                "cholesky",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "check_gains.json").read_text())
    text = data["gains_text"]
    assert data["mode"] == "search" and f"--gains '{text}'" in out  # printed as an option to paste
    assert cli.main(["check-gains", "--robot", "planar", "--gains", text, "--out", str(tmp_path / "again")]) == 0
    capsys.readouterr()
    again = json.loads((tmp_path / "again" / "check_gains.json").read_text())
    assert again["mode"] == "check" and again["feasible"] is True
    assert again["margin"] == pytest.approx(data["margin"], rel=1e-5)  # the printed gains have 6 digits


def test_cli_urdf_with_a_locked_joint(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Locking joint1 leaves one joint hanging from the base: M is constant, nothing to sample."""
    args = ["check-gains", "--urdf", str(PLANAR_URDF), "--lock-joint", "joint1", "--gains", "2", "--out", str(tmp_path)]
    assert cli.main(args) == 0
    capsys.readouterr()
    data = json.loads((tmp_path / "check_gains.json").read_text())
    assert data["feasible"] is True and data["joint_names"] == ["joint2"]
    assert data["region"]["sampled"] == [] and [j["joint"] for j in data["region"]["not_sampled"]] == ["joint2"]
    # Lambda~ = 2 k T = 4 / sqrt(M2) for the single remaining joint.
    assert data["margin"] == pytest.approx(4.0 / math.sqrt(M2), rel=1e-5)


def test_search_is_deterministic_and_balanced_by_default() -> None:
    """search_gains(robot) twice gives the same K (no wall clock decides); the default policy
    ('rate') keeps the UR10's surface modes within 10x, where 'norm' leaves one 150x slower."""
    robot = RobotModel.from_example_robot_data("ur10")
    first = search_gains(robot, budget=SearchBudget(n_samples=1024, n_check=4096))
    again = search_gains(robot, budget=SearchBudget(n_samples=1024, n_check=4096))
    np.testing.assert_array_equal(first.K, again.K)
    assert first.factor == again.factor and first.objective == "rate"
    assert first.modes is not None and not first.modes.slow and first.modes.spread < 10.0
    norm = search_gains(robot, goal=GainGoal(objective="norm"), budget=SearchBudget(n_samples=1024, n_check=4096))
    assert norm.modes is not None and norm.modes.slow and norm.modes.spread > 100.0
    assert norm.as_dict()["modes"]["slow"] is True and norm.modes.slowest_joint in robot.joint_names
    # Independent states (numpy's RNG, numpy's eig): the slowest and fastest rates seen there agree
    # with the reported ones to within the sampling (the region is the URDF box).
    rng = np.random.default_rng(7)
    lo, hi = robot.tangent_bounds()
    rates = np.concatenate(
        [
            np.linalg.eigvals(
                MomentumTransform(robot, norm.factor).factor_at(robot.integrate(robot.neutral(), rng.uniform(lo, hi))).T
                @ norm.K
            ).real
            for _ in range(300)
        ]
    )
    assert 0.5 * norm.modes.slowest <= rates.min() <= 2.0 * norm.modes.slowest
    assert 0.5 * norm.modes.fastest <= rates.max() <= 2.0 * norm.modes.fastest


def test_a_time_limit_that_stops_the_search_is_said() -> None:
    robot = load_arm("panda")
    result = search_gains(robot, "cholesky", budget=SearchBudget(n_samples=1024, n_check=2048, time_budget=1e-3))
    assert result.stopped_by_time_limit and "stopped at the time limit" in result.verdict


# --------------------------------------------------------------- no clock decides
class _SlowClock:
    """A clock on which every call to perf_counter is 1000 s after the last: an extremely loaded machine."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        self.now += 1000.0
        return self.now


def _on_a_slow_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    for module in (certificate, check, search, cutting_plane):
        monkeypatch.setattr(module, "time", _SlowClock())


def _certificate_outcome(result) -> tuple:
    """Everything of a check but the times: margin, worst pose, bound, status, boxes, covered volume, words."""
    cert = result.certificate
    return (result.margin, result.worst_q.tolist(), result.n_evaluated, cert.lower_bound, cert.status, cert.stop,
            cert.n_boxes, cert.covered, cert.best_value, cert.detail, result.certificate_text())  # fmt: skip


@pytest.mark.parametrize("max_boxes", [300, 50000], ids=["box-budget", "certified"])
def test_a_certificate_is_the_same_on_a_loaded_machine(max_boxes: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Twice, then with a clock that jumps 1000 s per reading: the same bounds, boxes and words."""
    robot = load_arm("planar")
    runs = [
        check_surface(robot, LinearSurface(PAPER_GAINS), budget=CheckBudget(n_samples=1024, max_boxes=max_boxes))
        for _ in range(2)
    ]
    _on_a_slow_machine(monkeypatch)
    runs.append(
        check_surface(robot, LinearSurface(PAPER_GAINS), budget=CheckBudget(n_samples=1024, max_boxes=max_boxes))
    )
    first = _certificate_outcome(runs[0])
    assert all(_certificate_outcome(r) == first for r in runs[1:])
    cert = runs[0].certificate
    if max_boxes == 300:
        assert cert.status is CertificateStatus.INCOMPLETE and cert.stop is StopReason.BOX_BUDGET
        assert cert.n_boxes == 301  # the budget is checked after each split, which adds two boxes
    else:
        assert cert.status is CertificateStatus.CERTIFIED and cert.stop is None and cert.n_boxes > 1000
        assert 0 < cert.lower_bound <= runs[0].margin and cert.covered == pytest.approx(1.0)
    # The slow clock reaches the checker: with a time budget the same call stops on it.
    timed = check_surface(
        robot, LinearSurface(PAPER_GAINS), budget=CheckBudget(n_samples=1024, max_boxes=max_boxes, time_budget=1.0)
    )
    assert timed.certificate.stop is StopReason.TIME_LIMIT
    assert timed.as_dict()["status"] == CertificateStatus.INCOMPLETE.value and not timed.certified


def test_a_search_is_the_same_on_a_loaded_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = load_arm("planar")
    idle = search_gains(robot, "cholesky", "lower", budget=SearchBudget(n_samples=256, n_check=1024))
    _on_a_slow_machine(monkeypatch)
    loaded = search_gains(robot, "cholesky", "lower", budget=SearchBudget(n_samples=256, n_check=1024))
    np.testing.assert_array_equal(loaded.K, idle.K)
    assert _certificate_outcome(loaded.feasibility) == _certificate_outcome(idle.feasibility)
    assert (loaded.verdict, loaded.method) == (idle.verdict, idle.method) and not loaded.stopped_by_time_limit
