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
per purpose) generated from the field specification :data:`MOMENTUM`. The law needs only the
products :math:`D\eta`, :math:`D\eta^d` and :math:`Z\eta^d`, so D and Z are
applied as operators (:func:`d_apply`, :func:`z_apply`) and never formed in the
control step; :func:`d_matrix` and :func:`z_matrix` form them, column by column from
the same operators, for :class:`pbsmc_robot.transform.MomentumTransform` and the tests.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.eigen import jacobi_eigen, symmetric_eigen
from pbsmc_robot.kernels.layout import MATRIX, VECTOR, Field, Layout
from pbsmc_robot.kernels.status import STATUS_OK, STATUS_SINGULAR

CHOLESKY = 0
SYMMETRIC = 1

MOMENTUM = Layout(
    "MomentumWorkspace",
    __name__,
    [
        Field("R", MATRIX, ":math:`R = T^{-1}`."),
        Field("T", MATRIX, "The factor :math:`T(q)`."),
        Field("eigvec", MATRIX, "Eigenvectors V of M (symmetric factor; warm start of the next step's Jacobi sweep)."),
        Field(
            "rate",
            MATRIX,
            r":math:`S = T^\top C T` (Cholesky) or :math:`\dot R' \mathrm{diag}(w)^{-1/2}` in M's eigenbasis.",
        ),
        Field(
            "rate_product",
            MATRIX,
            r":math:`C T` (Cholesky) or :math:`(C + C^\top) V` (symmetric), on the way to ``rate``.",
        ),
        Field("jacobi_mv", MATRIX, ":func:`~pbsmc_robot.kernels.eigen.jacobi_eigen` on M: M V."),
        Field(
            "jacobi_rotated",
            MATRIX,
            r":func:`~pbsmc_robot.kernels.eigen.jacobi_eigen` on M: :math:`V^\top M V`, rotated to diagonal.",
        ),
        Field("p", VECTOR, "Momentum p."),
        Field("eta", VECTOR, r":math:`\eta = T^\top p`."),
        Field("v", VECTOR, r"Velocity :math:`v = T\eta`."),
        Field("eta_d", VECTOR, r":math:`\eta^d = T^{-1}\dot q^d`."),
        Field("eta_err", VECTOR, r":math:`\tilde\eta = \eta - \eta^d`."),
        Field("sqrt_w", VECTOR, "Square roots of the pivots (Cholesky) or eigenvalues (symmetric) of M."),
        Field("d_eta", VECTOR, r":math:`D\eta`."),
        Field("d_eta_d", VECTOR, r":math:`D\eta^d` (KPES only)."),
        Field("z_eta_d", VECTOR, r":math:`Z\eta^d = (\partial\eta^d/\partial q) T\eta`."),
        Field("damping", VECTOR, ":math:`D_0`, the joint damping diagonal (set once)."),
        Field("t_x", VECTOR, ":func:`d_apply`: T x."),
        Field("damping_force", VECTOR, r":func:`d_apply`: :math:`D_0 T x - C^\top T x`."),
        Field("basis", VECTOR, r":func:`z_apply`: :math:`V^\top x` (symmetric factor)."),
    ],
)
"""The momentum workspace's fields, in storage order (one purpose each)."""
MomentumWorkspace = MOMENTUM.type
views = MOMENTUM.views
"""The :data:`MomentumWorkspace` of storage from :func:`allocate` (compiled, inlined)."""
allocate = MOMENTUM.allocate
"""Zeroed storage ``(mats, vecs)`` of one momentum workspace for ``n`` joints."""

__all__ = [
    "CHOLESKY",
    "MOMENTUM",
    "SYMMETRIC",
    "MomentumWorkspace",
    "allocate",
    "d_apply",
    "d_matrix",
    "factor",
    "jacobi_eigen",
    "momentum_state",
    "rate_data",
    "symmetric_eigen",
    "views",
    "z_apply",
    "z_matrix",
]


@inline_jit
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


@inline_jit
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


@inline_jit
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


@inline_jit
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
