r"""The implicit (proximal) reaching step: PBSMC sampled without chattering.

Along the plant, the PBSMC closed loop is :math:`\dot\sigma = -\tilde\Lambda\nabla U(\sigma)`
(``DotSigma``). A controller that holds its torque for a period h and evaluates
:math:`\nabla U(\sigma_k)` (the paper's law sampled as printed, ``discretization="explicit"``)
chatters at the sampling rate for every :math:`1 \le r < 2`: the slope of
:math:`\nabla U` is unbounded at :math:`\sigma = 0`. The implicit law
(``discretization="implicit"``) discretizes the set-valued part by backward Euler
(Acary and Brogliato, Systems & Control Letters 59(5), 2010; Huber, Acary and
Brogliato, IEEE TAC 61(10), 2016): with a horizon :math:`h'` it uses the g that solves

.. math::
    x = w - h'\tilde\Lambda_k g, \qquad g \in \partial U(x), \qquad
    w = \sigma_k + h'\hat d_k ,

i.e. the proximal step in the :math:`\tilde\Lambda_k^{-1}` metric

.. math::
    x = \arg\min_y \tfrac12 (y - w)^\top\tilde\Lambda_k^{-1}(y - w) + h' U(y),

and puts g where the explicit law puts :math:`\nabla U(\sigma_k)`. :math:`\hat d_k` is the
one-sample disturbance estimate of Acary, Brogliato and Orlov (IEEE TAC 57(5), 2012),
:math:`\hat d_k = \hat d_{k-1} + \alpha(\sigma_k - x^{pred}_{k-1})/h` with the prediction
:math:`x^{pred}_k = \sigma_k + h(\hat d_k - \tilde\Lambda_k g)` of the next sample. See
``docs/math.md`` for the derivation and the properties tested.

Every potential of the library has an exact solver here, none a general-purpose optimizer
(:math:`L = \tilde\Lambda = V\mathrm{diag}(\lambda)V^\top`, :math:`\tau = h'k`):

* ``QuadraticPotential``: :math:`(I + h'kL)x = w`, diagonal in L's eigenbasis.
* ``NormPotential``, s = 2: for :math:`x \ne 0`, :math:`x' = w'\rho/(\rho + h'kr\rho^{r-1}\lambda)`
  in the eigenbasis with :math:`\rho = \|x\|` the root of
  :math:`\sum_i w_i'^2/(\rho + h'kr\rho^{r-1}\lambda_i)^2 = 1` (one-dimensional, monotone);
  for r = 1, x = 0 exactly when :math:`\|L^{-1}w\| \le h'k`.
* ``NormPotential``, s = 1, r = 1: the dual box QP
  :math:`\min_{\|z\|_\infty\le1} \tfrac12 \tau z^\top L z - w^\top z`, g = kz, x = w - τLz
  (primal active set, finite, warm-started from the previous step).
* ``NormPotential``, s = 1, r > 1: g = cz; the same box QP at :math:`\tau = h'c` and the
  scalar root :math:`c = kr\|x(c)\|_1^{r-1}` (c increasing, :math:`\|x(c)\|_1` nonincreasing).
* ``NormPotential``, s = inf: :math:`\min_t \min_{\|y\|_\infty \le t}` of the proximal
  objective, a box QP in y with bounds :math:`\pm t` and the scalar root
  :math:`\|L^{-1}(w - y(t))\|_1 = h'krt^{r-1}` (the bound multipliers balance the potential).
* ``NormPotential``, other s: Newton's method with backtracking on the smooth, strictly
  convex proximal objective (after the exact x = 0 test for r = 1).
* ``L1L2Potential``: with :math:`P = (I + h'\beta L)^{-1}`, :math:`x = Pw - h'\alpha PLz`,
  the s = 1 box QP with L replaced by PL (same eigenvectors) and w by Pw; g = αz + βx.

Where :math:`\tilde\Lambda` is not positive definite the proximal problem is not well posed;
the step then uses the positive part :math:`\tilde\Lambda^+ = V\max(\lambda, \epsilon)V^\top`
(:math:`\epsilon = 10^{-6}\max|\lambda|`), in the step and in the torque, so that the closed
loop is :math:`\dot\sigma = -\tilde\Lambda^+ g`, a descent direction of U.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pbsmc_robot import momentum as mt
from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.potentials import L1L2, NORM, PYTHON, QUADRATIC, Potential

POSITIVE_PART_FLOOR = 1e-6
"""Eigenvalues of Lambda~ below this fraction of max |lambda| are raised to it (positive part)."""


class ImplicitWorkspace(NamedTuple):
    """Named views of the implicit step's workspace: matrices ``(n, n)``, vectors ``(n,)``.

    The solver branches (quadratic, s = 2, box QP, s = 1 or inf with r > 1, general s)
    exclude one another, so the four ``work_*`` vectors are each one branch's own.
    """

    eigvec: np.ndarray
    r"""Eigenvectors of :math:`\tilde\Lambda` (warm start of the next step's Jacobi sweep)."""
    metric: np.ndarray
    r"""The metric used: :math:`\tilde\Lambda`, or its positive part."""
    hessian: np.ndarray
    """Hessian of the box QP or of Newton's step."""
    cholesky: np.ndarray
    """Cholesky factor of ``hessian``'s free block."""
    metric_inverse: np.ndarray
    """The metric's inverse (s = 1 or inf with r > 1, general s)."""
    newton_quadratic: np.ndarray
    """Quadratic term of Newton's problem (general s)."""
    jacobi_mv: np.ndarray
    r""":func:`pbsmc_robot.momentum.jacobi_eigen` on :math:`\tilde\Lambda`: the product with V."""
    jacobi_rotated: np.ndarray
    r""":func:`pbsmc_robot.momentum.jacobi_eigen` on :math:`\tilde\Lambda`: the matrix rotated to diagonal."""
    eig: np.ndarray
    r"""Eigenvalues of :math:`\tilde\Lambda`."""
    eig_used: np.ndarray
    """The eigenvalues used (floored: the positive part)."""
    start_basis: np.ndarray
    r""":math:`V^\top w`."""
    qp_z: np.ndarray
    """Box QP variable (warm start)."""
    qp_state: np.ndarray
    """Box QP active set: -1 lower bound, 0 free, +1 upper bound."""
    qp_linear: np.ndarray
    """Box QP linear term."""
    start: np.ndarray
    """The box QP's start: w, or L1L2's P w."""
    point: np.ndarray
    """Proximal point scratch of the branches."""
    work_a: np.ndarray
    """Eigenbasis coefficients of g (quadratic, s = 2), the box's lower bounds, 1/eig (others)."""
    work_b: np.ndarray
    r"""Eigenbasis coefficients of x (s = 2), the box's upper bounds, :math:`\tilde\Lambda^{-1} w` (others)."""
    work_c: np.ndarray
    """Right-hand side of the QP and Newton solves."""
    work_d: np.ndarray
    """Solution of the QP and Newton solves; the outer root's lower bounds."""
    bound_hi: np.ndarray
    """The outer root's upper bounds (s = 1 or inf with r > 1)."""
    work_e: np.ndarray
    """The outer root's second solve vector; general s: Newton's trial point."""
    work_f: np.ndarray
    """General s: the outer residual's scratch."""
    free_index: np.ndarray
    """Box QP and Newton: indices of the free variables (a float row viewed as int64)."""


N_MATRICES = 8
"""Matrix fields of :class:`ImplicitWorkspace` (its first eight)."""
N_VECTORS = len(ImplicitWorkspace._fields) - N_MATRICES
"""Vector fields of :class:`ImplicitWorkspace`."""

MAX_BOX_ITERATIONS = 200
MAX_ROOT_ITERATIONS = 200
MAX_NEWTON_ITERATIONS = 100


def allocate(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Storage ``(mats (N_MATRICES, n, n), vecs (N_VECTORS, n))`` of the implicit step for ``n`` joints."""
    return np.zeros((N_MATRICES, n, n)), np.zeros((N_VECTORS, n))


@inline_jit
def views(mats, vecs, m=0, v=0):
    """The :class:`ImplicitWorkspace` of storage rows ``mats[m:m + N_MATRICES]``, ``vecs[v:v + N_VECTORS]``.

    Rows by integer index (C layout kept, see :func:`pbsmc_robot.momentum.views`).
    """
    return ImplicitWorkspace(
        mats[m], mats[m + 1], mats[m + 2], mats[m + 3], mats[m + 4], mats[m + 5], mats[m + 6], mats[m + 7],
        vecs[v], vecs[v + 1], vecs[v + 2], vecs[v + 3], vecs[v + 4], vecs[v + 5], vecs[v + 6], vecs[v + 7],
        vecs[v + 8], vecs[v + 9], vecs[v + 10], vecs[v + 11], vecs[v + 12], vecs[v + 13], vecs[v + 14],
        vecs[v + 15].view(np.int64),
    )  # fmt: skip


# ----------------------------------------------------------------- linear algebra
@inline_jit
def _cholesky(A, Lc, idx, m):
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
def _cholesky_solve(Lc, b, m):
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
def _spectral(V, f, out):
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
def _to_eigenbasis(V, x, out):
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += V[k, i] * x[k]
        out[i] = acc


@inline_jit
def _matvec(A, x, out):
    n = x.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += A[i, k] * x[k]
        out[i] = acc


# ------------------------------------------------------------------------ box QP
@kernel_jit
def box_qp(H, c, lo, hi, z, state, Lc, rhs, sol, idx):
    r"""Primal active-set solution of :math:`\min \tfrac12 z^\top H z - c^\top z`, lo <= z <= hi.

    H symmetric positive definite. ``z`` and ``state`` (-1 at lo, 0 free, +1 at hi) are the
    warm start on entry and the solution on exit. Strictly convex, so the method ends in
    finitely many changes of the active set (each one lowers the objective).

    Returns:
        The number of iterations, or -1 if it did not converge (or H is not PD on a face).
    """
    n = c.shape[0]
    scale = 0.0
    for i in range(n):
        if state[i] < 0.0:
            z[i] = lo[i]
        elif state[i] > 0.0:
            z[i] = hi[i]
        else:
            z[i] = min(max(z[i], lo[i]), hi[i])
        scale = max(scale, abs(c[i]), abs(H[i, i]) * max(abs(lo[i]), abs(hi[i])))
    tol = 1e-14 * scale
    for it in range(MAX_BOX_ITERATIONS):
        m = 0
        for i in range(n):
            if state[i] == 0.0:
                idx[m] = i
                m += 1
        # Minimizer on the face: H_FF z_F = c_F - H_FB z_B.
        if m > 0:
            if not _cholesky(H, Lc, idx, m):
                return -1
            for a in range(m):
                i = idx[a]
                acc = c[i]
                for j in range(n):
                    if state[j] != 0.0:
                        acc -= H[i, j] * z[j]
                rhs[a] = acc
            _cholesky_solve(Lc, rhs, m)
        step = 1.0
        block = -1
        for a in range(m):
            i = idx[a]
            sol[a] = rhs[a]
            d = rhs[a] - z[i]
            if rhs[a] > hi[i] and d > 0.0:
                s = (hi[i] - z[i]) / d
                if s < step:
                    step, block = s, a
            elif rhs[a] < lo[i] and d < 0.0:
                s = (lo[i] - z[i]) / d
                if s < step:
                    step, block = s, a
        if block >= 0:
            step = max(step, 0.0)
            for a in range(m):
                i = idx[a]
                z[i] += step * (sol[a] - z[i])
            i = idx[block]
            if sol[block] > hi[i]:
                z[i] = hi[i]
                state[i] = 1.0
            else:
                z[i] = lo[i]
                state[i] = -1.0
            continue
        for a in range(m):
            z[idx[a]] = sol[a]
        # Multipliers of the bounds: the gradient H z - c must point out of the box.
        worst = tol
        release = -1
        for i in range(n):
            if state[i] == 0.0:
                continue
            acc = -c[i]
            for j in range(n):
                acc += H[i, j] * z[j]
            violation = -acc if state[i] < 0.0 else acc
            if violation > worst:
                worst, release = violation, i
        if release < 0:
            return it + 1
        state[release] = 0.0
    return -1


# ------------------------------------------------------------------ s = 2: 1-D root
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
def _prox_norm2(k, r, h, wp, lam, gp, xp):
    """S = 2 in L's eigenbasis: g' and x' from w'. Returns the iteration count (or -1)."""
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
        gp[i] = wp[i] / wn  # scaled w' (gp is scratch until the end)
    lo = 0.0
    acc = 0.0
    for i in range(n):
        acc += gp[i] * gp[i]
    hi = np.sqrt(acc)  # rho <= ||w||
    u = 0.5 * hi
    its = -1
    for it in range(MAX_ROOT_ITERATIONS):
        f, df = _sum_s2(gp, lam, beta, r, u)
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


# ------------------------------------------------------------ outer scalar roots
@kernel_jit
def _box_inner(mode, param, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t1, t2, idx):
    r"""One inner box QP of the s = 1 (mode 0, param c) or s = inf (mode 1, param t) roots.

    Returns (psi, its): psi increasing in the parameter and zero at the solution.
    """
    n = w.shape[0]
    if mode == 0:  # z-box, H = h c L: x = w - h c L z, psi = c - k r ||x||_1^(r-1)
        for i in range(n):
            lo_b[i] = -1.0
            hi_b[i] = 1.0
            c[i] = w[i]
            for j in range(n):
                H[i, j] = h * param * L[i, j]
        its = box_qp(H, c, lo_b, hi_b, z, state, Lc, t1, t2, idx)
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
    its = box_qp(A, c, lo_b, hi_b, z, state, Lc, t1, t2, idx)
    nrm = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * (w[j] - z[j])
        nrm += abs(acc)
    return h * k * r * param ** (r - 1.0) - nrm, its


@kernel_jit
def _outer_root(mode, a, fa, b, fb, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t1, t2, idx):
    """Illinois regula falsi for psi(p) = 0 on [a, b] with psi(a) < 0 < psi(b); z at the root."""
    total = 0
    side = 0
    p = b
    for _it in range(MAX_ROOT_ITERATIONS):
        p = b - fb * (b - a) / (fb - fa)
        if not (a < p < b):
            p = 0.5 * (a + b)
        fp, its = _box_inner(mode, p, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t1, t2, idx)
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
    fp, its = _box_inner(mode, p, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t1, t2, idx)
    return p, (total + its if its >= 0 else -1)


# ------------------------------------------------------------- Newton, general s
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


@kernel_jit
def _newton_power(Q, b, c, q, p, y, H, Lc, grad, u, d, yt, idx):
    r"""Minimize :math:`\tfrac12 y^\top Q y - b^\top y + c\|y\|_p^q` (Q SPD) by Newton's method.

    Armijo backtracking from the warm start ``y``; strictly convex, so the iteration converges.
    Returns the iteration count, or -1 when the gradient did not fall below
    :math:`10^{-13}` of its scale (working precision) within the iteration limit.
    """
    n = b.shape[0]
    for i in range(n):
        idx[i] = i
    for it in range(MAX_NEWTON_ITERATIONS):
        val = _power_norm(c, q, p, y, grad, H, u, True)
        res = 0.0
        ref = 1e-300
        obj = val
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Q[i, j] * y[j]
            obj += 0.5 * acc * y[i] - b[i] * y[i]
            d[i] = b[i] - acc - grad[i]  # minus the gradient
            res = max(res, abs(d[i]))
            ref = max(ref, abs(b[i]), abs(acc), abs(grad[i]))
        if res <= 1e-13 * ref:
            return it
        for i in range(n):
            for j in range(n):
                H[i, j] = Q[i, j] + H[i, j]
        if not _cholesky(H, Lc, idx, n):
            return -1
        for i in range(n):
            u[i] = d[i]
        _cholesky_solve(Lc, u, n)  # Newton direction
        slope = 0.0
        for i in range(n):
            slope -= u[i] * d[i]
        # Near the solution the predicted decrease is below the objective's rounding, so
        # the line search cannot judge the step: take Newton's full step (quadratic regime).
        accepted = -slope <= 1e-10 * abs(obj)
        step = 1.0
        for i in range(n):
            yt[i] = y[i] + u[i]
        for _ls in range(0 if accepted else 60):
            new = _power_norm(c, q, p, yt, grad, H, d, False)
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += Q[i, j] * yt[j]
                new += 0.5 * acc * yt[i] - b[i] * yt[i]
            if new <= obj + 1e-4 * step * slope:
                accepted = True
                break
            step *= 0.5
            for i in range(n):
                yt[i] = y[i] + step * u[i]
        if not accepted:  # no decrease left at working precision
            return it if res <= 1e-11 * ref else -1
        for i in range(n):
            y[i] = yt[i]
    return -1


@kernel_jit
def _general_s_residual(variant, lognu, k, r, s, h, Q, b, y, H, Lc, t2, t3, t4, t5, idx):
    """psi(log nu) of :func:`_prox_general_s` after the inner Newton solve (y updated); (psi, its)."""
    nu = np.exp(lognu)
    p = s if variant == 0 else s / (s - 1.0)
    its = _newton_power(Q, b, nu / p, p, p, y, H, Lc, t2, t3, t4, t5, idx)
    rho = _dual_norm(y, p)
    if rho == 0.0:
        return np.inf, its
    if variant == 0:  # primal: nu = h k r rho^(r - s)
        return lognu - np.log(h * k * r) + (s - r) * np.log(rho), its
    if r > 1.0:  # dual: nu = c* r* rho^(r* - s*)
        rd = r / (r - 1.0)
        cd = (1.0 - 1.0 / r) * (k * r) ** (-1.0 / (r - 1.0))
        return lognu - np.log(cd * rd) + (p - rd) * np.log(rho), its
    return np.log(k) - np.log(rho), its  # dual, r = 1: ||g||_{s*} = k


@kernel_jit
def _prox_general_s(k, r, s, h, w, L, A, x, g, Q, H, Lc, t1, t2, t3, t4, t5, idx):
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
    n = w.shape[0]
    variant = 0 if s > 2.0 else 1
    y = x if variant == 0 else g
    if variant == 0:
        for i in range(n):
            acc = 0.0
            for j in range(n):
                Q[i, j] = A[i, j]
                acc += A[i, j] * w[j]
            t1[i] = acc  # b = L^-1 w
            y[i] = w[i]
        p = s
        lognu = np.log(h * k * r) + (r - s) * np.log(_dual_norm(w, s))
    else:
        for i in range(n):
            for j in range(n):
                Q[i, j] = h * L[i, j]
            t1[i] = w[i]
            y[i] = 0.0
        p = s / (s - 1.0)
        lognu = np.log(max(_dual_norm(w, np.inf), 1e-300))
    its = 0
    fa, fb = -1.0, 1.0
    a = b = lognu
    f, it_f = _general_s_residual(variant, lognu, k, r, s, h, Q, t1, y, H, Lc, t2, t3, t4, t5, idx)
    if it_f < 0:
        return -1
    its += it_f
    # Bracket the root: step log nu by 2 (a factor e^2) until psi changes sign.
    if f < 0.0:
        a, fa = lognu, f
        b = lognu
        for _grow in range(400):
            b += 2.0
            fb, it_f = _general_s_residual(variant, b, k, r, s, h, Q, t1, y, H, Lc, t2, t3, t4, t5, idx)
            if it_f < 0:
                return -1
            its += it_f
            if fb >= 0.0:
                break
            a, fa = b, fb
    else:
        b, fb = lognu, f
        a = lognu
        for _grow in range(400):
            a -= 2.0
            fa, it_f = _general_s_residual(variant, a, k, r, s, h, Q, t1, y, H, Lc, t2, t3, t4, t5, idx)
            if it_f < 0:
                return -1
            its += it_f
            if fa < 0.0:
                break
            b, fb = a, fa
    if not (fa < 0.0 <= fb):
        return -1
    last = b if fb == 0.0 else a
    side = 0
    for _it in range(MAX_ROOT_ITERATIONS):
        if fb == 0.0 or b - a <= 1e-15 * max(1.0, abs(b)):
            break
        m = b - fb * (b - a) / (fb - fa)
        if not (a < m < b):
            m = 0.5 * (a + b)
        fm, it_f = _general_s_residual(variant, m, k, r, s, h, Q, t1, y, H, Lc, t2, t3, t4, t5, idx)
        if it_f < 0:
            return -1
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
    # y belongs to the last parameter evaluated; re-solve at the root's final estimate.
    f, it_f = _general_s_residual(variant, last, k, r, s, h, Q, t1, y, H, Lc, t2, t3, t4, t5, idx)
    if it_f < 0:
        return -1
    if variant == 0:
        _power_norm(k, r, s, x, g, H, t3, False)  # g = grad U(x)
    elif r > 1.0:
        rd = r / (r - 1.0)
        _power_norm((1.0 - 1.0 / r) * (k * r) ** (-1.0 / (r - 1.0)), rd, p, g, x, H, t3, False)  # x = grad U*(g)
    else:
        _power_norm(np.exp(last) / p, p, p, g, x, H, t3, False)  # x = nu grad phi(g): the normal cone
    return its + it_f


@inline_jit
def _dual_norm(y, p):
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


@kernel_jit
def _prox_box(kind, params, h, w, V, eigp, L, iw, g, x):
    """L1L2, and NormPotential with s = 1, r = 1: one box QP in z (module docstring)."""
    n = w.shape[0]
    H = iw.hessian
    Lc = iw.cholesky
    wp = iw.start_basis
    t1 = iw.work_a
    t2 = iw.work_b
    t3 = iw.work_c
    wv = iw.start
    if kind == L1L2:
        alpha, beta = params[0], params[1]
        # P = (I + h beta L)^-1: w <- P w, L <- P L (same eigenvectors).
        _to_eigenbasis(V, w, wp)
        for i in range(n):
            t1[i] = wp[i] / (1.0 + h * beta * eigp[i])
            t2[i] = eigp[i] / (1.0 + h * beta * eigp[i])
        _matvec(V, t1, wv)
        _spectral(V, t2, H)
    else:
        alpha, beta = params[0], 0.0
        for i in range(n):
            wv[i] = w[i]
            for j in range(n):
                H[i, j] = L[i, j]
    # H <- h alpha (P) L; min 1/2 z^T H z - w^T z on the unit box.
    for i in range(n):
        for j in range(n):
            H[i, j] *= h * alpha
        iw.qp_linear[i] = wv[i]
        t1[i] = -1.0
        t2[i] = 1.0
    idx = iw.free_index
    its = box_qp(H, iw.qp_linear, t1, t2, iw.qp_z, iw.qp_state, Lc, t3, iw.work_d, idx)
    z = iw.qp_z
    for i in range(n):
        acc = wv[i]
        for j in range(n):
            acc -= H[i, j] * z[j]
        x[i] = acc  # x = P w - h alpha P L z
    for i in range(n):
        g[i] = alpha * z[i] + beta * x[i]
    return its


@kernel_jit
def _prox_norm_other(k, r, s, h, w, V, eigp, L, iw, g, x):
    """NormPotential with s != 2, except s = 1 with r = 1 (module docstring)."""
    n = w.shape[0]
    H = iw.hessian
    Lc = iw.cholesky
    t1 = iw.work_a
    t2 = iw.work_b
    t3 = iw.work_c
    its = 0
    wn = 0.0
    for i in range(n):
        wn = max(wn, abs(w[i]))
    if wn == 0.0:
        for i in range(n):
            g[i] = 0.0
            x[i] = 0.0
    else:
        A = iw.metric_inverse
        for i in range(n):
            t1[i] = 1.0 / eigp[i]
        _spectral(V, t1, A)  # A = L^-1
        _matvec(A, w, t2)  # L^-1 w
        zero = False
        if r == 1.0:
            # x = 0 exactly when ||L^-1 w||_{s*} <= h k (s* the dual exponent).
            sd = np.inf if s == 1.0 else (1.0 if np.isinf(s) else s / (s - 1.0))
            zero = _dual_norm(t2, sd) <= h * k
        idx = iw.free_index
        if zero:
            for i in range(n):
                g[i] = t2[i] / h
                x[i] = 0.0
        elif s == 1.0 or np.isinf(s):
            lo_b = iw.work_d
            hi_b = iw.bound_hi
            t4 = iw.work_e
            z = iw.qp_z
            state = iw.qp_state
            c = iw.qp_linear
            if s == 1.0:  # parameter c in (0, k r ||w||_1^(r-1)]
                w1 = 0.0
                for i in range(n):
                    w1 += abs(w[i])
                a, fa = 0.0, -k * r * w1 ** (r - 1.0)
                b = k * r * w1 ** (r - 1.0)
                fb, its_b = _box_inner(0, b, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t3, t4, idx)
                mode = 0
            else:  # parameter t in (0, ||w||_inf]
                a, fa = 0.0, (h * k * r * 0.0 ** (r - 1.0) if r != 1.0 else h * k)
                l1 = 0.0
                for i in range(n):
                    l1 += abs(t2[i])
                fa -= l1
                b = wn
                fb, its_b = _box_inner(1, b, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t3, t4, idx)
                mode = 1
            if its_b < 0:
                its = -1
            elif fb <= 0.0:
                p = b
                its = its_b
            else:
                p, its = _outer_root(mode, a, fa, b, fb, h, k, r, L, A, w, lo_b, hi_b, z, state, c, H, Lc, t3, t4, idx)
            if mode == 0:
                for i in range(n):
                    g[i] = p * z[i]
                for i in range(n):
                    acc = w[i]
                    for j in range(n):
                        acc -= h * L[i, j] * g[j]
                    x[i] = acc
            else:
                for i in range(n):
                    x[i] = z[i]
                    t4[i] = (w[i] - z[i]) / h
                _matvec(A, t4, g)
        else:
            Q = iw.newton_quadratic
            its = _prox_general_s(k, r, s, h, w, L, A, x, g, Q, H, Lc, t1, t3, iw.work_d, iw.work_e, iw.work_f, idx)
    return its


# ------------------------------------------------------------------- the step
@kernel_jit
def proximal_step(kind, params, w, lam, h, iw, g, x):
    r"""Solve :math:`x = w - h\tilde\Lambda^+ g,\ g \in \partial U(x)` (module docstring).

    Args:
        kind, params: Compiled potential (:func:`pbsmc_robot.potentials.potential_gradient`).
        w: Start of the step, :math:`\sigma_k + h'\hat d_k`, ``(n,)``.
        lam: :math:`\tilde\Lambda`, symmetric ``(n, n)``.
        h: Horizon :math:`h' > 0`, s.
        iw: :class:`ImplicitWorkspace`; ``iw.eigvec`` warm-starts the
            eigenvectors, ``iw.qp_z, iw.qp_state`` the box QP. On exit
            ``iw.metric`` holds the metric used and ``iw.eig`` Lambda~'s eigenvalues.
        g: Output, the implicit gradient ``(n,)``.
        x: Output, the proximal point ``(n,)``.

    Returns:
        Status bits: ``STATUS_LAMBDA_NOT_PD`` (positive part used), ``STATUS_PROX_INEXACT``,
        ``STATUS_NONFINITE``.
    """
    n = w.shape[0]
    status = mt.STATUS_OK
    V = iw.eigvec
    L = iw.metric
    eig = iw.eig
    eigp = iw.eig_used
    wp = iw.start_basis
    t1 = iw.work_a
    t2 = iw.work_b
    if mt.jacobi_eigen(lam, V, eig, iw.jacobi_mv, iw.jacobi_rotated) != mt.STATUS_OK:
        return mt.STATUS_NONFINITE
    top = 0.0
    lmin = np.inf
    for i in range(n):
        top = max(top, abs(eig[i]))
        lmin = min(lmin, eig[i])
    floor = POSITIVE_PART_FLOOR * top + 1e-300
    if not (lmin > 0.0):
        status |= mt.STATUS_LAMBDA_NOT_PD
    for i in range(n):
        eigp[i] = max(eig[i], floor)
    # The metric is rebuilt from (V, eigp) even when nothing was floored, so that it and
    # its inverse (s = inf, Newton) agree to rounding; it equals Lambda~ to rounding then.
    _spectral(V, eigp, L)
    its = 0
    if kind == QUADRATIC:
        kq = params[0]
        _to_eigenbasis(V, w, wp)
        for i in range(n):
            t1[i] = wp[i] / (1.0 + h * kq * eigp[i])
        _matvec(V, t1, x)
        for i in range(n):
            g[i] = kq * x[i]
    elif kind == NORM and params[2] == 2.0:
        _to_eigenbasis(V, w, wp)
        its = _prox_norm2(params[0], params[1], h, wp, eigp, t1, t2)
        _matvec(V, t1, g)
        _matvec(V, t2, x)
    elif kind == L1L2 or (kind == NORM and params[2] == 1.0 and params[1] == 1.0):
        its = _prox_box(kind, params, h, w, V, eigp, L, iw, g, x)
    elif kind == NORM:
        its = _prox_norm_other(params[0], params[1], params[2], h, w, V, eigp, L, iw, g, x)
    for i in range(n):
        if not (np.isfinite(x[i]) and np.isfinite(g[i])):
            status |= mt.STATUS_NONFINITE
    if its < 0:
        status |= mt.STATUS_PROX_INEXACT
    return status


@dataclass(frozen=True)
class ReachingStep:
    r"""One implicit reaching step (:func:`reaching_step`).

    Attributes:
        x: Proximal point :math:`x = w - h'\tilde\Lambda^+ g`, ``(n,)``.
        g: Implicit gradient, :math:`g \in \partial U(x)`, ``(n,)``.
        metric: The matrix used, :math:`\tilde\Lambda` or its positive part, ``(n, n)``.
        positive_part: Whether :math:`\tilde\Lambda` was replaced by its positive part.
        exact: Whether the solver met its tolerance.
    """

    x: np.ndarray
    g: np.ndarray
    metric: np.ndarray
    positive_part: bool
    exact: bool


def reaching_step(potential: Potential, w: np.ndarray, Lambda: np.ndarray, horizon: float) -> ReachingStep:
    r"""The implicit reaching step from w with metric :math:`\tilde\Lambda` and horizon h'.

    The same compiled solver the controllers run (module docstring), for tests and analysis.

    Args:
        potential: A library potential (``NormPotential``, ``L1L2Potential``, ``QuadraticPotential``).
        w: Start point, ``(n,)`` (the controller uses :math:`\sigma_k + h'\hat d_k`).
        Lambda: Symmetric ``(n, n)``.
        horizon: :math:`h' > 0`, s.

    Raises:
        ParameterError: A Python potential (no proximal solver), or ``horizon <= 0``.
        DimensionError: Shapes that do not match.
    """
    if not isinstance(potential, Potential) or potential.kind == PYTHON:
        raise ParameterError(
            "the implicit reaching step needs a library potential (NormPotential, L1L2Potential, "
            f"QuadraticPotential), got {type(potential).__name__}"
        )
    w = np.ascontiguousarray(w, dtype=float)
    lam = np.ascontiguousarray(Lambda, dtype=float)
    if w.ndim != 1:
        raise DimensionError("w", "(n,)", w.shape)
    n = w.shape[0]
    if lam.shape != (n, n):
        raise DimensionError("Lambda", (n, n), lam.shape)
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(lam))):
        raise NonFiniteError("w/Lambda", np.flatnonzero(~np.isfinite(np.concatenate([w, lam.ravel()]))))
    horizon = float(horizon)
    if not (horizon > 0.0 and np.isfinite(horizon)):
        raise ParameterError(f"horizon must be positive, got {horizon!r}")
    lam = 0.5 * (lam + lam.T)
    iw = views(*allocate(n))
    g = np.zeros(n)
    x = np.zeros(n)
    status = proximal_step(potential.kind, potential.params, w, lam, horizon, iw, g, x)
    return ReachingStep(
        x=x,
        g=g,
        metric=iw.metric.copy(),
        positive_part=bool(np.any(iw.eig < iw.eig_used)),
        exact=not bool(status & (mt.STATUS_PROX_INEXACT | mt.STATUS_NONFINITE)),
    )
