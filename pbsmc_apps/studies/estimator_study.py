r"""Which estimate a law should run on under delay and model error: none, ``eso`` or ``kinematic``.

The plants are the held-out validation family of ``pbsmc tune`` (:func:`plants`): ``n`` samples
of ``Uncertainty.default(robot).widened(1.5)`` drawn by
:func:`~pbsmc_apps.studies.law_tuning.plants.draw_samples` (seed ``--seed``, default 0): payload 0
to 30% of the arm's mass, the URDF damping x0.25 to x2.5 per joint, every link's mass, CoM and
rotational inertia +-45%, armature 0 to 0.225 kg m^2 and viscous damping 0 to 2.25 N m s/rad added
per joint (docs/tuning.md, "Plants"). The controllers keep the URDF model: the implicit PBSMC law
(``r = 1``, ``k = 10``, ``K = K_0`` the gain search's, its own torque-rate limit 999.999 N m/s, the
tuner's :func:`~pbsmc_apps.studies.law_tuning.evaluate.law_rate_limit` of 1000) at two settings,
``h' = h, alpha = 0.6`` and ``h' = 5 h, alpha = 0.3``, and computed torque with the momentum
observer (``ct-gmo``, w = 20 and 40 rad/s, K_O = 10 w), built as ``pbsmc tune`` builds them
(:class:`~pbsmc_apps.studies.law_tuning.TuningSetup`). Each runs through the arm's sensor preset
(Panda ``"franka-like"`` at 1 kHz, UR5 ``"ur-like"`` at 500 Hz) with velocity feedback and the
library's default latency policy (``"predict"``), started at rest on the trajectory, with no
estimator, with ``eso`` (model-based) and with ``kinematic`` (model-free, docs/observer.md).
Measured: the joint RMSE over ``t > 1 s``, ``sqrt(mean_{k, i} e_{k,i}^2)`` (rad), its worst case
over the plants, the count of runs that diverged, and the peak torque rate
``max |tau_{k+1} - tau_k| / h``.

Run: ``python -m pbsmc_apps.studies.estimator_study`` (``--duration 2 --plants 2`` for a short
budget; ``--json PATH`` writes every run's record).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from pbsmc_robot.model import RobotModel

ARMS = {"panda": ("franka-like", 1000.0), "ur5": ("ur-like", 500.0)}
"""The arms measured: sensor preset and control rate (Hz)."""
ESTIMATORS = ("none", "eso", "kinematic")
"""The estimators compared (names of :data:`pbsmc_robot.observers.state.OBSERVERS`)."""
RATE_LIMIT = 1000.0
"""The torque-rate limit, N m/s: the laws run at ``law_rate_limit(RATE_LIMIT)`` = 999.999 N m/s (as ``pbsmc tune``)."""
SETTLE = 1.0
"""The RMSE is taken over t > SETTLE s."""
WIDENING = 1.5
"""The factor on ``Uncertainty.default``'s errors: ``pbsmc tune``'s validation family (its default widening)."""


@dataclass(frozen=True)
class RunRecord:
    """One run: arm, controller, estimator, plant; its status and measures (nan where none)."""

    arm: str
    controller: str
    estimator: str
    plant: int
    status: str
    t_end: float
    rmse: float
    peak_torque_rate: float


def plants(robot: RobotModel, count: int, seed: int = 0) -> list[RobotModel]:
    """``count`` plants of the validation family (module docstring): ``draw_samples(..., seed)[j].plant(robot)``.

    Raises:
        ParameterError: ``count < 1`` or a negative seed.
    """
    return [sample.plant(robot) for sample in plant_samples(robot, count, seed)]


def plant_samples(robot: RobotModel, count: int, seed: int = 0) -> list[Any]:
    """The :class:`~pbsmc_apps.studies.law_tuning.plants.PlantSample` of :func:`plants` (their seeds and draws)."""
    from pbsmc_apps.studies.law_tuning.plants import Uncertainty, draw_samples

    return draw_samples(Uncertainty.default(robot).widened(WIDENING), count, robot, seed)


def load_arm(name: str) -> RobotModel:
    """The Panda (fingers locked) or the UR5 of example-robot-data."""
    from pbsmc_robot.model import RobotModel

    if name == "panda":
        return RobotModel.from_example_robot_data("panda", lock_grippers=True)
    return RobotModel.from_example_robot_data(name)


def controllers(robot: RobotModel, sensor: str, rate: float, duration: float) -> tuple[Any, dict[str, Any]]:
    """The setup and the four controllers' candidates by label (module docstring)."""
    from pbsmc_apps.studies.defaults import default_joint_trajectory
    from pbsmc_apps.studies.gain_cache import cached_default_gains
    from pbsmc_apps.studies.law_tuning import TuningSetup
    from pbsmc_apps.studies.law_tuning.candidates import Candidate
    from pbsmc_apps.studies.law_tuning.evaluate import law_rate_limit
    from pbsmc_apps.studies.law_tuning.families import BaselineCandidate

    trajectory, box = default_joint_trajectory(robot)
    gains = cached_default_gains(robot, box, factor="symmetric", control_rate=rate)
    print(f"{robot.name}: {gains.line()}", file=sys.stderr, flush=True)
    setup = TuningSetup(robot, trajectory, trajectory(0.0)[0], gains.K, gains.factor, duration, rate, sensor,
                        False, law_rate_limit(RATE_LIMIT))  # fmt: skip
    candidates = {
        "pbsmc h'=h alpha=0.6": Candidate(1.0, 10.0, 1.0, 0.6, BANDWIDTH_SCALE),
        "pbsmc h'=5h alpha=0.3": Candidate(1.0, 10.0, 5.0, 0.3, BANDWIDTH_SCALE),
        "ct-gmo w=20": BaselineCandidate("ct-gmo", 20.0, 10.0),
        "ct-gmo w=40": BaselineCandidate("ct-gmo", 40.0, 10.0),
    }
    return setup, candidates


