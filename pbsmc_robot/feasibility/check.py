r"""``check_surface``: is :math:`\tilde\Lambda` uniformly positive over the region, how much, where not.

Assumption ``asm_positive_Lambda_Tracking`` asks :math:`\tilde\Lambda(q, \tilde q, \tilde\eta)
\succ \varepsilon I` (``def:Lambda_tilde``) for every state the arm can reach. The check:

1. **Samples.** Scrambled Sobol points (``scipy.stats.qmc``) of the joint region (joints that
   do not move M left out, :mod:`~pbsmc_robot.feasibility.region`), and for a nonlinear
   surface of the user's box of :math:`(\tilde q, \tilde\eta)` as well.
2. **Local minimisation.** From low samples spread over the region, SLSQP and Powell
   (``scipy.optimize``, bounded) on
   :math:`\lambda_{\min}(\tilde\Lambda)` inside the box. The smallest value found is the
   margin :math:`\varepsilon`; the state is ``worst_q``. It is an upper estimate of the true
   minimum, never a proof.
3. **Certificate** (:mod:`~pbsmc_robot.feasibility.certificate`), only for a linear surface:
   a closed form for the symmetric factor with :math:`K = kI`, else branch and bound with a
   rigorous Lipschitz bound, within the box budget (and the optional time limit). The status
   (:class:`~pbsmc_robot.feasibility.certificate.CertificateStatus`) says which, or why not.

No step reads the clock to decide anything unless the budget's ``time_budget`` is given: for a
given budget (:class:`~pbsmc_robot.feasibility.budget.CheckBudget`, its seed included) the
result (margin, worst state, certificate, boxes) is the same on a loaded machine as on an idle
one; only the reported times differ.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from pbsmc_robot.exceptions import DimensionError, ModelError, ParameterError
from pbsmc_robot.feasibility import certificate as cert
from pbsmc_robot.feasibility import evaluation as ev
from pbsmc_robot.feasibility.budget import CheckBudget
from pbsmc_robot.feasibility.inertia_bounds import inertia_bound
from pbsmc_robot.feasibility.region import JointRegion, joint_region
from pbsmc_robot.feasibility.result import FeasibilityResult
from pbsmc_robot.model import RobotModel
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface
from pbsmc_robot.transform import FACTORS, MomentumTransform

Bounds = float | tuple[np.ndarray, np.ndarray] | None


def _error_box(bounds: Bounds, n: int, name: str) -> tuple[np.ndarray, np.ndarray]:
    if bounds is None:
        raise ParameterError(
            f"a nonlinear surface's Lambda~ depends on q~ and eta~: give {name} as a half-width or "
            "(lower, upper) arrays of shape (nv,)"
        )
    if np.ndim(bounds) == 0:
        half = float(bounds)  # type: ignore[arg-type]
        if not (math.isfinite(half) and half >= 0):
            raise ParameterError(f"{name} half-width must be finite and >= 0, got {half}")
        return np.full(n, -half), np.full(n, half)
    lo, hi = (np.broadcast_to(np.asarray(b, dtype=float), (n,)).copy() for b in bounds)  # type: ignore[union-attr]
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))) or np.any(lo > hi):
        raise ParameterError(f"{name} must be finite with lower <= upper, got {lo.tolist()}, {hi.tolist()}")
    return lo, hi


class _Problem:
    """Maps points of the unit cube to states and evaluates Lambda~ there."""

    def __init__(
        self,
        robot: RobotModel,
        region: JointRegion,
        surface: SlidingSurface,
        factor: str,
        q_err_box: tuple[np.ndarray, np.ndarray] | None,
        eta_err_box: tuple[np.ndarray, np.ndarray] | None,
    ) -> None:
        self.robot, self.region, self.surface, self.factor = robot, region, surface, factor
        self.linear = isinstance(surface, LinearSurface)
        self.K = surface.K if isinstance(surface, LinearSurface) else None
        n = robot.nv
        if self.linear:
            self.err_lo = np.zeros(0)
            self.err_hi = np.zeros(0)
        else:
            self.err_lo = np.concatenate([q_err_box[0], eta_err_box[0]])  # type: ignore[index]
            self.err_hi = np.concatenate([q_err_box[1], eta_err_box[1]])  # type: ignore[index]
        self.err_dims = np.flatnonzero(self.err_hi > self.err_lo)
        self.dim = region.dim + self.err_dims.size
        self.n = n
        self.count = 0

    def decode(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """Tangent q ``(nv,)`` and, for a nonlinear surface, q~ and eta~ from a unit-cube point ``(dim,)``.

        ``JointRegion.tangent_from_unit`` (its mapping is set up once per region: the local
        minimisers call this ~10^5 times per search).
        """
        d = self.region.dim
        dq = self.region.tangent_from_unit(u[:d])
        if self.linear:
            return dq, None, None
        err = self.err_lo.copy()
        err[self.err_dims] += u[d:] * (self.err_hi - self.err_lo)[self.err_dims]
        return dq, err[: self.n], err[self.n :]

    def jacobians(self, q_err: np.ndarray | None, eta_err: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        if self.linear:
            return self.K, None  # type: ignore[return-value]
        _, phi_q, phi_eta = self.surface.evaluate(q_err, eta_err)  # type: ignore[arg-type]
        return phi_q, phi_eta

    def batch(self, U: np.ndarray) -> dict[str, np.ndarray]:
        """Evaluate at the points ``U`` ``(N, dim)``: extreme eigenvalues, gain rate, mu."""
        decoded = [self.decode(u) for u in U]
        qs = [self.region.configuration(self.robot, dq) for dq, _, _ in decoded]
        T = ev.factors(self.robot, qs, self.factor)
        self.count += len(qs)
        if self.linear:
            lam = ev.linear_lambda(self.K, T)  # type: ignore[arg-type]
            rate = ev.gain_rate(self.K, None, T)  # type: ignore[arg-type]
        else:
            jac = [self.jacobians(qe, ee) for _, qe, ee in decoded]
            phi_q = np.array([j[0] for j in jac])
            phi_eta = np.array([j[1] for j in jac])
            lam = ev.general_lambda(phi_q, phi_eta, T)
            rate = ev.gain_rate(phi_q, phi_eta, T)
        lam_min, lam_max, _ = ev.extreme_eigenvalues(lam)
        mu = 1.0 / np.linalg.norm(T, 2, axis=(1, 2)) ** 2  # lambda_min(M) = 1 / ||T||^2
        return {"lam_min": lam_min, "lam_max": lam_max, "rate": rate, "mu": mu}

    def extreme(self, u: np.ndarray, largest: bool = False) -> float:
        """lambda_min (or -lambda_max) of Lambda~ at one unit-cube point."""
        dq, q_err, eta_err = self.decode(u)
        T = MomentumTransform(self.robot, self.factor).factor_at(self.region.configuration(self.robot, dq)).T
        phi_q, phi_eta = self.jacobians(q_err, eta_err)
        A = phi_q @ T if phi_eta is None else phi_q @ T @ phi_eta.T
        w = np.linalg.eigvalsh(A + A.T)
        self.count += 1
        return float(-w[-1] if largest else w[0])


_LOCAL_METHODS = (
    ("SLSQP", {"maxiter": 200, "ftol": 1e-15}),
    ("Powell", {"xtol": 1e-10, "ftol": 1e-15, "maxfev": 4000}),
)
"""Local minimisers run from every start: a gradient method (finite differences) and a
derivative-free one, whose line searches reach other basins. (L-BFGS-B is avoided: in
scipy >= 1.15 its core calls multithreaded BLAS on tiny arrays and ran 4 to 15 times slower on
a loaded 2-core machine.)"""


def _refine(fun: Callable[[np.ndarray], float], starts: np.ndarray, dim: int) -> tuple[float, np.ndarray]:
    """Bounded local minimisation (SLSQP, then Powell) from each start; the best value and point."""
    best_val, best_u = math.inf, starts[0]
    bounds = [(0.0, 1.0)] * dim
    for u0 in starts:
        val0 = fun(u0)
        if val0 < best_val:
            best_val, best_u = val0, u0.copy()
        if dim == 0:
            continue
        for method, options in _LOCAL_METHODS:
            res = minimize(fun, u0, method=method, bounds=bounds, options=options)
            # Any solver status will do: a point is kept only for its (recomputed) value.
            u = np.clip(res.x, 0.0, 1.0)
            val = fun(u)
            if np.isfinite(val) and val < best_val:
                best_val, best_u = val, u
    return best_val, best_u


def refine_minima(
    robot: RobotModel, region: JointRegion, K: np.ndarray, factor: str, tangents: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""Local minima of :math:`\lambda_{\min}(K T + T^\top K^\top)` from each tangent point.

    Args:
        robot: The arm.
        region: The joint region (the minimisation stays inside it).
        K: Surface gain ``(nv, nv)``.
        factor: ``"cholesky"`` or ``"symmetric"``.
        tangents: Starting points ``(m, nv)`` in tangent coordinates.

    Returns:
        Values ``(m,)`` and the tangent points ``(m, nv)`` reached.
    """
    problem = _Problem(robot, region, LinearSurface(K), factor, None, None)
    values, points = [], []
    for dq in np.atleast_2d(tangents):
        u0 = np.clip(region.to_unit(dq), 0.0, 1.0)
        val, u = _refine(problem.extreme, u0[None], problem.dim)
        values.append(val)
        points.append(problem.decode(u)[0])
    return np.array(values), np.array(points)


