r"""The figures of Section 6 and a figure of their dependence on the control rate.

The paper's ``fig:angle``, ``fig:sliding_variable``, ``fig:input`` and ``fig:Hamiltonian``,
each with panel (a) :math:`U = 2\|\sigma\|_2^{1.3}` and (b) :math:`U = 2\|\sigma\|_1`.

Matplotlib's object API with the Agg canvas (no pyplot state, no display needed).
Units: angles rad, :math:`\sigma` and :math:`\tilde\eta` in :math:`\sqrt{\mathrm{J}}`
(:math:`\|\eta\|^2 = p^\top M^{-1} p` is twice the kinetic energy), torques N m, H J.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pbsmc_robot.reproduction.section6 import PaperRun

FIGURE_FILES = {
    "angles": "fig_angles.png",
    "sliding_variables": "fig_sliding_variables.png",
    "inputs": "fig_inputs.png",
    "hamiltonians": "fig_hamiltonians.png",
    "rate_dependence": "fig_rate_dependence.png",
}
"""File name of each figure in the output folder."""

SIGMA_UNIT = r"$\sqrt{\mathrm{J}}$"
COLORS = ("tab:blue", "tab:orange")
RATE_COLORS = ("tab:red", "tab:green", "tab:purple", "tab:brown")
DPI = 120


def _panels(title: str, rows: int = 1) -> tuple[Figure, np.ndarray]:
    """Figure with panel (a) in the left column and (b) in the right, ``rows`` rows."""
    fig = Figure(figsize=(11.5, 4.2 if rows == 1 else 7.4), layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.asarray(fig.subplots(rows, 2, squeeze=False))
    fig.suptitle(title)
    return fig, axes


def _finish(
    ax: Axes, run: PaperRun, ylabel: str, title: str | None = None, xlim: tuple[float, float] | None = None
) -> None:
    ax.set_title(run.case.title if title is None else title, fontsize=10)
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(*(xlim if xlim is not None else (run.result.t[0], run.result.t[-1])))
    ax.grid(True, alpha=0.3)


def _rate_text(rate: float) -> str:
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def figure_angles(pair: Sequence[PaperRun]) -> Figure:
    """``fig:angle``: joint angles (solid) and desired angles (dashed)."""
    fig, axes = _panels(
        f"Angles q (solid) and desired angles $q^d$ (dashed), control at {_rate_text(pair[0].control_rate)}"
    )
    for ax, run in zip(axes[0], pair, strict=True):
        res = run.result
        for i in range(res.q.shape[1]):
            ax.plot(res.t, res.q[:, i], color=COLORS[i], lw=1.4, label=f"$q_{i + 1}$")
            ax.plot(res.t, res.q_d[:, i], color=COLORS[i], lw=1.2, ls="--", label=f"$q^d_{i + 1}$")
        _finish(ax, run, "angle [rad]")
        ax.legend(loc="center right", ncol=2, fontsize=9)
    return fig


def _reaching_window(run: PaperRun) -> float:
    res = run.result
    times = res.metrics.reaching_time
    finite = times[np.isfinite(times)]
    longest = float(finite.max()) if finite.size else 0.1 * float(res.t[-1])
    return float(min(res.t[-1], max(2.5 * longest, 20 * (res.t[1] - res.t[0]))))


def figure_sliding_variables(pair: Sequence[PaperRun]) -> Figure:
    """``fig:sliding_variable``: sigma over the run (top) and the reaching phase with t_i (bottom)."""
    fig, axes = _panels(f"Sliding variables $\\sigma$, control at {_rate_text(pair[0].control_rate)}", rows=2)
    for col, run in enumerate(pair):
        res = run.result
        times = res.metrics.reaching_time
        t_end = _reaching_window(run)
        shown = res.t <= t_end
        top, bottom = axes[0, col], axes[1, col]
        for i in range(res.sigma.shape[1]):
            top.plot(res.t, res.sigma[:, i], color=COLORS[i], lw=1.2, label=rf"$\sigma_{i + 1}$")
            bottom.plot(res.t[shown], res.sigma[shown, i], color=COLORS[i], lw=1.2, label=rf"$\sigma_{i + 1}$")
            if np.isfinite(times[i]):
                bottom.axvline(times[i], color=COLORS[i], ls=":", lw=1.2, label=rf"$t_{i + 1}$ = {times[i]:.3f} s")
        for ax in (top, bottom):
            ax.axhline(0.0, color="k", lw=0.6)
        _finish(top, run, rf"$\sigma$ [{SIGMA_UNIT}]")
        _finish(bottom, run, rf"$\sigma$ [{SIGMA_UNIT}]", "reaching phase; dotted: reaching times $t_i$", (0.0, t_end))
        top.legend(loc="lower right", fontsize=9)
        bottom.legend(loc="lower right", fontsize=9)
    return fig


def figure_inputs(pair: Sequence[PaperRun]) -> Figure:
    """``fig:input``: the torques u over the run (top) and 50 ms of them (bottom, chattering)."""
    fig, axes = _panels(f"Inputs u (joint torques), control at {_rate_text(pair[0].control_rate)}", rows=2)
    window = 0.05
    for col, run in enumerate(pair):
        res = run.result
        t_mid = float(res.t[len(res.t) // 2])
        t_stop = min(float(res.t[-1]), t_mid + window)
        shown = (res.t >= t_mid) & (res.t <= t_stop)
        top, bottom = axes[0, col], axes[1, col]
        for i in range(res.tau.shape[1]):
            top.plot(res.t, res.tau[:, i], color=COLORS[i], lw=0.6, label=f"$u_{i + 1}$")
            bottom.step(res.t[shown], res.tau[shown, i], where="post", color=COLORS[i], lw=1.0, label=f"$u_{i + 1}$")
        _finish(top, run, "torque $u$ [N m]")
        _finish(bottom, run, "torque $u$ [N m]", f"{1000 * (t_stop - t_mid):.0f} ms from t = {t_mid:.2f} s "
                "(zero-order hold)", (t_mid, t_stop))  # fmt: skip
        top.legend(loc="upper right", fontsize=9)
        bottom.margins(y=0.3)
        bottom.legend(loc="upper center", ncol=2, fontsize=9)
    return fig


def figure_hamiltonians(pair: Sequence[PaperRun]) -> Figure:
    r"""``fig:Hamiltonian``: :math:`\tilde H_{smc}` on a linear (top) and a log scale (bottom)."""
    fig, axes = _panels(
        r"Hamiltonians $\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)$, control at "
        + _rate_text(pair[0].control_rate),
        rows=2,
    )
    for col, run in enumerate(pair):
        res = run.result
        m = res.metrics
        top, bottom = axes[0, col], axes[1, col]
        top.plot(res.t, res.hamiltonian, color="tab:blue", lw=1.2, label=r"$\tilde H_{smc}$")
        positive = res.hamiltonian > 0
        bottom.semilogy(res.t[positive], res.hamiltonian[positive], color="tab:blue", lw=0.8, label=r"$\tilde H_{smc}$")
        _finish(top, run, r"$\tilde H_{smc}$ [J]")
        _finish(bottom, run, r"$\tilde H_{smc}$ [J]", "log scale")
        top.set_ylim(bottom=0.0)
        if np.isfinite(m.hamiltonian_first_increase_time):
            for ax in (top, bottom):
                ax.axvline(m.hamiltonian_first_increase_time, color="tab:red", ls=":", lw=1.0,
                           label=f"first sampled rise, t = {m.hamiltonian_first_increase_time:.3f} s")  # fmt: skip
        top.legend(loc="upper right", fontsize=9)
        bottom.legend(loc="upper right", fontsize=9)
        bottom.grid(True, which="both", alpha=0.3)
    return fig


def figure_rate_dependence(runs: Sequence[PaperRun]) -> Figure:
    r"""Sliding band :math:`\|\sigma\|_\infty`, :math:`\tilde H_{smc}` and a torque zoom at each rate."""
    fig = Figure(figsize=(11.5, 10.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 2)
    fig.suptitle("Dependence on the control rate (zero-order hold; plant integrated 5x faster)")
    rates = sorted({run.control_rate for run in runs})
    for col, panel in enumerate(("a", "b")):
        cases = [run for run in runs if run.case.panel == panel]
        if not cases:
            continue
        for run in sorted(cases, key=lambda r: r.control_rate):
            color = RATE_COLORS[rates.index(run.control_rate) % len(RATE_COLORS)]
            res = run.result
            label = _rate_text(run.control_rate)
            norm = np.max(np.abs(res.sigma), axis=1)
            keep = norm > 0
            axes[0, col].semilogy(res.t[keep], norm[keep], color=color, lw=0.7, label=label)
            axes[1, col].semilogy(res.t, res.hamiltonian, color=color, lw=0.9, label=label)
            t_mid = 0.5 * res.t[-1]
            shown = (res.t >= t_mid) & (res.t <= t_mid + 0.02)
            axes[2, col].step(res.t[shown], res.tau[shown, 0], where="post", color=color, lw=0.9,
                              label=f"$u_1$, {label}")  # fmt: skip
        title = cases[0].case.title
        axes[0, col].set_title(title, fontsize=10)
        axes[0, col].set_ylabel(rf"$\|\sigma\|_\infty$ [{SIGMA_UNIT}]")
        axes[1, col].set_ylabel(r"$\tilde H_{smc}$ [J]")
        axes[2, col].set_ylabel("torque $u_1$ [N m]")
        for row in range(3):
            axes[row, col].set_xlabel("time $t$ [s]")
            axes[row, col].grid(True, which="both", alpha=0.3)
            axes[row, col].legend(loc="upper right", fontsize=8)
        axes[2, col].margins(y=0.35)
        axes[2, col].legend(loc="upper center", ncol=2, fontsize=8)
        axes[2, col].set_title("20 ms in the middle of the run", fontsize=9)
    return fig


def write_figures(runs: Sequence[PaperRun], out_dir: Path, main_rate: float | None = None) -> dict[str, Path]:
    """Write all figures as PNG into ``out_dir``; the paper's four at ``main_rate`` (default: slowest).

    Returns:
        Figure key to path (keys of :data:`FIGURE_FILES`).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rate = min(run.control_rate for run in runs) if main_rate is None else float(main_rate)
    pair = sorted((run for run in runs if run.control_rate == rate), key=lambda r: r.case.panel)
    makers = {
        "angles": figure_angles,
        "sliding_variables": figure_sliding_variables,
        "inputs": figure_inputs,
        "hamiltonians": figure_hamiltonians,
    }
    paths = {}
    for key, maker in makers.items():
        paths[key] = out_dir / FIGURE_FILES[key]
        maker(pair).savefig(paths[key], dpi=DPI)
    paths["rate_dependence"] = out_dir / FIGURE_FILES["rate_dependence"]
    figure_rate_dependence(runs).savefig(paths["rate_dependence"], dpi=DPI)
    return paths
