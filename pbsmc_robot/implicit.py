r"""The implicit (proximal) reaching step: PBSMC sampled without chattering.

Along the plant, the PBSMC closed loop is :math:`\dot\sigma = -\tilde\Lambda\nabla U(\sigma)`
(``DotSigma``). A controller that holds its torque for a period h and evaluates
:math:`\nabla U(\sigma_k)` (the paper's law sampled as printed, ``discretization=ExplicitStep(h)``)
chatters at the sampling rate for every :math:`1 \le r < 2`: the slope of
:math:`\nabla U` is unbounded at :math:`\sigma = 0`. The implicit law
(``discretization=ImplicitStep(h, horizon)``) discretizes the set-valued part by backward Euler
(Acary and Brogliato, Systems & Control Letters 59(5), 2010; Huber, Acary and
Brogliato, IEEE TAC 61(10), 2016): with a horizon :math:`h'` it uses the g that solves

.. math::
    x = w - h'\tilde\Lambda_k g, \qquad g \in \partial U(x), \qquad
    w = \sigma_k + h'\hat d_k ,

i.e. the proximal step in the :math:`\tilde\Lambda_k^{-1}` metric

.. math::
    x = \arg\min_y \tfrac12 (y - w)^\top\tilde\Lambda_k^{-1}(y - w) + h' U(y),

and puts g where the explicit law puts :math:`\nabla U(\sigma_k)`. :math:`\hat d_k` is the
one-sample disturbance estimate of Acary, Brogliato and Orlov (IEEE TAC 57(5), 2012),
:math:`\hat d_k = \hat d_{k-1} + \alpha(\sigma_k - x^{pred}_{k-1})/h` with the prediction
:math:`x^{pred}_k = \sigma_k + h(\hat d_k - \tilde\Lambda_k g)` of the next sample. See
``docs/math.md`` for the derivation and the properties tested.

Every potential of the library has an exact solver (:mod:`pbsmc_robot.kernels.implicit`, one module
per solver), none a general-purpose optimizer
(:math:`L = \tilde\Lambda = V\mathrm{diag}(\lambda)V^\top`, :math:`\tau = h'k`):

* ``QuadraticPotential``: :math:`(I + h'kL)x = w`, diagonal in L's eigenbasis.
* ``NormPotential``, s = 2: for :math:`x \ne 0`, :math:`x' = w'\rho/(\rho + h'kr\rho^{r-1}\lambda)`
  in the eigenbasis with :math:`\rho = \|x\|` the root of
  :math:`\sum_i w_i'^2/(\rho + h'kr\rho^{r-1}\lambda_i)^2 = 1` (one-dimensional, monotone);
  for r = 1, x = 0 exactly when :math:`\|L^{-1}w\| \le h'k`.
* ``NormPotential``, s = 1, r = 1: the dual box QP
  :math:`\min_{\|z\|_\infty\le1} \tfrac12 \tau z^\top L z - w^\top z`, g = kz, x = w - τLz
  (primal active set, finite, warm-started from the previous step).
* ``NormPotential``, s = 1, r > 1: g = cz; the same box QP at :math:`\tau = h'c` and the
  scalar root :math:`c = kr\|x(c)\|_1^{r-1}` (c increasing, :math:`\|x(c)\|_1` nonincreasing).
* ``NormPotential``, s = inf: :math:`\min_t \min_{\|y\|_\infty \le t}` of the proximal
  objective, a box QP in y with bounds :math:`\pm t` and the scalar root
  :math:`\|L^{-1}(w - y(t))\|_1 = h'krt^{r-1}` (the bound multipliers balance the potential).
* ``NormPotential``, other s: Newton's method with backtracking on the smooth, strictly
  convex proximal objective (after the exact x = 0 test for r = 1).
* ``L1L2Potential``: with :math:`P = (I + h'\beta L)^{-1}`, :math:`x = Pw - h'\alpha PLz`,
  the s = 1 box QP with L replaced by PL (same eigenvectors) and w by Pw; g = αz + βx.

Where :math:`\tilde\Lambda` is not positive definite the proximal problem is not well posed;
the step then uses the positive part :math:`\tilde\Lambda^+ = V\max(\lambda, \epsilon)V^\top`
(:math:`\epsilon = 10^{-6}\max|\lambda|`), in the step and in the torque, so that the closed
loop is :math:`\dot\sigma = -\tilde\Lambda^+ g`, a descent direction of U.

A potential written in Python is solved by its :meth:`~pbsmc_robot.potentials.Potential.proximal`
(by default a numerical solve with scipy), from the same metric.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError
from pbsmc_robot.kernels import status as mt
from pbsmc_robot.kernels.implicit.box import box_qp
from pbsmc_robot.kernels.implicit.step import POSITIVE_PART_FLOOR, positive_metric, proximal_step, solution_status
from pbsmc_robot.kernels.implicit.workspace import IMPLICIT, ImplicitWorkspace
from pbsmc_robot.kernels.potentials import PYTHON
from pbsmc_robot.potentials import Potential

allocate = IMPLICIT.allocate
"""Zeroed storage ``(mats, vecs)`` of the implicit step for ``n`` joints."""
views = IMPLICIT.views_py
"""The :data:`ImplicitWorkspace` of that storage, built in Python."""

__all__ = [
    "POSITIVE_PART_FLOOR",
    "ImplicitWorkspace",
    "ReachingStep",
    "allocate",
    "box_qp",
    "proximal_step",
    "reaching_step",
    "views",
]


@dataclass(frozen=True)
class ReachingStep:
    r"""One implicit reaching step (:func:`reaching_step`).

    Attributes:
        x: Proximal point :math:`x = w - h'\tilde\Lambda^+ g`, ``(n,)``.
        g: Implicit gradient, :math:`g \in \partial U(x)`, ``(n,)``.
        metric: The matrix used, :math:`\tilde\Lambda` or its positive part, ``(n, n)``.
        positive_part: Whether :math:`\tilde\Lambda` was replaced by its positive part.
        exact: Whether the solver met its tolerance.
    """

    x: np.ndarray
    g: np.ndarray
    metric: np.ndarray
    positive_part: bool
    exact: bool


def reaching_step(potential: Potential, w: np.ndarray, Lambda: np.ndarray, horizon: float) -> ReachingStep:
    r"""The implicit reaching step from w with metric :math:`\tilde\Lambda` and horizon h'.

    The same solver the controllers run (module docstring), for tests and analysis.

    Args:
        potential: A :class:`~pbsmc_robot.potentials.Potential`.
        w: Start point, ``(n,)`` (the controller uses :math:`\sigma_k + h'\hat d_k`).
        Lambda: Symmetric ``(n, n)``.
        horizon: :math:`h' > 0`, s.

    A potential written in Python is solved by its :meth:`~pbsmc_robot.potentials.Potential.proximal`
    from the same metric (``exact`` then says that it returned finite values).

    Raises:
        ParameterError: Not a :class:`~pbsmc_robot.potentials.Potential`, or ``horizon <= 0``.
        DimensionError: Shapes that do not match.
    """
    if not isinstance(potential, Potential):
        raise ParameterError(f"the implicit reaching step needs a Potential, got {type(potential).__name__}")
    w = np.ascontiguousarray(w, dtype=float)
    lam = np.ascontiguousarray(Lambda, dtype=float)
    if w.ndim != 1:
        raise DimensionError("w", "(n,)", w.shape)
    n = w.shape[0]
    if lam.shape != (n, n):
        raise DimensionError("Lambda", (n, n), lam.shape)
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(lam))):
        raise NonFiniteError("w/Lambda", np.flatnonzero(~np.isfinite(np.concatenate([w, lam.ravel()]))))
    horizon = float(horizon)
    if not (horizon > 0.0 and np.isfinite(horizon)):
        raise ParameterError(f"horizon must be positive, got {horizon!r}")
    lam = 0.5 * (lam + lam.T)
    iw = views(*allocate(n))
    g = np.zeros(n)
    x = np.zeros(n)
    if potential.kind == PYTHON:
        status = int(positive_metric(lam, iw))
        if not status & mt.STATUS_NONFINITE:
            x[:], g[:] = (np.asarray(a, dtype=float) for a in potential.proximal(w.copy(), iw.metric.copy(), horizon))
            status |= int(solution_status(x, g, 0))
    else:
        status = proximal_step(potential.record, w, lam, horizon, iw, g, x)
    return ReachingStep(
        x=x,
        g=g,
        metric=iw.metric.copy(),
        positive_part=bool(np.any(iw.eig < iw.eig_used)),
        exact=not bool(status & (mt.STATUS_PROX_INEXACT | mt.STATUS_NONFINITE)),
    )
