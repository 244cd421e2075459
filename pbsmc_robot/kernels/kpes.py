r"""The KPES tracking law, compiled: ``lem_genKPES`` composed with ``Feedback_Org2Err``.

``General_KPES_input`` applied to the error system (G = I):

.. math::
    v = -(D_d - D)\tilde\eta - (T^\top\Phi_q^\top + D_d\Phi_\eta^\top)\nabla_\sigma U ,

giving ``General_KPES_sys`` in the error coordinates. :func:`tracking_torque` is inlined into
the compiled entries both laws share (:mod:`pbsmc_robot.kernels.entries`). :math:`\tilde\Lambda`
is formed for ``last_step`` (``def:Lambda_tilde``); the KPES law does not use it.
"""

from __future__ import annotations

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.equations import kpes_feedback, lambda_tilde, org2err_torque, phi_q_times_t
from pbsmc_robot.kernels.status import STATUS_NONFINITE, STATUS_OK
from pbsmc_robot.kernels.tracking import bases, limit_torque


@inline_jit
def tracking_torque(ws, prev, qdd_d, g, eta_identity, step_mode, dt_command, cfg):
    r"""Joint torque of the KPES law (:math:`D_d` in ``ws.damping_d``); arguments as the PBSMC law's, without ``dt``.

    Returns ``STATUS_NONFINITE`` or ``STATUS_LIMITED`` bits; the commanded torque in ``ws.tau``.
    """
    status = STATUS_OK
    mws = ws.momentum
    bases(ws, prev, g, step_mode)
    phi_q_times_t(ws.phi_q, mws.T, cfg.phi_q_diagonal, ws.phi_q_t)
    lambda_tilde(ws.phi_q_t, ws.phi_eta, eta_identity, ws.Lambda)
    kpes_feedback(ws.damping_d, mws.eta_err, ws.phi_q_t, ws.grad, ws.phi_eta, mws.d_eta, mws.d_eta_d,
                  ws.kpes_partial, ws.phi_eta_grad, ws.v_law)  # fmt: skip
    if org2err_torque(mws.R, mws.z_eta_d, ws.v_law, qdd_d, g, ws.bracket, ws.tau):
        return status | STATUS_NONFINITE
    if cfg.torque_limited or cfg.rate_limited:
        status |= limit_torque(ws, dt_command, cfg)
    return status
