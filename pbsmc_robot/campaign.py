r"""Comparison campaign: PBSMC against the controllers users would pick instead.

Every controller tracks the same joint trajectory on the same arm, with gains set to the
same nominal bandwidth :math:`\omega` (rad/s), over the same scenarios (exact model,
payload, friction, matched and unmatched disturbances, measurement noise, slower
control). Runs go through any :class:`concurrent.futures.Executor` (a local process pool
by default; a Dask ``distributed.Client.get_executor()`` or a Ray executor works the
same); a run that fails or diverges is recorded with its status, never dropped.

Comparable bandwidth (how the gains are set, :func:`controller_specs`), with
:math:`R_0 = T(q_0)^{-1}` and :math:`M_0 = M(q_0)` at the trajectory's centre:

* PBSMC: :math:`K = \omega R_0` so that on the surface :math:`\dot{\tilde q} = -T K\tilde q
  \approx -\omega\tilde q`; :math:`U = k\|\sigma\|_s^r` with :math:`k` giving the
  reaching speed :math:`\omega`; the factor is the one whose Lambda~ stays positive
  (:func:`pbsmc_robot.feasibility.check_surface` over the trajectory's box).
* KPES (Lemma 1): same K, :math:`U = \tfrac{k}{2}\|\sigma\|^2`, :math:`D_d = \omega I`.
* Computed torque: :math:`K_p = \omega^2`, :math:`K_d = 2\omega` (critically damped).
* PD + gravity: :math:`K_p = \omega^2 \mathrm{diag}(M_0)`, :math:`K_d = 2\omega\,\mathrm{diag}(M_0)`.
* Slotine-Li: :math:`\Lambda = \omega`, :math:`K_d = \omega\,\mathrm{diag}(M_0)`.
* Boundary-layer SMC: :math:`\Lambda = \omega`, switching gain :math:`\omega^2\mathrm{diag}(M_0)\cdot 0.2`
  (N m), boundary layer :math:`\phi = 0.05\omega` (rad/s).
"""

from __future__ import annotations

import copy
import csv
import io
import math
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from pbsmc_robot.controllers import KPESController, PBSMCController
from pbsmc_robot.controllers.baselines import (
    BoundaryLayerSMC,
    ComputedTorqueController,
    PDGravityController,
    SlotineLiController,
)
from pbsmc_robot.defaults import default_joint_trajectory
from pbsmc_robot.exceptions import ParameterError, PbsmcError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import NormPotential, QuadraticPotential
from pbsmc_robot.surfaces import LinearSurface

# ----------------------------------------------------------------------- disturbances


