r"""Workspaces from one field specification: storage, named views and row counts derived from it.

A kernel's workspace is two float arrays, ``mats (rows, n, n)`` and ``vecs (rows, n)``, and a
NamedTuple of views of their rows, one field per purpose. A :class:`Layout` is built from one
ordered list of :class:`Field` (name, kind, purpose) and :class:`Part` (a nested layout); from
it come the NamedTuple type, :meth:`Layout.allocate`, the view builders (:attr:`Layout.views`,
compiled and inlined into the kernels, and :attr:`Layout.views_py`, the same source run by
Python) and the row counts. Nothing else states the order, so nothing can disagree with it.

The view builders are generated source: every row is taken by an integer literal, never a
slice, so each view keeps the storage's C layout (numba compiles a view of unknown layout
to slower loops). Kinds:

* ``MATRIX``: a row of ``mats``, ``(n, n)``;
* ``VECTOR``: a row of ``vecs``, ``(n,)``;
* ``INDEX``: a row of ``vecs`` viewed as int64, ``(n,)``;
* ``SCALAR``: the first entry of a row of ``vecs``, ``(1,)``.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numba
import numpy as np

MATRIX = "matrix"
VECTOR = "vector"
INDEX = "index"
SCALAR = "scalar"
KINDS = (MATRIX, VECTOR, INDEX, SCALAR)


class Field(NamedTuple):
    """One array of a workspace: its name, kind (``MATRIX``, ``VECTOR``, ``INDEX``, ``SCALAR``) and purpose."""

    name: str
    kind: str
    purpose: str


class Part(NamedTuple):
    """A nested workspace: a field whose value is the views of another :class:`Layout`."""

    name: str
    layout: Layout
    purpose: str


def _inline(func: Callable[..., Any]) -> Any:
    """Compiled and inlined at numba IR level into the kernels (generated source: not cached on its own)."""
    return numba.njit(nogil=True, error_model="numpy", inline="always")(func)


class Layout:
    """The workspace of one kernel family, derived from its ordered fields.

    Args:
        type_name: Name of the NamedTuple of views (set on ``module`` by the caller).
        module: The module that exposes the type at top level (pickling, documentation).
        items: The fields and parts, in order: the NamedTuple's field order and the storage's row order.
    """

    def __init__(self, type_name: str, module: str, items: Sequence[Field | Part]) -> None:
        names = [item.name for item in items]
        if len(set(names)) != len(names):
            raise ValueError(f"{type_name}: repeated field names")
        for item in items:
            if isinstance(item, Field) and item.kind not in KINDS:
                raise ValueError(f"{type_name}.{item.name}: unknown kind {item.kind!r}")
        self.items = tuple(items)
        self.type: Any = _named_tuple(type_name, module, self.items)
        self.n_matrices = sum(_count(item, MATRIX) for item in self.items)
        self.n_vectors = sum(_count(item, VECTOR) for item in self.items)
        source, namespace = self._source()
        exec(compile(source, f"<{module}.{type_name} views>", "exec"), namespace)  # the view builders generated above
        self.views_py: Callable[[np.ndarray, np.ndarray], Any] = namespace["views"]
        """The views of storage from :meth:`allocate`, in Python."""
        self.views = _inline(self.views_py)
        """The same, compiled (for the kernels)."""
        self.source = source
        """The generated source of the view builders."""

    def allocate(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Zeroed storage ``(mats (n_matrices, n, n), vecs (n_vectors, n))`` for ``n`` joints."""
        return np.zeros((self.n_matrices, n, n)), np.zeros((self.n_vectors, n))

    def fields(self, prefix: str = "") -> list[tuple[str, Field]]:
        """Every leaf field, depth first in storage order, with its dotted name."""
        out: list[tuple[str, Field]] = []
        for item in self.items:
            if isinstance(item, Part):
                out += item.layout.fields(f"{prefix}{item.name}.")
            else:
                out.append((prefix + item.name, item))
        return out

    def _source(self) -> tuple[str, dict[str, Any]]:
        namespace: dict[str, Any] = {"np": np}
        rows = {MATRIX: 0, VECTOR: 0}
        body = _constructor(self, namespace, rows)
        return f"def views(mats, vecs):\n    return {body}\n", namespace


def _count(item: Field | Part, kind: str) -> int:
    if isinstance(item, Part):
        return item.layout.n_matrices if kind == MATRIX else item.layout.n_vectors
    return int((item.kind == MATRIX) == (kind == MATRIX))


def _constructor(layout: Layout, namespace: dict[str, Any], rows: dict[str, int]) -> str:
    """Source of the NamedTuple call of ``layout``'s views, rows numbered on from ``rows``."""
    type_key = f"_T{len(namespace)}"
    namespace[type_key] = layout.type
    args = []
    for item in layout.items:
        if isinstance(item, Part):
            args.append(_constructor(item.layout, namespace, rows))
            continue
        if item.kind == MATRIX:
            args.append(f"mats[{rows[MATRIX]}]")
            rows[MATRIX] += 1
            continue
        row = rows[VECTOR]
        rows[VECTOR] += 1
        args.append(
            {VECTOR: f"vecs[{row}]", INDEX: f"vecs[{row}].view(np.int64)", SCALAR: f"vecs[{row}, 0:1]"}[item.kind]
        )
    return f"{type_key}({', '.join(args)})"


def _named_tuple(type_name: str, module: str, items: Sequence[Field | Part]) -> Any:
    """The NamedTuple of views, each field documented by its purpose."""
    cls = namedtuple(type_name, [item.name for item in items], module=module)  # type: ignore[misc]
    lines = [f"Named views of one {type_name} (generated from its field specification, :mod:`{__name__}`).", ""]
    for item in items:
        kind = "nested workspace" if isinstance(item, Part) else item.kind
        lines.append(f"* ``{item.name}`` ({kind}): {item.purpose}")
        getattr(cls, item.name).__doc__ = item.purpose
    cls.__doc__ = "\n".join(lines)
    return cls
