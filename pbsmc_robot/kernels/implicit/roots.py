r"""``NormPotential(k, r, s)`` with s != 2, except s = 1 with r = 1: box QPs under a scalar root, or Newton.

* s = 1, r > 1: g = cz, the box QP :math:`\min_{\|z\|_\infty\le1} \tfrac12 h'c\,z^\top L z - w^\top z`
  and the scalar root :math:`c = kr\|x(c)\|_1^{r-1}` (c increasing, :math:`\|x(c)\|_1` nonincreasing).
* s = inf: :math:`\min_t \min_{\|y\|_\infty \le t}` of the proximal objective, a box QP in y with
  bounds :math:`\pm t` and the scalar root :math:`\|L^{-1}(w - y(t))\|_1 = h'krt^{r-1}`.
* other s: :func:`pbsmc_robot.kernels.implicit.general_s.prox_general_s`.

For r = 1, x = 0 exactly when :math:`\|L^{-1}w\|_{s^*} \le h'k` (s* the dual exponent).
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.kernels.implicit.box import box_qp
from pbsmc_robot.kernels.implicit.general_s import prox_general_s
from pbsmc_robot.kernels.implicit.linalg import dual_norm, matvec, spectral

MAX_ROOT_ITERATIONS = 200


@kernel_jit
def _box_inner(mode, param, h, k, r, L, A, w, iw):
    r"""One inner box QP of the s = 1 (mode 0, param c) or s = inf (mode 1, param t) roots.

    Returns (psi, its): psi increasing in the parameter and zero at the solution.
    """
    n = w.shape[0]
    lo_b = iw.qp_lower
    hi_b = iw.qp_upper
    c = iw.qp_linear
    z = iw.qp_z
    if mode == 0:  # z-box, H = h c L: x = w - h c L z, psi = c - k r ||x||_1^(r-1)
        H = iw.hessian
        for i in range(n):
            lo_b[i] = -1.0
            hi_b[i] = 1.0
            c[i] = w[i]
            for j in range(n):
                H[i, j] = h * param * L[i, j]
        its = box_qp(H, c, lo_b, hi_b, z, iw.qp_state, iw.cholesky, iw.qp_rhs, iw.qp_solution, iw.free_index)
        nrm = 0.0
        for i in range(n):
            acc = w[i]
            for j in range(n):
                acc -= h * param * L[i, j] * z[j]
            nrm += abs(acc)
        return param - k * r * nrm ** (r - 1.0), its
    # y-box |y| <= t, H = A = L^-1, c = A w: psi = h k r t^(r-1) - ||A (w - y)||_1
    for i in range(n):
        lo_b[i] = -param
        hi_b[i] = param
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * w[j]
        c[i] = acc
    its = box_qp(A, c, lo_b, hi_b, z, iw.qp_state, iw.cholesky, iw.qp_rhs, iw.qp_solution, iw.free_index)
    nrm = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * (w[j] - z[j])
        nrm += abs(acc)
    return h * k * r * param ** (r - 1.0) - nrm, its


@kernel_jit
def _outer_root(mode, a, fa, b, fb, h, k, r, L, A, w, iw):
    """Illinois regula falsi for psi(p) = 0 on [a, b] with psi(a) < 0 < psi(b); z at the root."""
    total = 0
    side = 0
    p = b
    for _it in range(MAX_ROOT_ITERATIONS):
        p = b - fb * (b - a) / (fb - fa)
        if not (a < p < b):
            p = 0.5 * (a + b)
        fp, its = _box_inner(mode, p, h, k, r, L, A, w, iw)
        if its < 0:
            return p, -1
        total += its
        if fp == 0.0:
            return p, total
        if fp < 0.0:
            a, fa = p, fp
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = p, fp
            if side == 1:
                fa *= 0.5
            side = 1
        if b - a <= 4e-16 * b:
            break
    # Re-solve at the final parameter so that z belongs to it.
    fp, its = _box_inner(mode, p, h, k, r, L, A, w, iw)
    return p, (total + its if its >= 0 else -1)


@inline_jit
def _prox_box_root(k, r, s, h, w, wn, L, A, iw, g, x):
    """S = 1 (parameter c in (0, k r ||w||_1^(r-1)]) or s = inf (parameter t in (0, ||w||_inf]): the root, then x, g."""
    n = w.shape[0]
    z = iw.qp_z
    if s == 1.0:
        w1 = 0.0
        for i in range(n):
            w1 += abs(w[i])
        a, fa = 0.0, -k * r * w1 ** (r - 1.0)
        b = k * r * w1 ** (r - 1.0)
        mode = 0
    else:
        a, fa = 0.0, (h * k * r * 0.0 ** (r - 1.0) if r != 1.0 else h * k)
        l1 = 0.0
        for i in range(n):
            l1 += abs(iw.inverse_metric_start[i])
        fa -= l1
        b = wn
        mode = 1
    fb, its_b = _box_inner(mode, b, h, k, r, L, A, w, iw)
    p = b
    if its_b < 0:
        its = -1
    elif fb <= 0.0:
        its = its_b
    else:
        p, its = _outer_root(mode, a, fa, b, fb, h, k, r, L, A, w, iw)
    if mode == 0:
        for i in range(n):
            g[i] = p * z[i]
        for i in range(n):
            acc = w[i]
            for j in range(n):
                acc -= h * L[i, j] * g[j]
            x[i] = acc
    else:
        lg = iw.metric_g
        for i in range(n):
            x[i] = z[i]
            lg[i] = (w[i] - z[i]) / h
        matvec(A, lg, g)
    return its


@kernel_jit
def prox_norm_other(k, r, s, h, w, V, eigp, L, iw, g, x):
    """NormPotential with s != 2, except s = 1 with r = 1 (module docstring)."""
    n = w.shape[0]
    wn = 0.0
    for i in range(n):
        wn = max(wn, abs(w[i]))
    if wn == 0.0:
        for i in range(n):
            g[i] = 0.0
            x[i] = 0.0
        return 0
    A = iw.metric_inverse
    inverse_eig = iw.inverse_eig
    for i in range(n):
        inverse_eig[i] = 1.0 / eigp[i]
    spectral(V, inverse_eig, A)  # A = L^-1
    Aw = iw.inverse_metric_start
    matvec(A, w, Aw)  # L^-1 w
    if r == 1.0:
        # x = 0 exactly when ||L^-1 w||_{s*} <= h k (s* the dual exponent).
        sd = np.inf if s == 1.0 else (1.0 if np.isinf(s) else s / (s - 1.0))
        if dual_norm(Aw, sd) <= h * k:
            for i in range(n):
                g[i] = Aw[i] / h
                x[i] = 0.0
            return 0
    if s == 1.0 or np.isinf(s):
        return _prox_box_root(k, r, s, h, w, wn, L, A, iw, g, x)
    return prox_general_s(k, r, s, h, w, L, A, x, g, iw)