@dataclass(frozen=True)
class StepDisturbance:
    """``d(t) = magnitude`` for ``t >= start`` (picklable), N m."""

    magnitude: np.ndarray
    start: float = 1.0

    def __call__(self, t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.magnitude if t >= self.start else np.zeros_like(self.magnitude)


@dataclass(frozen=True)
class SineDisturbance:
    """``d(t) = amplitude sin(2 pi f t)`` (picklable)."""

    amplitude: np.ndarray
    frequency: float = 2.0

    def __call__(self, t: float, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)


# -------------------------------------------------------------------------- scenarios


@dataclass(frozen=True)
class Scenario:
    """One plant and environment of the campaign.

    Attributes:
        name: Row label.
        payload_fraction: Point mass at the end effector, as a fraction of the arm's mass.
        friction_scale: Factor on the URDF damping of the plant.
        matched: ``None``, ``"step"`` or ``"sine"``: matched torque disturbance d_m.
        unmatched: Add a sinusoidal unmatched disturbance d_um (rad/s) to q_dot.
        noise: Gaussian measurement noise on q and p.
        control_rate: Controller rate, Hz.
    """

    name: str
    payload_fraction: float = 0.0
    friction_scale: float = 1.0
    matched: str | None = None
    unmatched: bool = False
    noise: bool = False
    control_rate: float = 1000.0


FULL_SCENARIOS: tuple[Scenario, ...] = (
    Scenario("exact"),
    Scenario("payload +20%", payload_fraction=0.2),
    Scenario("friction x2", friction_scale=2.0),
    Scenario("matched step", matched="step"),
    Scenario("matched sine", matched="sine"),
    Scenario("unmatched", unmatched=True),
    Scenario("noise", noise=True),
    Scenario("250 Hz", control_rate=250.0),
)
QUICK_SCENARIOS: tuple[Scenario, ...] = (
    Scenario("exact"),
    Scenario("payload +20%", payload_fraction=0.2),
    Scenario("matched step", matched="step"),
    Scenario("250 Hz", control_rate=250.0),
)


# ------------------------------------------------------------------------- controllers


@dataclass(frozen=True)
class CampaignSetup:
    r"""What every run shares: the arm, the trajectory, the bandwidth and the PBSMC design.

    Attributes:
        robot: The controller's model (pickled to workers).
        trajectory: Joint trajectory (picklable).
        q0: Start configuration ``(nq,)`` (on the trajectory).
        bandwidth: :math:`\omega`, rad/s.
        factor: Momentum factor of the PBSMC/KPES laws.
        gains: PBSMC surface gain K ``(nv, nv)``.
        duration: Run length, s.
        disturbance_scale: Matched disturbance magnitude per joint ``(nv,)``, N m.
    """

    robot: RobotModel
    trajectory: Any
    q0: np.ndarray
    bandwidth: float
    factor: str
    gains: np.ndarray
    duration: float
    disturbance_scale: np.ndarray


def default_setup(
    robot: RobotModel, duration: float = 6.0, bandwidth: float = 5.0, amplitude: float = 0.3
) -> CampaignSetup:
    r"""The campaign's default design on ``robot`` (module docstring).

    The trajectory is a joint sinusoid of ``amplitude`` (rad, clipped to 40% of each
    joint's range) about the middle of the joint box; the PBSMC factor is the one for
    which :math:`K = \omega T(q_0)^{-1}` keeps Lambda~ positive over the trajectory box
    (checked with :func:`pbsmc_robot.feasibility.check_surface`, Cholesky preferred).
    """
    # omega_i = 2 pi / period * linspace(0.8, 1.2): period 2 pi gives 0.8 to 1.2 rad/s.
    trajectory, box = default_joint_trajectory(robot, amplitude=amplitude, period=2 * np.pi, fraction=0.4)
    center_offset = 0.5 * (box.lower + box.upper)
    amp = 0.5 * (box.upper - box.lower)
    q_center = trajectory(0.0)[0]
    mass0 = robot.inertia(q_center)
    factor = _feasible_factor(robot, bandwidth, q_center, center_offset, amp)
    gains = bandwidth * robot.momentum_factor_inverse(q_center, factor)
    scale = 0.2 * bandwidth**2 * np.diag(mass0)
    return CampaignSetup(robot, trajectory, q_center, bandwidth, factor, gains, duration, scale)


def _feasible_factor(
    robot: RobotModel, bandwidth: float, q_center: np.ndarray, offset: np.ndarray, amp: np.ndarray
) -> str:
    try:
        from pbsmc_robot.feasibility import check_surface
    except ImportError:  # pragma: no cover - the checker ships with the package
        return "symmetric"
    box = (offset - 1.5 * amp, offset + 1.5 * amp)
    for factor in ("cholesky", "symmetric"):
        gains = bandwidth * robot.momentum_factor_inverse(q_center, factor)
        result = check_surface(robot, LinearSurface(gains), factor=factor, region=box, time_budget=5.0)
        if result.feasible:
            return factor
    return "symmetric"


ControllerFactory = Callable[[CampaignSetup], Any]


def _pbsmc(r: float, s: float) -> ControllerFactory:
    def build(setup: CampaignSetup) -> PBSMCController:
        k = setup.bandwidth * 0.5  # reaching: sigma_dot = -Lambda grad U, Lambda ~ 2 omega
        return PBSMCController(
            setup.robot, setup.trajectory, LinearSurface(setup.gains), NormPotential(k, r, s), factor=setup.factor
        )

    return build


def _kpes(setup: CampaignSetup) -> KPESController:
    return KPESController(
        setup.robot, setup.trajectory, LinearSurface(setup.gains), QuadraticPotential(setup.bandwidth),
        damping=setup.bandwidth, factor=setup.factor,
    )  # fmt: skip


def _mass_diag(setup: CampaignSetup) -> np.ndarray:
    return np.diag(setup.robot.inertia(setup.q0))


def _computed_torque(setup: CampaignSetup) -> ComputedTorqueController:
    w = setup.bandwidth
    return ComputedTorqueController(setup.robot, setup.trajectory, w**2, 2 * w)


def _pd_gravity(setup: CampaignSetup) -> PDGravityController:
    w = setup.bandwidth
    m = _mass_diag(setup)
    return PDGravityController(setup.robot, setup.trajectory, w**2 * m, 2 * w * m)


def _slotine_li(setup: CampaignSetup) -> SlotineLiController:
    w = setup.bandwidth
    return SlotineLiController(setup.robot, setup.trajectory, w, w * _mass_diag(setup))


def _smc(boundary_layer_scale: float = 0.05) -> ControllerFactory:
    def build(setup: CampaignSetup) -> BoundaryLayerSMC:
        w = setup.bandwidth
        return BoundaryLayerSMC(
            setup.robot, setup.trajectory, w, 0.2 * w**2 * _mass_diag(setup), boundary_layer_scale * w
        )

    return build


def controller_specs() -> dict[str, ControllerFactory]:
    """The controllers of the campaign, by table label (module docstring for the gains)."""
    return {
        "PBSMC r=1 s=2": _pbsmc(1.0, 2.0),
        "PBSMC r=1.3 s=2": _pbsmc(1.3, 2.0),
        "KPES (Lemma 1)": _kpes,
        "computed torque": _computed_torque,
        "PD + gravity": _pd_gravity,
        "Slotine-Li": _slotine_li,
        "SMC boundary layer": _smc(0.05),
    }


def tradeoff_specs() -> dict[str, ControllerFactory]:
    """PBSMC over r in {1, 1.1, 1.3, 1.6, 1.9} and s in {1, 2}; SMC over its boundary layer."""
    specs: dict[str, ControllerFactory] = {}
    for s in (1.0, 2.0):
        for r in (1.0, 1.1, 1.3, 1.6, 1.9):
            specs[f"PBSMC r={r:g} s={s:g}"] = _pbsmc(r, s)
    for scale in (0.01, 0.03, 0.1, 0.3, 1.0):
        specs[f"SMC phi={scale:g}w"] = _smc(scale)
    return specs


# ---------------------------------------------------------------------------- running


@dataclass(frozen=True)
class RunRecord:
    """One row of the campaign table (tracking in rad, torques in N m)."""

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


def _plant_for(setup: CampaignSetup, scenario: Scenario) -> RobotModel | None:
    if scenario.payload_fraction == 0.0 and scenario.friction_scale == 1.0:
        return None
    from pbsmc_robot.simulation import perturbed_model

    arm_mass = float(sum(inertia.mass for inertia in setup.robot.model.inertias))
    return perturbed_model(
        setup.robot, payload=scenario.payload_fraction * arm_mass, friction_scale=scenario.friction_scale
    )


def run_one(setup: CampaignSetup, label: str, factory: ControllerFactory, scenario: Scenario) -> RunRecord:
    """Simulate one controller in one scenario; failures become a record, not an exception."""
    from pbsmc_robot.simulation import simulate

    start = time.perf_counter()
    nv = setup.robot.nv
    # A private copy of the arm (and so of its pin.Data) per run: runs may share a process
    # (thread pools) and controllers write into their robot's Pinocchio buffers.
    setup = replace(setup, robot=copy.deepcopy(setup.robot))
    try:
        controller = factory(setup)
        options: dict[str, Any] = {}
        if scenario.matched == "step":
            options["matched_disturbance"] = StepDisturbance(setup.disturbance_scale, 1.0)
        elif scenario.matched == "sine":
            options["matched_disturbance"] = SineDisturbance(setup.disturbance_scale, 2.0)
        if scenario.unmatched:
            options["unmatched_disturbance"] = SineDisturbance(np.full(nv, 0.05), 1.5)
        if scenario.noise:
            options["noise_q"] = 1e-4  # rad, encoder-like
            options["noise_v"] = 1e-3  # rad/s
        result = simulate(
            setup.robot, controller, setup.duration, q0=setup.q0, v0=setup.trajectory(0.0)[1],
            plant=_plant_for(setup, scenario), control_rate=scenario.control_rate, feedback="velocity", **options,
        )  # fmt: skip
    except (PbsmcError, ValueError, ArithmeticError, RuntimeError) as exc:
        nan = float("nan")
        return RunRecord(label, scenario.name, "failed", f"{type(exc).__name__}: {exc}", nan, nan, nan, nan, nan,
                         nan, 0, time.perf_counter() - start)  # fmt: skip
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
    )


