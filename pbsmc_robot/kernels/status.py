"""The status bits a kernel returns and the step flags it is given (one table for every kernel)."""

from __future__ import annotations

STATUS_OK = 0
STATUS_SINGULAR = 1
"""M(q) not positive definite, or not finite."""
STATUS_NONFINITE = 2
"""A non-finite torque (or proximal point) from the inputs."""
STATUS_LAMBDA_NOT_PD = 4
r""":math:`\tilde\Lambda` not positive definite (``asm_positive_Lambda_Tracking``)."""
STATUS_PROX_INEXACT = 8
"""The implicit step's solver did not meet its tolerance."""
STATUS_LIMITED = 16
"""The torque or torque-rate limit changed the law's torque at this step."""
STATUS_IMPLAUSIBLE_VELOCITY = 32
"""A velocity beyond the input guard's bound."""
STATUS_IMPLAUSIBLE_POSITION = 64
"""A configuration past a joint limit and the input guard's margin."""
STATUS_IMPLAUSIBLE = STATUS_IMPLAUSIBLE_VELOCITY | STATUS_IMPLAUSIBLE_POSITION
"""Either input-guard bit."""
STATUS_FAILED = STATUS_SINGULAR | STATUS_NONFINITE
"""Bits after which a step is not committed (with the guard's bits under its ``"raise"`` policy)."""

STEP_RESET = 0
"""No flag: the estimate starts again at zero; the rate limit's reference is the previous command."""
STEP_ADVANCE = 1
"""Flag: the estimate and prediction move on over the interval ``dt`` (docs/math.md, "Time as the loop gives it")."""
STEP_REPEAT = 2
"""Flag: the same time as the previous call: recomputed from that call's own bases (with its flags)."""
STEP_FRESH = 4
"""Flag: no previous command (first call, ``reset()``): the rate limit's reference is :math:`g(q)`."""