BANDWIDTH_SCALE = 1.0
"""b of the PBSMC settings: K = b K_0 (the choice of ``pbsmc tune`` with Coulomb friction and armature)."""


def run_one(setup: Any, candidate: Any, plant: RobotModel, estimator: Any) -> tuple[str, float, float, float]:
    """``(status, t_end, RMSE over t > SETTLE, peak torque rate)`` of one run (nan RMSE if it ended before)."""
    from pbsmc_apps.studies.simulation_options import plant_and_measurement
    from pbsmc_robot.simulation.simulator import simulate

    controller = setup.controller(candidate)
    plant_object, measurement = plant_and_measurement(
        setup.robot, plant, feedback="velocity", sensor=setup.sensor, observer=estimator
    )
    result = simulate(
        controller, setup.duration, q0=setup.q0, v0=setup.trajectory(0.0)[1], plant=plant_object,
        measurement=measurement,
    )  # fmt: skip
    late = result.t > SETTLE
    full = result.status == "ok"
    rmse = float(np.sqrt(np.mean(result.tracking_error[late] ** 2))) if full and late.any() else math.nan
    rate = float(np.max(np.abs(np.diff(result.tau, axis=0)))) / setup.control_period if len(result.t) > 1 else math.nan
    return result.status, float(result.t[-1]), rmse, rate


def measure(
    arms: Sequence[str],
    n_plants: int,
    duration: float,
    estimators: Sequence[Any] = ESTIMATORS,
    seed: int = 0,
    sensor: str | None = None,
) -> list[RunRecord]:
    """Every arm x controller x estimator x plant (module docstring); one record each.

    ``sensor``: a sensor preset for every arm instead of each arm's own (:data:`ARMS`), e.g. ``"ideal"``.
    """
    records: list[RunRecord] = []
    for arm in arms:
        robot = load_arm(arm)
        own, rate = ARMS[arm]
        setup, candidates = controllers(robot, own if sensor is None else sensor, rate, duration)
        arm_plants = plants(robot, n_plants, seed)
        for label, candidate in candidates.items():
            for estimator in estimators:
                name = estimator if isinstance(estimator, str) else label_of(estimator)
                observer = None if estimator == "none" else estimator
                for j, plant in enumerate(arm_plants):
                    status, t_end, rmse, peak = run_one(setup, candidate, plant, observer)
                    records.append(RunRecord(arm, label, name, j, status, t_end, rmse, peak))
                    print(f"{arm} {label} {name} plant {j}: {status} t_end {t_end:.3f} s, RMSE {rmse:.3g} rad, "
                          f"peak rate {peak:.4g} N m/s", file=sys.stderr, flush=True)  # fmt: skip
    return records


def label_of(estimator: Any) -> str:
    """``kinematic order=N w=W`` for a :class:`~pbsmc_robot.observers.kinematic.KinematicObserver` off the table."""
    w = "1/h" if estimator.bandwidth is None else f"{estimator.bandwidth:g}"
    return f"kinematic order={estimator.order} w={w}"


