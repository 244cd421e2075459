"""The seeded sets of perturbed plants every candidate of ``pbsmc tune`` runs on (tuning and validation).

:class:`Uncertainty` is the range of what is not known on the real arm: a payload at the end
effector (kg), a factor on the URDF joint damping, every link's mass, CoM and rotational inertia
(a relative error of size e per body, drawn physically consistent:
:func:`pbsmc_robot.simulation.inertia_error.perturb_inertia`), rotor inertia (armature, kg m^2,
added to the URDF's), viscous joint damping (N m s/rad, added to the URDF's), and a factor on the
arm's dry (Coulomb/Stribeck) friction, which a URDF does not carry
(:func:`~pbsmc_apps.studies.campaign.joint_friction.arm_friction`: a sourced table per arm, else a
generic rule). :meth:`Uncertainty.default` is ``pbsmc tune``'s default (docs/tuning.md, "Plants":
the sizes and their sources).

:func:`draw_samples` turns it into ``n`` :class:`PlantSample`: sample i gets its own seed,
``SeedSequence(seed).spawn(n)[i]`` as a 32-bit integer (:func:`sample_seeds`), and draws from
``numpy.random.default_rng(that seed)``, in this order: a payload uniform in the payload range, one
damping factor per joint uniform in its range, every joint body's inertial error
(:func:`~pbsmc_robot.simulation.inertia_error.draw_link_inertias` on the same generator), one
armature per joint, one added damping per joint, each uniform in its range, and last one Coulomb
factor per joint; a part whose range is 0 (link error 0, armature or damping range ``(0, 0)``, no
Coulomb range) draws nothing and leaves the plant the URDF's there. The same seed gives the same plants on any
machine; each sample's seed travels with its tasks (it also seeds the measurement noise of the run),
so no task depends on another or on shared state.

The validation plants (:func:`validation_seeds`) come from another branch of the same seed,
``SeedSequence(seed, spawn_key=(VALIDATION_STREAM,)).spawn(n)``, never one of the tuning's seeds,
and from the ranges :meth:`Uncertainty.widened` by a factor w: every error about its nominal value
(the controller's model: payload 0, damping factor 1, link error 0, armature and damping added 0,
Coulomb factor 0) is w times as large, ``x -> n + w (x - n)`` on both ends of a range, clipped at 0
where a value cannot be negative; the link error size becomes ``w e``, at most
:data:`~pbsmc_robot.simulation.inertia_error.MAX_RELATIVE_ERROR` (0.9, so that a mass factor
``1 - e`` stays >= 0.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pbsmc_apps.studies.campaign.joint_friction import ArmFriction
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel

DEFAULT_PAYLOAD_FRACTION = 0.2
"""Default payload range: 0 to this fraction of the arm's mass (the campaign's "payload +20%"; 3.5 kg on the Panda)."""
DEFAULT_FRICTION_SCALE = (0.5, 2.0)
"""Default range of the factor on the URDF damping of each joint."""
DEFAULT_LINK_ERROR = 0.3
"""Default relative error of every link's mass, CoM (in radii of gyration) and rotational inertia (docs/tuning.md)."""
DEFAULT_ARMATURE = (0.0, 0.15)
"""Default range of the rotor inertia added to each joint, kg m^2 (docs/tuning.md, "Plants": its sources)."""
DEFAULT_DAMPING = (0.0, 1.5)
"""Default range of the viscous damping added to each joint, N m s/rad (docs/tuning.md)."""
DEFAULT_COULOMB_SCALE = (0.0, 0.0)
"""Default range of the factor on the arm's table of dry friction: none."""
DEFAULT_VALIDATION_WIDENING = 1.5
"""Default factor on every model error of the validation plants (:meth:`Uncertainty.widened`)."""
VALIDATION_STREAM = 0x76616C  # "val"
"""The spawn key of the validation plants' branch of the seed (:func:`validation_seeds`)."""


def arm_mass(robot: RobotModel) -> float:
    """Total mass of the arm's bodies, kg."""
    return float(sum(inertia.mass for inertia in robot.model.inertias))


