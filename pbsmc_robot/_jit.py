"""The numba decorators of the package's compiled kernels.

No fast-math: the kernels test for NaN and inf to report bad inputs, and the
potentials divide by tiny norms, where reciprocal approximations overflow.
(Measured: fast-math flags gave no speed-up on the 7-DoF control step.)
"""

from __future__ import annotations

from typing import Any

import numba

jit = numba.njit(cache=True, nogil=True, error_model="numpy")
"""Compiled kernel, cached on disk next to the source."""

_NO_RUNTIME: dict[str, Any] = {"_nrt": False}  # numba's flag, not in its type stubs

kernel_jit = numba.njit(cache=True, nogil=True, error_model="numpy", **_NO_RUNTIME)
"""A control-step kernel: no allocation and no reference counting (numba's runtime off).

Its arrays all come from the caller's workspace; counting references to each view cost
about a third of the kernel (measured on the 7-DoF Panda, ``docs/performance.md``).
"""

inline_jit = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
"""For small helpers called inside kernels: inlined at numba IR level."""
