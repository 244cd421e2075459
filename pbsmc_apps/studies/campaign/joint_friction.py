r"""Dry joint friction and armature per arm: the values the campaign's and ``pbsmc tune``'s plants carry.

A URDF gives neither the dry (Coulomb/Stribeck) friction of a joint's drive nor the reflected rotor
inertia (armature). :func:`arm_friction` returns both for every joint of an arm, with where each
number comes from: the table :data:`TABLE` for the arms with a source, the generic rule
(:func:`generic_joint`) for every other joint. Per joint: Coulomb :math:`F_c` (N m), breakaway
:math:`F_s \ge F_c` (N m), Stribeck velocity :math:`v_s` (rad/s) and armature (kg m^2), the
parameters of :func:`pbsmc_robot.simulation.model_error.perturbed_model` (docs/simulation.md, "Coulomb friction
and armature").

**Panda** (``panda``, ``panda_collision``; joints ``panda_joint1`` to ``7``).

* :math:`F_c = \varphi_1 / 2`: Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, "Dynamic
  identification of the Franka Emika Panda robot with retrieval of feasible parameters using
  penalty-based optimization", IEEE RA-L 4(4), 2019, friction model
  :math:`\tau_f = \varphi_1 / (1 + e^{-\varphi_2 (\dot q + \varphi_3)}) - \varphi_1 / (1 + e^{-\varphi_2 \varphi_3})`,
  whose :math:`\varphi_1` (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489 N m, the
  authors' published model, repository marcocognetti/FrankaEmikaPandaDynModel) is the jump from
  :math:`-\infty` to :math:`+\infty` velocity: the symmetric dry level is half of it. The offset
  :math:`\varphi_3` (a few 0.01 rad/s) is left out. The torques were measured by the Panda's
  link-side torque sensors, so this is the friction a torque command through Franka's interface meets.
* :math:`F_s = F_c`: the identified sigmoid has no breakaway bump (:math:`v_s` is then irrelevant,
  :data:`~pbsmc_robot.simulation.friction.DEFAULT_STRIBECK_VELOCITY`).
* Armature 0.1 kg m^2 on every joint: MuJoCo Menagerie, ``franka_emika_panda/panda.xml``
  (``<joint armature="0.1">``), a simulation value rather than an identification.

**UR5** (``ur5``, ``ur5_limited``, ``ur5_gripper``; the six UR joints).

* Armature :math:`N^2 J_m` with the Harmonic Drive ratio :math:`N = 101` and the motor-side
  inertias :math:`J_m` = 6.4e-5 kg m^2 (joints 1 to 3) and 1.2e-5 kg m^2 (4 to 6) identified on a
  UR5e by Clochiatti, Scalera, Boscariol, Gasparetto, "Electro-mechanical modeling and
  identification of the UR5 e-series robot", Robotica, 2024 (Table IV; taken from a summary of
  the paper, not checked against its text): 0.653 and 0.122 kg m^2. MuJoCo Menagerie's
  ``universal_robots_ur5e/ur5e.xml`` uses 0.1 on every joint.
* :math:`F_c`, :math:`F_s`, :math:`v_s`: **assumed**, the generic rule below. The UR5
  identifications (Kovincic, Mueller, Gattringer et al., "Dynamic parameter identification of the
  Universal Robots UR5", Austrian Robotics Workshop 2019; Clochiatti et al. 2024) publish
  per-joint dry friction, but their tables could not be read here; a UR5e study is reported to
  find 7 to 12 N m across the joints, which the rule (7.5 N m on joints 1 to 3, 1.4 N m on the
  wrists) matches on the large joints and underestimates on the wrists.

**The planar arm** (``planar``, the paper's 2-joint arm): **assumed**, since its URDF's 100 N m
effort limits are placeholders rather than drive ratings (the generic rule would give 5 N m, more
than the torque the arm's trajectory needs). :math:`F_c` = 0.5 N m, the torque of the paper's
viscous friction :math:`\nu` = 0.5 N m s/rad at 1 rad/s; :math:`F_s` = 0.6 N m and :math:`v_s` =
0.05 rad/s as in the generic rule; armature 0.033 kg m^2, a tenth of the paper's :math:`M_2` = 1/3 kg m^2.

**Every other arm and joint** (UR3, UR10, the Z1, a URDF of your own): the generic rule,
**assumed** (:func:`generic_joint`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.friction import DEFAULT_STRIBECK_VELOCITY

SCENARIO_NAME = "Coulomb + armature"
"""The campaign scenario whose plant carries these values (``scenarios.FRICTION_SCENARIO``)."""

GENERIC_COULOMB_FRACTION = 0.05
r""":math:`F_c` of the generic rule as a fraction of the joint's URDF effort limit (assumed).