def _run_task(args: tuple) -> RunRecord:
    setup, label, factory_name, scenario, registry = args
    factory = (tradeoff_specs() if registry == "tradeoff" else controller_specs())[factory_name]
    return run_one(setup, label, factory, scenario)


@dataclass(frozen=True)
class CampaignResult:
    """All records of a campaign, in submission order."""

    records: tuple[RunRecord, ...]
    setup: CampaignSetup = field(repr=False)

    def table_markdown(self) -> str:
        """Markdown table: one row per controller and scenario."""
        head = (
            "| controller | scenario | status | RMSE [rad] | max err [rad] | chattering [N m/s] "
            "| RMS tau [N m] | peak tau [N m] |"
        )
        lines = [head, "|" + " --- |" * 8]
        for r in self.records:
            lines.append(
                f"| {r.controller} | {r.scenario} | {r.status} | {_fmt(r.rmse)} | {_fmt(r.max_error)} | "
                f"{_fmt(r.chattering)} | {_fmt(r.torque_rms)} | {_fmt(r.torque_peak)} |"
            )
        return "\n".join(lines)

    def table_csv(self) -> str:
        """CSV of every field of every record."""
        buffer = io.StringIO()
        names = list(asdict(self.records[0]).keys()) if self.records else []
        writer = csv.DictWriter(buffer, fieldnames=names)
        writer.writeheader()
        for r in self.records:
            writer.writerow(asdict(r))
        return buffer.getvalue()


