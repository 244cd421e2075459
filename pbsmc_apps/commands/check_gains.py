"""``pbsmc check-gains``: is Lambda~ = K T + T^T K^T positive over the joint range? Which K is?

Examples::

    pbsmc check-gains --robot planar --gains '[[2,0],[2,2]]'
    pbsmc check-gains --robot panda --factor symmetric --gains scalar:2
    pbsmc check-gains --urdf arm.urdf --lock-joint gripper --search --structure lower
    pbsmc check-gains --robot ur5 --search --out results/

Gains are read by :func:`pbsmc_robot.feasibility.gains_text.parse_gains` (``2.5``, ``scalar:2.5``,
``diag:1,2,3``, ``[1,2,3]`` or ``[[2,0],[2,2]]``); ``--search`` prints the gains it finds in
the same form. The output is a few plain lines (verdict, margin, worst pose, the certificate
in words); ``--verbose`` adds the solver's details (Sobol states, boxes of the branch and
bound, the search's linear programs). ``--search`` first says on stderr, in one line, what it
searches (:func:`search_progress`): on a 6-joint arm it takes a minute or more. An infeasible
result ends with what to try. The exit
status is 0 when the gains are feasible, 1 when not, 2 for a bad command line (checked
before anything slow runs).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbsmc_apps.commands._robots import add_robot_arguments, load_robot

if TYPE_CHECKING:
    import numpy as np

    from pbsmc_robot.feasibility.result import FeasibilityResult
    from pbsmc_robot.feasibility.search_result import GainSearchResult

NAME = "check-gains"
HELP = "check that Lambda~ = K T + T^T K^T stays positive over the joint range, or --search gains that do"

DEFAULT_SAMPLES = {"check": 8192, "search": 4096}
"""Sobol states of a check and of a search when ``--samples`` is not given."""

SEARCH_ONLY = ("structure", "objective", "required_margin", "step_ratio", "control_rate")
"""Options that only ``--search`` uses (a check notes them as ignored)."""


def _number(kind: str, test: Any, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and test(value)):
        raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number("a positive number", lambda x: x > 0, text)


def _ratio(text: str) -> float:
    return _number("a number in (0, 1] (the fastest mode times the control period)", lambda x: 0 < x <= 1, text)


def _count(text: str) -> int:
    value = _number("a positive whole number", lambda x: x >= 1 and x == int(x), text)
    return int(value)


def _seed(text: str) -> int:
    value = _number("a whole number >= 0", lambda x: x >= 0 and x == int(x), text)
    return int(value)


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
        default=None,
        help="search: structure of K (default diagonal)",
    )
    parser.add_argument(
        "--objective",
        choices=["norm", "rate"],
        default=None,
        help="search: margin per unit fastest mode (rate, the library default) or per unit ||K|| (norm)",
    )
    parser.add_argument(
        "--control-rate", type=_positive, default=None, help="search: controller sampling rate, Hz (default 1000)"
    )
    parser.add_argument(
        "--step-ratio",
        type=_ratio,
        default=None,
        help="search: largest fastest-mode x control period accepted; K is scaled to it (default 0.05)",
    )
    parser.add_argument(
        "--required-margin", type=_positive, default=None, help="search: margin eps (1/s) to meet with the least gain"
    )
    parser.add_argument(
        "--samples",
        type=_count,
        default=None,
        help=f"Sobol states (default {DEFAULT_SAMPLES['check']} check, {DEFAULT_SAMPLES['search']} search)",
    )
    parser.add_argument("--seed", type=_seed, default=0, help="seed of the Sobol scrambling (default 0)")
    parser.add_argument(
        "--time-budget",
        type=_positive,
        default=None,
        help="time limit, s (default: none; without one the result depends only on the options, not on the machine)",
    )
    parser.add_argument(
        "--max-boxes",
        type=_count,
        default=None,
        help="check: box budget of the certificate's branch and bound (default: the library's)",
    )
    parser.add_argument("--out", default=None, help="folder for check_gains.json (optional)")
    parser.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="also print the solver's details (Sobol states, boxes, linear programs, how the certificate went)",
    )


def robot_flags(args: argparse.Namespace) -> str:
    """The ``--robot`` / ``--urdf`` / ``--lock-joint`` part of a command line that loads the same arm."""
    if args.urdf:
        words = ["--urdf", args.urdf]
    else:
        words = ["--robot", args.robot or getattr(args, "robot_default", "planar")]
    for joint in args.lock_joint or ():
        words += ["--lock-joint", joint]
    return " ".join(shlex.quote(w) for w in words)


def _try(suggestions: list[tuple[str, str]]) -> list[str]:
    """``what to try:`` and one line per command, its reason as a shell comment (pastes as is)."""
    width = max(len(command) for command, _ in suggestions)
    return ["what to try:"] + [f"  {command:<{width}}  # {why}" for command, why in suggestions]


def check_suggestions(args: argparse.Namespace, K: np.ndarray, factor: str) -> list[str]:
    """What to try after an infeasible check of ``K`` with ``factor``: command lines and why."""
    import numpy as np

    arm = f"pbsmc check-gains {robot_flags(args)}"
    k = f"{float(np.linalg.norm(K, 2)) or 1.0:.4g}"
    scalar = bool(np.allclose(K, K[0, 0] * np.eye(K.shape[0])) and K[0, 0] > 0)
    found: list[tuple[str, str]] = []
    if factor != "symmetric" or not scalar:
        found.append(
            (f"{arm} --factor symmetric --gains {k}", "K = k I, symmetric factor: Lambda~ = 2k M^-1/2 > 0, certified")
        )
    found.append((f"{arm} --search", "the gain and the factor with the largest worst-case margin"))
    if factor == "cholesky":
        found.append((f"{arm} --search --factor cholesky --structure lower", "keep the Cholesky factor"))
    return _try(found)


def search_suggestions(args: argparse.Namespace, found: GainSearchResult) -> list[str]:
    """What to try after a search that found no feasible gain: command lines and why."""
    arm = f"pbsmc check-gains {robot_flags(args)} --search"
    tries: list[tuple[str, str]] = []
    if found.factor != "symmetric" or found.structure != "scalar":
        tries.append((f"{arm} --factor symmetric --structure scalar", "K = k I, symmetric factor: always feasible"))
    if found.structure in ("scalar", "diagonal"):
        tries.append((f"{arm} --factor {found.factor} --structure lower", "a lower-triangular K has more freedom"))
    return _try(tries or [(f"{arm}", "let the search choose the factor")])


def progress(line: str) -> None:
    """One line on stderr at the start of a slow phase (flushed: it shows before the phase ends)."""
    print(line, file=sys.stderr, flush=True)


def search_progress(robot: str, factor: str | None, structure: str, samples: int, time_budget: float | None) -> str:
    """The line printed when ``--search`` starts: what it searches, on how many states, how long it may take."""
    factors = f"the {factor} factor" if factor else "both factors"
    limit = f"at most {time_budget:g} s" if time_budget else "no time limit (--time-budget S sets one)"
    return (
        f"searching {structure} gains for {robot} with {factors} on {samples} Sobol states, then checking them "
        f"on fresh states: can take minutes on a 6- or 7-joint arm; {limit}"
    )


def _notes(args: argparse.Namespace) -> list[str]:
    """Options that do nothing in this mode, said on stderr; returns them (``--structure``...)."""
    if args.search:
        unused = ["--max-boxes"] if args.max_boxes is not None else []
    else:
        unused = [f"--{name.replace('_', '-')}" for name in SEARCH_ONLY if getattr(args, name) is not None]
        if args.factor == "auto":
            print("note: --factor auto is for --search; checking the cholesky factor", file=sys.stderr)
    if unused:
        mode = "a check" if args.search else "--search"
        print(f"note: {', '.join(unused)} only appl{'ies' if len(unused) == 1 else 'y'} to {mode}; ignored",
              file=sys.stderr)  # fmt: skip
    return unused


def run(args: argparse.Namespace) -> int:
    """Check the given gains (or search them with ``--search``) and print the verdict.

    A library error propagates to ``cli.main``, which prints it and returns 2.
    """
    import numpy as np

    from pbsmc_robot.feasibility.budget import CheckBudget, SearchBudget
    from pbsmc_robot.feasibility.check import check_surface
    from pbsmc_robot.feasibility.gains_text import parse_gains
    from pbsmc_robot.feasibility.goal import GainGoal
    from pbsmc_robot.feasibility.search import search_gains
    from pbsmc_robot.surfaces import LinearSurface

    ignored = _notes(args)
    robot = load_robot(args)
    result: FeasibilityResult
    if args.search:
        factor = None if args.factor in (None, "auto") else args.factor
        goal = GainGoal(
            objective=args.objective or "rate", step_ratio=args.step_ratio or 0.05, required_margin=args.required_margin
        )
        structure = args.structure or "diagonal"
        samples = args.samples or DEFAULT_SAMPLES["search"]
        progress(search_progress(robot.name, factor, structure, samples, args.time_budget))
        found = search_gains(
            robot,
            factor,
            structure,
            control_rate=args.control_rate or 1000.0,
            goal=goal,
            budget=SearchBudget(n_samples=samples, seed=args.seed, time_budget=args.time_budget),
        )
        print(found.summary(args.verbose))
        if not found.feasible:
            print("\n".join(search_suggestions(args, found)))
        payload = {"mode": "search", **found.as_dict()}
        feasible = found.feasible
    else:
        factor = "cholesky" if args.factor in (None, "auto") else args.factor
        if args.gains is None:
            print("note: no --gains given: checking K = I")
            K = np.eye(robot.nv)
        else:
            K = parse_gains(args.gains, robot.nv)
        boxes: dict[str, Any] = {} if args.max_boxes is None else {"max_boxes": args.max_boxes}
        budget = CheckBudget(
            n_samples=args.samples or DEFAULT_SAMPLES["check"], seed=args.seed, time_budget=args.time_budget, **boxes
        )
        result = check_surface(robot, LinearSurface(K), factor, budget=budget)
        print(result.summary(args.verbose))
        if not result.feasible:
            print("\n".join(check_suggestions(args, K, factor)))
        payload = {"mode": "check", **result.as_dict()}
        feasible = result.feasible
    payload["locked_joints"] = [lock.name for lock in robot.locked_joints]  # the joints the notice names
    payload["ignored_options"] = ignored  # the options the note names
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "check_gains.json").write_text(json.dumps(payload, indent=2))
        print(f"wrote {out / 'check_gains.json'}")
    return 0 if feasible else 1
