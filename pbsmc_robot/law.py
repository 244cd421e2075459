r"""The tracking laws as the controllers run them: which compiled kernels each law calls.

The kernels are in :mod:`pbsmc_robot.kernels` (one module per law, one function per paper
equation in :mod:`pbsmc_robot.kernels.equations`). Each law is a :class:`LawKernels`, the
entry points a controller calls in one control step:

* ``linear``: the whole step for a linear surface and a compiled potential (one call);
* ``momentum`` then ``torque``: the general path, with the surface and the potential
  evaluated in Python in between;
* ``reaching_start`` then ``torque_from_step`` (PBSMC only): the implicit law with a potential
  written in Python, whose :meth:`~pbsmc_robot.potentials.Potential.proximal` runs in between.

:data:`PBSMC` (``Feedback_v``, erratum 2) and :data:`KPES` (``lem_genKPES``), both composed with
``Feedback_Org2Err`` (docs/math.md).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from pbsmc_robot.kernels import kpes, pbsmc
from pbsmc_robot.kernels.status import (
    STATUS_FAILED,
    STATUS_IMPLAUSIBLE,
    STATUS_IMPLAUSIBLE_POSITION,
    STATUS_IMPLAUSIBLE_VELOCITY,
    STATUS_LIMITED,
    STEP_ADVANCE,
    STEP_FRESH,
    STEP_REPEAT,
    STEP_RESET,
)
from pbsmc_robot.kernels.tracking import CONFIG, configuration
from pbsmc_robot.kernels.workspace import LAW, LawWorkspace, allocate, committed_matrices, views_py

views = views_py
"""The :data:`LawWorkspace` of storage from :func:`allocate`, built in Python."""


class LawKernels(NamedTuple):
    """The compiled entry points of one tracking law (module docstring)."""

    name: str
    linear: Callable[..., Any]
    momentum: Callable[..., Any]
    torque: Callable[..., Any]
    reaching_start: Callable[..., Any] | None
    torque_from_step: Callable[..., Any] | None


PBSMC = LawKernels("PBSMC", pbsmc.linear_surface_torque, pbsmc.general_momentum, pbsmc.general_torque,
                   pbsmc.general_reaching_start, pbsmc.general_torque_from_step)  # fmt: skip
"""The PBSMC law (:mod:`pbsmc_robot.kernels.pbsmc`)."""
KPES = LawKernels("KPES", kpes.linear_surface_torque, kpes.general_momentum, kpes.general_torque, None, None)
"""The KPES law (:mod:`pbsmc_robot.kernels.kpes`)."""

__all__ = [
    "CONFIG",
    "KPES",
    "LAW",
    "PBSMC",
    "STATUS_FAILED",
    "STATUS_IMPLAUSIBLE",
    "STATUS_IMPLAUSIBLE_POSITION",
    "STATUS_IMPLAUSIBLE_VELOCITY",
    "STATUS_LIMITED",
    "STEP_ADVANCE",
    "STEP_FRESH",
    "STEP_REPEAT",
    "STEP_RESET",
    "LawKernels",
    "LawWorkspace",
    "allocate",
    "committed_matrices",
    "configuration",
    "views",
]
