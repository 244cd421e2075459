r"""The controllers of the campaign: their gains at one nominal bandwidth, their factories and registries.

Every controller's gains are set to the same nominal bandwidth :math:`\omega` (rad/s),
with :math:`R_0 = T(q_0)^{-1}` and :math:`M_0 = M(q_0)` at the trajectory's centre:

* PBSMC: :math:`K = \omega R_0` so that on the surface :math:`\dot{\tilde q} = -T K\tilde q
  \approx -\omega\tilde q`; :math:`U = k\|\sigma\|_s^r` with :math:`k = \omega / 2` giving
  the reaching speed :math:`\omega`; the factor is the one whose Lambda~ stays positive
  (:func:`feasible_factor`). Sampled ``"implicit"`` by default (the proximal reaching
  step, docs/math.md, "Sampled-time implementation: the implicit reaching step", with
  period h = 1 / the scenario's control rate, horizon h' and disturbance-estimate gain
  alpha); explicit r = 1 stays as the reference row (:func:`controller_specs`).
* KPES (Lemma 1): same K, :math:`U = \tfrac{k}{2}\|\sigma\|^2` with :math:`k = \omega`,
  :math:`D_d = \omega I`.
* Computed torque: :math:`K_p = \omega^2`, :math:`K_d = 2\omega` (critically damped).
* Computed torque with integral action (``"ct-integral"``): the triple pole :math:`(s + \omega)^3`,
  :math:`K_p = 3\omega^2`, :math:`K_d = 3\omega`, :math:`K_i = \omega^3`; anti-windup by conditional
  integration (:class:`~pbsmc_robot.controllers.computed_torque.ComputedTorqueIntegral`).
* Computed torque with the momentum observer (``"ct-gmo"``): computed torque's :math:`K_p, K_d`
  and :math:`K_O = 10\,\omega` (:class:`~pbsmc_robot.controllers.computed_torque.ComputedTorqueGMO`).
* PD + gravity: the sampled rule of :func:`~pbsmc_robot.controllers.pd_gravity.pd_gravity_gains`
  (critically damped at each joint's largest inertia over its range,
  :math:`h\lambda_{max}(M^{-1}K_d) \le 0.5` at the control period h); ``rule="diag_m0"`` keeps
  the former :math:`K_p = \omega^2 \mathrm{diag}(M_0)`, :math:`K_d = 2\omega\,\mathrm{diag}(M_0)`,
  which diverges on the Panda at :math:`\omega \ge 10` rad/s with the franka-like sensor.
* Slotine-Li: :math:`\Lambda = \omega`, :math:`K_d = \omega\,\mathrm{diag}(M_0)`.
* Boundary-layer SMC: :math:`\Lambda = \omega`, switching gain :math:`0.2\,\omega^2\mathrm{diag}(M_0)`
  (N m), boundary layer :math:`\phi = 0.05\omega` (rad/s).

A factory (:class:`CampaignFactory`) builds its controller from a
:class:`~pbsmc_apps.studies.campaign.scenarios.CampaignSetup` and names its ``family``
(:data:`FAMILIES`) and its ``params``; every record of the campaign carries both, so
tables and verdicts never read a label. Factories are frozen dataclasses: they pickle to
worker processes and compare by value.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
from pbsmc_robot.controllers.computed_torque import ComputedTorqueController, ComputedTorqueGMO, ComputedTorqueIntegral
from pbsmc_robot.controllers.kpes import KPESController
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.controllers.pd_gravity import PD_MARGIN, PD_SAMPLES, PDGravityController
from pbsmc_robot.controllers.slotine_li import SlotineLiController
from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN, ExplicitStep, ImplicitStep
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import NormPotential, QuadraticPotential
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.transform import MomentumTransform

if TYPE_CHECKING:
    from pbsmc_apps.studies.campaign.scenarios import CampaignSetup

Params = dict[str, float | str]
"""A law's parameters by name: numbers (units in each factory's ``params``) and words."""

# ----------------------------------------------------------------------------- families

PBSMC_FAMILY = "pbsmc"
KPES_FAMILY = "kpes"
COMPUTED_TORQUE_FAMILY = "computed_torque"
CT_INTEGRAL_FAMILY = "ct_integral"
CT_GMO_FAMILY = "ct_gmo"
PD_GRAVITY_FAMILY = "pd_gravity"
SLOTINE_LI_FAMILY = "slotine_li"
SMC_FAMILY = "smc"
CUSTOM_FAMILY = "custom"
"""The family of a factory that is not a :class:`CampaignFactory` (a plain callable)."""
FAMILIES = (
    PBSMC_FAMILY,
    KPES_FAMILY,
    COMPUTED_TORQUE_FAMILY,
    CT_INTEGRAL_FAMILY,
    CT_GMO_FAMILY,
    PD_GRAVITY_FAMILY,
    SLOTINE_LI_FAMILY,
    SMC_FAMILY,
    CUSTOM_FAMILY,
)
"""Every ``RunRecord.family``: the control law a row ran, whatever its label."""

# ------------------------------------------------------------------------- the surface


def surface_gains(robot: RobotModel, bandwidth: float, q_center: np.ndarray, factor: str) -> np.ndarray:
    r"""PBSMC's surface gain :math:`K = \omega\,T(q_0)^{-1}` ``(nv, nv)`` for the momentum ``factor``.

    Args:
        robot: The arm.
        bandwidth: :math:`\omega`, rad/s.
        q_center: :math:`q_0` ``(nq,)``, the trajectory's centre.
        factor: Momentum factor (``"cholesky"`` or ``"symmetric"``).
    """
    return bandwidth * MomentumTransform(robot, factor).factor_at(q_center).T_inv


def feasible_factor(
    robot: RobotModel, bandwidth: float, q_center: np.ndarray, offset: np.ndarray, amp: np.ndarray
) -> str:
    r"""The momentum factor whose :math:`K = \omega T(q_0)^{-1}` keeps Lambda~ positive (Cholesky preferred).

    Checked with :func:`pbsmc_robot.feasibility.check.check_surface` over the box
    ``offset +- 1.5 amp`` (rad, ``(nq,)`` each), 5 s per factor; ``"symmetric"`` when
    neither is proven feasible.
    """
    from pbsmc_robot.feasibility.budget import CheckBudget
    from pbsmc_robot.feasibility.check import check_surface

    box = (offset - 1.5 * amp, offset + 1.5 * amp)
    for factor in ("cholesky", "symmetric"):
        gains = surface_gains(robot, bandwidth, q_center, factor)
        result = check_surface(
            robot, LinearSurface(gains), factor=factor, region=box, budget=CheckBudget(time_budget=5.0)
        )
        if result.feasible:
            return factor
    return "symmetric"


# ---------------------------------------------------------------------------- factories

ControllerFactory = Callable[["CampaignSetup"], Any]
"""Anything that builds a controller from a setup; a :class:`CampaignFactory` also describes it."""


class CampaignFactory(ABC):
    """A controller of the campaign: built from a setup, with its family and parameters.

    Subclasses are frozen dataclasses (picklable, compared by value) and set the class
    attribute ``family`` (:data:`FAMILIES`).
    """

    family: ClassVar[str]

    @abstractmethod
    def params(self, setup: CampaignSetup) -> Params:
        """The law's parameters at ``setup`` (its bandwidth and control period), by name."""

    @abstractmethod
    def __call__(self, setup: CampaignSetup) -> Any:
        """The controller, built from :meth:`params`."""


