r"""The tracking laws, compiled: error-system input plus PBSMC or KPES feedback.

With the momentum terms of :mod:`pbsmc_robot.momentum` (R, T, Z, D, eta, eta_d,
eta~ at the current state) and a surface's :math:`\sigma, \Phi_q, \Phi_\eta`:

``Feedback_Org2Err`` (Lemma, Section 4.1), with :math:`G = T^\top` and
:math:`(\partial\eta^d/\partial q) T\eta = Z\eta^d`:

.. math::
    u = T^{-\top}\bigl(D\eta^d + Z\eta^d + T^{-1}\ddot q^d + v\bigr),
    \qquad \tau = u + g(q),

which turns the plant into the error system ``Error_PH_Sys``
:math:`\dot{\tilde q} = T\tilde\eta,\ \dot{\tilde\eta} = -D\tilde\eta + v`.

``Feedback_v`` as corrected in erratum 2 of ``docs/math.md`` (the form for which
``SMC_Error_PH_sys`` holds and which reduces to ``feedback_genPBSMC`` for a constant
target):

.. math::
    v = -\Phi_\eta^{-1}\tilde\Lambda\nabla_\sigma U + D\tilde\eta
        - \Phi_\eta^{-1}\Phi_q T\tilde\eta ,
    \qquad \tilde\Lambda = \Phi_q T \Phi_\eta^\top + \Phi_\eta T^\top\Phi_q^\top ,

so that :math:`\dot\sigma = -\tilde\Lambda\nabla_\sigma U(\sigma)` (``DotSigma``).

``General_KPES_input`` (Lemma ``lem_genKPES``) applied to the error system (G = I):

.. math::
    v = -(D_d - D)\tilde\eta - (T^\top\Phi_q^\top + D_d\Phi_\eta^\top)\nabla_\sigma U ,

giving ``General_KPES_sys`` in the error coordinates.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot import implicit as im
from pbsmc_robot import momentum as mt
from pbsmc_robot._jit import inline_jit, jit
from pbsmc_robot.potentials import potential_gradient

PBSMC = 0
KPES = 1

# Workspace slots after the momentum ones.
LAMBDA = mt.N_STATE_MATS
PHI_Q = mt.N_STATE_MATS + 1
PHI_ETA = mt.N_STATE_MATS + 2
DAMPING_D = mt.N_STATE_MATS + 3
N_MATS = mt.N_STATE_MATS + 4
SIGMA = mt.N_STATE_VECS
GRAD_U = mt.N_STATE_VECS + 1
V_LAW = mt.N_STATE_VECS + 2  # D eta_d + v (the bracket of Feedback_Org2Err less Z eta_d, R qdd_d)
TAU = mt.N_STATE_VECS + 3
POTENTIAL = mt.N_STATE_VECS + 4  # [0] holds U(sigma)
Q_ERR = mt.N_STATE_VECS + 5
# Implicit reaching step (pbsmc_robot.implicit): estimate and predictions.
DHAT = mt.N_STATE_VECS + 6  # disturbance estimate dhat_k (sigma coordinates, 1/s)
DHAT_PREV = mt.N_STATE_VECS + 7  # dhat_{k-1}
SIGMA_PRED = mt.N_STATE_VECS + 8  # x_k = sigma_k + h (dhat_k - Lambda g): predicted sigma_{k+1}
SIGMA_PRED_PREV = mt.N_STATE_VECS + 9  # x_{k-1}
PROX_START = mt.N_STATE_VECS + 10  # w = sigma_k + h' dhat_k
PROX_POINT = mt.N_STATE_VECS + 11  # x = w - h' Lambda g
N_LAW_VECS = mt.N_STATE_VECS + 12
# The implicit step's own workspace (pbsmc_robot.implicit) follows, as views mats[IMPLICIT_MATS:]
# and vecs[IMPLICIT_VECS:] (one argument fewer to dispatch per array in the 1 kHz call).
IMPLICIT_MATS = N_MATS
IMPLICIT_VECS = N_LAW_VECS
N_VECS = N_LAW_VECS + im.N_IVECS

# Layout of the configuration vector of a controller.
CFG_FACTOR = 0
CFG_LAW = 1
CFG_POTENTIAL_KIND = 2
CFG_PHI_Q_DIAGONAL = 3
CFG_EUCLIDEAN = 4
CFG_POTENTIAL_PARAMS = 5  # four slots
CFG_IMPLICIT = 9
CFG_PERIOD = 10  # h, s
CFG_HORIZON = 11  # h', s
CFG_DISTURBANCE_GAIN = 12  # alpha
CFG_STEP_MODE = 13  # per call: STEP_RESET, STEP_ADVANCE or STEP_REPEAT
N_CFG = 14

STEP_RESET = 0.0
"""The estimate starts again at zero (first call, a gap in time, ``reset()``)."""
STEP_ADVANCE = 1.0
"""One period after the previous call: the estimate and prediction move on."""
STEP_REPEAT = 2.0
"""The same time as the previous call: recomputed from the same prior state."""

_jit = jit


def workspace(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Allocate the ``(mats, vecs)`` workspace of one controller for ``n`` joints (implicit step's included)."""
    return np.zeros((N_MATS + im.N_IMATS, n, n)), np.zeros((N_VECS, n))


