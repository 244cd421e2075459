r"""The tracking laws' workspace: one field specification, from which storage and views come.

A controller owns ``(mats, vecs)`` from :func:`allocate` and a saved copy of them (the last
committed step). Inside the kernels :func:`views` turns them into a :data:`LawWorkspace`: the
momentum terms (:data:`pbsmc_robot.kernels.momentum.MOMENTUM`), the implicit step's arrays
(:data:`pbsmc_robot.kernels.implicit.workspace.IMPLICIT`) and the law's own, one purpose each.
:mod:`pbsmc_robot.kernels.layout` derives the row counts and the views from :data:`LAW` alone.
"""

from __future__ import annotations

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.implicit.workspace import IMPLICIT
from pbsmc_robot.kernels.layout import INDEX, MATRIX, SCALAR, VECTOR, Field, Layout, Part
from pbsmc_robot.kernels.momentum import MOMENTUM

LAW = Layout(
    "LawWorkspace",
    __name__,
    [
        Part("momentum", MOMENTUM, "The momentum terms of the step."),
        Part("implicit", IMPLICIT, "The implicit reaching step's arrays."),
        Field("Lambda", MATRIX, r":math:`\tilde\Lambda` (``def:Lambda_tilde``)."),
        Field("phi_q", MATRIX, r":math:`\Phi_q = \partial\phi/\partial\tilde q` (K of a linear surface)."),
        Field("phi_eta", MATRIX, r":math:`\Phi_\eta = \partial\phi/\partial\tilde\eta` (I of a linear surface)."),
        Field("damping_d", MATRIX, ":math:`D_d` of the KPES law (set once)."),
        Field("phi_q_t", MATRIX, r":math:`\Phi_q T`."),
        Field("pd_factor", MATRIX, r"Cholesky factor of the positive-definiteness test of :math:`\tilde\Lambda`."),
        Field("phi_eta_lu", MATRIX, r"LU factors of :math:`\Phi_\eta` (a nonlinear surface's solve)."),
        Field("sigma", VECTOR, r"Sliding variable :math:`\sigma`."),
        Field("grad", VECTOR, r":math:`\nabla U(\sigma)`, or the implicit step's g: the gradient the torque uses."),
        Field(
            "v_law",
            VECTOR,
            r":math:`D\eta^d + v` (the bracket of ``Feedback_Org2Err`` less :math:`Z\eta^d` and :math:`R\ddot q^d`).",
        ),
        Field("tau", VECTOR, "Joint torque, N m."),
        Field("potential", SCALAR, r"``(1,)``: :math:`U(\sigma)`."),
        Field("q_err", VECTOR, r":math:`\tilde q = q \ominus q^d`."),
        Field("dhat", VECTOR, r"Disturbance estimate :math:`\hat d_k` (sigma coordinates, 1/s)."),
        Field("dhat_base", VECTOR, r":math:`\hat d_{k-1}`: the estimate this step advanced from."),
        Field(
            "sigma_pred",
            VECTOR,
            r":math:`x_k = \sigma_k + h\,\dot\sigma^{pred}_k`: the predicted :math:`\sigma_{k+1}`, one period on.",
        ),
        Field("sigma_base", VECTOR, r":math:`\sigma_{k-1}`: the sigma of the step this one advanced from."),
        Field("prox_start", VECTOR, r":math:`w = \sigma_k + h'\hat d_k`."),
        Field("prox_point", VECTOR, r":math:`x = w - h'\tilde\Lambda g`."),
        Field("pbsmc_feedback", VECTOR, r"PBSMC: :math:`\Phi_\eta^{-1}(\tilde\Lambda\nabla U + \Phi_q T\tilde\eta)`."),
        Field("kpes_partial", VECTOR, r"KPES: the part of v without :math:`D_d\Phi_\eta^\top\nabla U`."),
        Field("phi_eta_grad", VECTOR, r"KPES: :math:`\Phi_\eta^\top\nabla U`."),
        Field(
            "bracket", VECTOR, r"The bracket of ``Feedback_Org2Err``: :math:`D\eta^d + Z\eta^d + T^{-1}\ddot q^d + v`."
        ),
        Field(
            "sigma_rate",
            VECTOR,
            r":math:`\dot\sigma^{pred}_k = \hat d_k - \tilde\Lambda g + \Phi_\eta T^\top\delta_k`: "
            "the predicted rate of sigma under the torque actually commanded.",
        ),
        Field(
            "rate_base",
            VECTOR,
            r":math:`\dot\sigma^{pred}_{k-1}`: the predicted rate of the step this one advanced from.",
        ),
        Field(
            "tau_base",
            VECTOR,
            r"The torque-rate limit's reference: the previous command (or :math:`g(q)` on a fresh start), N m.",
        ),
        Field("torque_max", VECTOR, "Torque limit per joint, N m (inf: none); set once."),
        Field("torque_rate_max", VECTOR, "Torque-rate limit per joint, N m/s (inf: none); set once."),
        Field("velocity_max", VECTOR, "Input guard: velocity bound per joint, rad/s (inf: none); set once."),
        Field(
            "position_lower",
            VECTOR,
            "Input guard: lowest plausible q per joint (limit less margin; -inf: none); set once.",
        ),
        Field(
            "position_upper",
            VECTOR,
            "Input guard: highest plausible q per joint (limit plus margin; inf: none); set once.",
        ),
        Field(
            "position_index",
            INDEX,
            "Input guard: index in q of each joint's coordinate, -1 for joints without limits; set once.",
        ),
        Field(
            "limit_delta",
            VECTOR,
            r":math:`\delta_k = \tau^{cmd}_k - \tau^{law}_k`: what the torque and rate limits changed, N m.",
        ),
        Field(
            "t_limit_delta", VECTOR, r":math:`T^\top\delta_k`: what the limits changed, in :math:`\dot{\tilde\eta}`."
        ),
    ],
)
"""The law workspace's fields, in storage order."""
LawWorkspace = LAW.type
views = LAW.views
"""The :data:`LawWorkspace` of storage from :func:`allocate` (compiled, inlined into the kernels)."""
views_py = LAW.views_py
"""The same views, built in Python (the controllers' own handles on their arrays)."""
allocate = LAW.allocate
"""Zeroed storage ``(mats, vecs)`` of one controller's workspace for ``n`` joints."""


def committed_matrices(ws):
    """The matrices of a :data:`LawWorkspace` that outlive a step: what ``last_step`` shows and the warm starts.

    Every other matrix is scratch, written before it is read in each step, or set once. With all
    the vectors, these are what a step commits and what a failed step is rolled back to.
    """
    return ws.Lambda, ws.momentum.T, ws.momentum.eigvec, ws.implicit.eigvec


committed_matrices_jit = inline_jit(committed_matrices)
