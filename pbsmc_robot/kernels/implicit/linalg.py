"""Small dense linear algebra of the implicit step's solvers (compiled, inlined, no allocation)."""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit


@inline_jit
def cholesky(A, Lc, idx, m):
    """Lower Cholesky factor of ``A[idx[:m]][:, idx[:m]]`` into ``Lc[:m, :m]``; False if not PD."""
    for j in range(m):
        acc = A[idx[j], idx[j]]
        for k in range(j):
            acc -= Lc[j, k] * Lc[j, k]
        if not (acc > 0.0):
            return False
        ljj = np.sqrt(acc)
        Lc[j, j] = ljj
        for i in range(j + 1, m):
            acc = A[idx[i], idx[j]]
            for k in range(j):
                acc -= Lc[i, k] * Lc[j, k]
            Lc[i, j] = acc / ljj
    return True


@inline_jit
def cholesky_solve(Lc, b, m):
    """Solve ``Lc Lc^T x = b`` in place on ``b[:m]``."""
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= Lc[i, k] * b[k]
        b[i] = acc / Lc[i, i]
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, m):
            acc -= Lc[k, i] * b[k]
        b[i] = acc / Lc[i, i]


@inline_jit
def spectral(V, f, out):
    """``out = V diag(f) V^T``."""
    n = f.shape[0]
    for i in range(n):
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += V[i, k] * f[k] * V[j, k]
            out[i, j] = acc
            out[j, i] = acc


@inline_jit
def to_eigenbasis(V, x, out):
    """``out = V^T x``."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += V[k, i] * x[k]
        out[i] = acc


@inline_jit
def matvec(A, x, out):
    """``out = A x``."""
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += A[i, k] * x[k]
        out[i] = acc


@inline_jit
def dual_norm(y, p):
    """||y||_p, scaled against overflow (1 <= p <= inf)."""
    n = y.shape[0]
    sc = 0.0
    for i in range(n):
        sc = max(sc, abs(y[i]))
    if sc == 0.0 or np.isinf(p):
        return sc
    acc = 0.0
    for i in range(n):
        acc += (abs(y[i]) / sc) ** p
    return sc * acc ** (1.0 / p)
