r"""The region of configurations over which :math:`\tilde\Lambda` must stay positive.

A :class:`JointRegion` is a box in tangent coordinates around the neutral configuration,
:math:`q = q_0 \oplus \delta q` with :math:`\delta q \in [\ell, u]` (``pin.integrate``): the
joint angle of a revolute or continuous joint, the displacement of a prismatic one. By
default it is the URDF's joint range (:meth:`RobotModel.tangent_bounds`, continuous joints
over a full turn). Two reductions are exact and are made before anything is sampled:

* **One turn is enough.** :math:`M(q)` is :math:`2\pi`-periodic in every revolute angle, so
  a revolute range wider than :math:`2\pi` (the UR5's :math:`\pm 2\pi`) is cut to one turn
  about its middle.
* **Joints that do not move M(q).** A joint whose parent is the base moves its whole subtree
  rigidly, and the kinetic energy is invariant under that motion, so :math:`M` does not
  depend on it (the first axis of every serial arm). A last joint whose body is symmetric
  about the joint axis (spatial inertia invariant under the joint motion) does not move
  :math:`M` either: the body's inertia transformed by the joint is a trigonometric polynomial
  of degree 2 in the angle, so equality at five angles proves it. Both are *structural*.
  Other joints are scanned *numerically* (M unchanged when only that joint moves, at random
  configurations); they are not sampled, but the certificate
  (:mod:`pbsmc_robot.feasibility.certificate`) keeps them, since a scan proves nothing.

The joints left are the sampled ones; :meth:`JointRegion.tangent` fills the others with
the middle of their range (any value gives the same :math:`M`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.model import RobotModel

REVOLUTE = "revolute"
CONTINUOUS = "continuous"
PRISMATIC = "prismatic"
OTHER = "other"

_KINDS = {
    "JointModelRX": REVOLUTE,
    "JointModelRY": REVOLUTE,
    "JointModelRZ": REVOLUTE,
    "JointModelRevoluteUnaligned": REVOLUTE,
    "JointModelRUBX": CONTINUOUS,
    "JointModelRUBY": CONTINUOUS,
    "JointModelRUBZ": CONTINUOUS,
    "JointModelRevoluteUnboundedUnaligned": CONTINUOUS,
    "JointModelPX": PRISMATIC,
    "JointModelPY": PRISMATIC,
    "JointModelPZ": PRISMATIC,
    "JointModelPrismaticUnaligned": PRISMATIC,
}

BASE_JOINT_REASON = "its parent is the base: it moves its whole subtree rigidly"
"""The :attr:`InactiveJoint.reason` of a joint whose parent is the base (structural)."""

AXISYMMETRIC_REASON = "last joint, its body's inertia is symmetric about the joint axis"
"""The :attr:`InactiveJoint.reason` of a last joint whose body is symmetric about its axis (structural)."""

_NUMERICAL_TRIALS = 16
_NUMERICAL_RTOL = 1e-10
_INERTIA_RTOL = 1e-12


def joint_kinds(robot: RobotModel) -> list[str]:
    """Kind of each actuated joint in velocity order: revolute, continuous, prismatic or other."""
    kinds = [OTHER] * robot.nv
    for jid in range(1, robot.model.njoints):
        joint = robot.model.joints[jid]
        kinds[joint.idx_v] = _KINDS.get(joint.shortname(), OTHER)
    return kinds


@dataclass(frozen=True)
class InactiveJoint:
    """A joint that does not affect :math:`M(q)` and is therefore not sampled.

    Attributes:
        index: Velocity index of the joint.
        name: Joint name.
        structural: True when proven from the model's structure, False for a numerical scan.
        reason: Why, in words.
    """

    index: int
    name: str
    structural: bool
    reason: str


@dataclass(frozen=True)
class JointRegion:
    r"""A box of configurations :math:`q = q_0 \oplus \delta q`, :math:`\ell \le \delta q \le u`.

    Attributes:
        lower: :math:`\ell`, shape ``(nv,)``, rad or m, tangent coordinates around ``neutral``.
        upper: :math:`u`, shape ``(nv,)``.
        neutral: :math:`q_0`, shape ``(nq,)``.
        sampled: Velocity indices of the joints that are sampled (they move M).
        inactive: Joints that do not move M, with the reason.
        folded: Velocity indices of revolute joints whose range was cut to one turn.
        kinds: Kind of each joint (``revolute``, ``continuous``, ``prismatic``, ``other``).
        joint_names: Names of the joints, velocity order.
    """

    lower: np.ndarray
    upper: np.ndarray
    neutral: np.ndarray
    sampled: tuple[int, ...]
    inactive: tuple[InactiveJoint, ...]
    folded: tuple[int, ...]
    kinds: tuple[str, ...]
    joint_names: tuple[str, ...]

    @property
    def dim(self) -> int:
        """Number of sampled joints."""
        return len(self.sampled)

    @property
    def middle(self) -> np.ndarray:
        """Middle of the box, shape ``(nv,)``."""
        return 0.5 * (self.lower + self.upper)

    @property
    def structural_inactive(self) -> tuple[int, ...]:
        """Velocity indices of the joints proven (not just found) not to move M."""
        return tuple(j.index for j in self.inactive if j.structural)

    @cached_property
    def _unit_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(sampled indices, their lower bounds, their spans, the middle of the box)``, built once.

        The gain search's local minimisers map ~10^5 unit-cube points per search through
        :meth:`tangent_from_unit`; the set-up is the region's, not each call's.
        """
        idx = np.array(self.sampled, dtype=int)
        lo = self.lower[idx]
        return idx, lo, self.upper[idx] - lo, self.middle

    def tangent(self, x: np.ndarray) -> np.ndarray:
        r"""Tangent vectors :math:`\delta q` ``(..., nv)`` from sampled coordinates ``(..., dim)``.

        Joints that are not sampled sit at the middle of their range.
        """
        idx, _, _, middle = self._unit_map
        x = np.asarray(x, dtype=float)
        out = np.broadcast_to(middle, x.shape[:-1] + (self.lower.size,)).copy()
        out[..., idx] = x
        return out

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Sampled coordinates ``(..., dim)`` from points of the unit cube ``(..., dim)``."""
        _, lo, span, _ = self._unit_map
        return lo + np.asarray(u, dtype=float) * span

    def tangent_from_unit(self, u: np.ndarray) -> np.ndarray:
        """``tangent(from_unit(u))``, bit for bit, in one step: tangent vectors ``(..., nv)`` from unit-cube points."""
        idx, lo, span, middle = self._unit_map
        u = np.asarray(u, dtype=float)
        out = np.broadcast_to(middle, u.shape[:-1] + (self.lower.size,)).copy()
        out[..., idx] = lo + u * span
        return out

    def to_unit(self, dq: np.ndarray) -> np.ndarray:
        """Unit-cube coordinates ``(..., dim)`` of tangent vectors ``(..., nv)`` (inverse of the above)."""
        idx = list(self.sampled)
        lo, hi = self.lower[idx], self.upper[idx]
        return (np.asarray(dq, dtype=float)[..., idx] - lo) / (hi - lo)

    def configuration(self, robot: RobotModel, dq: np.ndarray) -> np.ndarray:
        r"""Configuration :math:`q_0 \oplus \delta q`, shape ``(nq,)`` (``pin.integrate``)."""
        return pin.integrate(robot.model, self.neutral, np.asarray(dq, dtype=float))

    def describe(self) -> str:
        """One line per special joint: which are not sampled and why, which were folded."""
        lines = []
        for joint in self.inactive:
            how = "structural" if joint.structural else "numerical"
            lines.append(f"not sampled: {joint.name} ({how}: {joint.reason})")
        for j in self.folded:
            lines.append(f"folded to one turn: {self.joint_names[j]} (M is 2 pi-periodic in a revolute angle)")
        return "\n".join(lines)


def joint_region(
    robot: RobotModel,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    detect_inactive: bool = True,
    seed: int = 0,
) -> JointRegion:
    """Build the region of a check: the joint box, folded, with its inactive joints found.

    Args:
        robot: The arm.
        bounds: ``(lower, upper)`` tangent coordinates around ``robot.neutral()``, shapes
            ``(nv,)``, rad or m; default the URDF limits (:meth:`RobotModel.tangent_bounds`).
            A joint with ``lower == upper`` is held fixed.
        detect_inactive: Look for joints that do not move M(q) (module docstring).
        seed: Seed of the random configurations of the numerical scan.

    Raises:
        DimensionError: ``bounds`` of the wrong shape.
        NonFiniteError: Non-finite bounds.
        ParameterError: ``lower > upper`` somewhere.
    """
    n = robot.nv
    if bounds is None:
        lower, upper = robot.tangent_bounds()
    else:
        if len(bounds) != 2:
            raise ParameterError(f"region must be (lower, upper), got {len(bounds)} items")
        lower, upper = (np.array(b, dtype=float).reshape(-1) if np.ndim(b) else np.full(n, float(b)) for b in bounds)
        for name, arr in (("region lower", lower), ("region upper", upper)):
            if arr.shape != (n,):
                raise DimensionError(name, (n,), arr.shape)
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr)))
        if np.any(lower > upper):
            bad = np.flatnonzero(lower > upper).tolist()
            raise ParameterError(f"region lower > upper for joints {bad}: {lower[bad]} > {upper[bad]}")
    lower, upper = lower.copy(), upper.copy()
    kinds = joint_kinds(robot)
    folded = []
    for j, kind in enumerate(kinds):
        if kind in (REVOLUTE, CONTINUOUS) and upper[j] - lower[j] > 2 * np.pi:
            mid = 0.5 * (lower[j] + upper[j])
            lower[j], upper[j] = mid - np.pi, mid + np.pi
            folded.append(j)
    names = robot.joint_names
    inactive = _inactive_joints(robot, lower, upper, kinds, seed) if detect_inactive else []
    skip = {j.index for j in inactive}
    sampled = tuple(j for j in range(n) if j not in skip and upper[j] > lower[j])
    for arr in (lower, upper):
        arr.setflags(write=False)
    neutral = robot.neutral()
    neutral.setflags(write=False)
    return JointRegion(
        lower=lower,
        upper=upper,
        neutral=neutral,
        sampled=sampled,
        inactive=tuple(inactive),
        folded=tuple(folded),
        kinds=tuple(kinds),
        joint_names=tuple(names),
    )


def _inactive_joints(
    robot: RobotModel, lower: np.ndarray, upper: np.ndarray, kinds: list[str], seed: int
) -> list[InactiveJoint]:
    model = robot.model
    found: list[InactiveJoint] = []
    has_child = {int(model.parents[jid]) for jid in range(1, model.njoints)}
    for jid in range(1, model.njoints):
        j = model.joints[jid].idx_v
        name = str(model.names[jid])
        if kinds[j] == OTHER:
            continue
        if model.parents[jid] == 0:
            found.append(InactiveJoint(j, name, True, BASE_JOINT_REASON))
        elif jid not in has_child and _body_invariant(robot, jid, kinds[j]):
            found.append(InactiveJoint(j, name, True, AXISYMMETRIC_REASON))
    known = {f.index for f in found}
    rng = np.random.default_rng(seed)
    neutral = robot.neutral()
    for jid in range(1, model.njoints):
        j = model.joints[jid].idx_v
        if j in known or upper[j] <= lower[j]:
            continue
        largest = 0.0
        for _ in range(_NUMERICAL_TRIALS):
            dq = rng.uniform(lower, upper)
            M = robot.inertia(pin.integrate(model, neutral, dq))
            dq[j] = rng.uniform(lower[j], upper[j])
            M_moved = robot.inertia(pin.integrate(model, neutral, dq))
            largest = max(largest, float(np.abs(M_moved - M).max() / np.abs(M).max()))
            if largest > _NUMERICAL_RTOL:
                break
        if largest <= _NUMERICAL_RTOL:
            found.append(
                InactiveJoint(
                    j,
                    str(model.names[jid]),
                    False,
                    f"M(q) changed by less than {_NUMERICAL_RTOL:g} (relative) when it moved, "
                    f"at {_NUMERICAL_TRIALS} random configurations",
                )
            )
    return sorted(found, key=lambda f: f.index)


def _body_invariant(robot: RobotModel, jid: int, kind: str) -> bool:
    """True if the body of joint ``jid`` has a spatial inertia invariant under the joint's motion."""
    if kind == PRISMATIC:
        return robot.model.inertias[jid].mass == 0.0
    model = robot.model
    data = model.createData()
    inertia = model.inertias[jid]
    reference = np.array(inertia.matrix())
    scale = max(float(np.abs(reference).max()), 1e-300)
    q = pin.neutral(model)
    joint = model.joints[jid]
    placement = model.jointPlacements[jid]
    # Five distinct angles: the transformed inertia is a trigonometric polynomial of degree 2.
    for angle in (0.4, 1.3, 2.2, 3.6, 5.1):
        dq = np.zeros(model.nv)
        dq[joint.idx_v] = angle
        pin.forwardKinematics(model, data, pin.integrate(model, q, dq))
        motion = placement.inverse() * data.liMi[jid]
        moved = np.array(inertia.se3Action(motion).matrix())
        if np.abs(moved - reference).max() > _INERTIA_RTOL * scale:
            return False
    return True
