"""Per-step cost on the Panda: ``compute`` and the compiled linear entry alone, best of many short batches.

Run from a tree's root (its numba cache warm)::

    PYTHONPATH=. python benchmarks/step_cost.py

The best of 60 batches of 2000 calls reads through the load of a shared machine better than a
mean. ``compute`` gets 2000 distinct momenta (a repeated sample would be held as stale); the
entry alone is called on one fixed state with the step's arguments, whatever the tree names
its workspace (the record of issue 27, or the five arrays before it). Prints one JSON line, us.
"""

from __future__ import annotations

import json
import os
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

BATCH, REPEAT = 2000, 60


def _best(call: Callable[[int], Any]) -> float:
    """Best mean time of one call over :data:`REPEAT` batches of :data:`BATCH` calls, us."""
    best = np.inf
    for r in range(REPEAT):
        start = time.perf_counter()
        for i in range(BATCH):
            call(r * BATCH + i)
        best = min(best, (time.perf_counter() - start) / BATCH)
    return round(best * 1e6, 2)


def main() -> None:
    """Time each controller's ``compute`` and its linear entry; print JSON."""
    from panda_setup import panda_parts

    import pbsmc_robot as pr
    from pbsmc_robot import law

    warnings.simplefilter("ignore")
    robot, traj, surface, potential, off = panda_parts()
    n = robot.nv
    makers: dict[str, Callable[[], Any]] = {
        "cholesky explicit": lambda: pr.PBSMCController(
            robot, traj, surface, potential, "cholesky", discretization=pr.ExplicitStep(1e-3), **off
        ),
        "cholesky implicit": lambda: pr.PBSMCController(
            robot, traj, surface, potential, "cholesky", discretization=pr.ImplicitStep(1e-3), **off
        ),
        "symmetric explicit": lambda: pr.PBSMCController(
            robot, traj, surface, potential, "symmetric", discretization=pr.ExplicitStep(1e-3), **off
        ),
        "kpes cholesky": lambda: pr.KPESController(robot, traj, surface, potential, 1.0, "cholesky", **off),
    }
    q = robot.neutral() + 0.05
    p = robot.momentum_from_velocity(q, 0.1 * np.ones(n))
    momenta = [p + 1e-9 * i for i in range(BATCH)]
    out: dict[str, Any] = {"load": round(os.getloadavg()[0], 2)}
    for name, make in makers.items():
        ctrl = make()

        def step(k: int, ctrl: Any = ctrl) -> Any:
            return ctrl.compute(q, momenta[k % BATCH], 1e-3 * k)

        compute_us = _best(step)
        terms = ctrl._dynamics.update(q, p, False)
        q_d, qd_d, qdd_d = traj(0.0)
        args = (*terms, p, False, q, q_d, qd_d, qdd_d, law.STEP_ADVANCE, 1e-3, 1e-3)
        if hasattr(ctrl, "_record"):
            storage: tuple[Any, ...] = (ctrl._record,)
        else:
            storage = (ctrl._config, ctrl._mats, ctrl._vecs, ctrl._saved_mats, ctrl._saved_vecs)
        kernel = ctrl._linear_kernel

        def entry(
            k: int, kernel: Any = kernel, args: tuple[Any, ...] = args, storage: tuple[Any, ...] = storage
        ) -> Any:
            return kernel(*args, *storage)

        entry_us = _best(entry)
        out[name] = {"compute_us": compute_us, "entry_us": entry_us}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
