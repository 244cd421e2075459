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

from typing import NamedTuple

import numpy as np

from pbsmc_robot import implicit as im
from pbsmc_robot import momentum as mt
from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.potentials import potential_gradient

PBSMC = 0
KPES = 1


class LawWorkspace(NamedTuple):
    r"""Named views of one controller's workspace: matrices ``(n, n)``, vectors ``(n,)``.

    Holds the momentum terms (:class:`pbsmc_robot.momentum.MomentumWorkspace`), the implicit
    step's (:class:`pbsmc_robot.implicit.ImplicitWorkspace`) and the law's own arrays, one
    per purpose. Storage from :func:`allocate`, views from :func:`views`.
    """

    momentum: mt.MomentumWorkspace
    """The momentum terms of the step."""
    implicit: im.ImplicitWorkspace
    """The implicit reaching step's arrays."""
    Lambda: np.ndarray
    r""":math:`\tilde\Lambda` (``def:Lambda_tilde``)."""
    phi_q: np.ndarray
    r""":math:`\Phi_q = \partial\phi/\partial\tilde q` (K of a linear surface)."""
    phi_eta: np.ndarray
    r""":math:`\Phi_\eta = \partial\phi/\partial\tilde\eta` (I of a linear surface)."""
    damping_d: np.ndarray
    """:math:`D_d` of the KPES law."""
    phi_q_t: np.ndarray
    r""":math:`\Phi_q T`."""
    pd_factor: np.ndarray
    r"""Cholesky factor of the positive-definiteness test of :math:`\tilde\Lambda`."""
    phi_eta_lu: np.ndarray
    r"""LU factors of :math:`\Phi_\eta` (a nonlinear surface's solve)."""
    sigma: np.ndarray
    r"""Sliding variable :math:`\sigma`."""
    grad: np.ndarray
    r""":math:`\nabla U(\sigma)`, or the implicit step's g: the gradient the torque uses."""
    v_law: np.ndarray
    r""":math:`D\eta^d + v` (the bracket of ``Feedback_Org2Err`` less :math:`Z\eta^d` and :math:`R\ddot q^d`)."""
    tau: np.ndarray
    """Joint torque, N m."""
    potential: np.ndarray
    r"""``(1,)``: :math:`U(\sigma)`."""
    q_err: np.ndarray
    r""":math:`\tilde q = q \ominus q^d`."""
    dhat: np.ndarray
    r"""Disturbance estimate :math:`\hat d_k` (sigma coordinates, 1/s)."""
    dhat_base: np.ndarray
    r""":math:`\hat d_{k-1}`: the estimate this step advanced from."""
    sigma_pred: np.ndarray
    r""":math:`x_k = \sigma_k + h\,\dot\sigma^{pred}_k`, the predicted :math:`\sigma_{k+1}` one nominal period on."""
    sigma_base: np.ndarray
    r""":math:`\sigma_{k-1}`: the sigma of the step this one advanced from."""
    prox_start: np.ndarray
    r""":math:`w = \sigma_k + h'\hat d_k`."""
    prox_point: np.ndarray
    r""":math:`x = w - h'\tilde\Lambda g`."""
    feedback: np.ndarray
    r"""PBSMC: :math:`\Phi_\eta^{-1}(\tilde\Lambda\nabla U + \Phi_q T\tilde\eta)`.

    KPES: the part of v without :math:`D_d\Phi_\eta^\top\nabla U`.
    """
    phi_eta_grad: np.ndarray
    r"""KPES: :math:`\Phi_\eta^\top\nabla U`."""
    bracket: np.ndarray
    r"""The bracket of ``Feedback_Org2Err``: :math:`D\eta^d + Z\eta^d + T^{-1}\ddot q^d + v`."""
    sigma_rate: np.ndarray
    r""":math:`\dot\sigma^{pred}_k = \hat d_k - \tilde\Lambda g + \Phi_\eta T^\top\delta_k`: the predicted rate of sigma
    under the torque actually commanded (:math:`\delta_k`: what the limits changed)."""
    rate_base: np.ndarray
    r""":math:`\dot\sigma^{pred}_{k-1}`: the predicted rate of the step this one advanced from."""
    tau_base: np.ndarray
    r"""The torque-rate limit's reference: the previous command (or :math:`g(q)` on a fresh start), N m."""
    torque_max: np.ndarray
    """Torque limit per joint, N m (inf: none); set once."""
    torque_rate_max: np.ndarray
    """Torque-rate limit per joint, N m/s (inf: none); set once."""
    velocity_max: np.ndarray
    """Input guard: velocity bound per joint, rad/s (inf: none); set once."""
    position_lower: np.ndarray
    """Input guard: lowest plausible q per joint (limit less margin; -inf: none); set once."""
    position_upper: np.ndarray
    """Input guard: highest plausible q per joint (limit plus margin; inf: none); set once."""
    position_index: np.ndarray
    """Input guard: index in q of each joint's coordinate, -1 for joints without limits (int64 view); set once."""
    limit_delta: np.ndarray
    r""":math:`\delta_k = \tau^{cmd}_k - \tau^{law}_k`: what the torque and rate limits changed, N m."""
    limit_rate: np.ndarray
    r""":math:`\Phi_\eta T^\top\delta_k` (scratch: :math:`T^\top\delta_k` first)."""


