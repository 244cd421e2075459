r"""The torque limit and the torque-rate limit of one arm, applied by the one rule of :mod:`pbsmc_robot.kernels.limits`.

:class:`TorqueLimits` holds both limits resolved on an arm (``(nv,)`` each, infinite where
off) and applies :func:`~pbsmc_robot.kernels.limits.clamp_torque`: the box
:math:`[-\bar\tau, \bar\tau]` met with :math:`[\tau^{ref} - \dot{\bar\tau}\Delta,\ \tau^{ref} +
\dot{\bar\tau}\Delta]`, the reference clipped to the torque box where the two do not meet. The
compiled laws read the same arrays and flags in their workspace and call the same rule inside
their kernel.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pbsmc_robot._arrays import one_or_each
from pbsmc_robot.kernels.limits import clamp_torque
from pbsmc_robot.limits.guard import positive_vector


class TorqueLimits:
    """The torque limit (N m) and the torque-rate limit (N m/s) of an arm with ``nv`` joints.

    Args:
        torque: Torque limit, scalar or ``(nv,)`` (inf entries: none), or None (off).
        rate: Torque-rate limit, scalar or ``(nv,)``, or None (off).
        nv: Number of joints.

    Raises:
        ParameterError: A limit of the wrong shape, not positive, or NaN.
    """

    __slots__ = ("rate", "rate_max", "torque", "torque_max")

    def __init__(self, torque: ArrayLike | None, rate: ArrayLike | None, nv: int) -> None:
        self.torque = None if torque is None else positive_vector(torque, "torque limit", nv, "N m")
        """The torque limit ``(nv,)``, N m, or None (off)."""
        self.rate = None if rate is None else positive_vector(rate, "torque-rate limit", nv, "N m/s")
        """The torque-rate limit ``(nv,)``, N m/s, or None (off)."""
        self.torque_max = np.full(nv, np.inf) if self.torque is None else self.torque.copy()
        """The torque limit with inf where off: what the compiled laws' workspace holds."""
        self.rate_max = np.full(nv, np.inf) if self.rate is None else self.rate.copy()
        """The rate limit with inf where off: what the compiled laws' workspace holds."""

    @property
    def torque_limited(self) -> bool:
        """Whether the torque limit is on."""
        return self.torque is not None

    @property
    def rate_limited(self) -> bool:
        """Whether the torque-rate limit is on."""
        return self.rate is not None

    @property
    def active(self) -> bool:
        """Whether either limit is on."""
        return self.torque is not None or self.rate is not None

    def clamp(self, tau: np.ndarray, reference: np.ndarray, dt: float, delta: np.ndarray) -> int:
        """Hold ``tau`` ``(nv,)`` (N m, in place) within the limits; ``delta`` ``(nv,)`` gets limited - tau.

        ``reference`` ``(nv,)`` N m: the previous command (or g(q) on a fresh start); ``dt`` s: the
        interval since it was commanded. Returns ``STATUS_LIMITED`` when any joint changed, else 0
        (:func:`~pbsmc_robot.kernels.limits.clamp_torque`).
        """
        return int(
            clamp_torque(tau, reference, self.torque_max, self.rate_max, float(dt), self.torque_limited,
                         self.rate_limited, delta)
        )  # fmt: skip

    def __repr__(self) -> str:
        return f"TorqueLimits(torque={_short(self.torque)}, rate={_short(self.rate)})"


def _short(value: np.ndarray | None) -> object:
    """A limit as one number when all joints share it, a list otherwise, None when off."""
    return None if value is None else one_or_each(value)
