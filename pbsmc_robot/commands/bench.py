"""``pbsmc bench``: control-step speed against Pinocchio's calls, and the simulator's real-time factor."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "bench"
HELP = (
    "time compute() on the 7-DoF Panda against Pinocchio's own calls (both factors, both laws) and a 10 s closed loop"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc bench``."""
    parser.add_argument("--number", type=int, default=20000, help="calls per timing run (default 20000)")
    parser.add_argument("--repeat", type=int, default=7, help="timing runs, the best is kept (default 7)")
    parser.add_argument(
        "--sim-duration", type=float, default=10.0, help="simulated time of the closed loop, s (default 10)"
    )
    parser.add_argument("--sim-repeat", type=int, default=3, help="closed-loop runs, the fastest is kept (default 3)")
    parser.add_argument(
        "--per-call",
        type=int,
        default=100000,
        help="single calls timed for the median and p99.9 (default 1e5; 0: none)",
    )
    parser.add_argument("--poses", type=int, default=200,
                        help="random poses of the warning-path timing (default 200; 0: skip)")  # fmt: skip
    parser.add_argument("--no-sim", action="store_true", help="skip the closed-loop timing")
    parser.add_argument("--out", default=None, help="folder for bench.json and bench_simulation.json (optional)")


def run(args: argparse.Namespace) -> int:
    """Time the control step and print the table (and bench.json with ``--out``)."""
    from dataclasses import asdict

    from pbsmc_robot.studies import benchmark

    timings = benchmark.time_control_step(number=args.number, repeat=args.repeat, per_call=args.per_call)
    print(benchmark.report(timings))
    poses = benchmark.time_pose_set(poses=args.poses) if args.poses > 0 else None
    if poses is not None:
        print(benchmark.pose_set_report(poses))
    sim = None
    if not args.no_sim:
        sim = benchmark.time_simulation(duration=args.sim_duration, repeat=args.sim_repeat)
        print(benchmark.simulation_report(sim))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench.json").write_text(json.dumps(benchmark.as_dict(timings), indent=2))
        print(f"wrote {out / 'bench.json'}")
        if poses is not None:
            (out / "bench_poses.json").write_text(json.dumps([asdict(t) for t in poses], indent=2))
            print(f"wrote {out / 'bench_poses.json'}")
        if sim is not None:
            (out / "bench_simulation.json").write_text(json.dumps(asdict(sim), indent=2))
            print(f"wrote {out / 'bench_simulation.json'}")
    return 0
