"""Small dense solves of the tracking laws (compiled, inlined, no allocation)."""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit


@inline_jit
def solve_in_place(A, b, lu):
    """``b <- A^-1 b`` by Gaussian elimination with partial pivoting in ``lu`` (no allocation).

    A singular A leaves non-finite entries in b (reported by the torque's finiteness test).
    """
    n = b.shape[0]
    for i in range(n):
        for j in range(n):
            lu[i, j] = A[i, j]
    for col in range(n):
        piv = col
        big = abs(lu[col, col])
        for i in range(col + 1, n):
            if abs(lu[i, col]) > big:
                big = abs(lu[i, col])
                piv = i
        if piv != col:
            for j in range(n):
                tmp = lu[col, j]
                lu[col, j] = lu[piv, j]
                lu[piv, j] = tmp
            tmp = b[col]
            b[col] = b[piv]
            b[piv] = tmp
        pivot = lu[col, col]
        for i in range(col + 1, n):
            f = lu[i, col] / pivot
            for j in range(col, n):
                lu[i, j] -= f * lu[col, j]
            b[i] -= f * b[col]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= lu[i, j] * b[j]
        b[i] = acc / lu[i, i]


@inline_jit
def is_positive_definite(A, scratch):
    """Cholesky attempt on a symmetric matrix; True when it succeeds."""
    n = A.shape[0]
    for j in range(n):
        acc = A[j, j]
        for k in range(j):
            acc -= scratch[j, k] * scratch[j, k]
        if not (acc > 0.0):
            return False
        ljj = np.sqrt(acc)
        scratch[j, j] = ljj
        for i in range(j + 1, n):
            acc = A[i, j]
            for k in range(j):
                acc -= scratch[i, k] * scratch[j, k]
            scratch[i, j] = acc / ljj
    return True
