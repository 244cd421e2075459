r"""The scenarios of the campaign and the design every run shares.

A :class:`Scenario` is one plant and environment (model error, disturbance, noise,
control rate, sensor, the faults of a real control loop, the joints' dry friction and armature);
:data:`FULL_SCENARIOS` and
:data:`QUICK_SCENARIOS` are the sets of ``pbsmc compare`` and ``pbsmc compare --quick``. A
:class:`CampaignSetup` is what every run shares: the arm, the trajectory, the bandwidth
:math:`\omega` and PBSMC's surface (:func:`default_setup`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pbsmc_apps.studies.campaign.joint_friction import SCENARIO_NAME, ArmFriction, arm_friction
from pbsmc_apps.studies.campaign.link_error import SCENARIO_NAME as LINK_ERROR_NAME
from pbsmc_apps.studies.campaign.link_error import ArmModelError, arm_model_error
from pbsmc_apps.studies.campaign.tuning import feasible_factor, surface_gains
from pbsmc_apps.studies.defaults import default_joint_trajectory
from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.disturbances import SineDisturbance, StepDisturbance
from pbsmc_robot.simulation.faults import LoopFaults, real_loop_faults

MATCHED_STEP_START = 1.0
"""Switch-on time of the matched step, s."""
MATCHED_SINE_FREQUENCY = 2.0
"""Frequency of the matched sine, Hz."""
UNMATCHED_AMPLITUDE = 0.05
"""Amplitude of the unmatched sine on every joint, rad/s."""
UNMATCHED_FREQUENCY = 1.5
"""Frequency of the unmatched sine, Hz."""
NOISE_Q = 1e-4
"""Standard deviation of the noise on q, rad (encoder-like)."""
NOISE_V = 1e-3
"""Standard deviation of the noise on the velocity, rad/s."""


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
        control_rate: Controller rate of the run, Hz; :func:`~pbsmc_apps.studies.campaign.run_one`
            sets it to the scenario's, so an implicit PBSMC is built with ``period = 1 / control_rate``.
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


@dataclass(frozen=True)
class Scenario:
    """One plant and environment of the campaign.

    Attributes:
        name: Row label.
        payload_fraction: Point mass at the end effector, as a fraction of the arm's mass.
        friction_scale: Factor on the URDF damping of the plant.
        joint_friction: Give the plant the arm's Coulomb/Stribeck friction and armature
            (:func:`~pbsmc_apps.studies.campaign.joint_friction.arm_friction`: a sourced table, else the
            generic rule), which the controllers' model does not have.
        link_error: Give the plant every link's model error, the arm's armature and added damping
            (:func:`~pbsmc_apps.studies.campaign.link_error.arm_model_error`, per arm).
        matched: ``None``, ``"step"`` or ``"sine"``: matched torque disturbance d_m.
        unmatched: Add a sinusoidal unmatched disturbance d_um (rad/s) to q_dot.
        noise: Gaussian measurement noise on q and p.
        control_rate: Controller rate, Hz.
        engine: The plant's engine, ``"pinocchio"`` or ``"mujoco"`` (:func:`pbsmc_robot.simulation.simulator.simulate`).
        mujoco_integrator: MuJoCo's integrator (``engine="mujoco"``), e.g. ``"rk4"``.
        sensor: A sensor preset (:data:`pbsmc_robot.simulation.sensors.SENSOR_PRESETS`), or None
            for exact measurements; the controller then gets ``(q, v)`` from it (velocity feedback).
        faults: The faults of a real control loop (:class:`~pbsmc_robot.simulation.faults.LoopFaults`),
            or a function of the run length returning them (picklable, e.g.
            :func:`~pbsmc_robot.simulation.faults.real_loop_faults`, which places its dropout and spike
            at 40% and 70% of the run); None: a perfect loop.
        on_controller_error: ``"stop"`` or ``"hold"`` (:func:`pbsmc_robot.simulation.simulator.simulate`): whether a
            library error of the controller ends the run or holds the previous torque.
    """

    name: str
    payload_fraction: float = 0.0
    friction_scale: float = 1.0
    joint_friction: bool = False
    link_error: bool = False
    matched: str | None = None
    unmatched: bool = False
    noise: bool = False
    control_rate: float = 1000.0
    engine: str = "pinocchio"
    mujoco_integrator: str = "implicitfast"
    sensor: str | None = None
    faults: LoopFaults | Callable[[float], LoopFaults] | None = None
    on_controller_error: str = "stop"

    def unavailable(self) -> str | None:
        """Why this scenario cannot run on this install, or None when it can.

        A ``"mujoco"`` scenario needs the ``mujoco`` package (the ``mujoco`` extra,
        ``pip install ".[mujoco]"``): without it, the message of
        :func:`pbsmc_robot.mujoco_model.import_mujoco`, which names that command.
        """
        if self.engine != "mujoco":
            return None
        from pbsmc_robot.exceptions import ParameterError
        from pbsmc_robot.mujoco_model import import_mujoco

        try:
            import_mujoco()
        except ParameterError as exc:
            return str(exc)
        return None

    def loop_faults(self, setup: CampaignSetup) -> LoopFaults | None:
        """The loop faults of a run of ``setup.duration`` s (None: a perfect loop)."""
        if self.faults is None or isinstance(self.faults, LoopFaults):
            return self.faults
        return self.faults(setup.duration)

    def plant(self, setup: CampaignSetup) -> RobotModel | None:
        """The plant of this scenario: ``setup.robot`` with its payload, friction, link errors and armature.

        None if unperturbed. With both ``joint_friction`` and ``link_error`` the armature of the two adds up.
        """
        if self.payload_fraction == 0.0 and self.friction_scale == 1.0 and not (self.joint_friction or self.link_error):
            return None
        from pbsmc_robot.simulation.model_error import perturbed_model

        arm_mass = float(sum(inertia.mass for inertia in setup.robot.model.inertias))
        dry = self.friction_values(setup)
        options: dict[str, Any] = dict(dry.plant_options()) if dry is not None else {}
        if self.link_error:
            extra = self.model_error_values(setup).plant_options(setup.robot)  # type: ignore[union-attr]
            if "armature" in options:
                extra["armature"] = extra["armature"] + options["armature"]
            options |= extra
        return perturbed_model(
            setup.robot, payload=self.payload_fraction * arm_mass, friction_scale=self.friction_scale, **options,
        )  # fmt: skip

    def model_error_values(self, setup: CampaignSetup) -> ArmModelError | None:
        """The link errors, armature and damping this scenario's plant carries (None: no link model error)."""
        return arm_model_error(setup.robot) if self.link_error else None

    def friction_values(self, setup: CampaignSetup) -> ArmFriction | None:
        """The dry friction and armature this scenario's plant carries (None: none beyond the URDF's damping)."""
        return arm_friction(setup.robot) if self.joint_friction else None

    def simulation_options(self, setup: CampaignSetup) -> dict[str, Any]:
        """The disturbance and noise keywords of :func:`pbsmc_robot.simulation.simulator.simulate` for this scenario.

        The matched step and sine have the magnitude ``setup.disturbance_scale`` (N m per
        joint); the unmatched sine :data:`UNMATCHED_AMPLITUDE` rad/s on every joint.
        """
        options: dict[str, Any] = {}
        if self.matched == "step":
            options["matched_disturbance"] = StepDisturbance(setup.disturbance_scale, MATCHED_STEP_START)
        elif self.matched == "sine":
            options["matched_disturbance"] = SineDisturbance(setup.disturbance_scale, MATCHED_SINE_FREQUENCY)
        if self.unmatched:
            amplitude = np.full(setup.robot.nv, UNMATCHED_AMPLITUDE)
            options["unmatched_disturbance"] = SineDisturbance(amplitude, UNMATCHED_FREQUENCY)
        if self.noise:
            options["noise_q"] = NOISE_Q
            options["noise_v"] = NOISE_V
        if self.engine != "pinocchio":
            options["engine"] = self.engine
            options["mujoco_integrator"] = self.mujoco_integrator
        if self.sensor is not None:
            options["sensor"] = self.sensor  # the runs use velocity feedback: what a sensor gives
        faults = self.loop_faults(setup)
        if faults is not None:
            options["faults"] = faults
        if self.on_controller_error != "stop":
            options["on_controller_error"] = self.on_controller_error
        return options


