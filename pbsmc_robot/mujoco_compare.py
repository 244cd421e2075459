"""MuJoCo's mass matrix and bias forces against Pinocchio's: the records and the comparison behind ``compare_dynamics``.

:func:`_compare` evaluates both engines at given states and keeps the worst entries
(:class:`Discrepancy`, :class:`DynamicsComparison`); on failure :func:`_causes` looks for the
body (mass, centre of mass, inertia) or joint (axis, anchor) that differs. The callers,
:func:`~pbsmc_robot.mujoco_model.build_mujoco_model` (its spot check) and
:func:`~pbsmc_robot.mujoco_model.compare_dynamics`, pass the ``mujoco`` module in, so this
module imports neither it nor :mod:`pbsmc_robot.mujoco_model` (whose names these are too).

Units: kg m^2 (or kg) for M, N m (or N) for the bias forces, m for positions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from pbsmc_robot.mujoco_model import MujocoModel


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


def _compare(
    mujoco: Any, built: MujocoModel, states: list[tuple[np.ndarray, np.ndarray]], tolerance: float, seed: int
) -> DynamicsComparison:
    """Both engines at ``states`` ``[(q (nq,), v (nv,)), ...]``: the worst entries, past ``tolerance`` the causes."""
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
    mismatches = _causes(mujoco, built, tolerance, data) if failed else ()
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


def _lumped_inertia(mujoco: Any, m: Any, d: Any, body: int) -> pin.Inertia:
    """MuJoCo's inertia of ``body`` with the bodies welded to it, in ``body``'s frame (after kinematics)."""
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


def _causes(mujoco: Any, built: MujocoModel, tolerance: float, data: Any) -> tuple[str, ...]:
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
        mine, theirs = _lumped_inertia(mujoco, m, data, body), model.inertias[jid]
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
