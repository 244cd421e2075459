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
:meth:`gradient` in Python; controllers then take their general (slower) path.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.exceptions import DimensionError, ParameterError

NORM = 0
L1L2 = 1
QUADRATIC = 2
PYTHON = -1

# The norm kernel divides by max|sigma_i| so that tiny sigma neither underflows nor
# overflows (see pbsmc_robot._jit: no fast-math).


@inline_jit
def _pow(x, e):
    """x**e with the exponents of common potentials (0, 1/2, 1, 2) done without pow."""
    if e == 1.0:
        return x
    if e == 0.0:
        return 1.0
    if e == 2.0:
        return x * x
    if e == 0.5:
        return np.sqrt(x)
    return x**e


@inline_jit
def _norm_potential_grad(k, r, s, sigma, out):
    n = sigma.shape[0]
    scale = 0.0
    for i in range(n):
        a = abs(sigma[i])
        if a > scale:
            scale = a
    if scale == 0.0:
        for i in range(n):
            out[i] = 0.0
        return 0.0
    if np.isinf(s):
        count = 0
        for i in range(n):
            if abs(sigma[i]) == scale:
                count += 1
        coef = k * r * _pow(scale, r - 1.0) / count
        for i in range(n):
            out[i] = coef * np.sign(sigma[i]) if abs(sigma[i]) == scale else 0.0
        return k * _pow(scale, r)
    # Work with sigma / scale throughout: ||sigma||_s = scale * nrm, nrm in [1, n^(1/s)].
    # Forming the product scale * nrm would lose all relative precision for subnormal
    # sigma (e.g. 5e-324 * sqrt(2) rounds to 5e-324), which skews the gradient direction.
    acc = 0.0
    for i in range(n):
        acc += _pow(abs(sigma[i]) / scale, s)
    nrm = _pow(acc, 1.0 / s)
    coef = k * r * _pow(scale, r - 1.0) * _pow(nrm, r - 1.0)
    for i in range(n):
        a = abs(sigma[i])
        out[i] = coef * _pow((a / scale) / nrm, s - 1.0) * np.sign(sigma[i]) if a > 0.0 else 0.0
    return k * _pow(scale, r) * _pow(nrm, r)


@inline_jit
def potential_gradient(kind, params, sigma, out):
    r"""Write :math:`\nabla_\sigma U(\sigma)` into ``out`` and return :math:`U(\sigma)`.

    Args:
        kind: ``NORM`` (params ``[k, r, s]``), ``L1L2`` (params ``[alpha, beta]``) or
            ``QUADRATIC`` (params ``[k]``).
        params: Parameters, see ``kind``.
        sigma: Sliding variable ``(n,)``.
        out: Gradient output ``(n,)``.
    """
    if kind == NORM:
        return _norm_potential_grad(params[0], params[1], params[2], sigma, out)
    if kind == QUADRATIC:
        value = 0.0
        for i in range(sigma.shape[0]):
            value += 0.5 * params[0] * sigma[i] * sigma[i]
            out[i] = params[0] * sigma[i]
        return value
    alpha = params[0]
    beta = params[1]
    value = 0.0
    for i in range(sigma.shape[0]):
        value += alpha * abs(sigma[i]) + 0.5 * beta * sigma[i] * sigma[i]
        out[i] = alpha * np.sign(sigma[i]) + beta * sigma[i]
    return value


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
    def params(self) -> np.ndarray:
        """Parameter vector passed to the compiled kernel (empty for Python potentials)."""
        return np.zeros(0)

    @property
    def is_smooth(self) -> bool:
        """Whether U is continuously differentiable (the KPES law, Lemma 1, warns when it is not)."""
        return False


class _CompiledPotential(Potential):
    def value(self, sigma: np.ndarray) -> float:
        sigma = _as_sigma(sigma)
        return float(potential_gradient(self.kind, self.params, sigma, np.empty_like(sigma)))

    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        sigma = _as_sigma(sigma)
        out = np.empty_like(sigma)
        potential_gradient(self.kind, self.params, sigma, out)
        return out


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
        self._params = np.array([k, r, s])

    @property
    def params(self) -> np.ndarray:
        return self._params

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
        self._params = np.array([alpha, beta])

    @property
    def params(self) -> np.ndarray:
        return self._params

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
        self._params = np.array([k])

    @property
    def params(self) -> np.ndarray:
        return self._params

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
