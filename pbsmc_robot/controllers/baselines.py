r"""Baseline tracking controllers users would pick instead of PBSMC.

All take the same :class:`~pbsmc_robot.model.RobotModel` and trajectory
(``t -> (q_d, qd_d, qdd_d)``) as the PBSMC controller, and offer the same
``compute(q, p, t)`` / ``compute_from_velocity(q, v, t)`` calls (torque ``(nv,)``, N m).
With :math:`e = q \ominus q^d` (``pin.difference``) and :math:`\dot e = v - \dot q^d`:

* :class:`ComputedTorqueController`: inverse-dynamics feed-forward plus PD,
  :math:`\tau = M(q)(\ddot q^d - K_d\dot e - K_p e) + C(q, v)v + g(q) + D_0 v`.
* :class:`PDGravityController`: :math:`\tau = -K_p e - K_d\dot e + g(q)`.
* :class:`SlotineLiController`: the passivity-based tracking law of Slotine and Li,
  :math:`\dot q_r = \dot q^d - \Lambda e`, :math:`s = \dot e + \Lambda e`,
  :math:`\tau = M\ddot q_r + C(q, v)\dot q_r + g + D_0\dot q_r - K_d s`.
* :class:`BoundaryLayerSMC`: first-order sliding mode with a boundary layer,
  :math:`s = \dot e + \Lambda e`,
  :math:`\tau = M(\ddot q^d - \Lambda\dot e) + C v + g + D_0 v - K\,\mathrm{sat}(s/\phi)`.

The paper's own smooth member of the family is :class:`~pbsmc_robot.controllers.kpes.KPESController`.
These laws are plain numpy on Pinocchio calls (tens of microseconds a step): they are
references for studies, not tuned for a 1 kHz budget.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.controllers.step import ControlStep, read_only
from pbsmc_robot.discretization import DEFAULT_PERIOD, positive_seconds
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.guards import InputGuard, as_input_guard, as_limit
from pbsmc_robot.model import RobotModel
from pbsmc_robot.trajectories import Trajectory


def _gain_matrix(gain: np.ndarray | float, n: int, name: str, positive: bool = True) -> np.ndarray:
    try:
        arr = as_square_matrix(gain, name, n)
    except NonFiniteError as exc:
        raise ParameterError(f"{name} must be finite") from exc
    if positive and not np.linalg.eigvalsh(0.5 * (arr + arr.T))[0] > 0.0:
        raise ParameterError(f"{name} must be positive definite, got eigenvalues {np.linalg.eigvals(arr)}")
    return arr


class JointSpaceController(ABC):
    """Shared input checks, dynamics evaluation, guard, limits and stale samples of the baselines.

    Each controller owns a ``pin.Data``, so it never disturbs the robot's own. The keywords
    ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard`` and ``hold_stale`` mean
    what they mean for :class:`~pbsmc_robot.PBSMCController`, so that a comparison runs every law
    under the same limits and guards: an implausible state raises (or warns), a stale sample is
    held, and the torque is clipped to the limits (a static law has no estimate to inform).
    """

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        *,
        period: float = DEFAULT_PERIOD,
        torque_limit: float | np.ndarray | None = None,
        torque_rate_limit: float | np.ndarray | None = None,
        input_guard: InputGuard | str | None = None,
        hold_stale: bool = True,
    ) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if not callable(trajectory):
            raise ParameterError("trajectory must be callable: t -> (q_d, qd_d, qdd_d)")
        self.robot = robot
        self.trajectory = trajectory
        self._data = robot.model.createData()
        nan_v = np.full(robot.nv, np.nan)
        self._last_step = ControlStep(nan_v, np.full(robot.nq, np.nan), nan_v)
        self.period = positive_seconds("period", period)
        """Control period h, s (default 1e-3): what the simulator and the rate limit read."""
        self.torque_limit = as_limit(torque_limit, "torque_limit", robot.nv, "N m")
        self.torque_rate_limit = as_limit(torque_rate_limit, "torque_rate_limit", robot.nv, "N m/s")
        self.input_guard = as_input_guard(input_guard)
        self._bounds = self.input_guard.bounds(robot)
        self._hold_stale = bool(hold_stale)
        self.stale_samples = 0
        """Calls whose sample repeated the previous one bit for bit while moving (held)."""
        self.limited_steps = 0
        """Steps whose torque the limits changed."""
        self.implausible_inputs = 0
        """Steps whose state broke the input guard (``"warn"`` policy)."""
        self.reset()

    @property
    def last_step(self) -> ControlStep:
        """The last step's torque, q_d and q~ (the baselines have no sigma, eta or Lambda~)."""
        return self._last_step

    def reset(self) -> None:
        """Forget the last command (the rate limit's next reference is g(q)); the laws are static."""
        self._command: np.ndarray | None = None
        self._t_command: float | None = None
        self._sample = (b"", b"")

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` at configuration q, momentum p = M v, time t."""
        q, p = self._check(q, p, "p", t)
        held = self._held(q, p, t)
        if held is not None:
            return held
        pin.crba(self.robot.model, self._data, q)
        mass = np.triu(self._data.M) + np.triu(self._data.M, 1).T
        v = np.linalg.solve(mass, p)
        return self._commanded(q, p, v, t)

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Joint torque ``(nv,)`` from joint velocities v."""
        q, v = self._check(q, v, "v", t)
        held = self._held(q, v, t)
        if held is not None:
            return held
        return self._commanded(q, v, v, t)

    def _held(self, q: np.ndarray, x: np.ndarray, t: float) -> np.ndarray | None:
        """The last command again for a stale sample (``hold_stale``), else None."""
        if not self._hold_stale or self._command is None:
            return None
        if (q.tobytes(), x.tobytes()) == self._sample and x.any() and t > self._t_command:  # type: ignore[operator]
            self.stale_samples += 1
            self._t_command = t
            return self._command.copy()
        return None

    def _commanded(self, q: np.ndarray, x: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """Guard, law, limits; the state is recorded only once the torque is known (all or nothing)."""
        if self.input_guard.policy != "off":
            error = self._bounds.violation(q, v, self.robot.joint_names)
            if error is not None:
                if self.input_guard.policy == "raise":
                    raise error
                self.implausible_inputs += 1
        tau = self._torque(q, v, t)
        if self.torque_limit is not None or self.torque_rate_limit is not None:
            tau = self._limited(tau, q, t)
        self._command = tau.copy()
        self._t_command = t
        self._sample = (q.tobytes(), x.tobytes())
        return self._record(tau)

    def _limited(self, tau: np.ndarray, q: np.ndarray, t: float) -> np.ndarray:
        lo = np.full(self.robot.nv, -np.inf) if self.torque_limit is None else -self.torque_limit
        hi = -lo
        if self.torque_rate_limit is not None:
            reference = (
                pin.computeGeneralizedGravity(self.robot.model, self._data, q).copy()
                if self._command is None
                else self._command
            )
            dt = t - self._t_command if self._t_command is not None and t > self._t_command else self.period
            step = self.torque_rate_limit * float(dt)
            lo, hi = np.maximum(lo, reference - step), np.minimum(hi, reference + step)
            hi = np.maximum(hi, lo)  # a reference beyond the torque box: the box wins
        out = np.clip(tau, lo, hi)
        if np.any(out != tau):
            self.limited_steps += 1
        return out

    def _record(self, tau: np.ndarray) -> np.ndarray:
        step = self._last_step
        step.tau = read_only(tau)
        return tau

    def _check(self, q: np.ndarray, x: np.ndarray, name: str, t: float) -> tuple[np.ndarray, np.ndarray]:
        robot = self.robot
        q = np.asarray(q, dtype=float)
        x = np.asarray(x, dtype=float)
        if q.shape != (robot.nq,):
            raise DimensionError("q", (robot.nq,), q.shape)
        if x.shape != (robot.nv,):
            raise DimensionError(name, (robot.nv,), x.shape)
        for label, arr in (("q", q), (name, x)):
            if not np.all(np.isfinite(arr)):
                raise NonFiniteError(label, np.flatnonzero(~np.isfinite(arr)))
        if not math.isfinite(t):
            raise NonFiniteError("t", [0])
        return q, x

    def _errors(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, ...]:
        q_d, qd_d, qdd_d = self.trajectory(t)
        q_d = np.asarray(q_d, dtype=float)
        qd_d = np.asarray(qd_d, dtype=float)
        qdd_d = np.asarray(qdd_d, dtype=float)
        if q_d.shape != (self.robot.nq,):
            raise DimensionError("trajectory q_d", (self.robot.nq,), q_d.shape)
        e = pin.difference(self.robot.model, q_d, q)
        step = self._last_step
        step.q_d = q_d
        step.q_err = read_only(e)
        return e, v - qd_d, qd_d, qdd_d

    def _dynamics(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M (nv, nv), C(q, v) (nv, nv), g (nv,) from this controller's pin.Data."""
        model, data = self.robot.model, self._data
        pin.crba(model, data, q)
        mass = np.triu(data.M) + np.triu(data.M, 1).T
        coriolis = pin.computeCoriolisMatrix(model, data, q, v).copy()
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        return mass, coriolis, gravity

    @abstractmethod
    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray: ...


class ComputedTorqueController(JointSpaceController):
    r"""Inverse dynamics feed-forward plus PD (exact model: :math:`\ddot e + K_d\dot e + K_p e = 0`).

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
        kp: :math:`K_p` (1/s^2), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: :math:`K_d` (1/s), same forms.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, kp: np.ndarray | float, kd: np.ndarray | float, **options: Any
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp = _gain_matrix(kp, robot.nv, "kp")
        self.kd = _gain_matrix(kd, robot.nv, "kd")

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        acc = qdd_d - self.kd @ de - self.kp @ e
        return mass @ acc + coriolis @ v + gravity + self.robot.damping * v

    def __repr__(self) -> str:
        return f"ComputedTorqueController(robot={self.robot.name!r})"


class PDGravityController(JointSpaceController):
    r"""PD plus gravity compensation: :math:`\tau = -K_p e - K_d \dot e + g(q)`.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
        kp: Stiffness (N m/rad), scalar, ``(nv,)`` or ``(nv, nv)``.
        kd: Damping (N m s/rad), same forms.
    """

    def __init__(
        self, robot: RobotModel, trajectory: Trajectory, kp: np.ndarray | float, kd: np.ndarray | float, **options: Any
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.kp = _gain_matrix(kp, robot.nv, "kp")
        self.kd = _gain_matrix(kd, robot.nv, "kd")

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, _ = self._errors(q, v, t)
        gravity = pin.computeGeneralizedGravity(self.robot.model, self._data, q)
        return -self.kp @ e - self.kd @ de + gravity

    def __repr__(self) -> str:
        return f"PDGravityController(robot={self.robot.name!r})"


class SlotineLiController(JointSpaceController):
    r"""Slotine-Li passivity-based tracking: storage :math:`s^\top M s / 2` decreases by :math:`s^\top K_d s`.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
        slope: :math:`\Lambda` (1/s) of the reference :math:`\dot q_r = \dot q^d - \Lambda e`.
        kd: :math:`K_d` (N m s/rad) on :math:`s = \dot e + \Lambda e`.
    """

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        slope: np.ndarray | float,
        kd: np.ndarray | float,
        **options: Any,
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.slope = _gain_matrix(slope, robot.nv, "slope")
        self.kd = _gain_matrix(kd, robot.nv, "kd")

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, qd_d, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        qd_r = qd_d - self.slope @ e
        qdd_r = qdd_d - self.slope @ de
        s = de + self.slope @ e
        return mass @ qdd_r + coriolis @ qd_r + gravity + self.robot.damping * qd_r - self.kd @ s

    def __repr__(self) -> str:
        return f"SlotineLiController(robot={self.robot.name!r})"


class BoundaryLayerSMC(JointSpaceController):
    r"""Classical first-order sliding mode control with a boundary layer.

    :math:`s = \dot e + \Lambda e`; equivalent control plus switching term
    :math:`-K\,\mathrm{sat}(s/\phi)` (:math:`\mathrm{sat}` clips each component to
    [-1, 1]); inside the layer :math:`|s_i| < \phi` it is a high-gain linear law.

    Args:
        robot, trajectory: As for PBSMC.
        options: ``period``, ``torque_limit``, ``torque_rate_limit``, ``input_guard``,
            ``hold_stale`` (:class:`JointSpaceController`).
        slope: :math:`\Lambda` (1/s) of the sliding surface.
        gain: Switching gain K (N m), scalar or ``(nv,)``.
        boundary_layer: :math:`\phi > 0` (rad/s); smaller is closer to pure SMC.
    """

    def __init__(
        self,
        robot: RobotModel,
        trajectory: Trajectory,
        slope: np.ndarray | float,
        gain: np.ndarray | float,
        boundary_layer: float,
        **options: Any,
    ) -> None:
        super().__init__(robot, trajectory, **options)
        self.slope = _gain_matrix(slope, robot.nv, "slope")
        gain_arr = np.broadcast_to(np.asarray(gain, dtype=float), (robot.nv,)).copy()
        if not np.all(gain_arr > 0) or not np.all(np.isfinite(gain_arr)):
            raise ParameterError(f"BoundaryLayerSMC gain must be positive and finite, got {gain_arr}")
        if not (math.isfinite(boundary_layer) and boundary_layer > 0):
            raise ParameterError(f"BoundaryLayerSMC boundary_layer must be > 0, got {boundary_layer}")
        self.gain = gain_arr
        self.boundary_layer = float(boundary_layer)

    def sliding_variable(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        r""":math:`s = \dot e + \Lambda e`, ``(nv,)`` (rad/s)."""
        e, de, _, _ = self._errors(*self._check(q, v, "v", t), t)
        return de + self.slope @ e

    def _torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        e, de, _, qdd_d = self._errors(q, v, t)
        mass, coriolis, gravity = self._dynamics(q, v)
        s = de + self.slope @ e
        equivalent = mass @ (qdd_d - self.slope @ de) + coriolis @ v + gravity + self.robot.damping * v
        return equivalent - self.gain * np.clip(s / self.boundary_layer, -1.0, 1.0)

    def __repr__(self) -> str:
        return f"BoundaryLayerSMC(robot={self.robot.name!r}, boundary_layer={self.boundary_layer})"
