"""Shared fixtures: real arms (bundled URDF and example-robot-data), seeded RNG; the kernels compiled once.

Before the xdist workers start, the controlling process compiles every numba kernel path
once in subprocesses (:func:`warm_kernels`, through the public API only; the PBSMC and KPES
kernels side by side on two cores), so that the workers load the kernels from numba's on-disk
cache instead of each compiling them on its first call. ``PBSMC_TEST_WARMUP=0`` skips it.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from pbsmc_robot import RobotModel
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.surfaces import SlidingSurface
from pbsmc_robot.transform import FACTORS

REPO = Path(__file__).resolve().parent.parent
os.environ["PBSMC_CACHE_DIR"] = tempfile.mkdtemp(prefix="pbsmc-test-cache-")  # no gains cached in ~/.cache
PLANAR_URDF = REPO / "urdf" / "planar_2dof.urdf"
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")

ARMS = ("planar", "ur5", "panda", "kinova")


def section6_lambda(q2: float) -> np.ndarray:
    """Erratum 1 of docs/math.md: Lambda~ of Section 6 in closed form, K = [[2, 0], [2, 2]], Cholesky T."""
    c = math.cos(q2)
    s = math.sqrt(16.0 - 9.0 * c * c)
    off = -6.0 * math.sqrt(3.0) * c / s
    return np.array([[8.0 * math.sqrt(3.0) / s, off], [off, 4.0 * math.sqrt(3.0)]])


"""The four arms of the core tests: the paper's, a 6-DoF, a 7-DoF with locked fingers, and
an arm with continuous joints (nq != nv)."""

_CACHE: dict[str, RobotModel] = {}


def own_data(robot: RobotModel) -> RobotModel:
    """A shallow copy of ``robot`` sharing its (read-only) ``pin.Model`` but with Pinocchio data of its own.

    Every ``pin.Data`` the arm holds, and every object built on one (its dynamics data and the
    read-only term views of that data), is replaced by a fresh one from ``robot.dynamics_data()``
    or ``model.createData()``; numpy arrays (the damping) are copied. A test that writes into
    its arm's buffers (``update_terms``, ``robot.data``) cannot leak them into another test.
    """
    fresh = robot.dynamics_data()
    old = vars(robot)
    replaced: dict[int, object] = {}
    for value in old.values():
        if type(value) is type(fresh):
            replaced[id(value)] = fresh
            replaced[id(value.data)] = fresh.data
            replaced[id(value.terms)] = fresh.terms
    # Not copy.copy: RobotModel.__reduce__ rebuilds the arm from its pin.Model (for pickling) and drops
    # its visual geometry loader; a shallow copy of its attributes keeps everything but the data.
    clone = object.__new__(type(robot))
    vars(clone).update(old)
    for key, value in old.items():
        if id(value) in replaced:
            setattr(clone, key, replaced[id(value)])
        elif isinstance(value, pin.Data):
            setattr(clone, key, robot.model.createData())
        elif isinstance(value, np.ndarray):
            setattr(clone, key, value.copy())
    # Refuse to hand out a shared buffer if the model holds its data some new way.
    for key, value in vars(clone).items():
        assert not (isinstance(value, pin.Data) and value is old[key]), f"RobotModel.{key} still shared"
    return clone


LOOP_FAULT_OPTIONS = ("safe_torque", "stale_policy", "max_stale_cycles", "ramp_cycles", "max_consecutive_errors",
                      "watchdog_timeout", "late_tolerance")  # fmt: skip
LOOP_MEASUREMENT_OPTIONS = ("delay_periods", "latency_policy", "observer")


def loop_keywords(**options: Any) -> dict[str, Any]:
    """ControlLoop's keywords from flat options: the FaultPolicy's and the LoopMeasurement's fields grouped."""
    from pbsmc_robot.loop_records import FaultPolicy, LoopMeasurement

    faults = {name: options.pop(name) for name in LOOP_FAULT_OPTIONS if name in options}
    measured = {name: options.pop(name) for name in LOOP_MEASUREMENT_OPTIONS if name in options}
    if faults:
        options["faults"] = FaultPolicy(**faults)
    if measured:
        options["measurement"] = LoopMeasurement(**measured)
    return options


