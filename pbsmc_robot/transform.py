r"""The momentum transform of one arm and one factor: T(q), its inverse, eta, the rate and D.

``Definition_T``: any :math:`T(q)` with :math:`T T^\top = M(q)^{-1}`; ``Def_suqare_coordinate``:
:math:`\eta = T(q)^\top p`. Two factors (:data:`FACTORS`):

* ``"cholesky"``: the paper's lower-triangular factor (Section 6),
  :math:`T = U^{-\top} D^{-1/2}` from Pinocchio's :math:`M = U D U^\top`;
* ``"symmetric"``: :math:`T = M^{-1/2}` from the eigendecomposition of M.

:class:`MomentumTransform` evaluates them with the same compiled kernels as the
controllers (:mod:`pbsmc_robot.kernels.momentum`) and returns frozen results (copies). The
model layer (:class:`~pbsmc_robot.model.RobotModel`) supplies M, its factorization and
C(q, v); it knows nothing of factors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.kernels import momentum
from pbsmc_robot.kernels.status import STATUS_SINGULAR

if TYPE_CHECKING:
    from pbsmc_robot.model import RobotModel

FACTORS = ("cholesky", "symmetric")
"""Names of the momentum factors T(q): the paper's lower-triangular one and M^{-1/2}."""


def factor_code(factor: str) -> int:
    """The kernels' code of a factor name (:data:`FACTORS`).

    Raises:
        ParameterError: An unknown name.
    """
    if factor == "cholesky":
        return momentum.CHOLESKY
    if factor == "symmetric":
        return momentum.SYMMETRIC
    raise ParameterError(f"factor must be one of {FACTORS}, got {factor!r}")


def _frozen(x: np.ndarray) -> np.ndarray:
    arr = np.array(x, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class MomentumFactor:
    r"""The factor at one configuration.

    Attributes:
        T: :math:`T(q)`, ``(nv, nv)``, with :math:`T T^\top = M^{-1}`.
        T_inv: :math:`R = T^{-1}`, ``(nv, nv)``, with :math:`R^\top R = M`.
    """

    T: np.ndarray
    T_inv: np.ndarray


@dataclass(frozen=True)
class MomentumState:
    r"""Every momentum-coordinate term at one state ``(q, v)`` (read-only arrays).

    Attributes:
        T, T_inv: The factor and its inverse, ``(nv, nv)``.
        T_dot: :math:`\dot T = -T Z` along the motion, ``(nv, nv)``.
        Z: :math:`Z = \dot R T`, ``(nv, nv)``; :math:`(\partial\eta^d/\partial q) T\eta = Z\eta^d`.
        D: :math:`D(q, \eta)` of ``Square_PH_sys``, ``(nv, nv)``; :math:`D + D^\top = 2 T^\top D_0 T`.
        p: Momentum :math:`p = M v`, ``(nv,)``.
        eta: :math:`\eta = T^\top p`, ``(nv,)``.
        eta_d: :math:`\eta^d = T^{-1}\dot q^d`, ``(nv,)``.
    """

    T: np.ndarray
    T_inv: np.ndarray
    T_dot: np.ndarray
    Z: np.ndarray
    D: np.ndarray
    p: np.ndarray
    eta: np.ndarray
    eta_d: np.ndarray


class MomentumTransform:
    """The momentum transform of ``robot`` with one factor (not for the 1 kHz path: it copies).

    Args:
        robot: The arm.
        factor: ``"cholesky"`` or ``"symmetric"`` (:data:`FACTORS`).

    Raises:
        ParameterError: An unknown factor.
    """

    def __init__(self, robot: RobotModel, factor: str = "cholesky") -> None:
        self.robot = robot
        self.factor = factor
        self.code = factor_code(factor)
        n = robot.nv
        self._storage = momentum.allocate(n)
        self._ws = momentum.MOMENTUM.views_py(*self._storage)
        self._ws.damping[:] = robot.damping

    def factor_at(self, q: np.ndarray) -> MomentumFactor:
        """:math:`T(q)` and :math:`T(q)^{-1}` (``Definition_T``).

        Raises:
            SingularInertiaError: M(q) not positive definite.
        """
        robot = self.robot
        terms = robot.update_inertia(as_vector(q, "q", robot.nq))
        ws = self._ws
        status = momentum.factor(
            terms.M, terms.U, terms.D, self.code, ws.R, ws.T, ws.sqrt_w, ws.eigvec, ws.jacobi_mv, ws.jacobi_rotated
        )
        self._raise_for(status)
        return MomentumFactor(T=_frozen(ws.T), T_inv=_frozen(ws.R))

    def eta(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        r"""``Def_suqare_coordinate``: :math:`\eta = T(q)^\top p`, ``(nv,)``."""
        return self.factor_at(q).T.T @ as_vector(p, "p", self.robot.nv)

    def momentum(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        r"""The inverse transform :math:`p = T(q)^{-\top}\eta = R^\top\eta`, ``(nv,)``."""
        return self.factor_at(q).T_inv.T @ as_vector(eta, "eta", self.robot.nv)

    def state(self, q: np.ndarray, v: np.ndarray, qd_d: np.ndarray | None = None) -> MomentumState:
        """All terms at ``(q, v)`` (desired velocity ``qd_d``, default 0), from the controllers' kernel.

        Raises:
            SingularInertiaError: M(q) not positive definite.
        """
        robot = self.robot
        q = as_vector(q, "q", robot.nq)
        v = as_vector(v, "v", robot.nv)
        qd_d = np.zeros(robot.nv) if qd_d is None else as_vector(qd_d, "qd_d", robot.nv)
        terms = robot.update_terms(q, v, True)
        ws = self._ws
        status = momentum.momentum_state(terms.M, terms.U, terms.D, terms.C, v, True, qd_d, self.code, True, ws)
        self._raise_for(status)
        n = robot.nv
        Z = np.zeros((n, n))
        D = np.zeros((n, n))
        momentum.z_matrix(self.code, ws, Z)
        momentum.d_matrix(self.code, ws, terms.C, D)
        return MomentumState(
            T=_frozen(ws.T),
            T_inv=_frozen(ws.R),
            T_dot=_frozen(-ws.T @ Z),
            Z=_frozen(Z),
            D=_frozen(D),
            p=_frozen(ws.p),
            eta=_frozen(ws.eta),
            eta_d=_frozen(ws.eta_d),
        )

    def rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r""":math:`\dot T` along the motion with velocity v, in closed form (:math:`\dot T = -T Z`)."""
        return self.state(q, v).T_dot

    def damping(self, q: np.ndarray, eta: np.ndarray) -> np.ndarray:
        r""":math:`D(q, \eta)` of ``Square_PH_sys``: damping plus gyroscopic terms, ``(nv, nv)``."""
        T = self.factor_at(q).T
        return self.state(q, T @ as_vector(eta, "eta", self.robot.nv)).D

    def _raise_for(self, status: int) -> None:
        if status == STATUS_SINGULAR:
            raise self.robot.singular_inertia_error()

    def __repr__(self) -> str:
        return f"MomentumTransform(robot={self.robot.name!r}, factor={self.factor!r})"


__all__ = [
    "FACTORS",
    "MomentumFactor",
    "MomentumState",
    "MomentumTransform",
    "factor_code",
]
