r"""Dry joint friction of a simulated plant: Coulomb and Stribeck, integrated implicitly so that it sticks.

Per joint :math:`i` the friction torque is

.. math::
    \tau_{f,i}(v) = -\bigl(F_{c,i} + (F_{s,i} - F_{c,i})\,e^{-(v_i/v_{s,i})^2}\bigr)\operatorname{sign}(v_i) - b_i v_i

with Coulomb :math:`F_c`, static (breakaway) :math:`F_s \ge F_c`, Stribeck velocity :math:`v_s`
and viscous :math:`b` (the URDF damping :math:`D_0`, which the plant treats as before). The
dry part is set-valued at :math:`v_i = 0` (any torque in :math:`[-F_i, F_i]`): an explicit
:math:`-F\operatorname{sign}(v)` chatters around zero velocity and never holds the arm still.
The plant instead solves, each step, for the new velocity

.. math::
    v^+ = \arg\min_w \tfrac12 (w - v_{free})^\top A\,(w - v_{free}) + h \textstyle\sum_i F_i(v_k)\,|w_i| ,

where :math:`v_{free}` is the step's velocity without dry friction, :math:`A` the matrix the
step factors (:math:`M + hD_0` for the semi-implicit scheme) and :math:`F_i(v_k)` the dry
friction level at the step's starting velocity (the Stribeck bump explicit, its set-valued
sign implicit). The problem is strictly convex; its optimality condition is the implicit
step :math:`A(v^+ - v_{free}) \in -h\,F\,\partial|v^+|`, so a joint whose free torque stays below
:math:`F_i` ends the step at exactly zero velocity. :func:`dry_friction_step` solves it by
projected Gauss-Seidel (exact coordinate minimisations, soft thresholds) followed by an exact
solve on the sticking / sliding pattern it found.

:class:`JointFriction` holds the parameters. :func:`~pbsmc_robot.simulation.model_error.perturbed_model`
(``coulomb=``, ``stribeck=``, ``stribeck_velocity=``) returns a plant model that carries one
(:func:`joint_friction` reads it); the Coulomb levels are also written to the copy's
``pin.Model.friction`` (what MuJoCo's ``frictionloss`` is built from). A model without one, such
as an arm loaded from a URDF, has no dry friction in the plant: a URDF's ``<dynamics friction>``
is recorded, not applied, as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel

DEFAULT_STRIBECK_VELOCITY = 0.01
"""Stribeck velocity :math:`v_s` (rad/s or m/s) when none is given; irrelevant where :math:`F_s = F_c`."""

SWEEPS = 200
"""Largest number of projected Gauss-Seidel sweeps per step (1 suffices for one joint)."""

__all__ = ["DEFAULT_STRIBECK_VELOCITY", "JointFriction", "dry_friction_step", "joint_friction"]


@dataclass(frozen=True, eq=False)
class JointFriction:
    r"""Dry friction of each joint: Coulomb :math:`F_c`, static :math:`F_s \ge F_c`, Stribeck velocity :math:`v_s`.

    Attributes:
        coulomb: :math:`F_c` ``(nv,)``, N m (N for prismatic joints), >= 0.
        static: :math:`F_s` ``(nv,)``, the breakaway level, >= ``coulomb``.
        stribeck_velocity: :math:`v_s` ``(nv,)``, rad/s (m/s), > 0.

    The viscous part is the model's damping :math:`D_0`, not held here.

    Raises:
        ParameterError: Negative or non-finite levels, ``static < coulomb``, ``stribeck_velocity <= 0``.
        DimensionError: Arrays of different shapes or not 1-D.
    """

    coulomb: np.ndarray
    static: np.ndarray
    stribeck_velocity: np.ndarray

    def __post_init__(self) -> None:
        fc = _vector(self.coulomb, "coulomb")
        fs = _vector(self.static, "static", fc.shape[0])
        vs = _vector(self.stribeck_velocity, "stribeck_velocity", fc.shape[0])
        if not (np.all(np.isfinite(fc)) and np.all(fc >= 0.0)):
            raise ParameterError(f"the Coulomb friction must be finite and >= 0, got {fc.tolist()}")
        if not (np.all(np.isfinite(fs)) and np.all(fs >= fc)):
            raise ParameterError(
                f"the static (breakaway) friction must be finite and >= the Coulomb friction {fc.tolist()}, "
                f"got {fs.tolist()}"
            )
        if not (np.all(np.isfinite(vs)) and np.all(vs > 0.0)):
            raise ParameterError(f"the Stribeck velocity must be finite and > 0, got {vs.tolist()}")
        for name, arr in (("coulomb", fc), ("static", fs), ("stribeck_velocity", vs)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self.coulomb.shape[0])

    @property
    def active(self) -> bool:
        """Whether any joint has dry friction (a zero record leaves the plant's scheme untouched)."""
        return bool(np.any(self.static > 0.0))

    @property
    def has_stribeck(self) -> bool:
        r"""Whether any joint's breakaway exceeds its Coulomb level (:math:`F_s > F_c`)."""
        return bool(np.any(self.static > self.coulomb))

    def level(self, v: np.ndarray) -> np.ndarray:
        r""":math:`F_c + (F_s - F_c) e^{-(v/v_s)^2}` ``(nv,)`` at velocity ``v`` (the dry friction's magnitude)."""
        return self.coulomb + (self.static - self.coulomb) * np.exp(-((np.asarray(v) / self.stribeck_velocity) ** 2))

    def torque(self, v: np.ndarray) -> np.ndarray:
        r"""The dry friction torque :math:`-F(v)\operatorname{sign}(v)` ``(nv,)`` off zero velocity (0 at rest)."""
        return -self.level(v) * np.sign(v)

    def __repr__(self) -> str:
        return (f"JointFriction(coulomb={self.coulomb.tolist()}, static={self.static.tolist()}, "
                f"stribeck_velocity={self.stribeck_velocity.tolist()})")  # fmt: skip


def joint_friction(robot: RobotModel) -> JointFriction | None:
    """The :class:`JointFriction` a plant model carries (:func:`~.model_error.perturbed_model`), or None."""
    friction = getattr(robot, "joint_friction", None)
    return friction if isinstance(friction, JointFriction) else None


def dry_friction_step(
    v_free: np.ndarray, A: np.ndarray, threshold: np.ndarray, start: np.ndarray, tol: float = 1e-15
) -> np.ndarray:
    r"""The new velocity :math:`\arg\min_w \frac12 (w - v_{free})^\top A (w - v_{free}) + \sum_i c_i |w_i|`.

    Args:
        v_free: Velocity without dry friction ``(n,)``.
        A: Symmetric positive definite ``(n, n)`` (the step's inertia).
        threshold: :math:`c_i = h F_i \ge 0` ``(n,)`` (N m s).
        start: First guess ``(n,)`` (the step's starting velocity: warm start, exact zeros stay exact).
        tol: Sweeps stop once no coordinate moves by more than ``tol * (1 + max|v_free|)``.

    Returns:
        ``(n,)``: joints whose free torque stays inside the friction cone are exactly 0.
    """
    n = v_free.shape[0]
    if n == 1:
        return _soft(v_free, threshold / A[0, 0])
    a, vf, c, w = A.tolist(), v_free.tolist(), threshold.tolist(), start.tolist()
    limit = tol * (1.0 + max(abs(x) for x in vf))
    for _ in range(SWEEPS):
        moved = 0.0
        for i in range(n):
            row, aii = a[i], a[i][i]
            r = 0.0
            for j in range(n):
                r += row[j] * (w[j] - vf[j])
            new = _soft1(w[i] - r / aii, c[i] / aii)
            moved = max(moved, abs(new - w[i]))
            w[i] = new
        exact = _polish(np.array(w), v_free, A, threshold)
        if exact is not None:
            return exact
        if moved <= limit:
            break
    return np.array(w)


def _soft(z: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.sign(z) * np.maximum(np.abs(z) - c, 0.0)


def _soft1(z: float, c: float) -> float:
    if z > c:
        return z - c
    if z < -c:
        return z + c
    return 0.0


def _polish(w: np.ndarray, v_free: np.ndarray, A: np.ndarray, c: np.ndarray) -> np.ndarray | None:
    """The exact minimiser on the sticking/sliding pattern of ``w`` if it satisfies the optimality conditions.

    On that pattern the minimiser solves one linear system; it is the problem's (unique) solution if the
    sliding joints keep their signs and every sticking joint's torque stays inside its cone. Else None.
    """
    sliding = w != 0.0
    if not np.any(sliding):
        return w if np.all(np.abs(A @ v_free) <= c * (1.0 + 1e-12)) else None
    s = np.sign(w[sliding])
    if np.all(sliding):
        exact = v_free - np.linalg.solve(A, c * s)
        return exact if np.array_equal(np.sign(exact), s) else None
    exact = np.zeros_like(w)
    try:
        exact[sliding] = np.linalg.solve(A[np.ix_(sliding, sliding)], A[sliding] @ v_free - c[sliding] * s)
    except np.linalg.LinAlgError:
        return None
    if np.any(np.sign(exact[sliding]) != s):
        return None
    stick = ~sliding
    if np.any(np.abs(A[stick] @ (exact - v_free)) > c[stick] * (1.0 + 1e-12)):
        return None
    return exact


def _vector(value: np.ndarray, name: str, size: int | None = None) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.ndim != 1:
        raise DimensionError(name, ("nv",), arr.shape, "one value per joint")
    if size is not None and arr.shape != (size,):
        raise DimensionError(name, (size,), arr.shape, "one value per joint")
    return arr
