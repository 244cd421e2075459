"""Record the control step's outputs over a set of runs, or compare them with a recording.

For a change of the compiled kernels that must not change any number::

    PYTHONPATH=. python benchmarks/kernel_outputs.py save /tmp/ref.npz     # before
    PYTHONPATH=. python benchmarks/kernel_outputs.py compare /tmp/ref.npz  # after: bit for bit

Runs: the planar arm, UR5 and Panda (locked fingers); the PBSMC law explicit and implicit with
every kind of compiled potential, both factors, with and without the torque and rate limits;
KPES; the general path (a nonlinear surface, a potential written in Python). Each run records
every torque, the whole workspace after each call and the status counters.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from pbsmc_robot.transform import FACTORS

REPO = Path(__file__).resolve().parent.parent


def _potentials(pr: Any) -> list[tuple[str, Any]]:
    return [
        ("norm2", pr.NormPotential(2.0, 1.3, 2.0)),
        ("norm_r1s1", pr.NormPotential(2.0, 1.0, 1.0)),
        ("norm_r1s2", pr.NormPotential(2.0, 1.0, 2.0)),
        ("norm_s3", pr.NormPotential(2.0, 1.5, 3.0)),
        ("norm_s1.5", pr.NormPotential(2.0, 1.2, 1.5)),
        ("norm_s1", pr.NormPotential(2.0, 1.5, 1.0)),
        ("norm_sinf", pr.NormPotential(2.0, 1.5, np.inf)),
        ("l1l2", pr.L1L2Potential(0.5, 2.0)),
        ("quadratic", pr.QuadraticPotential(10.0)),
    ]


def _controllers(pr: Any, robot: Any, arm: str) -> Iterator[tuple[str, Any]]:
    n = robot.nv
    traj = pr.SinusoidTrajectory(robot.neutral(), 0.3 * np.ones(n), np.linspace(0.7, 1.3, n), 0.2, robot=robot)
    gains = np.diag(np.linspace(2.0, 4.0, n))
    surface = pr.LinearSurface(gains)
    off = "off" if arm == "panda" else None  # its neutral pose lies near joint 6's limit: the guard would stop the runs
    limits = {"limits": pr.Limits(torque=5.0, rate=2e3, guard=off)}
    guard = {"limits": pr.Limits(guard=off)}
    potentials = _potentials(pr) if arm == "planar" else [_potentials(pr)[i] for i in (0, 1, 3, 7, 8)]
    for factor in FACTORS:
        for pname, potential in potentials:
            for sname, step in (("explicit", pr.ExplicitStep(1e-3)), ("implicit", pr.ImplicitStep(1e-3))):
                yield (
                    f"pbsmc/{factor}/{pname}/{sname}",
                    pr.PBSMCController(robot, traj, surface, potential, factor, discretization=step, **guard),
                )
                yield (
                    f"pbsmc/{factor}/{pname}/{sname}/limits",
                    pr.PBSMCController(robot, traj, surface, potential, factor, discretization=step, **limits),
                )
            yield f"kpes/{factor}/{pname}", pr.KPESController(robot, traj, surface, potential, 1.0, factor, **guard)
            yield (
                f"kpes/{factor}/{pname}/limits",
                pr.KPESController(robot, traj, surface, potential, 1.0, factor, period=1e-3, **limits),
            )
        nonlinear = pr.NonlinearSurface(
            lambda qe, ee: gains @ qe + 0.2 * np.sin(qe) + ee,
            lambda qe, ee: gains + 0.2 * np.diag(np.cos(qe)),
            lambda qe, ee: np.eye(n),
            n,
        )

        class PythonPotential(pr.Potential):
            def value(self, sigma: np.ndarray) -> float:
                return float(sigma @ sigma)

            def gradient(self, sigma: np.ndarray) -> np.ndarray:
                return 2.0 * sigma

        for sname, step in (("explicit", pr.ExplicitStep(1e-3)), ("implicit", pr.ImplicitStep(1e-3))):
            yield (
                f"general/{factor}/nonlinear/{sname}",
                pr.PBSMCController(robot, traj, nonlinear, potentials[0][1], factor, discretization=step, **guard),
            )
            yield (
                f"general/{factor}/python/{sname}",
                pr.PBSMCController(robot, traj, surface, PythonPotential(), factor, discretization=step, **guard),
            )
        yield (
            f"general/{factor}/kpes_nonlinear",
            pr.KPESController(robot, traj, nonlinear, potentials[-1][1], 1.0, factor, **guard),
        )


def _run(ctrl: Any, robot: Any, rng: np.random.Generator, steps: int) -> dict[str, np.ndarray]:
    """``steps`` calls along the trajectory with perturbed states, a repeat, a jump and velocity inputs."""
    n = robot.nv
    taus, vecs, mats = [], [], []
    times = [1e-3 * k for k in range(steps)]
    times[steps // 2] = times[steps // 2 - 1]  # a repeat
    times[-3:] = [t + 0.05 for t in times[-3:]]  # a jump
    for k, t in enumerate(times):
        q_d = ctrl.trajectory(t)[0]
        q = robot.integrate(q_d, 0.2 * rng.standard_normal(n))
        v = 0.5 * rng.standard_normal(n)
        if k % 3 == 2:
            tau = ctrl.compute_from_velocity(q, v, t)
        else:
            tau = ctrl.compute(q, robot.momentum_from_velocity(q, v), t)
        taus.append(tau.copy())
        vecs.append(ctrl._vecs.copy())
        mats.append(ctrl._mats.copy())
    return {"tau": np.array(taus), "vecs": np.array(vecs), "mats": np.array(mats)}


def record(steps: int) -> dict[str, np.ndarray]:
    """Every run's arrays by ``arm/law/.../name`` (a run that raises: its message)."""
    sys.path[:0] = [str(REPO / "tests")]
    from conftest import load_arm  # tests/conftest.py

    import pbsmc_robot as pr

    out: dict[str, np.ndarray] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for arm in ("planar", "ur5", "panda"):
            robot = load_arm(arm)
            for name, ctrl in _controllers(pr, robot, arm):
                rng = np.random.default_rng(12345)
                try:
                    result = _run(ctrl, robot, rng, steps)
                except Exception as exc:  # a run that raises is recorded by its message
                    out[f"{arm}/{name}/error"] = np.array(repr(exc))
                    continue
                for key, value in result.items():
                    out[f"{arm}/{name}/{key}"] = value
    return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit (NaN where NaN, same sign of zero): dtype, shape and bytes."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def main() -> None:
    """Save a recording, or compare one with the outputs now (exit 1 if any differs)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("save", "compare"))
    parser.add_argument("file", type=Path)
    parser.add_argument("--steps", type=int, default=30)
    args = parser.parse_args()
    out = record(args.steps)
    if args.action == "save":
        np.savez_compressed(args.file, **out)  # type: ignore[arg-type]
        print(f"saved {len(out)} arrays to {args.file}")
        return
    ref = dict(np.load(args.file))
    differ = sorted(k for k in set(ref) | set(out) if k not in ref or k not in out or not _same(ref[k], out[k]))
    print(f"{len(ref)} arrays recorded, {len(out)} now, {len(differ)} differ" + "".join(f"\n  {k}" for k in differ))
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
