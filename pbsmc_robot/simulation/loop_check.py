r"""Is a sampled loop stable, before any run: the spectrum of its linearized one-period map (docs/stability.md).

:func:`check_loop` builds the loop of :class:`~pbsmc_robot.simulation.loop_map.SampledLoop`
(plant under zero-order hold, sensor filter and delay, observer, controller with its estimate)
on each plant, and at each start time t of ``times``:

1. **Warm-up.** The plant starts on the desired trajectory at :math:`t - N h` (N = ``warmup``,
   its velocity the trajectory's), the parts fresh, as ``simulate`` starts; the loop runs N
   periods, so its internal states (the filter, the delay line, the observer, the law's
   estimate) take their steady values near the trajectory.
2. **Window.** Over the next W = ``window`` periods the loop map is linearized at each period
   along the loop's own path (:func:`~pbsmc_robot.simulation.loop_linear.linearize_period`).
3. **Spectrum.** The one-period radius :math:`\rho(J_k)` and the window's per-period monodromy
   radius :math:`\rho(J_{W-1}\cdots J_0)^{1/W}`. **The verdict uses the monodromy**: stable
   when it is at most :math:`1 +` :data:`RHO_TOLERANCE` on every plant and window.
4. **Margins** (from the same linear blocks): the delay margin, the most extra whole periods of
   torque delay at the plant input that leave every window stable; the gain margin, the factors
   on the torque deviation the plant receives, below and above 1, where the first window turns
   unstable (bisection).
5. **Mode.** At the worst window, the dominant eigenvector of the monodromy: the share of each
   part (plant, sensor, observer, controller) in it and the joint whose velocity components,
   relative to the URDF velocity limits, are largest; its frequency from the first period's
   dominant eigenvalue.

The r = 1 implicit law is piecewise linear near the surface; the warm-up puts it on its sliding
piece and the finite differences are kept within one piece (docs/stability.md; ``kink`` reports
a disagreement of the one-sided differences). A window where the law is on its *reaching* piece
instead (its proximal point nonzero: the gain k cannot reject that plant's disturbance, the law
does not hold sigma = 0) is reported apart from the spectrum: :attr:`LoopCheck.holds_surface`.

**Limits** (``limits=True``). The controller's torque and rate limits are a clip of the law's
torque to a box around the previous command (controllers/base.py): piecewise linear, and the
finite differences linearize the piece the loop is on. Where the rate limit binds, the torque is
the held torque plus a constant increment, so its derivative with respect to the loop state is
that of the held torque (the command in the controller's snapshot): the loop is open on that
joint for that period. ``limited`` says in which windows a limit changed the torque.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pbsmc_robot._json import jsonable
from pbsmc_robot.exceptions import ParameterError, PbsmcError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.estimator import Observer
from pbsmc_robot.observers.prediction import latency_policy as checked_policy
from pbsmc_robot.simulation.loop_linear import (
    DEFAULT_STEP,
    KINK_TOLERANCE,
    PeriodJacobian,
    linearize_period,
    loop_matrix,
    monodromy,
)
from pbsmc_robot.simulation.loop_map import SampledLoop
from pbsmc_robot.simulation.sensors import Sensor

STABILIZING_GRID = tuple(2.0 ** (e / 2.0) for e in range(-12, 5))
"""Factors on the plant's torque deviation an unstable loop is tried at: 1/64 to 4 in steps of sqrt(2)."""
DEFAULT_TIMES = (0.25, 1.0)
"""Start times of the windows, s (each after its warm-up)."""
DEFAULT_WINDOW = 8
"""Periods per window (the monodromy's W)."""
DEFAULT_WARMUP = 60
"""Periods of warm-up before each window."""
RHO_TOLERANCE = 1e-6
"""A per-period radius up to 1 + this is stable (marginal modes: a constant estimate, a free joint angle)."""
MAX_DELAY = 10
"""The largest extra torque delay (periods) the delay margin tries."""
GAIN_CEILING = 1024.0
"""The largest factor the upper gain margin tries (above it: reported as at least this)."""
_BISECTIONS = 24
_LEFT_ERROR = 0.5  # rad: the warm-up stops when the arm is this far from the trajectory
_LEFT_VELOCITY = 100.0  # rad/s

