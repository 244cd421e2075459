r"""What :func:`~pbsmc_robot.simulation.simulator.simulate` needs of a plant, and the registry of the library's engines.

A plant is an object: ``simulate(controller, duration, plant=...)`` takes anything with the
members of :class:`Plant`. The library's are :class:`~pbsmc_robot.simulation.plant.PinocchioPlant`
(its own integration of Pinocchio's dynamics) and :class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant`
(MuJoCo on the same URDF). The simulator owns the state :math:`(q, v)` and the clock; the plant
only advances a state it is given, so a plant holds nothing a run can leak into the next one
beyond what :meth:`Plant.reset` sets up.

:data:`PLANT_ENGINES` names the library's engines for :func:`plant_from_shortcuts` (the plant of
an engine name and its options, which the command line's ``--engine`` builds through) and for the
``--engine`` choices of ``pbsmc simulate``. A new engine is a new class (its own module) with the members of
:class:`Plant`; to reach it by name, one entry here and a ``from_shortcuts`` class method
(:class:`RegisteredEngine`). ``simulate`` is not edited (docs/engines.md, "A new engine").
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import DimensionError, ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.disturbances import Disturbances


@runtime_checkable
class Plant(Protocol):
    """What :func:`~pbsmc_robot.simulation.simulator.simulate` needs of a plant (docs/engines.md, "The plant protocol").

    :class:`~pbsmc_robot.simulation.plant.PinocchioPlant` and :class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant`
    implement it; so may a user's class (nothing to inherit). The simulator calls :meth:`reset` once
    per run, then per control period :meth:`momentum` of the sampled state and :meth:`advance` under
    the torque it holds; it reads :attr:`robot`, :attr:`integrator` and :attr:`rate` for the result.

    Attributes:
        robot: The plant's model (:class:`~pbsmc_robot.model.RobotModel`): the same ``(nq, nv)`` as the
            controller's arm; its URDF effort limits (unless ``torque_limit`` is given) and position
            limits are the verdict's.
        integrator: The integrator's name, recorded as ``result.integrator`` (e.g. ``"semi-implicit"``,
            ``"mujoco:rk4"``).
        rate: The plant's integration rate of the run set up by the last :meth:`reset`, Hz
            (``nan``: adaptive); recorded as ``result.plant_rate``.

    Two optional members (the library's plants have them, :class:`StepperBackedPlant`): ``torque_limit``,
    the actuators' limits ``(nv,)`` N m or None (the torque is clipped to them, the hits counted, and
    they are the verdict's effort limits; None: no saturation, the verdict checks ``robot.effort_limit``),
    and ``max_velocity``, the divergence bound, rad/s (a velocity beyond it, or a non-finite state,
    ends the run as ``"diverged"``; default :data:`DEFAULT_MAX_VELOCITY`).
    """

    robot: RobotModel
    integrator: str
    rate: float

    def reset(self, q0: np.ndarray, v0: np.ndarray, period: float, disturbances: Disturbances) -> None:
        """Set up a run that starts at ``(q0, v0)`` and is advanced every ``period`` s under ``disturbances``.

        Called once per :func:`~pbsmc_robot.simulation.simulator.simulate`, before any other call of the run.
        A :class:`~pbsmc_robot.exceptions.ParameterError` here (a disturbance the plant cannot apply,
        a rate that does not fit the period) is the caller's error and propagates.
        """
        ...

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, ``(nv,)`` (N m s), from the plant's own inertia (any v, not only the state's)."""
        ...

    def advance(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` one control period after ``t`` under the held torque ``tau`` and the disturbances.

        Returns new arrays (the simulator keeps the ones it passed). A state that blew up may be
        returned as it is (non-finite or huge): the simulator reports it as ``"diverged"``.

        Raises:
            IntegrationFailed: The integrator gave up (:class:`~pbsmc_robot.simulation.plant.IntegrationFailed`):
                the run ends with status ``"integrator_failed"``.
        """
        ...


PLANT_MEMBERS = ("robot", "integrator", "rate", "reset", "momentum", "advance")
"""The members of :class:`Plant` that :func:`check_plant` asks for."""


class RegisteredEngine(Protocol):
    """A plant class reachable by name (:data:`PLANT_ENGINES`): it maps the keyword shortcuts onto itself."""

    @classmethod
    def from_shortcuts(cls, arm: RobotModel, model: RobotModel, options: Mapping[str, Any]) -> Plant:
        """The plant of ``model`` (``arm``, or a copy with model error) from the shortcuts given to ``simulate``.

        ``options`` holds only the options the caller gave (``integrator``, ``plant_rate``,
        ``scipy_method``, ``rtol``, ``atol``, ``mujoco_integrator``, ``mujoco_options``,
        ``torque_limit``, ``max_velocity``); the engine refuses those that are not its own with a
        :class:`~pbsmc_robot.exceptions.ParameterError`.
        """
        ...


PLANT_ENGINES: Mapping[str, str] = MappingProxyType(
    {
        "pinocchio": "pbsmc_robot.simulation.plant:PinocchioPlant",
        "mujoco": "pbsmc_robot.simulation.mujoco_plant:MujocoPlant",
    }
)
"""The library's plant engines by name: ``module:Class`` of a :class:`RegisteredEngine`, imported when used.

