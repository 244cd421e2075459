"""``pbsmc bench``: control-step speed against Pinocchio's calls, and the simulator's real-time factor.

Ends with the README's budget, PASS or FAIL one line per check, and the machine's load
(:func:`pbsmc_apps.studies.benchmark.budget_report`); exit :data:`EXIT_OVER_BUDGET` when a
figure misses its budget.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

NAME = "bench"
HELP = (
    "time compute() on the 7-DoF Panda against Pinocchio's own calls (both factors, both laws, guard on/off, "
    "limits on) and a 10 s closed loop, against the README's budget"
)

EXIT_OVER_BUDGET = 4
"""Exit code when a measured figure misses its budget (the figures are still printed and written)."""

EXIT_HELP = f"""\
budget and exit codes (README, docs/performance.md):
  explicit step / bare Pinocchio calls <= 3 (cholesky), <= 4 (symmetric); every implicit
  row (guard on, guard off, limits on) <= 1.5x the explicit step; the warning path
  (Lambda~ not PD) <= 1.2x the PD step; the Panda closed loop's real-time factor >= 10.
  These are wall times: on a shared or loaded machine they move by 10% or more between
  runs (the output gives the load average); rerun on a quiet machine before reading a
  FAIL as a regression.
  0  every figure within its budget
  {EXIT_OVER_BUDGET}  a figure missed its budget (the lines marked FAIL)
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc bench``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXIT_HELP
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
    parser.add_argument(
        "--out", default=None, help="folder for bench.json, bench_poses.json, bench_simulation.json and "
        "bench_budget.json (optional)",
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Time the control step, print the tables and the budget; 0 within it, :data:`EXIT_OVER_BUDGET` if not."""
    from dataclasses import asdict

    from pbsmc_apps.studies import benchmark

    load_before = benchmark.load_average()
    timings = benchmark.time_control_step(number=args.number, repeat=args.repeat, per_call=args.per_call)
    print(benchmark.report(timings))
    poses = benchmark.time_pose_set(poses=args.poses) if args.poses > 0 else None
    if poses is not None:
        print(benchmark.pose_set_report(poses))
    sim = None
    if not args.no_sim:
        sim = benchmark.time_simulation(duration=args.sim_duration, repeat=args.sim_repeat)
        print(benchmark.simulation_report(sim))
    checks = benchmark.budget_checks(timings, poses, sim)
    print(benchmark.budget_report(checks, load_before))
    passed = all(check.passed for check in checks)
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
        budget = {
            "passed": passed,
            "checks": [{**asdict(c), "passed": c.passed} for c in checks],
            "load_average_before": load_before,
            "load_average_after": benchmark.load_average(),
            "cores": os.cpu_count(),
        }
        (out / "bench_budget.json").write_text(json.dumps(budget, indent=2))
        print(f"wrote {out / 'bench_budget.json'}")
    if not passed:
        print(f"pbsmc bench: a figure missed its budget -> exit {EXIT_OVER_BUDGET}")
    return 0 if passed else EXIT_OVER_BUDGET
