"""Exception and warning hierarchy of pbsmc_robot.

Every error the library raises on purpose derives from :class:`PbsmcError`; each
subclass also inherits the built-in exception it means, so ``except ValueError``
keeps working for callers that do not know this library.
"""

from __future__ import annotations

from typing import Any


class PbsmcError(Exception):
    """Base class of every error raised by pbsmc_robot."""


class DimensionError(PbsmcError, ValueError):
    """An array has the wrong shape.

    Attributes:
        name: Name of the offending argument.
        expected: Expected shape.
        actual: Shape that was received.
    """

    def __init__(self, name: str, expected: Any, actual: Any, detail: str = "") -> None:
        self.name = name
        self.expected = expected
        self.actual = actual
        message = f"{name} must have shape {expected}, got {actual}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class NonFiniteError(PbsmcError, ValueError):
    """An input holds NaN or infinite entries.

    Attributes:
        name: Name of the offending argument.
        indices: Indices of the non-finite entries.
    """

    def __init__(self, name: str, indices: Any) -> None:
        self.name = name
        self.indices = indices
        super().__init__(f"{name} must be finite, got NaN or inf at indices {[int(i) for i in indices]}")


class ModelError(PbsmcError, ValueError):
    """A robot description cannot be loaded (missing file, parse failure, bad joint name)."""


class UnsupportedModelError(ModelError):
    """The model is not a fully-actuated arm of 1-DoF joints (free-flyer, spherical, mimic...)."""


class MimicJointError(UnsupportedModelError):
    """Joints that follow another joint (URDF ``<mimic>``) would stay active: the arm is not fully actuated.

    Attributes:
        robot: Name of the arm.
        joints: Every such joint, mapped to the joint it follows, in model order.
        gripper: The joints ``lock_grippers=True`` locks, in model order; empty when a mimic
            pair is part of the arm chain (then the loader cannot lock it for you).
        arm_joints: For a mimic pair inside the arm chain, the arm joints that move with it
            (empty otherwise).
    """

    def __init__(
        self,
        message: str,
        robot: str,
        joints: dict[str, str],
        gripper: tuple[str, ...] = (),
        arm_joints: tuple[str, ...] = (),
    ) -> None:
        self.robot = robot
        self.joints = dict(joints)
        self.gripper = tuple(gripper)
        self.arm_joints = tuple(arm_joints)
        super().__init__(message)


class SingularInertiaError(PbsmcError, ValueError):
    """The joint-space inertia matrix M(q) is singular or not positive definite.

    Attributes:
        min_pivot: Smallest pivot of the U D U^T factorization of M (kg m^2 or kg).
    """

    def __init__(self, message: str, min_pivot: float) -> None:
        self.min_pivot = min_pivot
        super().__init__(message)


class ParameterError(PbsmcError, ValueError):
    """A controller, potential, surface or trajectory parameter is outside its admissible set."""


class SurfaceError(PbsmcError, ValueError):
    """A sliding surface violates the paper's conditions where it is evaluated."""


class PbsmcWarning(UserWarning):
    """Base class of the warnings emitted by pbsmc_robot."""


class LambdaNotPositiveWarning(PbsmcWarning):
    """Lambda~ (``def:Lambda_tilde``) is not positive definite at an evaluated state."""


class TrajectoryError(PbsmcError, ValueError):
    """A task cannot be turned into a feasible joint trajectory (workspace, limits, singularity)."""


class ImplausibleInputError(PbsmcError, ValueError):
    """A measured state is finite but implausible: a velocity beyond its bound, or q past a joint limit.

    Raised by a controller whose :class:`~pbsmc_robot.limits.guard.InputGuard` policy is ``"raise"``
    (the controller is left as it was before the call).

    Attributes:
        name: ``"v"`` or ``"q"``.
        joints: Names of the offending joints.
        values: Their measured values (rad/s or rad; m/s or m for prismatic joints).
        bounds: The bound each one broke (the velocity bound, or the limit plus the margin).
    """

    def __init__(self, name: str, joints: list[str], values: list[float], bounds: list[float]) -> None:
        self.name = name
        self.joints = joints
        self.values = values
        self.bounds = bounds
        what = "velocity beyond its bound" if name == "v" else "position past its joint limit and margin"
        parts = [f"{j} {v:.6g} (bound {b:.6g})" for j, v, b in zip(joints, values, bounds, strict=True)]
        super().__init__(f"implausible {name}: {what} at {', '.join(parts)}")


class ImplausibleInputWarning(PbsmcWarning):
    """A measured state broke an :class:`~pbsmc_robot.limits.guard.InputGuard` bound under the ``"warn"`` policy."""


class ClockWarning(PbsmcWarning):
    """A control call came outside the band of intervals in which the implicit law advances its estimate."""
