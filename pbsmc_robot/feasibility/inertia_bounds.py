r"""Rigorous bounds on the inertia matrix over a region, from the links' masses and lengths.

**Largest eigenvalue.** Twice the kinetic energy is
:math:`v^\top M(q) v = \sum_i m_i |\dot c_i|^2 + \omega_i^\top I_{c,i}\,\omega_i` (body i,
mass :math:`m_i`, centre of mass :math:`c_i`, rotational inertia :math:`I_{c,i}` about it).
A revolute joint j moves :math:`c_i` at speed at most :math:`d_{ij}|v_j|`, where
:math:`d_{ij}` bounds the distance from joint j's origin to :math:`c_i`: the sum of the joint
placements on the path from j to i, the prismatic strokes on it and :math:`|c_i|` in body i's
frame, whatever the angles. A prismatic joint moves it at :math:`|v_j|`. So
:math:`|\dot c_i| \le d_i^\top |v|` and :math:`|\omega_i| \le w_i^\top |v|` (:math:`w_{ij} = 1`
for the revolute ancestors), and

.. math::
    v^\top M v \le |v|^\top B |v|, \qquad
    B = \sum_i m_i d_i d_i^\top + \lambda_{\max}(I_{c,i})\, w_i w_i^\top \ge 0
    \quad\Longrightarrow\quad \lambda_{\max}(M(q)) \le \lambda_{\max}(B)\ \ \forall q .

**Derivatives.** Only the bodies of joint j's subtree depend on :math:`q_j`; their share
:math:`M_j(q)` of M lies between 0 and :math:`\lambda_j I`, :math:`\lambda_j = \lambda_{\max}(B_j)`
(:math:`B_j` the sum above over the subtree). Expressed in the frame before joint j the
subtree's kinetic energy depends on :math:`q_j` through one spatial transform, linear in
:math:`(\cos q_j, \sin q_j)` (revolute) or in :math:`q_j` (prismatic), so every entry of
:math:`M_j` is a trigonometric polynomial of degree 2 in :math:`q_j`, or a polynomial of
degree 2. Bernstein's inequality (:math:`|p'| \le n \max|p - c|`) applied to
:math:`u^\top (M_j - \tfrac{\lambda_j}{2} I) w` gives
:math:`\|\partial M / \partial q_j\|_2 \le \lambda_j` for a revolute joint; Markov's
(:math:`|p'| \le 2n^2 \max|p - c| / \mathrm{width}`) gives :math:`4\lambda_j / \mathrm{width}_j`
for a prismatic one. These hold at every configuration of the region.

The computed eigenvalues are inflated by 1e-12 (relative) for rounding: for the planar arm
stretched out the bound is attained. Joints of other kinds (helical...) have no such bound:
:func:`inertia_bound` returns None.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbsmc_robot.feasibility.region import OTHER, PRISMATIC, JointRegion
from pbsmc_robot.model import RobotModel

_ROUNDING = 1e-12
"""Relative inflation of the computed eigenvalues, for floating-point rounding (the bound can be tight)."""


@dataclass(frozen=True)
class InertiaBound:
    r"""Bounds on :math:`M(q)` valid over a whole region.

    Attributes:
        lambda_max: Upper bound of :math:`\lambda_{\max}(M(q))`, kg m^2.
        derivative: Upper bounds of :math:`\|\partial M/\partial q_j\|_2` per joint, shape ``(nv,)``,
            kg m^2/rad or kg m (0 for joints proven not to move M).
        chain_matrix: :math:`B`, shape ``(nv, nv)``.
    """

    lambda_max: float
    derivative: np.ndarray
    chain_matrix: np.ndarray


def inertia_bound(robot: RobotModel, region: JointRegion) -> InertiaBound | None:
    """The bounds of the module docstring for ``robot`` over ``region``; None for unsupported joints."""
    if OTHER in region.kinds:
        return None
    model = robot.model
    n = robot.nv
    njoints = model.njoints
    ancestors = {}
    for jid in range(1, njoints):
        chain = []
        k = jid
        while k != 0:
            chain.append(k)
            k = int(model.parents[k])
        ancestors[jid] = chain[::-1]  # from the base to jid
    stroke = np.maximum(np.abs(region.lower), np.abs(region.upper))
    per_body = []
    for body in range(1, njoints):
        inertia = model.inertias[body]
        mass = float(inertia.mass)
        rot = float(np.linalg.eigvalsh(np.asarray(inertia.inertia))[-1]) if mass > 0 or np.any(inertia.inertia) else 0.0
        d = np.zeros(n)
        w = np.zeros(n)
        chain = ancestors[body]
        for pos, jid in enumerate(chain):
            j = model.joints[jid].idx_v
            if region.kinds[j] == PRISMATIC:
                d[j] = 1.0
                continue
            w[j] = 1.0
            length = float(np.linalg.norm(inertia.lever))
            for kid in chain[pos + 1 :]:
                length += float(np.linalg.norm(model.jointPlacements[kid].translation))
                k = model.joints[kid].idx_v
                if region.kinds[k] == PRISMATIC:
                    length += float(stroke[k])
            if region.kinds[j] == PRISMATIC:
                length = 1.0
            d[j] = length
        per_body.append((body, mass * np.outer(d, d) + max(rot, 0.0) * np.outer(w, w)))
    B = np.sum([term for _, term in per_body], axis=0)
    lambda_max = float(np.linalg.eigvalsh(B)[-1]) * (1.0 + _ROUNDING)
    derivative = np.zeros(n)
    proven = set(region.structural_inactive)
    for jid in range(1, njoints):
        j = model.joints[jid].idx_v
        if j in proven:
            continue
        sub = np.sum([term for body, term in per_body if jid in ancestors[body]], axis=0)
        lam = float(np.linalg.eigvalsh(sub)[-1]) * (1.0 + _ROUNDING)
        if region.kinds[j] == PRISMATIC:
            width = float(region.upper[j] - region.lower[j])
            derivative[j] = 4.0 * lam / width if width > 0 else 0.0
        else:
            derivative[j] = lam
    derivative.setflags(write=False)
    B.setflags(write=False)
    return InertiaBound(lambda_max=lambda_max, derivative=derivative, chain_matrix=B)
