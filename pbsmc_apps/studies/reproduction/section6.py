r"""Section 6 of the paper: the planar arm on a circle, two potentials, simulated.

Setup (the paper's): the two-link horizontal arm of Table 1
(:func:`pbsmc_robot.bundled.planar_arm`, ``urdf/planar_2dof.urdf``), the tip on the
circle :math:`x^d = 1 + 0.5\cos t`, :math:`y^d = 0.5\sin t` through the paper's inverse
kinematics (:class:`~pbsmc_robot.trajectories.PlanarCircleTrajectory`), the Cholesky factor T(q),
:math:`\sigma = K\tilde q + \tilde\eta` with :math:`K = [[2, 0], [2, 2]]`,
:math:`q(0) = p(0) = 0`, and the potentials ``Ex_s-norm_powered_r``
:math:`U = 2\|\sigma\|_2^{1.3}` (a) and ``Ex_1-norm_powered_1`` :math:`U = 2\|\sigma\|_1` (b),
each run at every requested control rate (erratum 3 of ``docs/math.md``: the reaching time
is reported as simulated, not tuned), with the paper's law sampled as printed
(``ExplicitStep(h)``) and, side by side, with the implicit reaching step
(``ImplicitStep(h)``, h = 1/control rate; ``docs/math.md``, "Sampled-time
implementation: the implicit reaching step").

:func:`reaching_time_bound` is the finite-time estimate of Theorem ``thm_tracking``
(``inequarity_dot_U``) for the norm potentials, against which the simulated reaching
times are checked.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pbsmc_apps.exit_codes import verdict_record
from pbsmc_apps.studies.reproduction.verdicts import ZERO_FRACTION
from pbsmc_robot._json import finite_or_none
from pbsmc_robot.bundled import PAPER_GAINS, planar_arm
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.discretization import ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.potentials import NormPotential
from pbsmc_robot.simulation.plant import PinocchioPlant
from pbsmc_robot.simulation.result import SimulationResult
from pbsmc_robot.simulation.simulator import simulate
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.trajectories import PlanarCircleTrajectory


@dataclass(frozen=True)
class PaperCase:
    r"""One potential of Section 6.

    Attributes:
        panel: Figure panel letter, ``"a"`` or ``"b"``.
        label: The paper's equation label of the potential.
        k, r, s: :math:`U = k\|\sigma\|_s^r`.
    """

    panel: str
    label: str
    k: float
    r: float
    s: float

    @property
    def potential(self) -> NormPotential:
        """The potential object."""
        return NormPotential(self.k, self.r, self.s)

    @property
    def title(self) -> str:
        """Panel title in matplotlib mathtext, e.g. ``(a) U = 2||sigma||_2^1.3``."""
        norm = rf"\|\sigma\|_{{{self.s:g}}}"
        power = "" if self.r == 1.0 else f"^{{{self.r:g}}}"
        return rf"({self.panel}) $U(\sigma) = {self.k:g}{norm}{power}$ (r = {self.r:g}, s = {self.s:g})"

    @property
    def text(self) -> str:
        """Plain-text name, e.g. ``U = 2 ||sigma||_2^1.3``."""
        power = "" if self.r == 1.0 else f"^{self.r:g}"
        return f"U = {self.k:g} ||sigma||_{self.s:g}{power}"


PAPER_CASES = (
    PaperCase("a", "Ex_s-norm_powered_r", 2.0, 1.3, 2.0),
    PaperCase("b", "Ex_1-norm_powered_1", 2.0, 1.0, 1.0),
)
"""The two potentials of Section 6: panels (a) and (b) of every figure."""

PAPER_REACHING_TIME = 1.0
"""The paper's reaching time, 'sigma converges to zero at t ~ 1.0' (erratum 3), s."""

DEFAULT_RATES = (1000.0, 10000.0)
"""Control rates of the default reproduction, Hz: the library default and ten times faster."""

DISCRETIZATIONS = ("explicit", "implicit")
"""The laws run for every potential and rate: the paper's as printed, and the implicit step."""


