r"""The gain design problem over a sample set, solved by linear programs (Kelley's cutting planes).

Over sampled factors :math:`T_1, \dots, T_N`, the worst margin
:math:`g(K) = \min_i \lambda_{\min}(K T_i + T_i^\top K^\top)` is **concave** in K (a minimum of
smallest eigenvalues of linear functions of K), and so the design problems

* ``"norm"``: maximise :math:`g(K)` subject to :math:`\|K\|_2 \le 1` (the margin per unit gain),
* ``"rate"``: maximise :math:`g(K)` subject to :math:`\lambda_{\max}(K T_i + T_i^\top K^\top) \le 1`
  for all i (the margin per unit of the fastest reaching rate),

are convex, over K in a linear space (scalar :math:`kI`, diagonal, lower-triangular, full).
Each eigenvalue constraint is the intersection of the linear ones
:math:`2 v^\top K T_i v \ge t` over unit vectors v, and the norm the intersection of
:math:`u^\top K w \le 1`; the program keeps a pool of these *cuts*, solves the linear program
(``scipy.optimize.linprog``, HiGHS) inside a trust region around the best K so far, evaluates
the true :math:`g` at the answer, and adds the cuts of the worst samples. The LP value over
all cuts without the trust region is an upper bound of the sampled optimum (reported).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from pbsmc_robot.exceptions import ParameterError

STRUCTURES = ("scalar", "diagonal", "lower", "full")
"""Gain structures: k I, diag(k), lower-triangular, full."""

OBJECTIVES = ("norm", "rate")
"""Design objectives: worst margin per unit ||K||_2, or per unit of lambda_max(Lambda~)."""


def gain_basis(structure: str, n: int) -> np.ndarray:
    """Basis ``(p, n, n)`` of the gain matrices of a structure.

    Raises:
        ParameterError: Unknown structure.
    """
    if structure == "scalar":
        return np.eye(n)[None]
    if structure == "diagonal":
        pairs = [(i, i) for i in range(n)]
    elif structure == "lower":
        pairs = [(i, j) for i in range(n) for j in range(i + 1)]
    elif structure == "full":
        pairs = [(i, j) for i in range(n) for j in range(n)]
    else:
        raise ParameterError(f"structure must be one of {STRUCTURES}, got {structure!r}")
    basis = np.zeros((len(pairs), n, n))
    for p, (i, j) in enumerate(pairs):
        basis[p, i, j] = 1.0
    return basis


def project(basis: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Coordinates of the orthogonal projection of K on the span of ``basis``, shape ``(p,)``."""
    return np.einsum("pab,ab->p", basis, K) / np.einsum("pab,pab->p", basis, basis)


@dataclass(frozen=True)
class CuttingPlaneSolution:
    r"""Best gain found for the sampled problem.

    Attributes:
        K: The gain ``(n, n)``, normalised: :math:`\|K\|_2 = 1` (``"norm"``) or
            :math:`\max_i \lambda_{\max}(\tilde\Lambda_i) = 1` (``"rate"``).
        value: :math:`g(K)`, the worst sampled margin of that K.
        upper_bound: LP bound on the sampled optimum (inf if the last LP failed).
        iterations: Linear programs solved.
        n_cuts: Cuts in the pool at the end.
        status: ``"converged"``, ``"time limit"`` (only with a deadline), ``"iteration limit"`` or the LP's failure.
    """

    K: np.ndarray
    value: float
    upper_bound: float
    iterations: int
    n_cuts: int
    status: str


