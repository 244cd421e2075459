r"""The outcome of :func:`~pbsmc_robot.feasibility.search.search_gains`: :class:`GainSearchResult`.

Beside the gains and their backing check it keeps a :class:`FactorCandidate` for every factor
searched.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pbsmc_robot._json import finite_or_none
from pbsmc_robot.feasibility.budget import SearchBudget
from pbsmc_robot.feasibility.gains_text import format_gains
from pbsmc_robot.feasibility.modes import SurfaceModes
from pbsmc_robot.feasibility.result import FeasibilityResult


@dataclass(frozen=True)
class FactorCandidate:
    r"""The best gain direction found for one factor, as the independent check measured it.

    Attributes:
        factor: ``"cholesky"`` or ``"symmetric"``.
        K: Gain direction ``(nv, nv)`` (normalised as the objective says).
        feasible: The independent check found :math:`\tilde\Lambda \succ 0` everywhere it looked.
        normalized_margin: :math:`\varepsilon/\|K\|_2` from the independent check, 1/(s kg^1/2 m).
        margin_per_rate: :math:`\varepsilon` / fastest mode (dimensionless).
        sampled_value: The search's own worst sampled objective (its sample set).
        upper_bound: LP upper bound of the sampled optimum (inf if none; the closed form's own value).
        method: How the direction was found.
        time_s: Time spent on this factor, s.
    """

    factor: str
    K: np.ndarray
    feasible: bool
    normalized_margin: float
    margin_per_rate: float
    sampled_value: float
    upper_bound: float
    method: str
    time_s: float


@dataclass(frozen=True)
class GainSearchResult:
    r"""Gains found by :func:`~pbsmc_robot.feasibility.search.search_gains` and the check that backs them.

    Attributes:
        K: The surface gain ``(nv, nv)`` of :math:`\sigma = K\tilde q + \tilde\eta`.
        factor: The momentum factor it is meant for.
        structure: ``"scalar"``, ``"diagonal"``, ``"lower"`` or ``"full"``.
        objective: ``"norm"`` or ``"rate"``.
        feasibility: :func:`~pbsmc_robot.feasibility.check.check_surface` of K on an independent sample set: the claim.
        normalized_margin: :math:`\varepsilon/\|K\|_2`.
        margin_per_rate: :math:`\varepsilon` / :attr:`fastest_mode`.
        fastest_mode: About the law's fastest rate,
            :math:`\max_q \max(\lambda_{\max}(\tilde\Lambda), \rho(K T))`, 1/s.
        control_rate: Sampling rate of the controller, Hz.
        step_ratio: Largest acceptable :attr:`fastest_mode_ratio`.
        fastest_mode_ratio: :attr:`fastest_mode` times the control period.
        too_fast: True if :attr:`fastest_mode_ratio` exceeds :attr:`step_ratio`.
        verdict: One line on feasibility and speed.
        factor_reason: Why this factor (chosen by the search or by the caller).
        method: How K was found and how its margin was established.
        candidates: What each factor searched gave.
        time_s: Wall time, s.
        modes: The surface modes of K (:class:`~pbsmc_robot.feasibility.modes.SurfaceModes`):
            slowest and fastest, time constants, the joint each mostly moves, whether one is slow.
        stopped_by_time_limit: The optional time limit stopped part of the search (the result
            then depends on the machine's speed).
        budget: The budget the search ran with (:class:`~pbsmc_robot.feasibility.budget.SearchBudget`:
            its samples, the backing check's, the exchange rounds, the seed, the time limit); the
            backing check's own is :attr:`FeasibilityResult.budget` of :attr:`feasibility`.
    """

    K: np.ndarray
    factor: str
    structure: str
    objective: str
    feasibility: FeasibilityResult = field(repr=False)
    normalized_margin: float
    margin_per_rate: float
    fastest_mode: float
    control_rate: float
    step_ratio: float
    fastest_mode_ratio: float
    too_fast: bool
    verdict: str
    factor_reason: str
    method: str
    candidates: tuple[FactorCandidate, ...] = field(repr=False)
    time_s: float
    modes: SurfaceModes | None = None
    stopped_by_time_limit: bool = False
    budget: SearchBudget | None = None

    @property
    def feasible(self) -> bool:
        """The backing check's verdict."""
        return self.feasibility.feasible

    @property
    def margin(self) -> float:
        r""":math:`\varepsilon` of K, 1/s (the backing check's)."""
        return self.feasibility.margin

    @property
    def gains_text(self) -> str:
        """K in the command-line form (:func:`~pbsmc_robot.feasibility.gains_text.format_gains`)."""
        return format_gains(self.K)

    def verify(self) -> float:
        """Recompute the worst eigenvalue at the backing check's worst pose (:meth:`FeasibilityResult.verify`)."""
        return self.feasibility.verify()

    def summary(self, verbose: bool = False) -> str:
        r"""A few plain lines for people; ``verbose`` adds how K was found (LPs, Sobol states, candidates).

        Always: the gains as a command-line argument, the verdict, why this factor, the surface
        modes (slowest and fastest, and a warning when one is slow), then the backing check's
        margin, worst pose and certificate in words (:meth:`FeasibilityResult.summary`). The
        check's fastest mode is called the *speed bound* here: it is
        :math:`\max(\lambda_{\max}(\tilde\Lambda), \rho(K T))`, the quantity the search scales to
        ``step_ratio`` times the control rate, and it bounds the fastest surface mode (the
        eigenvalues of :math:`T K` are those of :math:`K T`).
        """
        lines = [
            f"gains ({self.structure}, {self.factor} factor): --gains '{self.gains_text}' --factor {self.factor}",
            f"verdict: {self.verdict}",
            f"factor: {self.factor_reason}",
        ]
        if self.modes is not None:
            lines.append(self.modes.summary())
        if verbose:
            lines += [
                f"normalised margin eps/||K||_2 = {self.normalized_margin:.6g}; "
                f"eps / speed bound = {self.margin_per_rate:.4g}",
                f"method: {self.method}",
            ]
            for c in self.candidates:
                lines.append(
                    f"  candidate {c.factor}: eps/||K|| = {c.normalized_margin:.6g}, "
                    f"eps/speed bound = {c.margin_per_rate:.4g}, "
                    f"{'feasible' if c.feasible else 'INFEASIBLE'} ({c.time_s:.1f} s; {c.method})"
                )
            lines.append(f"search time {self.time_s:.1f} s")
        lines.append("check of these gains on states the search did not use:")
        for line in self.feasibility.summary(verbose, headline=False).splitlines():
            # The check's "fastest mode" is the verdict's speed bound, not the fastest surface mode above.
            if line.startswith("fastest mode ~"):
                line = "speed bound max(lambda_max(Lambda~), rho(K T))" + line.removeprefix("fastest mode")
            lines.append("  " + line)
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "gains": self.K.tolist(),
            "gains_text": self.gains_text,
            "factor": self.factor,
            "structure": self.structure,
            "objective": self.objective,
            "feasible": bool(self.feasible),
            "margin": finite_or_none(self.margin),
            "normalized_margin": finite_or_none(self.normalized_margin),
            "margin_per_rate": finite_or_none(self.margin_per_rate),
            "fastest_mode": finite_or_none(self.fastest_mode),
            "control_rate": self.control_rate,
            "step_ratio": self.step_ratio,
            "fastest_mode_ratio": finite_or_none(self.fastest_mode_ratio),
            "too_fast": bool(self.too_fast),
            "verdict": self.verdict,
            "factor_reason": self.factor_reason,
            "method": self.method,
            "time_s": self.time_s,
            "candidates": [
                {
                    "factor": c.factor,
                    "gains": c.K.tolist(),
                    "feasible": c.feasible,
                    "normalized_margin": finite_or_none(c.normalized_margin),
                    "margin_per_rate": finite_or_none(c.margin_per_rate),
                    "sampled_value": finite_or_none(c.sampled_value),
                    "upper_bound": finite_or_none(c.upper_bound),
                    "method": c.method,
                    "time_s": c.time_s,
                }
                for c in self.candidates
            ],
            "feasibility": self.feasibility.as_dict(),
            "modes": None if self.modes is None else self.modes.as_dict(),
            "stopped_by_time_limit": self.stopped_by_time_limit,
        }