@dataclass(frozen=True)
class PaperRun:
    r"""One simulated case at one control rate.

    Attributes:
        case: The potential.
        control_rate: Hz.
        result: The simulation.
        sigma0_potential: :math:`U(\sigma(0))`.
        lambda_min: Smallest eigenvalue of :math:`\tilde\Lambda` along the run.
        reaching_time_bound: :func:`reaching_time_bound` with these, s.
        discretization: ``"explicit"`` (the paper's law as printed) or ``"implicit"``.
        horizon: h' of the implicit law, s (None for explicit).
        disturbance_gain: alpha of the implicit law's disturbance estimate (None for explicit).
    """

    case: PaperCase
    control_rate: float
    result: SimulationResult
    sigma0_potential: float
    lambda_min: float
    reaching_time_bound: float
    discretization: str = "explicit"
    horizon: float | None = None
    disturbance_gain: float | None = None

    @property
    def settled(self) -> np.ndarray:
        """Mask of the samples at and after the settling time of the metrics (half the run)."""
        res = self.result
        return res.t >= res.t[0] + res.metrics.settling_time

    def as_dict(self) -> dict:
        """JSON-ready record of the run (setup, theory, summary and metrics).

        Besides the metrics of the simulation: ``sigma_final`` (|sigma_i| at the last
        sample), ``sigma_residual`` (max |sigma_i| from the settling time on) and
        ``torque_variation_settled`` (total variation of u per second from the settling time
        on, summed over the joints, N m/s), ``torque_jump_max`` (the largest change of one
        joint's torque from one sample to the next, N m) and ``torque_jump_time`` (the sample
        it starts from, s; None with fewer than two samples).
        """
        res = self.result
        settled = self.settled
        abs_sigma = np.abs(res.sigma)
        jumps = np.abs(np.diff(res.tau, axis=0))
        k_jump = int(np.argmax(np.max(jumps, axis=1))) if jumps.shape[0] else None
        return {
            "panel": self.case.panel,
            "discretization": self.discretization,
            "period": 1.0 / self.control_rate,
            "horizon": self.horizon,
            "disturbance_gain": self.disturbance_gain,
            "potential": self.case.text,
            "label": self.case.label,
            "k": self.case.k,
            "r": self.case.r,
            "s": self.case.s,
            "control_rate": self.control_rate,
            "potential_at_t0": self.sigma0_potential,
            "lambda_min_along_run": self.lambda_min,
            "reaching_time_bound": finite_or_none(self.reaching_time_bound),
            "desired_range": [float(x) for x in np.ptp(res.q_d, axis=0)],
            "sigma_final": [float(x) for x in abs_sigma[-1]],
            "sigma_residual": [float(x) for x in np.max(abs_sigma[settled], axis=0)],
            "torque_variation_settled": torque_variation(res.t[settled], res.tau[settled]),
            "torque_jump_max": float(np.max(jumps)) if k_jump is not None else 0.0,
            "torque_jump_time": float(res.t[k_jump] - res.t[0]) if k_jump is not None else None,
            **res.summary(),
            "verdict": None if res.verdict is None else verdict_record(res.verdict),  # with the command's exit code
        }


def torque_variation(t: np.ndarray, tau: np.ndarray) -> float:
    """Total variation of the sampled torques per second, summed over the joints, N m/s (0 if < 2 samples)."""
    if len(t) < 2:
        return 0.0
    return float(np.sum(np.abs(np.diff(tau, axis=0))) / (t[-1] - t[0]))


def time_within(t: np.ndarray, sigma: np.ndarray, tolerance: np.ndarray) -> list[float]:
    """Per component, the first sample time from which ``|sigma_i| <= tolerance_i`` holds to the end.

    Returns:
        Times relative to ``t[0]``, s; ``inf`` where the last sample is outside.
    """
    inside = np.abs(sigma) <= np.asarray(tolerance, dtype=float)
    out = []
    for i in range(inside.shape[1]):
        outside = np.flatnonzero(~inside[:, i])
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] + 1 < len(t):
            out.append(float(t[outside[-1] + 1] - t[0]))
        else:
            out.append(math.inf)
    return out


def run_records(runs: list[PaperRun] | tuple[PaperRun, ...], zero_fraction: float = ZERO_FRACTION) -> list[dict]:
    """The runs' JSON records; an implicit run's also compares it with its explicit twin.

    An implicit record whose explicit run (same potential and rate) is among ``runs`` gets
    ``zero_tolerance`` (``zero_fraction`` times the explicit sliding band of each sigma_i)
    and ``reaching_time_to_zero`` (:func:`time_within` that tolerance; None: not reached).
    """
    records = [run.as_dict() for run in runs]
    for run, rec in zip(runs, records, strict=True):
        if run.discretization != "implicit":
            continue
        twin = next(
            (o for o in runs if o.discretization == "explicit" and o.case == run.case
             and o.control_rate == run.control_rate),
            None,
        )  # fmt: skip
        if twin is None:
            continue
        tol = zero_fraction * np.asarray(twin.result.metrics.sliding_band, dtype=float)
        if not np.all(np.isfinite(tol)):
            continue
        rec["zero_tolerance"] = [float(x) for x in tol]
        rec["reaching_time_to_zero"] = [finite_or_none(x) for x in time_within(run.result.t, run.result.sigma, tol)]
    return records


