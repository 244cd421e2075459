"""The budgets of the feasibility tools: how much :func:`check_surface` and :func:`search_gains` may spend.

A budget is a frozen value (keyword-only, checked at construction, with the library's defaults):
:class:`CheckBudget` for :func:`~pbsmc_robot.feasibility.check.check_surface` (Sobol samples, local
minimisations, the certificate's boxes and tolerance, an optional time limit, the seed) and
:class:`SearchBudget` for :func:`~pbsmc_robot.feasibility.search.search_gains` (its samples, the
backing check's, the exchange rounds, an optional time limit, the seed). Without a time limit a
result depends only on the inputs and the budget: the same on a loaded machine as on an idle one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pbsmc_robot.exceptions import ParameterError


def _count(name: str, value: object, minimum: int) -> None:
    """Refuse ``value`` unless it is an integer ``>= minimum``."""
    if not (isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= minimum):
        kind = "a positive integer" if minimum >= 1 else "a non-negative integer"
        raise ParameterError(f"{name} must be {kind}, got {value!r}")


def _time_budget(value: float | None) -> None:
    """Refuse a time limit that is not a positive, finite number of seconds (None: no limit)."""
    if value is not None and not (value > 0 and math.isfinite(value)):
        raise ParameterError(f"time_budget must be a positive number of seconds or None, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class CheckBudget:
    """What one :func:`~pbsmc_robot.feasibility.check.check_surface` may spend (module docstring).

    Attributes:
        n_samples: Sobol samples (rounded up to a power of two).
        n_refine: Local minimisations, started from low samples spread over the region
            (:func:`~pbsmc_robot.feasibility.evaluation.spread_worst`).
        seed: Seed of the Sobol scrambling (different seeds give independent sample sets).
        time_budget: Optional time limit for the certificate, s (sampling and refinement always
            complete, about 15 us per state); a certificate stopped by it says so in its detail.
        max_boxes: Box budget of the certificate's branch and bound (>= 1).
        certificate_rtol: The branch and bound stops when its bound is within this fraction of
            the sampled minimum (> 0).

    Raises:
        ParameterError: A count that is not an integer in range, a time limit or tolerance that
            is not a positive, finite number.
    """

    n_samples: int = 8192
    n_refine: int = 16
    seed: int = 0
    time_budget: float | None = None
    max_boxes: int = 50000
    certificate_rtol: float = 1e-2

    def __post_init__(self) -> None:
        _count("n_samples", self.n_samples, 1)
        _count("n_refine", self.n_refine, 0)
        _time_budget(self.time_budget)
        _count("max_boxes", self.max_boxes, 1)
        if not (self.certificate_rtol > 0 and math.isfinite(self.certificate_rtol)):
            raise ParameterError(f"certificate_rtol must be a positive number, got {self.certificate_rtol!r}")


@dataclass(frozen=True, kw_only=True)
class SearchBudget:
    """What one :func:`~pbsmc_robot.feasibility.search.search_gains` may spend (module docstring).

    Attributes:
        n_samples: Sobol states of the search.
        n_check: Sobol states of the independent backing check.
        seed: Seed of the search's samples; the backing check uses ``seed + 1``.
        exchange_rounds: Rounds of local minimisation added to the samples.
        time_budget: Optional time limit, s. Without it the result depends only on the arm, the
            options, ``seed`` and the sample budgets. A search that the limit stops says so in its
            verdict.

    Raises:
        ParameterError: A count that is not an integer in range, a time limit that is not a
            positive, finite number of seconds.
    """

    n_samples: int = 4096
    n_check: int = 32768
    seed: int = 0
    exchange_rounds: int = 5
    time_budget: float | None = None

    def __post_init__(self) -> None:
        _count("n_samples", self.n_samples, 1)
        _count("n_check", self.n_check, 1)
        _count("exchange_rounds", self.exchange_rounds, 0)
        _time_budget(self.time_budget)
