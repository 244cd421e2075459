"""``pbsmc bench``: the control step's speed as a ratio to Pinocchio's own calls."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "bench"
HELP = "time compute() on the 7-DoF Panda against Pinocchio's own calls, both factors"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc bench``."""
    parser.add_argument("--number", type=int, default=20000, help="calls per timing run (default 20000)")
    parser.add_argument("--repeat", type=int, default=7, help="timing runs, the best is kept (default 7)")
    parser.add_argument("--out", default=None, help="folder for bench.json (optional)")


def run(args: argparse.Namespace) -> int:
    """Time the control step and print the table (and bench.json with ``--out``)."""
    from pbsmc_robot import benchmark

    timings = benchmark.time_control_step(number=args.number, repeat=args.repeat)
    print(benchmark.report(timings))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench.json").write_text(json.dumps(benchmark.as_dict(timings), indent=2))
        print(f"wrote {out / 'bench.json'}")
    return 0
