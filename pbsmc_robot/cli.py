"""The ``pbsmc`` command line: one program, one subcommand per job.

Each subcommand that writes files takes ``--out DIR``; every one has ``--help``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path


def _cmd_quickstart(args: argparse.Namespace) -> int:
    from pbsmc_robot.quickstart import run_quickstart

    print(run_quickstart())
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from pbsmc_robot import benchmark

    timings = benchmark.time_control_step(number=args.number, repeat=args.repeat)
    print(benchmark.report(timings))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench.json").write_text(json.dumps(benchmark.as_dict(timings), indent=2))
        print(f"wrote {out / 'bench.json'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pbsmc``."""
    parser = argparse.ArgumentParser(
        prog="pbsmc", description="Passivity-based sliding mode control for fully-actuated URDF arms."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    quick = sub.add_parser("quickstart", help="build the paper's 2-DoF controller and print torques")
    quick.set_defaults(func=_cmd_quickstart)

    bench = sub.add_parser("bench", help="time compute() against Pinocchio's own calls (Panda)")
    bench.add_argument("--number", type=int, default=20000, help="calls per timing run (default 20000)")
    bench.add_argument("--repeat", type=int, default=7, help="timing runs, best is kept (default 7)")
    bench.add_argument("--out", default=None, help="folder for bench.json (optional)")
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``pbsmc`` program."""
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