def _check_arguments(robot: RobotModel, surface: SlidingSurface, factor: str, budget: object) -> CheckBudget:
    """Reject what :func:`check_surface` cannot check (its ``Raises`` section), in that order; the budget."""
    if not isinstance(robot, RobotModel):
        raise ModelError(f"check_surface needs a RobotModel, got {type(robot).__name__}")
    if not isinstance(surface, SlidingSurface):
        raise ParameterError(
            f"check_surface needs a SlidingSurface (e.g. LinearSurface(K)), got {type(surface).__name__}"
        )
    if surface.n != robot.nv:
        raise DimensionError("surface size", (robot.nv,), (surface.n,), f"{robot.name} has nv = {robot.nv}")
    if factor not in FACTORS:
        raise ParameterError(f"factor must be one of {FACTORS}, got {factor!r}")
    if budget is None:
        return CheckBudget()
    if not isinstance(budget, CheckBudget):
        raise ParameterError(f"budget must be a CheckBudget or None, got {type(budget).__name__}")
    return budget


@dataclass(frozen=True)
class _SampledMargin:
    """Steps 1 and 2 of the module docstring: what the samples and the local minimisation found.

    Attributes:
        values: At each of the N samples, arrays ``(N,)``: ``lam_min`` and ``lam_max`` of
            Lambda~ (1/s), ``rate`` (spectral radius of K T, 1/s) and ``mu`` (lambda_min(M)).
        margin: The smallest lambda_min found (samples and local minima), 1/s.
        worst_u: Where, as a point ``(dim,)`` of the unit cube.
        largest: The largest lambda_max found, 1/s.
        method: The samples and minimisations in words.
    """

    values: dict[str, np.ndarray]
    margin: float
    worst_u: np.ndarray
    largest: float
    method: str


