r"""The URDF text MuJoCo's importer reads for a :class:`~pbsmc_robot.model.RobotModel`, and its errors in URDF terms.

:func:`_prepare` rewrites the text of the arm's :class:`~pbsmc_robot.loading.UrdfSource` as
:mod:`pbsmc_robot.mujoco_model` describes: no ``<visual>`` (and no ``<collision>`` without a
floor, else their meshes resolved to files), each locked joint fixed at its reference value, no
``<mujoco>`` extension of the file's own, and a compiler that keeps every link a body and never
derives inertia from geometry. It also says, in words, what it changed and which links Pinocchio
lumps into one body. :func:`_import_error` turns MuJoCo's compiler errors into the URDF's terms.

MuJoCo itself is not imported here. Units: SI (angles in rad, lengths in m).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import ModelError, UnsupportedModelError
from pbsmc_robot.loading import UrdfSource
from pbsmc_robot.model import RobotModel

_MASSLESS = "mass and inertia of moving bodies must be larger than mjMINVAL"
_TRIANGLE = "inertia must satisfy A + B >= C"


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


def _parse(source: UrdfSource) -> ET.Element:
    """The ``<robot>`` element of the source's text."""
    try:
        root = ET.fromstring(source.text)
    except ET.ParseError as exc:
        raise ModelError(f"could not parse the URDF {source.path!r} for MuJoCo: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"the URDF {source.path!r} has root <{root.tag}>, not <robot>")
    return root


def _strip_geometry(root: ET.Element, folder: str, robot: RobotModel, keep_collisions: bool) -> dict[str, ET.Element]:
    """Remove every ``<visual>``, and the ``<collision>`` elements unless kept (meshes resolved); the links by name."""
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
    return links


def _lock_joints(joints: dict[str, ET.Element], source: UrdfSource) -> list[str]:
    """Fix each locked joint at its reference value (:func:`_fold_locked`); the notes saying so."""
    notes = []
    folded = []
    mimic_locked = []
    for name, values in source.reference.items():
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
    return notes


def _lumped_links(joints: dict[str, ET.Element], active: set[str]) -> tuple[dict[str, str], dict[str, tuple[str, ...]]]:
    """Each link's parent joint; each moving joint's child link with the links fixed below it (Pinocchio's one body)."""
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
        moving = joints.get(name)
        child = moving.find("child") if moving is not None else None
        if child is None:
            continue
        group: list[str] = []
        stack = [child.get("link", "")]
        while stack:
            current = stack.pop()
            group.append(current)
            stack.extend(c for c, kind in children.get(current, []) if kind == "fixed")
        lumped[group[0]] = tuple(group[1:])
    return child_of, lumped


def _has_mass(link: ET.Element) -> bool:
    inertial = link.find("inertial")
    mass = inertial.find("mass") if inertial is not None else None
    return mass is not None and float(mass.get("value", "0") or 0.0) > 0.0


def _prepare(source: UrdfSource, robot: RobotModel, keep_collisions: bool) -> _Prepared:
    """The URDF text MuJoCo imports (see the module docstring) and what was changed, in words."""
    root = _parse(source)
    notes: list[str] = []
    for extension in root.findall("mujoco"):
        root.remove(extension)
        notes.append("the URDF's own <mujoco> extension is ignored (its compiler options could change the inertias)")
    links = _strip_geometry(root, os.path.dirname(source.path), robot, keep_collisions)
    joints = {joint.get("name", ""): joint for joint in root.findall("joint")}
    notes += _lock_joints(joints, source)
    active = set(robot.joint_names)
    for name, joint in joints.items():
        if name in active and joint.find("mimic") is not None:
            raise UnsupportedModelError(
                f"joint {name!r} of {robot.name!r} has a <mimic> tag but is not locked: MuJoCo would couple it "
                "by an equality constraint; lock it"
            )
    child_of, lumped = _lumped_links(joints, active)
    fused = [f"{first} + {', '.join(rest)}" for first, rest in lumped.items() if rest]
    if fused:
        notes.append(
            "Pinocchio lumps the links fixed to a joint's body into one inertia, MuJoCo keeps them as welded "
            f"bodies (fusestatic off); compared as one: {'; '.join(sorted(fused))}"
        )
    massless = tuple(name for name, link in links.items() if not _has_mass(link))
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
