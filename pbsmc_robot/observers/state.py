r"""An extended-state observer of the arm in momentum coordinates: q, p and a joint disturbance d.

The model is the law's port-Hamiltonian form with an unknown joint torque ``d`` (docs/observer.md):

.. math::

    \dot q = M(q)^{-1} p, \qquad
    \dot p = \tau + C(q, v)^\top v - g(q) - D v + d, \qquad \dot d = 0,

with M, C, g and the URDF damping D of the controller's :class:`~pbsmc_robot.model.RobotModel`
(Pinocchio). ``d`` collects what the model misses (a payload's weight, friction, other masses),
so the prediction is not biased by it (Han 2009, the extended state of active disturbance
rejection control; De Luca and Mattone 2003/2005, residuals of the generalized momentum).

**Discrete time, period h.** One prediction step is symplectic Euler on the model with the
commanded torque held (ZOH): ``p+ = p + h (tau + beta + d)`` with the momentum balance
``beta = C^T v - g - D v`` (:func:`~pbsmc_robot.observers.balance.momentum_balance`), ``v+ = M^-1 p+``,
``q+ = q (+) h v+``. A measurement ``y`` of q corrects the predicted state (a current-estimate
Luenberger observer): with ``e = y (-) q`` (tangent),

.. math::

    q \leftarrow q \oplus l_1 e, \qquad p \leftarrow p + M(q)\, l_2 e, \qquad d \leftarrow d + M(q)\, l_3 e.

Scaled by M, the error dynamics of every joint are those of a double integrator with a constant
disturbance, ``e+ = (I - L C) A e`` with ``A = [[1, h, h^2], [0, 1, h], [0, 0, 1]]``; the gains
place its three poles at ``z = a = exp(-w_o h)``, the image of a triple pole at ``-w_o``
(:func:`observer_gains`):

.. math::

    b = 1 - a, \qquad l_1 = 1 - a^3, \qquad l_2 = (3 b^2 - 2 b^3) / h, \qquad l_3 = b^3 / h^2.

For small ``w_o h`` they are one period of the continuous ESO's gains: ``h`` times ``3 w_o``,
``3 w_o^2``, ``w_o^3``.

**Delay.** With a sensor delay of ``n`` periods the reading at step k is the sample of step
``k - n``. The observer keeps its corrected estimate at that sample time, corrects it there, then
predicts over the ``n`` periods with the torques commanded in them (kept), so the estimate it
returns is of the present (a Smith-predictor-like structure; the error dynamics are not changed
by the delay, only the model error's effect over the ``n`` predicted periods).

**Real timestamps** (:meth:`StateObserverRunner.observe` with ``t``, a real loop's samples): the
reading at ``t`` is of the time ``s = t - n h``; the torques commanded are held from the time of
the observe they follow until the next one (or, for :meth:`StateObserverRunner.command_stale`, from
one period after the previous torque). The estimate is predicted over the measured intervals
(steps of at most ``h``), and corrected at ``s`` only when ``s`` is after the last corrected time,
with the gains of that interval ``dt`` (:func:`observer_gains` at ``h = dt``: the triple pole
``exp(-w_o dt)`` of a one-step prediction over ``dt``, the same continuous decay rate ``w_o``;
``w_o dt`` clamped at :data:`MAX_BANDWIDTH_PERIOD`). An interval within
``1e-9 h`` of ``h`` is ``h``, and one within ``1e-9 h`` of zero is zero (the rounding of ``k h``),
so timestamps ``t0 + k h`` give the fixed-period path's numbers; so does an interval within the
timestamps' own resolution ``ulp(t)`` of ``h`` or of zero (epoch seconds: 2.4e-7 s). A repeated ``t`` corrects
nothing; a ``t`` before the last one is refused.

Units: SI; q ``(nq,)``, p and d ``(nv,)`` (N m s, N m).
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.balance import momentum_balance
from pbsmc_robot.observers.estimator import Observer
from pbsmc_robot.observers.runner_base import SampledRunner
from pbsmc_robot.state_vector import StateSnapshot, check_size

MAX_BANDWIDTH_PERIOD = 0.5
r"""The largest accepted ``w_o h``.