def _sampled_margin(problem: _Problem, n_samples: int, n_refine: int, seed: int) -> _SampledMargin:
    """Sobol samples of the problem's cube, then SLSQP + Powell from ``n_refine`` low ones (and the two highest)."""
    region = problem.region
    U = ev.sobol_unit(problem.dim, n_samples, seed)
    values = problem.batch(U)
    lam_min = values["lam_min"]
    order = ev.spread_worst(U, lam_min, max(n_refine, 1))
    margin, worst_u = _refine(problem.extreme, U[order] if n_refine else U[order[:1]], problem.dim if n_refine else 0)
    top = np.argsort(values["lam_max"])[-2:]
    largest, _ = _refine(
        lambda u: problem.extreme(u, largest=True), U[top] if n_refine else U[top[-1:]], problem.dim if n_refine else 0
    )
    largest = max(-largest, float(values["lam_max"].max()))
    method = (
        f"{U.shape[0]} scrambled Sobol states (seed {seed}) over {region.dim} joint(s)"
        + ("" if problem.linear else f" and {problem.err_dims.size} error coordinate(s)")
        + f", SLSQP + Powell from {order.size if n_refine else 0} low samples"
    )
    return _SampledMargin(values=values, margin=margin, worst_u=worst_u, largest=largest, method=method)


