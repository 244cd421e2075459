r"""The paper's equations, one compiled (inlined) function each, on the error system's arrays.

With the momentum terms of :mod:`pbsmc_robot.kernels.momentum` (R, T, Z, D, eta, eta_d, eta~)
and a surface's :math:`\sigma, \Phi_q, \Phi_\eta`:

=======================  =====================================  ==============================
label                    what                                   function
=======================  =====================================  ==============================
``def:Lambda_tilde``     :math:`\tilde\Lambda`                  :func:`lambda_tilde`
``Feedback_v``           PBSMC feedback (erratum 2)             :func:`pbsmc_feedback`
``lem_genKPES``          KPES feedback (``General_KPES_input``)  :func:`kpes_feedback`
``Feedback_Org2Err``     error-system input to torque           :func:`org2err_torque`
=======================  =====================================  ==============================

Each writes into arrays it is given and allocates nothing; the laws' kernels
(:mod:`pbsmc_robot.kernels.pbsmc`, :mod:`pbsmc_robot.kernels.kpes`) compose them.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.linalg import solve_in_place


@inline_jit
def phi_q_times_t(phi_q, Tm, diagonal, out):
    r""":math:`\Phi_q T` into ``out`` (row i of :math:`\Phi_q` is one entry when ``diagonal``)."""
    n = Tm.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.0
        if diagonal:
            a = phi_q[i, i]
            for j in range(n):
                out[i, j] = a * Tm[i, j]
        else:
            for k in range(n):
                a = phi_q[i, k]
                for j in range(n):
                    out[i, j] += a * Tm[k, j]


@inline_jit
def lambda_tilde(phi_q_t, phi_eta, eta_identity, lam):
    r"""``def:Lambda_tilde``: :math:`\tilde\Lambda = \Phi_q T \Phi_\eta^\top + \Phi_\eta T^\top\Phi_q^\top`.

    From :math:`\Phi_q T` (``phi_q_t``); ``eta_identity``: :math:`\Phi_\eta = I` (a linear
    surface), then :math:`\tilde\Lambda = \Phi_q T + (\Phi_q T)^\top`.
    """
    n = lam.shape[0]
    if eta_identity:
        for i in range(n):
            for j in range(i + 1):
                s = phi_q_t[i, j] + phi_q_t[j, i]
                lam[i, j] = s
                lam[j, i] = s
        return
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += phi_q_t[i, k] * phi_eta[j, k]
            lam[i, j] = acc
    for i in range(n):
        for j in range(i + 1):
            s = lam[i, j] + lam[j, i]
            lam[i, j] = s
            lam[j, i] = s


@inline_jit
def pbsmc_feedback(lam, grad, phi_q_t, eta_err, phi_eta, eta_identity, phi_eta_lu, d_eta, feedback, v_law):
    r"""``Feedback_v`` (erratum 2), the PBSMC feedback on the error system.

    .. math::
        v = D\tilde\eta - \Phi_\eta^{-1}(\tilde\Lambda\nabla U + \Phi_q T\tilde\eta) .

    ``lam`` is the :math:`\tilde\Lambda` the law uses (the implicit law's metric) and ``grad``
    its gradient (:math:`\nabla U`, or the implicit step's g). Writes
    :math:`\Phi_\eta^{-1}(\tilde\Lambda\nabla U + \Phi_q T\tilde\eta)` into ``feedback`` and
    :math:`D\eta^d + v = D\eta - \text{feedback}` into ``v_law`` (:math:`D\eta^d` is not formed).
    """
    n = grad.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += lam[i, k] * grad[k] + phi_q_t[i, k] * eta_err[k]
        feedback[i] = acc
    if not eta_identity:
        solve_in_place(phi_eta, feedback, phi_eta_lu)
    for i in range(n):
        v_law[i] = d_eta[i] - feedback[i]


@inline_jit
def kpes_feedback(damping_d, eta_err, phi_q_t, grad, phi_eta, d_eta, d_eta_d, partial, phi_eta_grad, v_law):
    r"""``lem_genKPES`` (``General_KPES_input`` on the error system, G = I).

    .. math::
        v = -(D_d - D)\tilde\eta - (T^\top\Phi_q^\top + D_d\Phi_\eta^\top)\nabla_\sigma U .

    Writes the part of v without :math:`D_d\Phi_\eta^\top\nabla U` into ``partial``,
    :math:`\Phi_\eta^\top\nabla U` into ``phi_eta_grad`` and :math:`D\eta^d + v` into ``v_law``.
    """
    n = grad.shape[0]
    for i in range(n):
        acc = d_eta[i] - d_eta_d[i]
        for k in range(n):
            acc -= damping_d[i, k] * eta_err[k] + phi_q_t[k, i] * grad[k]
        partial[i] = acc
    for k in range(n):
        acc = 0.0
        for m in range(n):
            acc += phi_eta[m, k] * grad[m]
        phi_eta_grad[k] = acc
    for i in range(n):
        acc = partial[i]
        for k in range(n):
            acc -= damping_d[i, k] * phi_eta_grad[k]
        v_law[i] = acc + d_eta_d[i]


@inline_jit
def org2err_torque(Rm, z_eta_d, v_law, qdd_d, g, bracket, tau):
    r"""``Feedback_Org2Err``: :math:`u = T^{-\top}(D\eta^d + Z\eta^d + T^{-1}\ddot q^d + v)`, :math:`\tau = u + g(q)`.

    With :math:`G = T^\top` and :math:`(\partial\eta^d/\partial q) T\eta = Z\eta^d`; ``v_law``
    holds :math:`D\eta^d + v` (either law), ``Rm`` is :math:`R = T^{-1}`. The bracket goes to
    ``bracket``, the torque to ``tau``. Returns whether any torque entry is not finite.
    """
    n = qdd_d.shape[0]
    for i in range(n):
        acc = z_eta_d[i] + v_law[i]
        for k in range(n):
            acc += Rm[i, k] * qdd_d[k]
        bracket[i] = acc
    nonfinite = False
    for i in range(n):
        acc = g[i]
        for k in range(n):
            acc += Rm[k, i] * bracket[k]
        tau[i] = acc
        if not np.isfinite(acc):
            nonfinite = True
    return nonfinite