def _range(values: tuple[float, float], name: str, unit: str) -> tuple[float, float]:
    low, high = (float(v) for v in values)
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
        raise ParameterError(f"{name} must be a range 0 <= low <= high{unit}, got {values!r}")
    return low, high


def _widen(values: tuple[float, float], nominal: float, factor: float) -> tuple[float, float]:
    """``x -> nominal + factor (x - nominal)`` on both ends, clipped at 0."""
    return tuple(max(0.0, nominal + factor * (x - nominal)) for x in values)  # type: ignore[return-value]


@dataclass(frozen=True)
class Uncertainty:
    """What the plant may differ by from the controller's model (the fields' defaults: no error but the payload).

    Attributes:
        payload: ``(low, high)``, kg: point mass at the end-effector frame.
        friction_scale: ``(low, high)``: factor on each joint's URDF damping, drawn per joint.
        coulomb_scale: ``(low, high)``: factor on each joint's dry friction :math:`F_c, F_s` of the
            arm's table, drawn per joint; ``(0, 0)``: no dry friction.
        link_error: Relative error size e of every link's mass, CoM and rotational inertia,
            ``0 <= e <= 0.9`` (:func:`~pbsmc_robot.simulation.inertia_error.perturb_inertia`); 0: the URDF's.
        armature: ``(low, high)``, kg m^2: rotor inertia added to each joint, drawn per joint.
        damping: ``(low, high)``, N m s/rad: viscous damping added to each joint, drawn per joint.

    Raises:
        ParameterError: A range that is not ``0 <= low <= high`` and finite, or a link error out of range.
    """

    payload: tuple[float, float]
    friction_scale: tuple[float, float] = (1.0, 1.0)
    coulomb_scale: tuple[float, float] = DEFAULT_COULOMB_SCALE
    link_error: float = 0.0
    armature: tuple[float, float] = (0.0, 0.0)
    damping: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        from pbsmc_robot.simulation.inertia_error import MAX_RELATIVE_ERROR

        set_ = object.__setattr__
        set_(self, "payload", _range(self.payload, "payload", " kg"))
        set_(self, "friction_scale", _range(self.friction_scale, "friction scale", ""))
        set_(self, "coulomb_scale", _range(self.coulomb_scale, "coulomb scale", ""))
        set_(self, "armature", _range(self.armature, "armature", " kg m^2"))
        set_(self, "damping", _range(self.damping, "damping", " N m s/rad"))
        e = float(self.link_error)
        if not (0.0 <= e <= MAX_RELATIVE_ERROR):
            raise ParameterError(f"the link error must lie in [0, {MAX_RELATIVE_ERROR:g}], got {self.link_error!r}")
        set_(self, "link_error", e)

    @property
    def uses_table(self) -> bool:
        """Whether the plants draw dry friction from the arm's table (a Coulomb range above 0)."""
        return self.coulomb_scale[1] > 0.0

    @classmethod
    def default(cls, robot: RobotModel) -> Uncertainty:
        """``pbsmc tune``'s default ranges (the ``DEFAULT_*`` constants of this module; docs/tuning.md).

        Payload 0 to 20% of the arm's mass, damping x0.5 to x2, links +-30%, armature 0 to 0.15 kg m^2 and
        damping 0 to 1.5 N m s/rad added per joint, no dry friction.
        """
        return cls((0.0, DEFAULT_PAYLOAD_FRACTION * arm_mass(robot)), DEFAULT_FRICTION_SCALE, DEFAULT_COULOMB_SCALE,
                   DEFAULT_LINK_ERROR, DEFAULT_ARMATURE, DEFAULT_DAMPING)  # fmt: skip

    def widened(self, factor: float) -> Uncertainty:
        """Every model error ``factor`` times as large about its nominal value (module docstring).

        Raises:
            ParameterError: A factor below 1 or not finite.
        """
        from pbsmc_robot.simulation.inertia_error import MAX_RELATIVE_ERROR

        w = float(factor)
        if not (w >= 1.0 and math.isfinite(w)):
            raise ParameterError(f"the validation widening must be a finite factor >= 1, got {factor!r}")
        return replace(
            self, payload=_widen(self.payload, 0.0, w), friction_scale=_widen(self.friction_scale, 1.0, w),
            coulomb_scale=_widen(self.coulomb_scale, 0.0, w), link_error=min(w * self.link_error, MAX_RELATIVE_ERROR),
            armature=_widen(self.armature, 0.0, w), damping=_widen(self.damping, 0.0, w),
        )  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        """The ranges by name (``payload`` kg, ``armature`` kg m^2, ``damping`` N m s/rad), JSON-ready."""
        return {"payload": list(self.payload), "friction_scale": list(self.friction_scale),
                "link_error": self.link_error, "armature": list(self.armature), "damping": list(self.damping),
                "coulomb_scale": list(self.coulomb_scale)}  # fmt: skip


