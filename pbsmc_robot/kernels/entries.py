r"""The compiled entries of a control step, one body for both tracking laws.

Each entry takes the controller's workspace record ``record = (config, mats, vecs, saved_mats,
saved_vecs)`` (:func:`pbsmc_robot.law.record`: the :data:`~pbsmc_robot.kernels.tracking.CONFIG`
record, the storage of :func:`pbsmc_robot.kernels.workspace.allocate` and its copy at the last
committed step) and the step's inputs as arguments; the law, :data:`~pbsmc_robot.kernels.tracking.PBSMC`
(``Feedback_v``, erratum 2) or :data:`~pbsmc_robot.kernels.tracking.KPES` (``lem_genKPES``),
both composed with ``Feedback_Org2Err`` (docs/math.md), is the configuration's ``law``:

* :func:`linear_step`: the whole step for a linear surface and a compiled potential;
* :func:`general_momentum`, then the surface and potential in Python, then :func:`general_torque`;
* under the implicit law with a potential written in Python, :func:`general_momentum`,
  :func:`general_reaching_start` (bases, :math:`\tilde\Lambda`, the estimate, w and the metric),
  the potential's own ``proximal`` in Python, then :func:`general_torque_from_step`.

A step that does not fail is copied into the saved storage at the end (the bases of the next
step), so a failed one can be rolled back. Each entry returns the status bits
(:mod:`pbsmc_robot.kernels.status`); the torque is in the workspace's ``tau``.
"""

from __future__ import annotations

from pbsmc_robot._jit import inline_jit, kernel_jit
from pbsmc_robot.kernels import kpes, pbsmc
from pbsmc_robot.kernels.implicit.step import positive_metric, solution_status
from pbsmc_robot.kernels.tracking import KPES, commit, failed, linear_surface, momentum_and_guard
from pbsmc_robot.kernels.workspace import views


@inline_jit
def law_torque(ws, prev, qdd_d, g, eta_identity, step_mode, dt, dt_command, cfg):
    """The torque of the configuration's law (:func:`pbsmc.tracking_torque` or :func:`kpes.tracking_torque`)."""
    if cfg.law == KPES:
        return kpes.tracking_torque(ws, prev, qdd_d, g, eta_identity, step_mode, dt_command, cfg)
    return pbsmc.tracking_torque(ws, prev, qdd_d, g, eta_identity, step_mode, dt, dt_command, cfg)


@kernel_jit
def linear_step(M, U, d, C, g, x, velocity_given, q, q_ref, qd_d, qdd_d, step_mode, dt, dt_command, record):
    r"""One control step for a linear surface :math:`\sigma = K\tilde q + \tilde\eta` and a compiled potential.

    ``M, U, d, C, g``: :math:`M(q)`, its :math:`U\,\mathrm{diag}(d)\,U^\top`, :math:`C(q, v)` and
    :math:`g(q)` (the torque the law compensates); ``x``: p, or v if ``velocity_given``;
    ``q_ref``: :math:`q^d` on a Euclidean arm, else :math:`\tilde q` (``pin.difference``);
    ``qd_d, qdd_d``: the desired velocity and acceleration; ``step_mode``: ``STEP_*`` flags;
    ``dt``: the interval since the step advanced from, s; ``dt_command``: since the previous
    command (the rate limit's), s.
    """
    config, mats, vecs, saved_mats, saved_vecs = record
    cfg = config[0]
    ws = views(mats, vecs)
    status = linear_surface(M, U, d, C, x, velocity_given, q, q_ref, qd_d, cfg.law == KPES, cfg, ws)
    if failed(status, cfg):
        return status
    saved = views(saved_mats, saved_vecs)
    status |= law_torque(ws, saved, qdd_d, g, True, step_mode, dt, dt_command, cfg)
    if not failed(status, cfg):
        commit(ws, saved, vecs, saved_vecs)
    return status


@kernel_jit
def general_momentum(M, U, d, C, q, x, velocity_given, qd_d, record):
    r"""The general path's momentum terms and input guard (:math:`D\eta^d` for the KPES law only)."""
    config, mats, vecs, _, _ = record
    cfg = config[0]
    return momentum_and_guard(M, U, d, C, q, x, velocity_given, qd_d, cfg.law == KPES, cfg, views(mats, vecs))


@kernel_jit
def general_torque(g, qdd_d, eta_identity, step_mode, dt, dt_command, record):
    """The torque once the surface and a potential are in the workspace (the general path)."""
    config, mats, vecs, saved_mats, saved_vecs = record
    cfg = config[0]
    ws = views(mats, vecs)
    saved = views(saved_mats, saved_vecs)
    status = law_torque(ws, saved, qdd_d, g, eta_identity, step_mode, dt, dt_command, cfg)
    if not failed(status, cfg):
        commit(ws, saved, vecs, saved_vecs)
    return status


@kernel_jit
def general_reaching_start(g, eta_identity, step_mode, dt, record):
    r"""Implicit PBSMC law, a potential written in Python: everything before its proximal step.

    The bases, :math:`\tilde\Lambda`, the estimate and :math:`w` (``prox_start``), and the metric
    (``implicit.metric``: :math:`\tilde\Lambda` or its positive part). The caller then solves
    :math:`x = w - h'Lg,\ g \in \partial U(x)` in Python into ``prox_point`` and ``grad`` and calls
    :func:`general_torque_from_step`. Returns ``STATUS_LAMBDA_NOT_PD``, ``STATUS_NONFINITE`` or 0.
    """
    config, mats, vecs, saved_mats, saved_vecs = record
    cfg = config[0]
    ws = views(mats, vecs)
    pbsmc.prepare(ws, views(saved_mats, saved_vecs), g, eta_identity, step_mode, cfg)
    pbsmc.reaching_start(ws, step_mode, dt, cfg)
    return positive_metric(ws.Lambda, ws.implicit)


@kernel_jit
def general_torque_from_step(g, qdd_d, eta_identity, dt_command, status, record):
    """The torque from the implicit step solved in Python (:func:`general_reaching_start`'s ``status`` carried on)."""
    config, mats, vecs, saved_mats, saved_vecs = record
    cfg = config[0]
    ws = views(mats, vecs)
    status |= solution_status(ws.prox_point, ws.grad, 0)
    status = pbsmc.feedback_torque(ws, qdd_d, g, eta_identity, dt_command, cfg, ws.implicit.metric, status)
    if not failed(status, cfg):
        commit(ws, views(saved_mats, saved_vecs), vecs, saved_vecs)
    return status
