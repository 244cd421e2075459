r"""Certified lower bounds of :math:`\lambda_{\min}(\tilde\Lambda(q))` over a joint region.

Two routes, both rigorous, neither using the sampled minimum:

**Symmetric factor, K = kI.** Then :math:`\tilde\Lambda = 2k M^{-1/2}` and
:math:`\lambda_{\min}(\tilde\Lambda) = 2k/\sqrt{\lambda_{\max}(M)} \ge 2k/\sqrt{\lambda_{\max}(B)}`
with the chain-matrix bound of :mod:`pbsmc_robot.feasibility.inertia_bounds`, valid for every
configuration at once (:func:`scalar_symmetric`).

**Branch and bound (any factor, any K).** On a box with centre c and half-widths h, with
:math:`L_j \ge \|\partial M/\partial q_j\|` (inertia_bounds) and :math:`\mu_c = \lambda_{\min}(M(c))`:

.. math::
    \lambda_{\min}(M(q)) \ge \mu = \mu_c - \textstyle\sum_j h_j L_j \quad (\text{Weyl}),\qquad
    \|\partial T/\partial q_j\| \le \kappa L_j / \mu^{3/2},

with :math:`\kappa = 1/2` for :math:`T = M^{-1/2}` (:math:`R\dot R + \dot R R = \dot M`, whose
solution is bounded by :math:`\|\dot M\|/(2\sqrt{\mu})`, a Schur product with the positive
semidefinite matrix :math:`1/(\sqrt{w_i} + \sqrt{w_k})`) and :math:`\kappa = \sqrt{n/2}` for the
Cholesky factor (:math:`\dot T = -T Z`, :math:`Z = \mathrm{strict\_lower}(X) + \mathrm{diag}(X)/2`,
:math:`X = T^\top \dot M T`, so :math:`\|Z\|_2 \le \|Z\|_F \le \|X\|_F/\sqrt 2 \le \sqrt{n/2}\,\|X\|_2`).
Then, by Weyl's inequality along the segment from c,

.. math::
    \lambda_{\min}(\tilde\Lambda(q)) \ge \lambda_{\min}(\tilde\Lambda(c))
        - 2\|K\|_2 \frac{\kappa}{\mu^{3/2}} \sum_j h_j L_j
    \quad \text{for every } q \text{ in the box.}

Boxes are split (the coordinate with the largest :math:`h_j L_j`, in half) from the lowest
bound up, until every box's bound is within ``rtol`` of the sampled minimum, or the box budget
runs out (or the optional time limit), or the bound has been positive (feasibility proven) for
``tighten_boxes`` boxes. Without a time limit the outcome depends only on the inputs and the box
budgets: the same on a loaded machine as on an idle one.
The number of boxes grows like :math:`\prod_j (\text{width}_j L_j/\tau)` with
:math:`\tau \approx \varepsilon\mu^{3/2}/(\|K\|\kappa\, d)`: fine for the planar arm, far
beyond any budget for a 6- or 7-DoF arm whose wrist inertia is small; the number is estimated
first from the samples and the search not started when hopeless (status
``incomplete: budget``, with the estimate).

The outcome is a :class:`Certificate` whose :class:`CertificateStatus` is an enum with the
strings of the text and JSON output as values; why a certificate is incomplete or was not
attempted is a :class:`StopReason` or :class:`SkipReason`, never parsed from the detail text.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pbsmc_robot._enum import TextEnum
from pbsmc_robot.feasibility.inertia_bounds import InertiaBound
from pbsmc_robot.feasibility.region import JointRegion
from pbsmc_robot.model import RobotModel
from pbsmc_robot.transform import MomentumTransform


class CertificateStatus(TextEnum):
    """How a certification attempt ended; compares, hashes, prints and serialises as its value."""

    CERTIFIED = "certified"
    INCOMPLETE = "incomplete: budget"
    NOT_ATTEMPTED = "not attempted"
    REFUTED = "refuted"


class SkipReason(TextEnum):
    """Why a certificate was not attempted (the start of its detail text)."""

    NOT_ASKED = "certify=False"
    NONLINEAR_SURFACE = "nonlinear surface"
    INFEASIBLE = "infeasible"
    NO_INERTIA_BOUND = "a joint kind without an inertia bound"


class StopReason(TextEnum):
    """Why a branch and bound ended :attr:`~CertificateStatus.INCOMPLETE`."""

    NOT_STARTED = "not started"
    """The number of boxes it would need (estimated from the samples) is far beyond the budget."""
    BOX_BUDGET = "box budget"
    """``max_boxes`` boxes were evaluated."""
    TIME_LIMIT = "time limit"
    """The optional deadline passed."""


CERTIFIED = CertificateStatus.CERTIFIED
INCOMPLETE = CertificateStatus.INCOMPLETE
NOT_ATTEMPTED = CertificateStatus.NOT_ATTEMPTED
REFUTED = CertificateStatus.REFUTED


@dataclass(frozen=True)
class Certificate:
    r"""Outcome of a certification attempt.

    Attributes:
        status: :class:`CertificateStatus`: certified, incomplete (budget), not attempted, or
            refuted (a box centre with :math:`\lambda_{\min} \le 0` was found).
        lower_bound: Certified lower bound of :math:`\lambda_{\min}(\tilde\Lambda)` over the
            region, 1/s; ``-inf`` when none.
        detail: How the bound was obtained, or why not.
        n_boxes: Boxes evaluated by the branch and bound.
        covered: Fraction of the region's volume proven to have :math:`\lambda_{\min} > 0`.
        time_s: Time spent, s.
        best_value: Smallest :math:`\lambda_{\min}` at an evaluated box centre (inf if none).
        best_tangent: Tangent coordinates ``(nv,)`` of that centre, or None.
        skip: Why it was not attempted (status :attr:`~CertificateStatus.NOT_ATTEMPTED`), else None.
        stop: Why it is incomplete (status :attr:`~CertificateStatus.INCOMPLETE`), else None.
        boxes_needed: The estimated number of boxes (:func:`estimate_boxes`) when the branch
            and bound was not started for it (``nan`` otherwise).
        max_boxes: The box budget of the branch and bound (0: none was run).
    """

    status: CertificateStatus
    lower_bound: float
    detail: str
    n_boxes: int = 0
    covered: float = 0.0
    time_s: float = 0.0
    best_value: float = math.inf
    best_tangent: np.ndarray | None = field(default=None, repr=False)
    skip: SkipReason | None = None
    stop: StopReason | None = None
    boxes_needed: float = math.nan
    max_boxes: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", CertificateStatus(self.status))  # a status given by its value

    @property
    def certified(self) -> bool:
        """True if :attr:`lower_bound` is proven over the whole region."""
        return self.status is CertificateStatus.CERTIFIED

    @property
    def status_text(self) -> str:
        """The status as the text and JSON output write it: ``"not attempted: <detail>"`` or the status's value."""
        if self.status is CertificateStatus.NOT_ATTEMPTED:
            return f"{self.status.value}: {self.detail}"
        return self.status.value


