r"""Artificial potentials :math:`U(\sigma)` of the sliding variable.

Theorem 1 (``thm_stabilization``) and Theorem 2 (``thm_tracking``) need U positive
definite with :math:`\|\nabla U(\sigma)\| \ge c\,U(\sigma)^\rho`, :math:`0 \le \rho < 1/2`
(Assumption ``asm_U``). The paper's families, both provided here:

* ``norm-potential``: :math:`U = k\|\sigma\|_s^r` with :math:`k > 0`, :math:`1 \le r < 2`,
  :math:`s \ge 1` (``s = inf`` allowed). :math:`r = 1` gives a discontinuous,
  sliding-mode input; :math:`r > 1` a continuous one with less chattering.
* :math:`U = \alpha\|\sigma\|_1 + \tfrac{\beta}{2}\|\sigma\|^2` with :math:`\alpha, \beta > 0`.

Gradients are finite everywhere: at :math:`\sigma = 0` the zero (sub)gradient is
returned, and the norm is computed with scaling so that tiny :math:`\sigma` gives
no overflow or NaN. The value and gradient run in compiled code (numba); the
controllers call the same functions inside their control step.

A user potential subclasses :class:`Potential` and implements :meth:`value` and
:meth:`gradient` in Python; controllers then take their general (slower) path. Under the
implicit law (:class:`~pbsmc_robot.discretization.ImplicitStep`) they call its :meth:`Potential.proximal`,
whose default solves the backward-Euler step numerically (scipy) for a convex, continuously
differentiable U; a potential with kinks overrides it with its exact solver. A new compiled
potential instead takes a ``kind`` code and a branch in :mod:`pbsmc_robot.kernels.potentials`
and a solver in :mod:`pbsmc_robot.kernels.implicit` (docs/architecture.md).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.kernels.potentials import L1L2, NORM, PYTHON, QUADRATIC, potential_gradient, potential_record

__all__ = [
    "L1L2",
    "NORM",
    "PYTHON",
    "QUADRATIC",
    "L1L2Potential",
    "NormPotential",
    "Potential",
    "QuadraticPotential",
    "potential_gradient",
]


class Potential(ABC):
    r"""Base class of potentials :math:`U(\sigma)` (Assumption ``asm_U``)."""

    #: Kernel code for compiled potentials; ``PYTHON`` for user subclasses.
    kind: int = PYTHON

    @abstractmethod
    def value(self, sigma: np.ndarray) -> float:
        r""":math:`U(\sigma)` (J, the units of :math:`\|\eta\|^2`)."""

    @abstractmethod
    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        r""":math:`\nabla_\sigma U(\sigma)`, shape ``(n,)``."""

    @property
    def record(self) -> np.void:
        """The kernels' record of this potential (:data:`pbsmc_robot.kernels.potentials.POTENTIAL`; kind only here)."""
        return potential_record(self.kind)

    @property
    def is_smooth(self) -> bool:
        """Whether U is continuously differentiable (the KPES law, Lemma 1, warns when it is not)."""
        return False

    def proximal(self, w: np.ndarray, Lambda: np.ndarray, horizon: float) -> tuple[np.ndarray, np.ndarray]:
        r"""The implicit reaching step: x and g with :math:`x = w - h'\Lambda g`, :math:`g \in \partial U(x)`.

        Equivalently :math:`x = \arg\min_y U(y) + \tfrac12\|y - w\|^2_{(h'\Lambda)^{-1}}`
        (docs/math.md, "The implicit reaching step"). The implicit law calls it at every step with
        its metric (:math:`\tilde\Lambda` or its positive part: symmetric positive definite).

        The default, for a convex and continuously differentiable U written in Python: scipy's
        BFGS on that objective from w, polished by a root of the optimality condition
        :math:`\Lambda^{-1}(y - w)/h' + \nabla U(y) = 0` (MINPACK's ``hybr``); then
        :math:`g = \Lambda^{-1}(w - x)/h'`, so the step's equation holds to rounding. A few
        milliseconds per call: a potential that needs speed, or has kinks (where the root is not
        smooth), overrides this with its exact solver; the library's potentials do.

        Args:
            w: Start point, ``(n,)`` (the controller's :math:`\sigma_k + h'\hat d_k`).
            Lambda: The metric, symmetric positive definite ``(n, n)``.
            horizon: :math:`h' > 0`, s.

        Returns:
            ``(x, g)``, each ``(n,)``.
        """
        return _numerical_proximal(self, w, Lambda, horizon)


def _numerical_proximal(
    potential: Potential, w: np.ndarray, Lambda: np.ndarray, horizon: float
) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`Potential.proximal`'s default (scipy, imported here: the core loads it only when used)."""
    from scipy import linalg, optimize

    w = np.ascontiguousarray(w, dtype=float)
    lam = 0.5 * (np.asarray(Lambda, dtype=float) + np.asarray(Lambda, dtype=float).T)
    factor = linalg.cho_factor(lam)
    h = float(horizon)

    def objective(y: np.ndarray) -> tuple[float, np.ndarray]:
        metric_step = linalg.cho_solve(factor, y - w) / h
        return potential.value(y) + 0.5 * float((y - w) @ metric_step), np.asarray(potential.gradient(y)) + metric_step

    def optimality(y: np.ndarray) -> np.ndarray:
        # Lambda (Lambda^-1 (y - w) / h + grad U(y)) h: the same condition, scaled like y.
        return y - w + h * (lam @ np.asarray(potential.gradient(y), dtype=float))

    gradient_scale = float(np.abs(np.asarray(potential.gradient(w), dtype=float)).max(initial=0.0))
    start = optimize.minimize(objective, w, jac=True, method="BFGS", options={"gtol": 1e-9 * gradient_scale})
    root = optimize.root(optimality, start.x, method="hybr", options={"xtol": 1e-15})
    x = root.x if np.abs(optimality(root.x)).max() <= np.abs(optimality(start.x)).max() else start.x
    return x, linalg.cho_solve(factor, w - x) / h


