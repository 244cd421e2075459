r"""The implicit reaching step: the metric (:math:`\tilde\Lambda` or its positive part) and each potential's solver.

:func:`positive_metric` decomposes :math:`\tilde\Lambda = V\mathrm{diag}(\lambda)V^\top` (Jacobi,
warm-started) and rebuilds the metric with the eigenvalues floored at
:math:`\epsilon = 10^{-6}\max|\lambda|`; :func:`proximal_solve` then solves
:math:`x = w - h'Lg,\ g \in \partial U(x)` for a compiled potential (:func:`proximal_step`: both).
A potential written in Python is solved by its own ``proximal`` method between the kernels
(docs/architecture.md), from the same metric.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.kernels.eigen import jacobi_eigen
from pbsmc_robot.kernels.implicit.box import prox_box
from pbsmc_robot.kernels.implicit.linalg import matvec, spectral, to_eigenbasis
from pbsmc_robot.kernels.implicit.norm2 import prox_norm2
from pbsmc_robot.kernels.implicit.roots import prox_norm_other
from pbsmc_robot.kernels.potentials import L1L2, NORM, QUADRATIC
from pbsmc_robot.kernels.status import STATUS_LAMBDA_NOT_PD, STATUS_NONFINITE, STATUS_OK, STATUS_PROX_INEXACT

POSITIVE_PART_FLOOR = 1e-6
"""Eigenvalues of Lambda~ below this fraction of max |lambda| are raised to it (positive part)."""


@inline_jit
def positive_metric(lam, iw):
    r"""The metric of the step into ``iw.metric``: :math:`\tilde\Lambda`, or its positive part.

    ``iw.eigvec`` warm-starts the eigenvectors; on exit ``iw.eig`` holds Lambda~'s eigenvalues
    and ``iw.eig_used`` the floored ones. The metric is rebuilt from them even when nothing was
    floored, so that it and its inverse (s = inf, Newton) agree to rounding; it equals Lambda~
    to rounding then.

    Returns:
        ``STATUS_LAMBDA_NOT_PD`` (the positive part is used), ``STATUS_NONFINITE`` (Lambda~ not
        finite), or ``STATUS_OK``.
    """
    n = lam.shape[0]
    status = STATUS_OK
    V = iw.eigvec
    eig = iw.eig
    eigp = iw.eig_used
    if jacobi_eigen(lam, V, eig, iw.jacobi_mv, iw.jacobi_rotated) != STATUS_OK:
        return STATUS_NONFINITE
    top = 0.0
    lmin = np.inf
    for i in range(n):
        top = max(top, abs(eig[i]))
        lmin = min(lmin, eig[i])
    floor = POSITIVE_PART_FLOOR * top + 1e-300
    if not (lmin > 0.0):
        status |= STATUS_LAMBDA_NOT_PD
    for i in range(n):
        eigp[i] = max(eig[i], floor)
    spectral(V, eigp, iw.metric)
    return status


@inline_jit
def proximal_solve(potential, w, h, iw, g, x):
    """The compiled potential's solver from the metric of :func:`positive_metric`: the iteration count (-1: inexact)."""
    n = w.shape[0]
    V = iw.eigvec
    L = iw.metric
    eigp = iw.eig_used
    wp = iw.start_basis
    kind = potential.kind
    its = 0
    if kind == QUADRATIC:  # (I + h' k L) x = w, diagonal in the eigenbasis
        kq = potential.k
        to_eigenbasis(V, w, wp)
        for i in range(n):
            iw.x_basis[i] = wp[i] / (1.0 + h * kq * eigp[i])
        matvec(V, iw.x_basis, x)
        for i in range(n):
            g[i] = kq * x[i]
    elif kind == NORM and potential.s == 2.0:
        to_eigenbasis(V, w, wp)
        its = prox_norm2(potential.k, potential.r, h, wp, eigp, iw.g_basis, iw.x_basis, iw.scaled_start)
        matvec(V, iw.g_basis, g)
        matvec(V, iw.x_basis, x)
    elif kind == L1L2 or (kind == NORM and potential.s == 1.0 and potential.r == 1.0):
        its = prox_box(potential, h, w, V, eigp, L, iw, g, x)
    elif kind == NORM:
        its = prox_norm_other(potential.k, potential.r, potential.s, h, w, V, eigp, L, iw, g, x)
    return its


@inline_jit
def solution_status(x, g, its):
    """``STATUS_NONFINITE`` if x or g is not finite, ``STATUS_PROX_INEXACT`` if ``its < 0``."""
    status = STATUS_OK
    for i in range(x.shape[0]):
        if not (np.isfinite(x[i]) and np.isfinite(g[i])):
            status |= STATUS_NONFINITE
    if its < 0:
        status |= STATUS_PROX_INEXACT
    return status


@kernel_jit
def proximal_step(potential, w, lam, h, iw, g, x):
    r"""Solve :math:`x = w - h\tilde\Lambda^+ g,\ g \in \partial U(x)` for a compiled potential.

    Args:
        potential: One :data:`pbsmc_robot.kernels.potentials.POTENTIAL` record.
        w: Start of the step, :math:`\sigma_k + h'\hat d_k`, ``(n,)``.
        lam: :math:`\tilde\Lambda`, symmetric ``(n, n)``.
        h: Horizon :math:`h' > 0`, s.
        iw: The :data:`~pbsmc_robot.kernels.implicit.workspace.ImplicitWorkspace`; ``iw.eigvec``
            warm-starts the eigenvectors, ``iw.qp_z, iw.qp_state`` the box QP. On exit
            ``iw.metric`` holds the metric used and ``iw.eig`` Lambda~'s eigenvalues.
        g: Output, the implicit gradient ``(n,)``.
        x: Output, the proximal point ``(n,)``.

    Returns:
        Status bits: ``STATUS_LAMBDA_NOT_PD`` (positive part used), ``STATUS_PROX_INEXACT``,
        ``STATUS_NONFINITE``.
    """
    status = positive_metric(lam, iw)
    if status == STATUS_NONFINITE:
        return status
    its = proximal_solve(potential, w, h, iw, g, x)
    return status | solution_status(x, g, its)