def worse_than_none(records: Sequence[RunRecord]) -> list[RunRecord]:
    """The runs with an estimator that did worse than the same law on the same plant without one.

    Worse: it diverged where the run without an estimator finished, or both finished and its RMSE is larger.
    """
    plain = {(r.arm, r.controller, r.plant): r for r in records if r.estimator == "none"}
    out = []
    for r in records:
        base = plain.get((r.arm, r.controller, r.plant))
        if r.estimator == "none" or base is None or base.status != "ok":
            continue
        if r.status != "ok" or r.rmse > base.rmse:
            out.append(r)
    return out


def worst(records: Sequence[RunRecord]) -> float:
    """The worst RMSE of a set of runs: inf if any did not finish."""
    return max((r.rmse if r.status == "ok" else math.inf) for r in records)


def table(records: Sequence[RunRecord]) -> str:
    """A markdown table per arm and controller (rows) and estimator (columns).

    A cell: the worst RMSE over the plants that finished (rad), the peak torque rate over them (N m/s) in
    parentheses, and how many of the runs diverged; ``k of n diverged`` when none finished.
    """
    names = list(dict.fromkeys(r.estimator for r in records))
    lines = ["| arm | controller | " + " | ".join(names) + " |", "| --- | --- |" + " --- |" * len(names)]
    for arm in dict.fromkeys(r.arm for r in records):
        for label in dict.fromkeys(r.controller for r in records if r.arm == arm):
            cells = []
            for name in names:
                runs = [r for r in records if r.arm == arm and r.controller == label and r.estimator == name]
                done = [r for r in runs if r.status == "ok"]
                lost = len(runs) - len(done)
                if not done:
                    cells.append(f"{lost} of {len(runs)} diverged (first at {min(r.t_end for r in runs):.2f} s)")
                    continue
                cell = f"{worst(done):.3g} ({max(r.peak_torque_rate for r in done):.4g})"
                cells.append(cell + (f", {lost} of {len(runs)} diverged" if lost else ""))
            lines.append(f"| {arm} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


@dataclass(frozen=True)
class Against:
    """An estimator against no estimator, for one arm and law, plant by plant (:func:`against_none`).

    Attributes:
        arm, controller, estimator: What was compared.
        worst_ratio: The largest ``RMSE(estimator) / RMSE(none)`` over the plants where both finished (nan: none).
        worse: Plants where both finished and the estimator's RMSE is the larger.
        lost: Plants where it diverged and the run without an estimator finished.
        saved: Plants where it finished and the run without an estimator diverged.
    """

    arm: str
    controller: str
    estimator: str
    worst_ratio: float
    worse: int
    lost: int
    saved: int


def against_none(records: Sequence[RunRecord]) -> list[Against]:
    """Every estimator against none on the same arm, law and plant (records without their ``none`` run are skipped)."""
    plain = {(r.arm, r.controller, r.plant): r for r in records if r.estimator == "none"}
    groups: dict[tuple[str, str, str], list[tuple[RunRecord, RunRecord]]] = {}
    for r in records:
        base = plain.get((r.arm, r.controller, r.plant))
        if r.estimator != "none" and base is not None:
            groups.setdefault((r.arm, r.controller, r.estimator), []).append((r, base))
    out = []
    for (arm, label, name), pairs in groups.items():
        both = [(r, b) for r, b in pairs if r.status == "ok" and b.status == "ok"]
        ratio = max((r.rmse / b.rmse for r, b in both), default=math.nan)
        worse = sum(1 for r, b in both if r.rmse > b.rmse)
        lost = sum(1 for r, b in pairs if r.status != "ok" and b.status == "ok")
        saved = sum(1 for r, b in pairs if r.status == "ok" and b.status != "ok")
        out.append(Against(arm, label, name, ratio, worse, lost, saved))
    return out


def against_table(records: Sequence[RunRecord]) -> str:
    """:func:`against_none` as a markdown table."""
    lines = ["| arm | controller | estimator | worst RMSE ratio | worse | diverged where none finished | "
             "finished where none diverged |", "| --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for a in against_none(records):
        lines.append(f"| {a.arm} | {a.controller} | {a.estimator} | {a.worst_ratio:.3g} | {a.worse} | {a.lost} | "
                     f"{a.saved} |")  # fmt: skip
    return "\n".join(lines)


@dataclass(frozen=True)
class Choice:
    """The estimate chosen for one law (:func:`choose`).

    Attributes:
        controller: The law's label.
        estimator: The chosen estimator's name; ``"none"`` when no estimator meets the requirement.
        admissible: The estimators never worse than none on any plant of any arm (:func:`worse_than_none`).
        diverged: Runs of the chosen estimate that diverged, over every arm's plants.
        worst_rmse: Its worst RMSE over the runs that finished, rad (nan if none did).
    """

    controller: str
    estimator: str
    admissible: tuple[str, ...]
    diverged: int
    worst_rmse: float


def choose(records: Sequence[RunRecord]) -> list[Choice]:
    """Per law: of the estimators never worse than none on any plant of any arm, the best.

    Best: the fewest diverged runs, then the lowest worst RMSE over the runs that finished. Without such
    an estimator the choice is ``"none"`` (its :attr:`Choice.admissible` is empty).
    """
    worse = {(r.controller, r.estimator) for r in worse_than_none(records)}
    out = []
    for label in dict.fromkeys(r.controller for r in records):
        runs = [r for r in records if r.controller == label]
        names = [n for n in dict.fromkeys(r.estimator for r in runs) if n != "none"]
        admissible = tuple(n for n in names if (label, n) not in worse)
        scores = {}
        for name in ("none", *admissible):
            own = [r for r in runs if r.estimator == name]
            done = [r for r in own if r.status == "ok"]
            scores[name] = (len(own) - len(done), worst(done) if done else math.nan)
        best = min(admissible, key=lambda n: (scores[n][0], np.nan_to_num(scores[n][1], nan=math.inf)), default="none")
        out.append(Choice(label, best, admissible, *scores[best]))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring); prints the table, returns 0."""
    from pbsmc_robot.observers.kinematic import KinematicObserver

    parser = argparse.ArgumentParser(prog="python -m pbsmc_apps.studies.estimator_study", description=__doc__)
    parser.add_argument("--arms", default="panda,ur5", help="comma-separated: panda, ur5 (default both)")
    parser.add_argument("--plants", type=int, default=6, help="validation-family plants per arm (default 6)")
    parser.add_argument("--duration", type=float, default=5.0, help="run length, s (default 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of draw_samples (default 0)")
    parser.add_argument("--kinematic", default="",
                        help="comma-separated ORDER:W (2 or 3; rad/s or 1/h): also run KinematicObserver(order=ORDER, "
                        "bandwidth=W) for each")  # fmt: skip
    parser.add_argument("--sensor", default=None, help="one sensor preset for both arms (default each arm's own)")
    parser.add_argument("--json", default=None, help="write every run's record to this file")
    args = parser.parse_args(argv)
    arms = [a for a in args.arms.split(",") if a]
    for arm in arms:
        if arm not in ARMS:
            parser.error(f"unknown arm {arm!r}; known: {', '.join(ARMS)}")
    if args.plants < 1 or not args.duration > SETTLE:
        parser.error(f"--plants must be >= 1 and --duration above {SETTLE:g} s")
    extra = []
    for item in (x for x in args.kinematic.split(",") if x):
        order, _, w = item.partition(":")
        extra.append(KinematicObserver(order=int(order), bandwidth=None if w == "1/h" else float(w)))
    start = time.perf_counter()
    records = measure(arms, args.plants, args.duration, (*ESTIMATORS, *extra), args.seed, args.sensor)
    print(table(records))
    print()
    print(against_table(records))
    print()
    names = list(dict.fromkeys(r.estimator for r in records if r.estimator != "none"))
    for name in names:
        worse = [r for r in worse_than_none(records) if r.estimator == name]
        print(f"{name}: worse than no estimator in {len(worse)} of "
              f"{sum(1 for r in records if r.estimator == name)} runs"
              + "".join(f"; {r.arm} {r.controller} plant {r.plant}" for r in worse))  # fmt: skip
    for c in choose(records):
        print(
            f"{c.controller}: {c.estimator}"
            + ("" if c.admissible else " (no estimator is never worse than none)")
            + f", {c.diverged} diverged, worst RMSE {c.worst_rmse:.3g} rad of the rest; never worse than none: "
            + (", ".join(c.admissible) or "-")
        )
    print(f"{len(records)} runs in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump([{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(r).items()}
                       for r in records], f, indent=1)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
