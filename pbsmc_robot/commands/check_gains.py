"""``pbsmc check-gains``: is Lambda~ = K T + T^T K^T positive over the joint range? Which K is?

Examples::

    pbsmc check-gains --robot planar --gains '[[2,0],[2,2]]'
    pbsmc check-gains --robot panda --factor symmetric --gains scalar:2
    pbsmc check-gains --urdf arm.urdf --lock-joint gripper --search --structure lower
    pbsmc check-gains --robot ur5 --search --out results/

Gains are read by :func:`pbsmc_robot.feasibility.parse_gains` (``2.5``, ``scalar:2.5``,
``diag:1,2,3``, ``[1,2,3]`` or ``[[2,0],[2,2]]``); ``--search`` prints the gains it finds in
the same form. The exit status is 0 when the gains are feasible, 1 when not.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pbsmc_robot.commands._robots import add_robot_arguments, load_robot

NAME = "check-gains"
HELP = "check that Lambda~ = K T + T^T K^T stays positive over the joint range, or --search gains that do"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc check-gains``."""
    add_robot_arguments(parser, default="planar")
    parser.add_argument(
        "--factor",
        choices=["cholesky", "symmetric", "auto"],
        default=None,
        help="momentum factor T(q); default cholesky for a check, auto (the search chooses) with --search",
    )
    what = parser.add_mutually_exclusive_group()
    what.add_argument(
        "--gains", default=None, help="K: 2.5, scalar:2.5, diag:1,2,3, [1,2,3] or [[2,0],[2,2]] (default: I)"
    )
    what.add_argument("--search", action="store_true", help="search gains instead of checking given ones")
    parser.add_argument(
        "--structure",
        choices=["scalar", "diagonal", "lower", "full"],
        default="diagonal",
        help="structure of the searched K (default diagonal)",
    )
    parser.add_argument(
        "--objective",
        choices=["norm", "rate"],
        default="norm",
        help="search: margin per unit ||K|| (norm, default) or per unit fastest mode (rate)",
    )
    parser.add_argument(
        "--control-rate", type=float, default=1000.0, help="controller sampling rate, Hz (default 1000)"
    )
    parser.add_argument(
        "--step-ratio",
        type=float,
        default=0.05,
        help="largest fastest-mode x control period accepted; the search scales K to it (default 0.05)",
    )
    parser.add_argument(
        "--required-margin", type=float, default=None, help="search: margin eps (1/s) to meet with the least gain"
    )
    parser.add_argument("--samples", type=int, default=None, help="Sobol samples (default 8192 check, 4096 search)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the Sobol scrambling (default 0)")
    parser.add_argument("--time-budget", type=float, default=None, help="seconds (default 10 check, 45 search)")
    parser.add_argument("--out", default=None, help="folder for check_gains.json (optional)")


def run(args: argparse.Namespace) -> int:
    """Check the given gains (or search them with ``--search``) and print the verdict."""
    import numpy as np

    from pbsmc_robot.feasibility import check_surface, parse_gains, search_gains
    from pbsmc_robot.surfaces import LinearSurface

    robot = load_robot(args)
    if args.search:
        factor = None if args.factor in (None, "auto") else args.factor
        found = search_gains(
            robot,
            factor,
            args.structure,
            objective=args.objective,
            control_rate=args.control_rate,
            step_ratio=args.step_ratio,
            required_margin=args.required_margin,
            n_samples=args.samples or 4096,
            seed=args.seed,
            time_budget=args.time_budget or 45.0,
        )
        print(found.summary())
        payload = {"mode": "search", **found.as_dict()}
        feasible = found.feasible
    else:
        factor = "cholesky" if args.factor in (None, "auto") else args.factor
        if args.gains is None:
            print("note: no --gains given: checking K = I")
            K = np.eye(robot.nv)
        else:
            K = parse_gains(args.gains, robot.nv)
        result = check_surface(
            robot,
            LinearSurface(K),
            factor,
            n_samples=args.samples or 8192,
            seed=args.seed,
            time_budget=args.time_budget or 10.0,
        )
        print(result.summary())
        payload = {"mode": "check", **result.as_dict()}
        feasible = result.feasible
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "check_gains.json").write_text(json.dumps(payload, indent=2))
        print(f"wrote {out / 'check_gains.json'}")
    return 0 if feasible else 1
