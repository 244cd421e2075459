"""Standard figures of one simulated run: joint tracking, sliding variables, torques.

Each function writes one PNG in the studies' figure style (:mod:`pbsmc_apps.studies._figure`:
its own Agg canvas, no pyplot) with labelled axes and units.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pbsmc_apps.studies._figure import GRID_ALPHA, new_figure, save_figure


def _grid(n: int) -> tuple[int, int]:
    """Rows and columns (at most three) of ``n`` panels."""
    cols = min(n, 3)
    return (n + cols - 1) // cols, cols


def _per_joint(t: np.ndarray, values: np.ndarray, joint_names: list[str], ylabel: str, title: str, path: Path,
               limits: np.ndarray | None = None) -> Path:  # fmt: skip
    """One panel per joint of ``values (N, nv)`` against ``t``; optional +-limits dashed."""
    n = values.shape[1]
    rows, cols = _grid(n)
    fig, axes = new_figure(rows, cols, (4.2 * cols, 2.6 * rows), title, sharex=True)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.axis("off")
            continue
        ax.plot(t, values[:, i], lw=0.9)
        if limits is not None and np.isfinite(limits[i]) and limits[i] < 5 * max(1e-9, np.abs(values[:, i]).max()):
            for sign in (-1, 1):
                ax.axhline(sign * limits[i], color="red", ls="--", lw=0.8)
        ax.set_title(joint_names[i], fontsize=9)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=GRID_ALPHA)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    for col in range(cols):  # the lowest panel in use of each column carries the time axis
        last = axes[min(rows - 1, (n - 1 - col) // cols), col] if col < n else None
        if last is not None:
            last.xaxis.set_tick_params(labelbottom=True)
            last.set_xlabel("time t [s]")
    return save_figure(fig, path)


def plot_tracking(result: Any, path: Path, joint_names: list[str], title: str = "") -> Path:
    """Tracking error q (-) q_d per joint (rad or m) against time (s)."""
    return _per_joint(
        result.t, result.tracking_error, joint_names, "q - q_d [rad]", title or "joint tracking error", path
    )


def plot_sigma(result: Any, path: Path, title: str = "") -> Path:
    """Sliding variables (linear scale) and their infinity norm (log scale) against time."""
    fig, axes = new_figure(1, 2, (11.0, 3.6), title or "sliding variables")
    ax1, ax2 = axes[0]
    ax1.plot(result.t, result.sigma, lw=1)
    ax1.set_xlabel("time t [s]")
    ax1.set_ylabel("sigma [sqrt(J)]")
    ax1.set_title("sliding variables")
    ax1.grid(True, alpha=GRID_ALPHA)
    norm = np.max(np.abs(result.sigma), axis=1)
    ax2.semilogy(result.t, np.maximum(norm, 1e-16), lw=1)
    ax2.set_xlabel("time t [s]")
    ax2.set_ylabel("||sigma||_inf")
    ax2.set_title("reaching and sliding band")
    ax2.grid(True, which="both", alpha=GRID_ALPHA)
    return save_figure(fig, path)


def plot_torques(result: Any, path: Path, limits: np.ndarray, joint_names: list[str], title: str = "") -> Path:
    """Applied torques per joint (N m) with the URDF effort limits dashed."""
    title = title or "joint torques (dashed: URDF effort limits)"
    return _per_joint(result.t, result.tau, joint_names, "tau [N m]", title, path, limits)
