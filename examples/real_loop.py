"""The implicit law as a user's own 1 kHz loop calls it: clocks, a dropout, a bad sample, two threads.

The controller is called through ``compute_from_velocity(q, v, t)`` from a plain loop around the
library's plant (``pbsmc_robot.simulation.plant.PinocchioStepper``, 5 kHz, ZOH), with the implicit law of
docs/math.md (symmetric factor, ``K = 3 M(q0)^1/2``, ``NormPotential(5, 1, 2)``, alpha = 0.3) and a
matched step of 3% of the effort limits from t = 1 s; RMSE over t >= 1.5 s. It prints:

1. the timestamps table: exact ``k h``, ``k h`` + uniform +-0.1 ms and +-1 us, epoch seconds
   (1.7e9 + k h, the trajectory shifted by the same offset), one missed cycle in 200: RMSE and the
   restarts the controller counted (``clock_restarts``);
2. a 5-cycle dropout (the same q, v for 5 calls while t advances) with ``limits=Limits(rate=1000)``:
   peak torque rate and the error 20 ms after the resume, held as stale (the default) and computed;
3. the poisoning reproducer: a call with a velocity entry of 1e155 (guard off, so it reaches the
   law) raises; the next good calls equal those of a controller that never saw it;
4. two threads, each with its own controller on one shared ``RobotModel``: torques that differ
   from each controller alone.

Run: ``python examples/real_loop.py --robot panda`` (or ``ur5``); ``--quick`` for 2 s runs.
"""

from __future__ import annotations

import argparse
import threading
import warnings

import numpy as np
import scipy.linalg

import pbsmc_robot as pr
from pbsmc_apps.studies.defaults import default_joint_trajectory
from pbsmc_robot.exceptions import LambdaNotPositiveWarning
from pbsmc_robot.simulation.disturbances import StepDisturbance
from pbsmc_robot.simulation.plant import PinocchioStepper

H = 1e-3


def make_controller(robot: pr.RobotModel, trajectory, **options) -> pr.PBSMCController:
    """The implicit law of docs/math.md's alpha table."""
    q0 = trajectory(0.0)[0]
    K = 3.0 * np.real(scipy.linalg.sqrtm(robot.inertia(q0)))
    return pr.PBSMCController(
        robot, trajectory, pr.LinearSurface(K), pr.NormPotential(5.0, 1.0, 2.0), factor="symmetric",
        discretization=pr.ImplicitStep(H, disturbance_gain=0.3), **options,
    )  # fmt: skip


def run_loop(robot, controller, times, duration, dropout=None, t_offset=0.0):
    """A user's loop: ``times(k)`` is the k-th call's clock reading (None: a missed cycle, torque held)."""
    plant = PinocchioStepper(robot, H / 5, matched=StepDisturbance(0.03 * robot.effort_limit, 1.0))
    q, v = controller.trajectory(t_offset)[0].copy(), np.zeros(robot.nv)
    sample = (q, v)
    taus, errors, tau = [], [], None
    for k in range(int(round(duration / H)) + 1):
        t = times(k)
        if t is not None:
            stale = dropout is not None and dropout[0] <= k < dropout[0] + dropout[1]
            if not stale:
                sample = (q, v)
            tau = controller.compute_from_velocity(*sample, t)
        taus.append(tau.copy())
        errors.append(robot.difference(controller.trajectory(t_offset + k * H)[0], q))
        q, v = plant.advance(k * H, q, v, tau, 5)
    return np.array(taus), np.array(errors)


def rmse_after(errors: np.ndarray, start: float = 1.5) -> float:
    return float(np.sqrt(np.mean(errors[int(round(start / H)) :] ** 2)))


def timestamps(robot: pr.RobotModel, duration: float) -> None:
    rng = np.random.default_rng(0)
    jitter = rng.uniform(-1.0, 1.0, int(duration / H) + 1)
    epoch = 1.7e9
    cases = [
        ("exact k h", lambda k: k * H, 0.0),
        ("k h + uniform +-0.1 ms", lambda k: k * H + 1e-4 * jitter[k], 0.0),
        ("k h + uniform +-1 us", lambda k: k * H + 1e-6 * jitter[k], 0.0),
        ("1.7e9 + k h (epoch seconds)", lambda k: epoch + k * H, epoch),
        ("one missed cycle in 200", lambda k: None if k % 200 == 199 else k * H, 0.0),
    ]
    print(f"| timestamps ({robot.name}) | restarts | RMSE [rad] | peak torque rate [N m/s] |")
    print("|---|---|---|---|")
    trajectory, _ = default_joint_trajectory(robot)
    for label, times, offset in cases:
        shifted = trajectory if offset == 0.0 else (lambda t, offset=offset: trajectory(t - offset))
        ctrl = make_controller(robot, shifted)
        taus, errors = run_loop(robot, ctrl, times, duration, t_offset=offset)
        rate = float(np.abs(np.diff(taus, axis=0)).max()) / H
        print(f"| {label} | {ctrl.clock_restarts} | {rmse_after(errors):.2e} | {rate:.3g} |")


