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
  :math:`M(q)\dot v + n(q, v) + D_0 v = \tau`.

A plant with model error (:func:`~pbsmc_robot.simulation.perturbed_model`) has no URDF of
its own: it is built from its nominal arm's URDF, then each joint body whose inertia differs,
and the damping, armature and friction loss, are set from the plant's ``pin.Model`` by name
(:func:`build_mujoco_model`, ``dynamics=``). Either way the build compares MuJoCo's mass
matrix and bias forces with Pinocchio's and refuses a model that differs
(:class:`~pbsmc_robot.exceptions.ModelError`), saying where. :func:`compare_dynamics` is the
same comparison over many configurations (``pbsmc check-model``).

MuJoCo is optional: ``pip install ".[mujoco]"`` (MuJoCo >= 4). Importing this module does
not import it. See ``docs/engines.md``.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import ModelError, ParameterError, UnsupportedModelError
from pbsmc_robot.model import RobotModel, UrdfSource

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

_MASSLESS = "mass and inertia of moving bodies must be larger than mjMINVAL"
_TRIANGLE = "inertia must satisfy A + B >= C"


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


# ------------------------------------------------------------------ URDF preparation
@dataclass(frozen=True)
class _Prepared:
    text: str
    notes: tuple[str, ...]
    massless: tuple[str, ...]
    child_of: dict[str, str]  # link -> the joint it hangs from
    lumped: dict[str, tuple[str, ...]]  # link of a moving joint -> links fixed to it


def _floats(text: str | None, count: int, default: float = 0.0) -> np.ndarray:
    if not text:
        return np.full(count, default)
    values = [float(x) for x in text.split()]
    if len(values) != count:
        raise ModelError(f"expected {count} numbers, got {text!r}")
    return np.array(values)


def _fmt(values: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in values)


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.asarray(pin.AngleAxis(angle, axis).matrix())


def _fold_locked(joint: ET.Element, name: str, values: tuple[float, ...]) -> str:
    """Turn a locked joint into a fixed one at ``values``; return its value in words."""
    kind = joint.get("type", "")
    origin = joint.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, 3)
    rpy = _floats(origin.get("rpy") if origin is not None else None, 3)
    axis_el = joint.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3) if axis_el is not None else None
    axis = np.array([1.0, 0.0, 0.0]) if axis is None else axis
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        raise ModelError(f"locked joint {name!r} has a zero <axis>")
    axis = axis / norm
    rotation = np.asarray(pin.rpy.rpyToMatrix(*rpy))
    if kind in ("revolute", "continuous"):
        angle = math.atan2(values[1], values[0]) if kind == "continuous" and len(values) == 2 else values[0]
        rotation = rotation @ _axis_angle(axis, angle)
        said = f"{angle:.6g} rad"
    elif kind == "prismatic":
        xyz = xyz + rotation @ (axis * values[0])
        said = f"{values[0]:.6g} m"
    elif kind == "fixed":
        return "fixed in the URDF"
    else:
        raise UnsupportedModelError(
            f"cannot build the MuJoCo model: locked joint {name!r} is of URDF type {kind!r}; "
            "only revolute, continuous and prismatic joints can be locked at a value"
        )
    for tag in ("axis", "limit", "dynamics", "mimic", "calibration", "safety_controller"):
        for element in joint.findall(tag):
            joint.remove(element)
    joint.set("type", "fixed")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    origin.set("xyz", _fmt(xyz))
    origin.set("rpy", _fmt(np.asarray(pin.rpy.matrixToRpy(rotation))))
    return said


def _resolve_mesh(filename: str, folder: str) -> str | None:
    """A URDF mesh filename (``package://``, ``file://``, relative, absolute) as an existing file, or None."""
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        package, _, inside = rest.partition("/")
        directory = os.path.abspath(folder)
        while True:
            if os.path.basename(directory) == package and os.path.isfile(os.path.join(directory, inside)):
                return os.path.join(directory, inside)
            if os.path.isfile(os.path.join(directory, package, inside)):
                return os.path.join(directory, package, inside)
            parent = os.path.dirname(directory)
            if parent == directory:
                return None
            directory = parent
    path = filename if os.path.isabs(filename) else os.path.join(folder, filename)
    return path if os.path.isfile(path) else None


