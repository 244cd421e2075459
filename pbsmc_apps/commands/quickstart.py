"""``pbsmc quickstart``: the paper's 2-DoF controller, torques and diagnostics."""

from __future__ import annotations

import argparse

NAME = "quickstart"
HELP = "build the paper's 2-DoF controller and print torques and diagnostics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options: it runs on the bundled urdf/planar_2dof.urdf."""


def run(args: argparse.Namespace) -> int:
    """Print the quickstart report."""
    from pbsmc_apps.studies.quickstart import run_quickstart

    print(run_quickstart())
    return 0
