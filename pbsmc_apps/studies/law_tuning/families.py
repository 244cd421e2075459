r"""The control-law families ``pbsmc tune --family`` tunes the same way, and each family's own grid.

Every family runs on the same seeded plants, through the same sensor (and state observer), under
the same limits, and with the same own torque-rate limit in the law
(:attr:`~pbsmc_apps.studies.law_tuning.evaluate.TuningSetup.law_torque_rate_limit`: the implicit
PBSMC law holds it in its kernel, the joint-space baselines clip to it,
:class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`). A family's candidates differ
only in the family's own gains:

* ``pbsmc``: the implicit PBSMC law over :class:`~pbsmc_apps.studies.law_tuning.candidates.CandidateGrid`
  (r, k, h'/h, alpha, the scale b of K_0; 48 candidates by default).
* ``computed-torque``: :math:`K_p = \omega^2`, :math:`K_d = 2\omega`, over
  :data:`BANDWIDTHS` (critically damped error modes at :math:`\omega`).
* ``ct-integral``: the triple pole :math:`(s + \omega)^3`: :math:`K_p = 3\omega^2`,
  :math:`K_d = 3\omega`, :math:`K_i = \omega^3` (with anti-windup), over :data:`BANDWIDTHS`.
* ``ct-gmo``: computed torque with the generalized-momentum observer's feed-forward,
  :math:`K_O = \rho\,\omega` with :math:`\rho` in :data:`GMO_RATIOS`, over :data:`BANDWIDTHS`.
* ``slotine-li``: :math:`\Lambda = \omega`, :math:`K_d = \omega\,\mathrm{diag}(M_0)`, over
  :data:`BANDWIDTHS`.
* ``smc``: boundary-layer sliding mode, :math:`\Lambda = \omega`, switching gain
  :math:`0.2\,\omega^2\mathrm{diag}(M_0)`, layer :math:`\phi = \beta\omega` with :math:`\beta` in
  :data:`BOUNDARY_LAYER_SCALES`, over :data:`SMC_BANDWIDTHS`.
* ``pd-gravity``: PD + gravity with diagonal gains critically damped at each joint's largest
  inertia over the joint range and :math:`h\,\lambda_{\max}(M^{-1}K_d) \le 0.5`
  (:func:`~pbsmc_robot.controllers.pd_gravity.pd_gravity_gains`), over :data:`PD_BANDWIDTHS`.

The baselines are the campaign's controllers
(:mod:`pbsmc_apps.studies.campaign.tuning`) at each bandwidth of their grid, so a tuned
baseline is the campaign's row at another :math:`\omega`. ``diag(M_0)`` is the diagonal of
:math:`M(q_0)` at the trajectory's start.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from pbsmc_robot.exceptions import ParameterError

if TYPE_CHECKING:
    from pbsmc_apps.studies.campaign.tuning import CampaignFactory
    from pbsmc_apps.studies.law_tuning.candidates import Candidate
    from pbsmc_apps.studies.law_tuning.evaluate import TuningSetup
    from pbsmc_robot.model import RobotModel

PBSMC = "pbsmc"
"""The implicit PBSMC law's family name (its grid: ``CandidateGrid``)."""
FAMILY_NAMES = (PBSMC, "computed-torque", "ct-integral", "ct-gmo", "slotine-li", "smc", "pd-gravity")
"""Every family ``--family`` accepts, in the order a tuning lists them (``all``: every one)."""
DEFAULT_FAMILIES = (PBSMC,)
"""The families of ``pbsmc tune`` without ``--family``."""

BANDWIDTHS = (5.0, 10.0, 20.0, 40.0, 80.0, 160.0)
r""":math:`\omega` (rad/s) of the computed-torque, ct-integral, ct-gmo and Slotine-Li grids."""
GMO_RATIOS = (3.0, 10.0)
r""":math:`K_O / \omega` of the ct-gmo grid."""
SMC_BANDWIDTHS = (5.0, 10.0, 20.0, 40.0, 80.0)
r""":math:`\omega` (rad/s) of the boundary-layer SMC grid."""
BOUNDARY_LAYER_SCALES = (0.05, 0.3)
r""":math:`\phi / \omega` of the boundary-layer SMC grid."""
PD_BANDWIDTHS = (2.0, 5.0, 10.0, 20.0)
r""":math:`\omega` (rad/s) of the PD + gravity grid (its damping bound caps the gains it reaches)."""

_OPTION_NAMES = {"ct-gmo": "observer_ratio", "smc": "boundary_layer_scale"}
"""The family whose candidates carry a second number, and that number's name."""


