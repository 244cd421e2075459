r"""How the PBSMC law is sampled: one value that owns the control period and the implicit step.

A controller called every h seconds holds its torque for h (a zero-order hold). The paper's
law sampled as printed, :class:`ExplicitStep`, evaluates :math:`\nabla U(\sigma_k)` and chatters
at the sampling rate for every :math:`1 \le r < 2`. The implicit law, :class:`ImplicitStep`,
replaces it by the g of a proximal (backward Euler) step over the horizon :math:`h'`,
:math:`x = w - h'\tilde\Lambda g`, :math:`g \in \partial U(x)`, with a one-sample disturbance
estimate of gain alpha in w (docs/math.md, "The implicit reaching step").

These values are validated once, here, and travel unchanged from the command line and the
studies to the controller and into the compiled kernels' configuration record:
``period`` is always h (s), ``horizon`` always :math:`h'` (s).

Example:
    >>> step = ImplicitStep(period=1e-3, horizon=5e-3, disturbance_gain=0.05)
    >>> step.horizon_periods
    5.0
    >>> ImplicitStep.in_periods(1e-3, horizon_periods=5.0) == ImplicitStep(1e-3, 5e-3)
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from pbsmc_robot.exceptions import ParameterError

DEFAULT_PERIOD = 1e-3
"""Default control period h, s (1 kHz, the rate of the torque interfaces of Franka and KUKA arms)."""

DEFAULT_DISTURBANCE_GAIN = 0.3
"""Default alpha of the implicit law's one-sample disturbance estimate (docs/math.md: chosen by
measurement; 0.2 to 0.5 give the same tracking on the arms measured)."""


def positive_seconds(name: str, value: object) -> float:
    """``value`` as a positive, finite number of seconds.

    Raises:
        ParameterError: Anything else (zero, negative, nan, inf, not a number).
    """
    try:
        seconds = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number of seconds, got {value!r}") from None
    if not (seconds > 0.0 and math.isfinite(seconds)):
        raise ParameterError(f"{name} must be a positive number of seconds, got {seconds!r}")
    return seconds


@dataclass(frozen=True)
class ExplicitStep:
    r"""The paper's law sampled as printed: :math:`\nabla U(\sigma_k)`, held for one period.

    Attributes:
        period: Control period h, s (> 0).
    """

    period: float = DEFAULT_PERIOD
    name: ClassVar[str] = "explicit"

    def __post_init__(self) -> None:
        object.__setattr__(self, "period", positive_seconds("period", self.period))

    @property
    def rate(self) -> float:
        """Control rate 1/h, Hz."""
        return 1.0 / self.period

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: ``discretization`` and ``period`` (s)."""
        return {"discretization": self.name, "period": self.period}


@dataclass(frozen=True)
class ImplicitStep:
    r"""The implicit reaching step: period h, horizon :math:`h'` and the estimate gain alpha.

    Attributes:
        period: Control period h, s (> 0): the interval the torque is held and over which the
            disturbance estimate advances.
        horizon: Prediction horizon :math:`h'` of the proximal step, s (> 0; ``None`` on
            construction means one period). Larger values pass less measurement noise into the
            torque and reject disturbances more slowly.
        disturbance_gain: alpha in [0, 1] of the one-sample disturbance estimate (0: off).

    Raises:
        ParameterError: A period or horizon that is not a positive number of seconds, or a gain
            outside [0, 1].
    """

    period: float = DEFAULT_PERIOD
    horizon: float = field(default=None)  # type: ignore[assignment]  # None -> period
    disturbance_gain: float = DEFAULT_DISTURBANCE_GAIN
    name: ClassVar[str] = "implicit"

    def __post_init__(self) -> None:
        period = positive_seconds("period", self.period)
        horizon = period if self.horizon is None else positive_seconds("horizon", self.horizon)
        try:
            gain = float(self.disturbance_gain)
        except (TypeError, ValueError):
            gain = math.nan
        if not (0.0 <= gain <= 1.0):
            raise ParameterError(f"disturbance_gain must be in [0, 1], got {self.disturbance_gain!r}")
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "horizon", horizon)
        object.__setattr__(self, "disturbance_gain", gain)

    @classmethod
    def in_periods(
        cls, period: float, horizon_periods: float = 1.0, disturbance_gain: float = DEFAULT_DISTURBANCE_GAIN
    ) -> ImplicitStep:
        r"""The step with :math:`h' = n h` (``horizon_periods`` = n > 0)."""
        n = float(horizon_periods)
        if not (n > 0.0 and math.isfinite(n)):
            raise ParameterError(f"horizon_periods (h'/h) must be a positive number, got {horizon_periods!r}")
        return cls(period, n * positive_seconds("period", period), disturbance_gain)

    @property
    def horizon_periods(self) -> float:
        """The horizon in control periods, :math:`h'/h`."""
        return self.horizon / self.period

    @property
    def rate(self) -> float:
        """Control rate 1/h, Hz."""
        return 1.0 / self.period

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: ``discretization``, ``period`` (s), ``horizon`` (s), ``disturbance_gain``."""
        return {"discretization": self.name, "period": self.period, "horizon": self.horizon,
                "disturbance_gain": self.disturbance_gain}  # fmt: skip


Discretization = ExplicitStep | ImplicitStep
"""How a PBSMC controller is sampled."""

DEFAULT_DISCRETIZATION = ImplicitStep(DEFAULT_PERIOD)
"""The default law of the library and of every ``pbsmc`` command: the implicit step at 1 kHz, h' = h."""


def as_discretization(value: object) -> Discretization:
    """Check that ``value`` is an :class:`ExplicitStep` or :class:`ImplicitStep`.

    Raises:
        ParameterError: Anything else, with the spelling to use (strings included).
    """
    if isinstance(value, (ExplicitStep, ImplicitStep)):
        return value
    if isinstance(value, str) and value in ("explicit", "implicit"):
        cls = "ExplicitStep" if value == "explicit" else "ImplicitStep"
        raise ParameterError(
            f"discretization={value!r}: pass the step as a value, discretization={cls}(period=...), "
            f"from pbsmc_robot (it holds the period{'' if value == 'explicit' else ', horizon and disturbance_gain'})"
        )
    raise ParameterError(f"discretization must be an ExplicitStep or an ImplicitStep, got {value!r}")