def implicit_workspace(mats: np.ndarray, vecs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The views ``(imats, ivecs)`` of the implicit step inside a controller's workspace."""
    return mats[IMPLICIT_MATS:], vecs[IMPLICIT_VECS:]


def configuration(factor_code: int, law_code: int, potential_kind: int, potential_params: np.ndarray,
                  phi_q_diagonal: bool, euclidean: bool, implicit: bool = False, period: float = 0.0,
                  horizon: float = 0.0, disturbance_gain: float = 0.0) -> np.ndarray:  # fmt: skip
    """Pack a controller's choices into the kernel's configuration vector.

    ``euclidean``: nq == nv and q~ = q - q_d (revolute and prismatic joints only), so
    the fused kernel forms q~ itself; otherwise it is given ``pin.difference(q_d, q)``.
    ``implicit``: the PBSMC law takes the implicit reaching step (:mod:`pbsmc_robot.implicit`)
    with control period ``period``, horizon ``horizon`` and estimate gain ``disturbance_gain``.
    """
    cfg = np.zeros(N_CFG)
    cfg[CFG_EUCLIDEAN] = float(euclidean)
    cfg[CFG_FACTOR] = factor_code
    cfg[CFG_LAW] = law_code
    cfg[CFG_POTENTIAL_KIND] = potential_kind
    cfg[CFG_PHI_Q_DIAGONAL] = float(phi_q_diagonal)
    params = np.asarray(potential_params, dtype=float)
    cfg[CFG_POTENTIAL_PARAMS : CFG_POTENTIAL_PARAMS + params.size] = params
    cfg[CFG_IMPLICIT] = float(implicit)
    cfg[CFG_PERIOD] = period
    cfg[CFG_HORIZON] = horizon
    cfg[CFG_DISTURBANCE_GAIN] = disturbance_gain
    return cfg


@_jit
def implicit_gradient(vecs, lam, imats, ivecs, config):
    r"""The implicit reaching step: g into ``vecs[GRAD_U]``, the metric into ``imats[IM_L]``.

    With :math:`\sigma_k` in ``vecs[SIGMA]`` and :math:`\tilde\Lambda_k` in ``lam``:

    .. math::
        \hat d_k = \hat d_{k-1} + \alpha(\sigma_k - x_{k-1})/h, \quad
        w = \sigma_k + h'\hat d_k, \quad
        x = w - h'\tilde\Lambda^+ g,\ g \in \partial U(x), \quad
        x_k = \sigma_k + h(\hat d_k - \tilde\Lambda^+ g),

    (:mod:`pbsmc_robot.implicit`); ``config[CFG_STEP_MODE]`` says whether the estimate
    advances, restarts at zero or is recomputed from the same prior state.
    """
    n = lam.shape[0]
    mode = config[CFG_STEP_MODE]
    h = config[CFG_PERIOD]
    horizon = config[CFG_HORIZON]
    alpha = config[CFG_DISTURBANCE_GAIN]
    sigma = vecs[SIGMA]
    dhat = vecs[DHAT]
    dhat_prev = vecs[DHAT_PREV]
    x_prev = vecs[SIGMA_PRED_PREV]
    x_pred = vecs[SIGMA_PRED]
    w = vecs[PROX_START]
    if mode == STEP_ADVANCE:
        for i in range(n):
            dhat_prev[i] = dhat[i]
            x_prev[i] = x_pred[i]
    for i in range(n):
        if mode == STEP_RESET:
            dhat[i] = 0.0
        else:
            dhat[i] = dhat_prev[i] + alpha * (sigma[i] - x_prev[i]) / h
        w[i] = sigma[i] + horizon * dhat[i]
    kind = int(config[CFG_POTENTIAL_KIND])
    status = im.proximal_step(kind, config[CFG_POTENTIAL_PARAMS:CFG_IMPLICIT], w, lam, horizon, imats, ivecs,
                              vecs[GRAD_U], vecs[PROX_POINT])  # fmt: skip
    L = imats[im.IM_L]
    g = vecs[GRAD_U]
    for i in range(n):
        acc = dhat[i]
        for k in range(n):
            acc -= L[i, k] * g[k]
        x_pred[i] = sigma[i] + h * acc
    return status


@inline_jit
def _is_positive_definite(A, scratch):
    """Cholesky attempt on a symmetric matrix; True when it succeeds."""
    n = A.shape[0]
    for j in range(n):
        acc = A[j, j]
        for k in range(j):
            acc -= scratch[j, k] * scratch[j, k]
        if not (acc > 0.0):
            return False
        ljj = np.sqrt(acc)
        scratch[j, j] = ljj
        for i in range(j + 1, n):
            acc = A[i, j]
            for k in range(j):
                acc -= scratch[i, k] * scratch[j, k]
            scratch[i, j] = acc / ljj
    return True


@inline_jit
def tracking_torque(mats, vecs, qdd_d, g, eta_identity, config):
    r"""Joint torque of the tracking law from a filled momentum workspace.

    Args:
        mats, vecs: Workspace from :func:`pbsmc_robot.momentum.momentum_state`, with
            ``PHI_Q``, ``PHI_ETA`` (surface Jacobians), ``DAMPING_D`` (:math:`D_d`, KPES)
            and ``GRAD_U`` filled.
        qdd_d: Desired acceleration :math:`\ddot q^d`, ``(n,)``.
        g: Gravity torque :math:`g(q)`, ``(n,)``.
        eta_identity: :math:`\Phi_\eta = I` (linear surface): skip the solve.
        config: Configuration (:func:`configuration`).

    Returns:
        Status bits ``STATUS_NONFINITE``, ``STATUS_LAMBDA_NOT_PD``; torque in ``vecs[TAU]``.
    """
    n = qdd_d.shape[0]
    law_code = int(config[CFG_LAW])
    Rm = mats[mt.R]
    Tm = mats[mt.T]
    lam = mats[LAMBDA]
    phi_q = mats[PHI_Q]
    phi_eta = mats[PHI_ETA]
    scratch = mats[mt.SCRATCH]
    eta_err = vecs[mt.ETA_ERR]
    grad = vecs[GRAD_U]
    v_law = vecs[V_LAW]
    tau = vecs[TAU]
    work = vecs[mt.VSCRATCH]
    status = mt.STATUS_OK
    # scratch = Phi_q T (row i of Phi_q is one entry when it is diagonal).
    for i in range(n):
        for j in range(n):
            scratch[i, j] = 0.0
        if config[CFG_PHI_Q_DIAGONAL] != 0.0:
            a = phi_q[i, i]
            for j in range(n):
                scratch[i, j] = a * Tm[i, j]
        else:
            for k in range(n):
                a = phi_q[i, k]
                for j in range(n):
                    scratch[i, j] += a * Tm[k, j]
    # def:Lambda_tilde: Lambda = Phi_q T Phi_eta^T + Phi_eta T^T Phi_q^T
    if eta_identity:
        for i in range(n):
            for j in range(i + 1):
                s = scratch[i, j] + scratch[j, i]
                lam[i, j] = s
                lam[j, i] = s
    else:
        for i in range(n):
            for j in range(n):
                acc = 0.0
                for k in range(n):
                    acc += scratch[i, k] * phi_eta[j, k]
                lam[i, j] = acc
        for i in range(n):
            for j in range(i + 1):
                s = lam[i, j] + lam[j, i]
                lam[i, j] = s
                lam[j, i] = s
    implicit = law_code == PBSMC and config[CFG_IMPLICIT] != 0.0
    lam_used = lam
    if implicit:
        # g of the implicit step replaces grad U; Lambda~ is replaced by its positive part
        # where it is not positive definite (pbsmc_robot.implicit).
        status |= implicit_gradient(vecs, lam, mats[IMPLICIT_MATS:], vecs[IMPLICIT_VECS:], config)
        lam_used = mats[IMPLICIT_MATS + im.IM_L]
    if law_code == PBSMC:
        # Feedback_v (erratum 2): v = D eta~ - Phi_eta^{-1} (Lambda grad U + Phi_q T eta~)
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += lam_used[i, k] * grad[k] + scratch[i, k] * eta_err[k]
            work[i] = acc
        if not eta_identity:
            x = np.linalg.solve(np.ascontiguousarray(phi_eta), work.copy())
            for i in range(n):
                work[i] = x[i]
        # D eta_d + v = D eta - work (D eta_d is not formed for PBSMC)
        for i in range(n):
            v_law[i] = vecs[mt.D_ETA, i] - work[i]
    else:
        # General_KPES_input on the error system:
        # v = -(D_d - D) eta~ - (T^T Phi_q^T + D_d Phi_eta^T) grad U
        damping_d = mats[DAMPING_D]
        for i in range(n):
            acc = vecs[mt.D_ETA, i] - vecs[mt.D_ETA_D, i]
            for k in range(n):
                acc -= damping_d[i, k] * eta_err[k] + scratch[k, i] * grad[k]
            work[i] = acc
        for k in range(n):  # vecs[VSCRATCH2] = Phi_eta^T grad U
            acc = 0.0
            for m in range(n):
                acc += phi_eta[m, k] * grad[m]
            vecs[mt.VSCRATCH2, k] = acc
        for i in range(n):
            acc = work[i]
            for k in range(n):
                acc -= damping_d[i, k] * vecs[mt.VSCRATCH2, k]
            v_law[i] = acc + vecs[mt.D_ETA_D, i]
    # Feedback_Org2Err: u = T^{-T} (D eta_d + Z eta_d + T^{-1} qdd_d + v), tau = u + g;
    # v_law holds D eta_d + v here (both laws).
    for i in range(n):
        acc = vecs[mt.Z_ETA_D, i] + v_law[i]
        for k in range(n):
            acc += Rm[i, k] * qdd_d[k]
        work[i] = acc
    for i in range(n):
        acc = g[i]
        for k in range(n):
            acc += Rm[k, i] * work[k]
        tau[i] = acc
        if not np.isfinite(acc):
            status |= mt.STATUS_NONFINITE
    if law_code == PBSMC and not implicit and not _is_positive_definite(lam, scratch):
        status |= mt.STATUS_LAMBDA_NOT_PD
    return status


@_jit
def linear_surface_torque(M, U, d, C, g, x, velocity_given, q, q_ref, qd_d, qdd_d, config, mats, vecs):
    r"""One control step for a linear surface :math:`\sigma = K\tilde q + \tilde\eta` (fused).

    ``q_ref`` is :math:`q^d` when ``config`` says the arm is Euclidean (then
    :math:`\tilde q = q - q^d` here), else :math:`\tilde q` itself (``pin.difference``).

    Composes :func:`pbsmc_robot.momentum.momentum_state`, the surface (K in
    ``mats[PHI_Q]``), the potential gradient
    (:func:`pbsmc_robot.potentials.potential_gradient`) and :func:`tracking_torque` in
    one compiled call. Returns the status bits; the torque is in ``vecs[TAU]``.
    """
    law_code = int(config[CFG_LAW])
    status = mt.momentum_state(
        M, U, d, C, x, velocity_given, qd_d, int(config[CFG_FACTOR]), law_code == KPES, mats, vecs
    )
    if status != mt.STATUS_OK:
        return status
    n = qd_d.shape[0]
    q_err = vecs[Q_ERR]
    if config[CFG_EUCLIDEAN] != 0.0:
        for i in range(n):
            q_err[i] = q[i] - q_ref[i]
    else:
        for i in range(n):
            q_err[i] = q_ref[i]
    K = mats[PHI_Q]
    sigma = vecs[SIGMA]
    eta_err = vecs[mt.ETA_ERR]
    for i in range(n):
        acc = eta_err[i]
        for k in range(n):
            acc += K[i, k] * q_err[k]
        sigma[i] = acc
        if not np.isfinite(acc):  # a NaN trajectory sample or state: reported, never a silent torque
            return mt.STATUS_NONFINITE
    vecs[POTENTIAL, 0] = potential_gradient(
        int(config[CFG_POTENTIAL_KIND]), config[CFG_POTENTIAL_PARAMS:], sigma, vecs[GRAD_U]
    )
    return tracking_torque(mats, vecs, qdd_d, g, True, config)
