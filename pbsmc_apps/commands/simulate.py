"""``pbsmc simulate``: any fully-actuated arm, a default trajectory, gains from the checker.

The law runs with the implicit (proximal) reaching step by default, sampled at the control
period h with horizon h' (``--horizon``, default h) and the one-sample disturbance estimate
(``--disturbance-gain``); ``--discretization explicit`` runs the paper's law sampled as
printed. ``--law-torque-limit`` and ``--law-torque-rate-limit`` are the limits the controller
itself enforces inside its step (``PBSMCController(limits=Limits(torque=..., rate=...))``);
``--momentum-observer K_O`` runs the law with a generalized-momentum observer's estimate of the
external joint torque compensated (``PBSMCController(residual_gain=K_O)``; docs/math.md, "The
momentum observer as the estimate").
``--torque-rate-limit`` (default :data:`~pbsmc_apps.studies.defaults.DEFAULT_TORQUE_RATE_LIMIT`, on
every arm; ``none`` turns the check off) and the URDF effort limits are what the verdict checks. The math of
the implicit step: ``docs/math.md``, section "Sampled-time implementation: the implicit
reaching step".

Every argument is checked before the arm is loaded, and those that need the arm (``--gains``, a
``--law-torque-limit`` list) right after, before the gain search. The searched default gains
come from the gain cache when it holds them (:mod:`pbsmc_apps.studies.gain_cache`, ``--no-cache``);
the search is summed up in one line (``--verbose``: its full report).

Every run ends with a verdict (:mod:`pbsmc_robot.simulation.verdict`): PASS, or FAIL with
one line per failed check naming its threshold; the exit code says which (:data:`EXIT_HELP`).

``--engine mujoco`` integrates the plant with MuJoCo on the same URDF and locked joints
(``--mujoco-integrator``, ``--mujoco-joint-limits``, ``--mujoco-floor``; the ``mujoco`` extra;
``docs/engines.md``); everything else is the same.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pbsmc_apps.commands._robots import add_robot_arguments, load_robot
from pbsmc_apps.commands.law_options import (
    add_law_arguments,
    add_law_limit_arguments,
    add_momentum_observer_argument,
)
from pbsmc_apps.exit_codes import exit_code
from pbsmc_apps.studies.defaults import DEFAULT_TORQUE_RATE_LIMIT, DEFAULT_TORQUE_RATE_SOURCE
from pbsmc_robot.limits.bundle import Limits
from pbsmc_robot.observers.prediction import DEFAULT_LATENCY_POLICY, LATENCY_POLICIES
from pbsmc_robot.observers.state import OBSERVERS
from pbsmc_robot.simulation.engines import PLANT_ENGINES

if TYPE_CHECKING:
    from pbsmc_robot.discretization import Discretization
    from pbsmc_robot.model import RobotModel
    from pbsmc_robot.simulation.result import SimulationResult
    from pbsmc_robot.simulation.verdict_records import RunVerdict

NAME = "simulate"
HELP = "simulate PBSMC tracking on an example-robot-data arm or a URDF; metrics, verdict, plots, replay"

EXIT_HELP = f"""\
verdict and exit codes:
  The run ends with "verdict: PASS" or "verdict: FAIL (...)" and one line per check.
  Tracking: the largest joint error after the settling time (half the run) against
  --tolerance (default per joint: 1% of the peak-to-peak range of the desired
  trajectory, at least 1e-3 rad); still converging: that error is above the tolerance
  and fell by more than half between the two halves of the window. Limits: the applied
  torque against the URDF effort limits, the torque rate against --torque-rate-limit
  (default {DEFAULT_TORQUE_RATE_LIMIT:g} N m/s on every joint, Franka's documented per-joint limit; 'none': not
  checked), torque clipped by --saturate.
  0  pass
  2  bad arguments, no feasible gains, or a library error (nothing simulated)
  3  tracking: missed the tolerance, or still converging
  4  a limit: effort limit exceeded, torque-rate limit exceeded, or torque saturated
  5  the run did not complete (diverged, controller or integrator failure)
  With several failures the highest code is returned.
