"""Argument coercion shared by the package: finite vectors and square matrices of a given size; their short text."""

from __future__ import annotations

from typing import Any

import numpy as np

from pbsmc_robot.exceptions import DimensionError, NonFiniteError


def as_vector(x: Any, name: str, size: int) -> np.ndarray:
    """Coerce ``x`` to a finite float vector of shape ``(size,)``.

    Raises:
        DimensionError: If the shape is not ``(size,)``.
        NonFiniteError: If an entry is NaN or infinite.
    """
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise DimensionError(name, (size,), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr)))
    return arr


def as_square_matrix(x: Any, name: str, size: int) -> np.ndarray:
    """Coerce a scalar (times I), a vector (the diagonal) or a matrix to a finite ``(size, size)`` array.

    Raises:
        DimensionError: If a vector is not ``(size,)`` or a matrix not ``(size, size)``.
        NonFiniteError: If an entry is NaN or infinite.
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(size)
    elif arr.ndim == 1:
        arr = np.diag(as_vector(arr, name, size))
    if arr.shape != (size, size):
        raise DimensionError(name, (size, size), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr.ravel())))
    return np.ascontiguousarray(arr)


def one_or_each(values: Any) -> float | list[float]:
    """A per-joint value as one number when every joint shares it, else the list (for reprs)."""
    arr = np.asarray(values, dtype=float).ravel()
    return arr.tolist() if arr.size > 1 and np.ptp(arr) else float(arr[0])
