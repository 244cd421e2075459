"""JSON-ready numbers: what every result's ``as_dict`` writes (non-finite values as null)."""

from __future__ import annotations

import math

import numpy as np


def finite_or_none(x: float) -> float | None:
    """``float(x)``, or None for nan and inf (JSON has no such numbers)."""
    return float(x) if math.isfinite(x) else None


def jsonable(x: object) -> object:
    """Arrays to nested lists, numpy scalars to Python numbers, non-finite floats to None."""
    if isinstance(x, np.ndarray):
        return [jsonable(float(v)) for v in x.ravel()] if x.ndim <= 1 else [jsonable(r) for r in x]
    if isinstance(x, (float, np.floating)):
        return finite_or_none(float(x))
    if isinstance(x, np.integer):
        return int(x)
    return x
