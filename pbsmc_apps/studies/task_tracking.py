"""End-effector task tracking on a real arm, on the exact plant and on a plant with model error.

The pipeline of the UR5 and Panda example scripts: an end-effector circle (or figure eight)
in front of the arm becomes a joint spline by closed-loop IK
(:mod:`pbsmc_robot.task_space`); the surface gains come from the feasibility checker's
search over the box the spline visits (:func:`pbsmc_apps.studies.defaults.default_gains`); the
PBSMC law (``Feedback_Org2Err`` + ``Feedback_v``, gravity compensated) tracks it on the
exact plant and on a perturbed plant (payload at the end effector, friction scaled).

The law is sampled with the implicit (proximal) reaching step by default
(``discretization=ImplicitStep(...)``: period h, horizon h' and disturbance gain alpha;
``docs/math.md``, section "Sampled-time implementation: the implicit reaching step");
``ExplicitStep(period)`` runs the paper's law sampled as printed.

:class:`TaskTrackingExample` is the whole of an example script: the arm, its start pose and
the task's settings, with the script's ``main`` and its command line.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_apps.studies.defaults import JointBox, default_gains
from pbsmc_apps.studies.run_report import law_line, law_summary, run_summary
from pbsmc_robot.controllers.pbsmc import PBSMCController
from pbsmc_robot.discretization import DEFAULT_DISCRETIZATION, Discretization
from pbsmc_robot.feasibility.search_result import GainSearchResult
from pbsmc_robot.model import RobotModel
from pbsmc_robot.potentials import NormPotential
from pbsmc_robot.surfaces import LinearSurface
from pbsmc_robot.task_space import joint_trajectory_for_task, task_in_front
from pbsmc_robot.trajectories import ConstantTrajectory


@dataclass(frozen=True)
class TaskTrackingRun:
    """One plant's run: its label, the simulation result and the summary (law keys included)."""

    label: str
    result: Any = field(repr=False)
    summary: dict


@dataclass(frozen=True)
class TaskTrackingReport:
    """Everything a task-tracking script reports.

    Attributes:
        robot: The controller's model.
        gains: The gain search result (K, factor, margin, method).
        trajectory: The joint spline of the task.
        runs: The exact plant first, then the perturbed one.
        law: :func:`~pbsmc_apps.studies.run_report.law_summary` of the controllers (discretization,
            period, horizon, disturbance gain), printed once above the runs.
    """

    robot: RobotModel
    gains: Any = field(repr=False)
    trajectory: Any = field(repr=False)
    runs: tuple[TaskTrackingRun, ...]
    law: dict = field(default_factory=dict)

    def text(self) -> str:
        """Printable report of the gains, the law and every run."""
        lines = [repr(self.robot), self.gains.summary()]
        if self.law:
            lines.append(law_line(self.law))
        lines.append("")
        for run in self.runs:
            lines.append(f"--- {run.label}: status {run.result.status}")
            lines += run.summary["lines"]
            lines.append("")
        return "\n".join(lines)


def joint_box_of(robot: RobotModel, trajectory: Any, duration: float, samples: int = 400) -> JointBox:
    """Tangent box (around neutral) that ``trajectory`` visits over ``[0, duration]``."""
    q_ref = robot.neutral()
    offsets = np.array(
        [pin.difference(robot.model, q_ref, trajectory(t)[0]) for t in np.linspace(0, duration, samples)]
    )
    return JointBox(offsets.min(axis=0), offsets.max(axis=0))


