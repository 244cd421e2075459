r"""Model error: a plant that differs from the controller's model.

:func:`perturbed_model` copies a :class:`~pbsmc_robot.model.RobotModel`'s ``pin.Model``
and changes what is uncertain on a real arm: a payload on the last link, the joint
friction (URDF damping :math:`D_0`), the link masses. The controller keeps its nominal
model; the simulator integrates the perturbed one
(``simulate(robot, controller, ..., plant=perturbed_model(robot, payload=1.0))``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel


def perturbed_model(
    robot: RobotModel,
    *,
    payload: float = 0.0,
    payload_frame: str | None = None,
    payload_offset: np.ndarray | None = None,
    friction_scale: float | np.ndarray = 1.0,
    mass_scale: float | np.ndarray = 1.0,
    name: str | None = None,
) -> RobotModel:
    r"""A copy of ``robot`` with a payload, scaled friction and scaled link masses.

    Args:
        robot: The nominal arm (not modified).
        payload: Point mass added to the last joint's body, kg (>= 0).
        payload_frame: Frame where the payload sits (it must move with the last joint);
            default ``robot.end_effector_frame()`` (the tool or tip frame).
        payload_offset: Offset ``(3,)`` of the payload in that frame, m; default zero.
        friction_scale: Factor on the URDF damping :math:`D_0`, scalar or ``(nv,)`` (>= 0).
        mass_scale: Factor on each link's mass and rotational inertia (uniform density
            change, centre of mass kept), scalar or ``(nv,)`` (one per joint body, > 0).
        name: Name of the new model; default ``"<name> (perturbed)"``.

    Returns:
        A new :class:`~pbsmc_robot.model.RobotModel` on a copied ``pin.Model``.

    Raises:
        ParameterError: Negative payload or scales, unknown or unsuitable frame.
        DimensionError: Scale vectors not ``(nv,)``, offset not ``(3,)``.
    """
    model = pin.Model(robot.model)
    n_bodies = model.njoints - 1
    payload = float(payload)
    if not (payload >= 0.0 and np.isfinite(payload)):
        raise ParameterError(f"payload must be a finite mass >= 0 kg, got {payload!r}")
    friction = _scale(friction_scale, "friction_scale", robot.nv, allow_zero=True)
    masses = _scale(mass_scale, "mass_scale", n_bodies, allow_zero=False)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        s = float(masses[jid - 1])
        model.inertias[jid] = pin.Inertia(inertia.mass * s, inertia.lever.copy(), inertia.inertia * s)
    model.damping = np.asarray(model.damping, dtype=float) * friction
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
    return RobotModel(model, name=label)


def _scale(value: float | np.ndarray, name: str, size: int, allow_zero: bool) -> np.ndarray:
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