def not_attempted(skip: SkipReason, why: str) -> Certificate:
    """A certificate that was not attempted: the reason, and the detail saying why (it starts with ``skip``'s value)."""
    return Certificate(status=NOT_ATTEMPTED, lower_bound=-math.inf, detail=why, skip=skip)


def scalar_symmetric(k: float, bound: InertiaBound) -> Certificate:
    r"""The closed-form certificate of the symmetric factor with :math:`K = kI`, :math:`k > 0`."""
    lower = 2.0 * k / math.sqrt(bound.lambda_max)
    detail = (
        f"symmetric factor with K = {k:.6g} I: Lambda~ = 2k M^-1/2 is positive definite at every q, "
        f"and lambda_min = 2k/sqrt(lambda_max(M)) >= 2k/sqrt({bound.lambda_max:.6g}) = {lower:.6g}, "
        "the bound on lambda_max(M) coming from the links' masses, inertias and chain lengths "
        "(valid for every configuration, no sampling)"
    )
    return Certificate(status=CERTIFIED, lower_bound=lower, detail=detail)


def estimate_boxes(
    values: np.ndarray,
    inertia_min: np.ndarray,
    half_widths: np.ndarray,
    derivative: np.ndarray,
    gain_norm: float,
    kappa: float,
) -> float:
    r"""Estimated number of branch-and-bound boxes, from sampled :math:`\lambda_{\min}` and :math:`\mu`.

    At a sample with value f and :math:`\mu`, boxes with :math:`h_j L_j \le \tau`,
    :math:`\tau = f\mu^{3/2}/(2\|K\|\kappa d)`, prove positivity; the region needs about
    :math:`\prod_j \max(1, w_j L_j/\tau)` of them. Returns the mean over the samples.
    """
    active = derivative * half_widths > 0
    d = int(active.sum())
    if d == 0:
        return 1.0
    positive = values > 0
    if not np.any(positive):
        return math.inf
    tau = values[positive] * inertia_min[positive] ** 1.5 / (2.0 * gain_norm * kappa * d)
    widths = (half_widths * derivative)[active]
    logs = np.sum(np.log(np.maximum(1.0, widths[None, :] / tau[:, None])), axis=1)
    top = logs.max()
    return float(math.exp(min(top + math.log(np.mean(np.exp(logs - top))), 700.0)))


