"""Comparison campaign: PBSMC against the controllers users would pick instead (see ``docs/compare.md``).

* :mod:`~pbsmc_apps.studies.campaign.scenarios`: :class:`Scenario`, the scenario sets,
  :class:`CampaignSetup` and :func:`default_setup`;
* :mod:`~pbsmc_apps.studies.campaign.tuning`: the gains at one bandwidth, the controller
  factories (each names its ``family`` and ``params``) and the registries;
* :mod:`~pbsmc_apps.studies.campaign.runner`: :class:`RunRecord`, :func:`run_one`,
  :func:`run_campaign` through any executor;
* :mod:`~pbsmc_apps.studies.campaign.report`: tables, plots and the written verdicts.

The disturbances the scenarios apply are :class:`pbsmc_robot.simulation.StepDisturbance`
and :class:`pbsmc_robot.simulation.SineDisturbance`.
"""

from pbsmc_apps.studies.campaign.runner import (
    CampaignResult,
    RunRecord,
    build_controller,
    law_fields,
    run_campaign,
    run_one,
)
from pbsmc_apps.studies.campaign.scenarios import (
    ENCODER_SCENARIO,
    FULL_SCENARIOS,
    NOISE_SCENARIO,
    QUICK_SCENARIOS,
    REAL_LOOP_SCENARIO,
    CampaignSetup,
    Scenario,
    default_setup,
    with_duration,
)
from pbsmc_apps.studies.campaign.tuning import (
    BOUNDARY_LAYERS,
    COMPUTED_TORQUE_FAMILY,
    CUSTOM_FAMILY,
    FAMILIES,
    HORIZON_DISTURBANCE_GAINS,
    HORIZON_PERIODS,
    KPES_FAMILY,
    KPES_LABEL,
    PBSMC_FAMILY,
    PD_GRAVITY_FAMILY,
    REGISTRIES,
    SLOTINE_LI_FAMILY,
    SMC_FAMILY,
    TRADEOFF_EXPONENTS,
    CampaignFactory,
    ComputedTorqueFactory,
    ControllerFactory,
    KPESFactory,
    PBSMCFactory,
    PDGravityFactory,
    SlotineLiFactory,
    SMCFactory,
    controller_specs,
    describe,
    horizon_specs,
    pbsmc_label,
    registry_specs,
    tradeoff_specs,
)

__all__ = [
    "BOUNDARY_LAYERS",
    "COMPUTED_TORQUE_FAMILY",
    "CUSTOM_FAMILY",
    "FAMILIES",
    "FULL_SCENARIOS",
    "HORIZON_DISTURBANCE_GAINS",
    "HORIZON_PERIODS",
    "KPES_FAMILY",
    "KPES_LABEL",
    "ENCODER_SCENARIO",
    "NOISE_SCENARIO",
    "PBSMC_FAMILY",
    "PD_GRAVITY_FAMILY",
    "QUICK_SCENARIOS",
    "REAL_LOOP_SCENARIO",
    "REGISTRIES",
    "SLOTINE_LI_FAMILY",
    "SMC_FAMILY",
    "TRADEOFF_EXPONENTS",
    "CampaignFactory",
    "CampaignResult",
    "CampaignSetup",
    "ComputedTorqueFactory",
    "ControllerFactory",
    "KPESFactory",
    "PBSMCFactory",
    "PDGravityFactory",
    "RunRecord",
    "SMCFactory",
    "Scenario",
    "SlotineLiFactory",
    "build_controller",
    "controller_specs",
    "default_setup",
    "describe",
    "horizon_specs",
    "law_fields",
    "pbsmc_label",
    "registry_specs",
    "run_campaign",
    "run_one",
    "tradeoff_specs",
    "with_duration",
]