"""


NONE = "none"
"""``--torque-rate-limit none``: the verdict does not check the torque rate."""


def _rate_limit_arg(text: str) -> float | str:
    """``--torque-rate-limit`` read: a number (checked later, with the other options) or :data:`NONE`."""
    if text.strip().lower() == NONE:
        return NONE
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a number of N m/s (e.g. 1000) or 'none' (no check), got {text!r}"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc simulate``."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXIT_HELP
    add_robot_arguments(parser, default="ur5")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds (default 5)")
    parser.add_argument("--out", default="out/simulate", help="output folder (default out/simulate)")
    parser.add_argument("--control-rate", type=float, default=1000.0, help="controller rate, Hz (default 1000)")
    parser.add_argument("--k", type=float, default=2.0, help="potential gain k of U = k ||sigma||_s^r (default 2)")
    parser.add_argument(
        "--r", type=float, default=1.0,
        help="potential power r, 1 <= r < 2 (default 1: the sliding mode, which rejects a constant disturbance "
        "such as an unknown payload; the implicit step makes it smooth: docs/simulation.md)",
    )  # fmt: skip
    parser.add_argument("--s", type=float, default=2.0, help="potential norm s >= 1 (default 2)")
    parser.add_argument(
        "--gains", default=None, help="surface gain K ('2.5', 'diag:1,2,3', '[[..],[..]]'); default: searched"
    )
    parser.add_argument("--factor", choices=("cholesky", "symmetric"), default=None,
                        help="momentum factor (default: the gain search chooses; cholesky with --gains)")  # fmt: skip
    parser.add_argument("--amplitude", type=float, default=0.3, help="joint sinusoid amplitude, rad (default 0.3)")
    add_law_arguments(parser)
    add_law_limit_arguments(parser)
    add_momentum_observer_argument(parser)
    parser.add_argument(
        "--tolerance", type=float, default=None, metavar="RAD",
        help="tracking tolerance of the verdict, rad (m for prismatic joints), on the largest joint error after "
        "the settling time (default per joint: 1%% of the range of the desired trajectory, at least 1e-3)",
    )  # fmt: skip
    parser.add_argument(
        "--torque-rate-limit", type=_rate_limit_arg, default=None, metavar="NM_PER_S",
        help=f"torque-rate limit of the verdict on every joint, N m/s, or 'none' not to check it (default "
        f"{DEFAULT_TORQUE_RATE_LIMIT:g}: Franka's documented per-joint limit, used for every arm)",
    )  # fmt: skip
    parser.add_argument("--saturate", action="store_true", help="clip torques at the URDF effort limits")
    engine = parser.add_argument_group("plant engine (docs/engines.md)")
    engine.add_argument(
        "--engine", choices=tuple(PLANT_ENGINES), default="pinocchio",
        help="integrate the plant with the library's Pinocchio plant (default) or with MuJoCo on the same URDF "
        "(pip install \".[mujoco]\")",
    )  # fmt: skip
    engine.add_argument(
        "--mujoco-integrator", choices=("implicitfast", "implicit", "rk4", "euler"), default=None,
        help="MuJoCo's integrator (default implicitfast: damping implicit, the scheme of the Pinocchio plant)",
    )  # fmt: skip
    engine.add_argument(
        "--mujoco-joint-limits", action="store_true", help="MuJoCo enforces the URDF joint ranges (default off)"
    )
    engine.add_argument(
        "--mujoco-floor", type=float, default=None, metavar="Z",
        help="a floor at height Z (m) the arm's collision meshes touch in MuJoCo (default none)",
    )  # fmt: skip
    parser.add_argument(
        "--sensor", choices=("ideal", "franka-like", "ur-like"), default="ideal",
        help="what the controller measures: exact q and p (ideal, default), or a sensor preset: quantized "
        "q, filtered-difference velocity, one period of delay (docs/simulation.md, Sensors); match "
        "--control-rate to the preset (franka-like 1000 Hz, ur-like 500 Hz)",
    )  # fmt: skip
    parser.add_argument(
        "--observer", choices=tuple(OBSERVERS), default="none",
        help="a state observer between the sensor and the controller (docs/observer.md): none (default), eso "
        "(model-based: q, p and a joint disturbance, w_o = 150 rad/s, the sensor's delay predicted over) or "
        "kinematic (model-free: q and v from the encoder, the delay predicted by kinematics); allowed with "
        "--sensor ideal too",
    )  # fmt: skip
    parser.add_argument(
        "--latency-policy", choices=LATENCY_POLICIES, default=DEFAULT_LATENCY_POLICY,
        help="how the controller handles the sensor's delay (docs/simulation.md, The time a sample carries): "
        f"predict (the sample moved on over the delay, or the observer's present estimate; default "
        f"{DEFAULT_LATENCY_POLICY}) or sample (the delayed sample compared with q_d at its own time)",
    )  # fmt: skip
    parser.add_argument(
        "--verbose", action="store_true",
        help="after the one line on the gains, print the gain search's full report (or the check of --gains)",
    )  # fmt: skip
    parser.add_argument(
        "--no-cache", action="store_true",
        help="search the default gains again: neither read nor write the gain cache (docs/simulation.md)",
    )  # fmt: skip
    parser.add_argument("--no-html", action="store_true", help="do not export the meshcat replay")
    parser.add_argument("--open", action="store_true", help="serve the replay live in meshcat and wait for Enter")


def engine_options(args: argparse.Namespace) -> dict:
    """:func:`~pbsmc_robot.simulation.simulator.simulate` keywords of ``--engine`` and the ``--mujoco-*`` options.

    Checked before anything slow runs (the gain search); with ``--engine mujoco`` MuJoCo is imported.

    Raises:
        ParameterError: A ``--mujoco-*`` option without ``--engine mujoco``, a floor height that is
            not finite, or MuJoCo not installed (with the install command).
    """
    from pbsmc_robot.exceptions import ParameterError

    engine = getattr(args, "engine", "pinocchio")
    given = [flag for flag, value in (("--mujoco-integrator", args.mujoco_integrator),
                                      ("--mujoco-joint-limits", args.mujoco_joint_limits or None),
                                      ("--mujoco-floor", args.mujoco_floor)) if value is not None]  # fmt: skip
    if engine != "mujoco":
        if given:
            verb = "applies" if len(given) == 1 else "apply"
            raise ParameterError(f"{' and '.join(given)} {verb} to the MuJoCo plant only; add --engine mujoco")
        return {}
    from pbsmc_robot.mujoco_model import MujocoOptions, import_mujoco

    import_mujoco()
    if args.mujoco_floor is not None and not math.isfinite(args.mujoco_floor):
        raise ParameterError(f"--mujoco-floor must be a finite height in m, got {args.mujoco_floor!r}")
    options = MujocoOptions(joint_limits=bool(args.mujoco_joint_limits), floor=args.mujoco_floor)
    return {
        "engine": "mujoco",
        "mujoco_integrator": args.mujoco_integrator or "implicitfast",
        "mujoco_options": options if options.constraints else None,
    }


def torque_rate_limit(args: argparse.Namespace) -> tuple[float | None, str]:
    """The verdict's torque-rate limit, N m/s on every joint (None: not checked), and where it comes from.

    Raises:
        ParameterError: A limit that is not a positive number.
    """
    from pbsmc_robot.exceptions import ParameterError

    rate = args.torque_rate_limit
    if rate is None:
        return DEFAULT_TORQUE_RATE_LIMIT, DEFAULT_TORQUE_RATE_SOURCE
    if rate == NONE:
        return None, "--torque-rate-limit none"
    if not (rate > 0.0 and math.isfinite(rate)):
        raise ParameterError(
            f"--torque-rate-limit must be a positive number of N m/s (e.g. 1000) or 'none' (no check), got {rate!r}"
        )
    return float(rate), "--torque-rate-limit"


def torque_rate_line(limit: float | None, source: str) -> str:
    """The printed line: which torque-rate limit the verdict checks and where it comes from."""
    if limit is None:
        return f"torque-rate limit: not checked ({source})"
    change = "; --torque-rate-limit N or none to change" if source != "--torque-rate-limit" else ""
    return f"torque-rate limit: {limit:g} N m/s on every joint ({source}{change})"


def verdict_options(args: argparse.Namespace) -> dict:
    """:func:`~pbsmc_robot.simulation.verdict.run_verdict` keywords of ``--tolerance``, ``--torque-rate-limit``.

    Checked before anything slow runs (the gain search).

    Raises:
        ParameterError: A tolerance or a torque-rate limit that is not a positive number.
    """
    from pbsmc_robot.exceptions import ParameterError

    if args.tolerance is not None and not (args.tolerance > 0.0 and math.isfinite(args.tolerance)):
        raise ParameterError(
            f"--tolerance must be a positive number of rad (e.g. 1e-3), got {args.tolerance!r}; "
            "leave it out for the default (1% of the range of the desired trajectory)"
        )
    return {"tolerance": args.tolerance, "torque_rate_limit": torque_rate_limit(args)[0]}


def verdict_lines(verdict: RunVerdict, joint_names: list[str], rate_source: str = "--torque-rate-limit") -> list[str]:
    """The printed verdict block: ``verdict: PASS``/``FAIL (...)`` with the exit code, one line per check.

    ``rate_source``: where the torque-rate limit came from (:func:`torque_rate_limit`).
    """
    from pbsmc_robot.simulation.verdict_records import DEFAULT_TOLERANCE_FLOOR, DEFAULT_TOLERANCE_FRACTION

    rule = f"{100 * DEFAULT_TOLERANCE_FRACTION:g}% of the range of q_d, at least {DEFAULT_TOLERANCE_FLOOR:g} rad"
    tol_hint = "--tolerance" if not verdict.default_tolerance else f"default: {rule}; set --tolerance"
    rate_hint = rate_source if rate_source == "--torque-rate-limit" else f"{rate_source}; set --torque-rate-limit"
    hints = {"tolerance": tol_hint, "convergence": tol_hint, "torque_rate": rate_hint}
    lines = verdict.lines(joint_names, hints)
    lines[0] += f" -> exit {exit_code(verdict)}"
    if verdict.torque_rate_limit is None:
        lines.append(f"  ----  torque rate not checked ({rate_source})")
    return lines


def _law_limits_summary(controller: object) -> dict:
    """``law_torque_limit_Nm``, ``law_torque_rate_limit_Nm_per_s`` (None: none) and ``limited_steps``, JSON-ready."""

    def listed(value: object) -> list[float | None] | None:
        if value is None:
            return None
        return [float(x) if math.isfinite(x) else None for x in np.asarray(value, dtype=float)]

    return {
        "law_torque_limit_Nm": listed(getattr(controller, "torque_limit", None)),
        "law_torque_rate_limit_Nm_per_s": listed(getattr(controller, "torque_rate_limit", None)),
        "limited_steps": int(getattr(controller, "limited_steps", 0)),
    }


# ------------------------------------------------------------------------ the arguments, checked
@dataclasses.dataclass(frozen=True)
class _Options:
    """What the arguments give before the arm is loaded, checked (:func:`check_arguments`)."""

    step: Discretization
    potential: Any
    momentum_observer: float | None
    thresholds: dict
    rate_source: str
    plant_engine: dict


@dataclasses.dataclass(frozen=True)
class _ArmOptions:
    """What the arguments give once the arm is loaded, checked (:func:`check_arm_arguments`)."""

    limits: Limits
    trajectory: Any
    box: Any
    K: np.ndarray | None


def _positive(value: float, flag: str, unit: str, example: str) -> None:
    from pbsmc_robot.exceptions import ParameterError

    if not (value > 0.0 and math.isfinite(value)):
        raise ParameterError(f"{flag} must be a positive number of {unit} (e.g. {example}), got {value!r}")


def _check_potential(args: argparse.Namespace) -> Any:
    """``NormPotential(--k, --r, --s)``, refused in the command's words (Assumption asm_U)."""
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.potentials import NormPotential

    if not (args.k > 0.0 and math.isfinite(args.k)):
        raise ParameterError(f"--k must be a positive number (the potential's gain, e.g. 2), got {args.k!r}")
    if not (1.0 <= args.r < 2.0):
        raise ParameterError(f"--r must be in [1, 2) (Assumption asm_U: rho = (r-1)/r < 1/2), got {args.r!r}")
    if not args.s >= 1.0:
        raise ParameterError(f"--s must be at least 1 (the norm ||.||_s; 2: Euclidean), got {args.s!r}")
    return NormPotential(args.k, args.r, args.s)