@dataclass(frozen=True)
class _BoxBound:
    r"""The Weyl + Lipschitz bound of the module docstring on boxes of one region, for one K and factor.

    Attributes:
        robot: The arm.
        region: The joint region.
        K: Surface gain ``(nv, nv)``.
        factor: ``"cholesky"`` or ``"symmetric"``.
        kappa: :math:`\kappa`: 1/2 for the symmetric factor, :math:`\sqrt{n/2}` for Cholesky.
        gain_norm: :math:`\|K\|_2`.
        dims: The joints split: those not proven inactive, with a range of positive width.
        L: :math:`L_j \ge \|\partial M/\partial q_j\|` on ``dims``, zero elsewhere, shape ``(nv,)``.
        half: The region's half-widths on ``dims`` (rad or m), zero elsewhere, shape ``(nv,)``.
        volume: The region's volume over ``dims`` (1 when there are none).
    """

    robot: RobotModel
    region: JointRegion
    K: np.ndarray
    factor: str
    kappa: float
    gain_norm: float
    dims: list[int]
    L: np.ndarray
    half: np.ndarray
    volume: float

    @classmethod
    def over(cls, robot: RobotModel, region: JointRegion, K: np.ndarray, factor: str, bound: InertiaBound) -> _BoxBound:
        """The bound over ``region`` from the inertia bounds ``bound`` (its ``derivative``, the :math:`L_j`)."""
        n = robot.nv
        proven = set(region.structural_inactive)
        dims = [j for j in range(n) if j not in proven and region.upper[j] > region.lower[j]]
        L = np.zeros(n)
        L[dims] = bound.derivative[dims]
        half = np.zeros(n)
        half[dims] = 0.5 * (region.upper[dims] - region.lower[dims])
        return cls(
            robot=robot,
            region=region,
            K=K,
            factor=factor,
            kappa=0.5 if factor == "symmetric" else math.sqrt(n / 2.0),
            gain_norm=float(np.linalg.norm(K, 2)),
            dims=dims,
            L=L,
            half=half,
            volume=float(np.prod(2 * half[dims])) if dims else 1.0,
        )

    def evaluate(self, center: np.ndarray) -> tuple[float, float]:
        r""":math:`\lambda_{\min}(\tilde\Lambda(c))` (1/s) and :math:`\mu_c = \lambda_{\min}(M(c))` at a centre c."""
        q = self.region.configuration(self.robot, center)
        mu = float(np.linalg.eigvalsh(self.robot.inertia(q))[0])
        T = MomentumTransform(self.robot, self.factor).factor_at(q).T
        KT = self.K @ T
        return float(np.linalg.eigvalsh(KT + KT.T)[0]), mu

    def lower(self, value: float, mu: float, h: np.ndarray) -> float:
        r"""Lower bound of :math:`\lambda_{\min}(\tilde\Lambda)` over the box of half-widths ``h`` ``(nv,)``.

        ``value`` and ``mu`` are :meth:`evaluate` at its centre; ``-inf`` when the Weyl bound
        :math:`\mu = \mu_c - \sum_j h_j L_j` of :math:`\lambda_{\min}(M)` is not positive.
        """
        spread = float(h @ self.L)
        mu_box = mu - spread
        if mu_box <= 0:
            return -math.inf
        # The last term covers the rounding of the eigenvalues computed at the centre.
        return (
            value
            - 2.0 * self.gain_norm * self.kappa * spread / mu_box**1.5
            - 1e-12 * (abs(value) + 2.0 * self.gain_norm / math.sqrt(mu))
        )


