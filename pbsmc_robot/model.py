r"""Model layer: a fully-actuated arm described by Pinocchio.

:class:`RobotModel` wraps a ``pin.Model`` of 1-DoF joints (revolute, prismatic,
continuous) and supplies every dynamic quantity the controllers need: the inertia
matrix :math:`M(q)` and its :math:`U D U^\top` factorization, the Coriolis matrix
:math:`C(q, v)`, gravity :math:`g(q)` and the URDF joint damping :math:`D_0`
(:meth:`RobotModel.update_terms` returns read-only views of Pinocchio's buffers). Nothing
about a particular arm is derived by hand: it all comes from Pinocchio. The momentum
factor :math:`T(q)` and the terms built on it belong to :mod:`pbsmc_robot.transform`
(:class:`~pbsmc_robot.transform.MomentumTransform`), which imports this module and not the reverse.

Units: SI. ``q`` has shape ``(nq,)``; ``v``, ``p``, ``eta`` shape ``(nv,)``; with
continuous joints ``nq != nv`` and differences of configurations are taken with
``pin.difference``.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple
from xml.parsers import expat

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import (
    DimensionError,
    MimicJointError,
    ModelError,
    SingularInertiaError,
    UnsupportedModelError,
)

_crba = pin.crba
_decompose = pin.cholesky.decompose
_solve = pin.cholesky.solve
_coriolis = pin.computeCoriolisMatrix
_gravity = pin.computeGeneralizedGravity


class DynamicsTerms(NamedTuple):
    """Read-only views of Pinocchio's buffers after :meth:`RobotModel.update_terms`.

    Views, not copies: the next update overwrites them. M has its upper triangle filled (CRBA).
    """

    M: np.ndarray
    """Inertia :math:`M(q)`, ``(nv, nv)``, upper triangle."""
    U: np.ndarray
    """Unit upper-triangular U of :math:`M = U D U^T`, ``(nv, nv)``."""
    D: np.ndarray
    """Pivots of that factorization, ``(nv,)``."""
    C: np.ndarray
    r"""Coriolis matrix :math:`C(q, v)`, ``(nv, nv)``, with :math:`\dot M = C + C^\top`."""
    g: np.ndarray
    """Generalized gravity :math:`g(q)`, ``(nv,)``."""


def _read_only(x: np.ndarray) -> np.ndarray:
    view = x.view()
    view.flags.writeable = False
    return view


class DynamicsData:
    """One owner's ``pin.Data`` and the read-only views of its M, U, D, C, g (:class:`DynamicsTerms`).

    Pinocchio's algorithms write into a ``pin.Data``, so two threads that share one race.
    Every controller owns one of these (:meth:`RobotModel.dynamics_data`); the ``pin.Model``
    itself is only read, so it can stay shared.

    Attributes:
        data: The ``pin.Data`` this object owns.
        terms: Read-only views of its M, U, D, C, g (filled by :meth:`update`).
    """

    __slots__ = ("data", "model", "name", "terms")

    def __init__(self, model: pin.Model, name: str) -> None:
        self.model = model
        self.name = name
        self.data = model.createData()
        # Views on the Pinocchio buffers: their storage is allocated once by createData,
        # so the views stay valid and save an attribute access per call.
        data = self.data
        self.terms = DynamicsTerms(*(_read_only(x) for x in (data.M, data.U, data.D, data.C, data.g)))

    def update(self, q: np.ndarray, x: np.ndarray, velocity_given: bool = False) -> DynamicsTerms:
        """Fill M, U D U^T, C(q, v) and g(q) for one control step; return :attr:`terms`.

        Args:
            q: Configuration ``(nq,)``.
            x: Momentum p, or velocity v when ``velocity_given``, ``(nv,)``.
            velocity_given: See ``x``; otherwise v = M^-1 p from the factorization.

        No input checks: callers validate shapes (this is the 1 kHz path).
        """
        model, data = self.model, self.data
        _crba(model, data, q)
        _decompose(model, data)
        _coriolis(model, data, q, x if velocity_given else _solve(model, data, x))
        _gravity(model, data, q)
        return self.terms

    def update_inertia(self, q: np.ndarray) -> DynamicsTerms:
        """Fill M and its U D U^T factorization only (C and g keep their values); return :attr:`terms`."""
        _crba(self.model, self.data, q)
        _decompose(self.model, self.data)
        return self.terms

    def singular_inertia_error(self) -> SingularInertiaError:
        """The error for an M(q) found not positive definite at the last update (its smallest pivot)."""
        pivots = np.asarray(self.terms.D, dtype=float)
        return SingularInertiaError(
            f"M(q) of {self.name!r} is singular or not positive definite "
            f"(smallest U D U^T pivot {pivots.min():.3e}); a chain of zero-mass links?",
            float(pivots.min()),
        )


def _reduced_visuals(
    full: pin.Model, locked_ids: list[int], q_ref: np.ndarray, load: Callable[[], pin.GeometryModel]
) -> pin.GeometryModel:
    geometry = load()
    if locked_ids:
        _, geometry = pin.buildReducedModel(full, geometry, locked_ids, q_ref)
    return geometry


# ---------------------------------------------------------------------- URDF reading
GRIPPER_WORDS = ("finger", "gripper", "knuckle")
"""A joint whose name contains one of these words (any case) is a gripper joint when no arm
joint moves below it (see :meth:`RobotModel.from_urdf`, ``lock_grippers``)."""


@dataclass(frozen=True)
class UrdfSource:
    """The URDF a :class:`RobotModel` was built from: what an independent import needs.

    A second engine (MuJoCo, :mod:`pbsmc_robot.mujoco_model`) rebuilds the arm from this
    text rather than from Pinocchio's model, and freezes each locked joint at the value
    Pinocchio froze it at.

    Attributes:
        path: The URDF file (absolute); its folder anchors relative mesh paths.
        text: The file's text when the model was loaded.
        locked_positions: Each locked joint with its entries of the full model's reference
            configuration, in model order: one number (rad or m), or ``(cos, sin)`` for a
            continuous joint.
    """

    path: str
    text: str
    locked_positions: tuple[tuple[str, tuple[float, ...]], ...] = ()

    @property
    def reference(self) -> dict[str, tuple[float, ...]]:
        """:attr:`locked_positions` as a dict, joint name to its reference entries."""
        return dict(self.locked_positions)


def _urdf_source(path: str | None, full: pin.Model, ids: Sequence[int], q_ref: np.ndarray) -> UrdfSource | None:
    """The :class:`UrdfSource` of a model loaded from ``path`` (None without a readable file)."""
    if not path or not os.path.isfile(path):
        return None
    try:
        with open(path, "rb") as handle:
            text = handle.read().decode("utf-8", "replace")
    except OSError:
        return None
    locked = []
    for jid in ids:
        joint = full.joints[jid]
        values = tuple(float(x) for x in q_ref[joint.idx_q : joint.idx_q + joint.nq])
        locked.append((str(full.names[jid]), values))
    return UrdfSource(os.path.abspath(path), text, tuple(locked))


class LockedJoint(NamedTuple):
    """A joint the loader froze at the reference configuration, and why.

    ``reason`` is ``"requested"`` (named in ``locked_joints``), ``"mimic of X"`` (a URDF
    ``<mimic>`` joint following X), ``"gripper: drives A, B"`` (the joint mimic joints A, B
    follow) or ``"gripper (named like one)"`` (see :data:`GRIPPER_WORDS`).
    """

    name: str
    reason: str


@dataclass(frozen=True)
class _UrdfJoint:
    name: str
    type: str
    line: int
    mimic: str | None


@dataclass(frozen=True)
class _Urdf:
    """What the loaders need from a URDF file beyond Pinocchio's model, with source lines."""

    robot_name: str
    joints: dict[str, _UrdfJoint]
    links: dict[str, int]

    @property
    def mimic(self) -> dict[str, str]:
        """Each joint with a ``<mimic>`` tag, mapped to the joint it follows (file order)."""
        return {j.name: j.mimic for j in self.joints.values() if j.mimic is not None}


