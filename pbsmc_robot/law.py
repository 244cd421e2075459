r"""The tracking laws as the controllers run them: their one interface to the compiled kernels.

A controller owns a workspace record, :func:`record` of its configuration
(:func:`configuration`, whose ``law`` is :data:`PBSMC` or :data:`KPES`) and its storage
(:func:`allocate`, and a copy of it at the last committed step). :func:`kernels` gives the
compiled entries of its path (:mod:`pbsmc_robot.kernels.entries`, one body for both laws):

* ``linear``: the whole step for a linear surface and a compiled potential (one call);
* ``momentum`` then ``torque``: the general path, with the surface and the potential
  evaluated in Python in between;
* ``momentum``, ``reaching_start`` then ``torque_from_step``: the implicit law with a
  potential written in Python, whose :meth:`~pbsmc_robot.potentials.Potential.proximal` runs
  between the last two.

Each entry has one compiled signature, given explicitly (:func:`kernels`): its input vectors
typed read-only and of any layout, so that a writable or a read-only array, contiguous or
strided, calls the same machine code (numba converts the argument once compilation is
disabled); its matrices (M, U, C: always the controller's own Pinocchio buffers) typed as
those buffers, read-only (a layout-``A`` matrix made the explicit step's entry 0.1 us slower);
its workspace record typed as the controller's own arrays.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, NamedTuple

import numba
import numpy as np
from numba.core import types

from pbsmc_robot.kernels import entries
from pbsmc_robot.kernels.momentum import d_matrix
from pbsmc_robot.kernels.status import (
    STATUS_FAILED,
    STATUS_IMPLAUSIBLE,
    STATUS_LAMBDA_NOT_PD,
    STATUS_LIMITED,
    STATUS_NONFINITE,
    STATUS_PROX_INEXACT,
    STATUS_SINGULAR,
    STEP_ADVANCE,
    STEP_FRESH,
    STEP_REPEAT,
    STEP_RESET,
)
from pbsmc_robot.kernels.tracking import CONFIG, KPES, PBSMC, configuration
from pbsmc_robot.kernels.workspace import allocate, committed_matrices, views_py

views = views_py
"""The :data:`~pbsmc_robot.kernels.workspace.LawWorkspace` of storage from :func:`allocate`, built in Python."""

Record = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""A workspace record: ``(config, mats, vecs, saved_mats, saved_vecs)`` (:func:`record`)."""


def record(config: np.ndarray, mats: np.ndarray, vecs: np.ndarray, saved_mats: np.ndarray,
           saved_vecs: np.ndarray) -> Record:  # fmt: skip
    """A controller's workspace record, built once: what every compiled entry takes as its last argument.

    ``config``: :func:`configuration` ``(1,)``; ``mats (rows, nv, nv)``, ``vecs (rows, nv)``:
    :func:`allocate`; ``saved_mats``, ``saved_vecs``: their copy at the last committed step. A
    plain tuple (numba reads a tuple of arrays in about the time of as many arguments; a
    NamedTuple costs twice that).
    """
    return (config, mats, vecs, saved_mats, saved_vecs)


class LawKernels(NamedTuple):
    """The compiled entries one controller's path calls (module docstring); the others raise."""

    linear: Callable[..., int]
    momentum: Callable[..., int]
    torque: Callable[..., int]
    reaching_start: Callable[..., int]
    torque_from_step: Callable[..., int]


_MATRIX = "matrix"
"""Where an entry takes M, U or C: the type of the controller's own matrices (:func:`signature`)."""
_VECTOR = types.Array(types.float64, 1, "A", readonly=True)
_INPUTS: dict[str, tuple[Any, ...]] = {
    # the arguments before the record: M U d C g x velocity_given q q_ref qd_d qdd_d step_mode dt dt_command
    "linear": (_MATRIX, _MATRIX, _VECTOR, _MATRIX, _VECTOR, _VECTOR, types.boolean, _VECTOR, _VECTOR, _VECTOR,
               _VECTOR, types.int64, types.float64, types.float64),
    # M U d C q x velocity_given qd_d
    "momentum": (_MATRIX, _MATRIX, _VECTOR, _MATRIX, _VECTOR, _VECTOR, types.boolean, _VECTOR),
    # g qdd_d eta_identity step_mode dt dt_command
    "torque": (_VECTOR, _VECTOR, types.boolean, types.int64, types.float64, types.float64),
    # g eta_identity step_mode dt
    "reaching_start": (_VECTOR, types.boolean, types.int64, types.float64),
    # g qdd_d eta_identity dt_command status
    "torque_from_step": (_VECTOR, _VECTOR, types.boolean, types.float64, types.int64),
}  # fmt: skip
"""Each entry's input types: every vector read-only and of layout ``A`` (any writable or read-only float array)."""

