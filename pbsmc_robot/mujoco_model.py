r"""A second engine: MuJoCo's model of a :class:`~pbsmc_robot.model.RobotModel`, built from the same URDF.

The MuJoCo model goes through MuJoCo's own URDF importer (an independent reading of the
file, not a copy of Pinocchio's model), from the text recorded in
:attr:`RobotModel.urdf_source <pbsmc_robot.model.RobotModel.urdf_source>`:

* ``<visual>`` and ``<collision>`` elements are removed (so ``package://`` meshes never reach
  the importer); with a floor (:class:`MujocoOptions`) the collision meshes are kept, their
  paths resolved to files;
* each locked joint becomes a fixed joint whose origin carries the joint's reference value
  (a revolute angle folded into the rotation, a prismatic offset into the translation), as
  Pinocchio's reduced model freezes it; ``<mimic>`` tags of locked joints go with them;
* the compiler runs with ``fusestatic="false"`` (every link stays a body) and
  ``inertiafromgeom="false"`` (no inertia is ever derived from geometry), and the URDF's own
  ``<mujoco>`` extension, if any, is dropped (``balanceinertia`` or ``boundmass`` there
  would change the inertias);
* continuous joints are hinges: Pinocchio's :math:`(\cos\theta, \sin\theta)` is MuJoCo's
  angle :math:`\theta = \operatorname{atan2}(\sin, \cos)`; joints are matched by name, so
  the orders of ``qpos`` and ``qvel`` need not be Pinocchio's;
* damping and friction loss come from the URDF through MuJoCo's importer and are asserted
  equal to Pinocchio's; the armature, which a URDF does not carry (Pinocchio's may come from
  an SRDF), and gravity are set from Pinocchio's model;
* MuJoCo's constraints (joint limits, contacts, friction loss) are disabled unless
  :class:`MujocoOptions` asks for them, so by default both engines integrate
  :math:`M(q)\dot v + n(q, v) + D_0 v = \tau`;
* a plant that carries dry friction (:func:`~pbsmc_robot.simulation.model_error.perturbed_model` with
  ``coulomb=``, a :class:`~pbsmc_robot.simulation.friction.JointFriction`) turns MuJoCo's friction
  loss on, the Coulomb levels as ``dof_frictionloss``, as the Pinocchio plant applies them, with
  :data:`DRY_FRICTION_NOSLIP_ITERATIONS` no-slip iterations (MuJoCo's friction loss is a soft
  constraint). MuJoCo has no Stribeck bump: a plant whose static friction exceeds its Coulomb
  friction is refused.

A plant with model error (:func:`~pbsmc_robot.simulation.model_error.perturbed_model`) has no URDF of
its own: it is built from its nominal arm's URDF, then each joint body whose inertia differs,
and the damping, armature and friction loss, are set from the plant's ``pin.Model`` by name
(:func:`build_mujoco_model`, ``dynamics=``). Either way the build compares MuJoCo's mass
matrix and bias forces with Pinocchio's and refuses a model that differs
(:class:`~pbsmc_robot.exceptions.ModelError`), saying where. :func:`compare_dynamics` is the
same comparison over many configurations (``pbsmc check-model``).

The URDF preparation is :mod:`pbsmc_robot.mujoco_urdf`, the comparison's records and workings
:mod:`pbsmc_robot.mujoco_compare` (:class:`Discrepancy`, :class:`DynamicsComparison`); neither imports
this module, which builds the ``MjModel``.

MuJoCo is optional: ``pip install ".[mujoco]"`` (MuJoCo >= 4). Importing this module does
not import it. See ``docs/engines.md``.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import ModelError, ParameterError, UnsupportedModelError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.mujoco_compare import DynamicsComparison, _compare
from pbsmc_robot.mujoco_urdf import _import_error, _prepare, _Prepared

MUJOCO_INSTALL_HINT = 'pip install ".[mujoco]"'
"""How to install the optional MuJoCo engine (the ``mujoco`` extra: MuJoCo >= 4 from PyPI)."""

MUJOCO_INTEGRATORS = ("implicitfast", "implicit", "rk4", "euler")
"""MuJoCo's integrators by name: ``"implicitfast"`` (default; damping implicit, the
rest explicit, the same scheme as the Pinocchio plant's ``"semi-implicit"``),
``"implicit"`` (also the Coriolis derivatives implicit), ``"rk4"`` (explicit Runge-Kutta 4)
and ``"euler"`` (semi-implicit Euler; MuJoCo integrates joint damping implicitly in it too)."""

DEFAULT_TOLERANCE = 1e-9
"""Largest relative difference of M and of the bias forces :func:`compare_dynamics` passes."""

BUILD_TOLERANCE = 1e-8
"""Largest relative difference the build accepts at its spot checks (:func:`build_mujoco_model`)."""

DRY_FRICTION_NOSLIP_ITERATIONS = 10
"""MuJoCo's ``noslip_iterations`` for a plant with dry friction: a post-solve that hardens the soft
friction-loss constraint (stiction drift 4e-4 -> 1e-5 rad in docs/simulation.md's hold test)."""


def import_mujoco() -> Any:
    """The ``mujoco`` module (>= 4).

    Raises:
        ParameterError: MuJoCo is not installed or is older than 4, with the install command.
    """
    try:
        import mujoco
    except ImportError as exc:
        raise ParameterError(
            f"the MuJoCo engine needs the mujoco package (MuJoCo >= 4), which is not installed: {MUJOCO_INSTALL_HINT}"
        ) from exc
    version = str(getattr(mujoco, "__version__", "0"))
    major = re.match(r"\d+", version)
    if major is None or int(major.group()) < 4:
        raise ParameterError(f"the MuJoCo engine needs MuJoCo >= 4, found {version}: {MUJOCO_INSTALL_HINT}")
    return mujoco


@dataclass(frozen=True)
class MujocoOptions:
    """What MuJoCo may simulate beyond the library's plant; everything is off by default.

    Attributes:
        joint_limits: Enforce the URDF joint ranges (MuJoCo's limit constraints; continuous
            joints have none). Off: the ranges are recorded in the model but not enforced,
            as in the Pinocchio plant.
        floor: Height (m, world z) of a floor plane the arm's URDF collision geometry can
            touch (MuJoCo's contact constraints; only arm-floor pairs, no self-collision);
            None: no floor and no collision geometry. The collision meshes must resolve to
            files MuJoCo reads (STL, OBJ; ``package://`` paths are looked up in the URDF's
            folder and its parents).
        friction_loss: Apply the URDF ``<dynamics friction>`` as MuJoCo's friction loss (dry
            friction, a constraint). Off: recorded and matched, not applied, as in the
            Pinocchio plant.
    """

    joint_limits: bool = False
    floor: float | None = None
    friction_loss: bool = False

    def __post_init__(self) -> None:
        if self.floor is not None and not math.isfinite(float(self.floor)):
            raise ParameterError(f"MujocoOptions.floor must be a finite height in m or None, got {self.floor!r}")

    @property
    def constraints(self) -> bool:
        """Whether any MuJoCo constraint is active (limits, floor contact, friction loss)."""
        return self.joint_limits or self.floor is not None or self.friction_loss


def dry_friction_of(plant: RobotModel) -> bool:
    """Whether ``plant`` carries dry friction MuJoCo must apply (its friction loss); refuses a Stribeck bump.

    Raises:
        ParameterError: Static friction above the Coulomb friction on some joint (MuJoCo has no Stribeck model).
    """
    friction = getattr(plant, "joint_friction", None)
    if friction is None or not friction.active:
        return False
    if friction.has_stribeck:
        raise ParameterError(
            f"MuJoCo's friction loss is a constant (Coulomb) level and has no Stribeck bump: the plant "
            f"{plant.name!r} has static friction {friction.static.tolist()} above its Coulomb friction "
            f"{friction.coulomb.tolist()}; give stribeck equal to coulomb, or use engine='pinocchio'"
        )
    return True


# ------------------------------------------------------------------ the model
class MujocoModel:
    r"""MuJoCo's model of an arm, with the maps between its coordinates and Pinocchio's.

    Build it with :func:`build_mujoco_model`. Pinocchio's joint ``i`` (velocity index, the
    order of :attr:`RobotModel.joint_names`) is MuJoCo's joint of the same name.

    Attributes:
        model: The ``mujoco.MjModel`` (constraints disabled unless :attr:`options` ask).
        robot: The arm whose dynamics it reproduces (the plant's model).
        options: The :class:`MujocoOptions` it was built with.
        notes: What the build changed or lumped, in words (locked joints, massless links...).
        overlaid: The quantities set from the plant's ``pin.Model`` after the import (model
            error: ``"inertia of <joint>"``, ``"damping"``...); empty for a plain build.
        dof: MuJoCo's dof index of each Pinocchio velocity index, ``(nv,)``.
    """

    def __init__(
        self,
        model: Any,
        robot: RobotModel,
        options: MujocoOptions,
        notes: tuple[str, ...],
        overlaid: tuple[str, ...],
    ) -> None:
        mujoco = import_mujoco()
        self.model = model
        self.robot = robot
        self.options = options
        self.notes = notes
        self.overlaid = overlaid
        pm = robot.model
        self.joint_ids = np.zeros(robot.nv, dtype=np.int64)
        self.dof = np.zeros(robot.nv, dtype=np.int64)
        lin_pin, lin_mj, cont_pin, cont_mj = [], [], [], []
        for jid in range(1, pm.njoints):
            name = str(pm.names[jid])
            mid = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))
            joint = pm.joints[jid]
            self.joint_ids[joint.idx_v] = mid
            self.dof[joint.idx_v] = int(model.jnt_dofadr[mid])
            adr = int(model.jnt_qposadr[mid])
            if joint.nq == 2:
                cont_pin.append(joint.idx_q)
                cont_mj.append(adr)
            else:
                lin_pin.append(joint.idx_q)
                lin_mj.append(adr)
        self._lin_pin = np.array(lin_pin, dtype=np.int64)
        self._lin_mj = np.array(lin_mj, dtype=np.int64)
        self._cont_pin = np.array(cont_pin, dtype=np.int64)
        self._cont_mj = np.array(cont_mj, dtype=np.int64)
        self.nq, self.nv = robot.nq, robot.nv

    # ------------------------------------------------------------ coordinates
    def qpos(self, q: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        r"""MuJoCo's ``qpos`` ``(model.nq,)`` of Pinocchio's ``q`` ``(nq,)``; a continuous joint's is atan2(s, c)."""
        qpos = np.zeros(self.model.nq) if out is None else out
        qpos[self._lin_mj] = q[self._lin_pin]
        if self._cont_pin.size:
            qpos[self._cont_mj] = np.arctan2(q[self._cont_pin + 1], q[self._cont_pin])
        return qpos

    def configuration(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q`` ``(nq,)`` of MuJoCo's ``qpos``; continuous joints ``(cos, sin)`` of the angle."""
        q = np.empty(self.nq)
        q[self._lin_pin] = qpos[self._lin_mj]
        if self._cont_pin.size:
            angle = qpos[self._cont_mj]
            q[self._cont_pin] = np.cos(angle)
            q[self._cont_pin + 1] = np.sin(angle)
        return q

    def qvel(self, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """MuJoCo's ``qvel`` (or any dof vector, e.g. ``qfrc_applied``) of a Pinocchio tangent vector ``(nv,)``."""
        qvel = np.zeros(self.model.nv) if out is None else out
        qvel[self.dof] = v
        return qvel

    def velocity(self, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio's ordering ``(nv,)`` of a MuJoCo dof vector (``qvel``, ``qfrc_bias``...)."""
        return np.asarray(qvel)[self.dof].copy()

    # ------------------------------------------------------------ dynamics
    def dynamics(self, q: np.ndarray, v: np.ndarray, data: Any | None = None) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's mass matrix ``(nv, nv)`` (``mj_fullM``) and bias forces ``(nv,)`` (``qfrc_bias``) at ``(q, v)``.

        In Pinocchio's joint order and units (kg m^2 or kg; N m or N). The bias forces are
        :math:`C(q, v) v + g(q)`, Pinocchio's ``nle``; damping is not in them.
        """
        mujoco = import_mujoco()
        m = self.model
        d = mujoco.MjData(m) if data is None else data
        self.qpos(as_vector(q, "q", self.nq), d.qpos)
        d.qvel[:] = 0.0
        self.qvel(as_vector(v, "v", self.nv), d.qvel)
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        return full[np.ix_(self.dof, self.dof)], self.velocity(d.qfrc_bias)

    def __repr__(self) -> str:
        extra = f", overlaid={list(self.overlaid)}" if self.overlaid else ""
        return f"MujocoModel(robot={self.robot.name!r}, nv={self.nv}, options={self.options}{extra})"


def _principal(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments ``(3,)`` and the frame's quaternion ``(w, x, y, z)`` of a symmetric 3x3 inertia."""
    mujoco = import_mujoco()
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(axes).reshape(9))
    return np.maximum(moments, 0.0), quat


def _same_inertia(a: pin.Inertia, b: pin.Inertia) -> bool:
    return bool(a.mass == b.mass and np.array_equal(a.lever, b.lever) and np.array_equal(a.inertia, b.inertia))


def _overlay(mujoco: Any, m: Any, robot: RobotModel, nominal: RobotModel, joint_ids: dict[str, int]) -> tuple[str, ...]:
    """Set the plant's inertias (where they differ from the nominal's) on MuJoCo's bodies; what was set."""
    done = []
    for jid in range(1, robot.model.njoints):
        name = str(robot.model.names[jid])
        plant, nominal_inertia = robot.model.inertias[jid], nominal.model.inertias[jid]
        if _same_inertia(plant, nominal_inertia):
            continue
        mid = joint_ids[name]
        body = int(m.jnt_bodyid[mid])
        if np.any(np.abs(m.jnt_pos[mid]) > 0.0):
            raise ModelError(f"cannot carry the plant's inertia of joint {name!r} to MuJoCo: the joint is off its body")
        for other in range(m.nbody):
            if other != body and int(m.body_weldid[other]) == body:
                m.body_mass[other] = 0.0
                m.body_inertia[other] = 0.0
        moments, quat = _principal(np.asarray(plant.inertia))
        m.body_mass[body] = float(plant.mass)
        m.body_ipos[body] = np.asarray(plant.lever)
        m.body_iquat[body] = quat
        m.body_inertia[body] = moments
        done.append(f"inertia of {name}")
    return tuple(done)


def build_mujoco_model(
    robot: RobotModel,
    *,
    dynamics: RobotModel | None = None,
    options: MujocoOptions | None = None,
    timestep: float = 0.002,
    integrator: str = "implicitfast",
    check: bool = True,
) -> MujocoModel:
    """MuJoCo's model of ``robot``, from its URDF (module docstring).

    Args:
        robot: An arm loaded from a URDF (:meth:`RobotModel.from_urdf` or
            :meth:`~RobotModel.from_example_robot_data`): its :attr:`~RobotModel.urdf_source`
            is imported.
        dynamics: The arm to reproduce if it is not ``robot`` itself: a plant with model error
            (same joints), whose inertias, damping, armature and friction are set on MuJoCo's
            model by name. Default ``robot``.
        options: Joint limits, floor, friction loss (:class:`MujocoOptions`; default all off).
        timestep: MuJoCo's step, s.
        integrator: One of :data:`MUJOCO_INTEGRATORS`.
        check: Compare MuJoCo's M and bias forces with ``dynamics``'s at its neutral and two
            random configurations and raise if they differ by more than :data:`BUILD_TOLERANCE`.

    Returns:
        A :class:`MujocoModel`.

    Raises:
        ParameterError: MuJoCo not installed; bad step or integrator.
        UnsupportedModelError: The arm has no URDF (``from_pinocchio``), or MuJoCo imports the
            URDF differently (a massless moving link, a non-physical inertia), with the reason.
        ModelError: Joints that do not match, parameters MuJoCo read differently, or dynamics
            that differ beyond :data:`BUILD_TOLERANCE` (with the worst joint and configuration).
        ParameterError: A plant with Stribeck friction (static above Coulomb), which MuJoCo cannot model.
    """
    mujoco = import_mujoco()
    options = MujocoOptions() if options is None else options
    dry = dry_friction_of(robot if dynamics is None else dynamics)
    if dry:
        options = dataclasses.replace(options, friction_loss=True)
    if integrator not in MUJOCO_INTEGRATORS:
        raise ParameterError(f"the MuJoCo integrator must be one of {MUJOCO_INTEGRATORS}, got {integrator!r}")
    if not (timestep > 0.0 and math.isfinite(timestep)):
        raise ParameterError(f"the MuJoCo step must be positive and finite, got {timestep!r}")
    plant = robot if dynamics is None else dynamics
    source = robot.urdf_source
    if source is None:
        raise UnsupportedModelError(
            f"{robot.name!r} has no URDF to build a MuJoCo model from (it was made with from_pinocchio or a copied "
            "pin.Model); load it with RobotModel.from_urdf or from_example_robot_data"
        )
    if plant.joint_names != robot.joint_names or (plant.nq, plant.nv) != (robot.nq, robot.nv):
        raise ModelError(
            f"the plant {plant.name!r} has joints {plant.joint_names}, "
            f"its URDF arm {robot.name!r} has {robot.joint_names}"
        )
    prepared = _prepare(source, robot, keep_collisions=options.floor is not None)
    m = _compile(mujoco, prepared, robot, options)
    names = _joint_ids(mujoco, m, robot)
    overlaid, notes = _set_dynamics(mujoco, m, robot, plant, names)
    _set_options(mujoco, m, plant.model, options, timestep, integrator)
    if dry:
        m.opt.noslip_iterations = max(int(m.opt.noslip_iterations), DRY_FRICTION_NOSLIP_ITERATIONS)
    data = mujoco.MjData(m)
    mujoco.mj_setConst(m, data)
    built = MujocoModel(m, plant, options, tuple(list(prepared.notes) + notes), tuple(overlaid))
    if check:
        _spot_check(mujoco, built)
    return built


def _compile(mujoco: Any, prepared: _Prepared, robot: RobotModel, options: MujocoOptions) -> Any:
    """MuJoCo's ``MjModel`` of the prepared URDF, with the floor plane if ``options`` has one."""
    try:
        spec = mujoco.MjSpec.from_string(prepared.text)
        if options.floor is not None:
            for geom in spec.geoms:
                geom.contype, geom.conaffinity = 1, 0
            spec.worldbody.add_geom(
                name="pbsmc_floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0],
                pos=[0.0, 0.0, float(options.floor)], contype=0, conaffinity=1,
            )  # fmt: skip
        return spec.compile()
    except ValueError as exc:
        raise _import_error(exc, robot, prepared) from exc


def _joint_ids(mujoco: Any, m: Any, robot: RobotModel) -> dict[str, int]:
    """MuJoCo's joint id of each joint name, once MuJoCo's joints are checked to be Pinocchio's (names, types)."""
    names = {str(m.joint(i).name): i for i in range(m.njnt)}
    extra = sorted(set(names) - set(robot.joint_names))
    missing = [j for j in robot.joint_names if j not in names]
    if missing or extra or m.nv != robot.nv:
        raise ModelError(
            f"MuJoCo's model of {robot.name!r} has other joints than Pinocchio's: missing {missing}, extra {extra}"
        )
    if m.neq:
        raise UnsupportedModelError(
            f"MuJoCo's model of {robot.name!r} has {m.neq} equality constraints (mimic joints?)"
        )
    kinds = {"revolute": int(mujoco.mjtJoint.mjJNT_HINGE), "continuous": int(mujoco.mjtJoint.mjJNT_HINGE),
             "prismatic": int(mujoco.mjtJoint.mjJNT_SLIDE)}  # fmt: skip
    for name, kind in zip(robot.joint_names, robot.joint_types, strict=True):
        if kinds.get(kind) != int(m.jnt_type[names[name]]):
            raise UnsupportedModelError(
                f"joint {name!r} is {kind} in Pinocchio and of MuJoCo type {m.jnt_type[names[name]]}"
            )
    return names


def _set_dynamics(
    mujoco: Any, m: Any, robot: RobotModel, plant: RobotModel, names: dict[str, int]
) -> tuple[list[str], list[str]]:
    """Carry the plant's inertias, damping and friction (model error) and armature to ``m``; check what MuJoCo read.

    Returns what was overlaid and the notes to add (the armature, which a URDF does not carry).
    """
    dofs = np.array([int(m.jnt_dofadr[names[n]]) for n in robot.joint_names])
    pm = plant.model
    overlaid: list[str] = []
    if plant is not robot:
        overlaid.extend(_overlay(mujoco, m, plant, robot, names))
        for label, pin_values, mj_array in (("damping", pm.damping, m.dof_damping),
                                            ("friction loss", pm.friction, m.dof_frictionloss)):  # fmt: skip
            if not np.array_equal(np.asarray(mj_array)[dofs], np.asarray(pin_values, dtype=float)):
                mj_array[dofs] = np.asarray(pin_values, dtype=float)
                overlaid.append(label)
    checked = (("damping", pm.damping, m.dof_damping),
               ("friction loss (URDF <dynamics friction>)", pm.friction, m.dof_frictionloss))  # fmt: skip
    for label, pin_values, mj_array in checked:
        if not np.allclose(np.asarray(mj_array)[dofs], np.asarray(pin_values, dtype=float), rtol=1e-12, atol=0.0):
            raise ModelError(
                f"MuJoCo read the {label} of {robot.name!r} as {np.asarray(mj_array)[dofs].tolist()}, Pinocchio has "
                f"{np.asarray(pin_values, dtype=float).tolist()} (joints {robot.joint_names})"
            )
    armature = np.asarray(pm.armature, dtype=float)
    m.dof_armature[dofs] = armature
    notes = []
    if np.any(armature != 0.0):
        notes.append(f"armature set from Pinocchio's model (a URDF carries none): {armature.tolist()}")
    return overlaid, notes


def _set_options(mujoco: Any, m: Any, pm: pin.Model, options: MujocoOptions, timestep: float, integrator: str) -> None:
    """Gravity from Pinocchio's model, the step and integrator, and the constraints ``options`` leave on."""
    m.opt.gravity[:] = np.asarray(pm.gravity.linear, dtype=float)
    m.opt.timestep = float(timestep)
    m.opt.integrator = {
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "rk4": mujoco.mjtIntegrator.mjINT_RK4,
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
    }[integrator]
    bits = mujoco.mjtDisableBit
    flags = int(bits.mjDSBL_AUTORESET)  # a blown-up state stays blown up: the simulator reports it
    if not options.constraints:
        flags |= int(bits.mjDSBL_CONSTRAINT)
    else:
        flags |= int(bits.mjDSBL_EQUALITY)
        flags |= 0 if options.joint_limits else int(bits.mjDSBL_LIMIT)
        flags |= 0 if options.floor is not None else int(bits.mjDSBL_CONTACT)
        flags |= 0 if options.friction_loss else int(bits.mjDSBL_FRICTIONLOSS)
    m.opt.disableflags = flags


def _spot_check(mujoco: Any, built: MujocoModel) -> None:
    """Raise unless MuJoCo's M and bias forces match the plant's at its neutral and two seeded random states."""
    plant = built.robot
    rng = np.random.default_rng(0)
    states = [(plant.neutral(), np.zeros(plant.nv))]
    states += [(plant.random_configuration(rng), rng.uniform(-1.0, 1.0, plant.nv)) for _ in range(2)]
    result = _compare(mujoco, built, states, BUILD_TOLERANCE, 0)
    if not result.passed:
        raise ModelError(
            f"MuJoCo's model of {plant.name!r} does not reproduce Pinocchio's dynamics: "
            + "; ".join(line.strip() for line in result.lines()[1:])
        )


def compare_dynamics(
    robot: RobotModel,
    samples: int = 20,
    seed: int = 0,
    tolerance: float = DEFAULT_TOLERANCE,
    *,
    velocity_scale: float = 1.0,
    dynamics: RobotModel | None = None,
    options: MujocoOptions | None = None,
) -> DynamicsComparison:
    """Compare MuJoCo's M and bias forces with Pinocchio's at ``samples`` configurations.

    Args:
        robot: An arm loaded from a URDF.
        samples: Number of configurations: the neutral one, then uniform draws in the joint
            range (:meth:`RobotModel.random_configuration`), each with a velocity uniform in
            ``[-velocity_scale, velocity_scale]`` rad/s (zero at the neutral one).
        seed: Seed of the draws.
        tolerance: Largest relative error that passes.
        velocity_scale: Range of the velocities, rad/s (m/s for prismatic joints).
        dynamics: Compare with this plant instead (model error, as :func:`build_mujoco_model`).
        options: As :func:`build_mujoco_model`.

    Returns:
        A :class:`DynamicsComparison` (``.passed``, ``.summary()``).

    Raises:
        ParameterError: MuJoCo not installed, fewer than one sample, bad tolerance.
        UnsupportedModelError, ModelError: MuJoCo cannot import the URDF (with the reason).
    """
    if int(samples) < 1:
        raise ParameterError(f"samples must be >= 1, got {samples!r}")
    if not (tolerance > 0.0 and math.isfinite(tolerance)):
        raise ParameterError(f"tolerance must be positive, got {tolerance!r}")
    built = build_mujoco_model(robot, dynamics=dynamics, options=options, check=False)
    plant = built.robot
    rng = np.random.default_rng(seed)
    states = [(plant.neutral(), np.zeros(plant.nv))]
    for _ in range(int(samples) - 1):
        states.append((plant.random_configuration(rng), velocity_scale * rng.uniform(-1.0, 1.0, plant.nv)))
    return _compare(import_mujoco(), built, states, tolerance, seed)
