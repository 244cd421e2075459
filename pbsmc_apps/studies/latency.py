r"""The latency study: which time a delayed sample is compared at (docs/simulation.md, "The time a sample carries").

For the Panda (franka-like sensor, 1 kHz) and the UR5 (ur-like sensor, 500 Hz), on plants with
model error (:func:`pbsmc_robot.simulation.model_error.perturbed_model`: payload 0 and 1 kg, armature 0.1 on
every joint, friction scale 2, mass scale drawn uniformly in 0.7..1.3 per body, seeded), every
law of :data:`LAWS` (the implicit PBSMC law at ``h' = h, alpha = 0.6`` and ``h' = 5 h, alpha =
0.3``, both with a torque-rate limit of 999 N m/s, and ``ct-gmo`` at w = 40 rad/s), with and
without ``observer="eso"``, under each latency policy of
:data:`~pbsmc_robot.observers.prediction.LATENCY_POLICIES` and, for comparison, the former ``"now"``
convention (the delayed sample handed the present time: :class:`PresentTime`; with the observer
the former route was the observer's present estimate at the present time, which is ``"predict"``,
so ``"now"`` runs without it only). The measure is the
tracking RMSE over the joints for t > 1 s (:func:`rmse_after`); the table gives the worst over
the plants.

Run: ``python -m pbsmc_apps.studies.latency [--duration 3] [--scale 1] [--r 1] [--out out/latency.json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

POLICIES = ("sample", "predict", "now")
"""The latency policies of the table; ``"now"`` is the former convention, emulated by :class:`PresentTime`."""

LAWS = ("implicit h'=h a=0.6", "implicit h'=5h a=0.3", "ct-gmo w=40")
"""The controllers of the table."""

ARMS = (("panda", "franka-like"), ("ur5", "ur-like"))
"""(example-robot-data name, sensor preset)."""

PAYLOADS = (0.0, 1.0)
"""The plants' payloads, kg."""

RATE_LIMIT = 999.0
"""The implicit law's own torque-rate limit, N m/s."""

AFTER = 1.0
"""The RMSE window starts here, s."""


class PresentTime:
    """The former convention, for comparison only: the controller handed ``t + delay`` for a sample of ``t``."""

    def __init__(self, controller: Any, delay: float) -> None:
        self.controller, self.delay = controller, float(delay)
        self.period, self.trajectory, self.robot = controller.period, controller.trajectory, controller.robot

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.controller.compute(q, p, t + self.delay)

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return self.controller.compute_from_velocity(q, v, t + self.delay)

    def reset(self) -> None:
        self.controller.reset()

    @property
    def last_step(self) -> Any:
        return getattr(self.controller, "last_step", None)


def rmse_after(result: Any, after: float = AFTER) -> float:
    r""":math:`\sqrt{\mathrm{mean}_{k, i}\, e_i(t_k)^2}` over ``t > after`` of the true tracking error, rad.

    nan when the run did not complete or has no sample after ``after``.
    """
    window = result.tracking_error[result.t > after]
    if result.status != "ok" or window.size == 0:
        return math.nan
    return float(np.sqrt(np.mean(np.square(window))))


def plants(robot: Any, seed: int = 0) -> list[Any]:
    """The model-error plants of ``robot`` (module docstring), one per payload, mass scales seeded."""
    from pbsmc_robot.simulation.model_error import perturbed_model

    out = []
    for index, payload in enumerate(PAYLOADS):
        rng = np.random.default_rng(seed + index)
        out.append(perturbed_model(robot, payload=payload, armature=0.1, friction_scale=2.0,
                                   mass_scale=rng.uniform(0.7, 1.3, robot.nv)))  # fmt: skip
    return out


def controllers(
    robot: Any, trajectory: Any, gains: np.ndarray, factor: str, period: float, scale: float = 1.0, r: float = 1.0
) -> dict[str, Callable]:
    """``law name -> () -> a fresh controller`` (module docstring).

    The implicit law: potential ``k = 10, r, s = 2`` and surface ``scale K_0`` (``gains`` = K_0);
    ``r = 1``, ``scale = 2`` is the Panda's tuned choice in docs/tuning.md ("Measured: the Panda and
    the UR5 at 1000 N m/s", on the tuner's plants).
    """
    import pbsmc_robot as pr
    from pbsmc_robot.controllers.computed_torque import ComputedTorqueGMO

    def implicit(periods: int, alpha: float) -> Callable:
        def make() -> Any:
            return pr.PBSMCController(
                robot, trajectory, pr.LinearSurface(scale * gains), pr.NormPotential(10.0, r, 2.0), factor=factor,
                discretization=pr.ImplicitStep.in_periods(period, periods, alpha),
                limits=pr.Limits(rate=RATE_LIMIT),
            )  # fmt: skip

        return make

    def gmo() -> Any:
        return ComputedTorqueGMO.from_bandwidth(robot, trajectory, 40.0, period=period)

    return dict(zip(LAWS, (implicit(1, 0.6), implicit(5, 0.3), gmo), strict=True))


