"""Torque-rate limit inside the law against a clip after it, at the same limit (docs/deployment.md).

The implicit law (``Feedback_v`` with the implicit reaching step, docs/math.md) on the Panda through
the franka-like sensor, on perturbed plants (unknown payload, other friction), with a torque-rate
limit of 1000 N m/s held two ways:

* ``inside``: ``PBSMCController(limits=Limits(rate=...))``: the step holds each command within the
  limit and the one-sample estimate is formed from the torque actually commanded;
* ``clip after``: the same law unlimited, its torque clipped to the same rate afterwards (the
  law's estimate does not know about the clip).

For each horizon and estimate gain it prints the worst RMSE over the plants, the peak torque as a
fraction of the URDF limit and the peak torque rate; a run that did not complete (the plant diverged, or
the input guard stopped it when the arm passed twice its velocity limits) counts as an infinite RMSE.
Run: ``python examples/limits_study.py``
(``--quick`` for a short run: two settings, two plants, 2 s, and a smaller gain-search budget).
"""

from __future__ import annotations

import argparse
import warnings
from typing import Any

import numpy as np

import pbsmc_robot as pr
from pbsmc_apps.studies.defaults import default_gains, default_joint_trajectory
from pbsmc_robot.discretization import ImplicitStep
from pbsmc_robot.simulation.measurement import Measurement
from pbsmc_robot.simulation.model_error import perturbed_model
from pbsmc_robot.simulation.plant import PinocchioPlant


class ClippedAfter:
    """A controller whose torque is clipped to a rate limit after the law (the law is not told)."""

    def __init__(self, inner: pr.PBSMCController, rate: float, period: float) -> None:
        self.inner, self.step, self.period = inner, rate * period, period
        self.discretization, self.trajectory, self.robot = inner.discretization, inner.trajectory, inner.robot
        self._last: np.ndarray | None = None

    @property
    def last_step(self):
        return self.inner.last_step

    def reset(self) -> None:
        self.inner.reset()
        self._last = None

    def compute_from_velocity(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        tau = self.inner.compute_from_velocity(q, v, t)
        reference = self.inner.robot.gravity_torque(q) if self._last is None else self._last
        self._last = np.clip(tau, reference - self.step, reference + self.step)
        return self._last.copy()

    def compute(self, q: np.ndarray, p: np.ndarray, t: float) -> np.ndarray:
        return self.compute_from_velocity(q, self.inner.robot.velocity_from_momentum(q, p), t)


def main(quick: bool = False, rate: float = 1000.0) -> list[dict]:
    robot = pr.RobotModel.from_example_robot_data("panda", lock_grippers=True)
    trajectory, box = default_joint_trajectory(robot)
    budget: dict[str, Any] = {"n_samples": 1024, "n_check": 8192, "exchange_rounds": 1} if quick else {}
    search = default_gains(robot, box, **budget)
    gains, factor = search.K, search.factor
    q0 = trajectory(0.0)[0]
    h = 1e-3
    plants = {"nominal": robot, "3.3 kg": perturbed_model(robot, payload=3.3)}
    if not quick:
        plants["3.3 kg, friction x2"] = perturbed_model(robot, payload=3.3, friction_scale=2.0)
        plants["friction x0.5"] = perturbed_model(robot, friction_scale=0.5)
    settings = [(10, 0.05), (10, 0.1)] if quick else [(1, 0.3), (5, 0.05), (10, 0.05), (10, 0.1), (50, 0.01)]
    duration = 2.0 if quick else 5.0
    rows = []
    for periods, alpha in settings:
        for mode in ("inside", "clip after"):
            worst = {"rmse": 0.0, "torque": 0.0, "rate": 0.0}
            for plant in plants.values():
                law = pr.PBSMCController(
                    robot, trajectory, pr.LinearSurface(gains), pr.NormPotential(10.0, 1.0, 2.0), factor=factor,
                    discretization=ImplicitStep.in_periods(h, periods, alpha),
                    limits=pr.Limits(rate=rate if mode == "inside" else None),
                )  # fmt: skip
                controller = law if mode == "inside" else ClippedAfter(law, rate, h)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    result = pr.simulate(
                        controller,
                        duration,
                        q0=q0,
                        plant=PinocchioPlant(plant),
                        measurement=Measurement(sensor="franka-like"),
                    )
                rmse = float(np.sqrt(np.mean(result.metrics.tracking_rmse**2))) if result.status == "ok" else np.inf
                torque = float(np.max(np.abs(result.tau) / robot.effort_limit))
                peak_rate = float(np.max(np.abs(np.diff(result.tau, axis=0)))) * result.control_rate
                worst = {"rmse": max(worst["rmse"], rmse), "torque": max(worst["torque"], torque),
                         "rate": max(worst["rate"], peak_rate)}  # fmt: skip
            rows.append({"horizon_periods": periods, "alpha": alpha, "mode": mode, **worst})
            print(
                f"h'={periods:>2}h alpha={alpha:<4} {mode:10s} worst RMSE {worst['rmse']:.3g} rad  "
                f"peak torque {worst['torque']:.2f} x URDF  peak rate {worst['rate']:.4g} N m/s",
                flush=True,
            )
    return rows


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two settings, two plants, 2 s, a smaller gain search")
    parser.add_argument("--rate", type=float, default=1000.0, help="torque-rate limit, N m/s")
    args = parser.parse_args()
    main(args.quick, args.rate)
