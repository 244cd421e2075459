r"""The candidate laws of ``pbsmc tune``: a grid over r, k, h', alpha, a bandwidth scale of K and K_O.

A :class:`Candidate` is one implicit PBSMC law: the potential :math:`U = k\|\sigma\|_s^r`
(``NormPotential(k, r, s)``), the implicit reaching step's horizon :math:`h' = n h` (``n`` =
:attr:`Candidate.horizon_periods`, h the control period), the one-sample disturbance estimate's
gain :math:`\alpha`, and the surface gain :math:`K = b K_0`, with :math:`K_0` the library's default
gain (:func:`pbsmc_apps.studies.defaults.default_gains`) and ``b`` = :attr:`Candidate.bandwidth_scale`.
Since :math:`\tilde\Lambda = K T + T^T K^T` is linear in K, ``b K_0`` keeps :math:`K_0`'s
feasibility with the margin times ``b``; its surface modes are ``b`` times as fast. With
:attr:`Candidate.momentum_observer` :math:`K_O` (1/s) the law also runs the generalized-momentum
observer and carries its residual in its model (``PBSMCController(residual_gain=K_O)``,
docs/math.md, "The momentum observer as the estimate"); None (the default grid's only value) runs
without it.

:class:`CandidateGrid` is the Cartesian product; :meth:`CandidateGrid.candidates` lists it in
a fixed order (r, then k, h'/h, alpha, b, K_O, each in the order given), the order ties are broken
in. The default grid (:data:`DEFAULT_GRID`, 48 candidates) was sized to run with 8 samples on
the planar arm in under 5 minutes on 2 cores (docs/tuning.md, Timing).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.exceptions import ParameterError

DEFAULT_EXPONENTS = (1.0, 1.3)
"""r of the default grid: the sliding mode (r = 1) and the smoother finite-time law."""
DEFAULT_POTENTIAL_GAINS = (1.0, 10.0)
"""k of the default grid: the paper's planar arm needs about 1, a 7-DoF arm with a 3 kg payload about 10."""
DEFAULT_HORIZON_PERIODS = (1.0, 10.0, 50.0)
"""h'/h of the default grid: the library's default (h' = h) and two longer horizons, which pass less noise."""
DEFAULT_DISTURBANCE_GAINS = (0.3, 0.01)
"""alpha of the default grid: the library's default and a slow estimate, which passes less noise."""
DEFAULT_BANDWIDTH_SCALES = (0.5, 1.0)
"""b of the default grid: K_0 and a surface half as fast."""
DEFAULT_MOMENTUM_OBSERVERS: tuple[float | None, ...] = (None,)
"""K_O of the default grid: none (the one-sample estimate alone)."""
DEFAULT_NORM = 2.0
"""s of every candidate: the Euclidean norm (``NormPotential(k, r, 2)``)."""


def _check(values: Sequence[float], name: str, low: float, high: float, low_open: bool, high_open: bool) -> tuple:
    if not values:
        raise ParameterError(f"the grid needs at least one {name}")
    out = []
    for value in values:
        x = float(value)
        above = x > low if low_open else x >= low
        below = x < high if high_open else x <= high
        if not (math.isfinite(x) and above and below):
            left, right = "(" if low_open else "[", ")" if high_open else "]"
            raise ParameterError(f"{name} must lie in {left}{low:g}, {high:g}{right}, got {value!r}")
        out.append(x)
    if len(set(out)) != len(out):
        raise ParameterError(f"{name} values repeat: {list(values)}")
    return tuple(out)


@dataclass(frozen=True)
class Candidate:
    r"""One implicit PBSMC law of the grid (module docstring for the meaning of each number).

    Attributes:
        r: Exponent of the potential, ``1 <= r < 2``.
        k: Gain of the potential, :math:`U = k\|\sigma\|_s^r` (N m s-like units of sigma; > 0).
        horizon_periods: :math:`h'/h`, the implicit step's horizon in control periods (> 0).
        disturbance_gain: :math:`\alpha \in [0, 1]` of the one-sample disturbance estimate.
        bandwidth_scale: ``b`` > 0, the factor on the default surface gain: :math:`K = b K_0`.
        s: Norm of the potential (default 2).
        momentum_observer: :math:`K_O` (1/s) of the law's generalized-momentum observer, or None (none).
    """

    r: float
    k: float
    horizon_periods: float
    disturbance_gain: float
    bandwidth_scale: float
    s: float = DEFAULT_NORM
    momentum_observer: float | None = None

    @property
    def label(self) -> str:
        """A short label, e.g. ``r=1.3 k=3 h'=10h alpha=0.01 b=0.5`` (and `` K_O=50`` with the observer)."""
        observer = "" if self.momentum_observer is None else f" K_O={self.momentum_observer:g}"
        return (
            f"r={self.r:g} k={self.k:g} h'={self.horizon_periods:g}h alpha={self.disturbance_gain:g} "
            f"b={self.bandwidth_scale:g}{observer}"
        )

    def step(self, control_period: float) -> ImplicitStep:
        """The candidate's implicit step at the control period ``control_period`` (s)."""
        return ImplicitStep.in_periods(control_period, self.horizon_periods, self.disturbance_gain)

    def horizon(self, control_period: float) -> float:
        r""":math:`h' = (h'/h)\,h`, s, for the control period ``control_period`` (s)."""
        return self.step(control_period).horizon

    def params(self, control_period: float) -> dict[str, float | None]:
        """The numbers of the law by name (``horizon`` in s at ``control_period`` s), JSON-ready.

        ``momentum_observer`` (K_O, 1/s) appears only when the candidate has one, so a grid without
        it writes the records of before.
        """
        observer = {} if self.momentum_observer is None else {"momentum_observer": self.momentum_observer}
        return {
            "r": self.r,
            "s": self.s,
            "k": self.k,
            "horizon_periods": self.horizon_periods,
            "horizon": self.horizon(control_period),
            "disturbance_gain": self.disturbance_gain,
            "bandwidth_scale": self.bandwidth_scale,
            **observer,
        }