def _certify(
    problem: _Problem,
    sampled: _SampledMargin,
    certify: bool,
    deadline: float | None,
    certificate_rtol: float,
    max_boxes: int,
) -> tuple[cert.Certificate, float, np.ndarray, str]:
    """Step 3: the certificate, or why none was attempted (:class:`~.certificate.SkipReason`).

    A branch and bound may find a box centre lower than the samples: then the margin and the
    worst point move there, and its boxes are counted in ``problem.count``.

    Returns:
        The certificate, the margin (1/s), the worst point ``(dim,)`` of the unit cube, and the
        method in words (with the boxes, if any).
    """
    robot, region, surface, factor = problem.robot, problem.region, problem.surface, problem.factor
    margin, worst_u, method = sampled.margin, sampled.worst_u, sampled.method
    bound = inertia_bound(robot, region) if problem.linear else None
    skip = cert.SkipReason
    if not certify:
        certificate = cert.not_attempted(skip.NOT_ASKED, "certify=False")
    elif not problem.linear:
        certificate = cert.not_attempted(
            skip.NONLINEAR_SURFACE,
            "nonlinear surface: Lambda~ depends on the Jacobians of phi over the error box, for which "
            "no rigorous bound is known to the checker",
        )
    elif margin <= 0:
        certificate = cert.not_attempted(
            skip.INFEASIBLE, f"infeasible: lambda_min = {margin:.6g} <= 0 at worst_q, a witness verify() recomputes"
        )
    elif bound is None:
        kinds = sorted({k for k in region.kinds if k == "other"})
        certificate = cert.not_attempted(
            skip.NO_INERTIA_BOUND,
            f"a joint kind without an inertia bound ({kinds}): only 1-DoF revolute, continuous, prismatic",
        )
    else:
        K = surface.K  # type: ignore[attr-defined]
        k = float(K[0, 0])
        if factor == "symmetric" and k > 0 and np.array_equal(K, k * np.eye(robot.nv)):
            certificate = cert.scalar_symmetric(k, bound)
        else:
            certificate = cert.branch_and_bound(
                robot,
                region,
                K,
                factor,
                bound,
                margin,
                deadline,
                rtol=certificate_rtol,
                max_boxes=int(max_boxes),
                estimate=(sampled.values["lam_min"], sampled.values["mu"]),
            )
            problem.count += certificate.n_boxes
            if certificate.n_boxes:
                method += f", branch and bound ({certificate.n_boxes} boxes)"
            if certificate.best_value < margin and certificate.best_tangent is not None:
                margin = certificate.best_value
                worst_u = region.to_unit(certificate.best_tangent)
    return certificate, margin, worst_u, method