def measure(
    duration: float, arms: tuple[tuple[str, str], ...] = ARMS, scale: float = 1.0, r: float = 1.0, log: Callable = print
) -> list[dict]:
    """Every run of the table (module docstring): one record per arm, law, observer, policy and plant."""
    import pbsmc_robot as pr
    from pbsmc_apps.studies.defaults import default_joint_trajectory
    from pbsmc_apps.studies.gain_cache import cached_default_gains
    from pbsmc_apps.studies.simulation_options import plant_and_measurement
    from pbsmc_robot.simulation.sensors import sensor_preset
    from pbsmc_robot.simulation.simulator import simulate

    records = []
    for name, sensor_name in arms:
        robot = pr.RobotModel.from_example_robot_data(name, lock_grippers=True)
        sensor = sensor_preset(sensor_name)
        period = 1.0 / float(sensor.control_rate or 1000.0)
        trajectory, box = default_joint_trajectory(robot)
        choice = cached_default_gains(robot, box, control_rate=1.0 / period)
        makers = controllers(robot, trajectory, np.asarray(choice.K), choice.factor, period, scale, r)
        q0 = trajectory(0.0)[0]
        for index, plant in enumerate(plants(robot)):
            for law, make in makers.items():
                for observer in (None, "eso"):
                    for policy in POLICIES:
                        if policy == "now" and observer is not None:
                            continue  # the observer's estimate was always of the present: "now" was "predict"
                        controller = make()
                        if policy == "now":
                            controller = PresentTime(controller, sensor.delay_periods * period)
                        chain_policy = "sample" if policy == "now" else policy
                        plant_object, measurement = plant_and_measurement(
                            robot, plant, sensor=sensor, observer=observer, latency_policy=chain_policy
                        )
                        result = simulate(controller, duration, q0=q0, plant=plant_object, measurement=measurement)
                        record = {"arm": name, "sensor": sensor_name, "plant": index, "payload": PAYLOADS[index],
                                  "law": law, "observer": observer or "none", "policy": policy,
                                  "status": result.status, "rmse": rmse_after(result)}  # fmt: skip
                        log(json.dumps(record))
                        records.append(record)
    return records


def worst_table(records: list[dict]) -> list[str]:
    """Markdown rows: worst RMSE over the plants per arm, law and observer, one column per policy."""
    rows = ["| arm | law | observer | " + " | ".join(POLICIES) + " |", "|---" * (3 + len(POLICIES)) + "|"]
    keys = sorted({(r["arm"], r["law"], r["observer"]) for r in records}, key=lambda k: (k[0], LAWS.index(k[1]), k[2]))
    for arm, law, observer in keys:
        cells = []
        for policy in POLICIES:
            key = (arm, law, observer, policy)
            values = [r["rmse"] for r in records if (r["arm"], r["law"], r["observer"], r["policy"]) == key]
            if not values:
                cells.append("(= predict)")
                continue
            worst = max(values, key=lambda x: math.inf if math.isnan(x) else x)
            cells.append("diverged" if math.isnan(worst) else f"{worst:.2e}")
        rows.append(f"| {arm} | {law} | {observer} | " + " | ".join(cells) + " |")
    return rows


def main(argv: list[str] | None = None) -> int:
    """The command line (module docstring): print the table, optionally write the records."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run (default 3)")
    parser.add_argument("--arm", choices=[a for a, _ in ARMS], action="append", help="only this arm (repeatable)")
    parser.add_argument("--scale", type=float, default=1.0, help="b of the implicit law's surface b K_0 (default 1)")
    parser.add_argument("--r", type=float, default=1.0, help="the implicit law's exponent r (default 1)")
    parser.add_argument("--out", default=None, help="write the records as JSON here")
    args = parser.parse_args(argv)
    arms = ARMS if not args.arm else tuple(a for a in ARMS if a[0] in args.arm)
    records = measure(args.duration, arms, args.scale, args.r)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump(records, handle, indent=1)
    print("\n".join(worst_table(records)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