def _not_started(
    boxes: _BoxBound, estimate: tuple[np.ndarray, np.ndarray], max_boxes: int, start: float
) -> Certificate | None:
    """The certificate of a hopeless branch and bound (:attr:`StopReason.NOT_STARTED`), else None.

    Hopeless: :func:`estimate_boxes` from ``estimate`` (``lambda_min`` and ``mu`` at samples)
    exceeds 30 times ``max_boxes``.
    """
    needed = estimate_boxes(estimate[0], estimate[1], boxes.half, boxes.L, boxes.gain_norm, boxes.kappa)
    affordable = float(max_boxes)
    if needed <= 30.0 * affordable:
        return None
    detail = (
        f"not started: the rigorous Lipschitz bound (kappa = {boxes.kappa:.3g}, ||K|| = {boxes.gain_norm:.4g}, "
        f"bounds of ||dM/dq_j|| up to {boxes.L.max():.3g}) needs about {needed:.1e} boxes over the "
        f"{len(boxes.dims)} joints that move M; the budget is {max_boxes} boxes"
    )
    return Certificate(
        status=INCOMPLETE,
        lower_bound=-math.inf,
        detail=detail,
        time_s=time.perf_counter() - start,
        stop=StopReason.NOT_STARTED,
        boxes_needed=needed,
        max_boxes=max_boxes,
    )


@dataclass
class _Search:
    r"""Where a branch and bound stopped.

    Attributes:
        heap: The open boxes ``(lower bound, counter, centre (nv,), half-widths (nv,))``, lowest bound first.
        best_value: Smallest :math:`\lambda_{\min}` at an evaluated centre, 1/s.
        best_center: That centre ``(nv,)``, tangent coordinates.
        n_boxes: Boxes evaluated.
        finished: Every open box's bound reached the target.
        timed_out: The deadline stopped it.
    """

    heap: list[tuple[float, int, np.ndarray, np.ndarray]]
    best_value: float
    best_center: np.ndarray
    n_boxes: int = 1
    finished: bool = False
    timed_out: bool = False


def _split_boxes(
    boxes: _BoxBound,
    center: np.ndarray,
    value: float,
    mu: float,
    target: float,
    deadline: float | None,
    max_boxes: int,
    tighten_boxes: int,
) -> _Search:
    """Split the lowest-bound box (its widest :math:`h_j L_j`, in half) until the target, a budget or a refutation.

    Starts from the whole region, centre ``center`` with ``value`` and ``mu`` evaluated there.
    """
    counter = 0
    search = _Search(
        heap=[(boxes.lower(value, mu, boxes.half), counter, center, boxes.half.copy())],
        best_value=value,
        best_center=center.copy(),
    )
    heap = search.heap
    positive_since = -1
    while heap:
        lb, _, c, h = heap[0]
        if lb >= target:
            search.finished = True
            break
        if lb > 0 and positive_since < 0:
            positive_since = search.n_boxes
        if search.n_boxes >= max_boxes or (positive_since >= 0 and search.n_boxes - positive_since >= tighten_boxes):
            break
        if deadline is not None and time.perf_counter() > deadline:
            search.timed_out = True
            break
        heapq.heappop(heap)
        j = int(np.argmax(h * boxes.L))
        h_child = h.copy()
        h_child[j] *= 0.5
        for sign in (-1.0, 1.0):
            child = c.copy()
            child[j] += sign * h_child[j]
            v, m = boxes.evaluate(child)
            search.n_boxes += 1
            counter += 1
            if v < search.best_value:
                search.best_value, search.best_center = v, child.copy()
            heapq.heappush(heap, (boxes.lower(v, m, h_child), counter, child, h_child))
        if search.best_value <= 0:
            break
    return search


