r"""The simulated plant: ``Original_PH_sys_with_disturbance`` integrated on the manifold.

The plant is a :class:`~pbsmc_robot.model.RobotModel` (possibly a perturbed copy of
the controller's, :func:`~pbsmc_robot.simulation.model_error.perturbed_model`) with its own
``pin.Data``. Its state is :math:`(q, v)` with :math:`p = M(q) v`; the paper's
disturbed plant

.. math::
    \dot q = v + d_{um}, \qquad
    \dot p = -\nabla_q H_0(q, p) - D_0 v + \tau + d_m, \qquad
    H_0 = \tfrac12 p^\top M(q)^{-1} p \ (+\ \text{gravity})

reads in velocities (Pinocchio's :math:`C` with :math:`\dot M(w) = C(q, w) + C(q, w)^\top`,
:math:`n(q, v) = C(q, v) v + g(q)`):

.. math::
    M(q)\dot v = \tau + d_m - D_0 v - n(q, v) - \dot M(d_{um})\,v ,

because :math:`\dot p = M\dot v + \dot M(\dot q) v` and :math:`\dot q` carries
:math:`d_{um}`. Every dynamic quantity is a Pinocchio call (``aba``, ``rnea``,
``computeCoriolisMatrix``); nothing is derived by hand.

Integrators over one plant step :math:`h` (``pin.integrate`` for the configuration):

* ``"semi-implicit"`` (default): damping implicit, the rest explicit,

  .. math::
      (M + h D_0)(v^+ - v) = h\,(\tau + d_m - D_0 v - n(q, v) - \dot M(d_{um}) v),
      \qquad q^+ = q \oplus h (v^+ + d_{um}),

  solved by one ``pin.aba`` on a copy of the model whose armature is increased by
  :math:`h D_0` (ABA then factors :math:`M + h D_0` in O(n)). The damping mode
  :math:`v^+ = v / (1 + h\nu/m)` is stable for any step, so light links with heavy
  damping (time constants far below the step) do not blow up.
* ``"explicit"``: the same with :math:`D_0 v` explicit (plain ``aba``); stable only for
  :math:`h < 2 m / \nu` on each damped mode. For comparison.
* ``"scipy"``: ``scipy.integrate.solve_ivp`` (adaptive, default ``LSODA``, which switches
  to a stiff method by itself) over each control interval, in the tangent coordinates
  :math:`q = q_k \oplus \delta` (exact for 1-DoF joints, whose groups are abelian).

Dry friction (Coulomb and Stribeck, :class:`~pbsmc_robot.simulation.friction.JointFriction`, carried
by a model of :func:`~pbsmc_robot.simulation.model_error.perturbed_model` or given as ``friction=``) is
implicit in both Euler schemes: each step's velocity without it, :math:`v_{free}`, is projected by
:func:`~pbsmc_robot.simulation.friction.dry_friction_step` in the metric the step factors
(:math:`A = M + h D_0` semi-implicit, :math:`M` explicit), so a joint whose torque stays inside the
friction cone stops at exactly zero velocity. ``"scipy"`` refuses it (an adaptive integrator
cannot step over the set-valued sign). The armature (``pin.Model.armature``) is in :math:`M`:
Pinocchio's ``crba``, ``aba`` and ``rnea`` add it. Without dry friction nothing of this runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.disturbances import Disturbance, Disturbances
from pbsmc_robot.simulation.engines import (
    DEFAULT_MAX_VELOCITY,
    StepperBackedPlant,
    plant_rate_value,
    substeps_per_period,
)
from pbsmc_robot.simulation.friction import JointFriction, dry_friction_step, joint_friction
from pbsmc_robot.state_vector import StateSnapshot, check_size

INTEGRATORS = ("semi-implicit", "explicit", "scipy")
"""Names of the plant integrators (module docstring)."""

__all__ = ["INTEGRATORS", "Disturbance", "IntegrationFailed", "PinocchioPlant", "PinocchioStepper"]


class IntegrationFailed(RuntimeError):
    """The adaptive integrator gave up; the simulator turns it into the result's status."""