def reaching_time_bound(potential: NormPotential, sigma0: np.ndarray, lambda_min: float) -> float:
    r"""Finite-time bound on the reaching time of :math:`U = k\|\sigma\|_s^r` under ``DotSigma``.

    Along :math:`\dot\sigma = -\tilde\Lambda\nabla U`,
    :math:`\dot U = -\nabla U^\top\tilde\Lambda\nabla U \le -\lambda\|\nabla U\|_2^2` with
    :math:`\lambda = \min\lambda_{\min}(\tilde\Lambda)`. The dual norm of the gradient is
    :math:`\|\nabla U\|_{s^*} = k r\|\sigma\|_s^{r-1}` and
    :math:`\|x\|_2 \ge c\,\|x\|_{s^*}` with :math:`c = \min(1, n^{1/s - 1/2})`, so with
    :math:`\beta = 2(r-1)/r < 1` (Assumption ``asm_U``, ``inequarity_dot_U``):

    .. math::
        \dot U \le -\lambda c^2 r^2 k^{2-\beta} U^\beta
        \quad\Rightarrow\quad
        t_{reach} \le \frac{U(0)^{1-\beta}}{(1-\beta)\,\lambda c^2 r^2 k^{2-\beta}} .

    Args:
        potential: The norm potential.
        sigma0: :math:`\sigma(0)`, ``(n,)``.
        lambda_min: :math:`\lambda > 0`.

    Returns:
        The bound, s (``inf`` if ``lambda_min <= 0``).
    """
    if not isinstance(potential, NormPotential):
        raise ParameterError(f"the bound is for NormPotential, got {type(potential).__name__}")
    k, r, s = potential.k, potential.r, potential.s
    if not lambda_min > 0.0:
        return math.inf
    n = np.asarray(sigma0).size
    c = min(1.0, n ** (1.0 / s - 0.5))  # 1/s = 0 for s = inf
    beta = 2.0 * (r - 1.0) / r
    u0 = float(potential.value(np.asarray(sigma0, dtype=float)))
    return u0 ** (1.0 - beta) / ((1.0 - beta) * lambda_min * c * c * r * r * k ** (2.0 - beta))


def run_case(
    case: PaperCase,
    duration: float,
    control_rate: float,
    plant_oversampling: int = 5,
    discretization: str = "explicit",
) -> PaperRun:
    """Simulate one potential of Section 6 at one control rate (plant ``plant_oversampling`` x faster).

    ``discretization="implicit"`` runs the implicit law with period 1/control_rate and the
    controller's default horizon (= period) and disturbance gain.
    """
    robot = planar_arm()
    period = 1.0 / control_rate
    step = ImplicitStep(period) if discretization == ImplicitStep.name else ExplicitStep(period)
    controller = PBSMCController(
        robot,
        PlanarCircleTrajectory(),
        LinearSurface(PAPER_GAINS),
        case.potential,
        factor="cholesky",
        discretization=step,
    )
    result = simulate(
        controller,
        duration,
        q0=np.zeros(robot.nq),
        v0=np.zeros(robot.nv),
        plant=PinocchioPlant(robot, plant_rate=plant_oversampling * control_rate),
    )
    lam = float(np.nanmin(result.lambda_min))
    sigma0 = result.sigma[0]
    return PaperRun(
        case=case,
        control_rate=float(control_rate),
        result=result,
        sigma0_potential=float(case.potential.value(sigma0)),
        lambda_min=lam,
        reaching_time_bound=reaching_time_bound(case.potential, sigma0, lam),
        discretization=discretization,
        horizon=step.horizon if isinstance(step, ImplicitStep) else None,
        disturbance_gain=step.disturbance_gain if isinstance(step, ImplicitStep) else None,
    )


def run_section6(
    duration: float = 10.0,
    control_rates: tuple[float, ...] = DEFAULT_RATES,
    plant_oversampling: int = 5,
    discretizations: tuple[str, ...] = DISCRETIZATIONS,
    progress: Callable[[str], None] | None = None,
) -> list[PaperRun]:
    """Both potentials at every control rate with every law, in the order (rate, law, case).

    ``progress``, if given, gets one line as each run starts (``"run 1 of 8: (a) U = ..., explicit
    law, 1000 Hz, 10 s ..."``).

    Raises:
        ParameterError: No rate, no or an unknown discretization, or a non-positive duration.
    """
    rates = tuple(float(r) for r in control_rates)
    if not rates:
        raise ParameterError("give at least one control rate")
    if not duration > 0.0:
        raise ParameterError(f"duration must be positive, got {duration!r}")
    laws = tuple(dict.fromkeys(discretizations))
    if not laws or any(d not in DISCRETIZATIONS for d in laws):
        raise ParameterError(f"discretizations must be among {DISCRETIZATIONS}, got {discretizations!r}")
    plan = [(rate, law, case) for rate in rates for law in laws for case in PAPER_CASES]
    runs = []
    for i, (rate, law, case) in enumerate(plan, start=1):
        if progress is not None:
            progress(f"run {i} of {len(plan)}: ({case.panel}) {case.text}, {law} law, {rate:g} Hz, {duration:g} s ...")
        runs.append(run_case(case, duration, rate, plant_oversampling, law))
    return runs
