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
into a preallocated workspace, a :class:`MomentumWorkspace` of named views (one array
per purpose) on storage from :func:`allocate`, built by :func:`views`. The law needs only the
products :math:`D\eta`, :math:`D\eta^d` and :math:`Z\eta^d`, so D and Z are
applied as operators (:func:`d_apply`, :func:`z_apply`) and never formed in the
control step; :func:`d_matrix` and :func:`z_matrix` form them, column by column from
the same operators, for :class:`pbsmc_robot.transform.MomentumTransform` and the tests.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pbsmc_robot._jit import inline_jit

CHOLESKY = 0
SYMMETRIC = 1

STATUS_OK = 0
STATUS_SINGULAR = 1
STATUS_NONFINITE = 2
STATUS_LAMBDA_NOT_PD = 4
STATUS_PROX_INEXACT = 8


class MomentumWorkspace(NamedTuple):
    r"""Named views of one momentum workspace: matrices ``(n, n)``, vectors ``(n,)``.

    One array per purpose; nothing is reused for two things within a step.
    """

    R: np.ndarray
    """:math:`R = T^{-1}`."""
    T: np.ndarray
    """The factor :math:`T(q)`."""
    eigvec: np.ndarray
    """Eigenvectors V of M (symmetric factor; warm start of the next step's Jacobi sweep)."""
    rate: np.ndarray
    r""":math:`S = T^\top C T` (Cholesky) or :math:`\dot R' \mathrm{diag}(w)^{-1/2}` in M's eigenbasis."""
    rate_product: np.ndarray
    r""":math:`C T` (Cholesky) or :math:`(C + C^\top) V` (symmetric), on the way to ``rate``."""
    jacobi_mv: np.ndarray
    """:func:`jacobi_eigen`: M V."""
    jacobi_rotated: np.ndarray
    r""":func:`jacobi_eigen`: :math:`V^\top M V`, rotated to diagonal."""
    p: np.ndarray
    """Momentum p."""
    eta: np.ndarray
    r""":math:`\eta = T^\top p`."""
    v: np.ndarray
    r"""Velocity :math:`v = T\eta`."""
    eta_d: np.ndarray
    r""":math:`\eta^d = T^{-1}\dot q^d`."""
    eta_err: np.ndarray
    r""":math:`\tilde\eta = \eta - \eta^d`."""
    sqrt_w: np.ndarray
    """Square roots of the pivots (Cholesky) or eigenvalues (symmetric) of M."""
    d_eta: np.ndarray
    r""":math:`D\eta`."""
    d_eta_d: np.ndarray
    r""":math:`D\eta^d` (KPES only)."""
    z_eta_d: np.ndarray
    r""":math:`Z\eta^d = (\partial\eta^d/\partial q) T\eta`."""
    damping: np.ndarray
    """:math:`D_0`, the joint damping diagonal (set once)."""
    t_x: np.ndarray
    """:func:`d_apply`: T x."""
    damping_force: np.ndarray
    r""":func:`d_apply`: :math:`D_0 T x - C^\top T x`."""
    basis: np.ndarray
    r""":func:`z_apply`: :math:`V^\top x` (symmetric factor)."""


N_MATRICES = 7
"""Matrix fields of :class:`MomentumWorkspace` (its first seven)."""
N_VECTORS = len(MomentumWorkspace._fields) - N_MATRICES
"""Vector fields of :class:`MomentumWorkspace`."""


