r"""Model layer: a fully-actuated arm described by Pinocchio.

:class:`RobotModel` wraps a ``pin.Model`` of 1-DoF joints (revolute, prismatic,
continuous) and supplies every dynamic quantity the controllers need: the inertia
matrix :math:`M(q)` and its :math:`U D U^\top` factorization, the Coriolis matrix
:math:`C(q, v)`, gravity :math:`g(q)` and the URDF joint damping :math:`D_0`
(:meth:`RobotModel.update_terms` returns read-only views of Pinocchio's buffers). Nothing
about a particular arm is derived by hand: it all comes from Pinocchio. The momentum
factor :math:`T(q)` and the terms built on it belong to :mod:`pbsmc_robot.transform`
(:class:`~pbsmc_robot.transform.MomentumTransform`), which imports this module and not the reverse.

Reading a URDF, the gripper-locking rule and the loaders' bodies are in :mod:`pbsmc_robot.loading`
(:meth:`RobotModel.from_urdf`, :meth:`~RobotModel.from_example_robot_data` and
:meth:`~RobotModel.from_pinocchio` call it; this module imports it, not the reverse), the
per-owner ``pin.Data`` in :mod:`pbsmc_robot.dynamics_data`. :class:`LockedJoint`,
:class:`UrdfSource`, :data:`GRIPPER_WORDS`, :class:`DynamicsData` and :class:`DynamicsTerms`
are defined there.

Units: SI. ``q`` has shape ``(nq,)``; ``v``, ``p``, ``eta`` shape ``(nv,)``; with
continuous joints ``nq != nv`` and differences of configurations are taken with
``pin.difference``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot import loading
from pbsmc_robot._arrays import as_vector
from pbsmc_robot.dynamics_data import DynamicsData, DynamicsTerms
from pbsmc_robot.exceptions import ModelError, SingularInertiaError, UnsupportedModelError
from pbsmc_robot.loading import LockedJoint, UrdfSource, _mimic_error, _model_mimic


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
        _check_inertia(self)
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
        gripper by the rule of :mod:`pbsmc_robot.loading`: every mimic joint, every joint mimic
        joints follow and every joint named like a gripper's (``finger``, ``gripper``,
        ``knuckle``), unless an arm joint moves below it. So the Panda's fingers are locked and a
        UR5 keeps all six joints. What was locked and why is in :attr:`locked_joints`.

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
        return loading.load_urdf(
            cls, path, locked_joints, gravity, reference_configuration, lock_grippers=lock_grippers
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
        return loading.load_example_robot_data(cls, name, locked_joints, gravity, lock_grippers=lock_grippers)

    @classmethod
    def from_pinocchio(
        cls, model: pin.Model, locked_joints: Iterable[str] = (), gravity: bool = True, *, lock_grippers: bool = False
    ) -> RobotModel:
        """Wrap an existing ``pin.Model`` (it is copied, never modified).

        Mimic joints are those of a model built with ``mimic=True``; ``lock_grippers`` as
        in :meth:`from_urdf`.
        """
        return loading.wrap_pinocchio(cls, model, locked_joints, gravity, lock_grippers=lock_grippers)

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


def _check_inertia(robot: RobotModel) -> None:
    """Raise :class:`SingularInertiaError` if M(q) is singular at the neutral or a seeded random configuration."""
    rng = np.random.default_rng(0)
    for q in (robot.neutral(), robot.random_configuration(rng)):
        robot._factorize(q)
        pivots = np.asarray(robot.terms.D, dtype=float)
        scale = max(float(np.abs(np.diag(robot.terms.M)).max()), 1e-300)
        if not np.all(np.isfinite(pivots)) or pivots.min() <= 1e-12 * scale:
            raise SingularInertiaError(
                f"M(q) of {robot.name!r} is singular at q = {np.round(q, 4).tolist()}: smallest "
                f"U D U^T pivot {pivots.min():.3e} (joints {robot.joint_names}); a joint moves "
                "only massless links? Give them mass or lock the joint",
                float(pivots.min()),
            )