def _check_sensor(args: argparse.Namespace) -> None:
    """A sensor preset at the control rate it is meant for."""
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.simulation.sensors import SENSOR_PRESETS

    rate = SENSOR_PRESETS[args.sensor].control_rate
    if rate is not None and abs(args.control_rate - rate) > 1e-9 * rate:
        raise ParameterError(
            f"--sensor {args.sensor} is meant for {rate:g} Hz but --control-rate is {args.control_rate:g}; "
            f"pass --control-rate {rate:g}, or --sensor ideal"
        )


def check_arguments(args: argparse.Namespace) -> _Options:
    """Every argument that needs no arm, checked before the arm is loaded (nothing slow has run).

    Raises:
        ParameterError: The first bad argument, named by its option.
    """
    from pbsmc_apps.commands.law_options import check_law_limits, discretization_from_args, momentum_observer_from_args
    from pbsmc_robot.exceptions import ParameterError

    step = discretization_from_args(args, args.control_rate)  # also the control rate
    if not (math.isfinite(args.duration) and round(args.duration * args.control_rate) >= 1):
        raise ParameterError(
            f"--duration must be a positive number of seconds covering at least one control period "
            f"(1/{args.control_rate:g} s), got {args.duration!r}"
        )
    _positive(args.amplitude, "--amplitude", "rad", "0.3")
    if args.search_budget is not None:
        _positive(args.search_budget, "--search-budget", "seconds", "30")
    potential = _check_potential(args)
    observer = momentum_observer_from_args(args)
    check_law_limits(args)
    thresholds = verdict_options(args)
    _check_sensor(args)
    plant_engine = engine_options(args)
    return _Options(step, potential, observer, thresholds, torque_rate_limit(args)[1], plant_engine)