def _fmt(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.3g}"


def run_campaign(
    setup: CampaignSetup,
    controllers: Sequence[str] | None = None,
    scenarios: Sequence[Scenario] = FULL_SCENARIOS,
    *,
    registry: str = "main",
    executor: Executor | None = None,
    progress: bool = True,
) -> CampaignResult:
    """Run every controller in every scenario through ``executor`` (default: 2 processes).

    Args:
        setup: Shared design (:func:`default_setup`).
        controllers: Labels from :func:`controller_specs` (or :func:`tradeoff_specs` with
            ``registry="tradeoff"``); default all.
        scenarios: Scenarios to run.
        registry: ``"main"`` or ``"tradeoff"``.
        executor: Any :class:`concurrent.futures.Executor`; tasks and results are picklable.
        progress: Print a progress bar to stderr.
    """
    specs = tradeoff_specs() if registry == "tradeoff" else controller_specs()
    labels = list(specs) if controllers is None else list(controllers)
    unknown = [c for c in labels if c not in specs]
    if unknown:
        raise ParameterError(f"unknown controllers {unknown}; known: {list(specs)}")
    tasks = [(setup, label, label, scenario, registry) for label in labels for scenario in scenarios]
    own = executor is None
    pool: Executor = ProcessPoolExecutor(max_workers=2) if executor is None else executor
    records: list[RunRecord | None] = [None] * len(tasks)
    try:
        futures = {pool.submit(_run_task, task): i for i, task in enumerate(tasks)}
        for done, future in enumerate(as_completed(futures), start=1):
            i = futures[future]
            try:
                records[i] = future.result()
            except Exception as exc:  # noqa: BLE001 - a worker crash is a table row, not a lost run
                _, label, _, scenario, _ = tasks[i]
                nan = float("nan")
                records[i] = RunRecord(label, scenario.name, "failed", f"worker: {type(exc).__name__}: {exc}",
                                       nan, nan, nan, nan, nan, nan, 0, 0.0)  # fmt: skip
            if progress:
                _progress(done, len(tasks))
    finally:
        if own:
            pool.shutdown()
    return CampaignResult(tuple(r for r in records if r is not None), setup)


def _progress(done: int, total: int, width: int = 30) -> None:
    filled = int(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} runs")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def with_duration(setup: CampaignSetup, duration: float) -> CampaignSetup:
    """The same setup with another run length."""
    return replace(setup, duration=duration)


__all__ = [
    "FULL_SCENARIOS",
    "QUICK_SCENARIOS",
    "CampaignResult",
    "CampaignSetup",
    "RunRecord",
    "Scenario",
    "SineDisturbance",
    "StepDisturbance",
    "controller_specs",
    "default_setup",
    "run_campaign",
    "run_one",
    "tradeoff_specs",
    "with_duration",
]
