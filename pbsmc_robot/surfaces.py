r"""Sliding surfaces :math:`\sigma = \phi(\tilde q, \tilde\eta)` (``Definition_sigma``).

A surface returns the sliding variable and its two Jacobians
:math:`\Phi_q = \partial\phi/\partial\tilde q` and
:math:`\Phi_\eta = \partial\phi/\partial\tilde\eta`, both ``(n, n)`` and nonsingular
(Lemma ``lem_genKPES``, Theorem ``thm_tracking``). With them the controllers form

.. math::
    \tilde\Lambda = \Phi_q T \Phi_\eta^\top + \Phi_\eta T^\top \Phi_q^\top
    \qquad (\texttt{def:Lambda\_tilde}),

which must stay uniformly positive definite (Assumption
``asm_positive_Lambda_Tracking``; see :mod:`pbsmc_robot.feasibility`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError, SurfaceError

_SINGULAR_COND = 1e12


class SlidingSurface(ABC):
    """Base class: a map from the error state to the sliding variable."""

    #: Number of components (nv of the arm).
    n: int

    @abstractmethod
    def evaluate(self, q_err: np.ndarray, eta_err: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""Return ``(sigma, Phi_q, Phi_eta)`` at :math:`(\tilde q, \tilde\eta)`.

        Args:
            q_err: :math:`\tilde q = q \ominus q^d`, shape ``(n,)``, rad or m.
            eta_err: :math:`\tilde\eta = \eta - \eta^d`, shape ``(n,)``.
        """

    def __call__(self, q_err: np.ndarray, eta_err: np.ndarray) -> np.ndarray:
        """The sliding variable alone, shape ``(n,)``."""
        return self.evaluate(q_err, eta_err)[0]


class LinearSurface(SlidingSurface):
    r"""Linear surface of Section 6: :math:`\sigma = K\tilde q + \tilde\eta`.

    Then :math:`\Phi_q = K`, :math:`\Phi_\eta = I` and
    :math:`\tilde\Lambda(q) = K T(q) + T(q)^\top K^\top` depends on q only.

    Args:
        K: Gain matrix ``(n, n)`` (1/s), nonsingular; a scalar or a vector is taken as
            ``k I`` or ``diag(k)`` once ``n`` is known (pass ``n``).
        n: Size, needed only when ``K`` is a scalar.

    Raises:
        ParameterError: K not square, not finite or singular.
    """

    def __init__(self, K: np.ndarray | float, n: int | None = None) -> None:
        K_arr = np.asarray(K, dtype=float)
        if K_arr.ndim == 0:
            if n is None:
                raise ParameterError("LinearSurface(k) with a scalar k needs n (the number of joints)")
            size = int(n)
        elif K_arr.ndim == 1 or (K_arr.ndim == 2 and K_arr.shape[0] == K_arr.shape[1]):
            size = K_arr.shape[0]
        else:
            raise ParameterError(f"LinearSurface needs a square K, got shape {K_arr.shape}")
        try:
            K_arr = as_square_matrix(K_arr, "K", size)
        except NonFiniteError as exc:
            raise ParameterError("LinearSurface needs a finite K") from exc
        if np.linalg.cond(K_arr) > _SINGULAR_COND:
            raise ParameterError(
                "LinearSurface needs a nonsingular K (dphi/dq~ must be invertible, Lemma lem_genKPES); "
                f"cond(K) = {np.linalg.cond(K_arr):.3e}"
            )
        self.K = np.array(K_arr, dtype=float, order="C")  # a copy: never freeze the caller's array
        self.K.setflags(write=False)
        self.n = K_arr.shape[0]
        self._identity = np.eye(self.n)

    def evaluate(self, q_err: np.ndarray, eta_err: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q_err = np.asarray(q_err, dtype=float)
        eta_err = np.asarray(eta_err, dtype=float)
        return self.K @ q_err + eta_err, self.K, self._identity

    def __repr__(self) -> str:
        return f"LinearSurface(K={np.array2string(self.K, precision=4, separator=', ')})"


class NonlinearSurface(SlidingSurface):
    r"""A general surface :math:`\sigma = \phi(\tilde q, \tilde\eta)` with its Jacobians.

    Args:
        phi: ``phi(q_err, eta_err) -> sigma (n,)`` with ``phi(0, 0) = 0``.
        jacobian_q: ``(q_err, eta_err) -> dphi/dq~ (n, n)``.
        jacobian_eta: ``(q_err, eta_err) -> dphi/deta~ (n, n)``.
        n: Number of components.

    Raises:
        ParameterError: ``phi(0, 0) != 0``.
        SurfaceError: (at evaluation) a Jacobian is singular or not finite.
    """

    def __init__(
        self,
        phi: Callable[[np.ndarray, np.ndarray], np.ndarray],
        jacobian_q: Callable[[np.ndarray, np.ndarray], np.ndarray],
        jacobian_eta: Callable[[np.ndarray, np.ndarray], np.ndarray],
        n: int,
    ) -> None:
        self.phi, self.jacobian_q, self.jacobian_eta, self.n = phi, jacobian_q, jacobian_eta, int(n)
        zero = np.zeros(self.n)
        at_origin = np.asarray(phi(zero, zero), dtype=float)
        if at_origin.shape != (self.n,):
            raise DimensionError("phi(0, 0)", (self.n,), at_origin.shape)
        if np.linalg.norm(at_origin) > 1e-12:
            raise ParameterError(f"a sliding surface needs phi(0, 0) = 0, got {at_origin.tolist()}")

    def evaluate(self, q_err: np.ndarray, eta_err: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        sigma = np.ascontiguousarray(self.phi(q_err, eta_err), dtype=float)
        jac_q = np.ascontiguousarray(self.jacobian_q(q_err, eta_err), dtype=float)
        jac_eta = np.ascontiguousarray(self.jacobian_eta(q_err, eta_err), dtype=float)
        n = self.n
        if sigma.shape != (n,):
            raise DimensionError("phi(q_err, eta_err)", (n,), sigma.shape)
        for name, jac in (("dphi/dq~", jac_q), ("dphi/deta~", jac_eta)):
            if jac.shape != (n, n):
                raise DimensionError(name, (n, n), jac.shape)
            if not np.all(np.isfinite(jac)):
                raise NonFiniteError(name, np.flatnonzero(~np.isfinite(jac)))
            cond = np.linalg.cond(jac)
            if not cond < _SINGULAR_COND:
                raise SurfaceError(
                    f"{name} is singular at q~ = {np.round(q_err, 6).tolist()}, "
                    f"eta~ = {np.round(eta_err, 6).tolist()} (cond {cond:.3e}); the paper needs "
                    "both Jacobians of phi nonsingular (Lemma lem_genKPES)"
                )
        return sigma, jac_q, jac_eta

    def __repr__(self) -> str:
        return f"NonlinearSurface(phi={getattr(self.phi, '__name__', self.phi)!r}, n={self.n})"