def check_arm_arguments(args: argparse.Namespace, robot: RobotModel) -> _ArmOptions:
    """The arguments that need the arm (``--gains``, ``--law-torque-limit``), checked before any search.

    Raises:
        ParameterError, DimensionError: A gain of the wrong shape, a limit list of the wrong length.
    """
    from pbsmc_apps.commands.law_options import law_limit_options
    from pbsmc_apps.studies.defaults import default_joint_trajectory
    from pbsmc_robot.feasibility.gains_text import parse_gains

    limits = law_limit_options(args, robot.effort_limit)
    K = parse_gains(args.gains, robot.nv) if args.gains else None
    trajectory, box = default_joint_trajectory(robot, amplitude=args.amplitude)
    return _ArmOptions(limits, trajectory, box, K)


# ------------------------------------------------------------------------ the run
def run(args: argparse.Namespace) -> int:
    """Check the arguments, load the arm, choose gains, simulate, print metrics, write outputs.

    A library error propagates to ``cli.main``, which prints it and returns 2.
    """
    options = check_arguments(args)
    robot = load_robot(args)
    arm = check_arm_arguments(args, robot)
    chosen = _gains(args, robot, arm)
    if chosen is None:
        return 2
    K, factor, gain_record = chosen
    from pbsmc_robot.controllers.pbsmc import PBSMCController
    from pbsmc_robot.surfaces import LinearSurface

    controller = PBSMCController(robot, arm.trajectory, LinearSurface(K), options.potential, factor=factor,
                                 discretization=options.step, residual_gain=options.momentum_observer,
                                 limits=arm.limits)  # fmt: skip
    result = _simulate(args, robot, controller, options.plant_engine, options.thresholds)
    summary = _summary(args, robot, controller, result, K, factor, options)
    summary["gain_search"] = gain_record
    _print_run(args, result, summary, torque_rate_line(options.thresholds["torque_rate_limit"], options.rate_source))
    written = _write_outputs(args, robot, result, summary)
    for name in written:
        print(f"wrote {Path(args.out) / name}")
    print()
    assert result.verdict is not None
    for line in verdict_lines(result.verdict, robot.joint_names, options.rate_source):
        print(line)
    return exit_code(result.verdict)