@dataclass(frozen=True)
class PlantSample:
    """One perturbed plant: what :func:`pbsmc_robot.simulation.model_error.perturbed_model` gets.

    Attributes:
        index: Position in the sample set, 0-based.
        seed: The sample's own seed (32-bit): its draws and its measurement noise.
        payload: Point mass at the end effector, kg.
        friction_scale: Factor on each joint's URDF damping, ``(nv,)`` as a tuple.
        links: Each joint body's 10 inertial parameters (``pin.Inertia.toDynamicParameters``: m, m c, the
            rotational inertia at the body's origin), ``(njoints - 1, 10)`` as tuples; ``()``: the URDF's.
        armature: Rotor inertia added to each joint ``(nv,)``, kg m^2 (``()``: none).
        damping: Viscous damping added to each joint ``(nv,)``, N m s/rad (``()``: none).
        coulomb_scale: Factor on each joint's table dry friction ``(nv,)`` (``()``: none).
        table: The arm's dry friction the factors multiply (None: the sample has none).
    """

    index: int
    seed: int
    payload: float
    friction_scale: tuple[float, ...]
    links: tuple[tuple[float, ...], ...] = ()
    armature: tuple[float, ...] = ()
    damping: tuple[float, ...] = ()
    coulomb_scale: tuple[float, ...] = ()
    table: ArmFriction | None = None

    def dry_options(self) -> dict[str, Any]:
        """The dry friction keywords of :func:`~pbsmc_robot.simulation.model_error.perturbed_model` ({}: none)."""
        if self.table is None:
            return {}
        options = self.table.plant_options(self.coulomb_scale or 0.0, 0.0)
        return options

    def plant(self, robot: RobotModel) -> RobotModel:
        """``robot`` with this sample's payload, damping, link inertias, armature and dry friction (a new model)."""
        from pbsmc_robot.simulation.inertia_error import inertias_from_parameters
        from pbsmc_robot.simulation.model_error import perturbed_model

        return perturbed_model(
            robot, payload=self.payload, friction_scale=np.asarray(self.friction_scale),
            damping=np.asarray(self.damping) if self.damping else None,
            inertias=inertias_from_parameters(self.links) if self.links else None,
            armature=np.asarray(self.armature) if self.armature else None,
            name=f"{robot.name} (sample {self.index})", **self.dry_options(),
        )  # fmt: skip

    def mass_factors(self, robot: RobotModel) -> tuple[float, ...]:
        """Each joint body's mass over the URDF's (1.0 for a massless body, and without link errors)."""
        nominal = [robot.model.inertias[i].mass for i in range(1, robot.model.njoints)]
        if not self.links:
            return tuple(1.0 for _ in nominal)
        return tuple(p[0] / m if m > 0 else 1.0 for p, m in zip(self.links, nominal, strict=True))

    def as_dict(self) -> dict[str, object]:
        """Index, seed, payload (kg), damping factors, link parameters, armature and damping, dry friction; JSON-ready.

        ``links`` are the bodies' 10 parameters (:attr:`links`); ``armature`` (kg m^2) and ``damping``
        (N m s/rad) are what is added per joint; with a Coulomb range, ``coulomb`` and ``static`` (N m) are the
        plant's dry friction per joint (the table's times the factors).
        """
        doc: dict[str, object] = {"index": self.index, "seed": self.seed, "payload": self.payload,
                                  "friction_scale": list(self.friction_scale),
                                  "links": [list(p) for p in self.links], "armature": list(self.armature),
                                  "damping": list(self.damping)}  # fmt: skip
        if self.table is not None:
            options = self.dry_options()
            zeros = [0.0] * self.table.nv
            doc |= {
                "coulomb_scale": list(self.coulomb_scale),
                "coulomb": [float(x) for x in options["coulomb"]] if "coulomb" in options else zeros,
                "static": [float(x) for x in options["stribeck"]] if "stribeck" in options else zeros,
            }
        return doc


