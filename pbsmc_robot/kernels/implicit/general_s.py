r"""``NormPotential(k, r, s)``, 1 < s < inf, s != 2: one scalar root over separable power proxes.

Each inner problem is smooth with a bounded Hessian (exponent above 2) and is solved by
Newton's method; the outer equation in :math:`\log\nu` is bracketed and solved by Illinois
regula falsi (:func:`prox_general_s`).
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.kernels.implicit.linalg import cholesky, cholesky_solve, dual_norm

MAX_ROOT_ITERATIONS = 200
MAX_NEWTON_ITERATIONS = 100
MAX_BRACKET_STEPS = 400


@inline_jit
def _power_norm(c, q, p, y, grad, Hs, u, want_hessian):
    """Value of c ||y||_p^q (1 < p < inf, q >= 1), its gradient and (optionally) Hessian.

    At y = 0 the gradient and Hessian are taken as zero (their limits for q > 2).
    """
    n = y.shape[0]
    scale = 0.0
    for i in range(n):
        scale = max(scale, abs(y[i]))
    if scale == 0.0:
        for i in range(n):
            grad[i] = 0.0
            if want_hessian:
                for j in range(n):
                    Hs[i, j] = 0.0
        return 0.0
    acc = 0.0
    for i in range(n):
        acc += (abs(y[i]) / scale) ** p
    rho = scale * acc ** (1.0 / p)
    for i in range(n):
        u[i] = np.sign(y[i]) * (abs(y[i]) / rho) ** (p - 1.0)
    gcoef = c * q * rho ** (q - 1.0)
    for i in range(n):
        grad[i] = gcoef * u[i]
    if want_hessian:
        # d2/dy2 of c rho^q = c q rho^(q-2) [(q - 1) u u^T + (p - 1)(diag(a^(p-2)) - u u^T)], a = |y|/rho
        hcoef = c * q * rho ** (q - 2.0)
        for i in range(n):
            a = max(abs(y[i]) / rho, 1e-150)
            for j in range(n):
                Hs[i, j] = hcoef * (q - p) * u[i] * u[j]
            Hs[i, i] += hcoef * (p - 1.0) * min(a ** (p - 2.0), 1e150)
    return c * rho**q


@inline_jit
def _line_search(Q, b, c, q, p, y, iw, obj, slope, accepted):
    """Armijo backtracking along ``iw.newton_direction`` from y into ``iw.newton_trial``; whether a step was taken."""
    n = b.shape[0]
    direction = iw.newton_direction
    trial = iw.newton_trial
    step = 1.0
    for i in range(n):
        trial[i] = y[i] + direction[i]
    for _ls in range(0 if accepted else 60):
        new = _power_norm(c, q, p, trial, iw.newton_gradient, iw.hessian, iw.power_unit, False)
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Q[i, j] * trial[j]
            new += 0.5 * acc * trial[i] - b[i] * trial[i]
        if new <= obj + 1e-4 * step * slope:
            accepted = True
            break
        step *= 0.5
        for i in range(n):
            trial[i] = y[i] + step * direction[i]
    return accepted


@kernel_jit
def _newton_power(Q, b, c, q, p, y, iw):
    r"""Minimize :math:`\tfrac12 y^\top Q y - b^\top y + c\|y\|_p^q` (Q SPD) by Newton's method.

    Armijo backtracking from the warm start ``y``; strictly convex, so the iteration converges.
    Returns the iteration count, or -1 when the gradient did not fall below
    :math:`10^{-13}` of its scale (working precision) within the iteration limit.
    """
    n = b.shape[0]
    H = iw.hessian
    grad = iw.newton_gradient
    residual = iw.newton_residual
    direction = iw.newton_direction
    idx = iw.free_index
    for i in range(n):
        idx[i] = i
    for it in range(MAX_NEWTON_ITERATIONS):
        val = _power_norm(c, q, p, y, grad, H, iw.power_unit, True)
        res = 0.0
        ref = 1e-300
        obj = val
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Q[i, j] * y[j]
            obj += 0.5 * acc * y[i] - b[i] * y[i]
            residual[i] = b[i] - acc - grad[i]  # minus the gradient
            res = max(res, abs(residual[i]))
            ref = max(ref, abs(b[i]), abs(acc), abs(grad[i]))
        if res <= 1e-13 * ref:
            return it
        for i in range(n):
            for j in range(n):
                H[i, j] = Q[i, j] + H[i, j]
        if not cholesky(H, iw.cholesky, idx, n):
            return -1
        for i in range(n):
            direction[i] = residual[i]
        cholesky_solve(iw.cholesky, direction, n)  # Newton direction
        slope = 0.0
        for i in range(n):
            slope -= direction[i] * residual[i]
        # Near the solution the predicted decrease is below the objective's rounding, so
        # the line search cannot judge the step: take Newton's full step (quadratic regime).
        if not _line_search(Q, b, c, q, p, y, iw, obj, slope, -slope <= 1e-10 * abs(obj)):
            return it if res <= 1e-11 * ref else -1  # no decrease left at working precision
        for i in range(n):
            y[i] = iw.newton_trial[i]
    return -1


@kernel_jit
def _residual(variant, lognu, k, r, s, h, y, iw):
    """psi(log nu) of :func:`prox_general_s` after the inner Newton solve (y updated); (psi, its)."""
    nu = np.exp(lognu)
    p = s if variant == 0 else s / (s - 1.0)
    its = _newton_power(iw.newton_quadratic, iw.newton_linear, nu / p, p, p, y, iw)
    rho = dual_norm(y, p)
    if rho == 0.0:
        return np.inf, its
    if variant == 0:  # primal: nu = h k r rho^(r - s)
        return lognu - np.log(h * k * r) + (s - r) * np.log(rho), its
    if r > 1.0:  # dual: nu = c* r* rho^(r* - s*)
        rd = r / (r - 1.0)
        cd = (1.0 - 1.0 / r) * (k * r) ** (-1.0 / (r - 1.0))
        return lognu - np.log(cd * rd) + (p - rd) * np.log(rho), its
    return np.log(k) - np.log(rho), its  # dual, r = 1: ||g||_{s*} = k


@inline_jit
def _start(variant, k, r, s, h, w, L, A, y, iw):
    """Newton's data (Q, b), the inner warm start y and the first log nu."""
    n = w.shape[0]
    Q = iw.newton_quadratic
    b = iw.newton_linear
    if variant == 0:
        for i in range(n):
            acc = 0.0
            for j in range(n):
                Q[i, j] = A[i, j]
                acc += A[i, j] * w[j]
            b[i] = acc  # b = L^-1 w
            y[i] = w[i]
        return np.log(h * k * r) + (r - s) * np.log(dual_norm(w, s))
    for i in range(n):
        for j in range(n):
            Q[i, j] = h * L[i, j]
        b[i] = w[i]
        y[i] = 0.0
    return np.log(max(dual_norm(w, np.inf), 1e-300))


