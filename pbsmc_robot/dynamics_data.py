"""One owner's Pinocchio buffers: :class:`DynamicsData` fills M, its factorization, C and g in place.

Pinocchio's algorithms write into a ``pin.Data``; :class:`DynamicsData` owns one and hands out
read-only views of its buffers (:class:`DynamicsTerms`), filled by one call per control step.
:class:`~pbsmc_robot.model.RobotModel` owns one for its own use and makes one per controller
(:meth:`~pbsmc_robot.model.RobotModel.dynamics_data`).

Units: SI; ``q`` ``(nq,)``, ``v`` and ``p`` ``(nv,)``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import SingularInertiaError

_crba = pin.crba
_decompose = pin.cholesky.decompose
_solve = pin.cholesky.solve
_coriolis = pin.computeCoriolisMatrix
_gravity = pin.computeGeneralizedGravity


class DynamicsTerms(NamedTuple):
    """Read-only views of Pinocchio's buffers after :meth:`~pbsmc_robot.model.RobotModel.update_terms`.

    Views, not copies: the next update overwrites them. M has its upper triangle filled (CRBA).
    """

    M: np.ndarray
    """Inertia :math:`M(q)`, ``(nv, nv)``, upper triangle."""
    U: np.ndarray
    """Unit upper-triangular U of :math:`M = U D U^T`, ``(nv, nv)``."""
    D: np.ndarray
    """Pivots of that factorization, ``(nv,)``."""
    C: np.ndarray
    r"""Coriolis matrix :math:`C(q, v)`, ``(nv, nv)``, with :math:`\dot M = C + C^\top`."""
    g: np.ndarray
    """Generalized gravity :math:`g(q)`, ``(nv,)``."""


def _read_only(x: np.ndarray) -> np.ndarray:
    view = x.view()
    view.flags.writeable = False
    return view


class DynamicsData:
    """One owner's ``pin.Data`` and the read-only views of its M, U, D, C, g (:class:`DynamicsTerms`).

    Pinocchio's algorithms write into a ``pin.Data``, so two threads that share one race.
    Every controller owns one of these (:meth:`~pbsmc_robot.model.RobotModel.dynamics_data`); the
    ``pin.Model`` itself is only read, so it can stay shared.

    Attributes:
        data: The ``pin.Data`` this object owns.
        terms: Read-only views of its M, U, D, C, g (filled by :meth:`update`).
    """

    __slots__ = ("data", "model", "name", "terms")

    def __init__(self, model: pin.Model, name: str) -> None:
        self.model = model
        self.name = name
        self.data = model.createData()
        # Views on the Pinocchio buffers: their storage is allocated once by createData,
        # so the views stay valid and save an attribute access per call.
        data = self.data
        self.terms = DynamicsTerms(*(_read_only(x) for x in (data.M, data.U, data.D, data.C, data.g)))

    def update(self, q: np.ndarray, x: np.ndarray, velocity_given: bool = False) -> DynamicsTerms:
        """Fill M, U D U^T, C(q, v) and g(q) for one control step; return :attr:`terms`.

        Args:
            q: Configuration ``(nq,)``.
            x: Momentum p, or velocity v when ``velocity_given``, ``(nv,)``.
            velocity_given: See ``x``; otherwise v = M^-1 p from the factorization.

        No input checks: callers validate shapes (this is the 1 kHz path).
        """
        model, data = self.model, self.data
        _crba(model, data, q)
        _decompose(model, data)
        _coriolis(model, data, q, x if velocity_given else _solve(model, data, x))
        _gravity(model, data, q)
        return self.terms

    def update_inertia(self, q: np.ndarray) -> DynamicsTerms:
        """Fill M and its U D U^T factorization only (C and g keep their values); return :attr:`terms`."""
        _crba(self.model, self.data, q)
        _decompose(self.model, self.data)
        return self.terms

    def singular_inertia_error(self) -> SingularInertiaError:
        """The error for an M(q) found not positive definite at the last update (its smallest pivot)."""
        pivots = np.asarray(self.terms.D, dtype=float)
        return SingularInertiaError(
            f"M(q) of {self.name!r} is singular or not positive definite "
            f"(smallest U D U^T pivot {pivots.min():.3e}); a chain of zero-mass links?",
            float(pivots.min()),
        )
