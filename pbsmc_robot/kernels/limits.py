r"""The torque and rate limits' rule, written once: the compiled laws and the numpy baselines call it.

Per joint i, with the torque box :math:`[-\bar\tau_i, \bar\tau_i]` (infinite when the torque
is not limited) and, when the rate is limited, the reference :math:`\tau^{ref}_i` (the
previous command, or :math:`g(q)` on a fresh start) and the step :math:`\dot{\bar\tau}_i\,\Delta`:

.. math::
    lo_i = \max(-\bar\tau_i,\ \tau^{ref}_i - \dot{\bar\tau}_i\Delta), \qquad
    hi_i = \min(\bar\tau_i,\ \tau^{ref}_i + \dot{\bar\tau}_i\Delta), \qquad
    \tau_i \leftarrow \min(\max(\tau_i, lo_i), hi_i).

Where the two boxes do not meet (a reference beyond the torque box by more than one step),
the torque box wins: the command is the reference clipped to it.
"""

from __future__ import annotations

import numpy as np

from pbsmc_robot._jit import inline_jit
from pbsmc_robot.kernels.status import STATUS_LIMITED


@inline_jit
def clamp_torque(tau, reference, torque_max, torque_rate_max, dt, torque_limited, rate_limited, delta):
    r"""Hold ``tau`` ``(nv,)`` (N m, in place) within the limits (module docstring); ``delta = limited - tau``.

    ``reference`` ``(nv,)`` N m, ``torque_max`` ``(nv,)`` N m, ``torque_rate_max`` ``(nv,)``
    N m/s, ``dt`` s (the measured interval since the reference was commanded); the two flags
    say which limit is on. Returns ``STATUS_LIMITED`` when any joint changed, else 0.
    """
    status = 0
    for i in range(tau.shape[0]):
        cap = torque_max[i] if torque_limited else np.inf
        lo = -cap
        hi = cap
        if rate_limited:
            step = torque_rate_max[i] * dt
            ref = reference[i]
            if ref - step > lo:
                lo = ref - step
            if ref + step < hi:
                hi = ref + step
            if lo > hi:
                lo = min(max(ref, -cap), cap)
                hi = lo
        value = tau[i]
        out = value
        if value < lo:
            out = lo
        elif value > hi:
            out = hi
        delta[i] = out - value
        if out != value:
            tau[i] = out
            status = STATUS_LIMITED
    return status
