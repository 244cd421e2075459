"""``pbsmc compare``: PBSMC against computed torque, PD + gravity, Slotine-Li, SMC and KPES."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pbsmc_apps.commands._robots import add_robot_arguments, load_robot

NAME = "compare"
HELP = "run every controller over the same scenarios; write a table, plots and a report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc compare``."""
    add_robot_arguments(parser, default="ur5")
    parser.add_argument("--out", default="out/compare", help="output folder (default out/compare)")
    parser.add_argument("--quick", action="store_true", help="reduced scenario set and shorter runs")
    parser.add_argument("--duration", type=float, default=None, help="seconds per run (default 6, quick 4)")
    parser.add_argument("--bandwidth", type=float, default=5.0, help="nominal bandwidth omega, rad/s (default 5)")
    parser.add_argument(
        "--discretization", choices=("implicit", "explicit"), default="implicit",
        help="PBSMC rows: 'implicit' (default: the proximal reaching step, r = 1 and 1.3, with explicit r = 1 "
        "as the reference, and the horizon sweep) or 'explicit' (the paper's law as printed only)",
    )  # fmt: skip
    parser.add_argument(
        "--dask", metavar="ADDRESS|local", default=None,
        help="run on Dask (pip install '.[dask]'): 'local' starts a LocalCluster on this machine, an address "
        "(tcp://host:8786) uses a running dask scheduler whose workers import pbsmc_robot; "
        "default: a local process pool",
    )  # fmt: skip
    parser.add_argument(
        "--workers", type=int, default=None,
        help="processes of the local pool or of --dask local (default: the CPU count; "
        "ignored with a scheduler address)",
    )  # fmt: skip
    parser.add_argument(
        "--no-tradeoff", action="store_true", help="skip the r / s, boundary-layer and horizon sweeps"
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run the campaign and write its report (the same records whichever executor runs it)."""
    from pbsmc_apps.studies import campaign
    from pbsmc_apps.studies.campaign.report import table_markdown, write_report
    from pbsmc_apps.studies.executors import open_executor

    robot = load_robot(args)
    duration = args.duration or (4.0 if args.quick else 6.0)
    setup = campaign.default_setup(robot, duration=duration, bandwidth=args.bandwidth)
    scenarios = campaign.QUICK_SCENARIOS if args.quick else campaign.FULL_SCENARIOS
    discretization = args.discretization
    count = len(campaign.controller_specs(discretization))
    print(f"{robot.name}: {count} controllers x {len(scenarios)} scenarios, {duration:g} s each, "
          f"factor {setup.factor}, PBSMC {discretization}", file=sys.stderr)  # fmt: skip
    where = "a local process pool" if args.dask is None else f"Dask ({args.dask})"
    print(f"executor: {where}", file=sys.stderr)
    with open_executor(args.dask, args.workers) as pool:
        result = campaign.run_campaign(setup, scenarios=scenarios, discretization=discretization, executor=pool)
        tradeoff = horizon = None
        if not args.no_tradeoff:
            sweep = [s for s in scenarios if s.name in ("exact", "matched step")]
            tradeoff = campaign.run_campaign(
                setup, scenarios=sweep, registry="tradeoff", discretization=discretization, executor=pool
            )
            if discretization == "implicit":
                # the implicit law's horizon h' and estimate gain alpha: under noise, and under the
                # matched step for what a longer horizon or a smaller alpha costs in rejection
                step = [s for s in scenarios if s.name == "matched step"]
                horizon = campaign.run_campaign(
                    setup,
                    scenarios=[campaign.NOISE_SCENARIO, campaign.ENCODER_SCENARIO, *step],
                    registry="horizon",
                    executor=pool,
                )
    paths = write_report(result, Path(args.out), tradeoff, robot.name, horizon)
    print(table_markdown(result))
    for name, part in (("campaign", result), ("trade-off sweep", tradeoff), ("horizon sweep", horizon)):
        if part is not None and part.failed:
            print(f"{name}: {len(part.failed)} of {len(part.records)} runs failed (rows of status 'failed'): "
                  + "; ".join(f"{r.controller} / {r.scenario}: {r.message}" for r in part.failed),
                  file=sys.stderr)  # fmt: skip
    for path in paths:
        print(f"wrote {path}")
    return 0