__all__ = ["DEFAULT_TIMES", "DEFAULT_WARMUP", "DEFAULT_WINDOW", "LoopCheck", "LoopMode", "WindowResult", "check_loop"]


@dataclass(frozen=True)
class WindowResult:
    r"""One window on one plant.

    Attributes:
        plant: The plant's label.
        time: Start of the window, s.
        one_period_radius: The largest :math:`\rho(J_k)` over the window.
        radius: The per-period monodromy radius of the window (the verdict's figure).
        kink: Largest one-sided disagreement of the finite differences (relative).
        left_trajectory: The warm-up stopped early: the arm left the trajectory (by 0.5 rad or 100 rad/s).
        reaching_piece: The r = 1 implicit law's proximal point was nonzero at a period of the window:
            the law was on its reaching piece there, not on the sliding piece the verdict is about.
        limited: The controller's torque or rate limit changed the torque at a period of the window
            (``check_loop(..., limits=True)``; module docstring).
    """

    plant: str
    time: float
    one_period_radius: float
    radius: float
    kink: float
    left_trajectory: bool
    reaching_piece: bool = False
    limited: bool = False
    jacobians: tuple[PeriodJacobian, ...] = field(repr=False, compare=False, default=())

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (without the Jacobians)."""
        return {"plant": self.plant, "time": self.time, "one_period_radius": jsonable(self.one_period_radius),
                "radius": jsonable(self.radius), "kink": jsonable(self.kink),
                "left_trajectory": self.left_trajectory, "reaching_piece": self.reaching_piece,
                "limited": self.limited}  # fmt: skip


@dataclass(frozen=True)
class LoopMode:
    """The dominant mode of the worst window (module docstring, step 5).

    Attributes:
        growth: Its per-period radius.
        frequency_hz: Its frequency, Hz (0: a real mode).
        joint: 0-based index of the joint with the largest plant components.
        joint_name: That joint's name.
        joint_shares: Each joint's share of the mode's joint velocities, each relative to its URDF
            velocity limit (what the input guard and the simulator's velocity guard read), ``(nv,)``, sum 1.
        part_shares: The share of the eigenvector's squared norm in each part (plant, sensor, ...),
            in the state's own units (rad, rad/s, N m, sigma's units): a rough guide only.
    """

    growth: float
    frequency_hz: float
    joint: int
    joint_name: str
    joint_shares: tuple[float, ...]
    part_shares: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"growth": jsonable(self.growth), "frequency_hz": jsonable(self.frequency_hz), "joint": self.joint,
                "joint_name": self.joint_name, "joint_shares": list(self.joint_shares),
                "part_shares": dict(self.part_shares)}  # fmt: skip


@dataclass(frozen=True)
class LoopCheck:
    """The result of :func:`check_loop`.

    Attributes:
        stable: Every window's monodromy radius is at most 1 + :data:`RHO_TOLERANCE`.
        spectral_radius: The worst window's per-period monodromy radius (the verdict's figure).
        one_period_radius: The largest one-period radius seen.
        delay_margin: Extra whole periods of torque delay that keep every window stable (0: one
            more period destabilizes; None: unstable already, or not computed); ``MAX_DELAY``: at least.
        gain_margin: ``(low, high)`` factors on the plant's torque deviation where a window turns
            unstable (None: not computed or unstable already; high ``inf``: stable up to :data:`GAIN_CEILING`).
        stabilizing_gains: For an unstable loop (with margins computed), the smallest and largest factor on
            the plant's torque deviation of :data:`STABILIZING_GRID` at which every window is stable: what
            to change (lower the law's gains about that much, or lengthen its horizon); None when stable, not
            computed, or when no factor of the grid stabilizes it.
        worst: The window of the largest radius.
        mode: Its dominant mode.
        reason: The verdict in words.
        windows: Every window.
        kink: The largest one-sided disagreement of the finite differences.
        latency_policy: The latency rule's policy the loop ran with (:data:`~.prediction.LATENCY_POLICIES`).
        wall_time: Seconds the check took.
        holds_surface: No window found the r = 1 law on its reaching piece: the law held sigma = 0 on
            every plant (always True for other laws). False: k does not reject some plant's disturbance
            (the arm sags; a large-signal failure the spectrum does not measure).
        limits: The controller's own torque and rate limits were part of the loop (module docstring).
    """

    stable: bool
    spectral_radius: float
    one_period_radius: float
    delay_margin: int | None
    gain_margin: tuple[float, float] | None
    worst: WindowResult
    mode: LoopMode
    reason: str
    windows: tuple[WindowResult, ...]
    kink: float
    latency_policy: str
    wall_time: float = field(compare=False, default=0.0)
    verdict_basis: str = "monodromy"
    holds_surface: bool = True
    limits: bool = False
    stabilizing_gains: tuple[float, float] | None = None

    @property
    def kinked(self) -> bool:
        """Whether some one-sided differences disagreed (a piece boundary within a step)."""
        return self.kink > KINK_TOLERANCE

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "stable": self.stable, "verdict_basis": self.verdict_basis,
            "spectral_radius": jsonable(self.spectral_radius), "one_period_radius": jsonable(self.one_period_radius),
            "rho_tolerance": RHO_TOLERANCE, "delay_margin": self.delay_margin,
            "gain_margin": None if self.gain_margin is None else [jsonable(g) for g in self.gain_margin],
            "worst": self.worst.as_dict(), "mode": self.mode.as_dict(), "reason": self.reason,
            "kink": jsonable(self.kink), "kinked": self.kinked, "latency_policy": self.latency_policy,
            "holds_surface": self.holds_surface, "limits": self.limits,
            "stabilizing_gains": None if self.stabilizing_gains is None else list(self.stabilizing_gains),
            "windows": [w.as_dict() for w in self.windows], "wall_time": self.wall_time,
        }  # fmt: skip


def check_loop(
    robot: RobotModel,
    controller: Any,
    plants: Sequence[RobotModel] | None = None,
    *,
    sensor: Sensor | str | None = None,
    observer: Observer | str | None = None,
    feedback: str | None = None,
    times: Sequence[float] = DEFAULT_TIMES,
    window: int = DEFAULT_WINDOW,
    warmup: int = DEFAULT_WARMUP,
    latency_policy: str | None = None,
    step: float = DEFAULT_STEP,
    margins: bool = True,
    labels: Sequence[str] | None = None,
    limits: bool = False,
) -> LoopCheck:
    """Whether the sampled loop of ``controller`` on ``plants`` is stable near its trajectory (module docstring).

    Args:
        robot: The controller's model of the arm.
        controller: A library controller on ``robot`` with ``trajectory``, ``period`` and the state
            accessors; without torque or rate limits unless ``limits``.
        plants: The plants' models (default ``[robot]``; perturbed ones from
            :func:`~pbsmc_robot.simulation.model_error.perturbed_model`).
        sensor, observer, feedback: As for ``simulate`` (the sensor without its quantization).
        times: Window start times, s (each at least ``warmup`` periods in).
        window: Periods per window (W >= 1).
        warmup: Periods of warm-up before each window (>= 1).
        latency_policy: Which state and time the controller gets for a delayed sample, as for
            ``simulate`` (:data:`~pbsmc_robot.observers.prediction.LATENCY_POLICIES`; None: the library's default,
            :data:`~pbsmc_robot.observers.prediction.DEFAULT_LATENCY_POLICY`).
        step: Relative finite-difference step.
        margins: Compute the delay and gain margins (the verdict does not need them).
        labels: A label per plant (default ``nominal`` for ``robot`` itself, else ``plant i``).
        limits: Linearize through the controller's own torque and rate limits (module docstring);
            False: refuse a limited controller.

    Raises:
        ParameterError: A controller with torque or rate limits (without ``limits``) or without a trajectory, bad times,
            window, warm-up or latency policy, labels of another length.
    """
    start = time.perf_counter()
    policy = checked_policy(latency_policy)
    _check_arguments(controller, times, window, warmup, limits)
    plant_list = [robot] if plants is None else list(plants)
    if not plant_list:
        raise ParameterError("check_loop needs at least one plant")
    names = _labels(robot, plant_list, labels)
    windows: list[WindowResult] = []
    loops: list[SampledLoop] = []
    for plant, name in zip(plant_list, names, strict=True):
        loop = SampledLoop(robot, controller, plant, sensor=sensor, observer=observer, feedback=feedback,
                           latency_policy=policy)  # fmt: skip
        loops.append(loop)
        for t in times:
            windows.append(_window(loop, name, float(t), window, warmup, step))
    worst = max(windows, key=lambda w: w.radius if math.isfinite(w.radius) else math.inf)
    stable = all(w.radius <= 1.0 + RHO_TOLERANCE for w in windows)
    mode = _mode(worst, loops[names.index(worst.plant)], robot)
    delay_margin, gain_margin, stabilizing = (None, None, None)
    if margins and stable:
        delay_margin, gain_margin = _delay_margin(windows), _gain_margin(windows)
    elif margins:
        stabilizing = _stabilizing_gains(windows)
    check = LoopCheck(
        stable=stable, spectral_radius=worst.radius, one_period_radius=max(w.one_period_radius for w in windows),
        delay_margin=delay_margin, gain_margin=gain_margin, stabilizing_gains=stabilizing, worst=worst, mode=mode,
        reason="",
        windows=tuple(windows), kink=max(w.kink for w in windows), latency_policy=policy,
        wall_time=time.perf_counter() - start, holds_surface=not any(w.reaching_piece for w in windows),
        limits=limits,
    )  # fmt: skip
    return _with_reason(check, controller)


def _check_arguments(controller: Any, times: Sequence[float], window: int, warmup: int, limits: bool) -> None:
    for name in ("torque_limit", "torque_rate_limit"):
        if not limits and getattr(controller, name, None) is not None:
            raise ParameterError(
                f"the controller has a {name}: the check linearizes the loop with the limits inactive; "
                "build the controller without them, or pass limits=True to linearize through them"
            )
    if not callable(getattr(controller, "trajectory", None)):
        raise ParameterError("the controller needs a trajectory (t -> (q_d, qd_d, qdd_d)) for the check's points")
    if isinstance(window, bool) or int(window) != window or window < 1:
        raise ParameterError(f"window must be a whole number of periods >= 1, got {window!r}")
    if isinstance(warmup, bool) or int(warmup) != warmup or warmup < 1:
        raise ParameterError(f"warmup must be a whole number of periods >= 1, got {warmup!r}")
    h = float(controller.period)
    if not times or any(not (math.isfinite(float(t)) and float(t) >= warmup * h * (1 - 1e-9)) for t in times):
        raise ParameterError(f"times must be finite and at least warmup * period = {warmup * h:g} s, got {list(times)}")


def _labels(robot: RobotModel, plants: list[RobotModel], labels: Sequence[str] | None) -> list[str]:
    if labels is not None:
        if len(labels) != len(plants) or len(set(labels)) != len(labels):
            raise ParameterError(f"labels must be one distinct label per plant ({len(plants)}), got {list(labels)}")
        return list(labels)
    return ["nominal" if plant is robot else f"plant {i}" for i, plant in enumerate(plants)]


def _window(loop: SampledLoop, name: str, t_start: float, window: int, warmup: int, step: float) -> WindowResult:
    """Warm-up then the window's Jacobians (module docstring, steps 1 to 3)."""
    h = loop.period
    trajectory = loop.controller.trajectory
    t0 = t_start - warmup * h
    q, v = (np.asarray(x, dtype=float).copy() for x in trajectory(t0)[:2])
    loop.start(q, v)
    left = False
    k = 0
    with np.errstate(all="ignore"):
        for k in range(warmup):
            t = t0 + k * h
            try:
                tau = loop.measure_and_compute(q, v, loop.sample_time(t))
            except PbsmcError:  # the controller's input guard refused the state: the loop left its range
                return WindowResult(name, t_start, math.inf, math.inf, 0.0, True)
            q, v = loop.advance(t, q, v, tau)
            q_d, qd_d = (np.asarray(x, dtype=float) for x in trajectory(t + h)[:2])
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                return WindowResult(name, t_start, math.inf, math.inf, 0.0, True)
            error = float(np.max(np.abs(loop.difference(q_d, q)), initial=0.0))
            if error > _LEFT_ERROR or float(np.max(np.abs(v - qd_d), initial=0.0)) > _LEFT_VELOCITY:
                left = True  # linearize where the arm is now: the loop already shows its growth
                break
    jacobians: list[PeriodJacobian] = []
    reaching = limited = False
    t = t0 + (k + 1) * h
    with np.errstate(all="ignore"):
        for j in range(window):
            tj = t + j * h
            hits = _limited_steps(loop.controller)
            try:
                jac = linearize_period(loop, q, v, tj, loop.sample_time(tj), step)
            except PbsmcError:  # the controller refused a state of the window (its input guard)
                break
            jacobians.append(jac)
            reaching = reaching or _on_reaching_piece(loop.controller)
            limited = limited or _limited_steps(loop.controller) > hits
            q, v = loop.advance(tj, q, v, jac.tau)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                break
    if not jacobians:
        return WindowResult(name, t_start, math.inf, math.inf, 0.0, True)
    radii = [_radius(loop_matrix(jac)) for jac in jacobians]
    radius = _radius(monodromy(jacobians)) ** (1.0 / len(jacobians))
    kink = max(j.kink for j in jacobians)
    return WindowResult(name, t_start, max(radii), radius, kink, left, reaching, limited, tuple(jacobians))