def _outcome(boxes: _BoxBound, search: _Search, margin: float, max_boxes: int, elapsed: float) -> Certificate:
    """The certificate of a finished search: refuted, certified (bound > 0 everywhere) or incomplete."""
    dims, heap, n_boxes, best_value = boxes.dims, search.heap, search.n_boxes, search.best_value
    positive = sum(float(np.prod(2 * hh[dims])) for lb, _, _, hh in heap if lb > 0) if dims else 0.0
    covered = positive / boxes.volume if boxes.volume > 0 else 0.0
    global_lb = heap[0][0] if heap else -math.inf

    def outcome(
        status: CertificateStatus, lower_bound: float, detail: str, stop: StopReason | None = None
    ) -> Certificate:
        return Certificate(
            status=status,
            lower_bound=lower_bound,
            detail=detail,
            n_boxes=n_boxes,
            covered=covered,
            time_s=elapsed,
            best_value=best_value,
            best_tangent=search.best_center,
            stop=stop,
            max_boxes=max_boxes,
        )

    if best_value <= 0:
        return outcome(REFUTED, -math.inf, f"a box centre has lambda_min = {best_value:.6g} <= 0")
    how = (
        f"branch and bound over {len(dims)} joint(s), {n_boxes} boxes, Weyl + Lipschitz bound of T "
        f"(kappa = {boxes.kappa:.3g}) from rigorous bounds of ||dM/dq_j|| (Bernstein/Markov on the chain-matrix bound)"
    )
    if global_lb > 0:
        tight = "within tolerance of" if search.finished else "short of"
        detail = (
            f"lambda_min >= {global_lb:.6g} over the whole region ({tight} the sampled minimum {margin:.6g}); {how}"
        )
        return outcome(CERTIFIED, global_lb, detail)
    stop = StopReason.TIME_LIMIT if search.timed_out else StopReason.BOX_BUDGET
    why = "the time limit stopped it" if search.timed_out else f"the box budget ({max_boxes}) ran out"
    detail = f"{why} after {n_boxes} boxes with {100 * covered:.3g}% of the region's volume proven positive; {how}"
    return outcome(INCOMPLETE, -math.inf, detail, stop)


def branch_and_bound(
    robot: RobotModel,
    region: JointRegion,
    K: np.ndarray,
    factor: str,
    bound: InertiaBound,
    margin: float,
    deadline: float | None = None,
    *,
    rtol: float = 1e-2,
    max_boxes: int = 50000,
    tighten_boxes: int = 20000,
    estimate: tuple[np.ndarray, np.ndarray] | None = None,
) -> Certificate:
    """Run the branch and bound of the module docstring for at most ``max_boxes`` boxes.

    Args:
        robot: The arm.
        region: The joint region.
        K: Surface gain ``(nv, nv)``.
        factor: ``"cholesky"`` or ``"symmetric"``.
        bound: Inertia bounds over ``region``.
        margin: The sampled minimum (the target the bound tries to reach within ``rtol``).
        deadline: Optional ``time.perf_counter()`` value at which to stop (said in the detail);
            without it the outcome depends only on the inputs and the box budgets.
        rtol: Stop when the lower bound is within ``rtol * margin`` of ``margin``.
        max_boxes: Boxes evaluated at most.
        tighten_boxes: Boxes spent at most on tightening once the bound is positive.
        estimate: ``(lambda_min, mu)`` at samples, to decide whether to start at all.
    """
    start = time.perf_counter()
    boxes = _BoxBound.over(robot, region, K, factor, bound)
    center = region.middle.copy()
    value, mu = boxes.evaluate(center)
    if estimate is not None:
        hopeless = _not_started(boxes, estimate, max_boxes, start)
        if hopeless is not None:
            return hopeless
    target = margin - rtol * abs(margin)
    search = _split_boxes(boxes, center, value, mu, target, deadline, max_boxes, tighten_boxes)
    elapsed = time.perf_counter() - start
    return _outcome(boxes, search, margin, max_boxes, elapsed)
