"""What :func:`~pbsmc_robot.feasibility.search.search_gains` asks of the gains: the objective, the step bound, a margin.

:class:`GainGoal` is a frozen value (keyword-only, checked at construction); its defaults are the
library's policy (:data:`~pbsmc_robot.feasibility.search.DEFAULT_POLICY`): the margin per unit of
the fastest rate, the fastest mode at 5 % of the control rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.feasibility.cutting_plane import OBJECTIVES


@dataclass(frozen=True, kw_only=True)
class GainGoal:
    r"""The criteria of a gain search (docs/feasibility.md).

    Attributes:
        objective: ``"rate"`` (margin per unit of the fastest rate, which balances the slowest and
            fastest modes) or ``"norm"`` (margin per unit :math:`\|K\|_2`, which on arms with a wide
            inertia spread leaves heavy joints slow); :data:`~pbsmc_robot.feasibility.cutting_plane.OBJECTIVES`.
        step_ratio: Bound on :attr:`~pbsmc_robot.feasibility.search_result.GainSearchResult.fastest_mode_ratio`, the
            fastest mode :math:`\max_q \max(\lambda_{\max}(\tilde\Lambda(q)), \rho(K T(q)))` (1/s) times
            the control period; without ``required_margin`` K is scaled so that this ratio equals it.
        required_margin: A margin :math:`\varepsilon` (1/s) to meet with the least gain; None: none.

    Raises:
        ParameterError: An unknown objective, a ratio or margin that is not a positive, finite number.
    """

    objective: str = "rate"
    step_ratio: float = 0.05
    required_margin: float | None = None

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ParameterError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        if not (self.step_ratio > 0 and math.isfinite(self.step_ratio)):
            raise ParameterError(f"step_ratio must be a positive number, got {self.step_ratio!r}")
        margin = self.required_margin
        if margin is not None and not (margin > 0 and math.isfinite(margin)):
            raise ParameterError(f"required_margin must be a positive number of 1/s, got {margin!r}")