FRICTION_SCENARIO = Scenario(SCENARIO_NAME, joint_friction=True)
"""The plant with its joints' Coulomb/Stribeck friction and armature
(:func:`~pbsmc_apps.studies.campaign.joint_friction.arm_friction`, per arm with its source), integrated
with stiction; the controllers' model has neither. "friction x2" only scales the URDF damping, which
the UR5's URDF does not have."""

LINK_ERROR_SCENARIO = Scenario(LINK_ERROR_NAME, link_error=True)
"""The plant with every link's mass, CoM and inertia 30% off (one seeded, physically consistent draw), the arm's
rotor inertia and added joint damping (:func:`~pbsmc_apps.studies.campaign.link_error.arm_model_error`, per arm);
the controllers' model is the URDF's."""

REAL_LOOP_SCENARIO = Scenario("real loop", faults=real_loop_faults, on_controller_error="hold")
"""The exact plant behind a real 1 kHz loop (:func:`~pbsmc_robot.simulation.faults.real_loop_faults`: clock
jitter +-10%, one call in 200 missed, a 5-cycle dropout at 40% of the run, a +100 rad/s one-sample
velocity spike at 70%); a controller error holds the previous torque and is counted."""

FULL_SCENARIOS: tuple[Scenario, ...] = (
    Scenario("exact"),
    Scenario("payload +20%", payload_fraction=0.2),
    Scenario("friction x2", friction_scale=2.0),
    FRICTION_SCENARIO,
    LINK_ERROR_SCENARIO,
    Scenario("matched step", matched="step"),
    Scenario("matched sine", matched="sine"),
    Scenario("unmatched", unmatched=True),
    Scenario("noise", noise=True),
    Scenario("250 Hz", control_rate=250.0),
    Scenario("mujoco rk4", engine="mujoco", mujoco_integrator="rk4"),
    Scenario("encoders", sensor="franka-like"),
    REAL_LOOP_SCENARIO,
)
"""The scenarios of ``pbsmc compare``: "mujoco rk4" runs the plant in MuJoCo (RK4, an integration
independent of the library's), "encoders" measures it with the franka-like sensor (quantized q,
filtered-difference velocity, one period of delay), "real loop" behind the faults of a real
control loop (:data:`REAL_LOOP_SCENARIO`)."""
QUICK_SCENARIOS: tuple[Scenario, ...] = (
    Scenario("exact"),
    Scenario("payload +20%", payload_fraction=0.2),
    Scenario("matched step", matched="step"),
    Scenario("noise", noise=True),
    Scenario("250 Hz", control_rate=250.0),
    Scenario("mujoco rk4", engine="mujoco", mujoco_integrator="rk4"),
    Scenario("encoders", sensor="franka-like"),
    REAL_LOOP_SCENARIO,
)
"""The ``--quick`` set; it keeps the noise and encoder scenarios, where the horizon sweep runs, and the real loop."""