class _CompiledPotential(Potential):
    _record: np.void

    @property
    def record(self) -> np.void:
        return self._record

    def value(self, sigma: np.ndarray) -> float:
        sigma = _as_sigma(sigma)
        return float(potential_gradient(self._record, sigma, np.empty_like(sigma)))

    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        sigma = _as_sigma(sigma)
        out = np.empty_like(sigma)
        potential_gradient(self._record, sigma, out)
        return out

    def proximal(self, w: np.ndarray, Lambda: np.ndarray, horizon: float) -> tuple[np.ndarray, np.ndarray]:
        """The exact compiled solver the controllers run (:func:`pbsmc_robot.implicit.reaching_step`)."""
        from pbsmc_robot.implicit import reaching_step

        step = reaching_step(self, w, Lambda, horizon)
        return step.x, step.g


class NormPotential(_CompiledPotential):
    r"""``norm-potential``: :math:`U(\sigma) = k\|\sigma\|_s^r`.

    .. math::
        \nabla_\sigma U = k r \|\sigma\|_s^{r-1}
        \left(\frac{|\sigma_i|}{\|\sigma\|_s}\right)^{s-1} \mathrm{sgn}\,\sigma_i ,

    and for :math:`s = \infty` the (averaged) subgradient of the max-norm.

    Args:
        k: Gain :math:`k > 0`.
        r: Power :math:`1 \le r < 2` (r = 1: sliding mode; r > 1: smooth).
        s: Norm order :math:`s \ge 1` (``float("inf")`` allowed).

    Raises:
        ParameterError: Outside Assumption ``asm_U`` (k > 0, 1 <= r < 2, s >= 1).
    """

    kind = NORM

    def __init__(self, k: float, r: float = 1.0, s: float = 2.0) -> None:
        k, r, s = float(k), float(r), float(s)
        if not (math.isfinite(k) and k > 0.0):
            raise ParameterError(f"NormPotential needs k > 0 (Assumption asm_U), got k={k}")
        if not (1.0 <= r < 2.0):
            raise ParameterError(f"NormPotential needs 1 <= r < 2 (Assumption asm_U: rho = (r-1)/r < 1/2), got r={r}")
        if not (s >= 1.0):
            raise ParameterError(f"NormPotential needs s >= 1 (a norm), got s={s}")
        self.k, self.r, self.s = k, r, s
        self._record = potential_record(NORM, k=k, r=r, s=s)

    @property
    def is_smooth(self) -> bool:
        return False

    def __repr__(self) -> str:
        return f"NormPotential(k={self.k}, r={self.r}, s={self.s})"


class L1L2Potential(_CompiledPotential):
    r""":math:`U(\sigma) = \alpha\|\sigma\|_1 + \tfrac{\beta}{2}\|\sigma\|^2` (after ``norm-potential``).

    Gradient :math:`\alpha\,\mathrm{sgn}\,\sigma + \beta\sigma` (zero subgradient at 0).

    Raises:
        ParameterError: Unless alpha > 0 and beta > 0.
    """

    kind = L1L2

    def __init__(self, alpha: float, beta: float) -> None:
        alpha, beta = float(alpha), float(beta)
        if not (math.isfinite(alpha) and alpha > 0.0 and math.isfinite(beta) and beta > 0.0):
            raise ParameterError(f"L1L2Potential needs alpha > 0 and beta > 0, got alpha={alpha}, beta={beta}")
        self.alpha, self.beta = alpha, beta
        self._record = potential_record(L1L2, alpha=alpha, beta=beta)

    def __repr__(self) -> str:
        return f"L1L2Potential(alpha={self.alpha}, beta={self.beta})"


class QuadraticPotential(_CompiledPotential):
    r"""Smooth :math:`U(\sigma) = \tfrac{k}{2}\|\sigma\|^2` (r = 2, outside ``asm_U``).

    Not a sliding-mode potential (no finite-time reaching), but the natural smooth
    choice for the KPES law of Lemma 1 (``General_KPES_input``).
    """

    kind = QUADRATIC

    def __init__(self, k: float) -> None:
        k = float(k)
        if not (math.isfinite(k) and k > 0.0):
            raise ParameterError(f"QuadraticPotential needs k > 0, got k={k}")
        self.k = k
        self._record = potential_record(QUADRATIC, k=k)

    @property
    def is_smooth(self) -> bool:
        return True

    def __repr__(self) -> str:
        return f"QuadraticPotential(k={self.k})"


def _as_sigma(sigma: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(sigma, dtype=float)
    if arr.ndim != 1:
        raise DimensionError("sigma", "(n,)", arr.shape)
    return arr
