"""Command-line options of the control law and its gain search.

Shared by ``pbsmc simulate`` and the task-tracking examples: one spelling, one help text.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN, Discretization, ExplicitStep, ImplicitStep
from pbsmc_robot.limits.bundle import Limits


def add_law_arguments(parser: argparse.ArgumentParser) -> None:
    """``--discretization``, ``--horizon``, ``--disturbance-gain`` and ``--search-budget``."""
    parser.add_argument("--search-budget", type=float, default=None,
                        help="optional time limit of the gain search, s (default: none)")  # fmt: skip
    parser.add_argument(
        "--discretization", choices=("implicit", "explicit"), default="implicit",
        help="implicit: proximal reaching step, no chattering (default); explicit: grad U(sigma_k), as printed",
    )  # fmt: skip
    parser.add_argument(
        "--horizon", type=float, default=None, metavar="SECONDS",
        help="implicit law: horizon h' of the reaching step, s (default: one control period); "
        "larger passes less noise into the torque, rejects disturbances more slowly",
    )  # fmt: skip
    parser.add_argument(
        "--disturbance-gain", type=float, default=None, metavar="ALPHA",
        help=f"implicit law: gain alpha in [0, 1] of the one-sample disturbance estimate "
        f"(default {DEFAULT_DISTURBANCE_GAIN:g}; 0: off)",
    )  # fmt: skip


def discretization_from_args(args: argparse.Namespace, control_rate: float) -> Discretization:
    """The law's step from ``--discretization``, ``--horizon``, ``--disturbance-gain`` at ``control_rate`` Hz.

    The one conversion of these options: the value it returns travels unchanged to the
    controller. Checked before anything slow runs (the gain search).

    Raises:
        ParameterError: ``--horizon`` or ``--disturbance-gain`` with the explicit law, a control
            rate that is not a positive number of Hz, or a horizon or gain that
            :class:`~pbsmc_robot.discretization.ImplicitStep` refuses (named by its option).
    """
    from pbsmc_robot.exceptions import ParameterError

    if not (control_rate > 0.0 and math.isfinite(control_rate)):
        raise ParameterError(f"--control-rate must be a positive number of Hz, got {control_rate!r}")
    period = 1.0 / control_rate
    if args.discretization == ExplicitStep.name:
        given = [flag for flag, value in (("--horizon", args.horizon), ("--disturbance-gain", args.disturbance_gain))
                 if value is not None]  # fmt: skip
        if given:
            verb, them = ("applies", "it") if len(given) == 1 else ("apply", "them")
            raise ParameterError(
                f"{' and '.join(given)} {verb} to the implicit law only; drop {them} or use --discretization implicit"
            )
        return ExplicitStep(period)
    gain = DEFAULT_DISTURBANCE_GAIN if args.disturbance_gain is None else args.disturbance_gain
    try:
        return ImplicitStep(period, args.horizon, gain)
    except ParameterError as exc:  # the step's own message, in the spelling of the command line
        text = str(exc)
        if text.startswith("horizon"):
            raise ParameterError(f"--{text} (e.g. {2.0 * period:g} for two control periods)") from None
        raise ParameterError(f"--disturbance-gain{text.removeprefix('disturbance_gain')} (0: no estimate)") from None


def add_momentum_observer_argument(parser: argparse.ArgumentParser) -> None:
    """``--momentum-observer K_O``: the generalized-momentum observer as the law's disturbance estimate."""
    parser.add_argument(
        "--momentum-observer", type=float, default=None, metavar="K_O",
        help="gain K_O (1/s) of a generalized-momentum observer whose estimate of the external joint torque "
        "the law compensates (PBSMCController(residual_gain=K_O); e.g. 50; combine with "
        "--disturbance-gain 0 to replace the one-sample estimate; default: none)",
    )  # fmt: skip


def momentum_observer_from_args(args: argparse.Namespace) -> float | None:
    """``--momentum-observer`` checked: a positive finite K_O (1/s), or None (off).

    Raises:
        ParameterError: A value that is not a positive number of 1/s.
    """
    from pbsmc_robot.exceptions import ParameterError

    gain = args.momentum_observer
    if gain is not None and not (gain > 0.0 and math.isfinite(gain)):
        raise ParameterError(
            f"--momentum-observer must be a positive number of 1/s (the observer's bandwidth K_O, e.g. 50), "
            f"got {gain!r}; leave it out for no observer"
        )
    return None if gain is None else float(gain)


URDF = "urdf"
"""The value of ``--law-torque-limit`` that means the URDF effort limits."""


