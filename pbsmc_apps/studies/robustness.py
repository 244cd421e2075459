r"""Section 5: robustness bounds of PBSMC against matched and unmatched disturbances.

For the plant with disturbances (``Original_PH_sys_with_disturbance``),
:math:`\dot q = \nabla_p H_0 + d_{um}`, :math:`\dot p = \dots + d_m`, and a surface
linear in momentum, :math:`\sigma = \psi(q) + \eta`, the paper's theorem after
``PBSMC_sys_with_disturbance`` states that the state converges to

.. math::
    B_1 = \Bigl\{ \Bigl\| \begin{pmatrix} \nabla_\eta U \\ \nabla_\eta U + \eta \end{pmatrix}\Bigr\|^2
          \le \gamma_1(q)\|d\|^2 \Bigr\},\qquad
    \gamma_1 = \frac{4\max[\lambda_{\max}(\psi'\psi'^\top), \lambda_{\max}(T^\top T)]}{\lambda_{\min}(\Lambda)^2},

and, if ``asm_nonzero_delU`` holds,
:math:`\lambda_{\min}(\Lambda)\|\nabla_\eta U\| - \|\psi' d_{um} + T^\top d_m\| > \delta > 0`,
to :math:`B_2 = \{\|\eta\|^2 \le \gamma_2\|d_{um}\|^2,\ \sigma = 0\}` with
:math:`\gamma_2 = 4\lambda_{\max}(\psi'\psi'^\top)/\lambda_{\min}(\Lambda)^2`. Here
:math:`\psi' = \partial\psi/\partial q`, :math:`\Lambda = \psi' T + T^\top\psi'^\top`, and
:math:`\nabla_\eta U(\psi + \eta) = \nabla_\sigma U(\sigma)`.

For tracking, the same statements are read in the error coordinates: q -> q~,
eta -> eta~, psi(q~) = K q~ for ``LinearSurface(K)``, with T = T(q) at the current
configuration. The paper's closed-loop model of the unmatched disturbance omits the
terms it adds through T(q) and eta_d(q); :mod:`pbsmc_apps.studies` checks the bounds
in simulation and reports where they fail.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pbsmc_robot.exceptions import DimensionError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.transform import MomentumTransform


@dataclass(frozen=True)
class Section5Bounds:
    r"""The gains of the convergence sets at one configuration.

    Attributes:
        gamma_1: :math:`\gamma_1(q)` of :math:`B_1` (inf when Lambda is not positive definite).
        gamma_2: :math:`\gamma_2(q)` of :math:`B_2`.
        lambda_min: :math:`\underline\lambda_\Lambda(q) = \lambda_{\min}(\Lambda(q))`.
        lambda_max_psi: :math:`\overline\lambda_\psi = \lambda_{\max}(\psi'\psi'^\top)`.
        lambda_max_T: :math:`\lambda_{\max}(T^\top T)`.
        T: Momentum factor at q, ``(nv, nv)``.
        psi_jacobian: :math:`\psi'`, ``(nv, nv)``.
    """

    gamma_1: float
    gamma_2: float
    lambda_min: float
    lambda_max_psi: float
    lambda_max_T: float
    T: np.ndarray
    psi_jacobian: np.ndarray

    def b1_residual(self, grad_potential: np.ndarray, eta: np.ndarray, disturbance_norm: float) -> float:
        r""":math:`\|(\nabla U, \nabla U + \eta)\|^2 - \gamma_1\|d\|^2`: <= 0 inside :math:`B_1`."""
        g = np.asarray(grad_potential, dtype=float)
        e = np.asarray(eta, dtype=float)
        return float(g @ g + (g + e) @ (g + e) - self.gamma_1 * disturbance_norm**2)

    def in_b1(self, grad_potential: np.ndarray, eta: np.ndarray, disturbance_norm: float) -> bool:
        r"""Whether the state is in :math:`B_1` for the disturbance bound :math:`\|d\|`."""
        return self.b1_residual(grad_potential, eta, disturbance_norm) <= 0.0

    def in_b2(self, sigma: np.ndarray, eta: np.ndarray, unmatched_norm: float, sigma_tolerance: float = 0.0) -> bool:
        r"""Whether the state is in :math:`B_2`: :math:`\|\sigma\| \le` tolerance and the eta ball."""
        return bool(np.linalg.norm(sigma) <= sigma_tolerance) and self.b2_residual(eta, unmatched_norm) <= 0.0

    def b2_residual(self, eta: np.ndarray, unmatched_norm: float) -> float:
        r""":math:`\|\eta\|^2 - \gamma_2\|d_{um}\|^2`: <= 0 inside :math:`B_2` (with sigma = 0)."""
        e = np.asarray(eta, dtype=float)
        return float(e @ e - self.gamma_2 * unmatched_norm**2)

    def nonzero_delU_margin(self, grad_potential: np.ndarray, unmatched: np.ndarray, matched: np.ndarray) -> float:
        r"""``asm_nonzero_delU``: :math:`\lambda_{\min}\|\nabla U\| - \|\psi' d_{um} + T^\top d_m\|`.

        The assumption holds with :math:`\delta` when this exceeds :math:`\delta > 0`.
        """
        g = np.asarray(grad_potential, dtype=float)
        push = self.psi_jacobian @ np.asarray(unmatched, float) + self.T.T @ np.asarray(matched, float)
        return float(self.lambda_min * np.linalg.norm(g) - np.linalg.norm(push))


def section5_bounds(
    robot: RobotModel, q: np.ndarray, psi_jacobian: np.ndarray, factor: str = "cholesky"
) -> Section5Bounds:
    r""":math:`\gamma_1, \gamma_2` and the eigenvalues behind them at configuration q.

    Args:
        robot: The arm.
        q: Configuration ``(nq,)``.
        psi_jacobian: :math:`\psi' = \partial\psi/\partial q` ``(nv, nv)``; K for a linear surface.
        factor: Momentum factor (``"cholesky"`` or ``"symmetric"``).
    """
    jac = np.asarray(psi_jacobian, dtype=float)
    if jac.shape != (robot.nv, robot.nv):
        raise DimensionError("psi_jacobian", (robot.nv, robot.nv), jac.shape)
    T = MomentumTransform(robot, factor).factor_at(q).T
    lam = jac @ T + T.T @ jac.T
    lam_min = float(np.linalg.eigvalsh(lam)[0])
    lam_psi = float(np.linalg.eigvalsh(jac @ jac.T)[-1])
    lam_T = float(np.linalg.eigvalsh(T.T @ T)[-1])
    if lam_min > 0:
        gamma_1 = 4.0 * max(lam_psi, lam_T) / lam_min**2
        gamma_2 = 4.0 * lam_psi / lam_min**2
    else:
        gamma_1 = gamma_2 = float("inf")
    return Section5Bounds(gamma_1, gamma_2, lam_min, lam_psi, lam_T, T, jac)


@dataclass(frozen=True)
class BoundCheck:
    r"""Section 5's sets checked at every sample of a simulated run.

    Attributes:
        t: Sample times ``(N,)``, s.
        b1_residual: :math:`\|(\nabla U, \nabla U + \tilde\eta)\|^2 - \gamma_1\|d\|^2` ``(N,)`` (<= 0: in B_1).
        b2_residual: :math:`\|\tilde\eta\|^2 - \gamma_2\|d_{um}\|^2` ``(N,)`` (<= 0 with sigma = 0: in B_2).
        delU_margin: ``asm_nonzero_delU`` left side ``(N,)``: the assumption holds where it is > delta > 0.
        sigma_norm: :math:`\|\sigma\|` ``(N,)``.
        entry_time: First time the state is in B_1, s (inf if never).
        fraction_in_b1_after_entry: Share of the samples after ``entry_time`` that are in B_1.
        worst_b1_after_entry: Largest ``b1_residual`` after ``entry_time``, relative to
            :math:`\gamma_1\|d\|^2` there (0 when it stays inside).
    """

    t: np.ndarray
    b1_residual: np.ndarray
    b2_residual: np.ndarray
    delU_margin: np.ndarray
    sigma_norm: np.ndarray
    entry_time: float
    fraction_in_b1_after_entry: float
    worst_b1_after_entry: float


def check_bounds_along(
    result: Any,
    controller: Any,
    matched: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
    unmatched: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> BoundCheck:
    r"""Evaluate B_1, B_2 and ``asm_nonzero_delU`` along a run of a linear-surface PBSMC controller.

    The sets use the disturbance *bound* :math:`\|d\| = \sup_t \|(d_{um}(t), d_m(t))\|`
    over the run (and :math:`\sup_t\|d_{um}\|` for B_2), as in the theorem; the
    ``asm_nonzero_delU`` margin uses the instantaneous disturbance.

    Args:
        result: A :class:`~pbsmc_robot.simulation.result.SimulationResult` (t, q, p).
        controller: The :class:`~pbsmc_robot.controllers.pbsmc.PBSMCController` that produced it (its model,
            surface ``LinearSurface(K)`` with psi(q~) = K q~, and factor are used).
        matched: The run's :math:`d_m(t, q, p)` (or None).
        unmatched: The run's :math:`d_{um}(t, q, p)` (or None).
    """
    from pbsmc_robot.surfaces import LinearSurface

    surface = getattr(controller, "surface", None)
    if not isinstance(surface, LinearSurface):
        raise DimensionError("controller.surface", "LinearSurface", type(surface).__name__)
    robot = controller.robot
    n = robot.nv
    t = np.asarray(result.t)
    count = t.shape[0]
    b1 = np.empty(count)
    b2 = np.empty(count)
    margin = np.empty(count)
    sig = np.empty(count)
    scale = np.empty(count)
    states = []
    d_all = np.zeros(count)
    d_um_all = np.zeros(count)
    for k in range(count):
        q = np.asarray(result.q[k])
        p = np.asarray(result.p[k])
        tk = float(t[k])
        d_m = np.zeros(n) if matched is None else np.asarray(matched(tk, q, p), float)
        d_um = np.zeros(n) if unmatched is None else np.asarray(unmatched(tk, q, p), float)
        d_all[k] = float(np.linalg.norm(np.concatenate([d_um, d_m])))
        d_um_all[k] = float(np.linalg.norm(d_um))
        states.append((q, p, tk, d_m, d_um))
    d_bound = float(d_all.max()) if count else 0.0
    d_um_bound = float(d_um_all.max()) if count else 0.0
    for k, (q, p, tk, d_m, d_um) in enumerate(states):
        diag = controller.diagnostics(q, p, tk)
        bounds = section5_bounds(robot, q, surface.K, controller.factor)
        b1[k] = bounds.b1_residual(diag.grad_potential, diag.eta_err, d_bound)
        b2[k] = bounds.b2_residual(diag.eta_err, d_um_bound)
        margin[k] = bounds.nonzero_delU_margin(diag.grad_potential, d_um, d_m)
        sig[k] = float(np.linalg.norm(diag.sigma))
        scale[k] = bounds.gamma_1 * d_bound**2
    inside = b1 <= 0.0
    if np.any(inside):
        first = int(np.argmax(inside))
        after = slice(first, count)
        fraction = float(np.mean(inside[after]))
        rel = b1[after] / np.maximum(scale[after], 1e-300)
        worst = float(max(0.0, rel.max()))
        entry = float(t[first])
    else:
        fraction, worst, entry = 0.0, float("inf"), float("inf")
    return BoundCheck(t, b1, b2, margin, sig, entry, fraction, worst)
