"""``pbsmc check-loop``: is the sampled loop stable before any run (docs/stability.md)?

Examples::

    pbsmc check-loop --robot panda --sensor franka-like --k 10
    pbsmc check-loop --robot xarm7 --sensor franka-like --samples 2 --out out/check-loop

The law of ``pbsmc simulate`` (``--k --r --s --gains --factor``, ``--discretization``,
``--horizon``, ``--disturbance-gain``, ``--momentum-observer``) on the default trajectory, through
``--sensor`` (its quantization left out) and ``--observer``, on the arm's own model and
``--samples`` perturbed plants (the tuner's payload and damping draws, ``--seed``): the verdict,
the per-period spectral radius (monodromy over a window, what the verdict uses), the one-period
radius, the delay and gain margins and the worst point, with the unstable mode in words.
``--out DIR`` writes ``check_loop.json``. Exit 0 stable, 3 unstable, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbsmc_apps.commands._robots import add_robot_arguments, load_robot
from pbsmc_apps.commands.law_options import (
    add_law_arguments,
    add_momentum_observer_argument,
    discretization_from_args,
    momentum_observer_from_args,
)
from pbsmc_apps.exit_codes import EXIT_UNSTABLE_LOOP
from pbsmc_robot.observers.prediction import DEFAULT_LATENCY_POLICY, LATENCY_POLICIES
from pbsmc_robot.observers.state import OBSERVERS

if TYPE_CHECKING:
    import numpy as np

    from pbsmc_robot.model import RobotModel
    from pbsmc_robot.simulation.loop_check import LoopCheck

NAME = "check-loop"
HELP = "check, before any run, that the sampled loop (plant, sensor, observer, law) is stable near the trajectory"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc check-loop``."""
    from pbsmc_robot.simulation.sensors import SENSOR_PRESETS

    add_robot_arguments(parser, default="panda")
    parser.add_argument("--control-rate", type=float, default=1000.0, help="controller rate, Hz (default 1000)")
    parser.add_argument("--k", type=float, default=2.0, help="potential gain k of U = k ||sigma||_s^r (default 2)")
    parser.add_argument("--r", type=float, default=1.0, help="potential power r, 1 <= r < 2 (default 1)")
    parser.add_argument("--s", type=float, default=2.0, help="potential norm s >= 1 (default 2)")
    parser.add_argument("--gains", default=None, help="surface gain K ('2.5', 'diag:1,2,3', ...); default: searched")
    parser.add_argument("--factor", choices=("cholesky", "symmetric"), default=None,
                        help="momentum factor (default: the gain search chooses; cholesky with --gains)")  # fmt: skip
    parser.add_argument("--amplitude", type=float, default=0.3, help="joint sinusoid amplitude, rad (default 0.3)")
    add_law_arguments(parser)
    add_momentum_observer_argument(parser)
    parser.add_argument("--sensor", choices=tuple(SENSOR_PRESETS), default="ideal",
                        help="sensor preset (default ideal); its encoder quantization is left out")  # fmt: skip
    parser.add_argument("--observer", choices=tuple(OBSERVERS), default="none", help="state observer (default none)")
    parser.add_argument("--samples", type=int, default=2, help="perturbed plants besides the nominal one (default 2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the perturbed plants (default 0)")
    parser.add_argument("--latency-policy", choices=LATENCY_POLICIES, default=DEFAULT_LATENCY_POLICY,
                        help="the delayed sample's state and time, as for simulate: the sample at its own time, "
                        f"or predicted over the delay (default {DEFAULT_LATENCY_POLICY})")  # fmt: skip
    parser.add_argument("--no-cache", action="store_true", help="search the gains again, ignoring the cache")
    parser.add_argument("--verbose", action="store_true", help="print every window")
    parser.add_argument("--out", default=None, help="write check_loop.json into this folder")