def _read_urdf(path: str) -> _Urdf:
    """The robot name, the top-level joints (type, line, ``<mimic>``) and links of a URDF file.

    Raises:
        ModelError: The file cannot be read, is not well-formed XML (the message keeps the
            XML parser's line and column) or its root element is not ``<robot>``.
    """
    parser = expat.ParserCreate()
    depth = 0
    root = ("", 0)
    robot_name = ""
    joints: dict[str, _UrdfJoint] = {}
    links: dict[str, int] = {}
    current: dict[str, Any] | None = None

    def start(tag: str, attrs: dict[str, str]) -> None:
        nonlocal depth, root, robot_name, current
        line = int(parser.CurrentLineNumber)
        if depth == 0:
            root, robot_name = (tag, line), attrs.get("name", "")
        elif depth == 1 and tag == "joint":
            current = {"name": attrs.get("name", ""), "type": attrs.get("type", ""), "line": line, "mimic": None}
        elif depth == 1 and tag == "link":
            links.setdefault(attrs.get("name", ""), line)
        elif depth == 2 and current is not None and tag == "mimic":
            current["mimic"] = attrs.get("joint", "")
        depth += 1

    def end(tag: str) -> None:
        nonlocal depth, current
        depth -= 1
        if depth == 1 and tag == "joint" and current is not None:
            joints.setdefault(current["name"], _UrdfJoint(**current))
            current = None

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        with open(path, "rb") as handle:
            parser.ParseFile(handle)
    except expat.ExpatError as exc:
        raise ModelError(f"could not parse URDF {path!r}: {exc}") from exc
    except OSError as exc:
        raise ModelError(f"could not read URDF {path!r}: {exc}") from exc
    if root[0] != "robot":
        raise ModelError(f"could not parse URDF {path!r}: line {root[1]}: the root element is <{root[0]}>, not <robot>")
    return _Urdf(robot_name, joints, links)


