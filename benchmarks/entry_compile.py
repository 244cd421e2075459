"""The first compute of a Panda PBSMC (explicit, implicit) and KPES controller, and the signatures compiled.

For a cold compile, run it with a numba cache folder of its own (the tree's cache is left alone)::

    NUMBA_CACHE_DIR=$(mktemp -d) PYTHONPATH=. /usr/bin/time -v python benchmarks/entry_compile.py

Prints JSON: the seconds of each controller's construction and first ``compute`` (the compile,
or the cache load), then of the rest of a session (writable and read-only q and p, momentum
and velocity inputs), the signatures of the compiled entries and of every compiled function of
the package (``len(dispatcher.signatures)``). It uses the public API only, so it runs on any
tree of the package.
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

ENTRY_NAMES = (
    "linear_step",
    "general_momentum",
    "general_torque",
    "general_reaching_start",
    "general_torque_from_step",
    "linear_surface_torque",
)
"""Names of the compiled entries (``linear_surface_torque``: the name of the fused entries before issue 27)."""


def main() -> None:
    """Time the first computes, then count the signatures (JSON on stdout)."""
    from numba.core.dispatcher import Dispatcher
    from panda_setup import panda_parts

    import pbsmc_robot as pr

    warnings.simplefilter("ignore")
    robot, traj, surface, potential, off = panda_parts()
    n = robot.nv
    makers: dict[str, Callable[[], Any]] = {
        "pbsmc_explicit": lambda: pr.PBSMCController(
            robot, traj, surface, potential, discretization=pr.ExplicitStep(1e-3), **off
        ),
        "pbsmc_implicit": lambda: pr.PBSMCController(
            robot, traj, surface, potential, discretization=pr.ImplicitStep(1e-3), **off
        ),
        "kpes": lambda: pr.KPESController(robot, traj, surface, potential, 1.0, **off),
    }
    q = robot.neutral() + 0.05
    p = robot.momentum_from_velocity(q, 0.1 * np.ones(n))
    seconds: dict[str, float] = {}
    controllers = []
    for name, make in makers.items():
        start = time.perf_counter()
        ctrl = make()
        ctrl.compute(q, p, 0.0)
        seconds[name] = round(time.perf_counter() - start, 2)
        controllers.append(ctrl)
    q_frozen, p_frozen = q.copy(), p.copy()
    q_frozen.flags.writeable = False
    p_frozen.flags.writeable = False
    start = time.perf_counter()
    for ctrl in controllers:
        for k, (qk, pk) in enumerate([(q, p), (q_frozen, p_frozen), (q, p_frozen), (q_frozen, p)]):
            ctrl.compute(qk, pk, 1e-3 * (k + 1))
            ctrl.compute_from_velocity(qk, pk, 1e-3 * (k + 1) + 5e-4)
    seconds["rest_of_session"] = round(time.perf_counter() - start, 2)
    counts: dict[str, int] = {}
    for module_name, module in list(sys.modules.items()):
        if module_name.startswith("pbsmc_robot"):
            for attr, obj in vars(module).items():
                if isinstance(obj, Dispatcher) and obj.signatures and obj.py_func.__module__ == module_name:
                    counts[f"{module_name}.{attr}"] = len(obj.signatures)
    entries = {k: v for k, v in counts.items() if k.rsplit(".", 1)[1] in ENTRY_NAMES}
    report = {"first_compute_s": seconds, "entry_signatures": entries, "all_signatures": sum(counts.values()),
              "functions": len(counts)}  # fmt: skip
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
