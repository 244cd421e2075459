r"""The text form of a surface gain K on the command line.

Accepted by :func:`parse_gains` (and printed by :func:`format_gains`):

* ``"2.5"`` or ``"scalar:2.5"``: :math:`K = 2.5 I`;
* ``"diag:1,2,3"`` or a flat list ``"[1, 2, 3]"``: :math:`K = \mathrm{diag}(1, 2, 3)`;
* a nested JSON (or Python) list ``"[[2, 0], [2, 2]]"``: the matrix, row by row.
"""

from __future__ import annotations

import ast
import json
from typing import Any

import numpy as np

from pbsmc_robot._arrays import as_square_matrix
from pbsmc_robot.exceptions import DimensionError, NonFiniteError, ParameterError

_FORMS = "'2.5', 'scalar:2.5', 'diag:1,2,3', '[1,2,3]' or '[[2,0],[2,2]]'"


def parse_gains(text: str, n: int) -> np.ndarray:
    """Parse a gain K for an arm of ``n`` joints; returns ``(n, n)``.

    Raises:
        ParameterError: Unparseable text, wrong size, non-finite entries.
    """
    spec = text.strip()
    value: Any
    try:
        if spec.lower().startswith("scalar:"):
            value = float(spec[7:])
        elif spec.lower().startswith("diag:"):
            value = [float(x) for x in spec[5:].split(",") if x.strip()]
        else:
            try:
                value = json.loads(spec)
            except json.JSONDecodeError:
                value = ast.literal_eval(spec)
        arr = np.asarray(value, dtype=float)
    except (ValueError, SyntaxError, TypeError) as exc:
        raise ParameterError(f"cannot read gains {text!r}: use {_FORMS}") from exc
    try:
        return as_square_matrix(arr, "K", n)
    except DimensionError:
        shape = (arr.size, arr.size) if arr.ndim == 1 else arr.shape  # a list is the diagonal
        raise ParameterError(f"gains {text!r} give a {shape} matrix, the arm needs ({n}, {n}); use {_FORMS}") from None
    except NonFiniteError:
        raise ParameterError(f"gains {text!r} are not all finite") from None


def format_gains(K: np.ndarray, digits: int = 6) -> str:
    """The shortest of the forms of the module docstring that gives K (to ``digits`` significant digits)."""
    K = np.asarray(K, dtype=float)

    def num(x: float) -> str:
        return f"{x:.{digits}g}"

    if np.count_nonzero(K - np.diag(np.diag(K))) == 0:
        diag = np.diag(K)
        if np.all(diag == diag[0]):
            return f"scalar:{num(diag[0])}"
        return "diag:" + ",".join(num(x) for x in diag)
    return "[" + ",".join("[" + ",".join(num(x) for x in row) + "]" for row in K) + "]"
