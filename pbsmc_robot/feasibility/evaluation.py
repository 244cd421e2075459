r"""Batched evaluation of :math:`\tilde\Lambda` (``def:Lambda_tilde``) at many states.

All the numbers of a check come from here and from
:meth:`pbsmc_robot.transform.MomentumTransform.factor_at`, the same factor the controllers use:

.. math::
    \tilde\Lambda = \Phi_q T(q) \Phi_\eta^\top + \Phi_\eta T(q)^\top \Phi_q^\top,
    \qquad \text{linear surface: } \Phi_q = K,\ \Phi_\eta = I .

The *gain rate* is the spectral radius of :math:`\Phi_\eta^{-1}\Phi_q T` (:math:`K T` for a
linear surface): on the surface :math:`\sigma = 0` the error moves as
:math:`\dot{\tilde q} = -T \Phi_\eta^{-1}\Phi_q \tilde q` to first order, so it is the rate
of the sliding motion, as :math:`\lambda_{\max}(\tilde\Lambda)` is that of the reaching one.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import qmc

from pbsmc_robot.feasibility.region import JointRegion
from pbsmc_robot.model import RobotModel
from pbsmc_robot.transform import MomentumTransform


def sobol_unit(dim: int, n: int, seed: int) -> np.ndarray:
    """Scrambled Sobol points of the unit cube, shape ``(2^m, dim)`` with ``2^m >= n``.

    The count is rounded up to a power of two (Sobol's balance properties need it); a
    zero-dimensional cube gives one empty point.
    """
    if dim == 0:
        return np.zeros((1, 0))
    m = max(int(np.ceil(np.log2(max(n, 1)))), 0)
    return qmc.Sobol(dim, scramble=True, seed=seed).random_base2(m)


def configurations(robot: RobotModel, region: JointRegion, tangents: np.ndarray) -> np.ndarray:
    """Configurations ``(N, nq)`` of the tangent vectors ``(N, nv)`` (``pin.integrate``)."""
    return np.array([region.configuration(robot, dq) for dq in np.atleast_2d(tangents)])


def factors(robot: RobotModel, qs: np.ndarray | Sequence[np.ndarray], factor: str) -> np.ndarray:
    """:math:`T(q)` at each configuration, shape ``(N, nv, nv)``."""
    return np.array([MomentumTransform(robot, factor).factor_at(q).T for q in qs])


def linear_lambda(K: np.ndarray, T: np.ndarray) -> np.ndarray:
    r""":math:`\tilde\Lambda = K T + T^\top K^\top` for each factor in ``T`` ``(N, n, n)``."""
    KT = K @ T
    return KT + np.swapaxes(KT, -1, -2)


def general_lambda(phi_q: np.ndarray, phi_eta: np.ndarray, T: np.ndarray) -> np.ndarray:
    r""":math:`\Phi_q T \Phi_\eta^\top + \Phi_\eta T^\top \Phi_q^\top`, all ``(N, n, n)``."""
    A = phi_q @ T @ np.swapaxes(phi_eta, -1, -2)
    return A + np.swapaxes(A, -1, -2)


def extreme_eigenvalues(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smallest and largest eigenvalues ``(N,)`` and the smallest one's eigenvectors ``(N, n)``."""
    w, V = np.linalg.eigh(lam)
    return w[..., 0], w[..., -1], V[..., :, 0]


def gain_rate(phi_q: np.ndarray, phi_eta: np.ndarray | None, T: np.ndarray) -> np.ndarray:
    r"""Spectral radius of :math:`\Phi_\eta^{-1}\Phi_q T` for each state, shape ``(N,)``, 1/s."""
    A = phi_q @ T if phi_eta is None else np.linalg.solve(phi_eta, phi_q @ T)
    return np.abs(np.linalg.eigvals(A)).max(axis=-1)


def spread_worst(points: np.ndarray, values: np.ndarray, k: int, spacing: float = 0.1) -> np.ndarray:
    """Indices of up to ``k`` low values whose points are at least ``spacing`` apart (max-norm).

    Local minimisation started from the k lowest samples often starts k times in one basin;
    this picks the lowest sample, then the lowest one away from it, and so on, among the
    lowest tenth of the samples, and fills up with the next lowest if that is not enough.
    """
    order = np.argsort(values)
    if k <= 0:
        return order[:0]
    pool = order[: max(k, order.size // 10)]
    chosen: list[int] = []
    for i in pool:
        if all(np.max(np.abs(points[i] - points[j]), initial=0.0) >= spacing for j in chosen):
            chosen.append(int(i))
            if len(chosen) == k:
                break
    for i in order:
        if len(chosen) == k:
            break
        if int(i) not in chosen:
            chosen.append(int(i))
    return np.array(chosen, dtype=int)
