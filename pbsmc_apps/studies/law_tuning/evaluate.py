r"""One tuning task: a candidate law on one perturbed plant, measured; all of them through an executor.

A :class:`TuningTask` holds everything its run needs (the shared :class:`TuningSetup`, the
:class:`~pbsmc_apps.studies.law_tuning.candidates.Candidate` and the
:class:`~pbsmc_apps.studies.law_tuning.plants.PlantSample` with its seed), so a task run on
another process or machine gives the same :class:`SampleResult` as one run here: nothing is
shared, nothing is drawn at run time. :func:`evaluate_task` never raises for a run that goes
wrong: the result says ``"failed"`` (an exception), ``"diverged"``, ``"controller_error"`` or
``"integrator_failed"`` (the simulator's status, :data:`pbsmc_robot.simulation.result.STATUSES`).

The run is :func:`pbsmc_robot.simulation.simulator.simulate` of the candidate's
``PBSMCController(..., discretization=ImplicitStep(period=h, horizon=h', disturbance_gain=alpha),
limits=Limits(rate=...))`` with ``NormPotential(k, r, s)`` and ``LinearSurface(b K_0)`` on the
sample's plant, started at rest on the trajectory, with velocity feedback (the controller forms p
with its own model) through the setup's sensor, and Gaussian noise when the setup asks for it
(seeded by the sample's seed). The law's own torque-rate limit is the setup's
:attr:`TuningSetup.law_torque_rate_limit` (``pbsmc tune``: :func:`law_rate_limit` of the limit
it tunes for; None: the law runs unlimited and the limit is only checked). The law has no torque
limit of its own: the URDF effort limits stay an independent check of every run. With
:attr:`TuningSetup.observer` (a name of :data:`pbsmc_robot.observers.state.OBSERVERS`, ``pbsmc tune
--observer``) the state observer ends the measurement chain of every run: the controller gets its
``(q_hat, p_hat)`` (docs/observer.md); None (the default) runs without one, as before.

Measured per run (:class:`SampleResult`):

* **RMSE**: :math:`\sqrt{\mathrm{mean}_i\,\mathrm{RMSE}_i^2}` over the joints, with
  :math:`\mathrm{RMSE}_i` the metrics' tracking RMSE of joint i after the settling time (half
  the run), rad (m for prismatic joints);
* **peak torque** per joint :math:`\max_k|\tau_i(t_k)|`, N m, of the applied torque;
* **peak torque rate** per joint :math:`\max_k|\tau_i(t_{k+1}) - \tau_i(t_k)|/h`, N m/s, over
  the whole run, start-up included (the default trajectory starts at rest with zero
  acceleration, so the start adds no transient of its own, and a real arm's limit holds from
  the first command).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pbsmc_apps.studies.law_tuning.candidates import Candidate
from pbsmc_apps.studies.law_tuning.families import BaselineCandidate
from pbsmc_apps.studies.law_tuning.plants import PlantSample
from pbsmc_robot._json import jsonable
from pbsmc_robot.exceptions import PbsmcError
from pbsmc_robot.model import RobotModel

NOISE_Q = 1e-4
"""Standard deviation of the Gaussian noise on q with ``noise=True``, rad (the campaign's)."""
NOISE_V = 1e-3
"""Standard deviation of the Gaussian noise on the velocity with ``noise=True``, rad/s (the campaign's)."""

LAW_RATE_MARGIN = 1e-6
"""Relative margin of the law's own torque-rate limit under the limit checked (:func:`law_rate_limit`).

The law holds each command within its limit times the *measured* interval between two calls; the
check divides by the nominal period. The sample times' rounding makes the two differ by about
3e-13 relative, enough for a step at the law's limit to read as above the same limit."""

FAILED = "failed"
"""Status of a run that raised, or whose task was lost (a worker that died)."""

LOST_PREFIXES = ("worker died", "cancelled", "lost")
"""Starts of the message of a :data:`FAILED` run whose task never came back
(:class:`pbsmc_apps.studies.executors.TaskOutcome`'s ``error``: its worker died, or the executor dropped it)."""


def law_rate_limit(limit: float) -> float:
    """The law's own torque-rate limit for a checked ``limit`` (N m/s): ``limit`` less :data:`LAW_RATE_MARGIN`.

    Rounded to 9 significant digits, so that the printed ``pbsmc simulate`` line carries the same
    number (1000 N m/s gives 999.999).

    Raises:
        ParameterError: A limit that is not a positive number.
    """
    from pbsmc_robot.exceptions import ParameterError

    if not (limit > 0.0 and math.isfinite(limit)):
        raise ParameterError(f"the torque-rate limit must be a positive number of N m/s, got {limit!r}")
    return float(format(limit * (1.0 - LAW_RATE_MARGIN), ".9g"))


@dataclass(frozen=True)
class TuningSetup:
    """What every run of a tuning shares (picklable: it travels with each task).

    Attributes:
        robot: The controller's model of the arm (each task works on its own copy).
        trajectory: The joint trajectory (``studies.defaults.default_joint_trajectory``).
        q0: Start configuration ``(nq,)``, on the trajectory at t = 0.
        base_gains: :math:`K_0` ``(nv, nv)``, the surface gain a bandwidth scale multiplies.
        factor: Momentum factor of the law (``"cholesky"`` or ``"symmetric"``).
        duration: Run length, s.
        control_rate: Controller rate, Hz (the implicit step's period is its inverse).
        sensor: A sensor preset name (``"franka-like"``, ``"ur-like"``) or None (exact q and v).
        noise: Add Gaussian noise of :data:`NOISE_Q` rad and :data:`NOISE_V` rad/s to the measurement.
        law_torque_rate_limit: The law's own torque-rate limit, N m/s (``PBSMCController(limits=Limits(rate=...))``),
            or None: the law runs unlimited (the limit is then only checked).
        observer: A name of :data:`pbsmc_robot.observers.state.OBSERVERS` whose observer ends every run's
            measurement chain, or None (``"none"`` is stored as None): the controller reads the sensor.

    Raises:
        ParameterError: An unknown observer name.
    """

    robot: RobotModel
    trajectory: Any
    q0: np.ndarray
    base_gains: np.ndarray
    factor: str
    duration: float
    control_rate: float
    sensor: str | None = None
    noise: bool = False
    law_torque_rate_limit: float | None = None
    observer: str | None = None

    def __post_init__(self) -> None:
        from pbsmc_robot.exceptions import ParameterError
        from pbsmc_robot.observers.state import OBSERVERS, as_observer

        if self.observer is None:
            return
        if not isinstance(self.observer, str):
            raise ParameterError(f"observer must be a name ({', '.join(OBSERVERS)}) or None, got {self.observer!r}")
        if as_observer(self.observer) is None:  # an unknown name raises here
            object.__setattr__(self, "observer", None)

    @property
    def state_observer(self) -> Any:
        """The :class:`~pbsmc_robot.observers.state.StateObserver` of :attr:`observer`, or None."""
        from pbsmc_robot.observers.state import as_observer

        return as_observer(self.observer)

    @property
    def control_period(self) -> float:
        """``1 / control_rate``, s."""
        return 1.0 / self.control_rate

    def gains(self, candidate: Candidate) -> np.ndarray:
        """The candidate's surface gain :math:`K = b K_0` ``(nv, nv)``."""
        return candidate.bandwidth_scale * np.asarray(self.base_gains, dtype=float)

    def controller(self, candidate: Candidate | BaselineCandidate, robot: RobotModel | None = None) -> Any:
        """The candidate's controller on ``robot`` (default the setup's arm), rate-limited or not.

        An implicit PBSMC :class:`Candidate` gives its ``PBSMCController``; a
        :class:`~pbsmc_apps.studies.law_tuning.families.BaselineCandidate` its campaign controller
        (:meth:`~pbsmc_apps.studies.law_tuning.families.BaselineCandidate.controller`).
        """
        from pbsmc_robot.controllers.pbsmc import PBSMCController
        from pbsmc_robot.limits.bundle import Limits
        from pbsmc_robot.potentials import NormPotential
        from pbsmc_robot.surfaces import LinearSurface

        if isinstance(candidate, BaselineCandidate):
            return candidate.controller(self, self.robot if robot is None else robot)
        h = self.control_period
        return PBSMCController(
            self.robot if robot is None else robot, self.trajectory, LinearSurface(self.gains(candidate)),
            NormPotential(candidate.k, candidate.r, candidate.s), factor=self.factor,
            discretization=candidate.step(h), limits=Limits(rate=self.law_torque_rate_limit),
            residual_gain=candidate.momentum_observer,
        )  # fmt: skip


@dataclass(frozen=True)
class TuningTask:
    """One run: candidate ``candidate_index`` of the grid on plant sample ``sample.index``."""

    setup: TuningSetup = field(repr=False)
    candidate_index: int
    candidate: Candidate | BaselineCandidate
    sample: PlantSample


@dataclass(frozen=True)
class SampleResult:
    """The measures of one run (module docstring); ``nan`` where the run gave none.

    Attributes:
        candidate: Index of the candidate in the grid.
        sample: Index of the plant sample.
        status: The simulator's status (``"ok"``, ``"diverged"``, ...) or :data:`FAILED`.
        message: What happened, in words.
        rmse: Tracking RMSE over the joints after the settling time, rad.
        max_error: Largest joint error after the settling time, rad.
        peak_torque: Per-joint peak applied torque ``(nv,)`` as a tuple, N m.
        peak_torque_rate: Per-joint peak torque rate ``(nv,)`` as a tuple, N m/s.
        wall_time: Wall time of the run, s (not part of the tuning's results: it differs by machine).
    """

    candidate: int
    sample: int
    status: str
    message: str
    rmse: float
    max_error: float
    peak_torque: tuple[float, ...]
    peak_torque_rate: tuple[float, ...]
    wall_time: float = field(default=0.0, compare=False)

    @property
    def ok(self) -> bool:
        """Whether the run covered its whole duration."""
        return self.status == "ok"

    @property
    def lost(self) -> bool:
        """Whether the task never came back (its worker died, or the executor dropped it)."""
        return self.status == FAILED and self.message.startswith(LOST_PREFIXES)

    @property
    def max_torque_rate(self) -> float:
        """The largest joint's peak torque rate, N m/s (nan if the run gave none)."""
        return max(self.peak_torque_rate) if self.peak_torque_rate else math.nan

    def as_dict(self) -> dict[str, Any]:
        """Every field but the wall time, JSON-ready (non-finite numbers as None)."""
        return {
            "candidate": self.candidate,
            "sample": self.sample,
            "status": self.status,
            "message": self.message,
            "rmse": jsonable(self.rmse),
            "max_error": jsonable(self.max_error),
            "peak_torque": [jsonable(x) for x in self.peak_torque],
            "peak_torque_rate": [jsonable(x) for x in self.peak_torque_rate],
        }


def failed_result(candidate: int, sample: int, message: str, wall_time: float = 0.0) -> SampleResult:
    """A :data:`FAILED` result: no measures."""
    return SampleResult(candidate, sample, FAILED, message, math.nan, math.nan, (), (), wall_time)


def evaluate_task(task: TuningTask) -> SampleResult:
    """Run ``task`` and measure it (module docstring); a run that raises becomes a failed result."""
    from pbsmc_apps.studies.simulation_options import plant_and_measurement
    from pbsmc_robot.simulation.simulator import simulate

    start = time.perf_counter()
    setup = task.setup
    # A private copy of the arm (and its pin.Data): tasks may share a process (thread pools).
    robot = copy.deepcopy(setup.robot)
    noise_q, noise_v = (NOISE_Q, NOISE_V) if setup.noise else (0.0, 0.0)
    try:
        plant, measurement = plant_and_measurement(
            robot, task.sample.plant(robot), feedback="velocity", sensor=setup.sensor, noise_q=noise_q,
            noise_v=noise_v, seed=task.sample.seed, observer=setup.observer,
        )  # fmt: skip
        controller = setup.controller(task.candidate, robot)
        result = simulate(
            controller, setup.duration, q0=setup.q0, v0=setup.trajectory(0.0)[1], plant=plant, measurement=measurement
        )
    except (PbsmcError, ValueError, ArithmeticError, RuntimeError) as exc:
        message = f"{type(exc).__name__}: {exc}"
        return failed_result(task.candidate_index, task.sample.index, message, time.perf_counter() - start)
    m = result.metrics
    return SampleResult(
        candidate=task.candidate_index,
        sample=task.sample.index,
        status=result.status,
        message=result.message,
        rmse=float(np.sqrt(np.mean(np.square(m.tracking_rmse)))),
        max_error=float(np.max(m.tracking_max_error)),
        peak_torque=tuple(float(x) for x in m.peak_torque),
        peak_torque_rate=tuple(float(x) for x in m.peak_torque_rate),
        wall_time=time.perf_counter() - start,
    )


def build_tasks(
    setup: TuningSetup,
    candidates: Sequence[Candidate | BaselineCandidate],
    samples: Sequence[PlantSample],
    indices: Sequence[int] | None = None,
) -> list[TuningTask]:
    """Every candidate on every sample, candidate-major: the order of the results.

    ``indices``: the candidates' indices in the tuning (default their positions in ``candidates``).
    """
    ids = range(len(candidates)) if indices is None else indices
    return [TuningTask(setup, i, candidate, sample) for i, candidate in zip(ids, candidates, strict=True)
            for sample in samples]  # fmt: skip


def run_tuning(
    setup: TuningSetup,
    candidates: Sequence[Candidate | BaselineCandidate],
    samples: Sequence[PlantSample],
    executor: Executor,
    *,
    progress: bool = True,
    indices: Sequence[int] | None = None,
    label: str = "runs",
) -> list[SampleResult]:
    """Run every task of :func:`build_tasks` through ``executor``; one result per task, in task order.

    ``indices`` as in :func:`build_tasks`; ``label`` names the runs in the progress lines.

    A task whose worker died or that the executor dropped
    (:func:`pbsmc_apps.studies.executors.run_tasks` reports it) becomes a :data:`FAILED` result
    with the executor's message (``"worker died: ..."``, :attr:`SampleResult.lost`); one that raised
    outside the run's own checks, a :data:`FAILED` result with the exception: no result is dropped.
    """
    from pbsmc_apps.studies.executors import run_tasks

    tasks = build_tasks(setup, candidates, samples, indices)
    if not tasks:
        return []
    outcomes = run_tasks(executor, evaluate_task, tasks, label=label, progress=progress)
    results: list[SampleResult] = []
    for task, outcome in zip(tasks, outcomes, strict=True):
        value = outcome.value
        if outcome.ok and isinstance(value, SampleResult):
            results.append(value)
        else:
            error = outcome.error or f"the task returned {type(value).__name__}, not a SampleResult"
            results.append(failed_result(task.candidate_index, task.sample.index, error))
    return results