N_MATRICES = 7
"""The law's own matrix fields of :class:`LawWorkspace`."""
N_VECTORS = len(LawWorkspace._fields) - 2 - N_MATRICES
"""The law's own vector fields of :class:`LawWorkspace`."""

CONFIG = np.dtype(
    [
        ("factor", np.int64),
        ("law", np.int64),
        ("potential_kind", np.int64),
        ("potential_params", np.float64, (4,)),
        ("phi_q_diagonal", np.bool_),
        ("euclidean", np.bool_),
        ("implicit", np.bool_),
        ("period", np.float64),
        ("horizon", np.float64),
        ("disturbance_gain", np.float64),
        ("torque_limited", np.bool_),
        ("rate_limited", np.bool_),
        ("guard_velocity", np.bool_),
        ("guard_position", np.bool_),
        ("guard_raise", np.bool_),
    ],
    align=True,
)
"""The configuration record of a controller (:func:`configuration`), read by the kernels."""

STEP_RESET = 0
"""No flag: the estimate starts again at zero; the rate limit's reference is the previous command."""
STEP_ADVANCE = 1
"""Flag: the estimate and prediction move on over the interval ``dt`` (docs/math.md, "Time as the loop gives it")."""
STEP_REPEAT = 2
"""Flag: the same time as the previous call: recomputed from that call's own bases (with its flags)."""
STEP_FRESH = 4
"""Flag: no previous command (first call, ``reset()``): the rate limit's reference is :math:`g(q)`."""

STATUS_LIMITED = 16
"""The torque or torque-rate limit changed the law's torque at this step."""
STATUS_IMPLAUSIBLE_VELOCITY = 32
"""A velocity beyond the input guard's bound."""
STATUS_IMPLAUSIBLE_POSITION = 64
"""A configuration past a joint limit and the input guard's margin."""
STATUS_IMPLAUSIBLE = STATUS_IMPLAUSIBLE_VELOCITY | STATUS_IMPLAUSIBLE_POSITION
"""Either input-guard bit."""
STATUS_FAILED = mt.STATUS_SINGULAR | mt.STATUS_NONFINITE
"""Bits after which a step is not committed (with the guard's bits under its ``"raise"`` policy)."""


