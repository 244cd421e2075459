r"""The PBSMC tracking law, compiled: ``Feedback_v`` (erratum 2) composed with ``Feedback_Org2Err``.

.. math::
    v = -\Phi_\eta^{-1}\tilde\Lambda\nabla_\sigma U + D\tilde\eta - \Phi_\eta^{-1}\Phi_q T\tilde\eta ,
    \qquad u = T^{-\top}\bigl(D\eta^d + Z\eta^d + T^{-1}\ddot q^d + v\bigr), \qquad \tau = u + g(q),

so that :math:`\dot\sigma = -\tilde\Lambda\nabla_\sigma U(\sigma)` (``DotSigma``); the implicit
law puts the g of the reaching step (:mod:`pbsmc_robot.kernels.implicit`) where the explicit
one puts :math:`\nabla U(\sigma_k)`, and the metric (:math:`\tilde\Lambda` or its positive part)
where it puts :math:`\tilde\Lambda`. The equations are :mod:`pbsmc_robot.kernels.equations`.

The law's parts, inlined into the compiled entries both laws share
(:mod:`pbsmc_robot.kernels.entries`): :func:`tracking_torque` (the whole law from the
surface and the gradient), or, for a potential written in Python under the implicit law,
:func:`prepare` and :func:`reaching_start` before the potential's own ``proximal`` and
:func:`feedback_torque` after it.
"""

from __future__ import annotations

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.equations import lambda_tilde, org2err_torque, pbsmc_feedback, phi_q_times_t
from pbsmc_robot.kernels.implicit.step import proximal_step
from pbsmc_robot.kernels.linalg import is_positive_definite
from pbsmc_robot.kernels.status import STATUS_LAMBDA_NOT_PD, STATUS_NONFINITE, STATUS_OK, STEP_ADVANCE
from pbsmc_robot.kernels.tracking import bases, limit_torque


@inline_jit
def prepare(ws, prev, g, eta_identity, step_mode, cfg):
    r"""The bases from the committed step ``prev``, :math:`\Phi_q T`, :math:`\tilde\Lambda` (``def:Lambda_tilde``)."""
    bases(ws, prev, g, step_mode)
    phi_q_times_t(ws.phi_q, ws.momentum.T, cfg.phi_q_diagonal, ws.phi_q_t)
    lambda_tilde(ws.phi_q_t, ws.phi_eta, eta_identity, ws.Lambda)


@inline_jit
def reaching_start(ws, step_mode, dt, cfg):
    r"""The estimate :math:`\hat d_k` (``ws.dhat``) and the start :math:`w = \sigma_k + h'\hat d_k` (``ws.prox_start``).

    With :math:`\sigma_k` in ``ws.sigma`` and the bases (:math:`\hat d_{k-1}`, :math:`\sigma_{k-1}`,
    :math:`\dot\sigma^{pred}_{k-1}`), over the interval :math:`\Delta t_k` = ``dt`` that passed
    since the step advanced from:

    .. math::
        x_{k-1}(\Delta t_k) = \sigma_{k-1} + \Delta t_k\,\dot\sigma^{pred}_{k-1}, \quad
        \hat d_k = \hat d_{k-1} + \alpha(\sigma_k - x_{k-1}(\Delta t_k))/\Delta t_k

    (docs/math.md, "Time as the loop gives it"). Without ``STEP_ADVANCE`` the estimate starts
    again at zero.
    """
    n = ws.sigma.shape[0]
    horizon = cfg.horizon
    alpha = cfg.disturbance_gain
    sigma = ws.sigma
    dhat = ws.dhat
    w = ws.prox_start
    advance = (step_mode & STEP_ADVANCE) != 0
    for i in range(n):
        if advance:
            x_prev = ws.sigma_base[i] + dt * ws.rate_base[i]
            dhat[i] = ws.dhat_base[i] + alpha * (sigma[i] - x_prev) / dt
        else:
            dhat[i] = 0.0
        w[i] = sigma[i] + horizon * dhat[i]


