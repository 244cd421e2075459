"""``pbsmc tune``: choose the implicit law's r, k, h', alpha and gain scale within an arm's limits.

With ``--family`` it tunes other control-law families the same way, each over its own grid
(:mod:`~pbsmc_apps.studies.law_tuning.families`), and says which family wins within the limits.

Every candidate of the grid runs on the same seeded set of perturbed plants (payload at the
end effector, a factor on the URDF damping, every link's mass, CoM and inertia (``--link-error``),
rotor inertia (``--armature``) and joint damping (``--damping``) added, and with ``--coulomb`` the
arm's dry friction scaled), measured through the sensor preset (and the state observer of ``--observer``,
none by default); the chosen candidate has
the lowest worst-case RMSE among those that never exceed the URDF effort limits or the
torque-rate limit in any sample, and that survives a held-out validation on fresh plants with wider
model errors (``--validation-samples``, ``--validation-widening``; else the family's next candidate).
The candidates run with the law's own torque-rate limit at
that limit (``PBSMCController(limits=Limits(rate=...))``, less 1e-6 relative:
:func:`~pbsmc_apps.studies.law_tuning.evaluate.law_rate_limit`) unless ``--no-law-rate-limit``;
the law has no torque limit of its own, so the URDF effort limits stay an independent check.
Writes ``tuning.json``, ``report.md``, ``pareto.png`` and ``timing.json`` and prints the
choice as a ``pbsmc simulate`` command line. Runs go through a local process pool or a Dask
cluster (``--dask``); the results do not depend on which. docs/tuning.md.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from pbsmc_apps.commands._robots import add_robot_arguments, load_robot

NAME = "tune"
HELP = (
    "tune the implicit PBSMC law (r, k, h', alpha, gain scale) on seeded perturbed plants within the torque limits; "
    "--family: the baselines too, each over its own grid, and the winner"
)

EXIT_NO_CANDIDATE = 3
"""Exit code when no candidate meets the limits (the closest one is shown)."""

EXIT_HELP = """\
selection and exit codes:
  Every candidate's sampled loop is first checked on the --samples plants (the linear
  check of pbsmc check-loop; --no-screen: none): an unstable one is rejected before
  its runs. Every other candidate runs on the same plants (payload, URDF damping factor,
  link errors, armature, added damping and, with --coulomb, dry friction, drawn with
  --seed), with the law's own torque-rate limit at --torque-rate-limit (less 1e-6
  relative; --no-law-rate-limit: none, the limit is only checked). A candidate is
  feasible when every run completes and no run exceeds a URDF effort limit or
  --torque-rate-limit on any joint; each family picks the lowest worst-case RMSE, to 3
  significant digits (ties: lower peak torque rate, then grid order). That pick then
  runs on --validation-samples fresh plants with --validation-widening times the model
  errors; if a run does not complete, the family's next candidate is validated instead.
  The chosen one is the best validated pick. With an --observer, each family's pick
  also runs without it on the same validation plants: a pick the observer makes worse
  on any plant is reported as not meeting the observer rule (it stays the pick; tune
  that family with --observer none). With none feasible, the closest (smallest
  normalized violation) is shown.
  0  a candidate was chosen (printed as a pbsmc simulate command line)
  2  bad arguments, no feasible gains, or a library error (nothing tuned)
  3  no candidate meets the limits or survives validation: the closest (or the
     tuning's pick) is shown
"""


def _floats(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one number")
    return values


def _observer_gains(text: str) -> tuple[float | None, ...]:
    """``--momentum-observer``: comma-separated K_O (1/s) and ``none``."""
    values: list[float | None] = []
    for part in (x.strip() for x in text.split(",")):
        if not part:
            continue
        if part == "none":
            values.append(None)
            continue
        try:
            values.append(float(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected K_O values (1/s) or none, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one K_O value or none")
    return tuple(values)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pbsmc tune``."""
    from pbsmc_apps.studies.law_tuning import candidates as grid
    from pbsmc_apps.studies.law_tuning import plants
    from pbsmc_apps.studies.law_tuning.families import DEFAULT_FAMILIES, FAMILY_NAMES
    from pbsmc_robot.observers.state import OBSERVERS

    def listed(values: tuple[float, ...], sep: str = ",") -> str:
        return sep.join(f"{v:g}" for v in values)

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EXIT_HELP
    add_robot_arguments(parser, default="ur5")
    parser.add_argument("--out", default="out/tune", help="output folder (default out/tune)")
    limits = parser.add_argument_group("limits")
    limits.add_argument(
        "--torque-rate-limit", type=float, default=1000.0, metavar="NM_PER_S",
        help="torque-rate limit of every joint, N m/s (default 1000, the Panda's); the torque limits are the "
        "URDF effort limits",
    )  # fmt: skip
    limits.add_argument(
        "--no-law-rate-limit", action="store_true",
        help="run the candidates without the law's own torque-rate limit (default: the law holds every command "
        "within --torque-rate-limit, less 1e-6 relative, of the previous one; with this option the limit is "
        "only checked)",
    )  # fmt: skip
    plant = parser.add_argument_group("plants (Monte Carlo model errors)")
    plant.add_argument("--samples", type=int, default=8, help="perturbed plants per candidate (default 8)")
    plant.add_argument("--seed", type=int, default=0, help="seed of the plants and the noise (default 0)")
    plant.add_argument(
        "--payload", type=float, nargs=2, default=None, metavar=("LOW", "HIGH"),
        help=f"payload range at the end effector, kg (default 0 to {100 * plants.DEFAULT_PAYLOAD_FRACTION:g}%% "
        "of the arm's mass)",
    )  # fmt: skip
    plant.add_argument(
        "--friction-scale", type=float, nargs=2, default=plants.DEFAULT_FRICTION_SCALE, metavar=("LOW", "HIGH"),
        help=f"range of the factor on each joint's URDF damping (default {listed(plants.DEFAULT_FRICTION_SCALE, ' ')})",
    )  # fmt: skip
    plant.add_argument(
        "--link-error", type=float, default=plants.DEFAULT_LINK_ERROR, metavar="E",
        help=f"relative error of every link, drawn per body and physically consistent: mass x(1 +- E), CoM moved by "
        f"up to E radii of gyration, inertia about the CoM within (1 +- E) on every axis; 0 <= E <= 0.9 "
        f"(default {plants.DEFAULT_LINK_ERROR:g}; docs/tuning.md for the sources)",
    )  # fmt: skip
    plant.add_argument(
        "--armature", type=float, nargs=2, default=plants.DEFAULT_ARMATURE, metavar=("LOW", "HIGH"),
        help="range of the rotor inertia (armature) added to each joint, kg m^2, drawn per joint "
        f"(default {listed(plants.DEFAULT_ARMATURE, ' ')})",
    )  # fmt: skip
    plant.add_argument(
        "--damping", type=float, nargs=2, default=plants.DEFAULT_DAMPING, metavar=("LOW", "HIGH"),
        help="range of the viscous damping added to each joint's URDF damping, N m s/rad, drawn per joint "
        f"(default {listed(plants.DEFAULT_DAMPING, ' ')})",
    )  # fmt: skip
    plant.add_argument(
        "--coulomb", type=float, nargs=2, default=plants.DEFAULT_COULOMB_SCALE, metavar=("LOW", "HIGH"),
        help="range of the factor on each joint's dry (Coulomb and breakaway) friction of the arm's table "
        "(docs/tuning.md; the Panda's is identified, others assumed), drawn per joint (default 0 0: none)",
    )  # fmt: skip
    plant.add_argument(
        "--validation-samples", type=int, default=None, metavar="N",
        help="fresh plants (own seeds) each family's choice is validated on (default: --samples; 0: no validation)",
    )  # fmt: skip
    plant.add_argument(
        "--validation-widening", type=float, default=plants.DEFAULT_VALIDATION_WIDENING, metavar="W",
        help="factor on every model error of the validation plants, about its nominal value (default "
        f"{plants.DEFAULT_VALIDATION_WIDENING:g}; >= 1)",
    )  # fmt: skip
    plant.add_argument(
        "--no-screen", action="store_true",
        help="simulate every candidate; by default a candidate whose sampled loop is unstable on the tuning's "
        "plants (pbsmc check-loop's linear check, docs/stability.md) is rejected before its runs",
    )  # fmt: skip
    plant.add_argument(
        "--sensor", choices=("ideal", "franka-like", "ur-like"), default="franka-like",
        help="what the controller measures (docs/simulation.md, Sensors; default franka-like: quantized q, "
        "filtered-difference velocity, one period of delay); ideal: exact q and v",
    )  # fmt: skip
    plant.add_argument(
        "--observer", choices=tuple(OBSERVERS), default="none",
        help="a state observer at the end of every run's measurement chain (docs/observer.md): none (default), "
        "eso (model-based: q, p and a joint disturbance, w_o = 150 rad/s, the sensor's delay predicted over) or "
        "kinematic (model-free: q and v from the encoder by a steady-state Kalman filter, the delay predicted by "
        "kinematics); the law gets its q_hat and p_hat",
    )  # fmt: skip
    plant.add_argument("--noise", action="store_true",
                       help="add Gaussian noise to the measurement (1e-4 rad on q, 1e-3 rad/s on v)")  # fmt: skip
    law = parser.add_argument_group("candidate grid (comma-separated values)")
    law.add_argument(
        "--family", default=",".join(DEFAULT_FAMILIES), metavar="LIST",
        help=f"control-law families to tune the same way, comma-separated: {', '.join(FAMILY_NAMES)}, or all "
        "(default pbsmc); each over its own grid (docs/tuning.md, Families), the options below are pbsmc's",
    )  # fmt: skip
    law.add_argument("--r", type=_floats, default=grid.DEFAULT_EXPONENTS, metavar="LIST",
                     help=f"potential exponents r, 1 <= r < 2 (default {listed(grid.DEFAULT_EXPONENTS)})")  # fmt: skip
    law.add_argument("--k", type=_floats, default=grid.DEFAULT_POTENTIAL_GAINS, metavar="LIST",
                     help=f"potential gains k (default {listed(grid.DEFAULT_POTENTIAL_GAINS)})")  # fmt: skip
    law.add_argument(
        "--horizon-periods", type=_floats, default=grid.DEFAULT_HORIZON_PERIODS, metavar="LIST",
        help=f"horizons h' in control periods, h'/h (default {listed(grid.DEFAULT_HORIZON_PERIODS)})",
    )  # fmt: skip
    law.add_argument(
        "--disturbance-gain", type=_floats, default=grid.DEFAULT_DISTURBANCE_GAINS, metavar="LIST",
        help=f"disturbance-estimate gains alpha in [0, 1] (default {listed(grid.DEFAULT_DISTURBANCE_GAINS)})",
    )  # fmt: skip
    law.add_argument(
        "--bandwidth-scale", type=_floats, default=grid.DEFAULT_BANDWIDTH_SCALES, metavar="LIST",
        help=f"factors b on the default surface gain, K = b K_0 (default {listed(grid.DEFAULT_BANDWIDTH_SCALES)})",
    )  # fmt: skip
    law.add_argument(
        "--momentum-observer", type=_observer_gains, default=grid.DEFAULT_MOMENTUM_OBSERVERS, metavar="LIST",
        help="K_O (1/s) of the law's generalized-momentum observer, and none (default none: the one-sample "
        "estimate alone); e.g. none,30,100 with --disturbance-gain 0 compares the two estimates",
    )  # fmt: skip
    run = parser.add_argument_group("runs")
    run.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run (default 5)")
    run.add_argument("--control-rate", type=float, default=None,
                     help="controller rate, Hz (default: the sensor preset's, 1000 for ideal)")  # fmt: skip
    run.add_argument("--amplitude", type=float, default=0.3, help="joint sinusoid amplitude, rad (default 0.3)")
    run.add_argument(
        "--gains", default=None, help="base surface gain K_0 ('2.5', 'diag:1,2,3', ...); default: searched"
    )
    run.add_argument("--factor", choices=("cholesky", "symmetric"), default=None,
                     help="momentum factor (default: the gain search chooses; cholesky with --gains)")  # fmt: skip
    run.add_argument("--search-budget", type=float, default=None,
                     help="optional time limit of the gain search, s (default none: deterministic)")  # fmt: skip
    where = parser.add_argument_group("executor")
    where.add_argument(
        "--dask", default=None, metavar="ADDRESS",
        help="run on a Dask cluster: a scheduler address (tcp://HOST:8786) or 'local' (a LocalCluster); "
        "default: a local process pool",
    )  # fmt: skip
    where.add_argument("--workers", type=int, default=None,
                       help="workers of the local pool or LocalCluster (default: the executor's)")  # fmt: skip
    where.add_argument("--no-progress", action="store_true",
                       help="no progress on stderr (a bar on a terminal, else a line per tenth of runs)")  # fmt: skip


def _check(args: argparse.Namespace) -> float:
    """Check the options before anything slow runs; return the control rate, Hz.

    Raises:
        ParameterError: A bad number, range or sample count, or a control rate the sensor preset is not for.
    """
    from pbsmc_apps.studies.law_tuning.families import parse_families
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.simulation.sensors import sensor_preset

    parse_families(args.family)
    rate_limit = args.torque_rate_limit
    if not (rate_limit > 0.0 and math.isfinite(rate_limit)):
        raise ParameterError(f"--torque-rate-limit must be a positive number of N m/s (e.g. 1000), got {rate_limit!r}")
    if args.samples < 1:
        raise ParameterError(f"--samples must be at least 1, got {args.samples}")
    if args.seed < 0:
        raise ParameterError(f"--seed must be >= 0, got {args.seed}")
    if not (args.duration > 0.0 and math.isfinite(args.duration)):
        raise ParameterError(f"--duration must be a positive number of seconds, got {args.duration!r}")
    for option, values in (("--coulomb", args.coulomb), ("--armature", args.armature), ("--damping", args.damping),
                           ("--friction-scale", args.friction_scale)):  # fmt: skip
        _check_range(option, values)
    from pbsmc_robot.simulation.inertia_error import MAX_RELATIVE_ERROR

    if not (0.0 <= args.link_error <= MAX_RELATIVE_ERROR):
        raise ParameterError(
            f"--link-error must lie in [0, {MAX_RELATIVE_ERROR:g}] (e.g. 0.3), got {args.link_error!r}"
        )
    if args.validation_samples is not None and args.validation_samples < 0:
        raise ParameterError(f"--validation-samples must be >= 0 (0: no validation), got {args.validation_samples}")
    if not (args.validation_widening >= 1.0 and math.isfinite(args.validation_widening)):
        raise ParameterError(f"--validation-widening must be a finite factor >= 1, got {args.validation_widening!r}")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers must be at least 1, got {args.workers}")
    preset = sensor_preset(args.sensor)
    rate = args.control_rate if args.control_rate is not None else (preset.control_rate or 1000.0)
    if not (rate > 0.0 and math.isfinite(rate)):
        raise ParameterError(f"--control-rate must be a positive number of Hz, got {rate!r}")
    if preset.control_rate is not None and abs(rate - preset.control_rate) > 1e-9 * preset.control_rate:
        raise ParameterError(
            f"--sensor {args.sensor} is a {preset.control_rate:g} Hz sensor; leave out --control-rate or pass "
            f"--control-rate {preset.control_rate:g} (or --sensor ideal for another rate)"
        )
    _check_observer(args.observer, rate)
    return float(rate)


def _check_observer(name: str, rate: float) -> None:
    """Refuse an unknown observer, or one whose bandwidth is too high for the control rate (ParameterError)."""
    from pbsmc_robot.exceptions import ParameterError
    from pbsmc_robot.observers.state import as_observer

    observer = as_observer(name)
    if observer is not None:
        try:
            observer.gains_at(1.0 / rate)  # the eso's bound on w_o h; the kinematic's admit any (docs/observer.md)
        except ParameterError as exc:
            raise ParameterError(f"--observer {name} at --control-rate {rate:g}: {exc}") from None


def _check_range(option: str, values: tuple[float, float]) -> None:
    """Refuse a range that is not ``0 <= LOW <= HIGH``, both finite (ParameterError naming ``option``)."""
    from pbsmc_robot.exceptions import ParameterError

    low, high = values
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
        raise ParameterError(
            f"{option} needs two finite values 0 <= LOW <= HIGH (e.g. {option} 0.5 1.5; 0 0 for none), "
            f"got {low:g} {high:g}"
        )


def robot_flags(args: argparse.Namespace) -> str:
    """The arm's options as given: ``--robot NAME`` or ``--urdf PATH``, ``--lock-joint J``, ``--keep-gripper``."""
    if args.urdf:
        parts = [f"--urdf {shlex.quote(str(args.urdf))}"]
    else:
        parts = [f"--robot {args.robot or args.robot_default}"]
    parts += [f"--lock-joint {shlex.quote(j)}" for j in args.lock_joint or ()]
    if args.keep_gripper:
        parts.append("--keep-gripper")
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Tune, write the outputs, print the choice; 0 when a candidate was chosen, 3 when none meets the limits.

    A library error propagates to ``cli.main``, which prints it and returns 2.
    """
    from pbsmc_apps.studies.defaults import default_gains, default_joint_trajectory
    from pbsmc_apps.studies.executors import announce_compile, open_executor
    from pbsmc_apps.studies.law_tuning import (
        CandidateGrid,
        Limits,
        TuningSetup,
        Uncertainty,
        arm_mass,
        law_rate_limit,
        tune,
    )
    from pbsmc_apps.studies.law_tuning.families import parse_families
    from pbsmc_apps.studies.law_tuning.report import outcome_lines, summary_table, write_outputs
    from pbsmc_apps.studies.law_tuning.screen import loop_screen
    from pbsmc_robot.feasibility.check import check_surface
    from pbsmc_robot.feasibility.gains_text import format_gains, parse_gains
    from pbsmc_robot.surfaces import LinearSurface

    start = time.perf_counter()
    control_rate = _check(args)
    families = parse_families(args.family)
    grid = CandidateGrid(args.r, args.k, args.horizon_periods, args.disturbance_gain, args.bandwidth_scale,
                         momentum_observers=args.momentum_observer)  # fmt: skip
    ranges: dict[str, Any] = {
        "friction_scale": tuple(args.friction_scale), "coulomb_scale": tuple(args.coulomb),
        "link_error": args.link_error, "armature": tuple(args.armature), "damping": tuple(args.damping),
    }  # fmt: skip
    payload = tuple(args.payload) if args.payload is not None else (0.0, 0.0)
    Uncertainty(payload, **ranges).widened(args.validation_widening)  # checked before the arm loads
    robot = load_robot(args)
    if args.payload is None:
        payload = Uncertainty.default(robot).payload
    uncertainty = Uncertainty(payload, **ranges)
    n_validation = args.samples if args.validation_samples is None else args.validation_samples
    limits = Limits(tuple(float(x) for x in robot.effort_limit), args.torque_rate_limit)
    trajectory, box = default_joint_trajectory(robot, amplitude=args.amplitude)
    if args.gains:
        K = parse_gains(args.gains, robot.nv)
        factor = args.factor or "cholesky"
        check = check_surface(robot, LinearSurface(K), factor=factor, region=box.widened(robot))
        print(f"gains given: {format_gains(K)} ({factor}); {check.summary()}", file=sys.stderr)
        # no wall time in what tuning.json keeps
        gain_search = (f"given: {format_gains(K)} ({factor}); {'feasible' if check.feasible else 'INFEASIBLE'}, "
                       f"margin {check.margin:.6g} 1/s; certificate {check.status_text}")  # fmt: skip
        if not check.feasible:
            print("warning: Lambda~ is not positive over the trajectory's region with these gains", file=sys.stderr)
    else:
        print("searching the surface gains K_0 (Lambda~ positive over the trajectory's region) ...", file=sys.stderr,
              flush=True)  # fmt: skip
        search = default_gains(robot, box, factor=args.factor, control_rate=control_rate,
                               time_budget=args.search_budget)  # fmt: skip
        print(search.summary(), file=sys.stderr)
        if not search.feasible:
            print("pbsmc tune: error: no feasible gains found; pass --gains or --factor symmetric", file=sys.stderr)
            return 2
        K, factor, gain_search = search.K, search.factor, f"searched: {search.verdict}"
    law_limit = None if args.no_law_rate_limit else law_rate_limit(args.torque_rate_limit)
    setup = TuningSetup(robot, trajectory, trajectory(0.0)[0], K, factor, args.duration, control_rate,
                        None if args.sensor == "ideal" else args.sensor, bool(args.noise), law_limit,
                        None if args.observer == "none" else args.observer)  # fmt: skip
    observed = "" if args.observer == "none" else f", observer {args.observer}"
    where = f"Dask ({args.dask})" if args.dask else "a local process pool"
    law_text = "the law unlimited" if law_limit is None else f"the law's rate limit {law_limit:.9g} N m/s"
    from pbsmc_apps.studies.law_tuning.families import PBSMC, baseline_grid

    count = sum(len(grid) if f == PBSMC else len(baseline_grid(f)) for f in families)
    family_text = "" if families == (PBSMC,) else f" of {len(families)} families ({', '.join(families)})"
    print(f"{robot.name}: {count} candidates{family_text} x {args.samples} plants = {count * args.samples} runs of "
          f"{args.duration:g} s, sensor {args.sensor}{observed}, {law_text}, through {where}", file=sys.stderr,
          flush=True)  # fmt: skip
    if n_validation:
        bare = ("" if args.observer == "none" else f", and {n_validation} more per family without the observer "
                f"{args.observer} (the observer rule; at most {len(families) * n_validation})")  # fmt: skip
        print(f"then the validation: {n_validation} fresh plants with {args.validation_widening:g}x the model errors, "
              f"{n_validation} runs per family and candidate validated (at least {len(families) * n_validation})"
              f"{bare}", file=sys.stderr, flush=True)  # fmt: skip
    announce_compile()
    with open_executor(args.dask, args.workers) as executor:
        result = tune(setup, grid, uncertainty, args.samples, limits, executor, seed=args.seed,
                      progress=not args.no_progress, families=families, validation_samples=n_validation,
                      widening=args.validation_widening,
                      screen=None if args.no_screen else loop_screen)  # fmt: skip
    flags = robot_flags(args)
    context = {
        "robot": {
            "name": robot.name,
            "joint_names": list(robot.joint_names),
            "nv": robot.nv,
            "flags": flags,
            "arm_mass": arm_mass(robot),
        },  # fmt: skip
        "gain_search": gain_search,
    }
    elapsed = time.perf_counter() - start
    validation_runs = 0 if result.validation is None else result.validation.runs
    validation_time = (
        0.0 if result.validation is None else float(sum(r.wall_time for r in result.validation.all_results))
    )
    timing = {"wall_time": elapsed, "runs_wall_time": result.wall_time, "runs": len(result.results),
              "validation_runs": validation_runs, "validation_runs_wall_time": validation_time,
              "executor": args.dask or "local process pool", "workers": args.workers}  # fmt: skip
    print(f"writing the outputs into {args.out}", file=sys.stderr, flush=True)
    paths = write_outputs(result, Path(args.out), context=context, robot_label=robot.name, robot_flags=flags,
                          amplitude=args.amplitude, timing=timing)  # fmt: skip
    print(summary_table(result.summaries))
    print()
    for line in outcome_lines(result, flags, args.amplitude):
        print(line)
    for path in paths:
        print(f"wrote {path}")
    print(f"{len(result.results)} runs and {validation_runs} validation runs in {elapsed:.1f} s", file=sys.stderr)
    return 0 if result.selection.found else EXIT_NO_CANDIDATE
