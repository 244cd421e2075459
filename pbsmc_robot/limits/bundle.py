"""The one bundle a controller takes for its limits: ``limits=Limits(torque=, rate=, guard=, hold_stale=)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pbsmc_robot._arrays import one_or_each
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.limits.guard import InputGuard, as_input_guard
from pbsmc_robot.limits.stale import StaleHold
from pbsmc_robot.limits.torque import TorqueLimits


@dataclass(frozen=True, eq=False)
class Limits:
    """What every controller (PBSMC, KPES, each baseline) holds its command and its inputs to.

    Args:
        torque: Torque limit per joint, N m (N for a prismatic joint), scalar or ``(nv,)``
            (inf: none), that the command never exceeds; None: off.
        rate: Torque-rate limit per joint, N m/s, scalar or ``(nv,)``: each command lies within
            ``rate * dt`` of the previous one (dt the measured interval; the first command after a
            start or a reset within ``rate * period`` of g(q)); None: off.
        guard: What an implausible measurement does: an :class:`~pbsmc_robot.limits.guard.InputGuard`,
            a policy name (``"raise"``, ``"warn"``, ``"off"``) or None (the default guard).
        hold_stale: Whether a stale sample is held (:mod:`pbsmc_robot.limits.stale`). Default True.

    Raises:
        ParameterError: A guard of the wrong type, a limit that is not positive, or not 0-D/1-D.
    """

    torque: ArrayLike | None = None
    rate: ArrayLike | None = None
    guard: InputGuard | str | None = None
    hold_stale: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "guard", as_input_guard(self.guard))
        for name, value in (("torque", self.torque), ("rate", self.rate)):
            if value is not None and np.ndim(value) > 1:
                raise ParameterError(f"Limits {name} must be a scalar or a vector (nv,), got shape {np.shape(value)}")
        if not isinstance(self.hold_stale, (bool, np.bool_)):
            raise ParameterError(f"Limits hold_stale must be True or False, got {self.hold_stale!r}")

    @property
    def input_guard(self) -> InputGuard:
        """The guard as an :class:`~pbsmc_robot.limits.guard.InputGuard` (a policy name or None resolved)."""
        guard = self.guard
        assert isinstance(guard, InputGuard)  # __post_init__ resolved it
        return guard

    def torque_limits(self, nv: int) -> TorqueLimits:
        """The torque and rate limits on an arm with ``nv`` joints (ParameterError for a wrong shape)."""
        return TorqueLimits(self.torque, self.rate, nv)

    def stale_hold(self, nv: int) -> StaleHold:
        """A fresh stale-sample test on an arm with ``nv`` joints."""
        return StaleHold(self.hold_stale, nv)

    def __repr__(self) -> str:
        parts = []
        for name, value in (("torque", self.torque), ("rate", self.rate)):
            if value is not None:
                parts.append(f"{name}={one_or_each(value)!r}")
        if self.input_guard != InputGuard():
            parts.append(f"guard={self.input_guard!r}")
        if not self.hold_stale:
            parts.append("hold_stale=False")
        return f"Limits({', '.join(parts)})"


def as_limits(limits: Limits | None) -> Limits:
    """``limits``, or the default bundle (no torque or rate limit, the default guard, stale samples held)."""
    if limits is None:
        return Limits()
    if not isinstance(limits, Limits):
        raise ParameterError(f"limits must be a Limits or None, got {type(limits).__name__}")
    return limits
