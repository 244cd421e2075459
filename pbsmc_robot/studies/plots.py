"""Standard figures of one simulated run: joint tracking, sliding variables, torques.

Each function writes one PNG (matplotlib, Agg backend) with labelled axes and units.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return (n + cols - 1) // cols, cols


def _per_joint(t: np.ndarray, values: np.ndarray, joint_names: list[str], ylabel: str, title: str, path: Path,
               limits: np.ndarray | None = None) -> Path:  # fmt: skip
    """One panel per joint of ``values (N, nv)`` against ``t``; optional +-limits dashed."""
    plt = _pyplot()
    n = values.shape[1]
    rows, cols = _grid(n)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.6 * rows), squeeze=False, sharex=True)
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
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    for col in range(cols):  # the lowest panel in use of each column carries the time axis
        last = axes[min(rows - 1, (n - 1 - col) // cols), col] if col < n else None
        if last is not None:
            last.xaxis.set_tick_params(labelbottom=True)
            last.set_xlabel("time t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tracking(result: Any, path: Path, joint_names: list[str], title: str = "") -> Path:
    """Tracking error q (-) q_d per joint (rad or m) against time (s)."""
    return _per_joint(
        result.t, result.tracking_error, joint_names, "q - q_d [rad]", title or "joint tracking error", path
    )


def plot_sigma(result: Any, path: Path, title: str = "") -> Path:
    """Sliding variables (linear scale) and their infinity norm (log scale) against time."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.6))
    ax1.plot(result.t, result.sigma, lw=1)
    ax1.set_xlabel("time t [s]")
    ax1.set_ylabel("sigma [sqrt(J)]")
    ax1.set_title("sliding variables")
    ax1.grid(True, alpha=0.3)
    norm = np.max(np.abs(result.sigma), axis=1)
    ax2.semilogy(result.t, np.maximum(norm, 1e-16), lw=1)
    ax2.set_xlabel("time t [s]")
    ax2.set_ylabel("||sigma||_inf")
    ax2.set_title("reaching and sliding band")
    ax2.grid(True, which="both", alpha=0.3)
    fig.suptitle(title or "sliding variables")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_torques(result: Any, path: Path, limits: np.ndarray, joint_names: list[str], title: str = "") -> Path:
    """Applied torques per joint (N m) with the URDF effort limits dashed."""
    title = title or "joint torques (dashed: URDF effort limits)"
    return _per_joint(result.t, result.tau, joint_names, "tau [N m]", title, path, limits)
