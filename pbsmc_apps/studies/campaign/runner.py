"""Running the campaign: one record per controller and scenario, through any executor.

Runs go through any :class:`concurrent.futures.Executor` (a local process pool by
default; :func:`~pbsmc_apps.studies.executors.open_executor` opens a Dask cluster, and a
Ray executor works the same, since tasks, factories and records pickle) by
:func:`~pbsmc_apps.studies.executors.run_tasks`; a run that fails or diverges, or whose
worker process died, is recorded with its status, never dropped.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field, replace
from typing import Any, cast

import numpy as np

from pbsmc_apps.studies.campaign.scenarios import FULL_SCENARIOS, CampaignSetup, Scenario, unavailable_scenarios
from pbsmc_apps.studies.campaign.tuning import (
    CUSTOM_FAMILY,
    PBSMC_FAMILY,
    ControllerFactory,
    Params,
    describe,
    registry_specs,
)
from pbsmc_apps.studies.executors import open_executor, run_tasks
from pbsmc_robot._json import jsonable
from pbsmc_robot.exceptions import ParameterError, PbsmcError


@dataclass(frozen=True)
class RunRecord:
    """One row of the campaign table (tracking in rad, torques in N m).

    ``family`` names the control law (:data:`~pbsmc_apps.studies.campaign.tuning.FAMILIES`)
    and ``params`` its parameters by name (the factory's ``params``), so rows are found by
    what ran, never by their label. The PBSMC parameters are also columns of their own:
    ``discretization`` (``"explicit"``/``"implicit"`` for PBSMC, ``""`` otherwise), the
    potential's ``r`` and ``s``, the implicit step's ``horizon`` h' (s) and
    ``disturbance_gain`` alpha (nan for the others), and the ``control_period`` h (s).
    ``torque_rate_peak`` is the largest ``|tau_i(t_k+1) - tau_i(t_k)| / h`` over the run and joints
    (N m/s), ``controller_errors`` the control steps at which the controller raised and its
    previous torque was held (scenarios with ``on_controller_error="hold"``).
    """

    controller: str
    scenario: str
    status: str
    message: str
    rmse: float
    max_error: float
    chattering: float
    torque_rms: float
    torque_peak: float
    reaching_time: float
    hamiltonian_increases: int
    wall_time: float
    discretization: str = ""
    r: float = math.nan
    s: float = math.nan
    horizon: float = math.nan
    disturbance_gain: float = math.nan
    control_period: float = math.nan
    family: str = CUSTOM_FAMILY
    params: Params = field(default_factory=dict, hash=False)
    torque_rate_peak: float = math.nan
    controller_errors: int = 0

    @property
    def horizon_periods(self) -> float:
        """The horizon in control periods, h' / h (nan unless implicit)."""
        return self.horizon / self.control_period

    def as_dict(self) -> dict[str, Any]:
        """Every field, JSON-ready: non-finite numbers (here and in ``params``) as None."""
        out = {name: jsonable(value) for name, value in asdict(self).items()}
        out["params"] = {name: jsonable(value) for name, value in self.params.items()}
        return out


def law_fields(factory: ControllerFactory, setup: CampaignSetup) -> dict[str, Any]:
    """The law fields of a record of ``factory`` at ``setup`` (its control rate is the scenario's).

    Returns:
        ``family``, ``params`` and ``control_period`` (s), and for the PBSMC family its
        parameter columns ``discretization``, ``r``, ``s``, ``horizon`` and
        ``disturbance_gain`` (nan where the law has none).
    """
    family, params = describe(factory, setup)
    fields: dict[str, Any] = {"family": family, "params": params, "control_period": setup.control_period}
    if family == PBSMC_FAMILY:
        fields.update(
            discretization=str(params["discretization"]),
            r=float(params["r"]),
            s=float(params["s"]),
            horizon=float(params.get("horizon", math.nan)),
            disturbance_gain=float(params.get("disturbance_gain", math.nan)),
        )
    return fields


def build_controller(setup: CampaignSetup, factory: ControllerFactory, scenario: Scenario) -> Any:
    """``factory`` applied to ``setup`` at the scenario's control rate (the implicit period follows it)."""
    return factory(replace(setup, control_rate=scenario.control_rate))


FAILED = "failed"
"""Status of a run that raised, or whose worker process died."""
SKIPPED = "skipped"
"""Status of a run not attempted: its scenario cannot run on this install (:meth:`Scenario.unavailable`)."""


def _failed(
    label: str, scenario: Scenario, message: str, wall_time: float, fields: dict[str, Any], status: str = FAILED
) -> RunRecord:
    nan = math.nan
    return RunRecord(label, scenario.name, status, message, nan, nan, nan, nan, nan, nan, 0, wall_time, **fields)


def run_one(setup: CampaignSetup, label: str, factory: ControllerFactory, scenario: Scenario) -> RunRecord:
    """Simulate one controller in one scenario; failures become a record, not an exception.

    Args:
        setup: Shared design; its robot is copied for the run.
        label: Table label of the row (display only).
        factory: Builds the controller; its family and parameters go to the record.
        scenario: Plant, disturbances, noise, control rate, sensor and loop faults.

    Returns:
        The record; ``status`` is the simulation's (``"ok"``, ``"diverged"``, ...) or
        ``"failed"`` when building or simulating raised.
    """
    from pbsmc_apps.studies.simulation_options import plant_and_measurement
    from pbsmc_robot.simulation.disturbances import Disturbances
    from pbsmc_robot.simulation.simulator import simulate

    start = time.perf_counter()
    # A private copy of the arm (and so of its pin.Data) per run: runs may share a process
    # (thread pools) and controllers write into their robot's Pinocchio buffers.
    setup = replace(setup, robot=copy.deepcopy(setup.robot), control_rate=scenario.control_rate)
    fields = law_fields(factory, setup)
    try:
        controller = build_controller(setup, factory, scenario)
        period = getattr(controller, "period", None)
        if period is None or not math.isclose(float(period), setup.control_period, rel_tol=1e-9):
            raise ParameterError(
                f"the controller's period is {period!r} s but the scenario {scenario.name!r} runs at "
                f"{scenario.control_rate:g} Hz: build it with period=setup.control_period"
            )
        options = scenario.simulation_options(setup)
        disturbances = Disturbances(
            options.pop("matched_disturbance", None), options.pop("unmatched_disturbance", None)
        )
        on_error = options.pop("on_controller_error", "stop")
        plant, measurement = plant_and_measurement(setup.robot, scenario.plant(setup), feedback="velocity", **options)
        result = simulate(
            controller, setup.duration, q0=setup.q0, v0=setup.trajectory(0.0)[1], plant=plant,
            measurement=measurement, disturbances=disturbances, on_error=on_error,
        )  # fmt: skip
    except (PbsmcError, ValueError, ArithmeticError, RuntimeError) as exc:
        return _failed(label, scenario, f"{type(exc).__name__}: {exc}", time.perf_counter() - start, fields)
    m = result.metrics
    tau = np.asarray(result.tau)
    return RunRecord(
        controller=label,
        scenario=scenario.name,
        status=result.status,
        message=result.message,
        rmse=float(np.sqrt(np.mean(np.square(m.tracking_rmse)))),
        max_error=float(np.max(m.tracking_max_error)),
        chattering=m.chattering_index_total,
        torque_rms=float(np.sqrt(np.mean(np.square(tau)))) if tau.size else float("nan"),
        torque_peak=float(np.max(m.peak_torque)),
        reaching_time=m.reaching_time_max,
        hamiltonian_increases=int(m.hamiltonian_increases),
        wall_time=time.perf_counter() - start,
        torque_rate_peak=float(np.max(m.peak_torque_rate)),
        controller_errors=int(result.controller_errors),
        **fields,
    )


def _run_task(args: tuple) -> RunRecord:
    setup, label, factory, scenario = args
    return run_one(setup, label, factory, scenario)


@dataclass(frozen=True)
class CampaignResult:
    """All records of a campaign, in submission order, and the setup they share."""

    records: tuple[RunRecord, ...]
    setup: CampaignSetup = field(repr=False)

    @property
    def failed(self) -> tuple[RunRecord, ...]:
        """The records of status ``"failed"``: the run raised, or its worker process died."""
        return tuple(r for r in self.records if r.status == FAILED)

    @property
    def skipped(self) -> tuple[RunRecord, ...]:
        """The records of status ``"skipped"``: their scenario cannot run on this install (a missing extra)."""
        return tuple(r for r in self.records if r.status == SKIPPED)

    def without_skipped(self) -> CampaignResult:
        """The same result without the skipped records (what ran)."""
        return CampaignResult(tuple(r for r in self.records if r.status != SKIPPED), self.setup)


def run_campaign(
    setup: CampaignSetup,
    controllers: Sequence[str] | None = None,
    scenarios: Sequence[Scenario] = FULL_SCENARIOS,
    *,
    registry: str = "main",
    discretization: str = "implicit",
    executor: Executor | None = None,
    progress: bool = True,
) -> CampaignResult:
    """Run every controller in every scenario through ``executor`` (default: 2 processes).

    The runs go through :func:`~pbsmc_apps.studies.executors.run_tasks`; the records do not
    depend on the executor (each run's noise seed is in its task), except their wall times.

    Args:
        setup: Shared design (:func:`~pbsmc_apps.studies.campaign.default_setup`).
        controllers: Labels of the ``registry``'s set; default all.
        scenarios: Scenarios to run.
        registry: ``"main"`` (:func:`~pbsmc_apps.studies.campaign.controller_specs`),
            ``"tradeoff"`` (:func:`~pbsmc_apps.studies.campaign.tradeoff_specs`) or
            ``"horizon"`` (:func:`~pbsmc_apps.studies.campaign.horizon_specs`).
        discretization: PBSMC rows of ``"main"`` and ``"tradeoff"``: ``"implicit"``
            (default, with explicit r = 1 as reference) or ``"explicit"`` only.
        executor: Any :class:`concurrent.futures.Executor`
            (:func:`~pbsmc_apps.studies.executors.open_executor`: a process pool or Dask);
            tasks and results are picklable. Default: a local pool of 2 processes.
        progress: Print a progress bar to stderr.

    Returns:
        One record per controller and scenario, controller-major (whatever order the runs
        finish in), failures included: a run that raised past :func:`run_one` or whose
        worker process died is a ``"failed"`` row whose ``message`` names the error
        (``"worker died: ..."``, :class:`~pbsmc_apps.studies.executors.TaskOutcome`) and
        whose ``wall_time`` is nan; :attr:`CampaignResult.failed` lists them. The runs of a
        scenario that cannot run on this install (MuJoCo not installed:
        :meth:`~pbsmc_apps.studies.campaign.Scenario.unavailable`) are not submitted: they are
        ``"skipped"`` rows whose ``message`` says why and how to install it
        (:attr:`CampaignResult.skipped`).

    Raises:
        ParameterError: An unknown registry, discretization or controller label.
    """
    specs = registry_specs(registry, discretization)
    labels = list(specs) if controllers is None else list(controllers)
    unknown = [c for c in labels if c not in specs]
    if unknown:
        raise ParameterError(f"unknown controllers {unknown}; known: {list(specs)}")
    unavailable = unavailable_scenarios(scenarios)
    every = [(setup, label, specs[label], scenario) for label in labels for scenario in scenarios]
    tasks = [task for task in every if task[3].name not in unavailable]
    if executor is None:
        with open_executor(workers=2) as pool:
            outcomes = iter(run_tasks(pool, _run_task, tasks, label="runs", progress=progress))
    else:
        outcomes = iter(run_tasks(executor, _run_task, tasks, label="runs", progress=progress))
    records: list[RunRecord] = []
    for _, label, factory, scenario in every:
        outcome = None if scenario.name in unavailable else next(outcomes)
        if outcome is not None and outcome.ok:
            records.append(cast(RunRecord, outcome.value))
            continue
        fields = law_fields(factory, replace(setup, control_rate=scenario.control_rate))
        if outcome is None:  # not run here: a skipped row saying why
            records.append(_failed(label, scenario, unavailable[scenario.name], 0.0, fields, SKIPPED))
        else:  # it raised past run_one, or its worker died: a failed row naming why
            records.append(_failed(label, scenario, str(outcome.error), math.nan, fields))
    return CampaignResult(tuple(records), setup)
