"""Command-line options of the control law and its gain search.

Shared by ``pbsmc simulate`` and the task-tracking examples: one spelling, one help text.
"""

from __future__ import annotations

import argparse

from pbsmc_robot.controllers.pbsmc import DEFAULT_DISTURBANCE_GAIN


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