def sample_seeds(seed: int, n: int) -> list[int]:
    """The ``n`` samples' own seeds: ``SeedSequence(seed).spawn(n)``, each as one 32-bit integer."""
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(seed).spawn(n)]


def validation_seeds(seed: int, n: int, avoid: Sequence[int] = ()) -> list[int]:
    """``n`` seeds of the validation plants: ``SeedSequence(seed, spawn_key=(VALIDATION_STREAM,))``'s children.

    A child whose 32-bit seed is in ``avoid`` (the tuning's seeds) or repeats is skipped, so no validation
    plant shares a seed with a tuning plant.
    """
    root = np.random.SeedSequence(seed, spawn_key=(VALIDATION_STREAM,))
    taken = {int(s) for s in avoid}
    out: list[int] = []
    while len(out) < n:
        for child in root.spawn(n - len(out)):
            value = int(child.generate_state(1)[0])
            if value not in taken:
                taken.add(value)
                out.append(value)
    return out


def draw_samples(
    uncertainty: Uncertainty,
    n: int,
    robot: RobotModel,
    seed: int = 0,
    table: ArmFriction | None = None,
    *,
    seeds: Sequence[int] | None = None,
) -> list[PlantSample]:
    """``n`` plants drawn uniformly from ``uncertainty`` for ``robot`` (module docstring).

    Args:
        uncertainty: The ranges.
        n: Number of plants.
        robot: The nominal arm (its joints and its bodies' inertias).
        seed: Seed of the draws.
        table: The arm's dry friction
            (:func:`~pbsmc_apps.studies.campaign.joint_friction.arm_friction`), which the Coulomb factors
            multiply; needed when that range is above 0, ignored otherwise.
        seeds: The samples' own seeds (default :func:`sample_seeds` of ``seed``; the validation's:
            :func:`validation_seeds`), ``n`` of them.

    Raises:
        ParameterError: ``n < 1``, a negative seed, ``seeds`` not ``n`` long, or a Coulomb range above 0
            without a ``table`` of the arm's joints.
    """
    from pbsmc_robot.simulation.inertia_error import draw_link_inertias, inertia_parameters

    nv = robot.nv
    if n < 1:
        raise ParameterError(f"need at least one sample, got samples={n!r}")
    if seed < 0:
        raise ParameterError(f"seed must be >= 0, got {seed!r}")
    own_seeds = sample_seeds(seed, n) if seeds is None else [int(s) for s in seeds]
    if len(own_seeds) != n:
        raise ParameterError(f"{len(own_seeds)} seeds for {n} samples")
    if not uncertainty.uses_table:
        table = None
    elif table is None or table.nv != nv:
        got = "none" if table is None else f"one of {table.nv} joints"
        raise ParameterError(f"a Coulomb range needs the arm's friction table of {nv} joints, got {got}")
    u = uncertainty
    samples = []
    for index, own in enumerate(own_seeds):
        rng = np.random.default_rng(own)
        payload = float(rng.uniform(*u.payload))
        friction = tuple(float(x) for x in rng.uniform(*u.friction_scale, size=nv))
        links = inertia_parameters(draw_link_inertias(robot, u.link_error, rng)) if u.link_error > 0 else ()
        armature = tuple(float(x) for x in rng.uniform(*u.armature, size=nv)) if u.armature[1] > 0 else ()
        damping = tuple(float(x) for x in rng.uniform(*u.damping, size=nv)) if u.damping[1] > 0 else ()
        coulomb = tuple(float(x) for x in rng.uniform(*u.coulomb_scale, size=nv)) if table is not None else ()
        samples.append(PlantSample(index, own, payload, friction, links, armature, damping, coulomb, table))
    return samples