def describe(factory: ControllerFactory, setup: CampaignSetup) -> tuple[str, Params]:
    """``(family, params)`` of ``factory`` at ``setup``; ``(CUSTOM_FAMILY, {})`` for a plain callable."""
    if isinstance(factory, CampaignFactory):
        return factory.family, factory.params(setup)
    return CUSTOM_FAMILY, {}


def _num(params: Params, name: str) -> float:
    return float(params[name])


def _mass_diag(setup: CampaignSetup) -> np.ndarray:
    return np.diag(setup.robot.inertia(setup.q0))


DISCRETIZATIONS = (ExplicitStep.name, ImplicitStep.name)
"""The campaign's names of the two ways to sample PBSMC."""


def _check_discretization(discretization: str) -> None:
    if discretization not in DISCRETIZATIONS:
        raise ParameterError(f"discretization must be one of {DISCRETIZATIONS}, got {discretization!r}")


@dataclass(frozen=True)
class PBSMCFactory(CampaignFactory):
    r"""A PBSMC of the campaign: ``U = k ||sigma||_s^r`` with ``k = omega / 2``, sampled explicit or implicit.

    The law is sampled at ``setup.control_period`` (so a scenario at another control rate gets
    its own period); the implicit one with ``horizon = horizon_periods * period`` and
    ``disturbance_gain`` (None: the library's default alpha): :meth:`step`. ``observer_ratio``
    (None: off) adds the generalized-momentum observer as the law's disturbance estimate,
    ``K_O = observer_ratio * omega`` (``PBSMCController(residual_gain=...)``; 10, the ratio of
    ``ct-gmo``, is :data:`PBSMC_OBSERVER_RATIO`).
    """

    family: ClassVar[str] = PBSMC_FAMILY

    r: float
    s: float = 2.0
    discretization: str = "implicit"
    horizon_periods: float = 1.0
    disturbance_gain: float | None = None
    observer_ratio: float | None = None

    def __post_init__(self) -> None:
        _check_discretization(self.discretization)
        ratio = self.observer_ratio
        if ratio is not None and not (ratio > 0.0 and math.isfinite(ratio)):
            raise ParameterError(f"observer_ratio must be a positive number (K_O / omega) or None, got {ratio!r}")

    def step(self, setup: CampaignSetup) -> ExplicitStep | ImplicitStep:
        """How the law is sampled at ``setup``'s control period."""
        if self.discretization == ImplicitStep.name:
            gain = DEFAULT_DISTURBANCE_GAIN if self.disturbance_gain is None else self.disturbance_gain
            return ImplicitStep.in_periods(setup.control_period, self.horizon_periods, gain)
        return ExplicitStep(setup.control_period)

    def params(self, setup: CampaignSetup) -> Params:
        """``discretization``, ``k`` (N m), ``r``, ``s``; implicit only: ``horizon`` h' (s) and ``disturbance_gain``.

        With the observer, ``momentum_observer`` K_O (1/s) and ``observer_ratio`` K_O / omega.
        """
        out: Params = {
            "discretization": self.discretization,
            "k": setup.bandwidth * 0.5,  # reaching: sigma_dot = -Lambda grad U, Lambda ~ 2 omega
            "r": float(self.r),
            "s": float(self.s),
        }
        step = self.step(setup)
        if isinstance(step, ImplicitStep):
            out["horizon"] = step.horizon
            out["disturbance_gain"] = step.disturbance_gain
        if self.observer_ratio is not None:
            out["momentum_observer"] = float(self.observer_ratio) * setup.bandwidth
            out["observer_ratio"] = float(self.observer_ratio)
        return out

    def __call__(self, setup: CampaignSetup) -> PBSMCController:
        """The PBSMC controller on ``setup``'s surface and factor."""
        p = self.params(setup)
        potential = NormPotential(_num(p, "k"), _num(p, "r"), _num(p, "s"))
        observer = _num(p, "momentum_observer") if "momentum_observer" in p else None
        return PBSMCController(setup.robot, setup.trajectory, LinearSurface(setup.gains), potential,
                               factor=setup.factor, discretization=self.step(setup),
                               residual_gain=observer)  # fmt: skip


