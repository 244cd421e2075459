"""Subcommands of the ``pbsmc`` program, one module each.

Every module here defines ``NAME`` (the subcommand), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``; :mod:`pbsmc_apps.cli` discovers
them, so adding a subcommand is adding a module. Heavy imports go inside ``run``.
"""