def dropout(robot: pr.RobotModel, duration: float) -> None:
    trajectory, _ = default_joint_trajectory(robot)
    start, cycles = int(round(0.75 * duration / H)), 5
    print(f"\n5-cycle dropout at t = {start * H:g} s ({robot.name}), torque_rate_limit=1000 N m/s:")
    for hold in (True, False):
        for limit in (None, 1000.0):
            ctrl = make_controller(robot, trajectory, limits=pr.Limits(rate=limit, hold_stale=hold))
            taus, errors = run_loop(robot, ctrl, lambda k: k * H, duration, dropout=(start, cycles))
            rate = float(np.abs(np.diff(taus[start - 10 : start + 200], axis=0)).max()) / H
            err = np.abs(errors).max(axis=1)
            before = err[start - 100 : start].max()
            after = err[start + cycles + 20 : start + cycles + 200].max()
            print(
                f"  {'held as stale' if hold else 'computed    '}  limit {limit!s:>6}: peak rate {rate:8.4g} N m/s, "
                f"max error before {before:.2e}, from 20 ms after the resume {after:.2e} rad"
            )


def poisoning(robot: pr.RobotModel) -> float:
    """Print and return how far the 39 calls after a refused one differ from a clean controller, N m."""
    trajectory, _ = default_joint_trajectory(robot)
    seen, clean = (make_controller(robot, trajectory, limits=pr.Limits(guard="off")) for _ in range(2))
    rng = np.random.default_rng(1)
    q0 = trajectory(0.0)[0]
    states = [(q0 + 1e-3 * rng.standard_normal(robot.nv), 0.1 * rng.standard_normal(robot.nv)) for _ in range(50)]
    for k in range(10):
        seen.compute_from_velocity(*states[k], k * H)
        clean.compute_from_velocity(*states[k], k * H)
    bad = states[10][1].copy()
    bad[0] = 1e155
    try:
        seen.compute_from_velocity(states[10][0], bad, 10 * H)
        raised = "no error"
    except pr.PbsmcError as exc:
        raised = type(exc).__name__
    worst = max(
        float(
            np.abs(seen.compute_from_velocity(*states[k], k * H) - clean.compute_from_velocity(*states[k], k * H)).max()
        )
        for k in range(11, 50)
    )
    print(
        f"\npoisoning: the bad call raised {raised}; the next 39 calls differ from a clean controller by {worst:g} N m"
    )
    return worst


def threads(robot: pr.RobotModel, n: int = 3000) -> tuple[int, int]:
    """Print and return how many of the two threads' torques differ from each controller alone, of how many."""
    trajectory, _ = default_joint_trajectory(robot)
    rng = np.random.default_rng(2)
    inputs = [
        [(trajectory(k * H)[0] + 1e-2 * rng.standard_normal(robot.nv), 0.1 * rng.standard_normal(robot.nv))
         for k in range(n)]
        for _ in range(2)
    ]  # fmt: skip

    def run(states, out, barrier=None):
        ctrl = make_controller(robot, trajectory)
        if barrier is not None:
            barrier.wait()
        for k, (q, v) in enumerate(states):
            out.append(ctrl.compute_from_velocity(q, v, k * H))

    alone = []
    for states in inputs:
        out: list[np.ndarray] = []
        run(states, out)
        alone.append(out)
    together: list[list[np.ndarray]] = [[], []]
    barrier = threading.Barrier(2)
    workers = [threading.Thread(target=run, args=(inputs[i], together[i], barrier)) for i in range(2)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    wrong = sum(int(not np.array_equal(a, b)) for i in range(2) for a, b in zip(alone[i], together[i], strict=True))
    print(f"\ntwo threads on one RobotModel: {wrong} of {2 * n} torques differ from each controller alone")
    return wrong, 2 * n


def main(robot_name: str = "panda", quick: bool = False) -> dict[str, float]:
    """Print every measurement; return the poisoning and threading ones (``poisoning_difference_Nm``,
    ``thread_mismatches`` of ``thread_calls``)."""
    robot = pr.RobotModel.from_example_robot_data(robot_name, lock_grippers=True)
    duration = 2.0 if quick else 3.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LambdaNotPositiveWarning)
        timestamps(robot, duration)
        dropout(robot, duration)
        worst = poisoning(robot)
        wrong, calls = threads(robot, 500 if quick else 3000)
    return {"poisoning_difference_Nm": worst, "thread_mismatches": wrong, "thread_calls": calls}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda", help="an example-robot-data arm (default panda)")
    parser.add_argument("--quick", action="store_true", help="2 s runs, 500 calls a thread")
    args = parser.parse_args()
    main(args.robot, args.quick)