def _limited_steps(controller: Any) -> int:
    """The controller's count of periods whose torque a limit changed (0 without the counter)."""
    return int(getattr(controller, "limited_steps", 0))


def _on_reaching_piece(controller: Any) -> bool:
    """Whether an r = 1 implicit law's last step was on its reaching piece (its proximal point nonzero)."""
    potential = getattr(controller, "potential", None)
    point = getattr(controller, "proximal_point", None)
    return bool(getattr(potential, "r", None) == 1.0 and point is not None and np.any(point != 0.0))


def _radius(matrix: np.ndarray) -> float:
    if not np.all(np.isfinite(matrix)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(matrix)), initial=0.0))


def _windows_stable(windows: Sequence[WindowResult], gain: float, delay: int) -> bool:
    for w in windows:
        phi = monodromy(w.jacobians, gain, delay)
        if _radius(phi) ** (1.0 / len(w.jacobians)) > 1.0 + RHO_TOLERANCE:
            return False
    return True


def _delay_margin(windows: Sequence[WindowResult]) -> int:
    for delay in range(1, MAX_DELAY + 1):
        if not _windows_stable(windows, 1.0, delay):
            return delay - 1
    return MAX_DELAY


def _stabilizing_gains(windows: Sequence[WindowResult]) -> tuple[float, float] | None:
    """The smallest and largest factor of :data:`STABILIZING_GRID` at which every window is stable (None: none)."""
    if any(not w.jacobians for w in windows):  # a window that diverged in its warm-up has no linear model
        return None
    stable = [g for g in STABILIZING_GRID if _windows_stable(windows, g, 0)]
    return (stable[0], stable[-1]) if stable else None