@dataclass(frozen=True)
class KPESFactory(CampaignFactory):
    """KPES (Lemma 1) on PBSMC's surface and factor: ``U = k/2 ||sigma||^2``, ``D_d = damping I``."""

    family: ClassVar[str] = KPES_FAMILY

    def params(self, setup: CampaignSetup) -> Params:
        """``k = omega`` and ``damping = omega`` (1/s)."""
        return {"k": setup.bandwidth, "damping": setup.bandwidth}

    def __call__(self, setup: CampaignSetup) -> KPESController:
        """The KPES controller."""
        p = self.params(setup)
        return KPESController(
            setup.robot, setup.trajectory, LinearSurface(setup.gains), QuadraticPotential(_num(p, "k")),
            damping=_num(p, "damping"), factor=setup.factor, period=setup.control_period,
        )  # fmt: skip


@dataclass(frozen=True)
class ComputedTorqueFactory(CampaignFactory):
    """Computed torque, critically damped at the bandwidth."""

    family: ClassVar[str] = COMPUTED_TORQUE_FAMILY

    def params(self, setup: CampaignSetup) -> Params:
        """``kp = omega^2`` (1/s^2) and ``kd = 2 omega`` (1/s)."""
        w = setup.bandwidth
        return {"kp": w**2, "kd": 2 * w}

    def __call__(self, setup: CampaignSetup) -> ComputedTorqueController:
        """The computed-torque controller."""
        p = self.params(setup)
        return ComputedTorqueController(setup.robot, setup.trajectory, _num(p, "kp"), _num(p, "kd"),
                                        period=setup.control_period)  # fmt: skip


