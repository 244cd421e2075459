r"""The plant engine on MuJoCo: :class:`MujocoPlant` (a :class:`~pbsmc_robot.simulation.engines.Plant`).

:class:`MujocoPlant` is the ``"mujoco"`` engine of ``simulate(..., plant=...)``; each run it makes a
:class:`MujocoStepper` (the same interface as :class:`~pbsmc_robot.simulation.plant.PinocchioStepper`: a
fixed step, ``advance`` over a number of steps).

MuJoCo integrates :math:`M(q)\dot v + n(q, v) + D_0 v = \tau + d_m` on a model built from the
arm's URDF (:func:`pbsmc_robot.mujoco_model.build_mujoco_model`: joints matched by name,
continuous joints as hinges, constraints off unless :class:`~pbsmc_robot.mujoco_model.MujocoOptions`
asks). The torque and the matched disturbance go into ``qfrc_applied``, not actuators: MuJoCo's
URDF importer turns each ``<limit effort>`` into a joint ``actuatorfrcrange`` that would clip
actuator forces silently, while the simulator saturates by itself (``saturate=True``).

Integrators (:data:`~pbsmc_robot.mujoco_model.MUJOCO_INTEGRATORS`) over one plant step
:math:`h` (MuJoCo's ``timestep``):

* ``"implicitfast"`` (default): :math:`(M + h D_0)(v^+ - v) = h(\tau + d_m - D_0 v - n(q, v))`,
  :math:`q^+ = q \oplus h v^+`: the joint damping implicit, the rest explicit. That is the
  Pinocchio plant's ``"semi-implicit"`` scheme, so both engines agree to rounding on an exact
  model; stiff light links with heavy damping stay stable at any step.
* ``"implicit"``: also the Coriolis derivatives implicit.
* ``"rk4"``: explicit Runge-Kutta 4 (damping explicit: stable only for :math:`h` below about
  :math:`2.8\,m/\nu` on each damped mode).
* ``"euler"``: MuJoCo's semi-implicit Euler (its joint damping implicit too).

Disturbances, evaluated at the start of each plant step with :math:`p = M(q) v` from MuJoCo:

* matched :math:`d_m(t, q, p)` (N m) is added to ``qfrc_applied``, held over the step;
* unmatched :math:`d_{um}(t, q, p)` (rad/s, :math:`\dot q = v + d_{um}`) is a second
  sub-step after MuJoCo's (Lie splitting): :math:`q \leftarrow q \oplus h\,d_{um}` with the
  momentum held, :math:`v \leftarrow M(q^+)^{-1} M(q) v`. The two flows add up to the paper's
  vector field (the :math:`-\dot M(d_{um}) v` term of the Pinocchio plant is the drift at fixed
  :math:`p`); the splitting is first-order accurate, the order of the Euler schemes, so the
  engines differ by :math:`O(h)` under an unmatched disturbance.

A state that blows up stays blown up (MuJoCo's automatic reset is disabled): the simulator
ends the run as ``"diverged"`` and keeps the samples before it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.mujoco_model import (
    MUJOCO_INTEGRATORS,
    MujocoModel,
    MujocoOptions,
    build_mujoco_model,
    dry_friction_of,
    import_mujoco,
)
from pbsmc_robot.simulation.disturbances import Disturbance, Disturbances
from pbsmc_robot.simulation.engines import (
    DEFAULT_MAX_VELOCITY,
    StepperBackedPlant,
    plant_rate_value,
    substeps_per_period,
)
from pbsmc_robot.simulation.plant import _call


class MujocoPlant(StepperBackedPlant):
    """MuJoCo as the plant engine (:class:`~pbsmc_robot.simulation.engines.Plant`), on the arm's URDF.

    ``simulate(controller, T, plant=MujocoPlant(controller.robot, "rk4"))`` runs the controller on MuJoCo's
    RK4. MuJoCo's model is built at each :meth:`reset` (its ``timestep`` is the plant step of that run's
    control period), with two fresh ``MjData``.

    Args:
        robot: The plant's model: an arm loaded from a URDF, or a copy with model error
            (:func:`~pbsmc_robot.simulation.model_error.perturbed_model`) together with ``source``.
        integrator: One of :data:`~pbsmc_robot.mujoco_model.MUJOCO_INTEGRATORS` (module docstring).
        plant_rate: MuJoCo's rate ``1 / timestep``, Hz; default five times the control rate; rounded
            up to a whole multiple of it.
        source: The arm whose URDF is imported when ``robot`` has none (the nominal model of a
            perturbed plant); it must have ``robot``'s joints.
        options: Joint limits, floor, friction loss (:class:`~pbsmc_robot.mujoco_model.MujocoOptions`).
            A plant carrying dry friction (:func:`~pbsmc_robot.simulation.model_error.perturbed_model` with
            ``coulomb=``) turns the friction loss on by itself (docs/simulation.md, "Coulomb friction
            and armature").
        torque_limit: The actuators' limits ``(nv,)``, N m: the torque is clipped to them (the hits
            counted) and they are the verdict's effort limits; default None: no saturation.
        max_velocity: Divergence bound, rad/s: a velocity beyond it ends the run as ``"diverged"``.

    Raises:
        ParameterError: MuJoCo not installed (with the install command), an unknown integrator, a rate,
            limit or bound that is not positive, a ``source`` with other joints, a plant with Stribeck friction
            (static above Coulomb: MuJoCo has none).
        UnsupportedModelError, ModelError: At :meth:`reset`, see :func:`~pbsmc_robot.mujoco_model.build_mujoco_model`.
    """

    engine = "mujoco"

    def __init__(
        self,
        robot: RobotModel,
        integrator: str = "implicitfast",
        plant_rate: float | None = None,
        *,
        source: RobotModel | None = None,
        options: MujocoOptions | None = None,
        torque_limit: ArrayLike | None = None,
        max_velocity: float = DEFAULT_MAX_VELOCITY,
    ) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        self._set_actuators(robot, torque_limit, max_velocity)
        if integrator not in MUJOCO_INTEGRATORS:
            raise ParameterError(f"mujoco_integrator must be one of {MUJOCO_INTEGRATORS}, got {integrator!r}")
        if source is not None and source is not robot and source.joint_names != robot.joint_names:
            raise ParameterError(f"the plant's joints {robot.joint_names} are not the arm's {source.joint_names}")
        dry_friction_of(robot)  # a Stribeck bump is refused here, not at the first reset
        import_mujoco()
        self.robot = robot
        self.mujoco_integrator = integrator
        self.integrator = f"mujoco:{integrator}"
        self.plant_rate = plant_rate_value(plant_rate)
        self.source = source
        self.options = options
        self.rate = math.nan
        self.substeps = 0
        self._stepper: MujocoStepper | None = None

    @classmethod
    def from_shortcuts(cls, arm: RobotModel, model: RobotModel, options: Mapping[str, Any]) -> MujocoPlant:
        """The plant of ``model`` on the engine ``"mujoco"`` with ``mujoco_integrator``, ``mujoco_options``.

        ``plant_rate`` applies as on the Pinocchio plant.

        ``scipy_method``, ``rtol`` and ``atol`` are ignored (the scipy integrator's).

        Raises:
            ParameterError: ``integrator`` other than ``"semi-implicit"`` (the Pinocchio plant's).
        """
        integrator = options.get("integrator", "semi-implicit")
        if integrator != "semi-implicit":
            raise ParameterError(
                f"integrator={integrator!r} is the Pinocchio plant's; with engine='mujoco' choose "
                "mujoco_integrator='implicitfast' (the same scheme as 'semi-implicit') or 'rk4'"
            )
        actuators = {name: options[name] for name in ("torque_limit", "max_velocity") if name in options}
        return cls(model, options.get("mujoco_integrator", "implicitfast"), options.get("plant_rate"),
                   source=arm, options=options.get("mujoco_options"), **actuators)  # fmt: skip

    def reset(self, q0: np.ndarray, v0: np.ndarray, period: float, disturbances: Disturbances) -> None:
        """A fresh MuJoCo model and data (:class:`MujocoStepper`) of step ``period / substeps``."""
        self.substeps = substeps_per_period(period, self.plant_rate)
        self._stepper = MujocoStepper(self.robot, period / self.substeps, self.mujoco_integrator,
                                      disturbances.matched, disturbances.unmatched, source=self.source,
                                      options=self.options)  # fmt: skip
        self.rate = (1.0 / period) * self.substeps

    def __repr__(self) -> str:
        rate = "default" if self.plant_rate is None else f"{self.plant_rate:g} Hz"
        return f"MujocoPlant(robot={self.robot.name!r}, integrator={self.mujoco_integrator!r}, plant_rate={rate})"


class MujocoStepper:
    """One simulated arm on MuJoCo: its model, two ``MjData`` (stepping, momentum) and an integrator of fixed step.

    Args:
        robot: The plant's model: an arm loaded from a URDF, or a copy with model error
            (:func:`~pbsmc_robot.simulation.model_error.perturbed_model`) together with ``source``.
        step: MuJoCo's step :math:`h`, s.
        integrator: One of :data:`~pbsmc_robot.mujoco_model.MUJOCO_INTEGRATORS`.
        matched: :math:`d_m(t, q, p)` (N m) or None.
        unmatched: :math:`d_{um}(t, q, p)` (rad/s) or None.
        source: The arm whose URDF is imported when ``robot`` has none (the nominal model of a
            perturbed plant); ``robot``'s inertias, damping, armature and friction are then set
            on MuJoCo's model by name.
        options: Joint limits, floor, friction loss (:class:`~pbsmc_robot.mujoco_model.MujocoOptions`).

    Raises:
        ParameterError: MuJoCo not installed, bad step, integrator or disturbances.
        UnsupportedModelError, ModelError: See :func:`~pbsmc_robot.mujoco_model.build_mujoco_model`.
    """

    def __init__(
        self,
        robot: RobotModel,
        step: float,
        integrator: str = "implicitfast",
        matched: Disturbance | None = None,
        unmatched: Disturbance | None = None,
        *,
        source: RobotModel | None = None,
        options: MujocoOptions | None = None,
    ) -> None:
        if integrator not in MUJOCO_INTEGRATORS:
            raise ParameterError(f"mujoco_integrator must be one of {MUJOCO_INTEGRATORS}, got {integrator!r}")
        if not (step > 0.0 and np.isfinite(step)):
            raise ParameterError(f"the plant step must be positive and finite, got {step!r}")
        for name, func in (("matched_disturbance", matched), ("unmatched_disturbance", unmatched)):
            if func is not None and not callable(func):
                raise ParameterError(f"{name} must be callable (t, q, p) -> (nv,), got {type(func).__name__}")
        self._mj = import_mujoco()
        urdf_arm = robot if robot.urdf_source is not None or source is None else source
        self.engine: MujocoModel = build_mujoco_model(
            urdf_arm,
            dynamics=None if urdf_arm is robot else robot,
            options=options,
            timestep=float(step),
            integrator=integrator,
        )
        self.robot = robot
        self.model = self.engine.model
        self.data = self._mj.MjData(self.model)
        self._mdata = self._mj.MjData(self.model)
        self.nq, self.nv = robot.nq, robot.nv
        self.step = float(step)
        self.integrator = integrator
        self.matched = matched
        self.unmatched = unmatched
        self._disturbed = matched is not None or unmatched is not None
        # MuJoCo prints (and logs to MUJOCO_LOG.TXT in the working directory) the first warning of each
        # kind per MjData; counting from 1 keeps it silent, and the counters tell that it happened.
        mj = self._mj
        self._watched = [int(mj.mjtWarning.mjWARN_BADQACC), int(mj.mjtWarning.mjWARN_BADQVEL),
                         int(mj.mjtWarning.mjWARN_BADQPOS)]  # fmt: skip
        for data in (self.data, self._mdata):
            for kind in self._watched:
                data.warning[kind].number = 1
        self._buffer = np.zeros(self.model.nv)
        self._result = np.zeros(self.model.nv)

    # ------------------------------------------------------------------ state
    def _inertia_at(self, qpos: np.ndarray) -> Any:
        """The momentum data with M computed at MuJoCo's ``qpos``."""
        mj, m, d = self._mj, self.model, self._mdata
        d.qpos[:] = qpos
        mj.mj_kinematics(m, d)
        mj.mj_comPos(m, d)
        mj.mj_makeM(m, d)
        return d

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, ``(nv,)`` (N m s), from MuJoCo's inertia (``mj_mulM``)."""
        d = self._inertia_at(self.engine.qpos(q))
        self._mj.mj_mulM(self.model, d, self._result, self.engine.qvel(v, self._buffer))
        return self.engine.velocity(self._result)

    def _drift(self, d_um: np.ndarray) -> None:
        r"""The unmatched sub-step: :math:`q \oplus h d_{um}` at fixed momentum (module docstring)."""
        mj, m, d = self._mj, self.model, self.data
        qpos = np.array(d.qpos)
        md = self._inertia_at(qpos)
        p = np.zeros(m.nv)
        mj.mj_mulM(m, md, p, np.array(d.qvel))
        mj.mj_integratePos(m, qpos, self.engine.qvel(d_um), self.step)
        md = self._inertia_at(qpos)
        mj.mj_factorM(m, md)
        v = np.zeros((1, m.nv))
        mj.mj_solveM(m, md, v, p.reshape(1, m.nv))
        d.qpos[:] = qpos
        d.qvel[:] = v[0]

    # ------------------------------------------------------------- advancing
    def advance(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """State after ``substeps`` MuJoCo steps under the held torque ``tau`` (ZOH).

        Args:
            t: Time at the start, s.
            q: Configuration ``(nq,)`` (Pinocchio's coordinates).
            v: Velocity ``(nv,)``, rad/s.
            tau: Applied joint torque ``(nv,)``, N m, held constant.
            substeps: Number of steps of size :attr:`step`.

        Returns:
            ``(q, v)`` at ``t + substeps * step`` (new arrays, Pinocchio's coordinates). A state
            that blew up is returned as it is (non-finite or huge), for the simulator to report.
        """
        mj, m, d, engine = self._mj, self.model, self.data, self.engine
        engine.qpos(q, d.qpos)
        d.qvel[:] = 0.0
        engine.qvel(v, d.qvel)
        d.qfrc_applied[:] = 0.0
        d.time = t
        if not self._disturbed:
            engine.qvel(tau, d.qfrc_applied)
            mj.mj_step(m, d, int(substeps))
            return engine.configuration(d.qpos), engine.velocity(d.qvel)
        h = self.step
        for j in range(int(substeps)):
            qj, vj = engine.configuration(d.qpos), engine.velocity(d.qvel)
            p = self.momentum(qj, vj)
            d_m = _call(self.matched, "matched_disturbance", t + j * h, qj, p, self.nv)
            d_um = _call(self.unmatched, "unmatched_disturbance", t + j * h, qj, p, self.nv)
            engine.qvel(tau if d_m is None else tau + d_m, d.qfrc_applied)
            mj.mj_step(m, d)
            if d_um is not None:
                self._drift(d_um)
        return engine.configuration(d.qpos), engine.velocity(d.qvel)

    def __repr__(self) -> str:
        return f"MujocoStepper(robot={self.robot.name!r}, integrator={self.integrator!r}, step={self.step:g})"
