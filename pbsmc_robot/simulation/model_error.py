r"""Model error: a plant that differs from the controller's model.

:func:`perturbed_model` copies a :class:`~pbsmc_robot.model.RobotModel`'s ``pin.Model``
and changes what is uncertain on a real arm: a payload on the last link, the joint
friction (URDF damping :math:`D_0`, scaled and added to), every link's inertial parameters (given
per body, e.g. drawn physically consistent by
:func:`~pbsmc_robot.simulation.inertia_error.draw_link_inertias`), and what a URDF does not carry:
dry (Coulomb and Stribeck) joint friction and the reflected rotor inertia (armature). The controller
keeps its nominal model; the simulator integrates the perturbed one
(``simulate(controller, T, plant=PinocchioPlant(perturbed_model(robot, payload=1.0, coulomb=2.0)))``).

The copy is a :class:`PerturbedModel`: a :class:`~pbsmc_robot.model.RobotModel` that also carries
its :class:`~pbsmc_robot.simulation.friction.JointFriction` (``joint_friction``; None without dry
friction), which survives pickling. The Coulomb levels and the armature are also written to the
copy's ``pin.Model`` (``friction``, ``armature``), so Pinocchio's ``crba``/``aba`` and MuJoCo's
model see them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.loading import LockedJoint, UrdfSource
from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.friction import DEFAULT_STRIBECK_VELOCITY, JointFriction


class PerturbedModel(RobotModel):
    """A plant model with model error (:func:`perturbed_model`): a RobotModel and its dry joint friction.

    Attributes:
        joint_friction: The plant's :class:`~pbsmc_robot.simulation.friction.JointFriction`, or None
            (no dry friction: the plant integrates the viscous damping only, as for a URDF arm).
    """

    joint_friction: JointFriction | None = None

    def __reduce__(self) -> tuple:
        """Pickle as a RobotModel plus the friction record."""
        locks = tuple(tuple(lock) for lock in self.locked_joints)
        return (_rebuild, (self.model, self.name, locks, self.urdf_source, self.joint_friction))


def _rebuild(
    model: pin.Model,
    name: str,
    locked: tuple[tuple[str, str], ...],
    source: UrdfSource | None,
    friction: JointFriction | None,
) -> PerturbedModel:
    robot = PerturbedModel(model, name=name)
    robot.locked_joints = tuple(LockedJoint(*lock) for lock in locked)
    robot.urdf_source = source
    robot.joint_friction = friction
    return robot


def perturbed_model(
    robot: RobotModel,
    *,
    payload: float = 0.0,
    payload_frame: str | None = None,
    payload_offset: np.ndarray | None = None,
    friction_scale: float | np.ndarray = 1.0,
    damping: ArrayLike | None = None,
    inertias: Sequence[pin.Inertia] | None = None,
    mass_scale: float | np.ndarray = 1.0,
    coulomb: ArrayLike | None = None,
    stribeck: ArrayLike | None = None,
    stribeck_velocity: ArrayLike = DEFAULT_STRIBECK_VELOCITY,
    armature: ArrayLike | None = None,
    name: str | None = None,
) -> PerturbedModel:
    r"""A copy of ``robot`` with a payload, other damping and link inertias, dry friction and armature.

    In this order: ``inertias`` replace the bodies' inertial parameters, ``mass_scale`` scales them,
    the payload is added to the last body; the damping is :math:`f_i D_{0,i} + d_i` (``friction_scale``
    f, ``damping`` d), the armature the nominal's plus ``armature``.

    Args:
        robot: The nominal arm (not modified).
        payload: Point mass added to the last joint's body, kg (>= 0).
        payload_frame: Frame where the payload sits (it must move with the last joint);
            default ``robot.end_effector_frame()`` (the tool or tip frame).
        payload_offset: Offset ``(3,)`` of the payload in that frame, m; default zero.
        friction_scale: Factor on the URDF damping :math:`D_0`, scalar or ``(nv,)`` (>= 0).
        damping: Viscous joint damping added to the (scaled) URDF damping, N m s/rad (N s/m), scalar or
            ``(nv,)`` (>= 0). Default: none added.
        inertias: One ``pin.Inertia`` per joint body (``robot.model.inertias[1:]``, ``(njoints - 1,)``), replacing
            the URDF's mass, CoM and rotational inertia of each link. Default: the URDF's.
        mass_scale: Factor on each link's mass and rotational inertia (uniform density
            change, centre of mass kept), scalar or ``(nv,)`` (one per joint body, > 0).
        coulomb: Coulomb friction :math:`F_c` per joint, N m (N), scalar or ``(nv,)`` (>= 0); written to
            ``pin.Model.friction``. None (default): no dry friction, unless ``stribeck`` is given.
        stribeck: Static (breakaway) friction :math:`F_s \ge F_c`, scalar or ``(nv,)``; default ``coulomb``
            (no Stribeck bump). Given alone, ``coulomb`` is 0.
        stribeck_velocity: Stribeck velocity :math:`v_s`, rad/s (m/s), scalar or ``(nv,)`` (> 0).
        armature: Reflected rotor inertia per joint, kg m^2 (kg), scalar or ``(nv,)`` (>= 0), added to the
            nominal's ``pin.Model.armature`` (a URDF's is 0) and so to the diagonal of :math:`M(q)`.
            Default: none added.
        name: Name of the new model; default ``"<name> (perturbed)"``.

    Returns:
        A new :class:`PerturbedModel` on a copied ``pin.Model``; its ``joint_friction`` is the
        :class:`~pbsmc_robot.simulation.friction.JointFriction` of ``coulomb``/``stribeck`` (None if neither).

    Raises:
        ParameterError: Negative payload, scales, damping, friction or armature, ``stribeck < coulomb``, a
            Stribeck velocity that is not positive, unknown or unsuitable frame, an inertia that is not a
            ``pin.Inertia`` of non-negative mass.
        DimensionError: Vectors not ``(nv,)``, offset not ``(3,)``, not one inertia per joint body.
    """
    model = pin.Model(robot.model)
    n_bodies = model.njoints - 1
    payload = float(payload)
    if not (payload >= 0.0 and np.isfinite(payload)):
        raise ParameterError(f"payload must be a finite mass >= 0 kg, got {payload!r}")
    friction = _scale(friction_scale, "friction_scale", robot.nv, allow_zero=True)
    added_damping = np.zeros(robot.nv) if damping is None else _scale(damping, "damping", robot.nv, allow_zero=True)
    masses = _scale(mass_scale, "mass_scale", n_bodies, allow_zero=False)
    if inertias is not None:
        _replace_inertias(model, inertias)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        s = float(masses[jid - 1])
        model.inertias[jid] = pin.Inertia(inertia.mass * s, inertia.lever.copy(), inertia.inertia * s)
    model.damping = np.asarray(model.damping, dtype=float) * friction + added_damping
    dry = _dry_friction(coulomb, stribeck, stribeck_velocity, robot.nv)
    if dry is not None:
        model.friction = dry.coulomb.copy()
    if armature is not None:
        model.armature = np.asarray(model.armature, dtype=float) + _scale(armature, "armature", robot.nv, True)
    if payload > 0.0:
        frame_name = robot.end_effector_frame() if payload_frame is None else payload_frame
        if not model.existFrame(frame_name):
            raise ParameterError(f"unknown payload frame {frame_name!r}")
        frame = model.frames[model.getFrameId(frame_name)]
        last = model.njoints - 1
        if frame.parentJoint != last:
            raise ParameterError(
                f"payload frame {frame_name!r} is attached to joint {model.names[frame.parentJoint]!r}, "
                f"not to the last joint {model.names[last]!r}"
            )
        offset = np.zeros(3) if payload_offset is None else np.asarray(payload_offset, dtype=float)
        if offset.shape != (3,):
            raise DimensionError("payload_offset", (3,), offset.shape)
        position = frame.placement.act(offset)
        model.inertias[last] = model.inertias[last] + pin.Inertia(payload, position, np.zeros((3, 3)))
    label = name if name is not None else f"{robot.name} (perturbed)"
    perturbed = PerturbedModel(model, name=label)
    perturbed.joint_friction = dry
    return perturbed


def _replace_inertias(model: pin.Model, inertias: Sequence[pin.Inertia]) -> None:
    """Write one inertia per joint body into ``model`` (checked: count, type, mass >= 0)."""
    bodies = list(inertias)
    if len(bodies) != model.njoints - 1:
        raise DimensionError("inertias", (model.njoints - 1,), (len(bodies),))
    for jid, inertia in enumerate(bodies, start=1):
        if not isinstance(inertia, pin.Inertia):
            raise ParameterError(f"inertias[{jid - 1}] must be a pin.Inertia, got {type(inertia).__name__}")
        if not (inertia.mass >= 0.0 and np.all(np.isfinite(inertia.toDynamicParameters()))):
            raise ParameterError(f"inertias[{jid - 1}] must have a finite mass >= 0, got {inertia.mass!r}")
        model.inertias[jid] = pin.Inertia(inertia)


def _dry_friction(
    coulomb: ArrayLike | None,
    stribeck: ArrayLike | None,
    velocity: ArrayLike,
    nv: int,
) -> JointFriction | None:
    """The :class:`JointFriction` of perturbed_model's arguments, validated; None without dry friction."""
    if coulomb is None and stribeck is None:
        return None
    fc = np.zeros(nv) if coulomb is None else _scale(coulomb, "coulomb", nv, allow_zero=True)
    fs = fc.copy() if stribeck is None else _scale(stribeck, "stribeck", nv, allow_zero=True)
    if np.any(fs < fc):
        raise ParameterError(
            f"stribeck (the static, breakaway friction) must be >= coulomb on every joint, got stribeck "
            f"{fs.tolist()} and coulomb {fc.tolist()}"
        )
    vs = _scale(velocity, "stribeck_velocity", nv, allow_zero=False)
    return JointFriction(fc, fs, vs)


def _scale(value: ArrayLike, name: str, size: int, allow_zero: bool) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise DimensionError(name, (size,), arr.shape)
    ok = arr >= 0.0 if allow_zero else arr > 0.0
    if not (np.all(ok) and np.all(np.isfinite(arr))):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be finite and {bound}, got {arr.tolist()}")
    return arr
