"""pbsmc_apps: the studies and the ``pbsmc`` command line, built on the :mod:`pbsmc_robot` library.

The library core (``pbsmc_robot``) never imports this package; a test enforces it. Here live
what a user runs rather than what a controller needs: the paper's reproduction, the comparison
campaign, ``pbsmc tune``, the benchmark, run reports and plots (``studies/``), the command line
(``cli.py``, one module per subcommand in ``commands/``) and its exit codes (``exit_codes.py``).
"""

from pbsmc_apps.studies.reproduction import reproduce_paper

__all__ = ["reproduce_paper"]