The discrete gains place the error poles at ``exp(-w_o h)``, inside the unit circle for every
``w_o h > 0``: the observer's linearized error dynamics alone are stable for all of them. The
loop through the controller is not: on the Panda (1 kHz, franka-like sensor, implicit PBSMC,
docs/observer.md) ``w_o h = 0.5`` tracked and ``w_o h = 1`` diverged within 0.08 s, the
near-dead-beat gains (``l_1 = 0.95``, ``l_2 ~ 1/h``, ``l_3 ~ 1/h^2``) passing each encoder count
into p and d. The bound is that measured margin, not a theorem.
"""


def _bandwidth(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"bandwidth must be a number of rad/s, got {value!r}")
    number = float(value)
    if not (number > 0.0 and math.isfinite(number)):
        raise ParameterError(f"bandwidth must be positive and finite (rad/s, e.g. 150), got {value!r}")
    return number


def _period(period: object) -> float:
    """``period`` as a positive finite number of seconds (ParameterError otherwise)."""
    if isinstance(period, bool) or not isinstance(period, numbers.Real) or not (0.0 < float(period) < math.inf):
        raise ParameterError(f"the control period must be positive and finite (s), got {period!r}")
    return float(period)


def observer_gains(bandwidth: float, period: float) -> tuple[float, float, float]:
    """The correction gains ``(l_1, l_2 [1/s], l_3 [1/s^2])`` of a triple error pole at ``exp(-w_o h)``.

    Args:
        bandwidth: w_o, rad/s (> 0).
        period: h, s (> 0); ``w_o h`` at most :data:`MAX_BANDWIDTH_PERIOD`.

    Raises:
        ParameterError: A non-positive bandwidth or period, or ``w_o h`` beyond the bound.
    """
    w = _bandwidth(bandwidth)
    h = _period(period)
    if w * h > MAX_BANDWIDTH_PERIOD:
        raise ParameterError(
            f"observer bandwidth {w:g} rad/s at a period of {h:g} s gives w_o h = {w * h:.3g} > "
            f"{MAX_BANDWIDTH_PERIOD:g}: use a bandwidth of at most {MAX_BANDWIDTH_PERIOD / h:g} rad/s"
        )
    return _gains(w * h, h)


def _gains(w_h: float, h: float) -> tuple[float, float, float]:
    """:func:`observer_gains` from ``w_o h`` and ``h``, unchecked."""
    a = math.exp(-w_h)
    b = -math.expm1(-w_h)
    return 1.0 - a**3, (3.0 * b**2 - 2.0 * b**3) / h, b**3 / h**2


SAME_INTERVAL = 1e-9
"""An interval within this fraction of the period is the period (float rounding of ``k h`` timestamps)."""


@dataclass(frozen=True, kw_only=True)
class StateObserver(Observer):
    """The description of an extended-state observer (picklable, comparable); :meth:`start` runs it.

    The model-based :class:`~pbsmc_robot.observers.estimator.Observer` (``"eso"``).

    Attributes:
        bandwidth: w_o, rad/s: a triple pole of every joint's estimation error (module docstring).

    Raises:
        ParameterError: A bandwidth that is not a positive finite number.
    """

    bandwidth: float = 150.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "bandwidth", _bandwidth(self.bandwidth))

    def start(self, robot: RobotModel, period: float, delay_periods: int = 0) -> StateObserverRunner:
        """The running observer of one run on ``robot`` (the controller's model) at period ``period`` s.

        Raises:
            ParameterError: A bad period or delay, or ``bandwidth * period`` beyond :data:`MAX_BANDWIDTH_PERIOD`.
        """
        return StateObserverRunner(robot, period, self.bandwidth, delay_periods)

    def bandwidth_at(self, period: float) -> float:
        """w_o (rad/s) at any control period: :attr:`bandwidth`.

        Raises:
            ParameterError: A period that is not positive and finite.
        """
        _period(period)
        return self.bandwidth

    def gains_at(self, period: float) -> tuple[float, float, float]:
        """:func:`observer_gains` of :attr:`bandwidth` at ``period`` s: the running observer's ``gains``.

        Raises:
            ParameterError: A bad period, or ``bandwidth * period`` beyond :data:`MAX_BANDWIDTH_PERIOD`.
        """
        return observer_gains(self.bandwidth, period)


class StateObserverRunner(SampledRunner):
    """The running observer (:class:`StateObserver.start`): :meth:`observe` then :meth:`command`, every period.

    Attributes:
        robot: The model it predicts with.
        period: h, s.
        bandwidth: w_o, rad/s.
        delay_periods: n, the sensor's delay in periods: a reading is of the sample n periods ago.
        gains: ``(l_1, l_2, l_3)`` (:func:`observer_gains`).
    """

    def __init__(self, robot: RobotModel, period: float, bandwidth: float, delay_periods: int = 0) -> None:
        super().__init__(robot, period, bandwidth, delay_periods)
        self.gains: tuple[float, float, float] = observer_gains(bandwidth, period)
        self._damping: np.ndarray = np.array(robot.damping, dtype=float)
        self._torques: deque[np.ndarray] = deque()
        self._segments: deque[tuple[float, np.ndarray]] = deque()  # (start time, torque held from it)
        self._due: bool = False  # a command is due for the last timed observe

    # ---------------------------------------------------------------- state
    def reset(self, q0: np.ndarray, v0: np.ndarray | None = None, *, p0: np.ndarray | None = None) -> None:
        """Start from ``q0 (nq,)`` and ``v0 (nv,)`` rad/s (or the momentum ``p0``; default at rest), ``d = 0``.

        The state is that of the first sample (the one the first :meth:`observe` reads); the
        commanded torques are forgotten.

        Raises:
            DimensionError: Wrong shapes.
            ParameterError: Both ``v0`` and ``p0``.
        """
        q = as_vector(q0, "q0", self._nq).copy()
        if v0 is not None and p0 is not None:
            raise ParameterError("give the initial velocity v0 or the momentum p0, not both")
        if p0 is not None:
            p = as_vector(p0, "p0", self._nv).copy()
        else:
            v = np.zeros(self._nv) if v0 is None else as_vector(v0, "v0", self._nv)
            p = self._inertia(q) @ v
        self._start_run((q, p, np.zeros(self._nv)))
        self._torques.clear()
        self._segments.clear()
        self._due = False

    @property
    def p_hat(self) -> np.ndarray:
        """The estimated momentum now, ``(nv,)`` N m s (a copy)."""
        return self._state()[1].copy()

    @property
    def d_hat(self) -> np.ndarray:
        """The estimated joint disturbance, ``(nv,)`` N m: what the model misses in ``p_dot`` (a copy).

        A payload the model lacks gives ``d = g_model(q) - g_plant(q)`` at rest.
        """
        return self._state()[2].copy()

    @property
    def sample_estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The corrected estimate ``(q (nq,), p (nv,))`` at the last reading's sample time (copies).

        The time ``delay_periods`` periods before the present: the state the last :meth:`observe`
        corrected with its reading (before any correction: the state of :meth:`reset`). Without a
        delay it is the present estimate (``q_hat``, ``p_hat``).
        """
        self._require_start()
        assert self._base is not None
        return self._base[0].copy(), self._base[1].copy()

    @property
    def v_hat(self) -> np.ndarray:
        """The estimated velocity now, ``M(q_hat)^-1 p_hat`` ``(nv,)`` rad/s."""
        q, p, _ = self._state()
        return np.linalg.solve(self._inertia(q), p)

    # ---------------------------------------------------------------- one period
    def observe(self, q_meas: np.ndarray, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Read a measured q ``(nq,)`` (of the sample ``delay_periods`` ago); return ``(q_hat, p_hat)`` now.

        Without ``t`` every call is one period after the previous one (the simulator's ``k h``).
        With ``t`` (s, the sample's timestamp; one run uses one form) the intervals are the
        measured ones (module docstring, "Real timestamps"): the reading is of ``t - delay_periods
        * period``, the state of :meth:`reset` is that of the first call's ``t``, and a repeated
        ``t`` returns the estimate without a correction.

        Raises:
            DimensionError: A q of the wrong shape.
            NonFiniteError: A non-finite q.
            ParameterError: No :meth:`reset` yet, the torque of the previous call not given
                (:meth:`command` after every :meth:`observe`), a ``t`` that is not finite or is
                before the previous one (time going back), or the two forms mixed in one run.
        """
        self._require_start()
        assert self._base is not None  # narrowed for the type checker
        y = as_vector(q_meas, "q_meas", self._nq)
        self._call_form(t)
        if t is not None:
            return self._observe_at(y, t)
        n = self._calls
        if len(self._torques) != n - self._base_index:
            raise ParameterError("call command(tau) with the torque commanded after every observe(q)")
        sample = max(n - self.delay_periods, 0)
        base = self._base
        while self._base_index < sample:
            base = self._predict(*base, self._torques.popleft())
            self._base_index += 1
            if self._base_index == sample:
                base = self._correct(*base, y)
        self._base = base
        now = base
        for tau in self._torques:
            now = self._predict(*now, tau)
        self._now = now
        self._calls = n + 1
        return now[0].copy(), now[1].copy()

    def command(self, tau: np.ndarray) -> None:
        """The torque ``(nv,)`` N m commanded after the last :meth:`observe` (held over the period).

        With timestamps it is held from that observe's ``t`` until the next torque starts.

        Raises:
            DimensionError: A torque of the wrong shape.
            ParameterError: Called twice for one period.
        """
        if self._timed:
            if not self._due:
                raise ParameterError("command(tau) once per observe(q): this period's torque was already given")
            self._segments.append((self._t_last, as_vector(tau, "tau", self._nv).copy()))
            self._due = False
            return
        if len(self._torques) + self._base_index >= self._calls:
            raise ParameterError("command(tau) once per observe(q): this period's torque was already given")
        self._torques.append(as_vector(tau, "tau", self._nv).copy())

    def command_stale(self, tau: np.ndarray) -> None:
        """The torque ``(nv,)`` N m of a period without a fresh reading (timestamps only): no correction.

        It is held from one period after the start of the previous torque until the next torque
        starts (or the next :meth:`observe`'s ``t``, if that comes first). A real loop calls it on a
        stale sample with the torque it wrote; the estimate is predicted over it at the next
        :meth:`observe`, so a stale sample is never corrected twice.

        Raises:
            DimensionError: A torque of the wrong shape.
            ParameterError: No timed :meth:`observe` yet in this run, or the last one's
                :meth:`command` not given.
        """
        if not self._timed or self._due or not self._segments:
            raise ParameterError("command_stale(tau) follows observe(q, t) and its command(tau)")
        self._segments.append((self._segments[-1][0] + self.period, as_vector(tau, "tau", self._nv).copy()))

    # ---------------------------------------------------------------- real timestamps
    def _observe_at(self, y: np.ndarray, t_given: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`observe` at the timestamp ``t`` (module docstring, "Real timestamps")."""
        t = self._timestamp(t_given)
        if math.isnan(self._t_last):  # the first call of the run: the reset state is at t
            self._base_time = t
        else:
            if self._due:
                raise ParameterError("call command(tau) with the torque commanded after every observe(q)")
            self._check_forward(t)
        segments = self._segments
        for i, (start, tau) in enumerate(segments):  # a stale cycle's torque cannot start after this sample
            if start > t:
                segments[i] = (t, tau)
        sample = t - self.delay_periods * self.period
        assert self._base is not None
        base = self._base
        resolution = self._resolution(t)
        if sample - self._base_time > resolution:
            interval = sample - self._base_time
            base = self._correct(
                *self._advance(base, self._base_time, sample), y, self._gains_over(interval, resolution)
            )
            self._base_time = sample
            while len(segments) > 1 and segments[1][0] <= sample:
                segments.popleft()
        self._base = base
        self._now = self._advance(base, self._base_time, t)
        self._t_last = t
        self._due = True
        return self._now[0].copy(), self._now[1].copy()

    def _advance(
        self, state: tuple[np.ndarray, np.ndarray, np.ndarray], start: float, end: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``state`` at time ``start`` predicted to ``end`` under the held torques, in steps of at most h."""
        segments = self._segments
        h = self.period
        resolution = self._resolution(end)
        for i, (begin, tau) in enumerate(segments):
            stop = segments[i + 1][0] if i + 1 < len(segments) else math.inf
            lo, hi = max(begin, start), min(stop, end)
            span = hi - lo
            if span <= resolution:  # none (or float rounding of equal times)
                continue
            if abs(span - h) <= resolution:
                steps, dt = 1, h
            else:
                steps = max(1, math.ceil(span / h - SAME_INTERVAL))
                dt = span / steps
            for _ in range(steps):
                state = self._predict(*state, tau, dt)
        return state

    def _resolution(self, t: float) -> float:
        """How close two times near ``t`` (s) must be to count as equal: :data:`SAME_INTERVAL` h, or ``ulp(t)``.

        ``ulp(t)``: the timestamps' own resolution (2.4e-7 s at epoch seconds, 1.7e9 s), the bound of
        :func:`pbsmc_robot.controllers.clock.measured_interval`.
        """
        return max(SAME_INTERVAL * self.period, math.ulp(abs(t)))

    def _gains_over(self, interval: float, resolution: float = 0.0) -> tuple[float, float, float]:
        """The gains of a correction ``interval`` s after the previous one (the period's if it is h)."""
        h = self.period
        if abs(interval - h) <= max(SAME_INTERVAL * h, resolution):
            return self.gains
        w_h = min(self.bandwidth * interval, MAX_BANDWIDTH_PERIOD)
        return _gains(w_h, interval)

    # ---------------------------------------------------------------- the model
    def _inertia(self, q: np.ndarray) -> np.ndarray:
        upper = np.triu(pin.crba(self._model, self._data, q))
        return upper + np.triu(upper, 1).T

    def _predict(
        self, q: np.ndarray, p: np.ndarray, d: np.ndarray, tau: np.ndarray, dt: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step ``dt`` (default the period) of the model (symplectic Euler) under the held torque ``tau``."""
        model, data = self._model, self._data
        h = self.period if dt is None else dt
        pin.crba(model, data, q)
        pin.cholesky.decompose(model, data)
        v = pin.cholesky.solve(model, data, p)
        coriolis = pin.computeCoriolisMatrix(model, data, q, v)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        p_next = p + h * (tau + momentum_balance(coriolis, v, gravity, self._damping) + d)
        v_next = pin.cholesky.solve(model, data, p_next)
        return pin.integrate(model, q, h * v_next), p_next, d

    def _correct(
        self,
        q: np.ndarray,
        p: np.ndarray,
        d: np.ndarray,
        y: np.ndarray,
        gains: tuple[float, float, float] | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The predicted state corrected with the measured q ``y`` (gains scaled by M(q); default the period's)."""
        l1, l2, l3 = self.gains if gains is None else gains
        e = pin.difference(self._model, q, y)
        inertia_e = self._inertia(q) @ e
        return pin.integrate(self._model, q, l1 * e), p + l2 * inertia_e, d + l3 * inertia_e

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        """The observer's state on the fixed-period path (``observe(q)`` without ``t``, as ``simulate`` calls it).

        Layout: ``[started, base (q, p, d), base index, calls, torques held, torques (n + 1) * nv,
        now (q, p, d)]``; the base estimate (of the last corrected sample) and the torques commanded
        since are dynamic; ``now`` is recomputed by every :meth:`observe`.

        Raises:
            ParameterError: The observer runs on timestamps (``observe(q, t)``), which this does not cover.
        """
        self._require_fixed_period()
        nq, nv, rows = self._nq, self._nv, self.delay_periods + 1
        empty = (np.full(nq, np.nan), np.full(nv, np.nan), np.full(nv, np.nan))
        base = empty if self._base is None else self._base
        now = empty if self._now is None else self._now
        torques = np.full((rows, nv), np.nan)
        for i, tau in enumerate(self._torques):
            torques[i] = tau
        return StateSnapshot.of([
            (float(self._base is not None), False), (base[0], True), (base[1], True), (base[2], True),
            (float(self._base_index), False), (float(self._calls), False), (float(len(self._torques)), False),
            (torques, True), (now[0], False), (now[1], False), (now[2], False),
        ])  # fmt: skip

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed)."""
        nq, nv, rows = self._nq, self._nv, self.delay_periods + 1
        x = check_size(values, 4 + 2 * (nq + 2 * nv) + rows * nv, "observer")
        pieces = np.split(x, np.cumsum([1, nq, nv, nv, 1, 1, 1, rows * nv, nq, nv]))
        started, q, p, d, index, calls, held, torques, now_q, now_p, now_d = pieces
        self._base = (q.copy(), p.copy(), d.copy()) if started[0] != 0.0 else None
        self._now = (now_q.copy(), now_p.copy(), now_d.copy()) if started[0] != 0.0 else None
        self._base_index = int(index[0])
        self._calls = int(calls[0])
        self._torques = deque(row.copy() for row in torques.reshape(rows, nv)[: int(held[0])])
        self._timed = False if self._calls else None


class _ObserverTable(Mapping[str, "Observer | None"]):
    """The named observers (read-only), built on first use.

    Lazily, since :mod:`pbsmc_robot.observers.kinematic` builds on this module's
    :class:`StateObserver`: importing it here at import time would be circular.
    """

    def __init__(self) -> None:
        self._table: Mapping[str, Observer | None] | None = None

    def _entries(self) -> Mapping[str, Observer | None]:
        if self._table is None:
            from pbsmc_robot.observers.kinematic import KinematicObserver

            self._table = MappingProxyType(
                {"none": None, "eso": StateObserver(bandwidth=150.0), "kinematic": KinematicObserver()}
            )
        return self._table

    def __getitem__(self, name: str) -> Observer | None:
        return self._entries()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries())

    def __len__(self) -> int:
        return len(self._entries())

    def __repr__(self) -> str:
        return f"OBSERVERS({dict(self._entries())!r})"


OBSERVERS: Mapping[str, Observer | None] = _ObserverTable()
"""The named observers (read-only): ``"none"`` (no observer), ``"eso"`` (the model-based
extended-state observer, w_o = 150 rad/s) and ``"kinematic"`` (the model-free kinematic
estimator, :class:`~pbsmc_robot.observers.kinematic.KinematicObserver`); docs/observer.md."""


def as_observer(observer: Observer | str | None) -> Observer | None:
    """An :class:`~pbsmc_robot.observers.estimator.Observer` (or None) from one, a name of :data:`OBSERVERS`, or None.

    Raises:
        ParameterError: An unknown name or another type.
    """
    if observer is None or isinstance(observer, Observer):
        return observer
    if isinstance(observer, str):
        try:
            return OBSERVERS[observer]
        except KeyError:
            raise ParameterError(f"unknown observer {observer!r}; known: {', '.join(OBSERVERS)}") from None
    raise ParameterError(
        f"observer must be a StateObserver, a KinematicObserver, a name or None, got {type(observer).__name__}"
    )


__all__ = [
    "MAX_BANDWIDTH_PERIOD",
    "OBSERVERS",
    "StateObserverRunner",
    "StateObserver",
    "as_observer",
    "observer_gains",
]