def _prepare(source: UrdfSource, robot: RobotModel, keep_collisions: bool) -> _Prepared:
    """The URDF text MuJoCo imports (see the module docstring) and what was changed, in words."""
    try:
        root = ET.fromstring(source.text)
    except ET.ParseError as exc:
        raise ModelError(f"could not parse the URDF {source.path!r} for MuJoCo: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"the URDF {source.path!r} has root <{root.tag}>, not <robot>")
    notes: list[str] = []
    for extension in root.findall("mujoco"):
        root.remove(extension)
        notes.append("the URDF's own <mujoco> extension is ignored (its compiler options could change the inertias)")
    folder = os.path.dirname(source.path)
    links = {link.get("name", ""): link for link in root.findall("link")}
    missing_meshes: list[str] = []
    for link in links.values():
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            if not keep_collisions:
                link.remove(collision)
                continue
            for mesh in collision.iter("mesh"):
                resolved = _resolve_mesh(mesh.get("filename", ""), folder)
                if resolved is None:
                    missing_meshes.append(mesh.get("filename", ""))
                else:
                    mesh.set("filename", resolved)
    if missing_meshes:
        raise ModelError(
            f"the floor needs the collision meshes of {robot.name!r}, and these were not found: "
            f"{', '.join(missing_meshes[:5])}{' ...' if len(missing_meshes) > 5 else ''}"
        )
    joints = {joint.get("name", ""): joint for joint in root.findall("joint")}
    locked = source.reference
    folded = []
    mimic_locked = []
    for name, values in locked.items():
        joint = joints.get(name)
        if joint is None:
            raise ModelError(f"locked joint {name!r} is not in the URDF {source.path!r} (was the file changed?)")
        if joint.find("mimic") is not None:
            mimic_locked.append(f"{name} (mimic of {joint.find('mimic').get('joint', '?')})")  # type: ignore[union-attr]
        folded.append(f"{name} = {_fold_locked(joint, name, values)}")
    if folded:
        notes.append(f"locked joints fixed at the reference configuration, as in Pinocchio: {', '.join(folded)}")
    if mimic_locked:
        notes.append(
            f"mimic joints locked with the others: {', '.join(mimic_locked)} (MuJoCo's importer would couple an "
            "active one by an equality constraint, which is off with the constraints)"
        )
    active = set(robot.joint_names)
    for name, joint in joints.items():
        if name in active and joint.find("mimic") is not None:
            raise UnsupportedModelError(
                f"joint {name!r} of {robot.name!r} has a <mimic> tag but is not locked: MuJoCo would couple it "
                "by an equality constraint; lock it"
            )
    # Links Pinocchio lumps into one body: each moving joint's child with the links fixed below it.
    child_of = {}
    children: dict[str, list[tuple[str, str]]] = {}
    for name, joint in joints.items():
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            continue
        child_of[child.get("link", "")] = name
        children.setdefault(parent.get("link", ""), []).append((child.get("link", ""), joint.get("type", "")))
    lumped: dict[str, tuple[str, ...]] = {}
    for name in active:
        joint = joints.get(name)
        child = joint.find("child") if joint is not None else None
        if child is None:
            continue
        group: list[str] = []
        stack = [child.get("link", "")]
        while stack:
            current = stack.pop()
            group.append(current)
            stack.extend(c for c, kind in children.get(current, []) if kind == "fixed")
        lumped[group[0]] = tuple(group[1:])
    fused = [f"{first} + {', '.join(rest)}" for first, rest in lumped.items() if rest]
    if fused:
        notes.append(
            "Pinocchio lumps the links fixed to a joint's body into one inertia, MuJoCo keeps them as welded "
            f"bodies (fusestatic off); compared as one: {'; '.join(sorted(fused))}"
        )

    def has_mass(link: ET.Element) -> bool:
        inertial = link.find("inertial")
        mass = inertial.find("mass") if inertial is not None else None
        return mass is not None and float(mass.get("value", "0") or 0.0) > 0.0

    massless = tuple(name for name, link in links.items() if not has_mass(link))
    if massless:
        notes.append(f"links without <inertial> (or with zero mass), massless in both engines: {', '.join(massless)}")
    mujoco_el = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mujoco_el, "compiler",
        {"discardvisual": "true", "fusestatic": "false", "inertiafromgeom": "false", "balanceinertia": "false",
         "boundmass": "0", "boundinertia": "0", "strippath": "false", "autolimits": "true"},
    )  # fmt: skip
    text = ET.tostring(root, encoding="unicode")
    return _Prepared(text, tuple(notes), massless, child_of, lumped)