class PinocchioStepper:
    """One simulated arm: its Pinocchio model, a private ``pin.Data`` and an integrator of fixed step.

    The stepper of :class:`PinocchioPlant` (which ``simulate`` runs), usable alone: ``advance``
    takes a number of steps (e.g. a real loop's test bench, ``tests/core/test_loop.py``).

    Args:
        robot: The plant's model (URDF damping :math:`D_0` as friction).
        step: Fixed plant step :math:`h` (s) for the Euler schemes.
        integrator: One of :data:`INTEGRATORS`.
        matched: :math:`d_m(t, q, p)` (N m) or None.
        unmatched: :math:`d_{um}(t, q, p)` (rad/s) or None.
        scipy_method, rtol, atol: Options of ``solve_ivp`` (``"scipy"`` only).
        friction: Dry joint friction; default the one ``robot`` carries
            (:func:`~pbsmc_robot.simulation.friction.joint_friction`), None: none.

    Raises:
        ParameterError: Unknown integrator, bad step or disturbances, dry friction with ``"scipy"``.
        DimensionError: A friction record for another number of joints.
    """

    def __init__(
        self,
        robot: RobotModel,
        step: float,
        integrator: str = "semi-implicit",
        matched: Disturbance | None = None,
        unmatched: Disturbance | None = None,
        scipy_method: str = "LSODA",
        rtol: float = 1e-8,
        atol: float = 1e-10,
        friction: JointFriction | None = None,
    ) -> None:
        if integrator not in INTEGRATORS:
            raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        if not (step > 0.0 and np.isfinite(step)):
            raise ParameterError(f"the plant step must be positive and finite, got {step!r}")
        for name, func in (("matched_disturbance", matched), ("unmatched_disturbance", unmatched)):
            if func is not None and not callable(func):
                raise ParameterError(f"{name} must be callable (t, q, p) -> (nv,), got {type(func).__name__}")
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.nq, self.nv = robot.nq, robot.nv
        self.step = float(step)
        self.integrator = integrator
        self.damping = robot.damping.copy()
        self.matched = matched
        self.unmatched = unmatched
        self.scipy_method, self.rtol, self.atol = scipy_method, float(rtol), float(atol)
        # M v = rnea(q, 0, v) on a copy without gravity (includes the armature, as crba).
        self._inertia_model = pin.Model(robot.model)
        self._inertia_model.gravity.setZero()
        self._inertia_data = self._inertia_model.createData()
        self._zero = np.zeros(self.nv)
        if integrator == "semi-implicit":
            # ABA on M + h D0: the damping treated implicitly.
            self._step_model = pin.Model(robot.model)
            self._step_model.armature = np.asarray(robot.model.armature, dtype=float) + self.step * self.damping
            self._step_data = self._step_model.createData()
        else:
            self._step_model, self._step_data = self.model, self.data
        self._disturbed = matched is not None or unmatched is not None
        self.friction = _active_friction(robot, integrator, friction)
        self._lower = np.tril_indices(self.nv, -1)

    # ------------------------------------------------------------------ state
    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, ``(nv,)`` (N m s), from the plant's own inertia (armature included)."""
        return pin.rnea(self._inertia_model, self._inertia_data, q, self._zero, v).copy()

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """The plant's :math:`M(q)` ``(nv, nv)`` (``crba``, which adds ``model.armature``), symmetric."""
        return _symmetric(pin.crba(self._inertia_model, self._inertia_data, q), self._lower)

    def _dry(self, q: np.ndarray, v: np.ndarray, v_free: np.ndarray) -> np.ndarray:
        """The step's velocity with the dry friction implicit (module docstring); ``v`` is the step's start."""
        assert self.friction is not None
        A = _symmetric(pin.crba(self._step_model, self._step_data, q), self._lower)
        return dry_friction_step(v_free, A, self.step * self.friction.level(v), v)

    def _disturbances(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None]:
        p = self.momentum(q, v)
        d_m = _call(self.matched, "matched_disturbance", t, q, p, self.nv)
        d_um = _call(self.unmatched, "unmatched_disturbance", t, q, p, self.nv)
        return d_m, d_um

    def _force(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        r"""Explicit generalized force :math:`\tau + d_m - D_0 v - \dot M(d_{um}) v` and :math:`d_{um}`."""
        force = tau - self.damping * v
        if not self._disturbed:
            return force, None
        d_m, d_um = self._disturbances(t, q, v)
        if d_m is not None:
            force = force + d_m
        if d_um is not None:
            coriolis = pin.computeCoriolisMatrix(self.model, self.data, q, d_um)
            force = force - (coriolis @ v + coriolis.T @ v)
        return force, d_um

    # ------------------------------------------------------------- advancing
    def advance(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """State after ``substeps`` plant steps under the held torque ``tau`` (ZOH).

        Args:
            t: Time at the start, s.
            q: Configuration ``(nq,)``.
            v: Velocity ``(nv,)``, rad/s.
            tau: Applied joint torque ``(nv,)``, N m, held constant.
            substeps: Number of steps of size :attr:`step`.

        Returns:
            ``(q, v)`` at ``t + substeps * step`` (new arrays).

        Raises:
            IntegrationFailed: The adaptive integrator failed (``"scipy"`` only).
        """
        if self.integrator == "scipy":
            return self._advance_scipy(t, q, v, tau, substeps * self.step)
        if self.friction is not None:
            return self._advance_dry(t, q, v, tau, substeps)
        model, smodel, sdata = self.model, self._step_model, self._step_data
        aba, integrate, h = pin.aba, pin.integrate, self.step
        if not self._disturbed:
            damping = self.damping
            for _ in range(substeps):
                v = v + h * aba(smodel, sdata, q, v, tau - damping * v)
                q = integrate(model, q, h * v)
            return q, v
        for j in range(substeps):
            force, d_um = self._force(t + j * h, q, v, tau)
            v = v + h * aba(smodel, sdata, q, v, force)
            q = integrate(model, q, h * (v if d_um is None else v + d_um))
        return q, v

    def _advance_dry(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, substeps: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`advance` with dry friction: each step's free velocity projected by :meth:`_dry`."""
        model, smodel, sdata, h = self.model, self._step_model, self._step_data, self.step
        for j in range(substeps):
            if self._disturbed:
                force, d_um = self._force(t + j * h, q, v, tau)
            else:
                force, d_um = tau - self.damping * v, None
            v_free = v + h * pin.aba(smodel, sdata, q, v, force)
            v = self._dry(q, v, v_free)
            q = pin.integrate(model, q, h * (v if d_um is None else v + d_um))
        return q, v

    def _advance_scipy(
        self, t0: float, q0: np.ndarray, v0: np.ndarray, tau: np.ndarray, span: float
    ) -> tuple[np.ndarray, np.ndarray]:
        from scipy.integrate import solve_ivp

        n = self.nv
        model, data = self.model, self.data

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            q = pin.integrate(model, q0, y[:n])
            v = y[n:]
            force, d_um = self._force(t, q, v, tau)
            out = np.empty(2 * n)
            out[:n] = v if d_um is None else v + d_um
            out[n:] = pin.aba(model, data, q, v, force)
            return out

        y0 = np.concatenate([np.zeros(n), v0])
        with np.errstate(all="ignore"):
            sol = solve_ivp(rhs, (t0, t0 + span), y0, method=self.scipy_method, rtol=self.rtol, atol=self.atol)
        if sol.status != 0:
            raise IntegrationFailed(f"solve_ivp ({self.scipy_method}) failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        y = sol.y[:, -1]
        return pin.integrate(model, q0, y[:n]), y[n:].copy()

    def __repr__(self) -> str:
        return f"PinocchioStepper(robot={self.robot.name!r}, integrator={self.integrator!r}, step={self.step:g})"


class PinocchioPlant(StepperBackedPlant):
    """The library's own plant engine (a :class:`~pbsmc_robot.simulation.engines.Plant`): Pinocchio's dynamics.

    ``simulate(controller, T, plant=PinocchioPlant(model, integrator="explicit"))`` runs the controller on
    ``model`` (its arm, or a copy with model error) integrated by the explicit scheme.

    Args:
        robot: The plant's model: the controller's arm, or a copy with model error
            (:func:`~pbsmc_robot.simulation.model_error.perturbed_model`).
        integrator: One of :data:`INTEGRATORS` (module docstring).
        plant_rate: Integration rate, Hz; default five times the control rate; rounded up to a
            whole multiple of it at each :meth:`reset`. Ignored by ``"scipy"``.
        scipy_method, rtol, atol: Options of ``solve_ivp`` (``"scipy"`` only).
        friction: Dry joint friction (:class:`~pbsmc_robot.simulation.friction.JointFriction`); default
            the one ``robot`` carries (:func:`~pbsmc_robot.simulation.model_error.perturbed_model` with ``coulomb=``).
        torque_limit: The actuators' limits ``(nv,)``, N m: the torque is clipped to them (the hits
            counted) and they are the verdict's effort limits; default None: no saturation.
        max_velocity: Divergence bound, rad/s: a velocity beyond it ends the run as ``"diverged"``.

    Raises:
        ParameterError: A robot that is not a RobotModel, an unknown integrator, a rate, limit or bound
            that is not positive, dry friction with ``"scipy"``.
        DimensionError: A torque limit of another length than ``robot.nv``.
    """

    engine = "pinocchio"

    def __init__(
        self,
        robot: RobotModel,
        integrator: str = "semi-implicit",
        plant_rate: float | None = None,
        *,
        scipy_method: str = "LSODA",
        rtol: float = 1e-8,
        atol: float = 1e-10,
        friction: JointFriction | None = None,
        torque_limit: ArrayLike | None = None,
        max_velocity: float = DEFAULT_MAX_VELOCITY,
    ) -> None:
        if not isinstance(robot, RobotModel):
            raise ParameterError(f"robot must be a RobotModel, got {type(robot).__name__}")
        if integrator not in INTEGRATORS:
            raise ParameterError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        self._set_actuators(robot, torque_limit, max_velocity)
        self.friction = _active_friction(robot, integrator, friction)
        self.robot = robot
        self.integrator = integrator
        self.plant_rate = plant_rate_value(plant_rate)
        self.scipy_method, self.rtol, self.atol = scipy_method, rtol, atol
        self.rate = math.nan
        self.substeps = 0
        self._stepper: PinocchioStepper | None = None

    @classmethod
    def from_shortcuts(cls, arm: RobotModel, model: RobotModel, options: Mapping[str, Any]) -> PinocchioPlant:
        """The plant of ``model`` and the options ``integrator``, ``plant_rate``, ``scipy_*``, ``torque_limit``, ...

        The options of this engine: ``integrator``, ``plant_rate``, ``scipy_method``, ``rtol``, ``atol``,
        ``torque_limit``, ``max_velocity``.

        Raises:
            ParameterError: A MuJoCo option (``mujoco_integrator`` other than its default, ``mujoco_options``).
        """
        if options.get("mujoco_integrator", "implicitfast") != "implicitfast" or "mujoco_options" in options:
            raise ParameterError("mujoco_integrator and mujoco_options apply to engine='mujoco'")
        own = {name: options[name] for name in ("integrator", "plant_rate", "scipy_method", "rtol", "atol",
                                                "torque_limit", "max_velocity") if name in options}  # fmt: skip
        return cls(model, **own)

    def reset(self, q0: np.ndarray, v0: np.ndarray, period: float, disturbances: Disturbances) -> None:
        """A fresh stepper (its own ``pin.Data``) of step ``period / substeps`` under ``disturbances``."""
        self.substeps = substeps_per_period(period, self.plant_rate)
        self._stepper = PinocchioStepper(self.robot, period / self.substeps, self.integrator, disturbances.matched,
                              disturbances.unmatched, self.scipy_method, self.rtol, self.atol,
                              self.friction)  # fmt: skip
        self.rate = math.nan if self.integrator == "scipy" else (1.0 / period) * self.substeps

    def __repr__(self) -> str:
        rate = "default" if self.plant_rate is None else f"{self.plant_rate:g} Hz"
        return f"PinocchioPlant(robot={self.robot.name!r}, integrator={self.integrator!r}, plant_rate={rate})"

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        """Empty: the plant carries nothing across :meth:`advance` calls (its state is the (q, v) the loop holds)."""
        return StateSnapshot.of([])

    def restore(self, values: np.ndarray) -> None:
        """Nothing to restore (:meth:`snapshot`)."""
        check_size(values, 0, "plant")


def _call(func: Disturbance | None, name: str, t: float, q: np.ndarray, p: np.ndarray, nv: int) -> np.ndarray | None:
    if func is None:
        return None
    d = np.asarray(func(t, q, p), dtype=float)
    if d.shape != (nv,):
        raise DimensionError(name, (nv,), d.shape)
    return d


def _symmetric(upper: np.ndarray, lower: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """The full matrix of ``crba``'s upper triangle (``lower``: the strict lower triangle's indices), a copy."""
    full = np.array(upper)
    full[lower] = full.T[lower]
    return full


def _active_friction(robot: RobotModel, integrator: str, friction: JointFriction | None) -> JointFriction | None:
    """The dry friction the plant applies (None if none or all zero), checked against the arm and integrator."""
    chosen = joint_friction(robot) if friction is None else friction
    if chosen is None:
        return None
    if not isinstance(chosen, JointFriction):
        raise ParameterError(f"friction must be a JointFriction or None, got {type(chosen).__name__}")
    if chosen.nv != robot.nv:
        raise DimensionError("friction", (robot.nv,), (chosen.nv,), "one value per joint of the plant")
    if not chosen.active:
        return None
    if integrator == "scipy":
        raise ParameterError(
            "the 'scipy' integrator cannot integrate dry (Coulomb) friction, which is set-valued at zero velocity: "
            "use integrator='semi-implicit' (default) or 'explicit', whose steps treat it implicitly"
        )
    return chosen
