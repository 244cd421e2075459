"""What ships with the package: the URDFs of ``urdf/`` and the paper's planar arm with its gains."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from pbsmc_robot.model import RobotModel

PAPER_GAINS = np.array([[2.0, 0.0], [2.0, 2.0]])
"""The surface gain K of the paper's Section 6 (1/s): sigma = K q~ + eta~."""


def bundled_urdf(name: str = "planar_2dof.urdf") -> Path:
    """Path of a URDF bundled with the package (``urdf/`` of the repository)."""
    packaged = resources.files("pbsmc_robot") / "urdf" / name
    if packaged.is_file():
        return Path(str(packaged))
    return Path(__file__).resolve().parent.parent / "urdf" / name


def planar_arm() -> RobotModel:
    """The two-link horizontal arm of the paper's Section 6 (Table 1), from the bundled URDF."""
    return RobotModel.from_urdf(bundled_urdf("planar_2dof.urdf"))
