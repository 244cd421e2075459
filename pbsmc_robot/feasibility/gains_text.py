r"""The text form of a surface gain K on the command line.

Accepted by :func:`parse_gains` (and printed by :func:`format_gains`):

* ``"2.5"`` or ``"scalar:2.5"``: :math:`K = 2.5 I`;
* ``"diag:1,2,3"`` or a flat list ``"[1, 2, 3]"``: :math:`K = \mathrm{diag}(1, 2, 3)`;
* a nested JSON (or Python) list ``"[[2, 0], [2, 2]]"``: the matrix, row by row.
"""

from __future__ import annotations

import ast
import json

import numpy as np

from pbsmc_robot.exceptions import ParameterError

_FORMS = "'2.5', 'scalar:2.5', 'diag:1,2,3', '[1,2,3]' or '[[2,0],[2,2]]'"


def parse_gains(text: str, n: int) -> np.ndarray:
    """Parse a gain K for an arm of ``n`` joints; returns ``(n, n)``.

    Raises:
        ParameterError: Unparseable text, wrong size, non-finite entries.
    """
    spec = text.strip()
    try:
        if spec.lower().startswith("scalar:"):
            K = float(spec[7:]) * np.eye(n)
        elif spec.lower().startswith("diag:"):
            K = np.diag([float(x) for x in spec[5:].split(",") if x.strip()])
        else:
            try:
                value = json.loads(spec)
            except json.JSONDecodeError:
                value = ast.literal_eval(spec)
            arr = np.asarray(value, dtype=float)
            K = float(arr) * np.eye(n) if arr.ndim == 0 else (np.diag(arr) if arr.ndim == 1 else arr)
    except (ValueError, SyntaxError, TypeError) as exc:
        raise ParameterError(f"cannot read gains {text!r}: use {_FORMS}") from exc
    if K.shape != (n, n):
        raise ParameterError(f"gains {text!r} give a {K.shape} matrix, the arm needs ({n}, {n}); use {_FORMS}")
    if not np.all(np.isfinite(K)):
        raise ParameterError(f"gains {text!r} are not all finite")
    return K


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