def _import_error(exc: Exception, robot: RobotModel, prepared: _Prepared) -> ModelError:
    """MuJoCo's compiler error in the URDF's terms (which link, which joint, why the engines differ)."""
    message = str(exc).strip()
    found = re.search(r"Element name '([^']*)'", message)
    link = found.group(1) if found else ""
    joint = prepared.child_of.get(link, "")
    where = f"link {link!r}" + (f" (moved by joint {joint!r})" if joint else "")
    if _MASSLESS in message:
        return UnsupportedModelError(
            f"MuJoCo cannot import {robot.name!r}: {where} has no mass (no <inertial>, on it or on a link fixed to "
            "it). Pinocchio accepts a massless body when the links below it keep M(q) invertible; MuJoCo refuses a "
            "massless moving body. Give the link an <inertial> in the URDF, or lock the joint"
        )
    if _TRIANGLE in message:
        return UnsupportedModelError(
            f"MuJoCo cannot import {robot.name!r}: the <inertia> of {where} is not physical (its principal moments "
            "violate A + B >= C). Pinocchio uses it as given, MuJoCo refuses it (its balanceinertia option would "
            "change it, so the engines would differ). Fix the inertia in the URDF"
        )
    first = message.splitlines()[0] if message else type(exc).__name__
    if "no decoder found for mesh file" in message:
        return ModelError(
            f"MuJoCo cannot read a collision mesh of {robot.name!r} ({where}): {first}; the floor needs the "
            "collision meshes as files MuJoCo decodes (STL, OBJ), or run without a floor"
        )
    return ModelError(f"MuJoCo could not import the URDF of {robot.name!r} ({where or 'no element named'}): {first}")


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
    """
    mujoco = import_mujoco()
    options = MujocoOptions() if options is None else options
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
    try:
        spec = mujoco.MjSpec.from_string(prepared.text)
        if options.floor is not None:
            for geom in spec.geoms:
                geom.contype, geom.conaffinity = 1, 0
            spec.worldbody.add_geom(
                name="pbsmc_floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0],
                pos=[0.0, 0.0, float(options.floor)], contype=0, conaffinity=1,
            )  # fmt: skip
        m = spec.compile()
    except ValueError as exc:
        raise _import_error(exc, robot, prepared) from exc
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
    notes = list(prepared.notes)
    if np.any(armature != 0.0):
        notes.append(f"armature set from Pinocchio's model (a URDF carries none): {armature.tolist()}")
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
    data = mujoco.MjData(m)
    mujoco.mj_setConst(m, data)
    built = MujocoModel(m, plant, options, tuple(notes), tuple(overlaid))
    if check:
        rng = np.random.default_rng(0)
        states = [(plant.neutral(), np.zeros(plant.nv))]
        states += [(plant.random_configuration(rng), rng.uniform(-1.0, 1.0, plant.nv)) for _ in range(2)]
        result = _compare(built, states, BUILD_TOLERANCE, 0)
        if not result.passed:
            raise ModelError(
                f"MuJoCo's model of {plant.name!r} does not reproduce Pinocchio's dynamics: "
                + "; ".join(line.strip() for line in result.lines()[1:])
            )
    return built


# ------------------------------------------------------------------ comparison
class Discrepancy(NamedTuple):
    """Where MuJoCo and Pinocchio differ most: one entry of M or of the bias forces."""

    sample: int
    """Index of the configuration (0 is the neutral one)."""
    q: np.ndarray
    """That configuration ``(nq,)`` (Pinocchio's coordinates)."""
    joint: str
    """The row's joint (for the bias forces, the joint)."""
    other: str
    """The column's joint of M (empty for the bias forces)."""
    mujoco: float
    """MuJoCo's value (kg m^2 or N m)."""
    pinocchio: float
    """Pinocchio's value."""
    relative: float
    """The sample's relative error: largest entry difference over the largest entry (of either engine)."""


@dataclass(frozen=True)
class DynamicsComparison:
    """MuJoCo's mass matrix and bias forces against Pinocchio's over random configurations.

    Relative errors are per configuration, ``max |A_mj - A_pin| / max(max |A_pin|, max |A_mj|)``
    over the entries, and the largest over the configurations. For the bias forces the scale
    is at least ``max |M|`` times 1 rad/s^2 (N m), so that a state where they vanish (no
    gravity, no velocity) compares rounding with a meaningful torque instead of with zero.

    Attributes:
        robot: Name of the arm.
        samples: Number of configurations (the neutral one, then random ones in the joint range).
        seed: Seed of the configurations and velocities.
        tolerance: Largest relative error that passes.
        inertia_error: Largest relative error of M.
        bias_error: Largest relative error of the bias forces :math:`C(q, v) v + g(q)`.
        worst_inertia: Where M differs most (:class:`Discrepancy`).
        worst_bias: Where the bias forces differ most.
        mismatches: Causes found when the errors are large, in words: a body whose mass,
            centre of mass or inertia differ, a joint whose axis or anchor differ.
        notes: What the build changed or lumped (locked joints, massless links, mimic joints,
            welded bodies, armature), in words.
        parameters: MuJoCo's joint parameters in Pinocchio's joint order, each asserted equal
            to Pinocchio's by the build: ``damping`` (N m s/rad), ``friction loss`` (N m),
            ``armature`` (kg m^2), and ``gravity`` (m/s^2, the world vector).
    """

    robot: str
    samples: int
    seed: int
    tolerance: float
    inertia_error: float
    bias_error: float
    worst_inertia: Discrepancy
    worst_bias: Discrepancy
    mismatches: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())
    parameters: tuple[tuple[str, tuple[float, ...]], ...] = ()

    @property
    def passed(self) -> bool:
        """Both relative errors within :attr:`tolerance`."""
        return bool(self.inertia_error <= self.tolerance and self.bias_error <= self.tolerance)

    def lines(self) -> list[str]:
        """The report: the pass/fail line first, then the worst entries and, on failure, the causes found."""
        verdict = "PASS" if self.passed else "FAIL"
        wi, wb = self.worst_inertia, self.worst_bias
        lines = [
            f"{verdict}: MuJoCo against Pinocchio on {self.robot} over {self.samples} configurations (seed "
            f"{self.seed}): max relative error of M {self.inertia_error:.3g}, of the bias forces "
            f"{self.bias_error:.3g} (tolerance {self.tolerance:.3g})",
            f"M worst at configuration {wi.sample}, entry ({wi.joint}, {wi.other}): MuJoCo {wi.mujoco:.12g}, "
            f"Pinocchio {wi.pinocchio:.12g}",
            f"bias worst at configuration {wb.sample}, joint {wb.joint}: MuJoCo {wb.mujoco:.12g}, "
            f"Pinocchio {wb.pinocchio:.12g}",
        ]
        if self.parameters:
            listed = ", ".join(f"{name} {list(values)}" for name, values in self.parameters)
            lines.append(f"parameters (MuJoCo's, equal to Pinocchio's): {listed}")
        if not self.passed:
            lines.append(f"  at q = {np.round(wi.q if self.inertia_error > self.tolerance else wb.q, 6).tolist()}")
            if self.mismatches:
                lines += [f"  cause: {m}" for m in self.mismatches]
            else:
                lines.append("  cause: no single body or joint differs beyond the tolerance (several small ones?)")
        return lines

    def summary(self) -> str:
        """:meth:`lines` joined."""
        return "\n".join(self.lines())


