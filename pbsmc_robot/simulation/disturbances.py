r"""Disturbances for :func:`pbsmc_robot.simulation.simulator.simulate`: picklable ``d(t, q, p)`` callables.

A disturbance is a simulation input: ``simulate(..., disturbances=Disturbances(d_m, d_um))`` adds
``d_m(t, q, p)`` (N m) to :math:`\dot p` and ``d_um(t, q, p)`` (rad/s) to :math:`\dot q`. The classes
here are frozen dataclasses of arrays and numbers, so they pickle to worker processes.
:class:`Disturbances` is the pair a plant is given at the start of each run
(:meth:`Plant.reset <pbsmc_robot.simulation.engines.Plant.reset>`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Disturbance = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""Protocol: ``(t, q (nq,), p (nv,)) -> d (nv,)``; matched in N m, unmatched in rad/s."""


@dataclass(frozen=True)
class Disturbances:
    r"""What a plant adds to the paper's dynamics over a run (``Original_PH_sys_with_disturbance``).

    Attributes:
        matched: :math:`d_m(t, q, p)` added to :math:`\dot p`, N m; None: none.
        unmatched: :math:`d_{um}(t, q, p)` added to :math:`\dot q`, rad/s; None: none.
    """

    matched: Disturbance | None = None
    unmatched: Disturbance | None = None

    @property
    def any(self) -> bool:
        """Whether there is a disturbance at all."""
        return self.matched is not None or self.unmatched is not None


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