@inline_jit
def _bracket(variant, lognu, f, k, r, s, h, y, iw):
    """Step log nu by 2 (a factor e^2) from ``lognu`` until psi changes sign: (a, fa, b, fb, its), its -1 on failure."""
    its = 0
    fa, fb = -1.0, 1.0
    a = b = lognu
    if f < 0.0:
        a, fa = lognu, f
        for _grow in range(MAX_BRACKET_STEPS):
            b += 2.0
            fb, it_f = _residual(variant, b, k, r, s, h, y, iw)
            if it_f < 0:
                return a, fa, b, fb, -1
            its += it_f
            if fb >= 0.0:
                break
            a, fa = b, fb
    else:
        b, fb = lognu, f
        for _grow in range(MAX_BRACKET_STEPS):
            a -= 2.0
            fa, it_f = _residual(variant, a, k, r, s, h, y, iw)
            if it_f < 0:
                return a, fa, b, fb, -1
            its += it_f
            if fa < 0.0:
                break
            b, fb = a, fa
    return a, fa, b, fb, its


@inline_jit
def _illinois(variant, a, fa, b, fb, k, r, s, h, y, iw):
    """Illinois regula falsi on the bracket [a, b]: (the root's estimate, its), its -1 on failure."""
    its = 0
    last = b if fb == 0.0 else a
    side = 0
    for _it in range(MAX_ROOT_ITERATIONS):
        if fb == 0.0 or b - a <= 1e-15 * max(1.0, abs(b)):
            break
        m = b - fb * (b - a) / (fb - fa)
        if not (a < m < b):
            m = 0.5 * (a + b)
        fm, it_f = _residual(variant, m, k, r, s, h, y, iw)
        if it_f < 0:
            return last, -1
        its += it_f
        last = m
        if fm < 0.0:
            a, fa = m, fm
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = m, fm
            if side == 1:
                fa *= 0.5
            side = 1
        if fm == 0.0:
            break
    if last != b and last != a:
        last = b
    return last, its


