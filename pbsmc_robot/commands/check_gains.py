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
import xml.etree.ElementTree as ElementTree
from pathlib import Path

NAME = "check-gains"
HELP = "check that Lambda~ = K T + T^T K^T stays positive over the joint range, or --search gains that do"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc check-gains``."""
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--robot", default=None, help="example-robot-data name (ur5, panda, z1, kinova...) or 'planar' (default)"
    )
    source.add_argument("--urdf", default=None, help="URDF file of the arm")
    parser.add_argument(
        "--lock-joint",
        action="append",
        default=None,
        metavar="JOINT",
        help="lock this joint (repeat); default: lock mimic gripper joints with a notice",
    )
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


def gripper_joints(urdf_path: str) -> list[str]:
    """Joints of mimic pairs in a URDF (the mimicking joint and the one it follows), in file order."""
    try:
        root = ElementTree.parse(urdf_path).getroot()
    except (ElementTree.ParseError, OSError):
        return []
    found: list[str] = []
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None:
            for name in (mimic.get("joint", ""), joint.get("name", "")):
                if name and name not in found:
                    found.append(name)
    return found


def load_robot(args: argparse.Namespace):  # noqa: ANN201 - RobotModel, imported lazily
    """The arm of ``--robot`` / ``--urdf`` / ``--lock-joint``; grippers locked with a notice."""
    from pbsmc_robot.exceptions import UnsupportedModelError
    from pbsmc_robot.model import RobotModel
    from pbsmc_robot.quickstart import planar_arm

    locks = args.lock_joint
    if args.urdf:
        path = args.urdf
        if locks is None:
            locks = gripper_joints(path)
            if locks:
                print(
                    f"note: locking the gripper joints {', '.join(locks)} (a mimic pair: the arm must be fully "
                    "actuated); pass --lock-joint to choose"
                )
        return RobotModel.from_urdf(path, locked_joints=locks)
    name = args.robot or "planar"
    if name == "planar":
        return planar_arm() if not locks else RobotModel.from_urdf(_planar_path(), locked_joints=locks)
    try:
        return RobotModel.from_example_robot_data(name, locked_joints=locks or ())
    except UnsupportedModelError:
        if locks is not None:
            raise
        import example_robot_data as erd

        auto = gripper_joints(str(getattr(erd.load(name), "urdf", "") or ""))
        if not auto:
            raise
        print(
            f"note: locking the gripper joints {', '.join(auto)} of {name} (a mimic pair: the arm must be fully "
            "actuated); pass --lock-joint to choose"
        )
        return RobotModel.from_example_robot_data(name, locked_joints=auto)


def _planar_path() -> Path:
    from pbsmc_robot.quickstart import bundled_urdf

    return bundled_urdf("planar_2dof.urdf")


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
