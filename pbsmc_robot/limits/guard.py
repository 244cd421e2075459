r"""Input guards: what a controller does with a finite but implausible measurement.

A real arm's loop sometimes hands the controller a sample that is finite and wrong: an
encoder glitch that reads as a +100 rad/s velocity, a configuration well past a joint's
hard stop. The law would turn it into a torque (6e3 N m on a Panda for that velocity
spike). An :class:`InputGuard` bounds the measured state:

* velocity: :math:`|v_i| \le` ``velocity_factor`` times the URDF velocity limit of joint i
  (default 2: no real joint moves at twice its rated speed), or ``velocity_bound``;
* position: :math:`q_i` within the URDF range widened by ``position_margin`` on each side
  (default 0.1 rad or m: past the hard stops of any arm), for joints with a range
  (continuous joints and joints without finite limits have none).

Policy ``"raise"`` (the default) fails the step with
:class:`~pbsmc_robot.exceptions.ImplausibleInputError`, leaving the controller exactly as it
was before the call (so the caller holds its last torque, or its loop stops safely:
:class:`~pbsmc_robot.loop.ControlLoop`). A torque computed from such a sample is not the
law's torque, and the library never returns a silently different law. ``"warn"`` computes
the torque anyway, warns once per controller and counts each step in the controller's
``implausible_inputs``; ``"off"`` skips the tests. The tests run inside the compiled step
(docs/deployment.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pbsmc_robot.exceptions import ImplausibleInputError, ParameterError
from pbsmc_robot.model import RobotModel

GUARD_POLICIES = ("raise", "warn", "off")
"""What a broken bound does: fail the step, warn and count, or nothing."""

DEFAULT_VELOCITY_FACTOR = 2.0
"""Default velocity bound as a multiple of the URDF velocity limit."""
DEFAULT_POSITION_MARGIN = 0.1
"""Default margin beyond the URDF joint range, rad (m for prismatic joints)."""


@dataclass(frozen=True)
class GuardBounds:
    """The bounds an :class:`InputGuard` resolves on one arm (what the kernel receives).

    Attributes:
        velocity_max: ``(nv,)`` velocity bound per joint, rad/s or m/s (inf: none).
        position_lower: ``(nv,)`` lowest plausible coordinate per joint (-inf: none).
        position_upper: ``(nv,)`` highest plausible coordinate per joint (inf: none).
        position_index: ``(nv,)`` index in q of each joint's coordinate, -1 without a range.
    """

    velocity_max: np.ndarray
    position_lower: np.ndarray
    position_upper: np.ndarray
    position_index: np.ndarray

    @property
    def checks_velocity(self) -> bool:
        """Whether any joint has a finite velocity bound."""
        return bool(np.any(np.isfinite(self.velocity_max)))

    @property
    def checks_position(self) -> bool:
        """Whether any joint has a range."""
        return bool(np.any(self.position_index >= 0))

    def violation(self, q: np.ndarray, v: np.ndarray, joint_names: list[str]) -> ImplausibleInputError | None:
        """The error for a state ``(q (nq,), v (nv,))`` that breaks a bound (the velocity first), or None."""
        bad = np.flatnonzero(np.abs(v) > self.velocity_max)
        if bad.size:
            return ImplausibleInputError(
                "v", [joint_names[i] for i in bad], [float(v[i]) for i in bad],
                [float(self.velocity_max[i]) for i in bad],
            )  # fmt: skip
        index = self.position_index
        coordinate = np.where(index >= 0, q[np.maximum(index, 0)], 0.0)
        low, high = self.position_lower, self.position_upper
        bad = np.flatnonzero((index >= 0) & ((coordinate < low) | (coordinate > high)))
        if bad.size:
            return ImplausibleInputError(
                "q", [joint_names[i] for i in bad], [float(coordinate[i]) for i in bad],
                [float(low[i] if coordinate[i] < low[i] else high[i]) for i in bad],
            )  # fmt: skip
        return None


@dataclass(frozen=True)
class InputGuard:
    """Bounds on the measured state and what breaking one does (module docstring).

    Args:
        policy: ``"raise"`` (default), ``"warn"`` or ``"off"`` (:data:`GUARD_POLICIES`).
        velocity_factor: Bound as a multiple of each joint's URDF velocity limit (joints
            without a positive finite limit are not bounded). Default 2.
        velocity_bound: An explicit bound instead, rad/s (scalar or ``(nv,)``; inf: none).
        position_margin: Margin beyond the URDF range, rad or m (inf: no position test). Default 0.1.
    """

    policy: str = "raise"
    velocity_factor: float = DEFAULT_VELOCITY_FACTOR
    velocity_bound: float | np.ndarray | None = None
    position_margin: float = DEFAULT_POSITION_MARGIN

    def __post_init__(self) -> None:
        if self.policy not in GUARD_POLICIES:
            raise ParameterError(f"guard policy must be one of {GUARD_POLICIES}, got {self.policy!r}")
        if not (float(self.velocity_factor) > 0.0):
            raise ParameterError(f"velocity_factor must be positive, got {self.velocity_factor!r}")
        if not (float(self.position_margin) >= 0.0):
            raise ParameterError(f"position_margin must be >= 0 (rad or m), got {self.position_margin!r}")

    def bounds(self, robot: RobotModel) -> GuardBounds:
        """The bounds on ``robot`` (from its URDF limits, or ``velocity_bound``)."""
        nv = robot.nv
        model = robot.model
        if self.velocity_bound is not None:
            vmax = positive_vector(self.velocity_bound, "velocity_bound", nv, "rad/s")
        else:
            rated = np.array(model.velocityLimit, dtype=float)
            sane = np.isfinite(rated) & (rated > 0.0) & (rated < 1e6)
            vmax = np.where(sane, float(self.velocity_factor) * np.where(sane, rated, 0.0), np.inf)
        lower = np.full(nv, -np.inf)
        upper = np.full(nv, np.inf)
        index = np.full(nv, -1, dtype=np.int64)
        margin = float(self.position_margin)
        if np.isfinite(margin):
            for jid in range(1, model.njoints):
                joint = model.joints[jid]
                if joint.nq != 1:
                    continue  # continuous joints (cos, sin) have no range
                iq, iv = joint.idx_q, joint.idx_v
                low, up = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
                if np.isfinite(low) and np.isfinite(up) and low < up and up - low <= 1e6:
                    lower[iv], upper[iv], index[iv] = low - margin, up + margin, iq
        return GuardBounds(vmax, lower, upper, index)

    def __repr__(self) -> str:
        bound = (
            f"velocity_bound={self.velocity_bound!r}"
            if self.velocity_bound is not None
            else (f"velocity_factor={self.velocity_factor:g}")
        )
        return f"InputGuard(policy={self.policy!r}, {bound}, position_margin={self.position_margin:g})"


def as_input_guard(guard: InputGuard | str | None) -> InputGuard:
    """An :class:`InputGuard` from a guard, a policy name, or None (the default guard)."""
    if guard is None:
        return InputGuard()
    if isinstance(guard, str):
        return InputGuard(policy=guard)
    if not isinstance(guard, InputGuard):
        raise ParameterError(f"guard must be an InputGuard, a policy name or None, got {type(guard).__name__}")
    return guard


def positive_vector(value: ArrayLike, name: str, nv: int, unit: str) -> np.ndarray:
    """A positive ``(nv,)`` vector (in ``unit``; inf entries allowed) from a scalar or ``(nv,)`` (ParameterError)."""
    arr = np.broadcast_to(np.asarray(value, dtype=float), (nv,)) if np.ndim(value) == 0 else np.asarray(value, float)
    if arr.shape != (nv,):
        raise ParameterError(f"{name} must be a scalar or shape ({nv},) in {unit}, got shape {arr.shape}")
    if not np.all(arr > 0.0) or np.any(np.isnan(arr)):
        raise ParameterError(f"{name} must be positive ({unit}; inf for no limit), got {arr.tolist()}")
    return np.array(arr, dtype=float)
