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
  (:func:`pbsmc_robot.feasibility.check_surface` over the trajectory's box). Sampled
  ``"implicit"`` by default (the proximal reaching step, docs/math.md, "Sampled-time
  implementation: the implicit reaching step", with period h = 1 / the scenario's control
  rate, horizon h' and disturbance-estimate gain alpha); explicit r = 1 stays as the
  reference row (:func:`controller_specs`).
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
from pbsmc_robot.controllers.pbsmc import DEFAULT_DISTURBANCE_GAIN, DISCRETIZATIONS
from pbsmc_robot.exceptions import ParameterError, PbsmcError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import NormPotential, QuadraticPotential
from pbsmc_robot.studies.defaults import default_joint_trajectory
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
    Scenario("noise", noise=True),
    Scenario("250 Hz", control_rate=250.0),
)
"""The ``--quick`` set; it keeps the noise scenario, where the horizon sweep runs."""

NOISE_SCENARIO = Scenario("noise", noise=True)
"""The scenario of the horizon sweep (:func:`horizon_specs`)."""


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
        control_rate: Controller rate of the run, Hz; :func:`run_one` sets it to the
            scenario's, so an implicit PBSMC is built with ``period = 1 / control_rate``.
    """

    robot: RobotModel
    trajectory: Any
    q0: np.ndarray
    bandwidth: float
    factor: str
    gains: np.ndarray
    duration: float
    disturbance_scale: np.ndarray
    control_rate: float = 1000.0

    @property
    def control_period(self) -> float:
        """``1 / control_rate``, s."""
        return 1.0 / self.control_rate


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
    from pbsmc_robot.feasibility import check_surface

    box = (offset - 1.5 * amp, offset + 1.5 * amp)
    for factor in ("cholesky", "symmetric"):
        gains = bandwidth * robot.momentum_factor_inverse(q_center, factor)
        result = check_surface(robot, LinearSurface(gains), factor=factor, region=box, time_budget=5.0)
        if result.feasible:
            return factor
    return "symmetric"


ControllerFactory = Callable[[CampaignSetup], Any]


@dataclass(frozen=True)
class PBSMCFactory:
    r"""A PBSMC of the campaign: ``U = k ||sigma||_s^r`` with ``k = omega / 2``, sampled explicit or implicit.

    Picklable (runs go to worker processes). The implicit law gets ``period =
    setup.control_period`` (so a scenario at another control rate gets its own period),
    ``horizon = horizon_periods * period`` and ``disturbance_gain`` (None: the library's
    default alpha).
    """

    r: float
    s: float = 2.0
    discretization: str = "implicit"
    horizon_periods: float = 1.0
    disturbance_gain: float | None = None

    def __post_init__(self) -> None:
        if self.discretization not in DISCRETIZATIONS:
            raise ParameterError(f"discretization must be one of {DISCRETIZATIONS}, got {self.discretization!r}")

    def __call__(self, setup: CampaignSetup) -> PBSMCController:
        k = setup.bandwidth * 0.5  # reaching: sigma_dot = -Lambda grad U, Lambda ~ 2 omega
        options: dict[str, Any] = {}
        if self.discretization == "implicit":
            h = setup.control_period
            options = {"discretization": "implicit", "period": h, "horizon": self.horizon_periods * h,
                       "disturbance_gain": self.disturbance_gain}  # fmt: skip
        return PBSMCController(
            setup.robot, setup.trajectory, LinearSurface(setup.gains), NormPotential(k, self.r, self.s),
            factor=setup.factor, **options,
        )  # fmt: skip

    def fields(self, period: float) -> dict[str, Any]:
        """The record fields of this law at control period ``period`` (s)."""
        implicit = self.discretization == "implicit"
        gain = DEFAULT_DISTURBANCE_GAIN if self.disturbance_gain is None else float(self.disturbance_gain)
        return {
            "discretization": self.discretization, "r": float(self.r), "s": float(self.s),
            "horizon": self.horizon_periods * period if implicit else math.nan,
            "disturbance_gain": gain if implicit else math.nan,
        }  # fmt: skip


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


@dataclass(frozen=True)
class SMCFactory:
    """Boundary-layer SMC with layer ``phi = boundary_layer_scale * omega`` (picklable)."""

    boundary_layer_scale: float = 0.05

    def __call__(self, setup: CampaignSetup) -> BoundaryLayerSMC:
        w = setup.bandwidth
        return BoundaryLayerSMC(
            setup.robot, setup.trajectory, w, 0.2 * w**2 * _mass_diag(setup), self.boundary_layer_scale * w
        )


def _smc(boundary_layer_scale: float = 0.05) -> SMCFactory:
    return SMCFactory(boundary_layer_scale)


KPES_LABEL = "KPES (Lemma 1)"
"""Label of the smooth-potential law on PBSMC's surface and factor."""


def pbsmc_label(r: float, s: float, discretization: str) -> str:
    """Table label of a PBSMC row of the main campaign and of the r / s sweep."""
    return f"PBSMC r={r:g} s={s:g} {discretization}"


def controller_specs(discretization: str = "implicit") -> dict[str, ControllerFactory]:
    """The controllers of the campaign, by table label (module docstring for the gains).

    ``"implicit"`` (default): implicit PBSMC r = 1 and r = 1.3 (s = 2, h' = h, default
    alpha) and explicit r = 1 as the reference; ``"explicit"``: explicit r = 1 and r = 1.3.
    """
    if discretization not in DISCRETIZATIONS:
        raise ParameterError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
    pbsmc = [(1.0, "explicit"), (1.0, "implicit"), (1.3, "implicit")]
    if discretization == "explicit":
        pbsmc = [(1.0, "explicit"), (1.3, "explicit")]
    specs: dict[str, ControllerFactory] = {pbsmc_label(r, 2.0, d): PBSMCFactory(r, 2.0, d) for r, d in pbsmc}
    specs.update({
        KPES_LABEL: _kpes,
        "computed torque": _computed_torque,
        "PD + gravity": _pd_gravity,
        "Slotine-Li": _slotine_li,
        "SMC boundary layer": _smc(0.05),
    })  # fmt: skip
    return specs


TRADEOFF_EXPONENTS = (1.0, 1.1, 1.3, 1.6, 1.9)
"""The r of the r / s sweep (s in {1, 2})."""
BOUNDARY_LAYERS = (0.01, 0.03, 0.1, 0.3, 1.0)
"""The boundary layers of the SMC sweep, in units of omega."""


def tradeoff_specs(discretization: str = "implicit") -> dict[str, ControllerFactory]:
    """PBSMC over r in :data:`TRADEOFF_EXPONENTS` and s in {1, 2}; SMC over its boundary layer.

    ``"implicit"`` (default) sweeps the implicit and the explicit law (before and after);
    ``"explicit"`` the explicit law only.
    """
    if discretization not in DISCRETIZATIONS:
        raise ParameterError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")
    laws = ("explicit", "implicit") if discretization == "implicit" else ("explicit",)
    specs: dict[str, ControllerFactory] = {}
    for law in laws:
        for s in (1.0, 2.0):
            for r in TRADEOFF_EXPONENTS:
                specs[pbsmc_label(r, s, law)] = PBSMCFactory(r, s, law)
    for scale in BOUNDARY_LAYERS:
        specs[f"SMC phi={scale:g}w"] = _smc(scale)
    return specs


HORIZON_PERIODS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
"""The horizons h' / h of the horizon sweep."""
HORIZON_DISTURBANCE_GAINS = (DEFAULT_DISTURBANCE_GAIN, 0.1, 0.05, 0.0)
"""The disturbance-estimate gains alpha of the horizon sweep (the default first; 0: estimate off)."""


def horizon_specs(
    r: float = 1.0,
    s: float = 2.0,
    horizons: Sequence[float] = HORIZON_PERIODS,
    gains: Sequence[float] = HORIZON_DISTURBANCE_GAINS,
) -> dict[str, ControllerFactory]:
    """Implicit PBSMC over the horizon h' (in periods h) and the estimate gain alpha.

    The 1/h' gain of the implicit step near sigma = 0 passes measurement noise into the
    torque; a longer horizon and a smaller alpha pass less of it and reject disturbances
    more slowly. Run under :data:`NOISE_SCENARIO` (and the matched step, for the cost).
    """
    return {
        f"PBSMC r={r:g} s={s:g} implicit h'={n:g}h alpha={a:g}": PBSMCFactory(r, s, "implicit", float(n), float(a))
        for a in gains
        for n in horizons
    }


REGISTRIES = ("main", "tradeoff", "horizon")
"""Named controller sets of :func:`run_campaign`."""


def registry_specs(registry: str = "main", discretization: str = "implicit") -> dict[str, ControllerFactory]:
    """The controller set ``registry`` (:data:`REGISTRIES`) for ``discretization``."""
    if registry == "main":
        return controller_specs(discretization)
    if registry == "tradeoff":
        return tradeoff_specs(discretization)
    if registry == "horizon":
        return horizon_specs()
    raise ParameterError(f"registry must be one of {REGISTRIES}, got {registry!r}")


# ---------------------------------------------------------------------------- running


@dataclass(frozen=True)
class RunRecord:
    """One row of the campaign table (tracking in rad, torques in N m).

    The last fields are the law's parameters, so rows can be found by parameters rather
    than by label: ``discretization`` (``"explicit"``/``"implicit"`` for PBSMC, ``""``
    otherwise), the potential's ``r`` and ``s``, the implicit step's ``horizon`` h' (s)
    and ``disturbance_gain`` alpha (nan for the others), and the ``control_period`` h (s).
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

    @property
    def horizon_periods(self) -> float:
        """The horizon in control periods, h' / h (nan unless implicit)."""
        return self.horizon / self.control_period


def law_fields(factory: ControllerFactory, controller: Any, period: float) -> dict[str, Any]:
    """The parameter fields of a record: read from the built controller, else from the factory."""
    fields: dict[str, Any] = {"control_period": period}
    if isinstance(controller, PBSMCController):
        potential = controller.potential
        implicit = controller.discretization == "implicit"
        fields.update(
            discretization=controller.discretization,
            r=float(getattr(potential, "r", math.nan)), s=float(getattr(potential, "s", math.nan)),
            horizon=float(controller.horizon) if implicit else math.nan,  # type: ignore[arg-type]
            disturbance_gain=float(controller.disturbance_gain) if implicit else math.nan,  # type: ignore[arg-type]
        )  # fmt: skip
    elif controller is None and isinstance(factory, PBSMCFactory):
        fields.update(factory.fields(period))
    return fields


def build_controller(setup: CampaignSetup, factory: ControllerFactory, scenario: Scenario) -> Any:
    """``factory`` applied to ``setup`` at the scenario's control rate (the implicit period follows it)."""
    return factory(replace(setup, control_rate=scenario.control_rate))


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
    setup = replace(setup, robot=copy.deepcopy(setup.robot), control_rate=scenario.control_rate)
    period = setup.control_period
    controller = None
    try:
        controller = build_controller(setup, factory, scenario)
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
                         nan, 0, time.perf_counter() - start, **law_fields(factory, controller, period))  # fmt: skip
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
        **law_fields(factory, controller, period),
    )