def _capturing_stderr(call: Callable[[], Any]) -> tuple[Any, Exception | None, str]:
    """``call()`` with the process's stderr (fd 2, where the C++ URDF parser reports) captured.

    Returns the result (None on error), the ``RuntimeError``/``ValueError`` raised, if any, and
    the captured text. Without a usable fd 2 nothing is captured.
    """
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        saved = -1
    if saved < 0:
        try:
            return call(), None, ""
        except (RuntimeError, ValueError) as exc:
            return None, exc, ""
    result: Any = None
    error: Exception | None = None
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            result = call()
        except (RuntimeError, ValueError) as exc:
            error = exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        sink.seek(0)
        text = sink.read().decode("utf-8", "replace")
    return result, error, text


def _load_urdf_model(path: str, urdf: _Urdf) -> pin.Model:
    """``pin.buildModelFromUrdf``, failing with the URDF parser's own reasons.

    The message carries the lines of the joints and links those reasons name, instead of
    Pinocchio's generic "does not contain a valid URDF model".
    """
    model, error, text = _capturing_stderr(lambda: pin.buildModelFromUrdf(path))
    if error is None:
        if text:  # the parser's warnings, shown as they would have been
            os.write(2, text.encode())
        return model
    reasons: list[str] = []
    for raw in text.splitlines():
        line = raw.strip()
        if re.match(r"at line \d+ in ", line):  # the parser's own source position, not the file's
            continue
        line = re.sub(r"^(Error|Warning):\s*", "", line)
        if line and line not in reasons:
            reasons.append(line)
    where = []
    for token in dict.fromkeys(re.findall(r"\[([^\[\]]+)\]", " ".join(reasons))):
        if token in urdf.joints:
            where.append(f"joint {token!r} is at line {urdf.joints[token].line}")
        elif token in urdf.links:
            where.append(f"link {token!r} is at line {urdf.links[token]}")
    message = "; ".join(reasons) or str(error)
    if where:
        message += f" ({', '.join(where)})"
    raise ModelError(f"could not parse URDF {path!r}: {message}") from error


def _model_mimic(model: pin.Model) -> dict[str, str]:
    """Mimic joints inside a ``pin.Model`` (built with ``mimic=True``), mapped to their leaders."""
    names = [str(n) for n in model.names]
    mimicking = getattr(model, "mimicking_joints", None)
    mimicked = getattr(model, "mimicked_joints", None)
    if mimicking is not None and mimicked is not None and len(mimicking) == len(mimicked):
        return {names[int(i)]: names[int(k)] for i, k in zip(mimicking, mimicked, strict=True)}
    return {names[j]: "" for j in range(1, model.njoints) if "Mimic" in model.joints[j].shortname()}


def _gripper_locks(
    model: pin.Model, mimic: Mapping[str, str], robot: str, requested: Iterable[str], *, warn: bool = True
) -> list[LockedJoint]:
    """The joints ``lock_grippers=True`` adds to ``requested``, in model order.

    The rule is documented in :meth:`RobotModel.from_urdf`. It never locks every joint that
    moves: on a robot that is all gripper (example-robot-data's ``finger_edu``), the joints
    locked only for their names stay active, and if the mimic joints and their leaders are
    all that moves, nothing is locked; with ``warn``, a :class:`~pbsmc_robot.exceptions.PbsmcWarning`
    says which joints stayed active and why.

    Raises:
        MimicJointError: A mimic pair is part of the arm chain (an arm joint moves below the
            mimic joint or the joint it follows).
    """
    names = [str(n) for n in model.names]
    requested = set(requested)
    followers: dict[str, list[str]] = {}
    for joint, leader in mimic.items():
        followers.setdefault(leader, []).append(joint)
    named = {n for n in names[1:] if any(word in n.lower() for word in GRIPPER_WORDS)}
    candidates = (set(mimic) | set(followers) | named) & set(names[1:])
    covered = candidates | requested

    def arm_joints_below(name: str) -> list[str]:
        if name not in names:
            return []
        return [names[k] for k in model.subtrees[names.index(name)] if names[k] not in covered]

    locks = []
    for name in names[1:]:
        if name in candidates and name not in requested and not arm_joints_below(name):
            if name in mimic:
                reason = f"mimic of {mimic[name]}"
            elif name in followers:
                reason = f"gripper: drives {', '.join(followers[name])}"
            else:
                reason = "gripper (named like one)"
            locks.append(LockedJoint(name, reason))
    in_chain: dict[str, str] = {}
    moving: list[str] = []
    for joint, leader in mimic.items():
        if joint in requested:
            continue
        below = arm_joints_below(joint) + ([] if leader in requested else arm_joints_below(leader))
        if below:
            in_chain[joint] = leader
            moving.extend(j for j in below if j not in moving)
    if in_chain:
        listing = ", ".join(f"{j} (mimic of {leader})" for j, leader in in_chain.items())
        raise MimicJointError(
            f"{robot!r}: {listing}: a URDF <mimic> pair inside the arm chain (arm joints move with it: "
            f"{', '.join(moving)}) is a coupled joint, which this library does not control and "
            "lock_grippers=True does not lock; lock the joints you do not need with locked_joints=[...] "
            "or remove the <mimic> tag",
            robot,
            in_chain,
            (),
            tuple(moving),
        )
    movable = [name for name in names[1:] if name not in requested]
    if locks and len(locks) == len(movable):  # the gripper is all that moves: keep a movable arm
        coupled = [lock for lock in locks if lock.reason != "gripper (named like one)"]
        kept = coupled if len(coupled) < len(movable) else []
        if warn:
            import warnings

            from pbsmc_robot.exceptions import PbsmcWarning

            active = [lock.name for lock in locks if lock not in kept]
            warnings.warn(
                f"not locking the gripper joint{'s' if len(active) > 1 else ''} {', '.join(active)} of {robot!r}: "
                "locking the gripper would leave no joint to control",
                PbsmcWarning,
                stacklevel=4,
            )
        locks = kept
    return locks


