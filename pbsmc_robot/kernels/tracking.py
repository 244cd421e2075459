r"""What both tracking laws' kernels share: the configuration record, the step's bases, the input guard, the limits.

The laws themselves are :mod:`pbsmc_robot.kernels.pbsmc` and :mod:`pbsmc_robot.kernels.kpes`;
both run through the same compiled entries (:mod:`pbsmc_robot.kernels.entries`), which read
the law from the configuration. This module holds what a control step does around the law:
the typed configuration (:data:`CONFIG`, with the law code, :data:`PBSMC` or :data:`KPES`, and
the potential's record :data:`pbsmc_robot.kernels.potentials.POTENTIAL`), the momentum terms
and the guard, the linear surface, the bases from the committed step, the torque and rate
limits (:func:`pbsmc_robot.kernels.limits.clamp_torque`), and the commit that makes a step last.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.kernels.limits import clamp_torque
from pbsmc_robot.kernels.momentum import momentum_state
from pbsmc_robot.kernels.potentials import POTENTIAL, potential_gradient
from pbsmc_robot.kernels.status import (
    STATUS_FAILED,
    STATUS_IMPLAUSIBLE,
    STATUS_IMPLAUSIBLE_POSITION,
    STATUS_IMPLAUSIBLE_VELOCITY,
    STATUS_NONFINITE,
    STATUS_OK,
    STEP_FRESH,
    STEP_REPEAT,
)
from pbsmc_robot.kernels.workspace import committed_matrices_jit

PBSMC = 0
"""The PBSMC law (``Feedback_v``, erratum 2; :mod:`pbsmc_robot.kernels.pbsmc`): a :data:`CONFIG` ``law``."""
KPES = 1
"""The KPES law (``lem_genKPES``; :mod:`pbsmc_robot.kernels.kpes`): a :data:`CONFIG` ``law``."""

CONFIG = np.dtype(
    [
        ("law", np.int64),
        ("factor", np.int64),
        ("potential", POTENTIAL),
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


def configuration(
    law: int,
    factor: int,
    potential: np.void,
    *,
    phi_q_diagonal: bool,
    euclidean: bool,
    implicit: bool = False,
    period: float = 0.0,
    horizon: float = 0.0,
    disturbance_gain: float = 0.0,
    torque_limited: bool = False,
    rate_limited: bool = False,
    guard_velocity: bool = False,
    guard_position: bool = False,
    guard_raise: bool = True,
) -> np.ndarray:
    """Pack a controller's choices into the kernels' configuration record (shape ``(1,)``, :data:`CONFIG`).

    ``law``: :data:`PBSMC` or :data:`KPES` (the tracking law the entries run);
    ``factor``: ``CHOLESKY`` or ``SYMMETRIC``; ``potential``: the potential's
    :data:`~pbsmc_robot.kernels.potentials.POTENTIAL` record. ``euclidean``: nq == nv and
    q~ = q - q_d (revolute and prismatic joints only), so the fused kernel forms q~ itself;
    otherwise it is given ``pin.difference(q_d, q)``. ``implicit``: the PBSMC law takes the
    implicit reaching step with control period ``period``, horizon ``horizon`` and estimate gain
    ``disturbance_gain``. ``torque_limited``, ``rate_limited``: the commanded torque is held
    within the workspace's ``torque_max`` and within ``torque_rate_max`` of the previous command.
    ``guard_velocity``, ``guard_position``: the input guard's tests; ``guard_raise``: a broken
    bound fails the step (else it is reported and the step goes on).
    """
    if law not in (PBSMC, KPES):
        raise ParameterError(f"law must be PBSMC ({PBSMC}) or KPES ({KPES}), got {law!r}")
    cfg = np.zeros(1, dtype=CONFIG)
    record = cfg[0]
    record["law"] = law
    record["factor"] = factor
    record["potential"] = potential
    for name, value in (("phi_q_diagonal", phi_q_diagonal), ("euclidean", euclidean), ("implicit", implicit),
                        ("period", period), ("horizon", horizon), ("disturbance_gain", disturbance_gain),
                        ("torque_limited", torque_limited), ("rate_limited", rate_limited),
                        ("guard_velocity", guard_velocity), ("guard_position", guard_position),
                        ("guard_raise", guard_raise)):  # fmt: skip
        record[name] = value
    return cfg


@inline_jit
def commit(ws, saved, vecs, saved_vecs):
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
def bases(ws, prev, g, step_mode):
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
def limit_torque(ws, dt, cfg):
    r"""Hold ``ws.tau`` within the torque box and within ``torque_rate_max * dt`` of ``ws.tau_base``.

    The rule is :func:`pbsmc_robot.kernels.limits.clamp_torque` (written once); the difference
    goes to ``ws.limit_delta``. Returns ``STATUS_LIMITED`` when it is not zero.
    """
    return clamp_torque(ws.tau, ws.tau_base, ws.torque_max, ws.torque_rate_max, dt, cfg.torque_limited,
                        cfg.rate_limited, ws.limit_delta)  # fmt: skip


@inline_jit
def failed(status, cfg):
    """Whether a step with these status bits is rolled back (not committed)."""
    return (status & STATUS_FAILED) != 0 or (cfg.guard_raise and (status & STATUS_IMPLAUSIBLE) != 0)


@inline_jit
def momentum_and_guard(M, U, d, C, q, x, velocity_given, qd_d, need_d_eta_d, cfg, ws):
    """The momentum terms (:func:`pbsmc_robot.kernels.momentum.momentum_state`), then the input guard's bits."""
    status = momentum_state(M, U, d, C, x, velocity_given, qd_d, cfg.factor, need_d_eta_d, ws.momentum)
    if status != STATUS_OK:
        return status
    return input_guard_status(ws, q, cfg)


@inline_jit
def linear_surface(M, U, d, C, x, velocity_given, q, q_ref, qd_d, need_d_eta_d, cfg, ws):
    r"""The fused kernels' first part: momentum terms, guard, :math:`\sigma = K\tilde q + \tilde\eta`, :math:`\nabla U`.

    ``q_ref`` is :math:`q^d` when the configuration says the arm is Euclidean (then
    :math:`\tilde q = q - q^d` here), else :math:`\tilde q` itself (``pin.difference``). K is in
    ``ws.phi_q``. Returns the status bits; the step goes on unless :func:`failed`.
    """
    status = momentum_and_guard(M, U, d, C, q, x, velocity_given, qd_d, need_d_eta_d, cfg, ws)
    if failed(status, cfg):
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
    eta_err = ws.momentum.eta_err
    for i in range(n):
        acc = eta_err[i]
        for k in range(n):
            acc += K[i, k] * q_err[k]
        sigma[i] = acc
        if not np.isfinite(acc):  # a NaN trajectory sample or state: reported, never a silent torque
            return status | STATUS_NONFINITE
    ws.potential[0] = potential_gradient(cfg.potential, sigma, ws.grad)
    return status