def _result(
    problem: _Problem,
    sampled: _SampledMargin,
    certificate: cert.Certificate,
    margin: float,
    worst_u: np.ndarray,
    method: str,
    start: float,
    budget: CheckBudget | None = None,
) -> FeasibilityResult:
    """The :class:`FeasibilityResult` at the worst point ``worst_u`` ``(dim,)`` of the unit cube (arrays read-only).

    ``start`` is the ``time.perf_counter()`` of the check (for its wall time); ``budget`` what it spent.
    """
    robot, region, surface, factor = problem.robot, problem.region, problem.surface, problem.factor
    dq, q_err, eta_err = problem.decode(worst_u)
    worst_q = region.configuration(robot, dq)
    arrays = [worst_q, dq] + [a for a in (q_err, eta_err) if a is not None]
    for arr in arrays:
        arr.setflags(write=False)
    return FeasibilityResult(
        feasible=bool(margin > 0),
        margin=float(margin),
        worst_q=worst_q,
        worst_angles=dq,
        worst_q_err=q_err,
        worst_eta_err=eta_err,
        certificate=certificate,
        n_evaluated=int(problem.count),
        time_s=time.perf_counter() - start,
        factor=factor,
        method=method,
        largest_eigenvalue=float(sampled.largest),
        gain_rate=float(sampled.values["rate"].max()),
        region=region,
        surface=surface,
        robot=robot,
        budget=budget,
    )


def check_surface(
    robot: RobotModel,
    surface: SlidingSurface,
    factor: str = "cholesky",
    region: JointRegion | tuple[np.ndarray, np.ndarray] | None = None,
    *,
    q_err_bounds: Bounds = None,
    eta_err_bounds: Bounds = None,
    certify: bool = True,
    budget: CheckBudget | None = None,
) -> FeasibilityResult:
    r"""Check Assumption ``asm_positive_Lambda_Tracking`` for a surface over a region.

    Args:
        robot: The arm.
        surface: A :class:`LinearSurface` (:math:`\tilde\Lambda(q) = K T + T^\top K^\top`,
            a function of q only) or any :class:`SlidingSurface` (then also over the error box).
        factor: The momentum factor T(q): ``"cholesky"`` (the paper's) or ``"symmetric"`` (M^-1/2).
        region: A :class:`JointRegion`, ``(lower, upper)`` tangent coordinates ``(nv,)``
            around the neutral configuration (rad or m), or None for the URDF joint limits.
        q_err_bounds: Box of :math:`\tilde q` for a nonlinear surface: a half-width or
            ``(lower, upper)``, rad or m. Ignored for a linear surface.
        eta_err_bounds: Box of :math:`\tilde\eta`, likewise.
        certify: Attempt a certified lower bound.
        budget: The samples, local minimisations, seed, certificate boxes and tolerance and optional
            time limit (:class:`~pbsmc_robot.feasibility.budget.CheckBudget`); default its defaults.
            Without a time limit the result depends only on the inputs and the budget.

    Returns:
        A :class:`FeasibilityResult`; ``result.verify()`` recomputes the worst eigenvalue.

    Raises:
        ModelError: ``robot`` is not a RobotModel.
        DimensionError: The surface's size is not ``robot.nv``.
        ParameterError: Unknown factor, a budget that is not a CheckBudget, nonlinear surface
            without its error box.
    """
    start = time.perf_counter()
    budget = _check_arguments(robot, surface, factor, budget)
    deadline = None if budget.time_budget is None else start + float(budget.time_budget)
    if not isinstance(region, JointRegion):
        region = joint_region(robot, region)
    q_box = eta_box = None
    if not isinstance(surface, LinearSurface):
        q_box = _error_box(q_err_bounds, robot.nv, "q_err_bounds")
        eta_box = _error_box(eta_err_bounds, robot.nv, "eta_err_bounds")
    problem = _Problem(robot, region, surface, factor, q_box, eta_box)
    sampled = _sampled_margin(problem, budget.n_samples, budget.n_refine, budget.seed)  # 1. samples, 2. minimisation
    certificate, margin, worst_u, method = _certify(  # 3. certificate
        problem, sampled, certify, deadline, budget.certificate_rtol, budget.max_boxes
    )
    return _result(problem, sampled, certificate, margin, worst_u, method, start, budget)