def _mimic_error(robot: str, active: dict[str, str], gripper: tuple[str, ...]) -> MimicJointError:
    count = len(active)
    listing = ", ".join(f"{j} (mimic of {leader})" if leader else j for j, leader in active.items())
    head = (
        f"{robot!r} is not fully actuated: {count} joint{'s' if count > 1 else ''} "
        f"follow{'' if count > 1 else 's'} another joint through a URDF <mimic> tag: {listing}"
    )
    if gripper:
        tail = (
            f"; lock the gripper with lock_grippers=True (it locks {', '.join(gripper)}) "
            "or choose the joints with locked_joints=[...]"
        )
    else:
        tail = f"; lock them with locked_joints={list(active)!r}"
    return MimicJointError(head + tail, robot, active, gripper)


class RobotModel:
    r"""A fully-actuated serial arm with Pinocchio dynamics.

    Build it with :meth:`from_urdf`, :meth:`from_example_robot_data` or
    :meth:`from_pinocchio`.

    Units per joint: revolute and continuous joints in rad, N m and N m s/rad; prismatic
    joints in m, N and N s/m (:attr:`position_units`, :attr:`effort_units`).

    Attributes:
        model: The (reduced) ``pin.Model``.
        data: A ``pin.Data`` owned by this object (not thread-safe; each controller owns its own,
            :meth:`dynamics_data`).
        nq: Configuration size.
        nv: Velocity size (number of actuated joints).
        name: Name of the arm: the URDF's ``<robot name>``, the example-robot-data name, or
            the ``pin.Model``'s name.
        damping: :math:`D_0` diagonal, shape ``(nv,)``, N m s/rad or N s/m (URDF ``<dynamics damping>``).
        locked_joints: The joints the loader froze, each a :class:`LockedJoint` ``(name, reason)``:
            those of ``locked_joints=`` first (reason ``"requested"``), then those locked by
            ``lock_grippers=True`` in model order.
        terms: Read-only views of Pinocchio's M, U, D, C, g (:class:`DynamicsTerms`).
        urdf_source: The URDF and the locked joints' reference values (:class:`UrdfSource`)
            when the arm was loaded from a file (:meth:`from_urdf`, :meth:`from_example_robot_data`),
            else None; what :mod:`pbsmc_robot.mujoco_model` builds MuJoCo's model from.

    ``visual_loader`` (constructor): a callable returning the arm's ``pin.GeometryModel``
    for the meshcat replay, called once when first needed (the loaders set it).
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str = "",
        mimic_joints: Sequence[str] = (),
        visual_loader: Callable[[], pin.GeometryModel] | None = None,
    ) -> None:
        if not isinstance(model, pin.Model):
            raise ModelError(f"expected a pinocchio.Model, got {type(model).__name__}")
        self.name = name or str(model.name)
        _check_joints(model, mimic_joints, self.name)
        self.model = model
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.locked_joints: tuple[LockedJoint, ...] = ()
        self.urdf_source: UrdfSource | None = None
        self.damping = np.array(model.damping, dtype=float).copy()
        if self.damping.shape != (self.nv,):
            self.damping = np.zeros(self.nv)
        self.is_euclidean = self.nq == self.nv
        self._dynamics = DynamicsData(model, self.name)
        self.data = self._dynamics.data
        self.terms = self._dynamics.terms
        """Read-only views of Pinocchio's M, U, D, C, g (:meth:`update_terms` fills them)."""
        self._check_inertia()
        self._visual_loader = visual_loader
        self._visual_model: pin.GeometryModel | None = None

    # ------------------------------------------------------------------ loaders
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        locked_joints: Iterable[str] = (),
        gravity: bool = True,
        reference_configuration: np.ndarray | None = None,
        *,
        lock_grippers: bool = False,
    ) -> RobotModel:
        """Load an arm from a URDF file; its name is the URDF's ``<robot name>``.

        Joints that follow another through a URDF ``<mimic>`` tag make the arm not fully
        actuated: lock them with ``locked_joints`` or let ``lock_grippers=True`` lock the
        gripper. That locks, besides ``locked_joints``, every joint that is

        1. a mimic joint (reason ``"mimic of X"``);
        2. a joint mimic joints follow (``"gripper: drives A, B"``);
        3. a joint whose name contains ``finger``, ``gripper`` or ``knuckle``, any case
           (``"gripper (named like one)"``);

        provided no *arm joint* moves below it, an arm joint being a movable joint that is
        none of 1-3 and not in ``locked_joints``. So the Panda's fingers are locked (one
        mimics the other), an xArm gripper's ``drive_joint`` and the five joints that mimic
        it are, a UR5 keeps all six joints, a single jaw such as the Z1's ``jointGripper`` is
        locked, and a wrist named ``gripper_rotate`` with fingers below it is locked with them.
        What was locked and why is in :attr:`locked_joints`.

        Args:
            path: URDF file.
            locked_joints: Names of joints to lock (e.g. gripper fingers).
            gravity: Keep gravity (default) or set it to zero.
            reference_configuration: Configuration ``(nq,)`` of the full model at
                which locked joints are frozen; default the neutral configuration.
            lock_grippers: Lock the gripper by the rule above (default False: an active
                mimic joint is an error, nothing is locked that was not asked for).

        Raises:
            ModelError: Missing or unparseable file (with the parser's line number, or the line
                of the joint or link the parser names), unknown joint name.
            MimicJointError: Mimic joints left active (all listed at once, with what
                ``lock_grippers=True`` would lock), or, with ``lock_grippers``, a mimic pair
                inside the arm chain (an arm joint moves below it).
            UnsupportedModelError: Joints that are not 1-DoF.
            SingularInertiaError: A zero-mass chain makes M(q) singular.
        """
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise ModelError(f"URDF file not found: {path!r}")
        urdf = _read_urdf(path)
        full = _load_urdf_model(path, urdf)
        if full.njoints <= 1:
            raise ModelError(f"URDF {path!r} has no movable joint")
        name = urdf.robot_name or str(full.name) or os.path.splitext(os.path.basename(path))[0]

        def visuals() -> pin.GeometryModel:
            folder = os.path.dirname(os.path.abspath(path))
            dirs = [folder, os.path.dirname(folder), os.path.dirname(os.path.dirname(folder))]
            return pin.buildGeomFromUrdf(full, path, pin.GeometryType.VISUAL, package_dirs=dirs)

        return cls._build(
            full, locked_joints, gravity, reference_configuration, name, urdf.mimic, visuals, lock_grippers, path
        )

    @classmethod
    def from_example_robot_data(
        cls, name: str, locked_joints: Iterable[str] = (), gravity: bool = True, *, lock_grippers: bool = False
    ) -> RobotModel:
        """Load an arm of ``example_robot_data`` by name (``"ur5"``, ``"panda"``...); that is its name.

        Locked joints are frozen at the robot's ``q0``. ``lock_grippers=True`` locks the
        gripper by the rule of :meth:`from_urdf`: the Panda's ``panda_finger_joint1`` and
        ``panda_finger_joint2``, the Z1's ``jointGripper``, nothing on the UR arms.

        Raises:
            ModelError: Unknown robot name, unknown joint name.
            MimicJointError: Mimic joints left active (see :meth:`from_urdf`).
            UnsupportedModelError: Floating base, joints that are not 1-DoF.
        """
        try:
            import example_robot_data as erd
        except ImportError as exc:  # pragma: no cover - it is a dependency
            raise ModelError("example_robot_data is not installed: pip install example-robot-data-loaders") from exc
        try:
            wrapper = erd.load(name)
        except (ValueError, KeyError, ImportError, RuntimeError, OSError) as exc:
            known = ", ".join(sorted(getattr(erd, "ROBOTS", {}).keys())[:60])
            raise ModelError(f"unknown example-robot-data robot {name!r}; known: {known}") from exc
        urdf = getattr(wrapper, "urdf", "") or ""
        mimic = _read_urdf(urdf).mimic if urdf and os.path.isfile(urdf) else _model_mimic(wrapper.model)
        q_ref = getattr(wrapper, "q0", None)
        if q_ref is not None and np.asarray(q_ref).shape != (wrapper.model.nq,):
            q_ref = None
        return cls._build(
            wrapper.model, locked_joints, gravity, q_ref, name, mimic, lambda: wrapper.visual_model, lock_grippers,
            urdf or None,
        )  # fmt: skip

    @classmethod
    def from_pinocchio(
        cls, model: pin.Model, locked_joints: Iterable[str] = (), gravity: bool = True, *, lock_grippers: bool = False
    ) -> RobotModel:
        """Wrap an existing ``pin.Model`` (it is copied, never modified).

        Mimic joints are those of a model built with ``mimic=True``; ``lock_grippers`` as
        in :meth:`from_urdf`.
        """
        if not isinstance(model, pin.Model):
            raise ModelError(f"expected a pinocchio.Model, got {type(model).__name__}")
        full = pin.Model(model)
        return cls._build(full, locked_joints, gravity, None, str(model.name), _model_mimic(full), None, lock_grippers)

    @classmethod
    def _build(
        cls,
        full: pin.Model,
        locked_joints: Iterable[str],
        gravity: bool,
        reference_configuration: np.ndarray | None,
        name: str,
        mimic_joints: Mapping[str, str],
        visuals: Callable[[], pin.GeometryModel] | None = None,
        lock_grippers: bool = False,
        urdf_path: str | None = None,
    ) -> RobotModel:
        requested = [locked_joints] if isinstance(locked_joints, str) else [str(j) for j in locked_joints]
        requested = list(dict.fromkeys(requested))
        unknown = [j for j in requested if not full.existJointName(j)]
        if unknown:
            names = [str(n) for n in full.names[1:]]
            listed = ", ".join(repr(j) for j in unknown)
            raise ModelError(f"cannot lock unknown joint{'s' if len(unknown) > 1 else ''} {listed}; joints are {names}")
        mimic = {str(j): mimic_joints[str(j)] for j in full.names[1:] if str(j) in mimic_joints}  # model order
        locks = [LockedJoint(j, "requested") for j in requested]
        if lock_grippers:
            locks += _gripper_locks(full, mimic, name, requested)
        locked = {lock.name for lock in locks}
        active = {j: leader for j, leader in mimic.items() if j not in locked}
        if active:
            try:
                gripper = tuple(lock.name for lock in _gripper_locks(full, mimic, name, requested, warn=False))
            except MimicJointError:
                gripper = ()
            raise _mimic_error(name, active, gripper)
        model = full
        ids = [full.getJointId(lock.name) for lock in locks]
        q_ref = pin.neutral(full)
        if ids:
            if reference_configuration is not None:
                q_ref = np.asarray(reference_configuration, float)
            if q_ref.shape != (full.nq,):
                raise DimensionError("reference_configuration", (full.nq,), q_ref.shape)
            try:
                model = pin.buildReducedModel(full, ids, q_ref)
            except ValueError as exc:  # e.g. a joint and a link that share a name
                raise UnsupportedModelError(
                    f"Pinocchio could not lock {[lock.name for lock in locks]} of {name!r}: {exc}"
                ) from exc
        if not gravity:
            model.gravity.setZero()
        loader = partial(_reduced_visuals, full, ids, q_ref, visuals) if visuals is not None else None
        robot = cls(model, name=name, visual_loader=loader)
        robot.locked_joints = tuple(locks)
        robot.urdf_source = _urdf_source(urdf_path, full, ids, q_ref)
        return robot

    # ------------------------------------------------------------ properties
    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in velocity order."""
        return [str(n) for n in self.model.names[1:]]

    @property
    def joint_types(self) -> list[str]:
        """Type of each actuated joint: ``"revolute"``, ``"continuous"``, ``"prismatic"`` or ``"helical"``."""
        return [_joint_type(self.model.joints[j]) for j in range(1, self.model.njoints)]

    @property
    def position_units(self) -> list[str]:
        """Unit of each joint's position and range: ``"m"`` for prismatic joints, else ``"rad"``."""
        return ["m" if kind == "prismatic" else "rad" for kind in self.joint_types]

    @property
    def effort_units(self) -> list[str]:
        """Unit of each joint's effort (torque or force): ``"N"`` for prismatic joints, else ``"N m"``."""
        return ["N" if kind == "prismatic" else "N m" for kind in self.joint_types]

    @property
    def effort_limit(self) -> np.ndarray:
        """Joint effort limits ``(nv,)`` from the URDF, N m or N (:attr:`effort_units`; inf where absent)."""
        lim = np.array(self.model.effortLimit, dtype=float)
        return np.where(lim > 0, lim, np.inf)

    @property
    def damping_matrix(self) -> np.ndarray:
        r""":math:`D_0 = \mathrm{diag}(\nu)`, shape ``(nv, nv)``, N m s/rad or N s/m."""
        return np.diag(self.damping)

    def describe_joints(self) -> str:
        """A summary: one line per actuated joint, then one per locked joint and why.

        Each joint's type, range, effort limit and damping are in its units: rad, N m and
        N m s/rad, or m, N and N s/m for a prismatic joint.
        """
        lines = []
        effort = self.effort_limit
        for jid, kind in enumerate(self.joint_types, start=1):
            joint = self.model.joints[jid]
            iq, iv = joint.idx_q, joint.idx_v
            unit, force = ("m", "N") if kind == "prismatic" else ("rad", "N m")
            low, up = float(self.model.lowerPositionLimit[iq]), float(self.model.upperPositionLimit[iq])
            if kind == "continuous":
                span = "unbounded"
            elif np.isfinite(low) and np.isfinite(up) and low < up and up - low <= 1e6:
                span = f"range [{low:.6g}, {up:.6g}] {unit}"
            else:
                span = "no position limits"
            limit = f"effort limit {effort[iv]:.6g} {force}" if np.isfinite(effort[iv]) else "no effort limit"
            damping = f"damping {self.damping[iv]:.6g} {force} s/{unit}"
            lines.append(f"{self.joint_names[iv]}: {kind}, {span}, {limit}, {damping}")
        for lock in self.locked_joints:
            lines.append(f"locked {lock.name}: {lock.reason}")
        return "\n".join(lines)

    def tangent_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint-range box in tangent coordinates around :meth:`neutral`, shapes ``(nv,)``.

        Bounded joints use the URDF limits; continuous joints (nq = 2) and joints with
        no finite limits span a full turn ``[-pi, pi]``.
        """
        lo = np.empty(self.nv)
        hi = np.empty(self.nv)
        q0 = pin.neutral(self.model)
        for jid in range(1, self.model.njoints):
            joint = self.model.joints[jid]
            iq, iv = joint.idx_q, joint.idx_v
            if joint.nq == 1:
                low = float(self.model.lowerPositionLimit[iq])
                up = float(self.model.upperPositionLimit[iq])
                if not (np.isfinite(low) and np.isfinite(up)) or up <= low or up - low > 1e6:
                    low, up = -np.pi, np.pi
                lo[iv], hi[iv] = low - q0[iq], up - q0[iq]
            else:
                lo[iv], hi[iv] = -np.pi, np.pi
        return lo, hi

    def visual_model(self) -> pin.GeometryModel:
        """The visual geometry (meshes) of the arm, reduced like the model; loaded on first use.

        Raises:
            ModelError: The arm was built without visual geometry (``from_pinocchio``) or
                its meshes cannot be loaded.
        """
        if self._visual_model is None:
            if self._visual_loader is None:
                raise ModelError(
                    f"{self.name!r} has no visual geometry: load it with from_urdf or from_example_robot_data"
                )
            try:
                self._visual_model = self._visual_loader()
            except (RuntimeError, ValueError, OSError) as exc:
                raise ModelError(f"could not load the visual geometry of {self.name!r}: {exc}") from exc
        return self._visual_model

    def end_effector_frame(self) -> str:
        """Name of the default end-effector frame on the last joint.

        The first body frame named like a tool (``tcp``, ``tool``, ``end_effector``,
        ``ee``, ``tip``, ``hand``, in that order of preference), else the last body frame.
        """
        model = self.model
        last_joint = model.njoints - 1
        candidates = [str(f.name) for f in model.frames if f.parentJoint == last_joint and f.type == pin.FrameType.BODY]
        if not candidates:
            candidates = [str(f.name) for f in model.frames if f.parentJoint == last_joint]
        for key in ("tcp", "tool", "end_effector", "ee", "tip", "hand"):
            for name in candidates:
                if key in name.lower():
                    return name
        return candidates[-1]

    # -------------------------------------------------------------- manifold
    def neutral(self) -> np.ndarray:
        """Neutral configuration ``(nq,)``."""
        return pin.neutral(self.model)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Tangent vector ``q1 (-) q0``, shape ``(nv,)`` (``pin.difference``)."""
        return pin.difference(self.model, as_vector(q0, "q0", self.nq), as_vector(q1, "q1", self.nq))

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """Configuration ``q (+) dv``, shape ``(nq,)`` (``pin.integrate``)."""
        return pin.integrate(self.model, as_vector(q, "q", self.nq), as_vector(dv, "dv", self.nv))

    def configuration_from_tangent(self, dq: np.ndarray) -> np.ndarray:
        """Configuration ``neutral (+) dq``: joint angles to Pinocchio's ``q`` (nq,)."""
        return self.integrate(self.neutral(), dq)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly in the :meth:`tangent_bounds` box, ``(nq,)``."""
        lo, hi = self.tangent_bounds()
        return self.configuration_from_tangent(rng.uniform(lo, hi))

    # -------------------------------------------------------------- dynamics
    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia :math:`M(q)`, symmetric ``(nv, nv)``, from CRBA."""
        q = as_vector(q, "q", self.nq)
        pin.crba(self.model, self.data, q)
        upper = np.triu(self.terms.M)
        return upper + np.triu(upper, 1).T

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""Coriolis matrix :math:`C(q, v)` ``(nv, nv)`` with :math:`\dot M = C + C^\top`."""
        q = as_vector(q, "q", self.nq)
        v = as_vector(v, "v", self.nv)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity :math:`g(q)` ``(nv,)``, N m or N (:attr:`effort_units`)."""
        q = as_vector(q, "q", self.nq)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def velocity_from_momentum(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """:math:`v = M(q)^{-1} p`, shape ``(nv,)``."""
        p = as_vector(p, "p", self.nv)
        self._factorize(as_vector(q, "q", self.nq))
        return pin.cholesky.solve(self.model, self.data, p)

    def momentum_from_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, shape ``(nv,)``."""
        return self.inertia(q) @ as_vector(v, "v", self.nv)

    # ------------------------------------------------------- hot-path helpers
    def dynamics_data(self) -> DynamicsData:
        """A new :class:`DynamicsData` (own ``pin.Data``) on this arm's model, for one owner such as a controller."""
        return DynamicsData(self.model, self.name)

    def update_terms(self, q: np.ndarray, x: np.ndarray, velocity_given: bool = False) -> DynamicsTerms:
        """Fill this object's M, U D U^T, C(q, v) and g(q) buffers; return :attr:`terms`.

        Uses the robot's own ``pin.Data`` (not thread-safe; controllers own theirs:
        :meth:`dynamics_data`). Arguments as :meth:`DynamicsData.update`.
        """
        return self._dynamics.update(q, x, velocity_given)

    def update_inertia(self, q: np.ndarray) -> DynamicsTerms:
        """Fill M and its U D U^T factorization only (C and g keep their values); return :attr:`terms`."""
        return self._dynamics.update_inertia(q)

    def singular_inertia_error(self) -> SingularInertiaError:
        """The error for an M(q) found not positive definite at the last update (its smallest pivot)."""
        return self._dynamics.singular_inertia_error()

    def _factorize(self, q: np.ndarray) -> None:
        pin.crba(self.model, self.data, q)
        pin.cholesky.decompose(self.model, self.data)

    def _check_inertia(self) -> None:
        rng = np.random.default_rng(0)
        for q in (self.neutral(), self.random_configuration(rng)):
            self._factorize(q)
            pivots = np.asarray(self.terms.D, dtype=float)
            scale = max(float(np.abs(np.diag(self.terms.M)).max()), 1e-300)
            if not np.all(np.isfinite(pivots)) or pivots.min() <= 1e-12 * scale:
                raise SingularInertiaError(
                    f"M(q) of {self.name!r} is singular at q = {np.round(q, 4).tolist()}: smallest "
                    f"U D U^T pivot {pivots.min():.3e} (joints {self.joint_names}); a joint moves "
                    "only massless links? Give them mass or lock the joint",
                    float(pivots.min()),
                )

    def __reduce__(self) -> tuple:
        """Pickle as the (reduced) ``pin.Model``, the name, the locked joints and the URDF source.

        The copy owns a fresh ``pin.Data``; visual geometry is not carried over.
        """
        locks = tuple(tuple(lock) for lock in self.locked_joints)
        return (_rebuild, (self.model, self.name, locks, self.urdf_source))

    def __repr__(self) -> str:
        locked = f", locked={[lock.name for lock in self.locked_joints]}" if self.locked_joints else ""
        return f"RobotModel(name={self.name!r}, nq={self.nq}, nv={self.nv}, joints={self.joint_names}{locked})"


def _rebuild(
    model: pin.Model, name: str, locked: tuple[tuple[str, str], ...] = (), source: UrdfSource | None = None
) -> RobotModel:
    robot = RobotModel(model, name=name)
    robot.locked_joints = tuple(LockedJoint(*lock) for lock in locked)
    robot.urdf_source = source
    return robot


def _joint_type(joint: Any) -> str:
    """``"revolute"``, ``"continuous"``, ``"prismatic"``, ``"helical"`` or ``"mimic"`` from a Pinocchio joint model."""
    kind = str(joint.shortname())
    if "Mimic" in kind:
        return "mimic"
    if joint.nq == 2 and joint.nv == 1:
        return "continuous"
    if kind.startswith("JointModelP") and not kind.startswith("JointModelPlanar"):
        return "prismatic"
    if kind.startswith("JointModelH"):
        return "helical"
    return "revolute"


def _check_joints(model: pin.Model, mimic_joints: Sequence[str] | Mapping[str, str], robot: str) -> None:
    if model.njoints <= 1:
        raise UnsupportedModelError("the model has no movable joint")
    names = [str(n) for n in model.names]
    mimic = dict(mimic_joints) if isinstance(mimic_joints, Mapping) else dict.fromkeys(mimic_joints, "")
    active = {j: leader for j, leader in {**_model_mimic(model), **mimic}.items() if j in names}
    if active:
        raise _mimic_error(robot, active, ())
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        kind = joint.shortname()
        jname = names[jid]
        if joint.nv != 1:
            hint = " (a floating base: this library controls fixed-base arms)" if "FreeFlyer" in kind else ""
            raise UnsupportedModelError(
                f"joint {jname!r} of type {kind} has {joint.nv} degrees of freedom{hint}; "
                "only 1-DoF joints (revolute, prismatic, continuous) are supported: "
                "lock it or remove it from the URDF"
            )