Harmonic-drive joints behind a current (not torque) interface lose a few percent of their rated
torque to dry friction; 5% of the UR5's 150 N m is 7.5 N m, the low end of what a UR5e study
reports. The Panda's identified levels (:data:`TABLE`) are 0.3% to 3.5% of its limits: its torque
interface closes a loop on link-side torque sensors, which hides most of the gear's friction."""
GENERIC_BREAKAWAY_RATIO = 1.2
r""":math:`F_s / F_c` of the generic rule (assumed: a breakaway 20% above the sliding level)."""
GENERIC_STRIBECK_VELOCITY = 0.05
r""":math:`v_s` of the generic rule, rad/s (assumed: the bump is gone by a few 0.1 rad/s)."""
GENERIC_GEAR_RATIO = 100.0
r"""Gear ratio :math:`N` of the generic armature (assumed: a typical harmonic drive, 100:1; the UR's is 101)."""
GENERIC_ROTOR_INERTIA_PER_NM = 1e-5
r"""Rotor inertia per N m of motor torque of the generic armature, kg m^2/(N m) (assumed).

A frameless brushless motor of about 1 N m has a rotor of about 1e-5 kg m^2. With the joint's
motor torque ``effort / N`` the armature is :math:`N^2 J_m = N \cdot 10^{-5}\,\mathrm{effort}`:
0.1 kg m^2 for a 100 N m joint, MuJoCo Menagerie's value for the Panda and the UR5e."""

GENERIC_SOURCE = (
    f"generic rule (assumed): F_c = {100 * GENERIC_COULOMB_FRACTION:g}% of the URDF effort limit (the URDF "
    f"<dynamics friction> where it gives one), F_s = {GENERIC_BREAKAWAY_RATIO:g} F_c, v_s = "
    f"{GENERIC_STRIBECK_VELOCITY:g} rad/s, armature = N^2 J_m with N = {GENERIC_GEAR_RATIO:g} and "
    f"J_m = {GENERIC_ROTOR_INERTIA_PER_NM:g} kg m^2 per N m of motor torque (effort / N)"
)
"""How the generic rule's values are made (:func:`generic_joint`)."""


@dataclass(frozen=True)
class JointValues:
    r"""One joint's dry friction and armature.

    Attributes:
        coulomb: :math:`F_c`, N m (N for a prismatic joint).
        static: :math:`F_s \ge F_c`, the breakaway level, N m.
        stribeck_velocity: :math:`v_s`, rad/s (m/s).
        armature: Reflected rotor inertia, kg m^2 (kg).
    """

    coulomb: float
    static: float
    stribeck_velocity: float
    armature: float


_PANDA_PHI1 = (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489)
_UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
              "wrist_3_joint")  # fmt: skip
_UR5_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
_UR5_ROTOR = (6.4e-5, 6.4e-5, 6.4e-5, 1.2e-5, 1.2e-5, 1.2e-5)
_UR_GEAR_RATIO = 101.0


def _ur5_joint(effort: float, rotor: float) -> JointValues:
    fc = GENERIC_COULOMB_FRACTION * effort
    return JointValues(fc, GENERIC_BREAKAWAY_RATIO * fc, GENERIC_STRIBECK_VELOCITY, _UR_GEAR_RATIO**2 * rotor)