class MarginProgram:
    """The design problem of the module docstring over a growing set of sampled factors.

    Args:
        structure: ``"scalar"``, ``"diagonal"``, ``"lower"`` or ``"full"``.
        objective: ``"norm"`` or ``"rate"``.
        n: Number of joints.
    """

    def __init__(self, structure: str, objective: str, n: int) -> None:
        if objective not in OBJECTIVES:
            raise ParameterError(f"objective must be one of {OBJECTIVES}, got {objective!r}")
        self.basis = gain_basis(structure, n)
        self.structure, self.objective, self.n = structure, objective, n
        self.T = np.zeros((0, n, n))
        self._rows: list[np.ndarray] = []  # a row [coef (p), coef_t] with row . [z, t] <= rhs
        self._rhs: list[float] = []

    def add_samples(self, T: np.ndarray) -> None:
        """Add sampled factors ``(N, n, n)``."""
        self.T = np.concatenate([self.T, np.asarray(T, dtype=float).reshape(-1, self.n, self.n)])

    def gain(self, z: np.ndarray) -> np.ndarray:
        """K from its coordinates ``(p,)``."""
        return np.einsum("p,pab->ab", z, self.basis)

    def evaluate(self, K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Eigen-extremes of Lambda~ at every sample: lambda_min, its vectors, lambda_max, its vectors."""
        KT = K @ self.T
        w, V = np.linalg.eigh(KT + np.swapaxes(KT, 1, 2))
        return w[:, 0], V[:, :, 0], w[:, -1], V[:, :, -1]

    def _measure(self, K: np.ndarray) -> tuple[np.ndarray, float, tuple[np.ndarray, ...]]:
        """Normalised K, its g, and the eigen-extremes of the unnormalised K (one eigh)."""
        extremes = self.evaluate(K)
        scale = float(np.linalg.norm(K, 2)) if self.objective == "norm" else float(extremes[2].max())
        if not (scale > 0 and math.isfinite(scale)):
            return K, -math.inf, extremes
        return K / scale, float(extremes[0].min()) / scale, extremes

    def _cut_min(self, i: int, v: np.ndarray) -> None:
        # t - 2 v^T K T_i v <= 0
        coef = 2.0 * np.einsum("pab,a,b->p", self.basis, v, self.T[i] @ v)
        self._rows.append(np.concatenate([-coef, [1.0]]))
        self._rhs.append(0.0)

    def _cut_max(self, i: int, u: np.ndarray) -> None:
        # 2 u^T K T_i u <= 1
        coef = 2.0 * np.einsum("pab,a,b->p", self.basis, u, self.T[i] @ u)
        self._rows.append(np.concatenate([coef, [0.0]]))
        self._rhs.append(1.0)

    def _cut_norm(self, K: np.ndarray) -> None:
        # u^T K w <= 1 for the top singular pair of K
        U, _, Wt = np.linalg.svd(K)
        coef = np.einsum("pab,a,b->p", self.basis, U[:, 0], Wt[0])
        self._rows.append(np.concatenate([coef, [0.0]]))
        self._rhs.append(1.0)

    def _add_cuts(self, K: np.ndarray, extremes: tuple[np.ndarray, ...], per_round: int) -> None:
        """Cuts at K (unnormalised) from its eigen-extremes: worst samples, violated norm or rate."""
        lam_min, v_min, lam_max, v_max = extremes
        for i in np.argsort(lam_min)[:per_round]:
            self._cut_min(int(i), v_min[i])
        if self.objective == "norm":
            if np.linalg.norm(K, 2) > 1.0 + 1e-9:
                self._cut_norm(K)
        else:
            for i in np.argsort(lam_max)[::-1][:per_round]:
                if lam_max[i] > 1.0 + 1e-9:
                    self._cut_max(int(i), v_max[i])

    def _prune(self, z: np.ndarray, t: float, keep: int) -> None:
        if len(self._rows) <= keep:
            return
        A = np.array(self._rows)
        slack = np.array(self._rhs) - A @ np.concatenate([z, [t]])
        order = np.argsort(slack)[:keep]
        self._rows = [self._rows[k] for k in order]
        self._rhs = [self._rhs[k] for k in order]

    def _lp(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float] | str:
        p = self.basis.shape[0]
        cost = np.zeros(p + 1)
        cost[-1] = -1.0
        bounds = [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)] + [(None, None)]
        res = linprog(cost, A_ub=np.array(self._rows), b_ub=np.array(self._rhs), bounds=bounds, method="highs")
        if res.status != 0 or res.x is None:
            return f"LP failed ({res.status}: {res.message})"
        return res.x[:p], float(res.x[-1])

    def _best_guess(self, guesses: list[np.ndarray], per_round: int) -> tuple[np.ndarray, float]:
        """The best of ``guesses`` ``(n, n)``, projected on the structure: normalised coordinates ``(p,)`` and g.

        Every usable guess adds its cuts to the pool.

        Raises:
            ParameterError: No guess is usable (all zero or not finite).
        """
        best_z, best_g = None, -math.inf
        for guess in guesses:
            z = project(self.basis, np.asarray(guess, dtype=float))
            Kn, g, extremes = self._measure(self.gain(z))
            if not math.isfinite(g):
                continue
            # Eigenvectors do not change with the scale: the normalised K's cuts are these.
            self._add_cuts(self.gain(z), extremes, per_round)
            if g > best_g:
                best_z, best_g = project(self.basis, Kn), g
        if best_z is None:
            raise ParameterError("no usable starting gain (all guesses are zero or not finite)")
        return best_z, best_g

    def _global_box(self, z: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """The box the coordinates stay in: its half-size and bounds ``(p,)``.

        1 for ``"norm"`` (the norm bounds every coordinate), else 10 times the largest coordinate
        of the normalised starting gain ``z``; a scalar gain stays non-negative.
        """
        if self.objective == "norm":
            box = 1.0
        else:
            box = 10.0 * float(np.abs(z).max())
        lo_global, hi_global = np.full(z.size, -box), np.full(z.size, box)
        if self.structure == "scalar":
            lo_global[:] = 0.0
        return box, lo_global, hi_global

    def solve(
        self,
        guesses: list[np.ndarray],
        deadline: float | None = None,
        *,
        rtol: float = 1e-3,
        max_iterations: int = 400,
        per_round: int = 10,
        max_cuts: int = 2500,
    ) -> CuttingPlaneSolution:
        """Maximise the objective from the best of ``guesses`` (deterministic but for ``deadline``).

        Args:
            guesses: Starting gains ``(n, n)``, projected on the structure.
            deadline: Optional ``time.perf_counter()`` value at which to stop (status "time limit");
                without it the result depends only on the samples and the limits below.
            rtol: Stop when the LP promises less than this relative improvement.
            max_iterations: Linear programs at most.
            per_round: Cuts added per sample kind and iteration.
            max_cuts: Size of the cut pool (the slackest cuts are dropped).
        """
        if self.T.shape[0] == 0:
            raise ParameterError("MarginProgram.solve needs samples (add_samples)")
        best_z, best_g = self._best_guess(guesses, per_round)
        box, lo_global, hi_global = self._global_box(best_z)
        radius = 0.5 * box
        status = "iteration limit"
        iterations = 0
        for iterations in range(1, max_iterations + 1):  # noqa: B007
            if deadline is not None and time.perf_counter() > deadline:
                status = "time limit"
                break
            lo = np.maximum(lo_global, best_z - radius)
            hi = np.minimum(hi_global, best_z + radius)
            out = self._lp(lo, hi)
            if isinstance(out, str):
                status = out
                break
            z, t = out
            Kc = self.gain(z)
            Kn, g, extremes = self._measure(Kc)
            self._add_cuts(Kc, extremes, per_round)
            promised = t - best_g
            if g > best_g:
                gained = g - best_g
                best_z, best_g = project(self.basis, Kn), g
                if gained > 0.5 * promised:
                    radius = min(2.0 * radius, box)
            else:
                radius *= 0.7
            if promised <= rtol * max(abs(best_g), 1e-12) or radius < 1e-6 * box:
                status = "converged"
                break
            self._prune(best_z, best_g, max_cuts)
        upper = self._lp(lo_global, hi_global)
        upper_bound = upper[1] if not isinstance(upper, str) else math.inf
        return CuttingPlaneSolution(
            K=self.gain(best_z),
            value=best_g,
            upper_bound=max(upper_bound, best_g),
            iterations=iterations,
            n_cuts=len(self._rows),
            status=status,
        )
