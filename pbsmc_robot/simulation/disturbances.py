r"""Disturbances for :func:`pbsmc_robot.simulation.simulate`: picklable ``d(t, q, p)`` callables.

A disturbance is a simulation input: ``simulate(..., matched_disturbance=d_m,
unmatched_disturbance=d_um)`` adds ``d_m(t, q, p)`` (N m) to :math:`\dot p` and
``d_um(t, q, p)`` (rad/s) to :math:`\dot q`. The classes here are frozen dataclasses of arrays
and numbers, so they pickle to worker processes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepDisturbance:
    """A constant disturbance switched on at ``start``: ``d(t) = magnitude`` for ``t >= start``, else 0.

    Attributes:
        magnitude: Per-joint value ``(nv,)``: N m as a matched disturbance, rad/s as an
            unmatched one.
        start: Switch-on time, s.
    """

    magnitude: np.ndarray
    start: float = 1.0

    def __call__(self, t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The disturbance ``(nv,)`` at time ``t`` (s); ``q`` and ``p`` are not used."""
        return self.magnitude if t >= self.start else np.zeros_like(self.magnitude)


@dataclass(frozen=True)
class SineDisturbance:
    """A sinusoidal disturbance ``d(t) = amplitude sin(2 pi frequency t)``.

    Attributes:
        amplitude: Per-joint amplitude ``(nv,)``: N m as a matched disturbance, rad/s as
            an unmatched one.
        frequency: Hz.
    """

    amplitude: np.ndarray
    frequency: float = 2.0

    def __call__(self, t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The disturbance ``(nv,)`` at time ``t`` (s); ``q`` and ``p`` are not used."""
        return self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)