``"pinocchio"`` (the default) is the library's own integration of Pinocchio's dynamics
(:class:`~pbsmc_robot.simulation.plant.PinocchioPlant`); ``"mujoco"`` is MuJoCo on the same URDF
(:class:`~pbsmc_robot.simulation.mujoco_plant.MujocoPlant`, the ``mujoco`` extra; docs/engines.md). The
``--engine`` choices of ``pbsmc simulate`` are these keys."""

DEFAULT_ENGINE = "pinocchio"
"""The engine of :func:`plant_from_shortcuts` without ``engine`` (``simulate``'s default plant is this engine's)."""


DEFAULT_MAX_VELOCITY = 1e4
"""The divergence bound of a plant without ``max_velocity`` (and the library plants' default), rad/s."""


DEFAULT_PLANT_OVERSAMPLING = 5
"""Plant steps per control period when ``plant_rate`` is not given."""


class StepperBackedPlant:
    """The run-time half shared by the library's plants: a per-run stepper set up by ``reset``.

    A subclass's ``reset`` sets ``self._stepper`` (an object with ``momentum(q, v)`` and
    ``advance(t, q, v, tau, substeps)``) and ``self.substeps``; this class answers
    :meth:`momentum` and :meth:`advance` of the :class:`Plant` protocol from it. Its
    constructor sets the actuators' ``torque_limit`` and the ``max_velocity`` bound
    (:meth:`_set_actuators`).
    """

    _stepper: Any = None
    substeps: int = 0
    torque_limit: np.ndarray | None = None
    max_velocity: float = DEFAULT_MAX_VELOCITY

    def _set_actuators(self, robot: RobotModel, torque_limit: Any, max_velocity: float) -> None:
        """Check and set ``torque_limit`` (``(nv,)`` N m, > 0, or None) and ``max_velocity`` (rad/s, > 0).

        Raises:
            ParameterError: A limit or a bound that is not positive (``inf``: no bound).
            DimensionError: A limit of another length than ``robot.nv``.
            NonFiniteError: A limit that is not finite.
        """
        if torque_limit is not None:
            limit = as_vector(torque_limit, "torque_limit", robot.nv).copy()
            if not np.all(limit > 0):
                raise ParameterError(f"torque_limit must be positive, got {limit.tolist()}")
            limit.setflags(write=False)
            self.torque_limit = limit
        bound = float(max_velocity)
        if not bound > 0.0:
            raise ParameterError(f"max_velocity must be positive (rad/s), got {max_velocity!r}")
        self.max_velocity = bound

    @property
    def stepper(self) -> Any:
        """The stepper of the run set up by the last ``reset``."""
        if self._stepper is None:
            raise ParameterError("the plant has no run yet: call reset(q0, v0, period, disturbances) first")
        return self._stepper

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, ``(nv,)`` (N m s), from the plant's own inertia."""
        return self.stepper.momentum(q, v)

    def advance(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` one control period after ``t`` under the held ``tau``, in ``substeps`` steps."""
        return self.stepper.advance(t, q, v, tau, self.substeps)


def plant_rate_value(plant_rate: float | None) -> float | None:
    """``plant_rate`` (Hz) as a float, checked; None stays None (the default oversampling).

    Raises:
        ParameterError: A rate that is not positive and finite.
    """
    if plant_rate is None:
        return None
    if not (float(plant_rate) > 0.0 and math.isfinite(float(plant_rate))):
        raise ParameterError(f"plant_rate must be positive, got {plant_rate!r}")
    return float(plant_rate)


def substeps_per_period(period: float, plant_rate: float | None) -> int:
    """Fixed plant steps per control period: ``plant_rate`` rounded up to a whole multiple of ``1 / period``.

    Default (``plant_rate=None``) :data:`DEFAULT_PLANT_OVERSAMPLING`.
    """
    if plant_rate is None:
        return DEFAULT_PLANT_OVERSAMPLING
    return max(1, math.ceil(plant_rate / (1.0 / period) - 1e-9))


def engine_class(engine: str) -> type[RegisteredEngine]:
    """The plant class registered as ``engine``.

    Raises:
        ParameterError: An unknown name (the message lists the keys of :data:`PLANT_ENGINES`).
    """
    target = PLANT_ENGINES.get(engine) if isinstance(engine, str) else None
    if target is None:
        raise ParameterError(f"engine must be one of {tuple(PLANT_ENGINES)}, got {engine!r}")
    module, name = target.split(":")
    cls: type[RegisteredEngine] = getattr(importlib.import_module(module), name)
    return cls


def plant_from_shortcuts(
    engine: str | None, arm: RobotModel, model: RobotModel | None, options: Mapping[str, Any]
) -> Plant:
    """The plant of an engine name and its options: ``engine`` (default :data:`DEFAULT_ENGINE`) on ``model``.

    ``model`` defaults to ``arm``; ``options`` are the engine's (:meth:`RegisteredEngine.from_shortcuts`).

    Raises:
        ParameterError: An unknown engine, a ``model`` that is not a RobotModel, options of another engine.
        DimensionError: A model whose ``(nq, nv)`` are not the arm's.
    """
    cls = engine_class(DEFAULT_ENGINE if engine is None else engine)
    plant_model = arm if model is None else model
    if not isinstance(plant_model, RobotModel):
        raise ParameterError(f"plant must be a RobotModel or a plant object (Plant), got {type(plant_model).__name__}")
    _check_joints(plant_model, arm)
    return cls.from_shortcuts(arm, plant_model, options)


def check_plant(plant: object, arm: RobotModel) -> Plant:
    """``plant`` if it has the members of :class:`Plant` and the arm's ``(nq, nv)``.

    Raises:
        ParameterError: A member missing (the message names it) or a ``robot`` that is not a RobotModel.
        DimensionError: A plant whose ``(nq, nv)`` are not the arm's.
    """
    missing = [name for name in PLANT_MEMBERS if not hasattr(plant, name)]
    if missing:
        raise ParameterError(
            f"plant must be a RobotModel or a plant object with {', '.join(PLANT_MEMBERS)} (Plant, "
            f"docs/engines.md); {type(plant).__name__} has no {', '.join(missing)}"
        )
    for name in ("reset", "momentum", "advance"):
        if not callable(getattr(plant, name)):
            raise ParameterError(f"the plant's {name} must be a method (Plant)")
    model = plant.robot  # type: ignore[attr-defined]
    if not isinstance(model, RobotModel):
        raise ParameterError(f"the plant's robot must be a RobotModel, got {type(model).__name__}")
    _check_joints(model, arm)
    return plant  # type: ignore[return-value]


def _check_joints(model: RobotModel, arm: RobotModel) -> None:
    if (model.nq, model.nv) != (arm.nq, arm.nv):
        raise DimensionError("plant", (arm.nq, arm.nv), (model.nq, model.nv), "(nq, nv) of the plant")