def add_law_limit_arguments(parser: argparse.ArgumentParser) -> None:
    """``--law-torque-limit`` and ``--law-torque-rate-limit``: the limits the controller itself enforces.

    Only for commands that pass them to the controller (:func:`law_limit_options`): ``pbsmc simulate``.
    """
    parser.add_argument(
        "--law-torque-limit", default=None, metavar="N_M",
        help="the controller's own torque limit, N m per joint: a number, a comma-separated list of one per "
        "joint, or 'urdf' (the URDF effort limits); every command lies within it (default: none)",
    )  # fmt: skip
    parser.add_argument(
        "--law-torque-rate-limit", type=float, default=None, metavar="N_M_PER_S",
        help="the controller's own torque-rate limit, N m/s: every command lies within this rate of the previous "
        "one, the first within it of g(q) (default: none); --torque-rate-limit is the verdict's threshold",
    )  # fmt: skip


def _torque_limit_text(text: str) -> str | tuple[float, ...]:
    """``--law-torque-limit`` read: :data:`URDF` or positive numbers (not yet checked against the arm)."""
    from pbsmc_robot.exceptions import ParameterError

    if text.strip().lower() == URDF:
        return URDF
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        values = ()
    if not values or not all(v > 0.0 for v in values):  # NaN fails too
        raise ParameterError(
            f"--law-torque-limit must be a positive number of N m, one per joint (comma-separated) or 'urdf', "
            f"got {text!r}"
        )
    return values


def check_law_limits(args: argparse.Namespace) -> None:
    """Check ``--law-torque-limit`` and ``--law-torque-rate-limit`` before anything slow runs.

    Raises:
        ParameterError: A limit that is not a positive number (or list, or 'urdf').
    """
    from pbsmc_robot.exceptions import ParameterError

    if args.law_torque_limit is not None:
        _torque_limit_text(args.law_torque_limit)
    rate = args.law_torque_rate_limit
    if rate is not None and not (rate > 0.0 and math.isfinite(rate)):
        raise ParameterError(f"--law-torque-rate-limit must be a positive number of N m/s (e.g. 1000), got {rate!r}")


def law_limit_options(args: argparse.Namespace, effort_limit: np.ndarray) -> Limits:
    """The controller's :class:`~pbsmc_robot.limits.bundle.Limits` (``torque`` and ``rate``; the default guard).

    Args:
        args: The parsed options (``law_torque_limit``, ``law_torque_rate_limit``).
        effort_limit: The arm's URDF effort limits ``(nv,)``, N m (for ``urdf`` and the joint count).

    Raises:
        ParameterError: A bad limit, a list of the wrong length, or ``urdf`` on an arm without effort limits.
    """
    from pbsmc_robot.exceptions import ParameterError

    check_law_limits(args)
    effort = np.asarray(effort_limit, dtype=float)
    options: dict = {}
    if args.law_torque_limit is not None:
        value = _torque_limit_text(args.law_torque_limit)
        if value == URDF:
            if not np.all(np.isfinite(effort)):
                raise ParameterError(
                    "--law-torque-limit urdf: the URDF gives no effort limit for some joints; pass the limits in N m"
                )
            options["torque"] = effort.copy()
        elif len(value) == 1:
            options["torque"] = value[0]
        elif len(value) == effort.size:
            options["torque"] = np.asarray(value, dtype=float)
        else:
            raise ParameterError(
                f"--law-torque-limit has {len(value)} values for an arm of {effort.size} joints; give one number or "
                f"{effort.size}"
            )
    if args.law_torque_rate_limit is not None:
        options["rate"] = float(args.law_torque_rate_limit)
    return Limits(**options)


def law_limit_line(controller: object) -> str | None:
    """One printable line of the controller's own limits and how often they acted, or None without limits."""
    torque = getattr(controller, "torque_limit", None)
    rate = getattr(controller, "torque_rate_limit", None)
    if torque is None and rate is None:
        return None

    def text(value: np.ndarray | None, unit: str) -> str:
        if value is None:
            return "none"
        arr = np.asarray(value, dtype=float)
        shown = f"{arr[0]:g}" if np.all(arr == arr[0]) else ",".join(f"{x:g}" for x in arr)
        return f"{shown} {unit}"

    limited = getattr(controller, "limited_steps", None)
    acted = "" if limited is None else f"; they changed the law's torque at {limited} control steps"
    return f"law limits: torque {text(torque, 'N m')}, torque rate {text(rate, 'N m/s')}{acted}"