def _gain_margin(windows: Sequence[WindowResult]) -> tuple[float, float]:
    """The factors below and above 1 where a window turns unstable (bisection on the verdict)."""
    if _windows_stable(windows, 0.0, 0):
        low = 0.0
    else:
        lo, hi = 0.0, 1.0  # unstable at lo, stable at hi
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if _windows_stable(windows, mid, 0) else (mid, hi)
        low = hi
    stable_at, gain = 1.0, 2.0
    while gain <= GAIN_CEILING and _windows_stable(windows, gain, 0):
        stable_at, gain = gain, 2.0 * gain
    if gain > GAIN_CEILING:
        return low, math.inf
    lo, hi = stable_at, gain  # stable at lo, unstable at hi
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _windows_stable(windows, mid, 0) else (lo, mid)
    return low, lo


def _mode(worst: WindowResult, loop: SampledLoop, robot: RobotModel) -> LoopMode:
    """The dominant mode of the worst window (module docstring, step 5)."""
    jacobians = worst.jacobians
    nv = robot.nv
    if not jacobians:  # the warm-up itself diverged
        return LoopMode(math.inf, 0.0, 0, robot.joint_names[0], tuple([1.0 / nv] * nv), {"plant": 1.0})
    phi = monodromy(jacobians)
    values, vectors = np.linalg.eig(phi) if np.all(np.isfinite(phi)) else (np.array([np.inf]), None)
    i = int(np.argmax(np.abs(values)))
    growth = float(np.abs(values[i])) ** (1.0 / len(jacobians))
    first = loop_matrix(jacobians[0])
    one = np.linalg.eigvals(first) if np.all(np.isfinite(first)) else np.array([0.0])
    top = one[int(np.argmax(np.abs(one)))]
    frequency = abs(float(np.angle(top))) / (2.0 * math.pi * loop.period)
    if vectors is None:
        shares = tuple([1.0 / nv] * nv)
        return LoopMode(growth, frequency, 0, robot.joint_names[0], shares, {"plant": 1.0})
    raw = np.abs(vectors[:, i])
    vec = raw**2 / max(float(np.sum(raw**2)), 1e-300)
    # the joint: the plant's velocity components relative to the URDF velocity limits (what the guard reads)
    limit = np.asarray(robot.model.velocityLimit, dtype=float)
    limit = np.where(np.isfinite(limit) & (limit > 0.0), limit, 1.0)
    speed = (raw[nv : 2 * nv] / limit) ** 2
    joint_shares = speed / max(float(speed.sum()), 1e-300)
    joint = int(np.argmax(joint_shares))
    labels = ["plant"] * (2 * nv) + [loop.chain_labels()[k] for k in jacobians[0].chain_index]
    parts: dict[str, float] = {}
    for label, share in zip(labels, vec, strict=False):
        parts[label] = parts.get(label, 0.0) + float(share)
    return LoopMode(growth, frequency, joint, robot.joint_names[joint], tuple(float(s) for s in joint_shares),
                    {name: round(value, 6) for name, value in parts.items()})  # fmt: skip