@dataclass(frozen=True)
class CandidateGrid:
    """The Cartesian product of the law's parameters (each tuple in the order its values were given).

    Raises:
        ParameterError: An empty axis, a repeated value or a value out of range
            (r in [1, 2), k > 0, h'/h > 0, alpha in [0, 1], b > 0, K_O > 0 or None).
    """

    exponents: tuple[float, ...] = DEFAULT_EXPONENTS
    potential_gains: tuple[float, ...] = DEFAULT_POTENTIAL_GAINS
    horizon_periods: tuple[float, ...] = DEFAULT_HORIZON_PERIODS
    disturbance_gains: tuple[float, ...] = DEFAULT_DISTURBANCE_GAINS
    bandwidth_scales: tuple[float, ...] = DEFAULT_BANDWIDTH_SCALES
    s: float = field(default=DEFAULT_NORM)
    momentum_observers: tuple[float | None, ...] = DEFAULT_MOMENTUM_OBSERVERS

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "exponents", _check(self.exponents, "r", 1.0, 2.0, False, True))
        set_(self, "potential_gains", _check(self.potential_gains, "k", 0.0, math.inf, True, True))
        set_(self, "horizon_periods", _check(self.horizon_periods, "h'/h", 0.0, math.inf, True, True))
        set_(self, "disturbance_gains", _check(self.disturbance_gains, "alpha", 0.0, 1.0, False, False))
        set_(self, "bandwidth_scales", _check(self.bandwidth_scales, "bandwidth scale", 0.0, math.inf, True, True))
        gains = [x for x in self.momentum_observers if x is not None]
        checked = _check(gains, "K_O", 0.0, math.inf, True, True) if gains else ()
        if not self.momentum_observers or len(gains) != len(checked) or self.momentum_observers.count(None) > 1:
            raise ParameterError(f"K_O values must be positive and not repeat, got {list(self.momentum_observers)}")
        set_(self, "momentum_observers", tuple(None if x is None else float(x) for x in self.momentum_observers))
        if not (self.s >= 1.0 and math.isfinite(self.s)):
            raise ParameterError(f"s must be a finite number >= 1, got {self.s!r}")

    def __len__(self) -> int:
        return (
            len(self.exponents)
            * len(self.potential_gains)
            * len(self.horizon_periods)
            * len(self.disturbance_gains)
            * len(self.bandwidth_scales)
            * len(self.momentum_observers)
        )

    def candidates(self) -> list[Candidate]:
        """Every candidate, r-major (then k, h'/h, alpha, b, K_O): the order of the ties and of the JSON."""
        axes = (self.exponents, self.potential_gains, self.horizon_periods, self.disturbance_gains,
                self.bandwidth_scales, self.momentum_observers)  # fmt: skip
        return [Candidate(r, k, n, a, b, self.s, ko) for r, k, n, a, b, ko in itertools.product(*axes)]

    def as_dict(self) -> dict[str, list[float] | list[float | None] | float]:
        """The axes by name, JSON-ready (``momentum_observer`` only when the grid has an observer)."""
        observers = self.momentum_observers
        extra = {} if observers == DEFAULT_MOMENTUM_OBSERVERS else {"momentum_observer": list(observers)}
        return {
            "r": list(self.exponents),
            "k": list(self.potential_gains),
            "horizon_periods": list(self.horizon_periods),
            "disturbance_gain": list(self.disturbance_gains),
            "bandwidth_scale": list(self.bandwidth_scales),
            "s": self.s,
            **extra,
        }


DEFAULT_GRID = CandidateGrid()
"""The grid of ``pbsmc tune`` without grid options: 2 x 2 x 3 x 2 x 2 = 48 candidates."""
