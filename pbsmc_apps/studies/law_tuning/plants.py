"""The seeded set of perturbed plants every candidate of ``pbsmc tune`` runs on.

:class:`Uncertainty` is the range of what is not known on the real arm: a payload at the end
effector (kg) and a factor on the URDF joint damping (friction). :func:`draw_samples` turns it
into ``n`` :class:`PlantSample`: sample i gets its own seed, ``SeedSequence(seed).spawn(n)[i]``
as a 32-bit integer, and draws from ``numpy.random.default_rng(that seed)`` a payload uniform in
the payload range and one friction factor per joint, uniform in the friction range. The same
seed gives the same plants on any machine; each sample's seed travels with its tasks (it also
seeds the measurement noise of the run), so no task depends on another or on shared state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel

DEFAULT_PAYLOAD_FRACTION = 0.2
"""Default payload range: 0 to this fraction of the arm's mass (the campaign's "payload +20%"; 3.5 kg on the Panda)."""
DEFAULT_FRICTION_SCALE = (0.5, 2.0)
"""Default range of the factor on the URDF damping of each joint."""


def arm_mass(robot: RobotModel) -> float:
    """Total mass of the arm's bodies, kg."""
    return float(sum(inertia.mass for inertia in robot.model.inertias))


def _range(values: tuple[float, float], name: str, unit: str) -> tuple[float, float]:
    low, high = (float(v) for v in values)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
        raise ParameterError(f"{name} must be a range 0 <= low <= high{unit}, got {values!r}")
    return low, high


@dataclass(frozen=True)
class Uncertainty:
    """What the plant may differ by from the controller's model.

    Attributes:
        payload: ``(low, high)``, kg: point mass at the end-effector frame.
        friction_scale: ``(low, high)``: factor on each joint's URDF damping, drawn per joint.

    Raises:
        ParameterError: A range that is not ``0 <= low <= high`` and finite.
    """

    payload: tuple[float, float]
    friction_scale: tuple[float, float] = DEFAULT_FRICTION_SCALE

    def __post_init__(self) -> None:
        object.__setattr__(self, "payload", _range(self.payload, "payload", " kg"))
        object.__setattr__(self, "friction_scale", _range(self.friction_scale, "friction scale", ""))

    @classmethod
    def default(cls, robot: RobotModel) -> Uncertainty:
        """Payload 0 to :data:`DEFAULT_PAYLOAD_FRACTION` of the arm's mass, friction x0.5 to x2."""
        return cls((0.0, DEFAULT_PAYLOAD_FRACTION * arm_mass(robot)), DEFAULT_FRICTION_SCALE)

    def as_dict(self) -> dict[str, list[float]]:
        """``payload`` (kg) and ``friction_scale`` ranges, JSON-ready."""
        return {"payload": list(self.payload), "friction_scale": list(self.friction_scale)}


@dataclass(frozen=True)
class PlantSample:
    """One perturbed plant: what :func:`pbsmc_robot.simulation.perturbed_model` gets.

    Attributes:
        index: Position in the sample set, 0-based.
        seed: The sample's own seed (32-bit): its draws and its measurement noise.
        payload: Point mass at the end effector, kg.
        friction_scale: Factor on each joint's URDF damping, ``(nv,)`` as a tuple.
    """

    index: int
    seed: int
    payload: float
    friction_scale: tuple[float, ...]

    def plant(self, robot: RobotModel) -> RobotModel:
        """``robot`` with this sample's payload and friction (a new model; ``robot`` is not changed)."""
        from pbsmc_robot.simulation import perturbed_model

        return perturbed_model(robot, payload=self.payload, friction_scale=np.asarray(self.friction_scale),
                               name=f"{robot.name} (sample {self.index})")  # fmt: skip

    def as_dict(self) -> dict[str, object]:
        """Index, seed, payload (kg) and friction factors, JSON-ready."""
        return {"index": self.index, "seed": self.seed, "payload": self.payload,
                "friction_scale": list(self.friction_scale)}  # fmt: skip


def sample_seeds(seed: int, n: int) -> list[int]:
    """The ``n`` samples' own seeds: ``SeedSequence(seed).spawn(n)``, each as one 32-bit integer."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(n)]


def draw_samples(uncertainty: Uncertainty, n: int, nv: int, seed: int = 0) -> list[PlantSample]:
    """``n`` plants drawn uniformly from ``uncertainty`` for an arm of ``nv`` joints (module docstring).

    Raises:
        ParameterError: ``n < 1``, ``nv < 1`` or a negative seed.
    """
    if n < 1 or nv < 1:
        raise ParameterError(f"need at least one sample and one joint, got samples={n!r}, nv={nv!r}")
    if seed < 0:
        raise ParameterError(f"seed must be >= 0, got {seed!r}")
    samples = []
    for index, own in enumerate(sample_seeds(seed, n)):
        rng = np.random.default_rng(own)
        payload = float(rng.uniform(*uncertainty.payload))
        friction = tuple(float(x) for x in rng.uniform(*uncertainty.friction_scale, size=nv))
        samples.append(PlantSample(index, own, payload, friction))
    return samples
