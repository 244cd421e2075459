r"""PD plus gravity compensation, and the gains that keep it stable when sampled.

:class:`PDGravityController`: :math:`\tau = -K_p e - K_d\dot e + g(q)` with
:math:`e = q \ominus q^d`, :math:`\dot e = v - \dot q^d`; :func:`pd_gravity_gains`
(:meth:`PDGravityController.from_bandwidth`) gives diagonal gains that stay stable sampled, over
the inertias :func:`sample_inertias` samples.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot.controllers.numpy_law import NumpyLaw, TrackingErrors, gain_matrix, positive_number
from pbsmc_robot.discretization import DEFAULT_PERIOD, positive_seconds
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import Trajectory

PD_SAMPLES = 64
"""Random configurations (plus the neutral one) :func:`pd_gravity_gains` samples by default."""
PD_MARGIN = 0.5
r""":math:`h\,\lambda_{max}(M^{-1}K_d)` that :func:`pd_gravity_gains` allows: half the one-period-delay limit 1."""


def sample_inertias(
    robot: RobotModel, configurations: np.ndarray | None = None, samples: int = PD_SAMPLES, seed: int = 0
) -> np.ndarray:
    """M(q) ``(k, nv, nv)`` at ``configurations`` ``(k, nq)``, or at neutral and ``samples`` random ones.

    The random configurations are uniform in the joint range
    (:meth:`~pbsmc_robot.model.RobotModel.random_configuration`, seeded by ``seed``).
    """
    if configurations is None:
        rng = np.random.default_rng(seed)
        qs = [robot.neutral()] + [robot.random_configuration(rng) for _ in range(int(samples))]
    else:
        qs = list(np.atleast_2d(np.asarray(configurations, dtype=float)))
    data = robot.model.createData()
    out = np.empty((len(qs), robot.nv, robot.nv))
    for k, q in enumerate(qs):
        if q.shape != (robot.nq,):
            raise DimensionError("configurations row", (robot.nq,), q.shape)
        pin.crba(robot.model, data, q)
        out[k] = np.triu(data.M) + np.triu(data.M, 1).T
    return out


def pd_gravity_gains(
    robot: RobotModel,
    bandwidth: float,
    period: float = DEFAULT_PERIOD,
    *,
    damping_ratio: float = 1.0,
    margin: float = PD_MARGIN,
    configurations: np.ndarray | None = None,
    samples: int = PD_SAMPLES,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Diagonal PD + gravity gains ``(kp, kd)``, ``(nv,)`` each (N m/rad, N m s/rad), that stay stable sampled.

    Over the sampled inertias :math:`M(q_j)` (:func:`sample_inertias`, the joint range by default):

    1. Each joint's mode at its largest inertia :math:`\bar m_i = \max_j M_{ii}(q_j)`:
       :math:`K_{d,i} = 2\zeta\omega\bar m_i`, critically damped (:math:`\zeta = 1`) or more at every q.
    2. The sampled-time limit. With the torque held over h, gravity compensated and
       :math:`\omega h \ll 1`, the velocity obeys :math:`M(v_{k+1} - v_k) = -hK_d v_{k-d}`. Without
       delay (d = 0) each mode of :math:`M^{-1}K_d` is :math:`v_{k+1} = (1 - h\lambda)v_k`, stable for
       :math:`h\lambda < 2`; with one period of measurement delay (d = 1, every sensor preset) it is
       :math:`z^2 - z + h\lambda = 0`, stable for :math:`h\lambda < 1`. The rule keeps
       :math:`h\lambda_{max}(M(q_j)^{-1}K_d) \le` ``margin`` (0.5: half that limit, room for the
       velocity filter) at every sample: first each joint alone,
       :math:`K_{d,i} \le \text{margin} / (h \max_j (M(q_j)^{-1})_{ii})` (its inertia with the other
       joints free), then all of :math:`K_d` scaled by one factor for the coupled modes. (The
       cruder :math:`K_{d,i} h / \lambda_{min}(M) < 1` implies it.)
    3. :math:`K_{p,i} = \omega_i^2\bar m_i` with :math:`\omega_i = K_{d,i} / (2\zeta\bar m_i)`: a joint
       whose damping was capped gets a lower bandwidth, not a lower damping ratio.

    The rule of :meth:`PDGravityController` before it, :math:`K_p = \omega^2\mathrm{diag}(M_0)`,
    :math:`K_d = 2\omega\,\mathrm{diag}(M_0)`, has :math:`h\lambda_{max} = 0.77` on the Panda at the
    campaign's centre at ω = 5 rad/s and diverges at ω = 10 rad/s with the franka-like sensor.

    Args:
        robot: The arm.
        bandwidth: :math:`\omega`, rad/s.
        period: Control period h, s.
        damping_ratio: :math:`\zeta` at each joint's largest inertia.
        margin: The bound on :math:`h\lambda_{max}(M^{-1}K_d)`, in (0, 1).
        configurations, samples, seed: Where M is sampled (:func:`sample_inertias`).
    """
    w = positive_number("bandwidth", bandwidth)
    h = positive_seconds("period", period)
    zeta = positive_number("damping_ratio", damping_ratio)
    margin = positive_number("margin", margin)
    if margin >= 1.0:
        raise ParameterError(f"margin must be below 1 (the one-period-delay limit of h lambda_max), got {margin}")
    inertias = sample_inertias(robot, configurations, samples, seed)
    largest = np.max(np.diagonal(inertias, axis1=1, axis2=2), axis=0)
    inverse_diag = np.max(np.diagonal(np.linalg.inv(inertias), axis1=1, axis2=2), axis=0)
    kd = np.minimum(2.0 * zeta * w * largest, margin / (h * inverse_diag))
    coupled = max(float(np.max(np.linalg.eigvals(np.linalg.solve(m, np.diag(kd))).real)) for m in inertias)
    kd = kd * min(1.0, margin / (h * coupled))
    rates = kd / (2.0 * zeta * largest)
    return rates**2 * largest, kd


