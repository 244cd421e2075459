"""Closed-loop runs per second of the campaign on each executor (docs/performance.md).

40 campaign runs (the 8 controllers of ``pbsmc compare`` in 5 scenarios: exact, payload
+20%, matched step, noise, 250 Hz), 2 s each, through ``run_campaign``:

* in this process, one thread (the serial reference);
* the local process pool, ``open_executor(workers=2)``;
* a Dask ``LocalCluster`` of 1 and of 2 workers, ``open_executor("local", workers=n)``;
* optionally a running scheduler (``--dask-address tcp://host:8786``).

For each: the time to open the executor (s), the first round (each worker process loads
the compiled kernels from numba's disk cache on its first run) and the steady rate (the
same 40 runs again, the best of ``--repeat`` rounds: the machine is shared), in runs per
second, and the speed-up over the serial rate. The records of every executor are checked to
be the serial ones (wall times aside).

    python examples/campaign_throughput.py --robot planar
    python examples/campaign_throughput.py --robot ur5 --runs 40 --duration 2
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from pbsmc_apps.studies import campaign
from pbsmc_apps.studies.executors import open_executor
from pbsmc_robot import RobotModel
from pbsmc_robot.bundled import bundled_urdf

SCENARIOS = ("exact", "payload +20%", "matched step", "noise", "250 Hz")


@dataclass(frozen=True)
class Throughput:
    """One executor's figures: seconds, runs per second, and the speed-up over serial."""

    executor: str
    open_s: float
    first_runs_per_s: float
    steady_runs_per_s: float
    speedup: float


def load(robot: str) -> RobotModel:
    """The planar arm (bundled URDF) or an example-robot-data arm by name."""
    if robot == "planar":
        return RobotModel.from_urdf(bundled_urdf("planar_2dof.urdf"))
    return RobotModel.from_example_robot_data(robot)


def _plan(runs: int) -> tuple[list[str], list[campaign.Scenario]]:
    """Controllers and scenarios giving ``runs`` runs (controller-major), from the quick set."""
    by_name = {s.name: s for s in campaign.QUICK_SCENARIOS}
    scenarios = [by_name[name] for name in SCENARIOS]
    labels = list(campaign.controller_specs())
    count = -(-runs // len(scenarios))  # ceil
    if count > len(labels):
        raise SystemExit(f"at most {len(labels) * len(scenarios)} runs")
    return labels[:count], scenarios


def _strip(result: campaign.CampaignResult) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.as_dict().items() if k != "wall_time"} for r in result.records]


def measure(
    robot: str = "planar", runs: int = 40, duration: float = 2.0, address: str | None = None, repeat: int = 3
) -> list[Throughput]:
    """Time the runs on each executor; return one :class:`Throughput` per executor."""
    setup = campaign.default_setup(load(robot), duration=duration)
    labels, scenarios = _plan(runs)
    n = len(labels) * len(scenarios)

    def timed(executor: Any) -> tuple[float, campaign.CampaignResult]:
        start = time.perf_counter()
        result = campaign.run_campaign(setup, labels, scenarios, executor=executor, progress=False)
        return time.perf_counter() - start, result

    with ThreadPoolExecutor(1) as serial:
        timed(serial)  # this process's kernels and caches, once
        rounds = [timed(serial) for _ in range(repeat)]
    serial_s, reference = min(rounds, key=lambda r: r[0])
    rows = [Throughput("in-process, 1 thread", 0.0, n / serial_s, n / serial_s, 1.0)]
    configs: list[tuple[str, str | None, int | None]] = [
        ("process pool, 2 workers", None, 2),
        ("Dask LocalCluster, 1 worker", "local", 1),
        ("Dask LocalCluster, 2 workers", "local", 2),
    ]
    if address:
        configs.append((f"Dask scheduler {address}", address, None))
    for name, dask, workers in configs:
        start = time.perf_counter()
        with open_executor(dask, workers) as executor:
            opened = time.perf_counter() - start
            first_s, first = timed(executor)
            rounds = [timed(executor) for _ in range(repeat)]
        steady_s = min(s for s, _ in rounds)
        if any(_strip(r) != _strip(reference) for r in (first, *(r for _, r in rounds))):
            raise RuntimeError(f"{name}: records differ from the serial run")
        rows.append(Throughput(name, opened, n / first_s, n / steady_s, serial_s / steady_s))
    return rows


def table(rows: Sequence[Throughput]) -> str:
    """The Markdown table of :func:`measure`."""
    lines = [
        "| executor | open [s] | first round [runs/s] | steady [runs/s] | speed-up (steady / serial) |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.executor} | {r.open_s:.2f} | {r.first_runs_per_s:.2f} | {r.steady_runs_per_s:.2f} "
            f"| {r.speedup:.2f}x |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> list[Throughput]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="planar", help="planar (bundled) or an example-robot-data arm: ur5")
    parser.add_argument("--runs", type=int, default=40, help="closed-loop runs per round (default 40)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run (default 2)")
    parser.add_argument("--repeat", type=int, default=3, help="steady rounds, the best is kept (default 3)")
    parser.add_argument("--dask-address", default=None, help="also a running dask scheduler at this address")
    args = parser.parse_args(argv)
    rows = measure(args.robot, args.runs, args.duration, args.dask_address, args.repeat)
    print(
        f"{args.robot}: {args.runs} runs of {args.duration:g} s, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}"
    )
    print(table(rows))
    return rows


if __name__ == "__main__":  # the guard Dask's worker processes need
    main()