DISPATCHERS: dict[str, Any] = {
    "linear": entries.linear_step,
    "momentum": entries.general_momentum,
    "torque": entries.general_torque,
    "reaching_start": entries.general_reaching_start,
    "torque_from_step": entries.general_torque_from_step,
}
"""The numba dispatchers of the entries, by :class:`LawKernels` field."""


def signature(name: str, workspace: Record, matrix: np.ndarray) -> tuple[Any, ...]:
    """The one signature entry ``name`` is compiled for: its input types, then the type of ``workspace``.

    ``matrix``: one of the controller's M, U, C buffers ``(nv, nv)``; the matrices are typed as
    it is, read-only (Pinocchio's are column-major: layout ``F``; a ``1 x 1`` one reads as ``C``).
    """
    matrix_type = numba.typeof(matrix).copy(readonly=True)
    inputs = tuple(matrix_type if t is _MATRIX else t for t in _INPUTS[name])
    return (*inputs, numba.typeof(workspace))


def _not_on_path(*args: Any) -> int:
    raise RuntimeError("this controller's path does not call this compiled entry")


_COMPILING = threading.Lock()
"""Held while :func:`kernels` compiles: the switch of :meth:`disable_compile` is the dispatcher's, shared by threads."""


def kernels(workspace: Record, matrix: np.ndarray, *, fused: bool, python_reaching: bool) -> LawKernels:
    """The compiled entries of a controller's path, each compiled (or loaded from numba's cache) on first use.

    ``workspace``: the controller's :func:`record`; ``matrix``: one of its M, U, C buffers
    (:func:`signature`); ``fused``: a linear surface and a compiled
    potential (the ``linear`` entry); ``python_reaching``: the implicit law with a potential
    written in Python (``reaching_start`` and ``torque_from_step`` in place of ``torque``).
    Each entry gets its one explicit :func:`signature`, then compiling is disabled, so that no
    call ever compiles another specialization.
    """
    names: tuple[str, ...]
    if fused:
        names = ("linear",)
    else:
        names = ("momentum", "reaching_start", "torque_from_step") if python_reaching else ("momentum", "torque")
    found: dict[str, Callable[..., int]] = {}
    with _COMPILING:  # controllers built in two threads: one switches compiling on and off at a time
        for name in names:
            dispatcher = DISPATCHERS[name]
            sig = signature(name, workspace, matrix)
            if sig not in dispatcher.overloads:
                dispatcher.disable_compile(False)  # numba's public switch, back on for this one signature
                dispatcher.compile(sig)
            dispatcher.disable_compile()
            found[name] = dispatcher
    return LawKernels(**{name: found.get(name, _not_on_path) for name in LawKernels._fields})


__all__ = [
    "CONFIG",
    "DISPATCHERS",
    "KPES",
    "PBSMC",
    "STATUS_FAILED",
    "STATUS_IMPLAUSIBLE",
    "STATUS_LAMBDA_NOT_PD",
    "STATUS_LIMITED",
    "STATUS_NONFINITE",
    "STATUS_PROX_INEXACT",
    "STATUS_SINGULAR",
    "STEP_ADVANCE",
    "STEP_FRESH",
    "STEP_REPEAT",
    "STEP_RESET",
    "LawKernels",
    "Record",
    "allocate",
    "committed_matrices",
    "configuration",
    "d_matrix",
    "kernels",
    "record",
    "signature",
    "views",
]