NOISE_SCENARIO = Scenario("noise", noise=True)
"""A scenario of the horizon sweep (:func:`~pbsmc_apps.studies.campaign.horizon_specs`)."""
ENCODER_SCENARIO = Scenario("encoders", sensor="franka-like")
"""The realistic-measurement scenario; the horizon sweep runs there too."""


def unavailable_scenarios(scenarios: Sequence[Scenario]) -> dict[str, str]:
    """The scenarios of ``scenarios`` that cannot run here, by name, with why (:meth:`Scenario.unavailable`)."""
    reasons = {s.name: s.unavailable() for s in scenarios}
    return {name: why for name, why in reasons.items() if why is not None}


def default_setup(
    robot: RobotModel, duration: float = 6.0, bandwidth: float = 5.0, amplitude: float = 0.3
) -> CampaignSetup:
    r"""The campaign's default design on ``robot``.

    The trajectory is a joint sinusoid of ``amplitude`` (rad, clipped to 40% of each
    joint's range) about the middle of the joint box; the PBSMC factor is the one for
    which :math:`K = \omega T(q_0)^{-1}` keeps Lambda~ positive over the trajectory box
    (:func:`~pbsmc_apps.studies.campaign.tuning.feasible_factor`, Cholesky preferred);
    the matched disturbance is :math:`0.2\,\omega^2\,\mathrm{diag}(M(q_0))` N m.

    Args:
        robot: The arm.
        duration: Run length, s.
        bandwidth: :math:`\omega`, rad/s.
        amplitude: Trajectory amplitude per joint, rad.

    Returns:
        The shared design, at the default control rate (1 kHz).
    """
    # omega_i = 2 pi / period * linspace(0.8, 1.2): period 2 pi gives 0.8 to 1.2 rad/s.
    trajectory, box = default_joint_trajectory(robot, amplitude=amplitude, period=2 * np.pi, fraction=0.4)
    center_offset = 0.5 * (box.lower + box.upper)
    amp = 0.5 * (box.upper - box.lower)
    q_center = trajectory(0.0)[0]
    mass0 = robot.inertia(q_center)
    factor = feasible_factor(robot, bandwidth, q_center, center_offset, amp)
    gains = surface_gains(robot, bandwidth, q_center, factor)
    scale = 0.2 * bandwidth**2 * np.diag(mass0)
    return CampaignSetup(robot, trajectory, q_center, bandwidth, factor, gains, duration, scale)


def with_duration(setup: CampaignSetup, duration: float) -> CampaignSetup:
    """The same setup with another run length (s)."""
    return replace(setup, duration=duration)
