r"""Every link's model error, rotor inertia and joint damping per arm: the campaign's "link model error" plant.

A real arm differs from its URDF in every link and in what a URDF leaves out. :func:`arm_model_error`
gives, per arm, the values of the scenario :data:`SCENARIO_NAME`:

* **link error** :data:`LINK_ERROR` (30%) on every body, one seeded draw (:data:`LINK_ERROR_SEED`)
  of :func:`pbsmc_robot.simulation.inertia_error.draw_link_inertias`: mass x(1 +- 0.3), CoM moved by
  up to 0.3 radii of gyration, rotational inertia about the CoM within (1 +- 0.3) on every axis,
  physically consistent (docs/tuning.md, "Plants", for the size's sources);
* **armature**: the arm's rotor inertia of
  :func:`~pbsmc_apps.studies.campaign.joint_friction.arm_friction` (the Panda's 0.1 kg m^2 of MuJoCo
  Menagerie, the UR5's identified motor inertias times 101^2, the planar arm's assumed 0.033, the
  generic rule elsewhere), added to the URDF's;
* **damping** added to the URDF's: :data:`DAMPING` per arm family, else :data:`GENERIC_DAMPING`
  (**assumed**: the order of 1 N m s/rad of the tuner's default range; no per-joint identification is
  quoted here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pbsmc_apps.studies.campaign.joint_friction import arm_friction, family
from pbsmc_robot.model import RobotModel

SCENARIO_NAME = "link model error"
"""The campaign scenario whose plant carries these values (``scenarios.LINK_ERROR_SCENARIO``)."""
LINK_ERROR = 0.3
"""Relative error size of every link in the scenario (the tuner's default)."""
LINK_ERROR_SEED = 0
"""Seed of the scenario's one draw of the link errors (the same plant on every machine)."""
GENERIC_DAMPING = 1.0
"""Damping added to each joint of an arm without an entry in :data:`DAMPING`, N m s/rad (assumed)."""
DAMPING = {"panda": 1.0, "ur5": 1.0, "planar": 0.25}
"""Damping added per joint, N m s/rad, by arm family (assumed; planar: half the nu = 0.5 of its URDF)."""


@dataclass(frozen=True)
class ArmModelError:
    """The scenario's model error of one arm.

    Attributes:
        arm: The arm's name.
        link_error: Relative error size of every link.
        seed: Seed of the link draw.
        armature: Rotor inertia added per joint ``(nv,)``, kg m^2.
        damping: Damping added per joint ``(nv,)``, N m s/rad.
        source: Where the armature and damping come from, in one line.
    """

    arm: str
    link_error: float
    seed: int
    armature: tuple[float, ...]
    damping: tuple[float, ...]
    source: str

    def plant_options(self, robot: RobotModel) -> dict[str, Any]:
        """The keywords of :func:`~.model_error.perturbed_model`: the drawn inertias, armature, damping."""
        from pbsmc_robot.simulation.inertia_error import draw_link_inertias

        return {"inertias": draw_link_inertias(robot, self.link_error, self.seed),
                "armature": np.asarray(self.armature), "damping": np.asarray(self.damping)}  # fmt: skip

    def summary(self) -> str:
        """The values in one sentence, then the source."""
        listed = ", ".join(f"{x:.3g}" for x in self.armature)
        damped = ", ".join(f"{x:.3g}" for x in self.damping)
        return (f"links +-{100 * self.link_error:g}% (seed {self.seed}), armature [{listed}] kg m^2, damping "
                f"[{damped}] N m s/rad added; source: {self.source}")  # fmt: skip


def arm_model_error(robot: RobotModel) -> ArmModelError:
    """The scenario's values for ``robot`` (module docstring)."""
    key = family(robot.name)
    table = arm_friction(robot)
    damping = DAMPING.get(key, GENERIC_DAMPING)
    source = (f"armature: {table.source}; damping {damping:g} N m s/rad per joint assumed; links: one seeded draw "
              "of the tuner's default link error")  # fmt: skip
    return ArmModelError(robot.name, LINK_ERROR, LINK_ERROR_SEED, tuple(table.armature),
                         tuple(damping for _ in range(robot.nv)), source)  # fmt: skip
