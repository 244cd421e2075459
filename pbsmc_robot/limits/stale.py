r"""Stale-sample holding: a repeated measurement while the arm moves is a sensor dropout.

A real encoder and velocity filter never repeat bit for bit while the arm moves. A sample
whose q and velocity (or momentum) repeat the previous call's exactly, whose velocity is not
zero ("moving": the previous sample's velocity bytes are not all zero; the repeated sample has
the same bytes), at a later time than the last command, is stale: the controller returns its
last command, counts it, and the next fresh sample advances the law over the whole interval.
"""

from __future__ import annotations

import numpy as np

_Sample = tuple[bytes, bytes]
"""A sample's bytes ``(x, q)``: the velocity or momentum first, then the configuration."""


class StaleHold:
    """The stale-sample test of one controller (module docstring).

    Args:
        enabled: Whether stale samples are held (False: every sample is computed).
        nv: Number of joints.
    """

    __slots__ = ("_zero", "enabled", "last", "moving")

    def __init__(self, enabled: bool, nv: int) -> None:
        self.enabled = bool(enabled)
        self._zero = bytes(8 * nv)
        self.last: _Sample = (b"", b"")
        """The last committed sample's bytes ``(x, q)``, or empty after a reset."""
        self.moving = False
        """Whether the last committed sample's velocity (or momentum) bytes were not all zero."""

    def is_stale(self, sample: _Sample, t: float, t_command: float | None) -> bool:
        """Whether ``sample`` (``(x.tobytes(), q.tobytes())``) at ``t`` (s) repeats a moving one after its command."""
        return self.enabled and self.moving and sample == self.last and t_command is not None and t > t_command

    def record(self, sample: _Sample) -> None:
        """Remember a committed sample (the one definition of "moving": its velocity bytes not all zero)."""
        self.last = sample
        self.moving = sample[0] != self._zero

    def reset(self) -> None:
        """Forget the last sample (the next one is never stale)."""
        self.last = (b"", b"")

    def values(self, nv: int, nq: int) -> list[tuple[object, bool]]:
        """Snapshot parts: ``[has sample, x (nv), q (nq), moving]``, none dynamic."""
        x_bytes, q_bytes = self.last
        if x_bytes:
            sample = np.concatenate([np.frombuffer(x_bytes), np.frombuffer(q_bytes)])
        else:
            sample = np.full(nv + nq, np.nan)
        return [(float(bool(x_bytes)), False), (sample, False), (float(self.moving), False)]

    def restore(self, has: float, sample: np.ndarray, moving: float, nv: int) -> None:
        """Set the state from :meth:`values`' entries."""
        self.last = (sample[:nv].tobytes(), sample[nv:].tobytes()) if has != 0.0 else (b"", b"")
        self.moving = bool(moving)
