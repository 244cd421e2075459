r"""``NormPotential(k, r, 2)``: the proximal step in the metric's eigenbasis, one scalar root.

For :math:`x \ne 0`, :math:`x' = w'\rho/(\rho + h'kr\rho^{r-1}\lambda)` with :math:`\rho = \|x\|`
the root of :math:`\sum_i w_i'^2/(\rho + h'kr\rho^{r-1}\lambda_i)^2 = 1` (monotone); for r = 1,
x = 0 exactly when :math:`\|L^{-1}w\| \le h'k`.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit, kernel_jit

MAX_ROOT_ITERATIONS = 200


@inline_jit
def _sum_s2(wp, lam, beta, r, rho):
    """sum_i w'_i^2 / (rho + beta rho^(r-1) lam_i)^2 and its derivative in rho."""
    f = 0.0
    df = 0.0
    coef = beta * (rho ** (r - 1.0)) if r != 1.0 else beta
    dcoef = beta * (r - 1.0) * (rho ** (r - 2.0)) if r != 1.0 else 0.0
    for i in range(wp.shape[0]):
        den = rho + coef * lam[i]
        term = wp[i] * wp[i] / (den * den)
        f += term
        df += -2.0 * term * (1.0 + dcoef * lam[i]) / den
    return f, df


@kernel_jit
def prox_norm2(k, r, h, wp, lam, gp, xp, scaled):
    """S = 2 in L's eigenbasis: g' and x' from w' (``scaled``: w' / ||w'||_inf). Returns the iteration count (or -1)."""
    n = wp.shape[0]
    wn = 0.0
    for i in range(n):
        wn = max(wn, abs(wp[i]))
    if wn == 0.0:
        for i in range(n):
            gp[i] = 0.0
            xp[i] = 0.0
        return 0
    if r == 1.0:
        acc = 0.0
        for i in range(n):
            acc += (wp[i] / (wn * lam[i])) ** 2
        if wn * np.sqrt(acc) <= h * k:  # ||L^-1 w|| <= h k: x = 0 exactly
            for i in range(n):
                gp[i] = wp[i] / (h * lam[i])
                xp[i] = 0.0
            return 0
    # Scale out ||w||: rho = wn * u, with sum (w'/wn)^2 / (u + beta' u^(r-1) lam)^2 = 1.
    beta = h * k * r * wn ** (r - 2.0)
    for i in range(n):
        scaled[i] = wp[i] / wn
    lo = 0.0
    acc = 0.0
    for i in range(n):
        acc += scaled[i] * scaled[i]
    hi = np.sqrt(acc)  # rho <= ||w||
    u = 0.5 * hi
    its = -1
    for it in range(MAX_ROOT_ITERATIONS):
        f, df = _sum_s2(scaled, lam, beta, r, u)
        # phi(u) = 1 / sqrt(f) - 1 is increasing (concave for r = 1): Newton, kept in the bracket.
        phi = 1.0 / np.sqrt(f) - 1.0
        if abs(phi) <= 1e-15:
            its = it + 1
            break
        if phi > 0.0:
            hi = u
        elif phi < 0.0:
            lo = u
        else:
            its = it + 1
            break
        dphi = -0.5 * df / (f * np.sqrt(f))
        nxt = u - phi / dphi if dphi > 0.0 else 0.5 * (lo + hi)
        if not (lo < nxt < hi):
            nxt = 0.5 * (lo + hi)
        if abs(nxt - u) <= 2e-16 * u or hi - lo <= 2e-16 * hi:
            u = nxt
            its = it + 1
            break
        u = nxt
    rho = wn * u
    coef = h * k * r * rho ** (r - 1.0) if r != 1.0 else h * k
    gcoef = k * r * rho ** (r - 2.0) if r != 1.0 else k / rho
    for i in range(n):
        xp[i] = wp[i] * rho / (rho + coef * lam[i])
        gp[i] = gcoef * xp[i]
    return its
