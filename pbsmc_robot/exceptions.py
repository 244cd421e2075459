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