TABLE: Mapping[str, Mapping[str, JointValues]] = {
    "panda": {
        f"panda_joint{i + 1}": JointValues(phi / 2, phi / 2, DEFAULT_STRIBECK_VELOCITY, 0.1)
        for i, phi in enumerate(_PANDA_PHI1)
    },
    "ur5": {name: _ur5_joint(e, j) for name, e, j in zip(_UR_JOINTS, _UR5_EFFORT, _UR5_ROTOR, strict=True)},
    "planar": {name: JointValues(0.5, 0.6, GENERIC_STRIBECK_VELOCITY, 0.033) for name in ("joint1", "joint2")},
}
"""The arms with sourced values (module docstring), by family (the load name up to its first ``_``), then joint."""

SOURCES: Mapping[str, str] = {
    "panda": "F_c = phi_1 / 2 of Gaz et al., IEEE RA-L 2019 (identified), F_s = F_c (no breakaway identified); "
    "armature 0.1 kg m^2: MuJoCo Menagerie panda.xml",
    "ur5": "armature = 101^2 J_m with the motor inertias of Clochiatti et al., Robotica 2024 (identified on a UR5e); "
    "F_c, F_s, v_s: the generic rule (assumed)",
    "planar": "assumed: F_c = 0.5 N m (the paper's viscous friction at 1 rad/s), F_s = 0.6 N m, v_s = 0.05 rad/s, "
    "armature 0.033 kg m^2 (a tenth of M_2)",
}
"""Where each family's table values come from, in one line (the report and ``tuning.json`` quote it)."""


def family(name: str) -> str:
    """The table key of a load name, up to its first ``_`` (``ur5_limited``: ``ur5``; ``panda_collision``)."""
    return name.split("_", 1)[0].lower()


def generic_joint(effort: float, urdf_friction: float = 0.0) -> JointValues:
    """The generic rule's values for a joint of URDF effort limit ``effort`` (N m) (:data:`GENERIC_SOURCE`).

    ``urdf_friction`` (the URDF's ``<dynamics friction>``, N m) is the Coulomb level when it is
    positive. A limit that is not a positive finite number gives no friction and no armature from it.
    """
    effort = float(effort) if math.isfinite(effort) and effort > 0.0 else 0.0
    fc = float(urdf_friction) if urdf_friction > 0.0 else GENERIC_COULOMB_FRACTION * effort
    armature = GENERIC_GEAR_RATIO * GENERIC_ROTOR_INERTIA_PER_NM * effort
    return JointValues(fc, GENERIC_BREAKAWAY_RATIO * fc, GENERIC_STRIBECK_VELOCITY, armature)


@dataclass(frozen=True)
class ArmFriction:
    """Every joint's dry friction and armature for one arm, and where they come from.

    Attributes:
        arm: The arm's name.
        joint_names: One per joint ``(nv,)``.
        coulomb: :math:`F_c` ``(nv,)``, N m.
        static: :math:`F_s` ``(nv,)``, N m.
        stribeck_velocity: :math:`v_s` ``(nv,)``, rad/s.
        armature: ``(nv,)``, kg m^2.
        source: Where the values come from, in one line.
    """

    arm: str
    joint_names: tuple[str, ...]
    coulomb: tuple[float, ...]
    static: tuple[float, ...]
    stribeck_velocity: tuple[float, ...]
    armature: tuple[float, ...]
    source: str

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def plant_options(self, coulomb_scale: ArrayLike = 1.0, armature_scale: ArrayLike = 1.0) -> dict[str, Any]:
        """The keywords of :func:`~.model_error.perturbed_model` for these values times the factors.

        ``coulomb_scale`` multiplies :math:`F_c` and :math:`F_s` (the Stribeck velocity stays),
        ``armature_scale`` the armature; each a scalar or ``(nv,)``. A factor of 0 on every joint
        leaves that part out (``coulomb=None`` / ``armature=None``: the plant is the nominal's there).
        """
        fc_scale = np.broadcast_to(np.asarray(coulomb_scale, dtype=float), (self.nv,))
        arm_scale = np.broadcast_to(np.asarray(armature_scale, dtype=float), (self.nv,))
        options: dict[str, Any] = {}
        if np.any(fc_scale != 0.0):
            options["coulomb"] = np.asarray(self.coulomb) * fc_scale
            options["stribeck"] = np.asarray(self.static) * fc_scale
            options["stribeck_velocity"] = np.asarray(self.stribeck_velocity)
        if np.any(arm_scale != 0.0):
            options["armature"] = np.asarray(self.armature) * arm_scale
        return options

    def as_dict(self) -> dict[str, Any]:
        """Every field, JSON-ready."""
        return {"arm": self.arm, "joint_names": list(self.joint_names), "coulomb": list(self.coulomb),
                "static": list(self.static), "stribeck_velocity": list(self.stribeck_velocity),
                "armature": list(self.armature), "source": self.source}  # fmt: skip

    def summary(self) -> str:
        """The values in one sentence (3 significant digits), then the source."""

        def listed(values: tuple[float, ...]) -> str:
            return ", ".join(f"{v:.3g}" for v in values)

        return (f"F_c [{listed(self.coulomb)}] N m, F_s [{listed(self.static)}] N m, v_s "
                f"[{listed(self.stribeck_velocity)}] rad/s, armature [{listed(self.armature)}] kg m^2; "
                f"source: {self.source}")  # fmt: skip


