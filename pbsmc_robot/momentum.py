r"""Momentum transform: the factor T(q), its rate and the damping D(q, eta), compiled.

The kernels live in :mod:`pbsmc_robot.kernels.momentum` (the maths is its docstring) and the
eigendecomposition in :mod:`pbsmc_robot.kernels.eigen`; this module keeps their names where
:class:`pbsmc_robot.transform.MomentumTransform` and the tests import them.
"""

from __future__ import annotations

from pbsmc_robot.kernels.eigen import jacobi_eigen, symmetric_eigen
from pbsmc_robot.kernels.momentum import (
    CHOLESKY,
    MOMENTUM,
    SYMMETRIC,
    MomentumWorkspace,
    allocate,
    d_apply,
    d_matrix,
    factor,
    momentum_state,
    rate_data,
    z_apply,
    z_matrix,
)
from pbsmc_robot.kernels.status import (
    STATUS_LAMBDA_NOT_PD,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_PROX_INEXACT,
    STATUS_SINGULAR,
)

views = MOMENTUM.views_py
"""The :data:`MomentumWorkspace` of storage from :func:`allocate`, built in Python."""

__all__ = [
    "CHOLESKY",
    "MOMENTUM",
    "STATUS_LAMBDA_NOT_PD",
    "STATUS_NONFINITE",
    "STATUS_OK",
    "STATUS_PROX_INEXACT",
    "STATUS_SINGULAR",
    "SYMMETRIC",
    "MomentumWorkspace",
    "allocate",
    "d_apply",
    "d_matrix",
    "factor",
    "jacobi_eigen",
    "momentum_state",
    "rate_data",
    "symmetric_eigen",
    "views",
    "z_apply",
    "z_matrix",
]
