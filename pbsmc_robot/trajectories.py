r"""Desired joint trajectories :math:`t \mapsto (q^d, \dot q^d, \ddot q^d)`.

The tracking theorem (``thm_tracking``) needs :math:`q^d(t)` bounded and twice
differentiable. A trajectory is any callable returning
``(q_d (nq,), qd_d (nv,), qdd_d (nv,))`` in SI units; the classes here are such
callables with exact (analytic) derivatives:

* :class:`ConstantTrajectory`: regulation to a fixed configuration (Theorem 1).
* :class:`SinusoidTrajectory`: per-joint sinusoids about a centre configuration.
* :class:`SplineTrajectory`: a clamped cubic spline through waypoints (scipy).
* :class:`PlanarCircleTrajectory`: the task-space circle of Section 6 through the
  paper's inverse kinematics.

With continuous joints (``nq != nv``) offsets live in the tangent space and are
mapped to configurations with ``pin.integrate`` (pass the ``robot``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.interpolate import make_interp_spline

from pbsmc_robot._jit import jit
from pbsmc_robot.exceptions import DimensionError, ParameterError

if TYPE_CHECKING:
    from pbsmc_robot.model import RobotModel

TrajectorySample = tuple[np.ndarray, np.ndarray, np.ndarray]
Trajectory = Callable[[float], TrajectorySample]
"""Protocol: ``t -> (q_d (nq,), qd_d (nv,), qdd_d (nv,))``."""


def _readonly(x: np.ndarray) -> np.ndarray:
    # Always a private copy: freezing the caller's array (or keeping a view of it that the
    # caller may later mutate behind the precomputed derivative coefficients) is a side effect.
    x = np.array(x, dtype=float, order="C")
    x.setflags(write=False)
    return x


class _TangentMap:
    """Maps tangent offsets around a base configuration to configurations."""

    def __init__(self, q_base: np.ndarray, robot: RobotModel | None) -> None:
        q_base = np.asarray(q_base, dtype=float)
        if q_base.ndim != 1:
            raise DimensionError("q_center", "(nq,)", q_base.shape)
        if robot is not None:
            if q_base.shape != (robot.nq,):
                raise DimensionError("q_center", (robot.nq,), q_base.shape)
            self.nv = robot.nv
            self._model = robot.model if not robot.is_euclidean else None
        else:
            self.nv = q_base.shape[0]
            self._model = None
        self.q_base = _readonly(q_base)
        self.is_euclidean = self._model is None

    def __call__(self, offset: np.ndarray) -> np.ndarray:
        if self._model is None:
            return self.q_base + offset
        return pin.integrate(self._model, self.q_base, offset)


@jit
def _sinusoid(t, params, add_base, out):
    r"""Rows of ``out (3, n)``: offset (plus the base when ``add_base``), velocity, acceleration.

    ``params`` rows: base configuration (Euclidean case), amplitude, omega, phase,
    offset at t = 0, ramp duration (0: none). With a ramp the oscillation is multiplied by the
    quintic smoothstep :math:`b(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5`, :math:`\tau = t/t_r`
    clipped to [0, 1], whose value, slope and curvature vanish at 0.
    """
    ramp = params[5, 0]
    b, db, ddb = 1.0, 0.0, 0.0
    if ramp > 0.0:
        if t <= 0.0:
            b = 0.0
        elif t < ramp:
            x = t / ramp
            b = x * x * x * (10.0 + x * (-15.0 + 6.0 * x))
            db = 30.0 * x * x * (1.0 - x) * (1.0 - x) / ramp
            ddb = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (ramp * ramp)
    for i in range(params.shape[1]):
        a = params[1, i]
        w = params[2, i]
        angle = w * t + params[3, i]
        s = np.sin(angle)
        f = a * s - params[4, i]
        df = a * w * np.cos(angle)
        ddf = -a * w * w * s
        out[0, i] = b * f + (params[0, i] if add_base else 0.0)
        out[1, i] = db * f + b * df
        out[2, i] = ddb * f + 2.0 * db * df + b * ddf


class ConstantTrajectory:
    """A fixed target :math:`q^d` with zero velocity and acceleration (regulation).

    Args:
        q_target: Target configuration ``(nq,)``.
        nv: Velocity size; default ``len(q_target)`` (give it for continuous joints).
    """

    def __init__(self, q_target: np.ndarray, nv: int | None = None) -> None:
        q = np.asarray(q_target, dtype=float)
        if q.ndim != 1 or not np.all(np.isfinite(q)):
            raise ParameterError(f"q_target must be a finite vector, got {q!r}")
        self.q_target = _readonly(q)
        n = q.shape[0] if nv is None else int(nv)
        self._zero = _readonly(np.zeros(n))

    def __call__(self, t: float) -> TrajectorySample:
        return self.q_target, self._zero, self._zero

    def __repr__(self) -> str:
        return f"ConstantTrajectory(q_target={self.q_target.tolist()})"


class SinusoidTrajectory:
    r"""Joint sinusoids :math:`q^d = q_c \oplus b(t)\,a\,(\sin(\omega t + \varphi) - \sin\varphi)`.

    Starts at :math:`q_c` at t = 0 (so a controller started at rest on ``q_c`` has no
    initial offset). With ``ramp`` > 0 the envelope :math:`b` rises from 0 to 1 over the first
    ``ramp`` seconds as a quintic smoothstep, so the trajectory also starts at rest with zero
    acceleration (no initial velocity error, no step in the feed-forward torque); without it
    :math:`b = 1`. Derivatives are exact.

    Args:
        q_center: Centre configuration ``(nq,)``.
        amplitude: Amplitudes ``(nv,)`` (rad or m).
        omega: Angular frequencies ``(nv,)`` or scalar, rad/s.
        phase: Phases ``(nv,)`` or scalar, rad.
        robot: Needed for continuous joints (nq != nv).
        ramp: Duration of the start-up envelope, s (0: none).
    """

    def __init__(
        self,
        q_center: np.ndarray,
        amplitude: np.ndarray,
        omega: np.ndarray | float = 1.0,
        phase: np.ndarray | float = 0.0,
        robot: RobotModel | None = None,
        ramp: float = 0.0,
    ) -> None:
        self._map = _TangentMap(q_center, robot)
        n = self._map.nv
        self.amplitude = _readonly(np.broadcast_to(np.asarray(amplitude, float), (n,)))
        self.omega = _readonly(np.broadcast_to(np.asarray(omega, float), (n,)))
        self.phase = _readonly(np.broadcast_to(np.asarray(phase, float), (n,)))
        for name, arr in (("amplitude", self.amplitude), ("omega", self.omega), ("phase", self.phase)):
            if not np.all(np.isfinite(arr)):
                raise ParameterError(f"SinusoidTrajectory {name} must be finite")
        self.ramp = float(ramp)
        if not (self.ramp >= 0.0 and np.isfinite(self.ramp)):
            raise ParameterError(f"SinusoidTrajectory ramp must be a non-negative number of seconds, got {ramp!r}")
        self._offset0 = self.amplitude * np.sin(self.phase)
        self._euclidean = self._map.is_euclidean
        base = self._map.q_base if self._euclidean else np.zeros(n)
        self._params = np.vstack([base, self.amplitude, self.omega, self.phase, self._offset0, np.full(n, self.ramp)])
        self._shape = (3, n)

    def __call__(self, t: float) -> TrajectorySample:
        out = np.empty(self._shape)
        _sinusoid(float(t), self._params, self._euclidean, out)
        return (out[0] if self._euclidean else self._map(out[0])), out[1], out[2]

    def __repr__(self) -> str:
        return (
            f"SinusoidTrajectory(q_center={self._map.q_base.tolist()}, amplitude={self.amplitude.tolist()}, "
            f"omega={self.omega.tolist()}, phase={self.phase.tolist()}"
            + (f", ramp={self.ramp:g})" if self.ramp else ")")
        )


class SplineTrajectory:
    """A quintic spline through waypoints, at rest at both ends (zero velocity and acceleration).

    Before the first and after the last time the trajectory holds the end
    waypoint at rest, and the acceleration is continuous across both ends, so an arm
    that starts at rest sees no step in the feed-forward torque (a clamped cubic has a
    nonzero end acceleration: a step of ``M qdd_d`` in one control period). Derivatives
    are the spline's exact ones (``scipy.interpolate.make_interp_spline``, k = 5).

    Args:
        times: Strictly increasing knot times ``(N,)``, s, N >= 2.
        waypoints: Configurations ``(N, nq)``.
        robot: Needed for continuous joints (nq != nv); offsets then accumulate
            ``pin.difference`` between consecutive waypoints.
    """

    def __init__(self, times: np.ndarray, waypoints: np.ndarray, robot: RobotModel | None = None) -> None:
        times = np.asarray(times, dtype=float)
        waypoints = np.asarray(waypoints, dtype=float)
        if times.ndim != 1 or times.shape[0] < 2:
            raise ParameterError(f"SplineTrajectory needs at least 2 knot times, got shape {times.shape}")
        if not np.all(np.diff(times) > 0):
            raise ParameterError("SplineTrajectory knot times must be strictly increasing")
        if waypoints.ndim != 2 or waypoints.shape[0] != times.shape[0]:
            raise DimensionError("waypoints", (times.shape[0], "nq"), waypoints.shape)
        if not np.all(np.isfinite(waypoints)):
            raise ParameterError("SplineTrajectory waypoints must be finite")
        self._map = _TangentMap(waypoints[0], robot)
        if robot is not None and not robot.is_euclidean:
            steps = [pin.difference(robot.model, waypoints[i], waypoints[i + 1]) for i in range(len(times) - 1)]
            offsets = np.vstack([np.zeros(robot.nv), np.cumsum(steps, axis=0)])
        else:
            offsets = waypoints - waypoints[0]
        self.times = _readonly(times)
        rest = [(1, np.zeros(offsets.shape[1])), (2, np.zeros(offsets.shape[1]))]
        self._spline = make_interp_spline(times, offsets, k=5, bc_type=(rest, rest))
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self._zero = _readonly(np.zeros(offsets.shape[1]))

    def __call__(self, t: float) -> TrajectorySample:
        t0, t1 = self.times[0], self.times[-1]
        if t <= t0 or t >= t1:
            tc = t0 if t <= t0 else t1
            return self._map(self._spline(tc)), self._zero, self._zero
        return self._map(self._spline(t)), self._d1(t), self._d2(t)

    def __repr__(self) -> str:
        return f"SplineTrajectory(times={self.times.tolist()})"


class PlanarCircleTrajectory:
    r"""Section 6: the tip of a 2-link planar arm on a circle, via the paper's IK.

    Task: :math:`x^d = c_x + \rho\cos\omega t`, :math:`y^d = c_y + \rho\sin\omega t`
    (the paper: c = (1, 0), rho = 0.5, omega = 1). Joint angles from the paper's
    inverse kinematics (elbow with :math:`q_2 \in [0, \pi]`):

    .. math::
        q^d_1 = \operatorname{atan2}(y^d, x^d) - \cos^{-1}\frac{l_1^2 - l_2^2 + r^2}{2 l_1 r},
        \qquad q^d_2 = \cos^{-1}\frac{r^2 - l_1^2 - l_2^2}{2 l_1 l_2} .

    Velocities and accelerations are exact: :math:`\dot q = J^{-1}\dot x`,
    :math:`\ddot q = J^{-1}(\ddot x - \dot J\dot q)` with the arm's analytic Jacobian.

    Raises:
        ParameterError: The circle leaves the annulus reachable with a nonsingular elbow.
    """

    def __init__(
        self,
        center: tuple[float, float] = (1.0, 0.0),
        radius: float = 0.5,
        omega: float = 1.0,
        l1: float = 1.0,
        l2: float = 1.0,
    ) -> None:
        self.center = (float(center[0]), float(center[1]))
        self.radius, self.omega, self.l1, self.l2 = float(radius), float(omega), float(l1), float(l2)
        dist = np.hypot(*self.center)
        r_min, r_max = dist - self.radius, dist + self.radius
        if not (abs(self.l1 - self.l2) < r_min and r_max < self.l1 + self.l2):
            raise ParameterError(
                f"circle radii span [{r_min:.3f}, {r_max:.3f}] m, outside the nonsingular workspace "
                f"({abs(self.l1 - self.l2):.3f}, {self.l1 + self.l2:.3f}) m of the arm"
            )

    def task(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip position, velocity, acceleration on the circle, each ``(2,)``, m."""
        w, rho = self.omega, self.radius
        c, s = np.cos(w * t), np.sin(w * t)
        x = np.array([self.center[0] + rho * c, self.center[1] + rho * s])
        xd = np.array([-rho * w * s, rho * w * c])
        xdd = np.array([-rho * w * w * c, -rho * w * w * s])
        return x, xd, xdd

    def inverse_kinematics(self, x: np.ndarray) -> np.ndarray:
        """The paper's IK of Section 6 for a tip position ``(2,)``: angles ``(2,)``, rad."""
        l1, l2 = self.l1, self.l2
        r2 = x[0] ** 2 + x[1] ** 2
        r = np.sqrt(r2)
        q1 = np.arctan2(x[1], x[0]) - np.arccos((l1**2 - l2**2 + r2) / (2 * l1 * r))
        q2 = np.arccos((r2 - l1**2 - l2**2) / (2 * l1 * l2))
        return np.array([q1, q2])

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Tip position ``(2,)`` of the planar arm at angles ``q``."""
        x = self.l1 * np.cos(q[0]) + self.l2 * np.cos(q[0] + q[1])
        y = self.l1 * np.sin(q[0]) + self.l2 * np.sin(q[0] + q[1])
        return np.array([x, y])

    def __call__(self, t: float) -> TrajectorySample:
        x, xd, xdd = self.task(t)
        q = self.inverse_kinematics(x)
        l1, l2 = self.l1, self.l2
        s1, c1 = np.sin(q[0]), np.cos(q[0])
        s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
        # J = [[a, b], [c, d]] of the tip; J^-1 = [[d, -b], [-c, a]] / det, det = l1 l2 sin q2.
        a, b = -l1 * s1 - l2 * s12, -l2 * s12
        c, d = l1 * c1 + l2 * c12, l2 * c12
        det = a * d - b * c
        qd = np.array([d * xd[0] - b * xd[1], -c * xd[0] + a * xd[1]]) / det
        w1, w12 = qd[0], qd[0] + qd[1]
        rhs = xdd - np.array([-l1 * c1 * w1 * w1 - l2 * c12 * w12 * w12, -l1 * s1 * w1 * w1 - l2 * s12 * w12 * w12])
        qdd = np.array([d * rhs[0] - b * rhs[1], -c * rhs[0] + a * rhs[1]]) / det
        return q, qd, qdd

    def __repr__(self) -> str:
        return (
            f"PlanarCircleTrajectory(center={self.center}, radius={self.radius}, omega={self.omega}, "
            f"l1={self.l1}, l2={self.l2})"
        )