def _gains(args: argparse.Namespace, robot: RobotModel, arm: _ArmOptions) -> tuple[np.ndarray, str, dict] | None:
    """K, its factor and where they came from (metrics.json's ``gain_search``); None: no feasible gains.

    Given gains are checked (a warning if Lambda~ is not positive); otherwise they are searched,
    or read from the gain cache. One line says which (``--verbose``: the full report).
    """
    from pbsmc_apps.studies.gain_cache import cached_default_gains
    from pbsmc_robot.feasibility.check import check_surface
    from pbsmc_robot.feasibility.gains_text import format_gains
    from pbsmc_robot.surfaces import LinearSurface

    if arm.K is not None:
        factor = args.factor or "cholesky"
        # No time limit: the check (and its certificate, within the library's box budget) is the same on any machine.
        check = check_surface(robot, LinearSurface(arm.K), factor=factor, region=arm.box.widened(robot))
        proof = "certified" if check.certified else "not certified (margin from samples)"
        state = "feasible" if check.feasible else "INFEASIBLE"
        print(f"gains: given {format_gains(arm.K)} ({factor} factor); checked: {state}, margin {check.margin:.4g} "
              f"1/s, {proof}, {check.time_s:.1f} s")  # fmt: skip
        if args.verbose:
            print(check.summary(verbose=True))
        if not check.feasible:
            print("warning: Lambda~ is not positive over the trajectory's region with these gains", file=sys.stderr)
        record = {"source": "given", "certified": bool(check.certified), "margin": float(check.margin)}
        return arm.K, factor, record
    choice = cached_default_gains(robot, arm.box, factor=args.factor, control_rate=args.control_rate,
                                  time_budget=args.search_budget, use_cache=not args.no_cache)  # fmt: skip
    print(choice.line())
    if args.verbose:
        print(choice.text)
    if not choice.feasible:
        print("pbsmc simulate: error: no feasible gains found; pass --gains or --factor symmetric", file=sys.stderr)
        return None
    return choice.K, choice.factor, choice.record()


