"""Studies and apps built on the library core.

Defaults for a new arm, run reports, task tracking, the comparison campaign, the paper's
reproduction, the benchmark and the quickstart. The library core (model, momentum, law,
potentials, surfaces, trajectories, controllers, feasibility, simulation) never imports
this package.
"""
