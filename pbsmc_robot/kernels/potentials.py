r"""The compiled potentials: their typed record and :math:`\nabla U` (one branch per kind).

A potential reaches the kernels as one record of dtype :data:`POTENTIAL` with named fields
(``kind``, ``k``, ``r``, ``s``, ``alpha``, ``beta``): :func:`potential_gradient` and the
implicit step's solvers (:mod:`pbsmc_robot.kernels.implicit`) read the fields by name.
A potential written in Python has ``kind = PYTHON`` and never reaches these branches: the
controllers evaluate it in Python between the compiled kernels (docs/architecture.md).

The norm kernel divides by max|sigma_i| so that tiny sigma neither underflows nor
overflows (see :mod:`pbsmc_robot._jit`: no fast-math).
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit

NORM = 0
"""``norm-potential``: :math:`k\\|\\sigma\\|_s^r` (fields k, r, s)."""
L1L2 = 1
r""":math:`\alpha\|\sigma\|_1 + \beta\|\sigma\|^2/2` (fields alpha, beta)."""
QUADRATIC = 2
r""":math:`k\|\sigma\|^2/2` (field k)."""
PYTHON = -1
"""A potential evaluated in Python (no compiled branch)."""

POTENTIAL = np.dtype(
    [
        ("kind", np.int64),
        ("k", np.float64),
        ("r", np.float64),
        ("s", np.float64),
        ("alpha", np.float64),
        ("beta", np.float64),
    ],
    align=True,
)
"""The record of one potential, read by the kernels (:func:`potential_record`)."""


def potential_record(kind: int, **fields: float) -> np.void:
    """One :data:`POTENTIAL` record (a writable ``np.void``): ``kind`` and the named fields, the others 0."""
    record = np.zeros(1, dtype=POTENTIAL)
    record["kind"] = kind
    for name, value in fields.items():
        record[name] = value
    return record[0]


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
def potential_gradient(potential, sigma, out):
    r"""Write :math:`\nabla_\sigma U(\sigma)` into ``out`` and return :math:`U(\sigma)`.

    Args:
        potential: One :data:`POTENTIAL` record: ``NORM`` (k, r, s), ``L1L2`` (alpha, beta)
            or ``QUADRATIC`` (k).
        sigma: Sliding variable ``(n,)``.
        out: Gradient output ``(n,)``.
    """
    if potential.kind == NORM:
        return _norm_potential_grad(potential.k, potential.r, potential.s, sigma, out)
    if potential.kind == QUADRATIC:
        k = potential.k
        value = 0.0
        for i in range(sigma.shape[0]):
            value += 0.5 * k * sigma[i] * sigma[i]
            out[i] = k * sigma[i]
        return value
    alpha = potential.alpha
    beta = potential.beta
    value = 0.0
    for i in range(sigma.shape[0]):
        value += alpha * abs(sigma[i]) + 0.5 * beta * sigma[i] * sigma[i]
        out[i] = alpha * np.sign(sigma[i]) + beta * sigma[i]
    return value
