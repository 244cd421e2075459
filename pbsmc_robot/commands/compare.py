"""``pbsmc compare``: PBSMC against computed torque, PD + gravity, Slotine-Li, SMC and KPES."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pbsmc_robot.commands._robots import add_robot_arguments, load_robot

NAME = "compare"
HELP = "run every controller over the same scenarios; write a table, plots and a report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc compare``."""
    add_robot_arguments(parser, default="ur5")
    parser.add_argument("--out", default="out/compare", help="output folder (default out/compare)")
    parser.add_argument("--quick", action="store_true", help="reduced scenario set and shorter runs")
    parser.add_argument("--duration", type=float, default=None, help="seconds per run (default 6, quick 4)")
    parser.add_argument("--bandwidth", type=float, default=5.0, help="nominal bandwidth omega, rad/s (default 5)")
    parser.add_argument("--workers", type=int, default=2, help="processes of the local pool (default 2)")
    parser.add_argument("--no-tradeoff", action="store_true", help="skip the r / s and boundary-layer sweeps")


def run(args: argparse.Namespace) -> int:
    """Run the campaign and write its report."""
    from concurrent.futures import ProcessPoolExecutor

    from pbsmc_robot import campaign
    from pbsmc_robot.campaign_report import write_report

    robot = load_robot(args)
    duration = args.duration or (4.0 if args.quick else 6.0)
    setup = campaign.default_setup(robot, duration=duration, bandwidth=args.bandwidth)
    scenarios = campaign.QUICK_SCENARIOS if args.quick else campaign.FULL_SCENARIOS
    print(f"{robot.name}: {len(campaign.controller_specs())} controllers x {len(scenarios)} scenarios, "
          f"{duration:g} s each, factor {setup.factor}", file=sys.stderr)  # fmt: skip
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        result = campaign.run_campaign(setup, scenarios=scenarios, executor=pool)
        tradeoff = None
        if not args.no_tradeoff:
            sweep = [s for s in scenarios if s.name in ("exact", "matched step")]
            tradeoff = campaign.run_campaign(setup, scenarios=sweep, registry="tradeoff", executor=pool)
    paths = write_report(result, Path(args.out), tradeoff, robot.name)
    print(result.table_markdown())
    for path in paths:
        print(f"wrote {path}")
    return 0
