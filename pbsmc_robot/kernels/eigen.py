r"""Symmetric eigendecomposition by cyclic Jacobi, warm-started (compiled, no allocation).

Used for M (the symmetric factor :math:`T = M^{-1/2}`) and for :math:`\tilde\Lambda` (the
implicit step's metric). Along a control loop the matrix changes little between steps, so
one or two sweeps from the previous step's eigenvectors suffice, several times faster than
LAPACK's ``syevd`` through ``numpy.linalg.eigh`` at n = 7.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.status import STATUS_OK, STATUS_SINGULAR

MAX_SWEEPS = 60


@inline_jit
def _orthonormalize(V):
    """Modified Gram-Schmidt on the warm start V; restart from I if it is degenerate."""
    n = V.shape[0]
    restart = False
    for j in range(n):
        for k in range(j):
            dot = 0.0
            for i in range(n):
                dot += V[i, k] * V[i, j]
            for i in range(n):
                V[i, j] -= dot * V[i, k]
        nrm = 0.0
        for i in range(n):
            nrm += V[i, j] * V[i, j]
        if not (nrm > 0.25):
            restart = True
            break
        nrm = np.sqrt(nrm)
        for i in range(n):
            V[i, j] /= nrm
    if restart:
        for i in range(n):
            for j in range(n):
                V[i, j] = 1.0 if i == j else 0.0


@inline_jit
def _rotated(M, V, product, rotated):
    """``rotated = V^T M V`` with M symmetric from its upper triangle (``product = M V``)."""
    n = M.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += (M[i, k] if i <= k else M[k, i]) * V[k, j]
            product[i, j] = acc
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for k in range(n):
                acc += V[k, i] * product[k, j]
            rotated[i, j] = acc
            rotated[j, i] = acc


@inline_jit
def _rotate(B, V, p, q):
    """One Jacobi rotation zeroing ``B[p, q]``, applied to B and accumulated in V."""
    n = B.shape[0]
    bpq = B[p, q]
    theta = (B[q, q] - B[p, p]) / (2.0 * bpq)
    t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
    if theta < 0.0:
        t = -t
    c = 1.0 / np.sqrt(t * t + 1.0)
    s = t * c
    for k in range(n):
        if k != p and k != q:
            bkp = B[k, p]
            bkq = B[k, q]
            B[k, p] = c * bkp - s * bkq
            B[p, k] = B[k, p]
            B[k, q] = s * bkp + c * bkq
            B[q, k] = B[k, q]
    B[p, p] -= t * bpq
    B[q, q] += t * bpq
    B[p, q] = 0.0
    B[q, p] = 0.0
    for k in range(n):
        vkp = V[k, p]
        vkq = V[k, q]
        V[k, p] = c * vkp - s * vkq
        V[k, q] = s * vkp + c * vkq


@inline_jit
def jacobi_eigen(M, V, w, W, B):
    r"""Eigendecomposition :math:`M = V \mathrm{diag}(w) V^\top` by cyclic Jacobi, warm-started.

    ``V`` holds on entry the previous step's eigenvectors (or zeros: start from I); ``W`` and
    ``B`` are scratch ``(n, n)`` (no allocation in the control step): ``W = M V`` and
    :math:`B = V^\top M V`, rotated to diagonal until every off-diagonal entry satisfies
    :math:`|b_{pq}| \le 10^{-16}\sqrt{|b_{pp} b_{qq}|}` (full working accuracy). Only the upper
    triangle of M is read.

    Returns:
        ``STATUS_OK``, or ``STATUS_SINGULAR`` if M is not finite (w unsorted, any sign).
    """
    n = M.shape[0]
    for i in range(n):
        for j in range(i, n):
            if not np.isfinite(M[i, j]):
                return STATUS_SINGULAR
    _orthonormalize(V)
    _rotated(M, V, W, B)
    for _sweep in range(MAX_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                if abs(B[p, q]) <= 1e-16 * np.sqrt(abs(B[p, p] * B[q, q])):
                    continue
                rotated = True
                _rotate(B, V, p, q)
        if not rotated:
            break
    for i in range(n):
        w[i] = B[i, i]
    return STATUS_OK


@inline_jit
def symmetric_eigen(M, V, w, W, B):
    r"""Eigendecomposition of a positive definite M by :func:`jacobi_eigen`.

    Returns:
        ``STATUS_OK``, or ``STATUS_SINGULAR`` if M is not finite or not positive definite.
    """
    status = jacobi_eigen(M, V, w, W, B)
    if status != STATUS_OK:
        return status
    for i in range(M.shape[0]):
        if not (w[i] > 0.0):
            return STATUS_SINGULAR
    return STATUS_OK
