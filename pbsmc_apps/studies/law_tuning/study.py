"""A whole tuning: every candidate of every family on the same seeded plants, summarized and selected.

:func:`tune` draws the plants (:func:`~pbsmc_apps.studies.law_tuning.plants.draw_samples`),
runs every task through the executor
(:func:`~pbsmc_apps.studies.law_tuning.evaluate.run_tuning`), summarizes each candidate and
selects one (:mod:`~pbsmc_apps.studies.law_tuning.select`), overall and in each family
(:mod:`~pbsmc_apps.studies.law_tuning.families`): the overall choice is the winning family's
choice, since both apply the same rule. Everything in the
:class:`TuningResult` but the wall times depends only on its inputs, whichever executor ran it.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field

from pbsmc_apps.studies.campaign.joint_friction import arm_friction
from pbsmc_apps.studies.law_tuning.candidates import Candidate, CandidateGrid
from pbsmc_apps.studies.law_tuning.evaluate import FAILED, SampleResult, TuningSetup, run_tuning
from pbsmc_apps.studies.law_tuning.families import DEFAULT_FAMILIES, PBSMC, BaselineCandidate, baseline_grid
from pbsmc_apps.studies.law_tuning.plants import PlantSample, Uncertainty, draw_samples
from pbsmc_apps.studies.law_tuning.select import CandidateSummary, Limits, Selection, select, summarize_all


@dataclass(frozen=True)
class TuningResult:
    """What a tuning ran and found.

    Attributes:
        setup: The shared design (arm, trajectory, K_0, factor, rate, sensor, noise).
        grid: The implicit PBSMC law's candidate grid (used when ``pbsmc`` is one of the families).
        candidates: Every family's candidates, family after family in ``families`` order, each in its
            grid order; a candidate's index is its position here.
        uncertainty: The ranges the plants were drawn from.
        seed: The seed of the plant draws.
        samples: The plants, one :class:`PlantSample` each.
        limits: The limits of feasibility.
        results: One result per candidate and sample, candidate-major.
        summaries: One summary per candidate, in grid order.
        selection: The chosen (or closest) candidate over every family.
        families: The families tuned, in :data:`~pbsmc_apps.studies.law_tuning.families.FAMILY_NAMES` order.
    """

    setup: TuningSetup = field(repr=False)
    grid: CandidateGrid
    candidates: tuple[Candidate | BaselineCandidate, ...]
    uncertainty: Uncertainty
    seed: int
    samples: tuple[PlantSample, ...]
    limits: Limits
    results: tuple[SampleResult, ...] = field(repr=False)
    summaries: tuple[CandidateSummary, ...] = field(repr=False)
    selection: Selection
    families: tuple[str, ...] = DEFAULT_FAMILIES

    def family_summaries(self, family: str) -> tuple[CandidateSummary, ...]:
        """The summaries of ``family``'s candidates, in its grid order."""
        return tuple(s for s in self.summaries if s.family == family)

    def family_selection(self, family: str) -> Selection:
        """``family``'s own choice (or closest) by the same rule as the overall one (indices into ``candidates``)."""
        return select(self.family_summaries(family))

    @property
    def winner(self) -> str | None:
        """The family of the overall choice: the lowest worst-case RMSE within the limits; None if none is within."""
        chosen = self.selection.chosen
        return None if chosen is None else self.summaries[chosen].family

    @property
    def failed_runs(self) -> int:
        """Runs that did not complete (failed, diverged, controller or integrator error)."""
        return sum(1 for res in self.results if not res.ok)

    @property
    def lost_runs(self) -> int:
        """Runs whose task never came back (their worker died): failed rows, counted in the report."""
        return sum(s.lost for s in self.summaries)

    @property
    def raised_runs(self) -> int:
        """Runs that raised (including the lost ones)."""
        return sum(1 for res in self.results if res.status == FAILED)

    @property
    def wall_time(self) -> float:
        """Sum of the runs' wall times, s (machine-dependent; not in ``tuning.json``)."""
        return float(sum(res.wall_time for res in self.results))


def tune(
    setup: TuningSetup,
    grid: CandidateGrid,
    uncertainty: Uncertainty,
    n_samples: int,
    limits: Limits,
    executor: Executor,
    *,
    seed: int = 0,
    progress: bool = True,
    families: tuple[str, ...] = DEFAULT_FAMILIES,
) -> TuningResult:
    """Run every candidate of every family on ``n_samples`` plants drawn from ``uncertainty`` with ``seed``.

    Args:
        setup: The shared design.
        grid: The implicit PBSMC law's candidates (the ``pbsmc`` family's grid).
        uncertainty: Payload (kg), friction-scale, Coulomb-scale and armature-scale ranges (the last two
            multiply the arm's :func:`~pbsmc_apps.studies.campaign.joint_friction.arm_friction`).
        n_samples: Plants per candidate (the same plants for every candidate).
        limits: Torque limits (N m per joint) and the torque-rate limit (N m/s).
        executor: Any :class:`concurrent.futures.Executor` (tasks and results pickle).
        seed: Seed of the plant draws (and of each run's measurement noise).
        progress: Show a progress bar on stderr.
        families: Names of :data:`~pbsmc_apps.studies.law_tuning.families.FAMILY_NAMES` (each family's own
            grid: :mod:`~pbsmc_apps.studies.law_tuning.families`); listed in that order whatever the order given.

    Raises:
        ParameterError: Fewer than one sample, limits that do not fit the arm, or an unknown, repeated or
            empty family list.
    """
    from pbsmc_apps.studies.law_tuning.families import parse_families
    from pbsmc_robot.exceptions import ParameterError

    if len(limits.effort) != setup.robot.nv:
        raise ParameterError(f"{len(limits.effort)} torque limits for an arm of {setup.robot.nv} joints")
    families = parse_families(",".join(families))
    candidates: tuple[Candidate | BaselineCandidate, ...] = tuple(
        c for family in families for c in (grid.candidates() if family == PBSMC else baseline_grid(family))
    )
    table = arm_friction(setup.robot) if uncertainty.uses_table else None
    samples = tuple(draw_samples(uncertainty, n_samples, setup.robot.nv, seed, table))
    results = tuple(run_tuning(setup, candidates, samples, executor, progress=progress))
    summaries = tuple(summarize_all(candidates, results, limits, setup.robot.joint_names))
    return TuningResult(setup, grid, candidates, uncertainty, seed, samples, limits, results, summaries,
                        select(summaries), families)  # fmt: skip