def _with_reason(check: LoopCheck, controller: Any) -> LoopCheck:
    from dataclasses import replace

    mode, worst = check.mode, check.worst
    where = f"on {worst.plant} at t = {worst.time:g} s"
    kind = f"{mode.frequency_hz:.4g} Hz" if mode.frequency_hz > 0 else "real"
    share = 100 * mode.joint_shares[mode.joint]
    joint = (
        f"joint {mode.joint + 1} ({mode.joint_name}: {share:.0f}% of the mode's velocities, relative to their limits)"
    )
    if check.stable:
        reason = (f"stable: the slowest-decaying mode ({kind}, {joint}) has a per-period radius "
                  f"{check.spectral_radius:.6g} {where}")  # fmt: skip
    else:
        period = float(controller.period)
        per_tenth = check.spectral_radius ** (0.1 / period) if check.spectral_radius < 1e6 else math.inf
        reason = (f"unstable: a {kind} mode of {joint} grows by {check.spectral_radius:.6g} per period "
                  f"(x{per_tenth:.3g} in 0.1 s) {where}")  # fmt: skip
        if getattr(getattr(controller, "potential", None), "r", None) == 1.0:
            reason += "; the r = 1 law's reaching piece bounds the growth: chattering, or divergence if h' k is large"
    if worst.left_trajectory:
        reason += "; the warm-up left the trajectory"
    limited = [w for w in check.windows if w.limited]
    if limited:
        reason += (f"; the controller's limits changed the torque in {len(limited)} of {len(check.windows)} windows "
                   "(linearized through them: a bound joint is open-loop for that period)")  # fmt: skip
    reaching = [w for w in check.windows if w.reaching_piece]
    if reaching:
        reason += (f"; the r = 1 law was on its reaching piece in {len(reaching)} of {len(check.windows)} windows "
                   f"(first on {reaching[0].plant} at t = {reaching[0].time:g} s): its gain k does not hold the "
                   "sliding surface there, a large-signal question the linear verdict does not answer")  # fmt: skip
    if check.kinked:
        reason += f"; one-sided differences disagreed by {check.kink:.2g} (a piece boundary within a step)"
    return replace(check, reason=reason)