def run(args: argparse.Namespace) -> int:
    """Check the arguments, load the arm, build the law and the plants, check the loop; 0 stable, 3 unstable."""
    from pbsmc_apps.commands.simulate import _check_potential, _check_sensor
    from pbsmc_apps.studies.defaults import default_joint_trajectory
    from pbsmc_apps.studies.law_tuning.plants import Uncertainty, draw_samples
    from pbsmc_robot.controllers.pbsmc import PBSMCController
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.simulation.loop_check import check_loop
    from pbsmc_robot.surfaces import LinearSurface

    step = discretization_from_args(args, args.control_rate)
    potential = _check_potential(args)
    observer_gain = momentum_observer_from_args(args)
    _check_sensor(args)
    if args.samples < 0:
        raise ParameterError(f"--samples must be 0 or more, got {args.samples}")
    if not (args.amplitude > 0.0 and math.isfinite(args.amplitude)):
        raise ParameterError(f"--amplitude must be a positive number of rad, got {args.amplitude!r}")
    robot = load_robot(args)
    trajectory, box = default_joint_trajectory(robot, amplitude=args.amplitude)
    K, factor = _gains(args, robot, box)
    controller = PBSMCController(robot, trajectory, LinearSurface(K), potential, factor=factor, discretization=step,
                                 residual_gain=observer_gain)  # fmt: skip
    samples = draw_samples(Uncertainty.default(robot), args.samples, robot, seed=args.seed) if args.samples else []
    plants = [robot, *(sample.plant(robot) for sample in samples)]
    labels = ["nominal", *(f"sample {s.index} (payload {s.payload:.3g} kg)" for s in samples)]
    print(f"checking the loop of {robot.name} ({len(plants)} plants, sensor {args.sensor}, observer {args.observer}) "
          "...", file=sys.stderr, flush=True)  # fmt: skip
    check = check_loop(robot, controller, plants, sensor=None if args.sensor == "ideal" else args.sensor,
                       observer=None if args.observer == "none" else args.observer, latency_policy=args.latency_policy,
                       labels=labels)  # fmt: skip
    for line in _lines(check, args.verbose):
        print(line)
    if args.out:
        folder = Path(args.out)
        folder.mkdir(parents=True, exist_ok=True)
        record = {"robot": robot.name, "sensor": args.sensor, "observer": args.observer, "gains": K.tolist(),
                  "factor": factor, "check": check.as_dict(), "exit_code": _code(check)}  # fmt: skip
        (folder / "check_loop.json").write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
        print(f"wrote {folder / 'check_loop.json'}")
    return _code(check)


def _code(check: LoopCheck) -> int:
    return 0 if check.stable else EXIT_UNSTABLE_LOOP


def _gains(args: argparse.Namespace, robot: RobotModel, box: Any) -> tuple[np.ndarray, str]:
    """``--gains`` (parsed) or the cached default gains; their factor."""
    from pbsmc_apps.studies.gain_cache import cached_default_gains
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.feasibility.gains_text import parse_gains

    if args.gains:
        return parse_gains(args.gains, robot.nv), args.factor or "cholesky"
    choice = cached_default_gains(robot, box, factor=args.factor, control_rate=args.control_rate,
                                  time_budget=args.search_budget, use_cache=not args.no_cache)  # fmt: skip
    print(choice.line(), file=sys.stderr)
    if not choice.feasible:
        raise ParameterError("no feasible gains found; pass --gains or --factor symmetric")
    return choice.K, choice.factor


def _lines(check: LoopCheck, verbose: bool) -> list[str]:
    """What the command prints."""
    c = check
    gain = "not computed (unstable)" if c.gain_margin is None else (f"{c.gain_margin[0]:.4g} to {c.gain_margin[1]:.4g}")
    delay = "not computed (unstable)" if c.delay_margin is None else f"{c.delay_margin} periods"
    worst = c.worst
    lines = [
        f"verdict: {'STABLE' if c.stable else 'UNSTABLE'}",
        f"spectral radius per period: {c.spectral_radius:.6g} (monodromy over {len(worst.jacobians)} periods; "
        f"the verdict's figure), one-period radius {c.one_period_radius:.6g}",
        f"delay margin: {delay}; gain margin: {gain}",
        f"worst point: {worst.plant}, t = {worst.time:g} s",
        c.reason,
    ]
    if not c.stable:
        if c.stabilizing_gains is None:
            lines.append("what to change: no factor from 1/64 to 4 on the law's feedback torque stabilizes this loop "
                         "(lengthen the implicit step's horizon, --horizon, or add an observer)")  # fmt: skip
        else:
            low, high = c.stabilizing_gains
            lines.append(f"what to change: the loop is stable with the law's feedback torque scaled by {low:.3g} to "
                         f"{high:.3g}: lower its gains (--gains, --k) by about that, or lengthen its horizon "
                         "(--horizon)")  # fmt: skip
    lines.append(f"check took {c.wall_time:.2f} s")
    if verbose:
        lines += [f"  {w.plant:32s} t = {w.time:<6g} radius {w.radius:.6g}  one-period {w.one_period_radius:.6g}  "
                  f"kink {w.kink:.2g}" for w in c.windows]  # fmt: skip
    return lines
