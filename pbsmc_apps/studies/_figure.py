"""The one figure style of the studies: a Figure on its own Agg canvas, saved as PNG.

No pyplot and no global backend: a figure drawn here never changes the matplotlib state
of the program that called it (a notebook keeps its backend).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

DPI = 120
"""Resolution of every saved figure, dots per inch."""
GRID_ALPHA = 0.3
"""Opacity of the axes' grid lines."""


def new_figure(rows: int = 1, cols: int = 1, figsize: tuple[float, float] = (8.0, 4.5), title: str | None = None,
               **subplots: Any) -> tuple[Any, np.ndarray]:  # fmt: skip
    """A figure with a ``(rows, cols)`` array of axes (``subplots`` go to ``Figure.subplots``).

    Returns:
        ``(figure, axes)``, axes always two-dimensional.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.asarray(fig.subplots(rows, cols, squeeze=False, **subplots))
    if title:
        fig.suptitle(title)
    return fig, axes


def save_figure(fig: Any, path: Path | str, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG at ``path`` and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path