@inline_jit
def _finish(variant, k, r, p, lognu, x, g, iw):
    """The other one of x and g from the solved one (the primal's gradient, the dual's, or the normal cone)."""
    H = iw.hessian
    unit = iw.power_unit
    if variant == 0:
        _power_norm(k, r, p, x, g, H, unit, False)  # g = grad U(x)
    elif r > 1.0:
        rd = r / (r - 1.0)
        _power_norm((1.0 - 1.0 / r) * (k * r) ** (-1.0 / (r - 1.0)), rd, p, g, x, H, unit, False)  # x = grad U*(g)
    else:
        _power_norm(np.exp(lognu) / p, p, p, g, x, H, unit, False)  # x = nu grad phi(g): the normal cone


@kernel_jit
def prox_general_s(k, r, s, h, w, L, A, x, g, iw):
    r"""1 < s < inf, s != 2, x != 0: one scalar root over separable power proxes (exponent > 2).

    With :math:`\varphi_p(y) = \sum_i |y_i|^p / p`, so that
    :math:`\nabla\|y\|_p = \nabla\varphi_p(y) / \|y\|_p^{p-1}`:

    * s > 2 (primal): :math:`x(\nu) = \arg\min \tfrac12 (y - w)^\top L^{-1}(y - w) + \nu\varphi_s(y)`
      and :math:`\nu = h'kr\|x(\nu)\|_s^{r-s}`, so that :math:`L^{-1}(w - x) = h'\nabla U(x)`;
    * s < 2 (dual, :math:`x = \nabla U^*(g)`, :math:`s^* = s/(s-1) > 2`):
      :math:`g(\nu) = \arg\min \tfrac{h'}2 g^\top L g - w^\top g + \nu\varphi_{s^*}(g)` and, for r > 1,
      :math:`\nu = c^* r^*\|g\|_{s^*}^{r^*-s^*}` with :math:`U^*(g) = c^*\|g\|_{s^*}^{r^*}`,
      :math:`r^* = r/(r-1)`, :math:`c^* = (1 - 1/r)(kr)^{-1/(r-1)}`; for r = 1, :math:`\|g\|_{s^*} = k`.

    Each inner problem has a bounded Hessian (exponent > 2), so Newton's method converges
    from any start; the outer equation in :math:`\log\nu` has one root (the proximal point
    is unique), found by bracketing and Illinois regula falsi.
    """
    variant = 0 if s > 2.0 else 1
    y = x if variant == 0 else g
    p = s if variant == 0 else s / (s - 1.0)
    lognu = _start(variant, k, r, s, h, w, L, A, y, iw)
    f, its = _residual(variant, lognu, k, r, s, h, y, iw)
    if its < 0:
        return -1
    a, fa, b, fb, it_b = _bracket(variant, lognu, f, k, r, s, h, y, iw)
    if it_b < 0 or not (fa < 0.0 <= fb):
        return -1
    last, it_r = _illinois(variant, a, fa, b, fb, k, r, s, h, y, iw)
    if it_r < 0:
        return -1
    # y belongs to the last parameter evaluated; re-solve at the root's final estimate.
    f, it_f = _residual(variant, last, k, r, s, h, y, iw)
    if it_f < 0:
        return -1
    _finish(variant, k, r, p, last, x, g, iw)
    return its + it_b + it_r + it_f