def allocate(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Storage ``(mats (N_MATRICES, n, n), vecs (N_VECTORS, n))`` of one workspace for ``n`` joints."""
    return np.zeros((N_MATRICES, n, n)), np.zeros((N_VECTORS, n))


_jit = inline_jit


@inline_jit
def views(mats, vecs, m=0, v=0):
    """The :class:`MomentumWorkspace` of storage rows ``mats[m:m + N_MATRICES]``, ``vecs[v:v + N_VECTORS]``.

    Rows are taken by integer index, never by slice, so that every view keeps the storage's
    C layout (a sliced view is typed with any layout and compiles to slower loops).
    """
    return MomentumWorkspace(
        mats[m], mats[m + 1], mats[m + 2], mats[m + 3], mats[m + 4], mats[m + 5], mats[m + 6],
        vecs[v], vecs[v + 1], vecs[v + 2], vecs[v + 3], vecs[v + 4], vecs[v + 5], vecs[v + 6], vecs[v + 7],
        vecs[v + 8], vecs[v + 9], vecs[v + 10], vecs[v + 11], vecs[v + 12],
    )  # fmt: skip


@_jit
def factor(M, U, d, code, R_out, T_out, sqrt_w, V_out, W, B):
    r"""Fill :math:`R = T^{-1}` and :math:`T` (``Definition_T``) for the chosen factor.

    Args:
        M: Inertia matrix, upper triangle filled (CRBA), ``(n, n)``.
        U: Unit upper-triangular factor of :math:`M = U \mathrm{diag}(d) U^\top` (Pinocchio).
        d: Pivots of that factorization, ``(n,)``.
        code: ``CHOLESKY`` or ``SYMMETRIC``.
        R_out, T_out: Outputs ``(n, n)``.
        sqrt_w: Output ``(n,)``: :math:`\sqrt{d}` or :math:`\sqrt{w}` (eigenvalues of M).
        V_out: Output ``(n, n)``: eigenvectors of M (symmetric factor only).
        W, B: Scratch ``(n, n)`` of the eigendecomposition (:func:`jacobi_eigen`).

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
    status = symmetric_eigen(M, V_out, sqrt_w, W, B)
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


@_jit
def jacobi_eigen(M, V, w, W, B):
    r"""Eigendecomposition :math:`M = V \mathrm{diag}(w) V^\top` by cyclic Jacobi, warm-started.

    ``V`` holds on entry the previous step's eigenvectors (or zeros: start from I); ``W`` and
    ``B`` are scratch ``(n, n)`` (no allocation in the control step);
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
    # B = V^T M V with M symmetric from its upper triangle (W, B: the caller's scratch).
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
def z_apply(code, ws, x, out, transpose):
    r"""``out = Z x`` (or :math:`Z^\top x` when ``transpose``), :math:`Z = \dot R T`, from ``ws``."""
    n = x.shape[0]
    rate = ws.rate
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
    V = ws.eigvec
    tmp = ws.basis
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
def d_apply(code, ws, C, x, out):
    r"""``out = D x`` with :math:`D = T^\top D_0 T - T^\top C^\top T + Z^\top` (``Square_PH_sys``)."""
    n = x.shape[0]
    Tm = ws.T
    damping = ws.damping
    tmp = ws.t_x
    tmp2 = ws.damping_force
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
    z_apply(code, ws, x, out, True)
    for i in range(n):
        acc = out[i]
        for k in range(n):
            acc += Tm[k, i] * tmp2[k]
        out[i] = acc


@_jit
def momentum_state(M, U, d, C, x, velocity_given, qd_d, code, need_d_eta_d, ws):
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
        ws: :class:`MomentumWorkspace`; ``ws.damping`` holds :math:`D_0`.

    Returns:
        ``STATUS_OK`` or ``STATUS_SINGULAR``.
    """
    n = M.shape[0]
    Rm = ws.R
    Tm = ws.T
    status = factor(M, U, d, code, Rm, Tm, ws.sqrt_w, ws.eigvec, ws.jacobi_mv, ws.jacobi_rotated)
    if status != STATUS_OK:
        return status
    p = ws.p
    if velocity_given:
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += (M[i, k] if i <= k else M[k, i]) * x[k]
            p[i] = acc
    else:
        for i in range(n):
            p[i] = x[i]
    eta = ws.eta
    eta_d = ws.eta_d
    eta_err = ws.eta_err
    for i in range(n):
        acc_e = 0.0
        acc_d = 0.0
        for k in range(n):
            acc_e += Tm[k, i] * p[k]
            acc_d += Rm[i, k] * qd_d[k]
        eta[i] = acc_e
        eta_d[i] = acc_d
        eta_err[i] = acc_e - acc_d
    vel = ws.v
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += Tm[i, k] * eta[k]
        vel[i] = acc
    rate_data(C, Tm, ws.sqrt_w, ws.eigvec, code, ws.rate, ws.rate_product)
    d_apply(code, ws, C, eta, ws.d_eta)
    if need_d_eta_d:
        d_apply(code, ws, C, eta_d, ws.d_eta_d)
    z_apply(code, ws, eta_d, ws.z_eta_d, False)
    return STATUS_OK


@_jit
def z_matrix(code, ws, out):
    r"""Form :math:`Z = \dot R T` ``(n, n)`` from a filled workspace (column by column)."""
    n = out.shape[0]
    e = np.zeros(n)
    col = np.empty(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        z_apply(code, ws, e, col, False)
        out[:, j] = col


@_jit
def d_matrix(code, ws, C, out):
    r"""Form :math:`D(q, \eta)` ``(n, n)`` from a filled workspace (column by column)."""
    n = out.shape[0]
    e = np.zeros(n)
    col = np.empty(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        d_apply(code, ws, C, e, col)
        out[:, j] = col