def _simulate(
    args: argparse.Namespace, robot: RobotModel, controller: Any, plant_engine: dict, thresholds: dict
) -> SimulationResult:
    """The run from the trajectory's start, with the verdict of ``--tolerance`` and ``--torque-rate-limit``."""
    from pbsmc_apps.studies.simulation_options import plant_and_measurement
    from pbsmc_robot.simulation.simulator import simulate
    from pbsmc_robot.simulation.verdict import run_verdict

    q0 = controller.trajectory(0.0)[0]
    plant, measurement = plant_and_measurement(
        robot, saturate=args.saturate, sensor=None if args.sensor == "ideal" else args.sensor,
        observer=None if args.observer == "none" else args.observer, latency_policy=args.latency_policy,
        **plant_engine,
    )  # fmt: skip
    result = simulate(controller, args.duration, q0=q0, plant=plant, measurement=measurement)
    return dataclasses.replace(result, verdict=run_verdict(result, **thresholds))


def _summary(
    args: argparse.Namespace,
    robot: RobotModel,
    controller: Any,
    result: SimulationResult,
    K: Any,
    factor: str,
    options: _Options,
) -> dict:
    """The run's summary (metrics.json, and its printed ``lines``)."""
    from pbsmc_apps.commands.law_options import law_limit_line
    from pbsmc_apps.studies.run_report import run_summary
    from pbsmc_robot.feasibility.gains_text import format_gains

    rate_limit = options.thresholds["torque_rate_limit"]
    summary = run_summary(robot, result, torque_rate_limit=rate_limit, controller=controller)
    engine = options.plant_engine.get("engine", "pinocchio")
    summary.update({"robot": robot.name, "gains": format_gains(K), "factor": factor,
                    "potential": repr(controller.potential), "engine": engine, "integrator": result.integrator,
                    "sensor": args.sensor, "observer": args.observer, "latency_policy": args.latency_policy,
                    "torque_rate_limit_Nm_per_s": rate_limit,
                    "torque_rate_limit_source": options.rate_source})  # fmt: skip
    summary.update(_law_limits_summary(controller))
    limit_line = law_limit_line(controller)
    if limit_line is not None:
        summary["lines"] = [summary["lines"][0], limit_line, *summary["lines"][1:]]
    return summary


