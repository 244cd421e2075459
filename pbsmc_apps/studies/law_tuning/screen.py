r"""A screen of a tuning candidate before its runs: is its sampled loop stable on the plant samples?

:func:`screen_candidate` builds the candidate's controller as the tuner does
(:meth:`~pbsmc_apps.studies.law_tuning.evaluate.TuningSetup.controller`) without its own
torque-rate limit (by default; docs/stability.md: linearized through a binding limit the loop is
open on that joint and the check over-rejects), and runs
:func:`pbsmc_robot.simulation.loop_check.check_loop` on the samples' plants through the setup's
sensor (quantization left out) and observer, with velocity feedback and the library's default
latency policy, as the runs have. The margins are not computed (the verdict does not need them),
so it costs a fraction of one run (docs/stability.md gives the measured cost and how often it
agrees with the runs). Two rejections, each with its own reason (:func:`loop_screen`):

* the linearized loop's mode grows by more than :data:`SCREEN_GROWTH` over the tuner's run,
  :math:`\rho^{T/h} >` ``SCREEN_GROWTH`` (a mode with :math:`\rho` slightly above 1 is unstable, and
  ``check_loop`` says so, but it cannot carry a deviation of the tracking error's size to a
  failure within a run of T seconds);
* the r = 1 law does not hold its sliding surface on a sample (``LoopCheck.holds_surface``: k too
  small for that plant's disturbance; measured on the Panda and the UR5, 26 of 29 such candidates
  sag by 1.25 to 1.75 rad, leave a joint range or diverge).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pbsmc_apps.studies.law_tuning.candidates import Candidate
from pbsmc_apps.studies.law_tuning.evaluate import TuningSetup
from pbsmc_apps.studies.law_tuning.families import BaselineCandidate
from pbsmc_apps.studies.law_tuning.plants import PlantSample

SCREEN_TIMES = (0.25,)
"""The screen's window start times, s."""
SCREEN_WINDOW = 2
"""Periods per window of the screen."""
SCREEN_WARMUP = 40
"""Periods of warm-up before the screen's window."""
SCREEN_GROWTH = 100.0
"""The largest growth :math:`\rho^{T/h}` of the linear mode over the tuner's run of T s the screen lets
run (module docstring; docs/stability.md: the measured growths of completed and diverged runs
bracket it, 10.3 and 321 on the Panda)."""


@dataclass(frozen=True)
class ScreenResult:
    r"""The screen's verdict on one candidate.

    Attributes:
        stable: The linearized loop is stable on every sample (``check_loop``'s verdict).
        growth: The worst mode's growth over the tuner's run, :math:`\rho^{T/h}` (inf: diverged already).
        holds_surface: The law held its sliding surface on every sample (``LoopCheck.holds_surface``).
        spectral_radius: The worst per-period monodromy radius.
        reason: Why, in words (the mode, its joint, the worst plant).
        wall_time: Seconds the screen took.
    """

    stable: bool
    spectral_radius: float
    reason: str
    wall_time: float
    holds_surface: bool = True
    growth: float = 1.0

    @property
    def accepted(self) -> bool:
        """Whether the tuner runs the candidate: growth at most :data:`SCREEN_GROWTH` and holding the surface."""
        return self.growth <= SCREEN_GROWTH and self.holds_surface

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        from pbsmc_robot._json import jsonable

        return {"stable": self.stable, "spectral_radius": jsonable(self.spectral_radius), "reason": self.reason,
                "wall_time": self.wall_time, "holds_surface": self.holds_surface,
                "growth": jsonable(self.growth), "accepted": self.accepted}  # fmt: skip


def screen_candidate(
    setup: TuningSetup,
    candidate: Candidate | BaselineCandidate,
    samples: Sequence[PlantSample],
    *,
    times: Sequence[float] = SCREEN_TIMES,
    window: int = SCREEN_WINDOW,
    limits: bool = False,
    latency_policy: str | None = None,
) -> ScreenResult:
    """Whether ``candidate``'s loop is stable on ``samples`` (module docstring); never runs a simulation.

    ``limits``: keep the law's torque-rate limit in the loop, linearized through it (default: the
    unlimited law); ``latency_policy``: as ``simulate``'s (None: the library's default).

    Raises:
        ParameterError: No samples, or times the check refuses.
    """
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.simulation.loop_check import check_loop

    if not samples:
        raise ParameterError("the screen needs at least one plant sample")
    robot = copy.deepcopy(setup.robot)
    if limits:
        controller = setup.controller(candidate, robot)
    else:
        controller = dataclasses.replace(setup, law_torque_rate_limit=None).controller(candidate, robot)
        if getattr(controller, "torque_rate_limit", None) is not None:  # a baseline given the limit by its factory
            controller.set_limits(dataclasses.replace(controller.limits, rate=None))
    plants = [sample.plant(robot) for sample in samples]
    labels = [f"sample {sample.index}" for sample in samples]
    check = check_loop(robot, controller, plants, sensor=setup.sensor, observer=setup.observer, feedback="velocity",
                       times=times, window=window, warmup=SCREEN_WARMUP, margins=False, labels=labels, limits=limits,
                       latency_policy=latency_policy)  # fmt: skip
    growth = run_growth(check.spectral_radius, setup.duration, float(controller.period))
    return ScreenResult(check.stable, check.spectral_radius, check.reason, check.wall_time, check.holds_surface, growth)


def run_growth(radius: float, duration: float, period: float) -> float:
    r""":math:`\rho^{T/h}`: the growth of a mode of per-period ``radius`` over ``duration`` s (inf: overflow)."""
    if not math.isfinite(radius):
        return math.inf
    exponent = (duration / period) * math.log(max(radius, 1e-300))
    return math.inf if exponent > 700.0 else math.exp(exponent)


def loop_screen(
    setup: TuningSetup, candidate: Candidate | BaselineCandidate, samples: Sequence[PlantSample]
) -> str | None:
    """The tuner's :data:`~pbsmc_apps.studies.law_tuning.study.Screen`: None to run ``candidate``, else why not.

    The reason starts ``sampled loop unstable:`` (the check's spectral radius, its growth over the
    run, its words) or ``sliding surface not held:`` (the r = 1 law on its reaching piece on a sample).
    """
    result = screen_candidate(setup, candidate, samples)
    if result.growth > SCREEN_GROWTH:
        return (f"sampled loop unstable: spectral radius {result.spectral_radius:.4g} per period, x{result.growth:.3g} "
                f"over the {setup.duration:g} s run; {result.reason}")  # fmt: skip
    if not result.holds_surface:
        return f"sliding surface not held: the law's gain k does not reject a sample's disturbance; {result.reason}"
    return None