def _relative(a: np.ndarray, b: np.ndarray, floor: float = 0.0) -> tuple[float, int]:
    """Largest entry difference over the largest entry of either (at least ``floor``), and its flat index."""
    diff = np.abs(a - b)
    scale = max(float(np.max(np.abs(b))), float(np.max(np.abs(a))), floor)
    k = int(np.argmax(diff))
    worst = float(diff.flat[k])
    if worst == 0.0:
        return 0.0, k
    return (worst / scale if math.isfinite(worst) else math.inf), k


def _compare(built: MujocoModel, states: list[tuple[np.ndarray, np.ndarray]], tolerance: float, seed: int
             ) -> DynamicsComparison:  # fmt: skip
    mujoco = import_mujoco()
    robot = built.robot
    model, pdata = robot.model, robot.model.createData()
    data = mujoco.MjData(built.model)
    names = robot.joint_names
    best_m = (-1.0, Discrepancy(0, states[0][0], names[0], names[0], 0.0, 0.0, 0.0))
    best_b = (-1.0, Discrepancy(0, states[0][0], names[0], "", 0.0, 0.0, 0.0))
    for k, (q, v) in enumerate(states):
        M_mj, b_mj = built.dynamics(q, v, data)
        M_pin = robot.inertia(q)
        b_pin = np.asarray(pin.nle(model, pdata, q, v)).copy()
        rel, idx = _relative(M_mj, M_pin)
        if rel > best_m[0]:
            i, j = divmod(idx, robot.nv)
            best_m = (rel, Discrepancy(k, q.copy(), names[i], names[j], float(M_mj[i, j]), float(M_pin[i, j]), rel))
        rel, idx = _relative(b_mj, b_pin, float(np.max(np.abs(M_pin))))  # at least M's torque at 1 rad/s^2
        if rel > best_b[0]:
            best_b = (rel, Discrepancy(k, q.copy(), names[idx], "", float(b_mj[idx]), float(b_pin[idx]), rel))
    failed = best_m[0] > tolerance or best_b[0] > tolerance
    mismatches = _causes(built, tolerance, data) if failed else ()
    m, dof = built.model, built.dof
    parameters = tuple(
        (name, tuple(float(x) for x in values))
        for name, values in (("damping", m.dof_damping[dof]), ("friction loss", m.dof_frictionloss[dof]),
                             ("armature", m.dof_armature[dof]), ("gravity", m.opt.gravity))
    )  # fmt: skip
    return DynamicsComparison(
        robot.name, len(states), seed, float(tolerance), max(best_m[0], 0.0), max(best_b[0], 0.0),
        best_m[1], best_b[1], mismatches, built.notes, parameters,
    )  # fmt: skip


