r"""The box QP :math:`\min \tfrac12 z^\top H z - c^\top z`, lo <= z <= hi, by a primal active set."""

from __future__ import annotations

from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.kernels.implicit.linalg import cholesky, cholesky_solve, matvec, spectral, to_eigenbasis
from pbsmc_robot.kernels.potentials import L1L2

MAX_BOX_ITERATIONS = 200


@inline_jit
def _project_start(H, c, lo, hi, z, state):
    """Put the warm start on its bounds (or in the box); returns the problem's scale."""
    scale = 0.0
    for i in range(c.shape[0]):
        if state[i] < 0.0:
            z[i] = lo[i]
        elif state[i] > 0.0:
            z[i] = hi[i]
        else:
            z[i] = min(max(z[i], lo[i]), hi[i])
        scale = max(scale, abs(c[i]), abs(H[i, i]) * max(abs(lo[i]), abs(hi[i])))
    return scale


@inline_jit
def _face_minimizer(H, c, z, state, Lc, rhs, idx):
    """The minimizer on the face, :math:`H_{FF} z_F = c_F - H_{FB} z_B`, into ``rhs[:m]``; m, or -1 (not PD)."""
    n = c.shape[0]
    m = 0
    for i in range(n):
        if state[i] == 0.0:
            idx[m] = i
            m += 1
    if m > 0:
        if not cholesky(H, Lc, idx, m):
            return -1
        for a in range(m):
            i = idx[a]
            acc = c[i]
            for j in range(n):
                if state[j] != 0.0:
                    acc -= H[i, j] * z[j]
            rhs[a] = acc
        cholesky_solve(Lc, rhs, m)
    return m


@inline_jit
def _blocking_bound(lo, hi, z, rhs, sol, idx, m):
    """The step towards the face's minimizer (``sol[:m]``) and the first bound it meets (-1: none)."""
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
    return step, block


@inline_jit
def _worst_multiplier(H, c, z, state, tol):
    """The bound whose multiplier has the wrong sign by most (the gradient H z - c must point out); -1: none."""
    n = c.shape[0]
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
    return release


@kernel_jit
def box_qp(H, c, lo, hi, z, state, Lc, rhs, sol, idx):
    r"""Primal active-set solution of :math:`\min \tfrac12 z^\top H z - c^\top z`, lo <= z <= hi.

    H symmetric positive definite. ``z`` and ``state`` (-1 at lo, 0 free, +1 at hi) are the
    warm start on entry and the solution on exit. Strictly convex, so the method ends in
    finitely many changes of the active set (each one lowers the objective). ``Lc``, ``rhs``,
    ``sol`` and ``idx`` are the face solve's factor, right-hand side, minimizer and free indices.

    Returns:
        The number of iterations, or -1 if it did not converge (or H is not PD on a face).
    """
    tol = 1e-14 * _project_start(H, c, lo, hi, z, state)
    for it in range(MAX_BOX_ITERATIONS):
        m = _face_minimizer(H, c, z, state, Lc, rhs, idx)
        if m < 0:
            return -1
        step, block = _blocking_bound(lo, hi, z, rhs, sol, idx, m)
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
        release = _worst_multiplier(H, c, z, state, tol)
        if release < 0:
            return it + 1
        state[release] = 0.0
    return -1


@kernel_jit
def prox_box(potential, h, w, V, eigp, L, iw, g, x):
    r"""L1L2, and NormPotential with s = 1, r = 1: one box QP in z.

    The dual :math:`\min_{\|z\|_\infty\le1} \tfrac12 h'\alpha z^\top L z - w^\top z`, g = αz,
    x = w - h'αLz (``NormPotential``: α = k); for L1L2, with :math:`P = (I + h'\beta L)^{-1}`,
    L replaced by PL (same eigenvectors) and w by Pw, and g = αz + βx.
    """
    n = w.shape[0]
    H = iw.hessian
    wv = iw.start
    if potential.kind == L1L2:
        alpha, beta = potential.alpha, potential.beta
        # P = (I + h beta L)^-1: w <- P w, L <- P L (same eigenvectors).
        wp = iw.start_basis
        to_eigenbasis(V, w, wp)
        for i in range(n):
            iw.l1l2_start_basis[i] = wp[i] / (1.0 + h * beta * eigp[i])
            iw.l1l2_eig[i] = eigp[i] / (1.0 + h * beta * eigp[i])
        matvec(V, iw.l1l2_start_basis, wv)
        spectral(V, iw.l1l2_eig, H)
    else:
        alpha, beta = potential.k, 0.0
        for i in range(n):
            wv[i] = w[i]
            for j in range(n):
                H[i, j] = L[i, j]
    # H <- h alpha (P) L; min 1/2 z^T H z - w^T z on the unit box.
    for i in range(n):
        for j in range(n):
            H[i, j] *= h * alpha
        iw.qp_linear[i] = wv[i]
        iw.qp_lower[i] = -1.0
        iw.qp_upper[i] = 1.0
    z = iw.qp_z
    its = box_qp(H, iw.qp_linear, iw.qp_lower, iw.qp_upper, z, iw.qp_state, iw.cholesky, iw.qp_rhs,
                 iw.qp_solution, iw.free_index)  # fmt: skip
    for i in range(n):
        acc = wv[i]
        for j in range(n):
            acc -= H[i, j] * z[j]
        x[i] = acc  # x = P w - h alpha P L z
    for i in range(n):
        g[i] = alpha * z[i] + beta * x[i]
    return its