@dataclass(frozen=True)
class ComputedTorqueIntegralFactory(CampaignFactory):
    """Computed torque with integral action: the triple pole ``(s + omega)^3``."""

    family: ClassVar[str] = CT_INTEGRAL_FAMILY

    def params(self, setup: CampaignSetup) -> Params:
        """``kp = 3 omega^2`` (1/s^2), ``kd = 3 omega`` (1/s) and ``ki = omega^3`` (1/s^3)."""
        w = setup.bandwidth
        return {"kp": 3 * w**2, "kd": 3 * w, "ki": w**3}

    def __call__(self, setup: CampaignSetup) -> ComputedTorqueIntegral:
        """The computed-torque controller with integral action."""
        p = self.params(setup)
        return ComputedTorqueIntegral(setup.robot, setup.trajectory, _num(p, "kp"), _num(p, "kd"), _num(p, "ki"),
                                      period=setup.control_period)  # fmt: skip


@dataclass(frozen=True)
class ComputedTorqueGMOFactory(CampaignFactory):
    """Computed torque (the same gains) with the momentum observer's feed-forward, ``K_O = observer_ratio omega``."""

    family: ClassVar[str] = CT_GMO_FAMILY

    observer_ratio: float = ComputedTorqueGMO.OBSERVER_RATIO

    def params(self, setup: CampaignSetup) -> Params:
        """``kp = omega^2`` (1/s^2), ``kd = 2 omega`` (1/s) and ``observer_gain = observer_ratio omega`` (1/s)."""
        w = setup.bandwidth
        return {"kp": w**2, "kd": 2 * w, "observer_gain": float(self.observer_ratio) * w}

    def __call__(self, setup: CampaignSetup) -> ComputedTorqueGMO:
        """The computed-torque controller with the disturbance observer."""
        p = self.params(setup)
        return ComputedTorqueGMO(setup.robot, setup.trajectory, _num(p, "kp"), _num(p, "kd"),
                                 _num(p, "observer_gain"), period=setup.control_period)  # fmt: skip


PD_RULES = ("sampled", "diag_m0")
"""The gain rules of :class:`PDGravityFactory`."""


@dataclass(frozen=True)
class PDGravityFactory(CampaignFactory):
    """PD + gravity with diagonal gains: the sampled rule (default) or the former ``diag(M0)`` one.

    ``"sampled"``: :func:`~pbsmc_robot.controllers.pd_gravity.pd_gravity_gains` at the bandwidth and
    the setup's control period (critically damped at each joint's largest inertia over the joint
    range, ``h lambda_max(M^-1 Kd) <= margin``). ``"diag_m0"``: ``Kp = omega^2 diag(M0)``,
    ``Kd = 2 omega diag(M0)`` (unstable on the Panda at omega >= 10 rad/s with a sensor's delay).
    """

    family: ClassVar[str] = PD_GRAVITY_FAMILY

    rule: str = "sampled"
    damping_ratio: float = 1.0
    margin: float = PD_MARGIN

    def __post_init__(self) -> None:
        if self.rule not in PD_RULES:
            raise ParameterError(f"PD + gravity rule must be one of {PD_RULES}, got {self.rule!r}")

    def params(self, setup: CampaignSetup) -> Params:
        """``rule``, and its numbers: ``damping_ratio``, ``margin``, ``samples`` (sampled) or the two below.

        diag_m0: ``kp_over_inertia = omega^2`` (1/s^2) and ``kd_over_inertia = 2 omega`` (1/s) give
        ``Kp = kp_over_inertia diag(M0)`` and ``Kd = kd_over_inertia diag(M0)``.
        """
        w = setup.bandwidth
        if self.rule == "diag_m0":
            return {"rule": self.rule, "kp_over_inertia": w**2, "kd_over_inertia": 2 * w}
        return {"rule": self.rule, "damping_ratio": float(self.damping_ratio), "margin": float(self.margin),
                "samples": float(PD_SAMPLES)}  # fmt: skip

    def __call__(self, setup: CampaignSetup) -> PDGravityController:
        """The PD + gravity controller."""
        p = self.params(setup)
        if self.rule == "diag_m0":
            m = _mass_diag(setup)
            return PDGravityController(setup.robot, setup.trajectory, _num(p, "kp_over_inertia") * m,
                                       _num(p, "kd_over_inertia") * m, period=setup.control_period)  # fmt: skip
        return PDGravityController.from_bandwidth(setup.robot, setup.trajectory, setup.bandwidth,
                                                  damping_ratio=_num(p, "damping_ratio"), margin=_num(p, "margin"),
                                                  period=setup.control_period)  # fmt: skip


