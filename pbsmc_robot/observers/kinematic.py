r"""A model-free kinematic estimator: q and v (and a) from encoder readings alone, predicted over the delay.

Where the model-based observer (:mod:`pbsmc_robot.observers.state`, ``"eso"``) predicts with the
URDF's M, C, g, D and shares their error, this estimator uses kinematics only: every joint (in
the tangent space) is a chain of integrators driven by white noise, period h, read by the
encoder, ``y_k = q_k + nu_k`` (std ``sigma_nu``):

* **order 2**, constant velocity (the *discrete white noise acceleration* model, Bar-Shalom, Li and
  Kirubarajan 2001, Sec. 6.3.2): ``x = (q, v)``, ``F = [[1, h], [0, 1]]``, ``Gamma = (h^2/2, h)``,
  ``w`` the acceleration (std ``sigma_w``);
* **order 3**, constant acceleration (the *discrete Wiener process acceleration* model, ibid.
  Sec. 6.3.3): ``x = (q, v, a)``, ``F = [[1, h, h^2/2], [0, 1, h], [0, 0, 1]]``, ``Gamma = (h^2/2, h, 1)``,
  ``w`` the acceleration's increment over a period.

A q(t) polynomial of degree ``order - 1`` is in the model exactly, so it is tracked with no steady
error, over the delay too. The steady-state Kalman filter, in its current-estimate form
``x <- x + K (y - C x)`` after each prediction, is the alpha-beta (order 2) or alpha-beta-gamma
(order 3) filter, ``K = (alpha, beta / h[, gamma / (2 h^2)])``, whose gains depend on the
*tracking index* ``lambda = sigma_w h^2 / sigma_nu`` alone (Kalata 1984). In closed form (the
tests check both against ``scipy.linalg.solve_discrete_are``):

* order 2 (Kalata 1984): ``r = (4 + lambda - sqrt(8 lambda + lambda^2)) / 4``
  ``= 4 / (4 + lambda + sqrt(8 lambda + lambda^2))``, ``alpha = 1 - r^2``,
  ``beta = 2 (1 - r)^2``; the error ``e+ = (I - K C) F e`` has the characteristic polynomial
  ``z^2 - (2 - alpha - beta) z + (1 - alpha)``;
* order 3 (Gray and Murray 1993): ``beta = 2 (2 - alpha) - 4 sqrt(1 - alpha)``,
  ``gamma = beta^2 / alpha``, ``lambda^2 = gamma^2 / (4 (1 - alpha))``; with ``s = 1 - sqrt(1 - alpha)``
  these are ``alpha = s (2 - s)``, ``beta = 2 s^2``, ``gamma = 4 s^3 / (2 - s)`` and
  ``lambda (1 - s)(2 - s) = 2 s^3``, a cubic with one root in (0, 1) (``scipy.optimize.brentq``);
  the error's characteristic polynomial is
  ``z^3 + (alpha + beta + gamma/4 - 3) z^2 + (3 - 2 alpha - beta + gamma/4) z + (alpha - 1)``,
  one of whose roots is ``1 - s``.

**Bandwidth.** The ratio of the two noises is set by a bandwidth ``w_o`` (rad/s):
``lambda = (w_o h)^order``. The continuous filter of an n-fold integrator driven by white noise of
spectral density ``q_c`` and read with noise of density ``r_c`` has its poles on an n-th order
Butterworth pattern of radius ``(q_c / r_c)^(1/(2 n))`` (the symmetric root locus: Kwakernaak and
Sivan 1972, Sec. 3.8); sampled, ``sigma_w^2 = q_c h`` and ``sigma_nu^2 = r_c / h`` give
``lambda^2 = (q_c / r_c) h^(2 n)``, so ``w_o`` is that radius, and for small ``w_o h`` the discrete
poles are near ``exp(w_o h e^{i theta})`` (the test). The preset ``"kinematic"`` is order 2 at
``w_o = 1 / h`` (``lambda = 1``: ``alpha = 3/4``, ``beta = 1/2`` at every rate): the measurement
that chose it is in docs/observer.md, "Under model error".

**Delay.** A reading at step k is the sample of step ``k - n``: the estimate is kept (and
corrected) at the sample's time, then predicted to the present with ``F^n`` (kinematics only:
no torque, no model). **Real timestamps** (:meth:`KinematicObserverRunner.observe` with ``t``): the
reading at ``t`` is of ``s = t - n h``; the kept estimate is predicted over the measured interval
``dt`` (``F(dt)``) and corrected at ``s`` with the gains of ``lambda = (w_o dt)^order`` (the same
continuous bandwidth); an interval within ``1e-9 h`` of h is h, one within ``1e-9 h`` of zero is
no new sample (a repeated ``t``: no correction); a ``t`` before the last one is refused.

The momentum interface is ``p_hat = M(q_hat) v_hat`` with the controller's model (CRBA): the
model enters nothing else, so q_hat and v_hat are the same whatever the model. The commanded
torques are accepted (:meth:`KinematicObserverRunner.command`, the calls of
:class:`~pbsmc_robot.observers.state.StateObserverRunner`) and used for nothing.

Units: SI; q ``(nq,)``, v ``(nv,)`` rad/s, a ``(nv,)`` rad/s^2 (zero at order 2), p ``(nv,)`` N m s.

References: Y. Bar-Shalom, X. R. Li, T. Kirubarajan, *Estimation with Applications to Tracking
and Navigation*, Wiley 2001 (Sec. 6.3, 6.5); P. R. Kalata, "The tracking index: a generalized
parameter for alpha-beta and alpha-beta-gamma target trackers", IEEE Trans. AES 20(2), 1984;
J. E. Gray, W. J. Murray, "A derivation of an analytic expression for the tracking index for the
alpha-beta-gamma filter", IEEE Trans. AES 29(3), 1993; H. Kwakernaak, R. Sivan, *Linear Optimal
Control Systems*, Wiley 1972.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq

from pbsmc_robot._arrays import as_vector
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.model import RobotModel
from pbsmc_robot.observers.estimator import Observer
from pbsmc_robot.observers.runner_base import SampledRunner
from pbsmc_robot.observers.state import SAME_INTERVAL, _bandwidth, _period
from pbsmc_robot.state_vector import StateSnapshot, check_size

DEFAULT_KINEMATIC_ORDER = 2
"""The model order of the ``"kinematic"`` preset (docs/observer.md, "Under model error")."""


ORDERS = (2, 3)
"""The model orders: 2, constant velocity (white acceleration, the alpha-beta filter); 3, constant
acceleration (white jerk, the alpha-beta-gamma filter)."""


def _order(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) not in ORDERS:
        raise ParameterError(f"order must be 2 (constant velocity) or 3 (constant acceleration), got {value!r}")
    return int(value)


def kinematic_gains(
    bandwidth: float, period: float, order: int = DEFAULT_KINEMATIC_ORDER
) -> tuple[float, float, float]:
    """The steady-state Kalman gains ``(l_1, l_2 [1/s], l_3 [1/s^2])`` of the order's model (module docstring).

    Order 3: ``(alpha, beta/h, gamma/(2 h^2))`` at ``lambda = (w_o h)^3``; order 2: ``(alpha, beta/h, 0)``
    at ``lambda = (w_o h)^2``.

    Args:
        bandwidth: w_o, rad/s (> 0).
        period: h, s (> 0).
        order: 2 or 3 (:data:`ORDERS`).

    Raises:
        ParameterError: A non-positive or non-finite bandwidth or period, another order.
    """
    h = _period(period)
    return _gains(_bandwidth(bandwidth) * h, h, _order(order))


def _gains(w_h: float, h: float, order: int) -> tuple[float, float, float]:
    """:func:`kinematic_gains` from ``w_o h``, ``h`` and the order, unchecked."""
    if order == 2:
        lam = w_h**2
        r = 4.0 / (4.0 + lam + math.sqrt(lam * (8.0 + lam)))  # (4 + lam - sqrt(.)) / 4, without cancellation
        return 1.0 - r * r, 2.0 * (1.0 - r) ** 2 / h, 0.0
    lam = w_h**3
    s = float(brentq(lambda x: 2.0 * x**3 - lam * (1.0 - x) * (2.0 - x), 0.0, 1.0, xtol=1e-16))
    return s * (2.0 - s), 2.0 * s * s / h, 2.0 * s**3 / ((2.0 - s) * h * h)


@dataclass(frozen=True, kw_only=True)
class KinematicObserver(Observer):
    """The description of the model-free kinematic estimator (picklable); :meth:`start` runs it.

    An :class:`~pbsmc_robot.observers.estimator.Observer`, as the model-based
    :class:`~pbsmc_robot.observers.state.StateObserver` is, so every place that takes one
    (``Measurement(observer=...)``, ``LoopMeasurement(observer=...)``, the named table) takes it.

    Attributes:
        bandwidth: w_o, rad/s: the tracking index ``(w_o h)^order`` of every joint's filter (module
            docstring); None (the default): ``1 / h``, the run's own rate (``lambda = 1``).
        order: 2 (constant velocity: alpha-beta, the default) or 3 (constant acceleration: alpha-beta-gamma).

    Raises:
        ParameterError: A bandwidth that is not a positive finite number, another order.
    """

    bandwidth: float | None = None
    order: int = DEFAULT_KINEMATIC_ORDER

    def __post_init__(self) -> None:
        if self.bandwidth is not None:
            object.__setattr__(self, "bandwidth", _bandwidth(self.bandwidth))
        object.__setattr__(self, "order", _order(self.order))

    def bandwidth_at(self, period: float) -> float:
        """w_o (rad/s) at the control period ``period`` s: :attr:`bandwidth`, or ``1 / period`` when it is None.

        Raises:
            ParameterError: A period that is not positive and finite.
        """
        return 1.0 / _period(period) if self.bandwidth is None else self.bandwidth

    def gains_at(self, period: float) -> tuple[float, float, float]:
        """:func:`kinematic_gains` at ``period`` s and :meth:`bandwidth_at` it: the running estimator's ``gains``.

        Raises:
            ParameterError: A period that is not positive and finite.
        """
        return kinematic_gains(self.bandwidth_at(period), period, self.order)

    def start(self, robot: RobotModel, period: float, delay_periods: int = 0) -> KinematicObserverRunner:
        """The running estimator of one run on ``robot`` (used only for ``p = M v``) at period ``period`` s.

        Raises:
            ParameterError: A bad robot, period or delay.
        """
        return KinematicObserverRunner(robot, period, self.bandwidth_at(period), delay_periods, self.order)


_State = tuple[np.ndarray, np.ndarray, np.ndarray]


class KinematicObserverRunner(SampledRunner):
    """The running kinematic estimator: :meth:`observe` (then :meth:`command`, ignored) every period.

    Attributes:
        robot: The model whose inertia forms ``p_hat = M(q_hat) v_hat`` (nothing else).
        period: h, s.
        bandwidth: w_o, rad/s.
        delay_periods: n, the sensor's delay in periods.
        gains: ``(l_1, l_2, l_3)`` of the period (:func:`kinematic_gains`).
    """

    _noun = "estimator"

    def __init__(
        self,
        robot: RobotModel,
        period: float,
        bandwidth: float,
        delay_periods: int = 0,
        order: int = DEFAULT_KINEMATIC_ORDER,
    ) -> None:
        super().__init__(robot, period, bandwidth, delay_periods)
        self.gains: tuple[float, float, float] = kinematic_gains(bandwidth, period, order)
        self.order: int = int(order)

    # ---------------------------------------------------------------- state
    def reset(self, q0: np.ndarray, v0: np.ndarray | None = None, *, p0: np.ndarray | None = None) -> None:
        """Start from ``q0 (nq,)`` and ``v0 (nv,)`` rad/s (or ``v0 = M(q0)^-1 p0``; default at rest), ``a = 0``.

        The state is that of the first sample (the one the first :meth:`observe` reads).

        Raises:
            DimensionError: Wrong shapes.
            NonFiniteError: Non-finite entries.
            ParameterError: Both ``v0`` and ``p0``.
        """
        q = as_vector(q0, "q0", self._nq).copy()
        if v0 is not None and p0 is not None:
            raise ParameterError("give the initial velocity v0 or the momentum p0, not both")
        if p0 is not None:
            v = np.linalg.solve(self._inertia(q), as_vector(p0, "p0", self._nv))
        else:
            v = np.zeros(self._nv) if v0 is None else as_vector(v0, "v0", self._nv).copy()
        self._start_run((q, v, np.zeros(self._nv)))

    @property
    def v_hat(self) -> np.ndarray:
        """The estimated velocity now, ``(nv,)`` rad/s (a copy)."""
        return self._state()[1].copy()

    @property
    def a_hat(self) -> np.ndarray:
        """The estimated acceleration now, ``(nv,)`` rad/s^2 (a copy)."""
        return self._state()[2].copy()

    @property
    def p_hat(self) -> np.ndarray:
        """``M(q_hat) v_hat``, ``(nv,)`` N m s, with the controller's model."""
        q, v, _ = self._state()
        return self._inertia(q) @ v

    @property
    def sample_estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The corrected estimate ``(q (nq,), M(q) v (nv,) N m s)`` at the last reading's sample time (copies).

        The time ``delay_periods`` periods before the present: the state the last :meth:`observe`
        corrected with its reading (before any correction: the state of :meth:`reset`), as
        :attr:`~pbsmc_robot.observers.state.StateObserverRunner.sample_estimate`. Without a delay it is the
        present estimate (``q_hat``, ``p_hat``).

        Raises:
            ParameterError: No :meth:`reset` yet.
        """
        self._require_start()
        assert self._base is not None
        q, v, _ = self._base
        return q.copy(), self._inertia(q) @ v

    # ---------------------------------------------------------------- one period
    def observe(self, q_meas: np.ndarray, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Read a measured q ``(nq,)`` (of the sample ``delay_periods`` ago); return ``(q_hat, p_hat)`` now.

        Without ``t`` every call is one period after the previous one; with ``t`` (s; one run
        uses one form) the intervals are the measured ones and a repeated ``t`` corrects nothing.

        Raises:
            DimensionError: A q of the wrong shape.
            NonFiniteError: A non-finite q.
            ParameterError: No :meth:`reset` yet, a ``t`` that is not finite or is before the
                previous one, or the two forms mixed in one run.
        """
        self._require_start()
        assert self._base is not None  # narrowed for the type checker
        y = as_vector(q_meas, "q_meas", self._nq)
        self._call_form(t)
        if t is not None:
            self._observe_at(y, t)
        else:
            n = self._calls
            sample = max(n - self.delay_periods, 0)
            base = self._base
            if self._base_index < sample:
                base = self._predict(base, (sample - self._base_index) * self.period)
                base = self._correct(base, y, self.gains)
                self._base_index = sample
            self._base = base
            self._now = self._predict(base, (n - sample) * self.period)
            self._calls = n + 1
        assert self._now is not None
        return self._now[0].copy(), self.p_hat

    def command(self, tau: np.ndarray) -> None:
        """The torque ``(nv,)`` N m commanded after the last :meth:`observe`: checked, then unused.

        Raises:
            DimensionError: A torque of the wrong shape.
            NonFiniteError: A non-finite torque.
        """
        as_vector(tau, "tau", self._nv)

    def command_stale(self, tau: np.ndarray) -> None:
        """The torque ``(nv,)`` N m of a period without a fresh reading (timestamps only): checked, unused.

        Raises:
            DimensionError: A torque of the wrong shape.
            ParameterError: No timed :meth:`observe` yet in this run.
        """
        if not self._timed:
            raise ParameterError("command_stale(tau) follows observe(q, t) and its command(tau)")
        as_vector(tau, "tau", self._nv)

    def _observe_at(self, y: np.ndarray, t_given: float) -> None:
        """:meth:`observe` at the timestamp ``t`` (module docstring, "Real timestamps")."""
        t = self._timestamp(t_given)
        h = self.period
        if math.isnan(self._t_last):  # the first call of the run: the reset state is at t
            self._base_time = t
        else:
            self._check_forward(t)
        assert self._base is not None
        sample = t - self.delay_periods * h
        interval = sample - self._base_time
        if interval > SAME_INTERVAL * h:
            if abs(interval - h) <= SAME_INTERVAL * h:
                interval, gains = h, self.gains
            else:
                gains = _gains(self.bandwidth * interval, interval, self.order)
            self._base = self._correct(self._predict(self._base, interval), y, gains)
            self._base_time = sample
        span = t - self._base_time
        if abs(span - self.delay_periods * h) <= SAME_INTERVAL * h:
            span = self.delay_periods * h
        self._now = self._predict(self._base, span)
        self._t_last = t

    # ---------------------------------------------------------------- kinematics
    def _predict(self, state: _State, dt: float) -> _State:
        """``F(dt)`` applied to ``state`` (exact for a constant acceleration); ``dt = 0`` returns it."""
        if dt == 0.0:
            return state
        q, v, a = state
        return pin.integrate(self._model, q, dt * v + (0.5 * dt * dt) * a), v + dt * a, a

    def _correct(self, state: _State, y: np.ndarray, gains: tuple[float, float, float]) -> _State:
        """The predicted state corrected with the reading ``y``: ``x + K e``, ``e = y (-) q`` (tangent)."""
        l1, l2, l3 = gains
        q, v, a = state
        e = pin.difference(self._model, q, y)
        return pin.integrate(self._model, q, l1 * e), v + l2 * e, a + l3 * e

    def _inertia(self, q: np.ndarray) -> np.ndarray:
        upper = np.triu(pin.crba(self._model, self._data, q))
        return upper + np.triu(upper, 1).T

    # ---------------------------------------------------------------- state (pbsmc_robot.state_vector)
    def snapshot(self) -> StateSnapshot:
        """The estimator's state on the fixed-period path (``observe(q)`` without ``t``, as ``simulate`` calls it).

        Layout: ``[started, base (q, v, a), base index, calls, now (q, v, a)]``. The base estimate (of
        the last corrected sample) is dynamic, its acceleration only at order 3 (at order 2 it is zero
        and no reading changes it: a perturbation of it would stay, a mode at ``z = 1`` that is not
        the estimator's); ``now`` is recomputed from the base by every :meth:`observe`.

        Raises:
            ParameterError: The estimator runs on timestamps (``observe(q, t)``), which this does not cover.
        """
        self._require_fixed_period()
        nq, nv = self._nq, self._nv
        empty = (np.full(nq, np.nan), np.full(nv, np.nan), np.full(nv, np.nan))
        base = empty if self._base is None else self._base
        now = empty if self._now is None else self._now
        return StateSnapshot.of([
            (float(self._base is not None), False), (base[0], True), (base[1], True), (base[2], self.order == 3),
            (float(self._base_index), False), (float(self._calls), False),
            (now[0], False), (now[1], False), (now[2], False),
        ])  # fmt: skip

    def restore(self, values: np.ndarray) -> None:
        """Return to the state of a :meth:`snapshot`'s ``values`` (perhaps perturbed).

        Raises:
            DimensionError: ``values`` of another length than a snapshot's.
        """
        nq, nv = self._nq, self._nv
        x = check_size(values, 3 + 2 * (nq + 2 * nv), "kinematic estimator")
        pieces = np.split(x, np.cumsum([1, nq, nv, nv, 1, 1, nq, nv]))
        started, q, v, a, index, calls, now_q, now_v, now_a = pieces
        self._base = (q.copy(), v.copy(), a.copy()) if started[0] != 0.0 else None
        self._now = (now_q.copy(), now_v.copy(), now_a.copy()) if started[0] != 0.0 else None
        self._base_index = int(index[0])
        self._calls = int(calls[0])
        self._timed = False if self._calls else None
        self._t_last = self._base_time = math.nan


__all__ = [
    "DEFAULT_KINEMATIC_ORDER",
    "ORDERS",
    "KinematicObserverRunner",
    "KinematicObserver",
    "kinematic_gains",
]