@inline_jit
def predicted_rate(ws, eta_identity, cfg):
    r"""The implicit law's predicted rate of sigma and its prediction one nominal period on.

    :math:`\dot\sigma^{pred}_k = \hat d_k - \tilde\Lambda^+ g + \Phi_\eta T^\top\delta_k` and
    :math:`x_k = \sigma_k + h\dot\sigma^{pred}_k`.
    :math:`\delta_k` is what the limits changed: under the torque actually commanded the error
    system gains :math:`T^\top\delta_k` in :math:`\dot{\tilde\eta}`, so sigma's rate gains
    :math:`\Phi_\eta T^\top\delta_k` and the estimate does not read a limited torque as a disturbance.
    """
    L = ws.implicit.metric
    g = ws.grad
    Tm = ws.momentum.T
    n = g.shape[0]
    t_delta = ws.t_limit_delta
    limited = cfg.torque_limited or cfg.rate_limited
    if limited:
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += Tm[k, i] * ws.limit_delta[k]
            t_delta[i] = acc
    for i in range(n):
        acc = ws.dhat[i]
        for k in range(n):
            acc -= L[i, k] * g[k]
        if limited:
            if eta_identity:
                acc += t_delta[i]
            else:
                for k in range(n):
                    acc += ws.phi_eta[i, k] * t_delta[k]
        ws.sigma_rate[i] = acc
        ws.sigma_pred[i] = ws.sigma[i] + cfg.period * acc


@inline_jit
def feedback_torque(ws, qdd_d, g, eta_identity, dt_command, cfg, lam_used, status):
    """``Feedback_v`` (metric ``lam_used``, gradient ``ws.grad``), ``Feedback_Org2Err``, limits, prediction."""
    mws = ws.momentum
    pbsmc_feedback(lam_used, ws.grad, ws.phi_q_t, mws.eta_err, ws.phi_eta, eta_identity, ws.phi_eta_lu, mws.d_eta,
                   ws.pbsmc_feedback, ws.v_law)  # fmt: skip
    if org2err_torque(mws.R, mws.z_eta_d, ws.v_law, qdd_d, g, ws.bracket, ws.tau):
        status |= STATUS_NONFINITE
    if status & STATUS_NONFINITE:
        return status
    if cfg.torque_limited or cfg.rate_limited:
        status |= limit_torque(ws, dt_command, cfg)
    if cfg.implicit:
        predicted_rate(ws, eta_identity, cfg)
    elif not is_positive_definite(ws.Lambda, ws.pd_factor):
        status |= STATUS_LAMBDA_NOT_PD
    return status


@inline_jit
def tracking_torque(ws, prev, qdd_d, g, eta_identity, step_mode, dt, dt_command, cfg):
    r"""Joint torque of the PBSMC law from a filled momentum workspace, surface and potential.

    Args:
        ws: The :data:`~pbsmc_robot.kernels.workspace.LawWorkspace` after the momentum terms,
            with ``phi_q``, ``phi_eta`` (surface Jacobians), ``sigma`` and ``grad`` filled.
        prev: The committed step's workspace (the saved copy): the bases.
        qdd_d: Desired acceleration :math:`\ddot q^d`, ``(n,)``.
        g: Gravity torque :math:`g(q)`, ``(n,)``.
        eta_identity: :math:`\Phi_\eta = I` (linear surface): skip the solve.
        step_mode: ``STEP_*`` flags.
        dt: The interval since the step advanced from, s (the estimate's).
        dt_command: The interval since the previous command, s (the rate limit's).
        cfg: One :data:`~pbsmc_robot.kernels.tracking.CONFIG` record.

    Returns:
        Status bits ``STATUS_NONFINITE``, ``STATUS_LAMBDA_NOT_PD``, ``STATUS_PROX_INEXACT``,
        ``STATUS_LIMITED``; the commanded torque in ``ws.tau``.
    """
    status = STATUS_OK
    prepare(ws, prev, g, eta_identity, step_mode, cfg)
    lam_used = ws.Lambda
    if cfg.implicit:
        # g of the implicit step replaces grad U; Lambda~ is replaced by its positive part
        # where it is not positive definite (pbsmc_robot.kernels.implicit).
        reaching_start(ws, step_mode, dt, cfg)
        status |= proximal_step(cfg.potential, ws.prox_start, ws.Lambda, cfg.horizon, ws.implicit, ws.grad,
                                ws.prox_point)  # fmt: skip
        lam_used = ws.implicit.metric
    return feedback_torque(ws, qdd_d, g, eta_identity, dt_command, cfg, lam_used, status)