def _print_run(args: argparse.Namespace, result: SimulationResult, summary: dict, rate_line: str) -> None:
    """The plant, the torque-rate limit, the status and the verdict in one line, then the summary's lines."""
    verdict = result.verdict
    assert verdict is not None
    outcome = "PASS" if verdict.passed else f"FAIL ({', '.join(s.value for s in verdict.failure_names)}), see below"
    observer = "" if args.observer == "none" else f"; observer: {args.observer}"
    print(
        f"plant: {summary['engine']} ({result.integrator}, {result.plant_rate:g} Hz); sensor: {args.sensor}{observer}"
    )
    print(rate_line)
    print(f"status: {result.status} ({result.message}); verdict: {outcome}")
    for line in summary["lines"]:
        print(line)


def _write_outputs(args: argparse.Namespace, robot: RobotModel, result: SimulationResult, summary: dict) -> list[str]:
    """metrics.json, the plots, the replay (``--no-html``, ``--open``); the names written."""
    from pbsmc_apps.studies import plots

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps({k: v for k, v in summary.items() if k != "lines"}, indent=2))
    plots.plot_tracking(result, out / "tracking.png", robot.joint_names, f"{robot.name}: joint tracking error")
    plots.plot_sigma(result, out / "sigma.png", f"{robot.name}: sliding variables")
    plots.plot_torques(result, out / "torques.png", robot.effort_limit, robot.joint_names, f"{robot.name}: torques")
    written = ["metrics.json", "tracking.png", "sigma.png", "torques.png"]
    if not args.no_html or args.open:
        from pbsmc_robot.exceptions import ModelError
        from pbsmc_robot.visualization import export_html, serve

        try:
            if not args.no_html:
                export_html(robot, result, out / "replay.html")
                written.append("replay.html")
            if args.open:
                viewer = serve(robot, result, open_browser=True)
                print(f"meshcat replay at {viewer.url()}; press Enter to stop")
                input()
        except ModelError as exc:
            print(f"no replay: {exc}", file=sys.stderr)
    return written