class PDGravityController(NumpyLaw):
    r"""PD plus gravity compensation: :math:`\tau = -K_p e - K_d \dot e + g(q)`.

    :meth:`from_bandwidth` chooses diagonal gains that stay stable at the control period
    (:func:`pd_gravity_gains`); the constructor takes any gains.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period`` (s) and ``limits`` (:class:`~pbsmc_robot.limits.bundle.Limits`) of
            :class:`~pbsmc_robot.controllers.numpy_law.NumpyLaw`.
        kp: Stiffness (N m/rad), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: Damping (N m s/rad), same forms.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, kp: np.ndarray | float, kd: np.ndarray | float, **options: Any
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp = gain_matrix(kp, robot.nv, "kp")
        self.kd = gain_matrix(kd, robot.nv, "kd")

    @classmethod
    def from_bandwidth(
        cls,
        robot: RobotModel,
        trajectory: Trajectory,
        bandwidth: float,
        *,
        damping_ratio: float = 1.0,
        margin: float = PD_MARGIN,
        configurations: np.ndarray | None = None,
        samples: int = PD_SAMPLES,
        seed: int = 0,
        **options: Any,
    ) -> PDGravityController:
        """Diagonal gains of :func:`pd_gravity_gains` at bandwidth ω (rad/s) and the ``period`` of ``options``."""
        period = options.get("period", DEFAULT_PERIOD)
        kp, kd = pd_gravity_gains(robot, bandwidth, period, damping_ratio=damping_ratio, margin=margin,
                                  configurations=configurations, samples=samples, seed=seed)  # fmt: skip
        return cls(robot, trajectory, kp, kd, **options)

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float, errors: TrackingErrors) -> np.ndarray:
        e, de = errors.e, errors.de
        gravity = pin.computeGeneralizedGravity(self.robot.model, self._data, q)
        return -self.kp @ e - self.kd @ de + gravity

    def __repr__(self) -> str:
        return f"PDGravityController(robot={self.robot.name!r}{self._limits_repr()})"