def arm_friction(robot: RobotModel) -> ArmFriction:
    """The dry friction and armature of every joint of ``robot``: :data:`TABLE`, else the generic rule.

    A joint is looked up by the arm's family (:func:`family` of ``robot.name``) and its name; a
    joint the table does not hold (another arm, a gripper joint kept with ``--keep-gripper``)
    gets :func:`generic_joint` of its URDF effort limit and ``<dynamics friction>``.
    """
    key = family(robot.name)
    table = TABLE.get(key, {})
    efforts = np.asarray(robot.effort_limit, dtype=float)
    urdf_friction = np.asarray(robot.model.friction, dtype=float)
    values = []
    generic = 0
    for i, name in enumerate(robot.joint_names):
        known = table.get(name)
        if known is None:
            generic += 1
            known = generic_joint(float(efforts[i]), float(urdf_friction[i]))
        values.append(known)
    if generic == 0:
        source = SOURCES[key]
    elif generic == len(values):
        source = GENERIC_SOURCE
    else:
        source = f"{SOURCES[key]}; {generic} joint(s) not in the table: {GENERIC_SOURCE}"
    return ArmFriction(
        robot.name, tuple(robot.joint_names), tuple(v.coulomb for v in values), tuple(v.static for v in values),
        tuple(v.stribeck_velocity for v in values), tuple(v.armature for v in values), source,
    )  # fmt: skip


def report_lines(result: Any, scenario: str = SCENARIO_NAME) -> list[str]:
    """The report's paragraph on ``scenario`` of a campaign result: the plant's values, their source, who tracks best.

    Empty when ``scenario`` has no record. ``result`` is a
    :class:`~pbsmc_apps.studies.campaign.runner.CampaignResult`.
    """
    from pbsmc_apps.studies.campaign.tables import _ranking

    rows = [r for r in result.records if r.scenario == scenario]
    if not rows:
        return []
    values = arm_friction(result.setup.robot)
    ranked = _ranking(result.records, scenario)
    exact = {r.controller: r for r in _ranking(result.records, "exact")}
    lines = [
        "## Coulomb friction and armature",
        "",
        f"Scenario **{scenario}**: the plant's joints have dry friction with stiction and a reflected rotor "
        f"inertia that the controllers' model does not: {values.summary()}.",
        "",
    ]
    if not ranked:
        return [*lines, f"No run of this scenario finished ({len(rows)} runs).", ""]
    best = ranked[0]

    def against(r: Any) -> str:
        before = exact.get(r.controller)
        return f"{r.controller} {r.rmse:.3g}" + ("" if before is None else f" (exact {before.rmse:.3g})")

    lines.append(f"Lowest RMSE {best.rmse:.3g} rad by {best.controller}. RMSE [rad], best first: "
                 + ", ".join(against(r) for r in ranked) + ".")  # fmt: skip
    unfinished = len(rows) - len(ranked)
    if unfinished:
        lines.append(f"{unfinished} run(s) did not finish.")
    return [*lines, ""]
