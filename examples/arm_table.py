"""The default pipeline on every fixed-base arm at hand: the table of docs/bring-your-own-urdf.md.

For each arm of example-robot-data that loads as a fully-actuated fixed-base arm with its
gripper locked (``lock_grippers=True``), and for the arm URDFs of PyBullet's data folder when
``pybullet`` is installed: the default joint trajectory (started at rest), the default gains
(``defaults.default_gains``: ``search_gains``' policy over the trajectory's box), the implicit
law with the CLI's potential ``NormPotential(2, 1.3, 2)``, 2 s at 1 kHz from rest on the
trajectory. Printed: the largest joint error after 1 s, the run's verdict, and the surface
modes (eigenvalues of T(q) K over the box) of these gains against those of the symmetric
factor with K = k I (what ``search_gains(objective="norm")`` returns).

    python examples/arm_table.py                 # every arm (minutes)
    python examples/arm_table.py ur5 panda       # some of them
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import pbsmc_robot as pr
from pbsmc_apps.studies.defaults import default_gains, default_joint_trajectory
from pbsmc_robot.exceptions import LambdaNotPositiveWarning
from pbsmc_robot.feasibility.modes import surface_modes
from pbsmc_robot.feasibility.region import joint_region

PYBULLET_ARMS = ("kuka_iiwa/model.urdf", "xarm/xarm6_robot.urdf", "xarm/xarm6_with_gripper.urdf",
                 "franka_panda/panda.urdf", "pendulum5.urdf")  # fmt: skip
"""Arm URDFs of PyBullet's data folder (``pybullet_data``)."""

ERROR_BOUND = 1e-2
"""Largest joint error after 1 s accepted by the table's test, rad (m)."""


@dataclass(frozen=True)
class ArmRow:
    """One arm of the table."""

    name: str
    nv: int
    locked: tuple[str, ...]
    max_error: float
    worst_joint: str
    verdict: str
    modes: pr.feasibility.modes.SurfaceModes
    modes_norm: pr.feasibility.modes.SurfaceModes
    factor: str
    gains_verdict: str

    def markdown(self) -> str:
        locked = ", ".join(self.locked) or "none"
        return (
            f"| {self.name} | {self.nv} | {locked} | {self.max_error:.2e} ({self.worst_joint}) | {self.verdict} | "
            f"{self.factor} | {self.modes.slowest:.3g} to {self.modes.fastest:.3g} ({self.modes.spread:.3g}x) | "
            f"{self.modes_norm.slowest:.3g} to {self.modes_norm.fastest:.3g} ({self.modes_norm.spread:.3g}x) |"
        )


HEADER = (
    "| arm | nv | locked | max joint error after 1 s [rad] (joint) | verdict | factor | "
    "surface modes, default gains [1/s] (spread) | symmetric K = kI, the old default [1/s] (spread) |\n"
    "| --- | --- | --- | --- | --- | --- | --- | --- |"
)


def run_arm(
    robot: pr.RobotModel,
    duration: float = 2.0,
    control_rate: float = 1000.0,
    search_budget: dict[str, Any] | None = None,
) -> ArmRow:
    """The default pipeline on one arm (module docstring).

    ``search_budget``: ``n_samples``, ``n_check``, ``exchange_rounds`` of the gain search
    (``default_gains``; default: ``search_gains``' own budgets).
    """
    trajectory, box = default_joint_trajectory(robot)
    gains = default_gains(robot, box, control_rate=control_rate, **(search_budget or {}))
    controller = pr.PBSMCController(
        robot, trajectory, pr.LinearSurface(gains.K), pr.NormPotential(2.0, 1.3, 2.0), factor=gains.factor,
        discretization=pr.ImplicitStep(1.0 / control_rate),
    )  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        result = pr.simulate(controller, duration, q0=trajectory(0.0)[0])
    after = np.asarray(result.tracking_error)[result.t >= 1.0]
    per_joint = np.abs(after).max(axis=0) if after.size else np.full(robot.nv, np.inf)
    region = joint_region(robot, box.widened(robot))
    modes_norm = surface_modes(robot, region, np.eye(robot.nv), "symmetric")
    verdict = result.verdict.status if result.verdict is not None else result.status
    return ArmRow(
        name=robot.name, nv=robot.nv, locked=tuple(j.name for j in robot.locked_joints),
        max_error=float(per_joint.max()), worst_joint=robot.joint_names[int(per_joint.argmax())],
        verdict=str(verdict), modes=gains.modes, modes_norm=modes_norm, factor=gains.factor,
        gains_verdict=gains.verdict,
    )  # fmt: skip


def example_robot_data_arms() -> list[str]:
    """Names of every robot example-robot-data ships (not all are fixed-base arms)."""
    from example_robot_data.robots_loader import ROBOTS

    return sorted(ROBOTS)


def load(name: str) -> pr.RobotModel:
    """An example-robot-data name or a PyBullet data path, grippers locked.

    Raises:
        UnsupportedModelError: Not a fully-actuated fixed-base arm (floating base, other joints).
    """
    if name.endswith(".urdf"):
        import pybullet_data

        return pr.RobotModel.from_urdf(Path(pybullet_data.getDataPath()) / name, lock_grippers=True)
    return pr.RobotModel.from_example_robot_data(name, lock_grippers=True)


def serial_chain(robot: pr.RobotModel) -> bool:
    """Whether the joints form one chain from the base (an arm, not a hand, a torso or a tree)."""
    parents = list(robot.model.parents)[1:]
    return len(parents) == len(set(parents))


def main(names: list[str] | None = None) -> list[ArmRow]:
    """Print the table for ``names`` (default: every arm at hand)."""
    if not names:
        names = example_robot_data_arms()
        try:
            import pybullet_data  # noqa: F401

            names += list(PYBULLET_ARMS)
        except ImportError:
            print("pybullet is not installed: the PyBullet arms are left out", file=sys.stderr)
    rows = []
    print(HEADER)
    for name in names:
        print(f"{name} ...", file=sys.stderr, flush=True)
        try:
            robot = load(name)
        except pr.PbsmcError as exc:
            print(f"<!-- {name}: not an arm here: {type(exc).__name__}: {str(exc).splitlines()[0][:160]} -->")
            continue
        if not serial_chain(robot):
            print(f"<!-- {name}: not a serial arm (its {robot.nv} joints branch: a hand, a torso or a tree) -->")
            continue
        row = run_arm(robot)
        rows.append(row)
        print(row.markdown().replace(f"| {robot.name} |", f"| {name} |", 1), flush=True)
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