def parse_families(text: str) -> tuple[str, ...]:
    """The families of a ``--family`` value (comma-separated names, or ``all``), in :data:`FAMILY_NAMES` order.

    Raises:
        ParameterError: An unknown name (with the closest known one), a repeated name or an empty list.
    """
    names = [part.strip() for part in str(text).split(",") if part.strip()]
    if not names:
        raise ParameterError(f"--family needs at least one name of {', '.join(FAMILY_NAMES)} (or all)")
    if names == ["all"]:
        return FAMILY_NAMES
    for name in names:
        if name not in FAMILY_NAMES:
            close = difflib.get_close_matches(name, (*FAMILY_NAMES, "all"), n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            raise ParameterError(f"unknown family {name!r}{hint} (known: {', '.join(FAMILY_NAMES)}, all)")
    if len(set(names)) != len(names):
        raise ParameterError(f"--family names a family twice: {text!r}")
    return tuple(name for name in FAMILY_NAMES if name in names)


@dataclass(frozen=True)
class _Nominal:
    """What a campaign factory's ``params`` reads of its setup: the bandwidth only."""

    bandwidth: float


@dataclass(frozen=True)
class BaselineCandidate:
    r"""One baseline controller of a family's grid: the family, :math:`\omega` and its second number.

    Attributes:
        family: A name of :data:`FAMILY_NAMES` other than ``pbsmc``.
        bandwidth: :math:`\omega`, rad/s.
        option: ct-gmo's :math:`K_O/\omega`, smc's :math:`\phi/\omega`; None for the other families.

    Raises:
        ParameterError: An unknown family, a bandwidth that is not positive, or an option the family
            does not have (or lacks).
    """

    family: str
    bandwidth: float
    option: float | None = None

    def __post_init__(self) -> None:
        if self.family not in FAMILY_NAMES or self.family == PBSMC:
            raise ParameterError(f"a baseline family is one of {', '.join(FAMILY_NAMES[1:])}, got {self.family!r}")
        if not (float(self.bandwidth) > 0.0 and np.isfinite(self.bandwidth)):
            raise ParameterError(f"bandwidth must be a positive number of rad/s, got {self.bandwidth!r}")
        wants = self.family in _OPTION_NAMES
        if wants != (self.option is not None) or (wants and not float(self.option) > 0.0):  # type: ignore[arg-type]
            need = f"a positive {_OPTION_NAMES[self.family]}" if wants else "no second number"
            raise ParameterError(f"family {self.family} needs {need}, got option={self.option!r}")

    @property
    def label(self) -> str:
        """A short label, e.g. ``ct-gmo w=20 K_O=10w``."""
        extra = ""
        if self.family == "ct-gmo":
            extra = f" K_O={self.option:g}w"
        elif self.family == "smc":
            extra = f" phi={self.option:g}w"
        return f"{self.family} w={self.bandwidth:g}{extra}"

    def factory(self) -> CampaignFactory:
        """The campaign's factory of this family (the bandwidth comes with the setup it is called on)."""
        from pbsmc_apps.studies.campaign import tuning as campaign

        if self.family == "computed-torque":
            return campaign.ComputedTorqueFactory()
        if self.family == "ct-integral":
            return campaign.ComputedTorqueIntegralFactory()
        if self.family == "ct-gmo":
            return campaign.ComputedTorqueGMOFactory(observer_ratio=float(self.option))  # type: ignore[arg-type]
        if self.family == "slotine-li":
            return campaign.SlotineLiFactory()
        if self.family == "smc":
            return campaign.SMCFactory(boundary_layer_scale=float(self.option))  # type: ignore[arg-type]
        return campaign.PDGravityFactory()

    def params(self, control_period: float) -> dict[str, float | str]:
        """``bandwidth`` (rad/s), the second number by its name and the factory's gains (units in its ``params``)."""
        del control_period  # the baselines' gains do not depend on it
        option = {} if self.option is None else {_OPTION_NAMES[self.family]: float(self.option)}
        gains = self.factory().params(cast(Any, _Nominal(self.bandwidth)))
        return {"bandwidth": float(self.bandwidth), **option, **gains}

    def controller(self, setup: TuningSetup, robot: RobotModel) -> Any:
        """The controller on ``robot`` at the setup's period, with the setup's law torque-rate limit (clipped)."""
        from pbsmc_apps.studies.campaign.scenarios import CampaignSetup

        campaign_setup = CampaignSetup(
            robot, setup.trajectory, setup.q0, float(self.bandwidth), setup.factor, setup.base_gains,
            setup.duration, np.zeros(robot.nv), setup.control_rate,
        )  # fmt: skip
        controller = self.factory()(campaign_setup)
        if setup.law_torque_rate_limit is not None:
            controller.set_limits(dataclasses.replace(controller.limits, rate=setup.law_torque_rate_limit))
        return controller


def family_of(candidate: Candidate | BaselineCandidate) -> str:
    """The family name of ``candidate`` (``pbsmc`` for an implicit PBSMC candidate)."""
    return candidate.family if isinstance(candidate, BaselineCandidate) else PBSMC


def baseline_grid(family: str) -> tuple[BaselineCandidate, ...]:
    """The candidates of a baseline family, in grid order (bandwidth-major, then the second number)."""
    if family == "ct-gmo":
        return tuple(BaselineCandidate(family, w, rho) for w in BANDWIDTHS for rho in GMO_RATIOS)
    if family == "smc":
        return tuple(BaselineCandidate(family, w, beta) for w in SMC_BANDWIDTHS for beta in BOUNDARY_LAYER_SCALES)
    if family == "pd-gravity":
        return tuple(BaselineCandidate(family, w) for w in PD_BANDWIDTHS)
    return tuple(BaselineCandidate(family, w) for w in BANDWIDTHS)


def grid_record(family: str) -> dict[str, Any]:
    """A baseline family's grid by name, JSON-ready (``tuning.json``'s ``families.NAME.grid``)."""
    if family == "ct-gmo":
        return {"bandwidth": list(BANDWIDTHS), "observer_ratio": list(GMO_RATIOS)}
    if family == "smc":
        return {"bandwidth": list(SMC_BANDWIDTHS), "boundary_layer_scale": list(BOUNDARY_LAYER_SCALES)}
    if family == "pd-gravity":
        return {"bandwidth": list(PD_BANDWIDTHS)}
    return {"bandwidth": list(BANDWIDTHS)}