def _run_task(args: tuple) -> RunRecord:
    setup, label, factory, scenario = args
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
    discretization: str = "implicit",
    executor: Executor | None = None,
    progress: bool = True,
) -> CampaignResult:
    """Run every controller in every scenario through ``executor`` (default: 2 processes).

    Args:
        setup: Shared design (:func:`default_setup`).
        controllers: Labels of the ``registry``'s set; default all.
        scenarios: Scenarios to run.
        registry: ``"main"`` (:func:`controller_specs`), ``"tradeoff"``
            (:func:`tradeoff_specs`) or ``"horizon"`` (:func:`horizon_specs`).
        discretization: PBSMC rows of ``"main"`` and ``"tradeoff"``: ``"implicit"``
            (default, with explicit r = 1 as reference) or ``"explicit"`` only.
        executor: Any :class:`concurrent.futures.Executor`; tasks and results are picklable.
        progress: Print a progress bar to stderr.
    """
    specs = registry_specs(registry, discretization)
    labels = list(specs) if controllers is None else list(controllers)
    unknown = [c for c in labels if c not in specs]
    if unknown:
        raise ParameterError(f"unknown controllers {unknown}; known: {list(specs)}")
    tasks = [(setup, label, specs[label], scenario) for label in labels for scenario in scenarios]
    own = executor is None
    pool: Executor = ProcessPoolExecutor(max_workers=2) if executor is None else executor
    records: list[RunRecord | None] = [None] * len(tasks)
    try:
        futures = {pool.submit(_run_task, task): i for i, task in enumerate(tasks)}
        for done, future in enumerate(as_completed(futures), start=1):
            i = futures[future]
            try:
                records[i] = future.result()
            except Exception as exc:
                _, label, factory, scenario = tasks[i]
                nan = float("nan")
                records[i] = RunRecord(label, scenario.name, "failed", f"worker: {type(exc).__name__}: {exc}",
                                       nan, nan, nan, nan, nan, nan, 0, 0.0,
                                       **law_fields(factory, None, 1.0 / scenario.control_rate))  # fmt: skip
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
    "BOUNDARY_LAYERS",
    "FULL_SCENARIOS",
    "HORIZON_DISTURBANCE_GAINS",
    "HORIZON_PERIODS",
    "KPES_LABEL",
    "NOISE_SCENARIO",
    "QUICK_SCENARIOS",
    "REGISTRIES",
    "TRADEOFF_EXPONENTS",
    "CampaignResult",
    "CampaignSetup",
    "PBSMCFactory",
    "RunRecord",
    "SMCFactory",
    "Scenario",
    "SineDisturbance",
    "StepDisturbance",
    "build_controller",
    "controller_specs",
    "default_setup",
    "horizon_specs",
    "law_fields",
    "pbsmc_label",
    "registry_specs",
    "run_campaign",
    "run_one",
    "tradeoff_specs",
    "with_duration",
]