def load_arm(name: str) -> RobotModel:
    """A RobotModel by short name: loaded once per process, with a ``pin.Data`` of its own at every call."""
    if name not in _CACHE:
        if name == "planar":
            _CACHE[name] = RobotModel.from_urdf(PLANAR_URDF)
        elif name == "panda":
            _CACHE[name] = RobotModel.from_example_robot_data("panda", locked_joints=PANDA_FINGERS)
        else:
            _CACHE[name] = RobotModel.from_example_robot_data(name)
    return own_data(_CACHE[name])


@pytest.fixture(params=ARMS)
def arm(request: pytest.FixtureRequest) -> RobotModel:
    return load_arm(request.param)


@pytest.fixture
def planar() -> RobotModel:
    return load_arm("planar")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


@pytest.fixture
def no_arm_loaded(monkeypatch: pytest.MonkeyPatch) -> None:
    """A command refused before anything slow: loading any arm (the first step of every run) fails the test."""

    def loaded(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("an arm was loaded: the command was not refused before its run")

    for name in ("from_urdf", "from_example_robot_data", "from_pinocchio"):
        monkeypatch.setattr(RobotModel, name, classmethod(loaded))


# ---------------------------------------------------------------- the kernels, compiled once
WARM_PARTS = ("shared", "pbsmc", "kpes", "all")
"""The warm-up's parts: ``shared`` first, ``pbsmc`` and ``kpes`` side by side, then ``all``."""


def warm_kernels(part: str = "all") -> None:
    """Call every compiled kernel path once through the public API, on the bundled planar arm.

    The PBSMC law explicit and implicit with both factors and every kind of potential (with
    and without the limits), KPES, the general (Python surface and potential) path, the
    diagnostics, the momentum transform, the baselines and a short simulation of each law.
    numba writes what it compiles to its cache on disk (``cache=True``): the test workers load it.

    ``part`` (:data:`WARM_PARTS`): ``all`` is everything; ``shared`` the small functions every
    controller calls (trajectories, the potentials' value and gradient, the compiled entries both
    laws share); then ``pbsmc`` (the PBSMC controllers' steps) and ``kpes`` (the KPES
    controllers' steps and the momentum transform)
    compile disjoint sets of functions, so they run side by side on two cores without writing
    the same function's cache index (numba's index is per function); ``all`` after them loads
    those and compiles what is left (diagnostics, simulations, baselines).
    """
    import pbsmc_robot as pr
    from pbsmc_robot.bundled import PAPER_GAINS, planar_arm
    from pbsmc_robot.controllers.boundary_layer import BoundaryLayerSMC
    from pbsmc_robot.controllers.computed_torque import ComputedTorqueController
    from pbsmc_robot.controllers.pd_gravity import PDGravityController
    from pbsmc_robot.controllers.slotine_li import SlotineLiController
    from pbsmc_robot.transform import MomentumTransform

    robot = planar_arm()
    n = robot.nv
    sinusoid = pr.SinusoidTrajectory(robot.neutral(), 0.3 * np.ones(n), np.linspace(0.7, 1.3, n), 0.2, robot=robot)
    trajectories = (sinusoid, pr.ConstantTrajectory(robot.neutral() + 0.1), pr.PlanarCircleTrajectory())
    q, p, v = robot.neutral() + 0.2, np.array([0.3, -0.2]), np.array([0.1, 0.4])
    frozen = [x.copy() for x in (q, p, v)]  # read-only inputs (records, views) compile their own variants
    for x in frozen:
        x.flags.writeable = False
    potentials = (
        pr.NormPotential(2.0, 1.3, 2.0),
        pr.NormPotential(2.0, 1.0, 1.0),
        pr.NormPotential(2.0, 1.0, 2.0),
        pr.NormPotential(2.0, 1.5, 3.0),
        pr.L1L2Potential(0.5, 2.0),
        pr.QuadraticPotential(10.0),
    )

    class PythonPotential(pr.Potential):
        """A potential the kernels do not know: the general path."""

        def value(self, sigma: np.ndarray) -> float:
            return float(sigma @ sigma)

        def gradient(self, sigma: np.ndarray) -> np.ndarray:
            return 2.0 * sigma

    nonlinear = pr.NonlinearSurface(
        lambda qe, ee: PAPER_GAINS @ qe + 0.2 * np.sin(qe) + ee,
        lambda qe, ee: PAPER_GAINS + 0.2 * np.diag(np.cos(qe)),
        lambda qe, ee: np.eye(n),
        n,
    )

    law = {"pbsmc": pr.PBSMCController, "kpes": pr.KPESController}.get(part)

    def exercise(ctrl: TrackingController) -> None:
        if part == "shared" or (law is not None and not isinstance(ctrl, law)):
            return  # another part's controller (its kernels are that part's to compile)
        for t in (0.0, 1e-3, 2e-3):
            ctrl.compute(q, p, t)
            ctrl.compute_from_velocity(q, v, t + 5e-4)
        ctrl.compute(frozen[0], frozen[1], 3e-3)
        ctrl.compute_from_velocity(frozen[0], frozen[2], 3.5e-3)
        if part == "all":
            ctrl.diagnostics(q, p, 4e-3)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        read_only = np.array([0.3, -0.2])
        read_only.flags.writeable = False
        if part in ("shared", "all"):
            for potential in potentials:  # the potentials' own value and gradient, on writable and read-only sigma
                for sigma in (read_only.copy(), read_only):
                    potential.value(sigma)
                    potential.gradient(sigma)
            for trajectory in trajectories:
                trajectory(0.0)
        if part == "shared":  # the entries both laws share, compiled when a controller of each path is built
            paths: list[tuple[SlidingSurface, pr.Potential, Any]] = [
                (pr.LinearSurface(PAPER_GAINS), potentials[0], pr.ExplicitStep(1e-3)),
                (nonlinear, potentials[0], pr.ExplicitStep(1e-3)),
                (pr.LinearSurface(PAPER_GAINS), PythonPotential(), pr.ImplicitStep(1e-3)),
            ]
            for path_surface, path_potential, path_step in paths:
                pr.PBSMCController(robot, sinusoid, path_surface, path_potential, discretization=path_step)
            return
        for factor in FACTORS:
            if part in ("kpes", "all"):
                transform = MomentumTransform(robot, factor)
                transform.factor_at(q)
                transform.state(q, v, v)
                transform.rate(q, v)
                transform.damping(q, p)
            surface = pr.LinearSurface(PAPER_GAINS)
            limits = pr.Limits(torque=50.0, rate=1e4)
            steps = (pr.ExplicitStep(1e-3), pr.ImplicitStep(1e-3))
            for trajectory in trajectories:
                for potential in potentials:
                    for step in steps:
                        for guard in ("off", "raise"):
                            exercise(pr.PBSMCController(robot, trajectory, surface, potential, factor,
                                                        discretization=step, limits=pr.Limits(guard=guard)))  # fmt: skip
                        exercise(pr.PBSMCController(robot, trajectory, surface, potential, factor, discretization=step,
                                                    limits=limits))  # fmt: skip
                    exercise(pr.KPESController(robot, trajectory, surface, potential, 1.0, factor))
                    exercise(pr.KPESController(robot, trajectory, surface, potential, 1.0, factor, period=1e-3,
                                               limits=limits))  # fmt: skip
                for step in steps:
                    exercise(pr.PBSMCController(robot, trajectory, surface, PythonPotential(), factor,
                                                discretization=step))  # fmt: skip
                    exercise(pr.PBSMCController(robot, trajectory, nonlinear, potentials[0], factor,
                                                discretization=step))  # fmt: skip
                exercise(pr.PBSMCController(robot, trajectory, nonlinear, PythonPotential(), factor,
                                            discretization=pr.ExplicitStep(1e-3), limits=limits))  # fmt: skip
                exercise(pr.KPESController(robot, trajectory, nonlinear, potentials[-1], 1.0, factor))
            for step in steps if part == "all" else ():
                ctrl = pr.PBSMCController(robot, sinusoid, surface, potentials[0], factor, discretization=step)
                pr.simulate(ctrl, 0.01, q0=sinusoid(0.0)[0])
        if part != "all":
            return
        for baseline in (
            ComputedTorqueController(robot, sinusoid, 100.0, 20.0),
            PDGravityController(robot, sinusoid, 100.0, 20.0),
            SlotineLiController(robot, sinusoid, 5.0, 10.0),
            BoundaryLayerSMC(robot, sinusoid, 5.0, 10.0, 0.1),
        ):
            baseline.compute(q, p, 0.0)
            baseline.compute_from_velocity(q, v, 1e-3)


def warm_part(part: str) -> None:
    """:func:`warm_kernels` of one part in this process; prints the cache index of each function it compiled.

    One line per function, ``compiled <index file>``: the controlling process checks that the
    parts run side by side compiled disjoint sets (:func:`_warm_in_parallel`).
    """
    from numba.core import event

    compiled: dict[str, str] = {}

    class Recorder(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            dispatcher = ev.data["dispatcher"]
            cache = getattr(dispatcher, "_cache", None)
            index = getattr(getattr(cache, "_cache_file", None), "_index_path", None)
            if index is not None:  # numba's own helpers (no cache on disk) are compiled in memory
                compiled[dispatcher.py_func.__qualname__] = str(index)

        def on_end(self, ev: event.Event) -> None:
            pass

    with event.install_listener("numba:compile", Recorder()):
        warm_kernels(part)
    for index in sorted(compiled.values()):
        print(f"compiled {index}")


def _run_parts(parts: tuple[str, ...]) -> tuple[list[str], list[set[str]]]:
    """Run the parts side by side in subprocesses; (the failures' last lines, each part's compiled index files)."""
    tests = str(Path(__file__).resolve().parent)
    procs = []
    for part in parts:
        script = f"import sys; sys.path[:0] = {[tests, *sys.path]!r}; import conftest; conftest.warm_part({part!r})"
        procs.append(
            subprocess.Popen(
                [sys.executable, "-c", script],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                cwd=os.getcwd(),
            )  # fmt: skip
        )
    failures: list[str] = []
    compiled: list[set[str]] = []
    for part, proc in zip(parts, procs, strict=True):
        out, err = proc.communicate()
        if proc.returncode != 0:
            tail = (err or out).strip().splitlines()[-1:] or ["no output"]
            failures.append(f"{part}: {tail[0]}")
        compiled.append({line.split(" ", 1)[1] for line in out.splitlines() if line.startswith("compiled ")})
    return failures, compiled


def _warm_in_parallel() -> list[str]:
    """The warm-up on two cores: ``shared``, then ``pbsmc`` beside ``kpes``, then ``all``; the failures.

    Should the two side-by-side parts ever compile the same function (a kernel both start to
    call), they may have written its cache index over each other: that function's index is
    removed, so that ``all`` compiles it again (a warning, never a wrong kernel).
    """
    failures, _ = _run_parts(("shared",))
    side, compiled = _run_parts(("pbsmc", "kpes"))
    failures += side
    for index in sorted(compiled[0] & compiled[1]):
        failures.append(f"pbsmc and kpes both compiled {index}: recompiled")
        Path(index).unlink(missing_ok=True)
    last, _ = _run_parts(("all",))
    return failures + last


def pytest_configure(config: pytest.Config) -> None:
    """In the controlling process only (not in an xdist worker): compile the kernels before the workers start."""
    if hasattr(config, "workerinput") or os.environ.get("PBSMC_TEST_WARMUP", "1") == "0":
        return
    if config.option.collectonly or getattr(config.option, "numprocesses", None) in (None, 0):
        return  # no workers to spare the compilation: the first test compiles what it needs
    start = time.perf_counter()
    failures = _warm_in_parallel()
    elapsed = time.perf_counter() - start
    reporter = config.pluginmanager.get_plugin("terminalreporter")
    if not failures:
        message = f"numba kernels compiled or loaded from the cache before the workers start: {elapsed:.1f} s"
    else:
        message = f"warning: kernel warm-up ({elapsed:.1f} s): " + "; ".join(failures)
    if reporter is not None:
        reporter.write_line(message)
    else:
        print(message, file=sys.stderr)
