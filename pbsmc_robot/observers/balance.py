r"""The momentum balance every estimator of the library reads: :math:`\beta = C(q, v)^\top v - g(q) - D_0 v`.

With :math:`p = M(q)v` and Pinocchio's Coriolis matrix (:math:`\dot M = C + C^\top`), the arm
(``Original_PH_sys_with_disturbance`` in joint coordinates) obeys

.. math:: \dot p = \tau + C(q, v)^\top v - g(q) - D_0 v + \tau_{ext} = \tau + \beta + \tau_{ext},

so the momentum residual, the state observer's prediction and the controllers' disturbance
estimate all need :math:`\beta` (docs/observer.md).
"""

from __future__ import annotations

import numpy as np


def momentum_balance(coriolis: np.ndarray, v: np.ndarray, gravity: np.ndarray, damping: np.ndarray) -> np.ndarray:
    r""":math:`\beta = C^\top v - g - D_0 v`, ``(nv,)`` N m, from C ``(nv, nv)``, v ``(nv,)`` rad/s, g ``(nv,)`` N m.

    ``damping``: the joint damping :math:`D_0` ``(nv,)`` (N m s/rad, diagonal).
    """
    return coriolis.T @ v - gravity - damping * v