def run_task_tracking(
    robot: RobotModel,
    q_start: np.ndarray,
    *,
    duration: float = 10.0,
    radius: float = 0.1,
    omega: float = 1.0,
    shape: str = "circle",
    potential: NormPotential | None = None,
    payload: float = 1.0,
    friction_scale: float = 2.0,
    torque_rate_limit: float | None = None,
    search_budget: float | None = None,
    discretization: Discretization = DEFAULT_DISCRETIZATION,
    gains: GainSearchResult | None = None,
) -> TaskTrackingReport:
    """Track an end-effector task on the exact plant and on a perturbed one.

    Args:
        robot: The arm (gravity on).
        q_start: Start configuration ``(nq,)``; the task starts at its end effector, at rest.
        duration: Simulated seconds per run.
        radius, omega, shape: The task (:func:`pbsmc_robot.task_space.task_in_front`).
        potential: U(sigma); default ``NormPotential(2, 1, 2)`` (r = 1 rejects the payload: docs/simulation.md).
        payload: Perturbed plant: point mass at the end effector, kg (the controller does not know it).
        friction_scale: Perturbed plant: factor on the URDF damping.
        torque_rate_limit: Report the peak torque rate against this limit, N m/s, and hold the law's
            torque within it from the first command (``PBSMCController(limits=Limits(rate=...))`` at the
            limit less 1e-6 relative, :func:`~pbsmc_apps.studies.law_tuning.law_rate_limit`); None: the
            law runs unlimited and no rate is checked.
        search_budget: Optional time limit of the gain search, s (default none: deterministic).
        discretization: How the law is sampled, with its control period (plant 5x faster):
            :class:`~.discretization.ImplicitStep` (default, 1 kHz) or :class:`~.discretization.ExplicitStep`.
        gains: A previous report's ``gains`` (a gain search result with ``K`` and
            ``factor``) to reuse instead of searching: the same task with another law.

    Raises:
        ParameterError: A bad discretization, horizon or gain, or a horizon or gain with the
            explicit law (checked before the gain search).
    """
    from pbsmc_apps.studies.law_tuning.evaluate import law_rate_limit
    from pbsmc_apps.studies.simulation_options import plant_and_measurement
    from pbsmc_robot.limits.bundle import Limits
    from pbsmc_robot.simulation.model_error import perturbed_model
    from pbsmc_robot.simulation.simulator import simulate

    options: dict[str, Any] = {"discretization": discretization}
    if torque_rate_limit is not None:
        options["limits"] = Limits(rate=law_rate_limit(torque_rate_limit))
    control_rate = discretization.rate
    potential = potential or NormPotential(2.0, 1.0, 2.0)
    # Refuse bad law options now, not after the IK and the gain search.
    PBSMCController(robot, ConstantTrajectory(q_start, robot.nv), LinearSurface(np.eye(robot.nv)), potential,
                    **options)  # fmt: skip
    task = task_in_front(robot, q_start, radius=radius, omega=omega, shape=shape)
    # The spline runs one second past the simulation, so the last samples do not see its
    # stop (it holds the final knot at rest).
    trajectory = joint_trajectory_for_task(robot, task, duration + 1.0, q_start)
    box = joint_box_of(robot, trajectory, duration + 1.0)
    if gains is None:
        gains = default_gains(robot, box, control_rate=control_rate, time_budget=search_budget)
    plants = [
        ("exact plant", None),
        (
            f"model error: payload {payload:g} kg at the end effector, friction x{friction_scale:g}",
            perturbed_model(robot, payload=payload, friction_scale=friction_scale),
        ),
    ]
    runs = []
    for label, plant in plants:
        controller = PBSMCController(
            robot, trajectory, LinearSurface(gains.K), potential, factor=gains.factor, **options
        )
        # Encoders measure q and v: the controller forms p with its own model ("velocity").
        plant_object, measurement = plant_and_measurement(robot, plant, feedback="velocity")
        result = simulate(controller, duration, q0=q_start, plant=plant_object, measurement=measurement)
        summary = {**law_summary(controller), **run_summary(robot, result, torque_rate_limit)}
        runs.append(TaskTrackingRun(label, result, summary))
    return TaskTrackingReport(robot, gains, trajectory, tuple(runs), law_summary(controller))


@dataclass(frozen=True, eq=False)
class TaskTrackingExample:
    """One arm's task-tracking script: what differs between ``examples/ur5_tracking.py`` and the Panda's.

    Attributes:
        robot: example-robot-data name of the arm.
        q_start: Start configuration ``(nq,)``, away from singularities.
        potential: U(sigma).
        payload: Perturbed plant: point mass at the end effector, kg.
        description: One line for the command line's help.
        locked_joints: Joints frozen when the arm is loaded (a gripper's fingers).
        torque_rate_limit: The torque-rate limit the law holds and the report checks, N m/s (None: none).
    """

    robot: str
    q_start: np.ndarray
    potential: NormPotential
    payload: float
    description: str
    locked_joints: tuple[str, ...] = ()
    torque_rate_limit: float | None = None

    def main(
        self,
        duration: float = 10.0,
        search_budget: float | None = None,
        discretization: Discretization = DEFAULT_DISCRETIZATION,
        gains: GainSearchResult | None = None,
    ) -> TaskTrackingReport:
        """Gains (searched unless given), then the exact and the perturbed plant, implicit law unless told otherwise.

        A 10 cm circle at 1 rad/s, friction doubled on the perturbed plant; the report is
        printed and returned. Arguments as :func:`run_task_tracking`.
        """
        robot = RobotModel.from_example_robot_data(self.robot, locked_joints=self.locked_joints)
        report = run_task_tracking(
            robot, self.q_start, duration=duration, radius=0.1, omega=1.0,
            potential=self.potential, payload=self.payload, friction_scale=2.0,
            torque_rate_limit=self.torque_rate_limit, search_budget=search_budget,
            discretization=discretization, gains=gains,
        )  # fmt: skip
        print(report.text())
        return report

    def cli(self, argv: list[str] | None = None) -> TaskTrackingReport:
        """The script's command line: ``[duration_s]`` and the law options; ``argv`` default: ``sys.argv[1:]``."""
        from pbsmc_apps.commands.law_options import add_law_arguments, discretization_from_args

        parser = argparse.ArgumentParser(description=self.description)
        parser.add_argument("duration", nargs="?", type=float, default=10.0, help="simulated seconds (default 10)")
        add_law_arguments(parser)
        args = parser.parse_args(argv)
        step = discretization_from_args(args, DEFAULT_DISCRETIZATION.rate)  # the spelling of pbsmc simulate
        return self.main(args.duration, search_budget=args.search_budget, discretization=step)