@dataclass(frozen=True)
class SlotineLiFactory(CampaignFactory):
    """Slotine-Li with ``Lambda = omega`` and ``Kd = omega diag(M0)``."""

    family: ClassVar[str] = SLOTINE_LI_FAMILY

    def params(self, setup: CampaignSetup) -> Params:
        """``slope = omega`` (1/s) and ``kd_over_inertia = omega`` (1/s)."""
        return {"slope": setup.bandwidth, "kd_over_inertia": setup.bandwidth}

    def __call__(self, setup: CampaignSetup) -> SlotineLiController:
        """The Slotine-Li controller."""
        p = self.params(setup)
        return SlotineLiController(setup.robot, setup.trajectory, _num(p, "slope"),
                                   _num(p, "kd_over_inertia") * _mass_diag(setup),
                                   period=setup.control_period)  # fmt: skip


@dataclass(frozen=True)
class SMCFactory(CampaignFactory):
    """Boundary-layer SMC with layer ``phi = boundary_layer_scale * omega``."""

    family: ClassVar[str] = SMC_FAMILY

    boundary_layer_scale: float = 0.05

    def params(self, setup: CampaignSetup) -> Params:
        """``slope``, ``gain_over_inertia``, ``boundary_layer`` and ``boundary_layer_scale``.

        ``slope = omega`` (1/s); ``gain_over_inertia = 0.2 omega^2`` (1/s^2: the switching
        gain is ``gain_over_inertia diag(M0)`` N m); ``boundary_layer`` phi (rad/s);
        ``boundary_layer_scale = phi / omega``.
        """
        w = setup.bandwidth
        scale = float(self.boundary_layer_scale)
        return {"slope": w, "gain_over_inertia": 0.2 * w**2, "boundary_layer": scale * w, "boundary_layer_scale": scale}

    def __call__(self, setup: CampaignSetup) -> BoundaryLayerSMC:
        """The boundary-layer SMC."""
        p = self.params(setup)
        gain = _num(p, "gain_over_inertia") * _mass_diag(setup)
        return BoundaryLayerSMC(setup.robot, setup.trajectory, _num(p, "slope"), gain, _num(p, "boundary_layer"),
                                period=setup.control_period)  # fmt: skip


# --------------------------------------------------------------------------- registries

KPES_LABEL = "KPES (Lemma 1)"
"""Label of the smooth-potential law on PBSMC's surface and factor."""
TRADEOFF_EXPONENTS = (1.0, 1.1, 1.3, 1.6, 1.9)
"""The r of the r / s sweep (s in {1, 2})."""
BOUNDARY_LAYERS = (0.01, 0.03, 0.1, 0.3, 1.0)
"""The boundary layers of the SMC sweep, in units of omega."""
HORIZON_PERIODS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0)
"""The horizons h' / h of the horizon sweep."""
HORIZON_DISTURBANCE_GAINS = (DEFAULT_DISTURBANCE_GAIN, 0.1, 0.05, 0.0)
"""The disturbance-estimate gains alpha of the horizon sweep (the default first; 0: estimate off)."""
PBSMC_OBSERVER_RATIO = ComputedTorqueGMO.OBSERVER_RATIO
"""K_O / omega of the PBSMC rows with the momentum observer (that of ``ct-gmo``)."""
HORIZON_OBSERVER_PERIODS = (1.0, 5.0)
"""The horizons h' / h of the sweep's momentum-observer rows (alpha 0: the observer replaces the estimate)."""
REGISTRIES = ("main", "tradeoff", "horizon")
"""Named controller sets of :func:`~pbsmc_apps.studies.campaign.run_campaign`."""


def pbsmc_label(r: float, s: float, discretization: str) -> str:
    """Table label of a PBSMC row of the main campaign and of the r / s sweep (display only)."""
    return f"PBSMC r={r:g} s={s:g} {discretization}"