def allocate(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Storage ``(mats, vecs)`` of one controller's :class:`LawWorkspace` for ``n`` joints.

    Rows: the momentum workspace's, the law's own, then the implicit step's.
    """
    rows_m = mt.N_MATRICES + N_MATRICES + im.N_MATRICES
    rows_v = mt.N_VECTORS + N_VECTORS + im.N_VECTORS
    return np.zeros((rows_m, n, n)), np.zeros((rows_v, n))


@inline_jit
def views(mats, vecs):
    """The :class:`LawWorkspace` of storage from :func:`allocate` (rows by integer index: C layout kept)."""
    m = mt.N_MATRICES
    v = mt.N_VECTORS
    return LawWorkspace(
        mt.views(mats, vecs, 0, 0),
        im.views(mats, vecs, m + N_MATRICES, v + N_VECTORS),
        mats[m], mats[m + 1], mats[m + 2], mats[m + 3], mats[m + 4], mats[m + 5], mats[m + 6],
        vecs[v], vecs[v + 1], vecs[v + 2], vecs[v + 3], vecs[v + 4, 0:1], vecs[v + 5], vecs[v + 6], vecs[v + 7],
        vecs[v + 8], vecs[v + 9], vecs[v + 10], vecs[v + 11], vecs[v + 12], vecs[v + 13], vecs[v + 14],
        vecs[v + 15], vecs[v + 16], vecs[v + 17], vecs[v + 18], vecs[v + 19], vecs[v + 20], vecs[v + 21],
        vecs[v + 22], vecs[v + 23].view(np.int64), vecs[v + 24], vecs[v + 25],
    )  # fmt: skip


def configuration(factor_code: int, law_code: int, potential_kind: int, potential_params: np.ndarray,
                  phi_q_diagonal: bool, euclidean: bool, implicit: bool = False, period: float = 0.0,
                  horizon: float = 0.0, disturbance_gain: float = 0.0, torque_limited: bool = False,
                  rate_limited: bool = False, guard_velocity: bool = False, guard_position: bool = False,
                  guard_raise: bool = True) -> np.ndarray:  # fmt: skip
    """Pack a controller's choices into the kernels' configuration record (shape ``(1,)``, :data:`CONFIG`).

    ``euclidean``: nq == nv and q~ = q - q_d (revolute and prismatic joints only), so
    the fused kernel forms q~ itself; otherwise it is given ``pin.difference(q_d, q)``.
    ``implicit``: the PBSMC law takes the implicit reaching step (:mod:`pbsmc_robot.implicit`)
    with control period ``period``, horizon ``horizon`` and estimate gain ``disturbance_gain``.
    ``torque_limited``, ``rate_limited``: the commanded torque is held within the workspace's
    ``torque_max`` and within ``torque_rate_max`` of the previous command. ``guard_velocity``,
    ``guard_position``: the input guard's tests; ``guard_raise``: a broken bound fails the step
    (else it is reported and the step goes on).
    """
    cfg = np.zeros(1, dtype=CONFIG)
    record = cfg[0]
    record["factor"] = factor_code
    record["law"] = law_code
    record["potential_kind"] = potential_kind
    params = np.asarray(potential_params, dtype=float)
    record["potential_params"][: params.size] = params
    record["phi_q_diagonal"] = phi_q_diagonal
    record["euclidean"] = euclidean
    record["implicit"] = implicit
    record["period"] = period
    record["horizon"] = horizon
    record["disturbance_gain"] = disturbance_gain
    record["torque_limited"] = torque_limited
    record["rate_limited"] = rate_limited
    record["guard_velocity"] = guard_velocity
    record["guard_position"] = guard_position
    record["guard_raise"] = guard_raise
    return cfg


def committed_matrices(ws):
    """The matrices of a :class:`LawWorkspace` that outlive a step: what ``last_step`` shows and the warm starts.

    Every other matrix is scratch, written before it is read in each step. With all the vectors,
    these are what a step commits (:func:`_commit`) and what a failed step is rolled back to.
    """
    return ws.Lambda, ws.momentum.T, ws.momentum.eigvec, ws.implicit.eigvec


committed_matrices_jit = inline_jit(committed_matrices)


@inline_jit
def _commit(ws, saved, vecs, saved_vecs):
    """Copy what outlives a step into the saved copy: every vector and :func:`committed_matrices`."""
    for r in range(vecs.shape[0]):
        for i in range(vecs.shape[1]):
            saved_vecs[r, i] = vecs[r, i]
    for source, target in zip(committed_matrices_jit(ws), committed_matrices_jit(saved)):  # noqa: B905
        for i in range(source.shape[0]):
            for j in range(source.shape[1]):
                target[i, j] = source[i, j]


@inline_jit
def input_guard_status(ws, q, cfg):
    """``STATUS_IMPLAUSIBLE_*`` bits of a state: ``ws.momentum.v`` against ``velocity_max``, q against its range."""
    status = 0
    n = ws.velocity_max.shape[0]
    if cfg.guard_velocity:
        v = ws.momentum.v
        for i in range(n):
            if abs(v[i]) > ws.velocity_max[i]:
                status |= STATUS_IMPLAUSIBLE_VELOCITY
    if cfg.guard_position:
        for i in range(n):
            j = ws.position_index[i]
            if j >= 0 and (q[j] < ws.position_lower[i] or q[j] > ws.position_upper[i]):
                status |= STATUS_IMPLAUSIBLE_POSITION
    return status


@inline_jit
def _bases(ws, prev, g, step_mode):
    """This step's bases from the committed step ``prev``: its results, or on a repeat its own bases.

    The bases are the estimate, sigma and predicted rate of the step advanced from, and the
    rate limit's reference torque (:math:`g(q)` on a fresh start).
    """
    n = g.shape[0]
    repeat = (step_mode & STEP_REPEAT) != 0
    for i in range(n):
        if repeat:
            ws.dhat_base[i] = prev.dhat_base[i]
            ws.sigma_base[i] = prev.sigma_base[i]
            ws.rate_base[i] = prev.rate_base[i]
            ws.tau_base[i] = prev.tau_base[i]
        else:
            ws.dhat_base[i] = prev.dhat[i]
            ws.sigma_base[i] = prev.sigma[i]
            ws.rate_base[i] = prev.sigma_rate[i]
            ws.tau_base[i] = prev.tau[i]
        if step_mode & STEP_FRESH:
            ws.tau_base[i] = g[i]


@inline_jit
def implicit_gradient(ws, step_mode, dt, cfg):
    r"""The implicit reaching step: g into ``ws.grad``, the metric into ``ws.implicit.metric``.

    With :math:`\sigma_k` in ``ws.sigma``, :math:`\tilde\Lambda_k` in ``ws.Lambda`` and the bases
    of :func:`_bases` (:math:`\hat d_{k-1}`, :math:`\sigma_{k-1}`, :math:`\dot\sigma^{pred}_{k-1}`),
    over the interval :math:`\Delta t_k` = ``dt`` that passed since the step advanced from:

    .. math::
        x_{k-1}(\Delta t_k) = \sigma_{k-1} + \Delta t_k\,\dot\sigma^{pred}_{k-1}, \quad
        \hat d_k = \hat d_{k-1} + \alpha(\sigma_k - x_{k-1}(\Delta t_k))/\Delta t_k, \\
        w = \sigma_k + h'\hat d_k, \quad
        x = w - h'\tilde\Lambda^+ g,\ g \in \partial U(x)

    (:mod:`pbsmc_robot.implicit`; docs/math.md, "Time as the loop gives it"). Without
    ``STEP_ADVANCE`` the estimate starts again at zero. The predicted rate
    :math:`\dot\sigma^{pred}_k` is formed by :func:`tracking_torque` once the commanded torque is known.
    """
    lam = ws.Lambda
    n = lam.shape[0]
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
    return im.proximal_step(cfg.potential_kind, cfg.potential_params, w, lam, horizon, ws.implicit, ws.grad,
                            ws.prox_point)  # fmt: skip


@inline_jit
def _limit_torque(ws, dt, cfg):
    r"""Hold ``ws.tau`` within the torque box and within ``torque_rate_max * dt`` of ``ws.tau_base``.

    The difference goes to ``ws.limit_delta``; returns ``STATUS_LIMITED`` when it is not zero.
    Where the reference lies outside the torque box (a fresh start whose :math:`g(q)` exceeds
    it), the torque box wins.
    """
    tau = ws.tau
    delta = ws.limit_delta
    status = 0
    for i in range(tau.shape[0]):
        cap = ws.torque_max[i] if cfg.torque_limited else np.inf
        lo = -cap
        hi = cap
        if cfg.rate_limited:
            step = ws.torque_rate_max[i] * dt
            ref = ws.tau_base[i]
            if ref - step > lo:
                lo = ref - step
            if ref + step < hi:
                hi = ref + step
            if lo > hi:
                lo = min(max(ref, -cap), cap)
                hi = lo
        value = tau[i]
        out = value
        if value < lo:
            out = lo
        elif value > hi:
            out = hi
        delta[i] = out - value
        if out != value:
            tau[i] = out
            status = STATUS_LIMITED
    return status


@inline_jit
def _predicted_rate(ws, eta_identity, cfg):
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
    t_delta = ws.limit_rate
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
def _solve_in_place(A, b, lu):
    """``b <- A^-1 b`` by Gaussian elimination with partial pivoting in ``lu`` (no allocation).

    A singular A leaves non-finite entries in b (reported by the torque's finiteness test).
    """
    n = b.shape[0]
    for i in range(n):
        for j in range(n):
            lu[i, j] = A[i, j]
    for col in range(n):
        piv = col
        big = abs(lu[col, col])
        for i in range(col + 1, n):
            if abs(lu[i, col]) > big:
                big = abs(lu[i, col])
                piv = i
        if piv != col:
            for j in range(n):
                tmp = lu[col, j]
                lu[col, j] = lu[piv, j]
                lu[piv, j] = tmp
            tmp = b[col]
            b[col] = b[piv]
            b[piv] = tmp
        pivot = lu[col, col]
        for i in range(col + 1, n):
            f = lu[i, col] / pivot
            for j in range(col, n):
                lu[i, j] -= f * lu[col, j]
            b[i] -= f * b[col]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= lu[i, j] * b[j]
        b[i] = acc / lu[i, i]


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
def tracking_torque(ws, prev, qdd_d, g, eta_identity, step_mode, dt, dt_command, cfg):
    r"""Joint torque of the tracking law from a filled momentum workspace.

    Args:
        ws: :class:`LawWorkspace` after :func:`pbsmc_robot.momentum.momentum_state`, with
            ``phi_q``, ``phi_eta`` (surface Jacobians), ``damping_d`` (:math:`D_d`, KPES)
            and ``grad`` filled.
        prev: The committed step's :class:`LawWorkspace` (the saved copy): the bases.
        qdd_d: Desired acceleration :math:`\ddot q^d`, ``(n,)``.
        g: Gravity torque :math:`g(q)`, ``(n,)``.
        eta_identity: :math:`\Phi_\eta = I` (linear surface): skip the solve.
        step_mode: ``STEP_*`` flags.
        dt: The interval since the step advanced from, s (the estimate's).
        dt_command: The interval since the previous command, s (the rate limit's).
        cfg: One :data:`CONFIG` record.

    Returns:
        Status bits ``STATUS_NONFINITE``, ``STATUS_LAMBDA_NOT_PD``, ``STATUS_PROX_INEXACT``,
        ``STATUS_LIMITED``; the commanded torque in ``ws.tau``.
    """
    n = qdd_d.shape[0]
    law_code = cfg.law
    mws = ws.momentum
    Rm = mws.R
    Tm = mws.T
    lam = ws.Lambda
    phi_q = ws.phi_q
    phi_eta = ws.phi_eta
    phi_q_t = ws.phi_q_t
    eta_err = mws.eta_err
    grad = ws.grad
    v_law = ws.v_law
    tau = ws.tau
    feedback = ws.feedback
    bracket = ws.bracket
    status = mt.STATUS_OK
    _bases(ws, prev, g, step_mode)
    # phi_q_t = Phi_q T (row i of Phi_q is one entry when it is diagonal).
    for i in range(n):
        for j in range(n):
            phi_q_t[i, j] = 0.0
        if cfg.phi_q_diagonal:
            a = phi_q[i, i]
            for j in range(n):
                phi_q_t[i, j] = a * Tm[i, j]
        else:
            for k in range(n):
                a = phi_q[i, k]
                for j in range(n):
                    phi_q_t[i, j] += a * Tm[k, j]
    # def:Lambda_tilde: Lambda = Phi_q T Phi_eta^T + Phi_eta T^T Phi_q^T
    if eta_identity:
        for i in range(n):
            for j in range(i + 1):
                s = phi_q_t[i, j] + phi_q_t[j, i]
                lam[i, j] = s
                lam[j, i] = s
    else:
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
    implicit = law_code == PBSMC and cfg.implicit
    lam_used = lam
    if implicit:
        # g of the implicit step replaces grad U; Lambda~ is replaced by its positive part
        # where it is not positive definite (pbsmc_robot.implicit).
        status |= implicit_gradient(ws, step_mode, dt, cfg)
        lam_used = ws.implicit.metric
    if law_code == PBSMC:
        # Feedback_v (erratum 2): v = D eta~ - Phi_eta^{-1} (Lambda grad U + Phi_q T eta~)
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += lam_used[i, k] * grad[k] + phi_q_t[i, k] * eta_err[k]
            feedback[i] = acc
        if not eta_identity:
            _solve_in_place(phi_eta, feedback, ws.phi_eta_lu)
        # D eta_d + v = D eta - feedback (D eta_d is not formed for PBSMC)
        for i in range(n):
            v_law[i] = mws.d_eta[i] - feedback[i]
    else:
        # General_KPES_input on the error system:
        # v = -(D_d - D) eta~ - (T^T Phi_q^T + D_d Phi_eta^T) grad U
        damping_d = ws.damping_d
        phi_eta_grad = ws.phi_eta_grad
        for i in range(n):
            acc = mws.d_eta[i] - mws.d_eta_d[i]
            for k in range(n):
                acc -= damping_d[i, k] * eta_err[k] + phi_q_t[k, i] * grad[k]
            feedback[i] = acc
        for k in range(n):
            acc = 0.0
            for m in range(n):
                acc += phi_eta[m, k] * grad[m]
            phi_eta_grad[k] = acc
        for i in range(n):
            acc = feedback[i]
            for k in range(n):
                acc -= damping_d[i, k] * phi_eta_grad[k]
            v_law[i] = acc + mws.d_eta_d[i]
    # Feedback_Org2Err: u = T^{-T} (D eta_d + Z eta_d + T^{-1} qdd_d + v), tau = u + g;
    # v_law holds D eta_d + v here (both laws).
    for i in range(n):
        acc = mws.z_eta_d[i] + v_law[i]
        for k in range(n):
            acc += Rm[i, k] * qdd_d[k]
        bracket[i] = acc
    for i in range(n):
        acc = g[i]
        for k in range(n):
            acc += Rm[k, i] * bracket[k]
        tau[i] = acc
        if not np.isfinite(acc):
            status |= mt.STATUS_NONFINITE
    if status & mt.STATUS_NONFINITE:
        return status
    if cfg.torque_limited or cfg.rate_limited:
        status |= _limit_torque(ws, dt_command, cfg)
    if implicit:
        _predicted_rate(ws, eta_identity, cfg)
    if law_code == PBSMC and not implicit and not _is_positive_definite(lam, ws.pd_factor):
        status |= mt.STATUS_LAMBDA_NOT_PD
    return status


@inline_jit
def _failed(status, cfg):
    """Whether a step with these status bits is rolled back (not committed)."""
    return (status & STATUS_FAILED) != 0 or (cfg.guard_raise and (status & STATUS_IMPLAUSIBLE) != 0)


@kernel_jit
def general_torque(g, qdd_d, eta_identity, step_mode, dt, dt_command, config, mats, vecs, saved_mats, saved_vecs):
    r"""The law's torque once the surface and the potential are in the workspace (general path).

    After :func:`general_momentum` and the Python-side surface and potential. Returns the
    status bits; the torque is in the workspace's ``tau``, which is committed to the saved
    copy unless the step failed.
    """
    cfg = config[0]
    ws = views(mats, vecs)
    saved = views(saved_mats, saved_vecs)
    status = tracking_torque(ws, saved, qdd_d, g, eta_identity, step_mode, dt, dt_command, cfg)
    if not _failed(status, cfg):
        _commit(ws, saved, vecs, saved_vecs)
    return status


@kernel_jit
def general_momentum(M, U, d, C, q, x, velocity_given, qd_d, config, mats, vecs):
    """The momentum terms of the general path (:func:`pbsmc_robot.momentum.momentum_state`) and the input guard."""
    cfg = config[0]
    ws = views(mats, vecs)
    status = mt.momentum_state(M, U, d, C, x, velocity_given, qd_d, cfg.factor, cfg.law == KPES, ws.momentum)
    if status != mt.STATUS_OK:
        return status
    return input_guard_status(ws, q, cfg)


@kernel_jit
def linear_surface_torque(M, U, d, C, g, x, velocity_given, q, q_ref, qd_d, qdd_d, step_mode, dt, dt_command, config,
                          mats, vecs, saved_mats, saved_vecs):  # fmt: skip
    r"""One control step for a linear surface :math:`\sigma = K\tilde q + \tilde\eta` (fused).

    ``q_ref`` is :math:`q^d` when the configuration says the arm is Euclidean (then
    :math:`\tilde q = q - q^d` here), else :math:`\tilde q` itself (``pin.difference``).
    ``mats, vecs``: storage from :func:`allocate`; ``saved_mats, saved_vecs``: its copy at the
    last committed step (the bases are read from it; a step that does not fail is copied
    into it at the end, so a failed one can be rolled back); ``config``: from
    :func:`configuration`; ``step_mode``: ``STEP_*`` flags; ``dt``: the interval since the
    step advanced from, s; ``dt_command``: since the previous command (the rate limit's), s.

    Composes :func:`pbsmc_robot.momentum.momentum_state`, the input guard, the surface (K in
    ``phi_q``), the potential gradient (:func:`pbsmc_robot.potentials.potential_gradient`)
    and :func:`tracking_torque` in one compiled call. Returns the status bits; the torque is
    in the workspace's ``tau``.
    """
    cfg = config[0]
    ws = views(mats, vecs)
    mws = ws.momentum
    status = mt.momentum_state(M, U, d, C, x, velocity_given, qd_d, cfg.factor, cfg.law == KPES, mws)
    if status != mt.STATUS_OK:
        return status
    status = input_guard_status(ws, q, cfg)
    if _failed(status, cfg):
        return status
    n = qd_d.shape[0]
    q_err = ws.q_err
    if cfg.euclidean:
        for i in range(n):
            q_err[i] = q[i] - q_ref[i]
    else:
        for i in range(n):
            q_err[i] = q_ref[i]
    K = ws.phi_q
    sigma = ws.sigma
    eta_err = mws.eta_err
    for i in range(n):
        acc = eta_err[i]
        for k in range(n):
            acc += K[i, k] * q_err[k]
        sigma[i] = acc
        if not np.isfinite(acc):  # a NaN trajectory sample or state: reported, never a silent torque
            return status | mt.STATUS_NONFINITE
    ws.potential[0] = potential_gradient(cfg.potential_kind, cfg.potential_params, sigma, ws.grad)
    saved = views(saved_mats, saved_vecs)
    status |= tracking_torque(ws, saved, qdd_d, g, True, step_mode, dt, dt_command, cfg)
    if not _failed(status, cfg):
        _commit(ws, saved, vecs, saved_vecs)
    return status
