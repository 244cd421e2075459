"""The apps' flat run options (``--engine``, ``--saturate``, a scenario's noise, ...) as the objects ``simulate`` takes.

:func:`pbsmc_robot.simulation.simulator.simulate` takes a plant object and a
:class:`~pbsmc_robot.simulation.measurement.Measurement`; the commands and studies describe a run by flat
options (a command's flags, a campaign scenario's fields). :func:`plant_and_measurement` is the one
place where those options become the two objects: the plant through the engine registry
(:func:`~pbsmc_robot.simulation.engines.plant_from_shortcuts`, the ``--engine`` names), the
measurement as ``Measurement(**options)``.
"""

from __future__ import annotations

from typing import Any

from pbsmc_robot.model import RobotModel
from pbsmc_robot.simulation.engines import Plant, plant_from_shortcuts
from pbsmc_robot.simulation.measurement import Measurement

PLANT_OPTIONS = ("integrator", "plant_rate", "scipy_method", "rtol", "atol", "mujoco_integrator", "mujoco_options")
"""The plant options :func:`plant_and_measurement` hands to the engine (``from_shortcuts``), by name."""

MEASUREMENT_OPTIONS = ("sensor", "feedback", "noise_q", "noise_p", "noise_v", "seed", "faults", "observer",
                       "latency_policy")  # fmt: skip
"""The options :func:`plant_and_measurement` hands to :class:`~.measurement.Measurement`, by name."""


def plant_and_measurement(
    robot: RobotModel,
    model: RobotModel | None = None,
    *,
    engine: str | None = None,
    saturate: bool = False,
    **options: Any,
) -> tuple[Plant, Measurement]:
    """The plant and the measurement of a run described by flat options.

    Args:
        robot: The controller's arm.
        model: The plant's model (the arm, or a copy with model error); default ``robot``.
        engine: A name of :data:`~pbsmc_robot.simulation.engines.PLANT_ENGINES` (default ``"pinocchio"``).
        saturate: Clip the torque to ``robot.effort_limit`` (the plant's ``torque_limit``).
        **options: :data:`PLANT_OPTIONS` (to the engine) and :data:`MEASUREMENT_OPTIONS` (to the
            Measurement); None values are left out (the object's default).

    Returns:
        ``(plant, measurement)`` for ``simulate(controller, T, plant=plant, measurement=measurement)``.

    Raises:
        ParameterError: An unknown option (the message lists both sets), an unknown engine, an
            option of another engine, or what the Measurement refuses.
        DimensionError: A model with other joints than the arm.
    """
    from pbsmc_robot.exceptions import ParameterError

    unknown = sorted(set(options) - set(PLANT_OPTIONS) - set(MEASUREMENT_OPTIONS))
    if unknown:
        raise ParameterError(
            f"unknown run options {unknown}: plant options are {PLANT_OPTIONS}, "
            f"measurement options {MEASUREMENT_OPTIONS}"
        )
    given = {name: value for name, value in options.items() if value is not None}
    plant_options = {name: value for name, value in given.items() if name in PLANT_OPTIONS}
    if saturate:
        plant_options["torque_limit"] = robot.effort_limit
    plant = plant_from_shortcuts(engine, robot, model, plant_options)
    measurement = Measurement(**{name: value for name, value in given.items() if name in MEASUREMENT_OPTIONS})
    return plant, measurement