def controller_specs(discretization: str = "implicit") -> dict[str, ControllerFactory]:
    """The controllers of the campaign, by table label (module docstring for the gains).

    Args:
        discretization: ``"implicit"`` (default): implicit PBSMC r = 1 and r = 1.3 (s = 2,
            h' = h, default alpha) and explicit r = 1 as the reference; ``"explicit"``:
            explicit r = 1 and r = 1.3.

    Returns:
        Label to factory, PBSMC first, then KPES, computed torque, computed torque with
        integral action (``"ct-integral"``) and with the momentum observer (``"ct-gmo"``),
        PD + gravity, Slotine-Li and the boundary-layer SMC.
    """
    _check_discretization(discretization)
    pbsmc = [(1.0, "explicit"), (1.0, "implicit"), (1.3, "implicit")]
    if discretization == "explicit":
        pbsmc = [(1.0, "explicit"), (1.3, "explicit")]
    specs: dict[str, ControllerFactory] = {pbsmc_label(r, 2.0, d): PBSMCFactory(r, 2.0, d) for r, d in pbsmc}
    specs.update({
        KPES_LABEL: KPESFactory(),
        "computed torque": ComputedTorqueFactory(),
        "ct-integral": ComputedTorqueIntegralFactory(),
        "ct-gmo": ComputedTorqueGMOFactory(),
        "PD + gravity": PDGravityFactory(),
        "Slotine-Li": SlotineLiFactory(),
        "SMC boundary layer": SMCFactory(0.05),
    })  # fmt: skip
    return specs


def tradeoff_specs(discretization: str = "implicit") -> dict[str, ControllerFactory]:
    """PBSMC over r in :data:`TRADEOFF_EXPONENTS` and s in {1, 2}; SMC over its boundary layer.

    Args:
        discretization: ``"implicit"`` (default) sweeps the implicit and the explicit law
            (before and after); ``"explicit"`` the explicit law only.
    """
    _check_discretization(discretization)
    laws = ("explicit", "implicit") if discretization == "implicit" else ("explicit",)
    specs: dict[str, ControllerFactory] = {}
    for law in laws:
        for s in (1.0, 2.0):
            for r in TRADEOFF_EXPONENTS:
                specs[pbsmc_label(r, s, law)] = PBSMCFactory(r, s, law)
    for scale in BOUNDARY_LAYERS:
        specs[f"SMC phi={scale:g}w"] = SMCFactory(scale)
    return specs


def horizon_specs(
    r: float = 1.0,
    s: float = 2.0,
    horizons: Sequence[float] = HORIZON_PERIODS,
    gains: Sequence[float] = HORIZON_DISTURBANCE_GAINS,
    observer_horizons: Sequence[float] = HORIZON_OBSERVER_PERIODS,
) -> dict[str, ControllerFactory]:
    """Implicit PBSMC over the horizon h' (in periods h) and the estimate gain alpha; the momentum observer.

    The 1/h' gain of the implicit step near sigma = 0 passes measurement noise into the
    torque; a longer horizon and a smaller alpha pass less of it and reject disturbances
    more slowly. Run under the noise scenario (and the matched step, for the cost). The
    rows ``... alpha=0 gmo=10w`` run the generalized-momentum observer (K_O = 10 omega) as the
    estimate instead of the one-sample one (alpha 0), at ``observer_horizons``: the two
    estimates side by side at h' = h (docs/math.md, "The momentum observer as the estimate").
    The tables, plots and verdicts of the sweep read the rows without the observer.

    Args:
        r: Exponent of the potential.
        s: Norm of the potential.
        horizons: h' / h values.
        gains: alpha values; every horizon is run with every alpha.
        observer_horizons: h' / h values of the observer rows (empty: none).
    """
    specs: dict[str, ControllerFactory] = {
        f"PBSMC r={r:g} s={s:g} implicit h'={n:g}h alpha={a:g}": PBSMCFactory(r, s, "implicit", float(n), float(a))
        for a in gains
        for n in horizons
    }
    ratio = PBSMC_OBSERVER_RATIO
    for n in observer_horizons:
        label = f"PBSMC r={r:g} s={s:g} implicit h'={n:g}h alpha=0 gmo={ratio:g}w"
        specs[label] = PBSMCFactory(r, s, "implicit", float(n), 0.0, observer_ratio=ratio)
    return specs


def registry_specs(registry: str = "main", discretization: str = "implicit") -> dict[str, ControllerFactory]:
    """The controller set ``registry`` (:data:`REGISTRIES`) for ``discretization``, by label."""
    if registry == "main":
        return controller_specs(discretization)
    if registry == "tradeoff":
        return tradeoff_specs(discretization)
    if registry == "horizon":
        return horizon_specs()
    raise ParameterError(f"registry must be one of {REGISTRIES}, got {registry!r}")