def _lumped_inertia(m: Any, d: Any, body: int) -> pin.Inertia:
    """MuJoCo's inertia of ``body`` with the bodies welded to it, in ``body``'s frame (after kinematics)."""
    mujoco = import_mujoco()
    world_body = pin.SE3(np.asarray(d.xmat[body]).reshape(3, 3).copy(), np.asarray(d.xpos[body]).copy())
    total = pin.Inertia.Zero()
    for other in range(m.nbody):
        if other != body and int(m.body_weldid[other]) != body:
            continue
        mass = float(m.body_mass[other])
        if mass == 0.0 and not np.any(m.body_inertia[other]):
            continue
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.asarray(m.body_iquat[other]))
        rot3 = rot.reshape(3, 3)
        local = pin.Inertia(mass, np.asarray(m.body_ipos[other]).copy(), rot3 @ np.diag(m.body_inertia[other]) @ rot3.T)
        world_other = pin.SE3(np.asarray(d.xmat[other]).reshape(3, 3).copy(), np.asarray(d.xpos[other]).copy())
        total = total + world_body.actInv(world_other).act(local)
    return total


def _causes(built: MujocoModel, tolerance: float, data: Any) -> tuple[str, ...]:
    """Bodies and joints that differ between the engines (joints placed at the neutral configuration), in words."""
    robot, m = built.robot, built.model
    model, pdata = robot.model, robot.model.createData()
    q = robot.neutral()
    built.dynamics(q, np.zeros(robot.nv), data)
    pin.forwardKinematics(model, pdata, q)
    pin.computeJointJacobians(model, pdata, q)
    causes = []
    scale = max(float(np.max([model.inertias[j].mass for j in range(1, model.njoints)])), 1e-12)
    for jid in range(1, model.njoints):
        name = str(model.names[jid])
        iv = model.joints[jid].idx_v
        mid = int(built.joint_ids[iv])
        body = int(m.jnt_bodyid[mid])
        mine, theirs = _lumped_inertia(m, data, body), model.inertias[jid]
        parts = []
        if abs(mine.mass - theirs.mass) > tolerance * scale:
            parts.append(f"mass {mine.mass:.9g} kg in MuJoCo, {theirs.mass:.9g} kg in Pinocchio")
        lever = float(np.max(np.abs(mine.lever - theirs.lever)))
        if lever > tolerance * max(1.0, float(np.max(np.abs(theirs.lever)))):
            parts.append(f"centre of mass {np.round(mine.lever, 9).tolist()} m in MuJoCo, "
                         f"{np.round(theirs.lever, 9).tolist()} m in Pinocchio")  # fmt: skip
        rot = float(np.max(np.abs(mine.inertia - theirs.inertia)))
        if rot > tolerance * max(float(np.max(np.abs(theirs.inertia))), 1e-12 * scale):
            parts.append(f"rotational inertia differs by {rot:.3g} kg m^2")
        if parts:
            causes.append(f"the body of joint {name} (link {m.body(body).name} and the links welded to it): "
                          + ", ".join(parts))  # fmt: skip
        jac = np.asarray(pin.getJointJacobian(model, pdata, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))
        jac = jac.reshape(6, robot.nv)[:, iv]
        axis_pin = jac[:3] if robot.joint_types[iv] == "prismatic" else jac[3:]
        anchor_pin = pdata.oMi[jid].translation
        axis_mj, anchor_mj = np.asarray(data.xaxis[mid]), np.asarray(data.xanchor[mid])
        if float(np.max(np.abs(axis_pin - axis_mj))) > 1e-9 or float(np.max(np.abs(anchor_pin - anchor_mj))) > 1e-9:
            causes.append(
                f"joint {name}: axis {np.round(axis_mj, 9).tolist()} at {np.round(anchor_mj, 9).tolist()} m in MuJoCo, "
                f"{np.round(axis_pin, 9).tolist()} at {np.round(anchor_pin, 9).tolist()} m in Pinocchio (world frame, "
                "neutral configuration)"
            )
    gravity_mj, gravity_pin = np.asarray(m.opt.gravity), np.asarray(model.gravity.linear)
    if not np.allclose(gravity_mj, gravity_pin, rtol=0.0, atol=1e-12):
        causes.append(f"gravity {gravity_mj.tolist()} in MuJoCo, {gravity_pin.tolist()} in Pinocchio")
    return tuple(causes)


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
    return _compare(built, states, tolerance, seed)
