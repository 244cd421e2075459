r"""Momentum transform: the factor T(q), its rate and the damping D(q, eta), compiled.

The paper moves the plant ``Original_PH_sys`` to the coordinates
:math:`\eta = T(q)^\top p` (``Def_suqare_coordinate``) with
:math:`T T^\top = M^{-1}` (``Definition_T``), where it reads ``Square_PH_sys``:

.. math::
    \dot q = T \eta, \qquad \dot\eta = -D(q, \eta)\,\eta + T^\top u .

Write :math:`R = T^{-1}` (so :math:`R^\top R = M`), :math:`S = T^\top C T` with
Pinocchio's Coriolis matrix :math:`C(q, v)` at :math:`v = T\eta`
(:math:`\dot M = C + C^\top`) and :math:`Z = \dot R\,T`. Then, exactly,

.. math::
    \dot T = -T Z, \qquad
    D = T^\top D_0 T - S^\top + Z^\top, \qquad
    \frac{\partial \eta^d}{\partial q} T \eta = Z \eta^d ,

and :math:`D + D^\top = 2 T^\top D_0 T` (the gyroscopic part is skew). Only
:math:`Z` depends on the factor:

* ``CHOLESKY`` (the paper's lower-triangular T, Section 6): from Pinocchio's
  :math:`M = U\,\mathrm{diag}(d)\,U^\top`, :math:`R = \mathrm{diag}(d)^{1/2} U^\top`,
  :math:`T = U^{-\top}\mathrm{diag}(d)^{-1/2}`, and :math:`Z = \dot R T` is lower
  triangular with :math:`Z + Z^\top = S + S^\top`, i.e.
  :math:`Z = \mathrm{strict\_lower}(S + S^\top) + \mathrm{diag}(S)`.
* ``SYMMETRIC`` (:math:`T = M^{-1/2}`): with :math:`M = V\,\mathrm{diag}(w)\,V^\top`,
  :math:`R = M^{1/2}` solves :math:`R\dot R + \dot R R = \dot M`, so in M's eigenbasis
  :math:`\dot R'_{ij} = X_{ij} / (\sqrt{w_i} + \sqrt{w_j})` with
  :math:`X = V^\top \dot M V`, and :math:`Z = V \dot R' \mathrm{diag}(w)^{-1/2} V^\top`.

Everything here runs inside one compiled call per control step (numba), writing
into a preallocated workspace: ``mats`` of shape ``(N_MATS, nv, nv)`` and ``vecs``
of shape ``(N_VECS, nv)`` indexed by the constants below. The law needs only the
products :math:`D\eta`, :math:`D\eta^d` and :math:`Z\eta^d`, so D and Z are
applied as operators (:func:`d_apply`, :func:`z_apply`) and never formed in the
control step; :func:`d_matrix` and :func:`z_matrix` form them, column by column from
the same operators, for the model layer and the tests.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit

CHOLESKY = 0
SYMMETRIC = 1

STATUS_OK = 0
STATUS_SINGULAR = 1
STATUS_NONFINITE = 2
STATUS_LAMBDA_NOT_PD = 4
STATUS_PROX_INEXACT = 8

# Workspace matrix slots.
R = 0  # T^{-1}
T = 1  # T
EIGVEC = 2  # V (symmetric factor)
RATE = 3  # S = T^T C T (Cholesky) or Rdot' diag(w)^{-1/2} in M's eigenbasis (symmetric)
SCRATCH = 4
N_STATE_MATS = 5
# Workspace vector slots.
P = 0  # momentum p
ETA = 1  # eta = T^T p
VEL = 2  # v = T eta
ETA_D = 3  # eta_d = T^{-1} qd_d
ETA_ERR = 4  # eta~ = eta - eta_d
SQRT_W = 5  # sqrt of the pivots (Cholesky) or eigenvalues (symmetric) of M
D_ETA = 6  # D eta
D_ETA_D = 7  # D eta_d
Z_ETA_D = 8  # Z eta_d = (d eta_d / dq) T eta
DAMPING = 9  # D_0 diagonal
VSCRATCH = 10
VSCRATCH2 = 11
N_STATE_VECS = 12

_jit = inline_jit


@_jit
def factor(M, U, d, code, R_out, T_out, sqrt_w, V_out):
    r"""Fill :math:`R = T^{-1}` and :math:`T` (``Definition_T``) for the chosen factor.

    Args:
        M: Inertia matrix, upper triangle filled (CRBA), ``(n, n)``.
        U: Unit upper-triangular factor of :math:`M = U \mathrm{diag}(d) U^\top` (Pinocchio).
        d: Pivots of that factorization, ``(n,)``.
        code: ``CHOLESKY`` or ``SYMMETRIC``.
        R_out, T_out: Outputs ``(n, n)``.
        sqrt_w: Output ``(n,)``: :math:`\sqrt{d}` or :math:`\sqrt{w}` (eigenvalues of M).
        V_out: Output ``(n, n)``: eigenvectors of M (symmetric factor only).

    Returns:
        ``STATUS_OK`` or ``STATUS_SINGULAR``.
    """
    n = M.shape[0]
    if code == CHOLESKY:
        for i in range(n):
            if not (d[i] > 0.0) or not np.isfinite(d[i]):
                return STATUS_SINGULAR
            sqrt_w[i] = np.sqrt(d[i])
        # R = diag(d)^{1/2} U^T (lower).  T = U^{-T} diag(d)^{-1/2} (lower): row i of
        # U^{-T} is column i of U^{-1}, found by back substitution U w = e_i.
        for i in range(n):
            for j in range(n):
                R_out[i, j] = sqrt_w[i] * U[j, i] if j <= i else 0.0
                T_out[i, j] = 0.0
        for col in range(n):
            T_out[col, col] = 1.0
            for i in range(col - 1, -1, -1):
                acc = 0.0
                for k in range(i + 1, col + 1):
                    acc -= U[i, k] * T_out[col, k]
                T_out[col, i] = acc
        for i in range(n):
            for j in range(i + 1):
                T_out[i, j] /= sqrt_w[j]
        return STATUS_OK
    status = symmetric_eigen(M, V_out, sqrt_w)
    if status != STATUS_OK:
        return status
    for i in range(n):
        sqrt_w[i] = np.sqrt(sqrt_w[i])
    V = V_out
    for i in range(n):
        for j in range(i + 1):
            r = 0.0
            t = 0.0
            for k in range(n):
                vv = V[i, k] * V[j, k]
                r += vv * sqrt_w[k]
                t += vv / sqrt_w[k]
            R_out[i, j] = r
            R_out[j, i] = r
            T_out[i, j] = t
            T_out[j, i] = t
    return STATUS_OK


@_jit
def symmetric_eigen(M, V, w):
    r"""Eigendecomposition of a positive definite M by :func:`jacobi_eigen`.

    Returns:
        ``STATUS_OK``, or ``STATUS_SINGULAR`` if M is not finite or not positive definite.
    """
    status = jacobi_eigen(M, V, w)
    if status != STATUS_OK:
        return status
    for i in range(M.shape[0]):
        if not (w[i] > 0.0):
            return STATUS_SINGULAR
    return STATUS_OK


@_jit
def jacobi_eigen(M, V, w):
    r"""Eigendecomposition :math:`M = V \mathrm{diag}(w) V^\top` by cyclic Jacobi, warm-started.

    ``V`` holds on entry the previous step's eigenvectors (or zeros: start from I);
    they are re-orthonormalized, :math:`B = V^\top M V` is formed and rotated to
    diagonal until every off-diagonal entry satisfies
    :math:`|b_{pq}| \le 10^{-16}\sqrt{|b_{pp} b_{qq}|}` (full working accuracy).
    Along a control loop M changes little between steps, so one or two sweeps
    suffice, several times faster than LAPACK's ``syevd`` through
    ``numpy.linalg.eigh`` at n = 7. Only the upper triangle of M is read.

    Returns:
        ``STATUS_OK``, or ``STATUS_SINGULAR`` if M is not finite (w unsorted, any sign).
    """
    n = M.shape[0]
    for i in range(n):
        for j in range(i, n):
            if not np.isfinite(M[i, j]):
                return STATUS_SINGULAR
    # Modified Gram-Schmidt on the warm start; restart from I if it is degenerate.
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
    # B = V^T M V with M symmetric from its upper triangle.
    W = np.empty((n, n))
    B = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += (M[i, k] if i <= k else M[k, i]) * V[k, j]
            W[i, j] = acc
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for k in range(n):
                acc += V[k, i] * W[k, j]
            B[i, j] = acc
            B[j, i] = acc
    for _sweep in range(60):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                bpq = B[p, q]
                if abs(bpq) <= 1e-16 * np.sqrt(abs(B[p, p] * B[q, q])):
                    continue
                rotated = True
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
        if not rotated:
            break
    for i in range(n):
        w[i] = B[i, i]
    return STATUS_OK


@inline_jit
def rate_data(C, T_, sqrt_w, V, code, rate, scratch):
    r"""Fill the matrix from which :math:`Z = \dot R T` is applied (module docstring).

    Cholesky: :math:`S = T^\top C T` (T lower triangular). Symmetric:
    :math:`X_{ij} / ((\sqrt{w_i} + \sqrt{w_j})\sqrt{w_j})` with :math:`X = V^\top \dot M V`,
    so that :math:`Z = V\,\mathrm{rate}\,V^\top`.
    """
    n = C.shape[0]
    for i in range(n):
        for j in range(n):
            scratch[i, j] = 0.0
            rate[i, j] = 0.0
    if code == CHOLESKY:
        # scratch = C T, T lower: (C T)_{ij} = sum_{k >= j} C_ik T_kj
        for i in range(n):
            for k in range(n):
                c = C[i, k]
                for j in range(k + 1):
                    scratch[i, j] += c * T_[k, j]
        # rate = T^T scratch: sum_{k >= i} T_ki scratch_kj
        for k in range(n):
            for i in range(k + 1):
                t = T_[k, i]
                for j in range(n):
                    rate[i, j] += t * scratch[k, j]
        return
    # scratch = (C + C^T) V ; rate = V^T scratch, scaled.
    for i in range(n):
        for k in range(n):
            c = C[i, k] + C[k, i]
            for j in range(n):
                scratch[i, j] += c * V[k, j]
    for k in range(n):
        for i in range(n):
            vk = V[k, i]
            for j in range(n):
                rate[i, j] += vk * scratch[k, j]
    for i in range(n):
        for j in range(n):
            rate[i, j] /= (sqrt_w[i] + sqrt_w[j]) * sqrt_w[j]


@inline_jit
def z_apply(code, mats, x, out, transpose, tmp):
    r"""``out = Z x`` (or :math:`Z^\top x` when ``transpose``), :math:`Z = \dot R T`."""
    n = x.shape[0]
    rate = mats[RATE]
    if code == CHOLESKY:
        # Z = strict_lower(S + S^T) + diag(S)
        for i in range(n):
            acc = rate[i, i] * x[i]
            if transpose:
                for j in range(i + 1, n):
                    acc += (rate[j, i] + rate[i, j]) * x[j]
            else:
                for j in range(i):
                    acc += (rate[i, j] + rate[j, i]) * x[j]
            out[i] = acc
        return
    V = mats[EIGVEC]
    for i in range(n):  # tmp = V^T x
        acc = 0.0
        for k in range(n):
            acc += V[k, i] * x[k]
        tmp[i] = acc
    for i in range(n):  # out = rate tmp (or rate^T tmp), reusing out as the middle vector
        acc = 0.0
        for k in range(n):
            acc += (rate[k, i] if transpose else rate[i, k]) * tmp[k]
        out[i] = acc
    for i in range(n):
        tmp[i] = out[i]
    for i in range(n):  # out = V tmp
        acc = 0.0
        for k in range(n):
            acc += V[i, k] * tmp[k]
        out[i] = acc


@inline_jit
def d_apply(code, mats, C, damping, x, out, tmp, tmp2):
    r"""``out = D x`` with :math:`D = T^\top D_0 T - T^\top C^\top T + Z^\top` (``Square_PH_sys``)."""
    n = x.shape[0]
    Tm = mats[T]
    for i in range(n):  # tmp = T x
        acc = 0.0
        for k in range(n):
            acc += Tm[i, k] * x[k]
        tmp[i] = acc
    for i in range(n):  # tmp2 = D0 T x - C^T T x
        acc = damping[i] * tmp[i]
        for k in range(n):
            acc -= C[k, i] * tmp[k]
        tmp2[i] = acc
    z_apply(code, mats, x, out, True, tmp)
    for i in range(n):
        acc = out[i]
        for k in range(n):
            acc += Tm[k, i] * tmp2[k]
        out[i] = acc


@_jit
def momentum_state(M, U, d, C, x, velocity_given, qd_d, code, need_d_eta_d, mats, vecs):
    r"""One control step's momentum terms (``Square_PH_sys`` and the error system).

    Fills R, T, the rate matrix, and the vectors p, eta = T^T p, v = T eta,
    eta_d = T^{-1} qd_d, eta~, D eta, Z eta_d and (if ``need_d_eta_d``) D eta_d.

    Args:
        M, U, d: Pinocchio's CRBA inertia and its :math:`U D U^\top` factorization.
        C: Coriolis matrix at the current velocity, ``(n, n)``.
        x: Momentum p, or velocity v when ``velocity_given`` (then p = M v), ``(n,)``.
        velocity_given: See ``x``.
        qd_d: Desired joint velocity :math:`\dot q^d`, ``(n,)``.
        code: ``CHOLESKY`` or ``SYMMETRIC``.
        need_d_eta_d: Also form D eta_d (the KPES law needs it; PBSMC only D eta).
        mats, vecs: Workspace (module docstring); ``vecs[DAMPING]`` holds :math:`D_0`.

    Returns:
        ``STATUS_OK`` or ``STATUS_SINGULAR``.
    """
    n = M.shape[0]
    Rm = mats[R]
    Tm = mats[T]
    status = factor(M, U, d, code, Rm, Tm, vecs[SQRT_W], mats[EIGVEC])
    if status != STATUS_OK:
        return status
    p = vecs[P]
    if velocity_given:
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += (M[i, k] if i <= k else M[k, i]) * x[k]
            p[i] = acc
    else:
        for i in range(n):
            p[i] = x[i]
    eta = vecs[ETA]
    eta_d = vecs[ETA_D]
    for i in range(n):
        acc_e = 0.0
        acc_d = 0.0
        for k in range(n):
            acc_e += Tm[k, i] * p[k]
            acc_d += Rm[i, k] * qd_d[k]
        eta[i] = acc_e
        eta_d[i] = acc_d
        vecs[ETA_ERR, i] = acc_e - acc_d
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += Tm[i, k] * eta[k]
        vecs[VEL, i] = acc
    rate_data(C, Tm, vecs[SQRT_W], mats[EIGVEC], code, mats[RATE], mats[SCRATCH])
    damping = vecs[DAMPING]
    d_apply(code, mats, C, damping, eta, vecs[D_ETA], vecs[VSCRATCH], vecs[VSCRATCH2])
    if need_d_eta_d:
        d_apply(code, mats, C, damping, eta_d, vecs[D_ETA_D], vecs[VSCRATCH], vecs[VSCRATCH2])
    z_apply(code, mats, eta_d, vecs[Z_ETA_D], False, vecs[VSCRATCH])
    return STATUS_OK


@_jit
def z_matrix(code, mats, out):
    r"""Form :math:`Z = \dot R T` ``(n, n)`` from a filled workspace (column by column)."""
    n = out.shape[0]
    e = np.zeros(n)
    col = np.empty(n)
    tmp = np.empty(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        z_apply(code, mats, e, col, False, tmp)
        out[:, j] = col


@_jit
def d_matrix(code, mats, C, damping, out):
    r"""Form :math:`D(q, \eta)` ``(n, n)`` from a filled workspace (column by column)."""
    n = out.shape[0]
    e = np.zeros(n)
    col = np.empty(n)
    tmp = np.empty(n)
    tmp2 = np.empty(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        d_apply(code, mats, C, damping, e, col, tmp, tmp2)
        out[:, j] = col
