r"""The figures of Section 6, the paper's law and the implicit law side by side.

The paper's ``fig:angle``, ``fig:sliding_variable``, ``fig:input`` and ``fig:Hamiltonian``,
each with panel (a) :math:`U = 2\|\sigma\|_2^{1.3}` in the left column and (b)
:math:`U = 2\|\sigma\|_1` in the right. The paper's law sampled as printed
(``explicit``) is drawn solid in the component colours, the implicit reaching step
(``implicit``) dashed in darker shades, every panel with a legend; the rows that show one
law only say which in their title. Two more figures: the dependence on the control rate,
and the two laws' torque total variation and reaching times.

The studies' figure style (:mod:`pbsmc_apps.studies._figure`: matplotlib's object API on its
own Agg canvas, no pyplot state, no display needed).
Units: angles rad, :math:`\sigma` and :math:`\tilde\eta` in :math:`\sqrt{\mathrm{J}}`
(:math:`\|\eta\|^2 = p^\top M^{-1} p` is twice the kinetic energy), torques N m, H J.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from pbsmc_apps.studies._figure import GRID_ALPHA, new_figure, save_figure
from pbsmc_apps.studies.reproduction.report import FIGURE_FILES
from pbsmc_apps.studies.reproduction.section6 import ZERO_FRACTION, PaperRun

SIGMA_UNIT = r"$\sqrt{\mathrm{J}}$"
COLORS = ("tab:blue", "tab:orange")
"""Component colours of the explicit law."""
IMPLICIT_COLORS = ("navy", "darkred")
"""Component colours of the implicit law (drawn dashed)."""
RATE_COLORS = ("tab:red", "tab:green", "tab:purple", "tab:brown")
LAW_STYLE = {"explicit": "-", "implicit": "--"}
LAW_WIDTH = {"explicit": 2.2, "implicit": 1.4}
"""Where the laws overlap, the explicit line is wide and light and the implicit one dashed inside it."""
LAW_ALPHA = {"explicit": 0.65, "implicit": 1.0}
ZOOM = 0.05
"""Length of the zoom on the inputs, s."""
WIDTH = 11.5
"""Width of every figure, inches."""

Column = Sequence[PaperRun]
"""The runs of one panel (one potential, one rate), one per law, explicit first."""


def _color(run: PaperRun, i: int) -> str:
    palette = IMPLICIT_COLORS if run.discretization == "implicit" else COLORS
    return palette[i % len(palette)]


def _style(run: PaperRun) -> dict:
    law = run.discretization
    return {"ls": LAW_STYLE.get(law, "-"), "lw": LAW_WIDTH.get(law, 1.2), "alpha": LAW_ALPHA.get(law, 1.0)}


def _panels(title: str, rows: int = 1) -> tuple[Figure, np.ndarray]:
    """Figure with panel (a) in the left column and (b) in the right, ``rows`` rows."""
    return new_figure(rows, 2, (WIDTH, {1: 4.2, 2: 7.4}.get(rows, 3.3 * rows)), title)


def _finish(
    ax: Axes, run: PaperRun, ylabel: str, title: str | None = None, xlim: tuple[float, float] | None = None
) -> None:
    ax.set_title(run.case.title if title is None else title, fontsize=10)
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(*(xlim if xlim is not None else (run.result.t[0], run.result.t[-1])))
    ax.grid(True, alpha=GRID_ALPHA)


def _rate_text(rate: float) -> str:
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def _laws_text(columns: Sequence[Column]) -> str:
    laws = list(dict.fromkeys(run.discretization for col in columns for run in col))
    if laws == ["explicit", "implicit"]:
        return "explicit solid, implicit dashed"
    return f"{' and '.join(laws)} law"


def _positive(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = y > 0
    return t[keep], y[keep]


def figure_angles(columns: Sequence[Column]) -> Figure:
    """``fig:angle``: angles and desired angles (top, paper's law), tracking errors of both laws (bottom, log)."""
    first = columns[0][0]
    fig, axes = _panels(
        f"Angles q (solid) and desired angles $q^d$ (dotted), control at {_rate_text(first.control_rate)}", rows=2
    )
    for col, runs in enumerate(columns):
        top, bottom = axes[0, col], axes[1, col]
        main = runs[0]
        res = main.result
        for i in range(res.q.shape[1]):
            top.plot(res.t, res.q[:, i], color=COLORS[i], lw=1.4, label=f"$q_{i + 1}$")
            top.plot(res.t, res.q_d[:, i], color=COLORS[i], lw=1.2, ls=":", label=f"$q^d_{i + 1}$")
        _finish(top, main, "angle [rad]", f"{main.case.title}, {main.discretization} law")
        top.legend(loc="center right", ncol=2, fontsize=9)
        for run in runs:
            r = run.result
            for i in range(r.tracking_error.shape[1]):
                t, e = _positive(r.t, np.abs(r.tracking_error[:, i]))
                bottom.semilogy(
                    t, e, color=_color(run, i), **_style(run), label=f"$|\\tilde q_{i + 1}|$ {run.discretization}"
                )
        _finish(bottom, main, r"$|q_i - q^d_i|$ [rad]", f"tracking errors, {_laws_text(columns)}")
        bottom.legend(loc="upper right", ncol=2, fontsize=8)
        bottom.grid(True, which="both", alpha=GRID_ALPHA)
    return fig


def _reaching_window(runs: Column) -> float:
    res = runs[0].result
    finite = [float(t) for run in runs for t in run.result.metrics.reaching_time if np.isfinite(t)]
    longest = max(finite) if finite else 0.1 * float(res.t[-1])
    return float(min(res.t[-1], max(2.5 * longest, 20 * (res.t[1] - res.t[0]))))


def figure_sliding_variables(columns: Sequence[Column]) -> Figure:
    """``fig:sliding_variable``: sigma (top, paper's law), the reaching phase and |sigma| (log) of both laws."""
    first = columns[0][0]
    fig, axes = _panels(f"Sliding variables $\\sigma$, control at {_rate_text(first.control_rate)}", rows=3)
    for col, runs in enumerate(columns):
        main = runs[0]
        res = main.result
        t_end = _reaching_window(runs)
        top, middle, bottom = axes[0, col], axes[1, col], axes[2, col]
        for i in range(res.sigma.shape[1]):
            top.plot(res.t, res.sigma[:, i], color=COLORS[i], lw=1.2, label=rf"$\sigma_{i + 1}$")
        top.axhline(0.0, color="k", lw=0.6)
        _finish(top, main, rf"$\sigma$ [{SIGMA_UNIT}]", f"{main.case.title}, {main.discretization} law")
        top.legend(loc="lower right", fontsize=9)
        for run in runs:
            r = run.result
            shown = r.t <= t_end
            times = r.metrics.reaching_time
            for i in range(r.sigma.shape[1]):
                middle.plot(r.t[shown], r.sigma[shown, i], color=_color(run, i), **_style(run),
                            label=rf"$\sigma_{i + 1}$ {run.discretization}")  # fmt: skip
                if np.isfinite(times[i]):
                    middle.axvline(times[i], color=_color(run, i), ls=":", lw=1.1,
                                   label=rf"$t_{i + 1}$ = {times[i]:.3f} s ({run.discretization})")  # fmt: skip
                t, a = _positive(r.t, np.abs(r.sigma[:, i]))
                bottom.semilogy(
                    t, a, color=_color(run, i), **_style(run), label=rf"$|\sigma_{i + 1}|$ {run.discretization}"
                )
        middle.axhline(0.0, color="k", lw=0.6)
        _finish(middle, main, rf"$\sigma$ [{SIGMA_UNIT}]", f"reaching phase, {_laws_text(columns)}; dotted: $t_i$",
                (0.0, t_end))  # fmt: skip
        middle.legend(loc="lower right", fontsize=7, ncol=2)
        band = main.result.metrics.sliding_band
        if main.discretization == "explicit" and len(runs) > 1 and np.all(np.isfinite(band)):
            level = float(np.max(band))
            bottom.axhline(level, color="gray", ls="-.", lw=1.0, label=f"explicit sliding band {level:.2g}")
            bottom.axhline(ZERO_FRACTION * level, color="gray", ls=":", lw=1.0,
                           label=f"{ZERO_FRACTION:.0%} of it ('zero')")  # fmt: skip
        _finish(bottom, main, rf"$|\sigma_i|$ [{SIGMA_UNIT}]", f"$|\\sigma_i|$, log scale, {_laws_text(columns)}")
        bottom.legend(loc="lower left", fontsize=7, ncol=2)
        bottom.grid(True, which="both", alpha=GRID_ALPHA)
    return fig


def figure_inputs(columns: Sequence[Column]) -> Figure:
    """``fig:input``: the torques u of each law over the run, and 50 ms of both (bottom, chattering)."""
    first = columns[0][0]
    laws = max(len(runs) for runs in columns)
    fig, axes = _panels(f"Inputs u (joint torques), control at {_rate_text(first.control_rate)}", rows=laws + 1)
    for col, runs in enumerate(columns):
        res = runs[0].result
        t_mid = float(res.t[len(res.t) // 2])
        t_stop = min(float(res.t[-1]), t_mid + ZOOM)
        zoom = axes[laws, col]
        for row, run in enumerate(runs):
            r = run.result
            ax = axes[row, col]
            for i in range(r.tau.shape[1]):
                ax.plot(r.t, r.tau[:, i], color=_color(run, i), lw=0.6, label=f"$u_{i + 1}$ {run.discretization}")
                shown = (r.t >= t_mid) & (r.t <= t_stop)
                zoom.step(r.t[shown], r.tau[shown, i], where="post", color=_color(run, i), **_style(run),
                          label=f"$u_{i + 1}$ {run.discretization}")  # fmt: skip
            title = (
                f"{run.case.title}, {run.discretization} law"
                if row == 0
                else f"({run.case.panel}) {run.discretization} law"
            )
            _finish(ax, run, "torque $u$ [N m]", title)
            ax.legend(loc="upper right", fontsize=9)
        if len(runs) > 1:  # the same torque scale for both laws
            lims = [axes[row, col].get_ylim() for row in range(len(runs))]
            for row in range(len(runs)):
                axes[row, col].set_ylim(min(lo for lo, _ in lims), max(hi for _, hi in lims))
        _finish(zoom, runs[0], "torque $u$ [N m]",
                f"{1000 * (t_stop - t_mid):.0f} ms from t = {t_mid:.2f} s (zero-order hold); {_laws_text(columns)}",
                (t_mid, t_stop))  # fmt: skip
        zoom.margins(y=0.35)
        zoom.legend(loc="upper center", ncol=4, fontsize=8)
    return fig


def figure_hamiltonians(columns: Sequence[Column]) -> Figure:
    r"""``fig:Hamiltonian``: :math:`\tilde H_{smc}` of both laws on a linear (top) and a log scale (bottom)."""
    first = columns[0][0]
    fig, axes = _panels(
        r"Hamiltonians $\tilde H_{smc} = \|\tilde\eta\|^2/2 + U(\sigma)$, control at "
        + _rate_text(first.control_rate)
        + f"; {_laws_text(columns)}",
        rows=2,
    )
    law_color = {"explicit": "tab:blue", "implicit": "navy"}
    for col, runs in enumerate(columns):
        top, bottom = axes[0, col], axes[1, col]
        for run in runs:
            res = run.result
            m = res.metrics
            color = law_color.get(run.discretization, "k")
            top.plot(
                res.t, res.hamiltonian, color=color, **_style(run), label=rf"$\tilde H_{{smc}}$ {run.discretization}"
            )
            t, h = _positive(res.t, res.hamiltonian)
            bottom.semilogy(t, h, color=color, **_style(run), label=rf"$\tilde H_{{smc}}$ {run.discretization}")
            if np.isfinite(m.hamiltonian_first_increase_time):
                for ax in (top, bottom):
                    ax.axvline(m.hamiltonian_first_increase_time, color="tab:red" if run.discretization == "explicit"
                               else "darkred", ls=":", lw=1.0,
                               label=f"first sampled rise ({run.discretization}), t = "
                               f"{m.hamiltonian_first_increase_time:.3f} s")  # fmt: skip
            else:
                bottom.plot([], [], " ", label=f"{run.discretization}: no sampled rise")
        _finish(top, runs[0], r"$\tilde H_{smc}$ [J]")
        _finish(bottom, runs[0], r"$\tilde H_{smc}$ [J]", "log scale")
        top.set_ylim(bottom=0.0)
        top.legend(loc="upper right", fontsize=8)
        bottom.legend(loc="upper right", fontsize=8)
        bottom.grid(True, which="both", alpha=GRID_ALPHA)
    return fig


def figure_rate_dependence(runs: Sequence[PaperRun]) -> Figure:
    r"""Sliding band :math:`\|\sigma\|_\infty`, :math:`\tilde H_{smc}` and a torque zoom at each rate and law."""
    laws = list(dict.fromkeys(run.discretization for run in runs))
    style_text = "; explicit solid, implicit dashed" if len(laws) > 1 else ""
    fig, axes = new_figure(
        3, 2, (WIDTH, 10.0), f"Dependence on the control rate (zero-order hold; plant integrated 5x faster){style_text}"
    )
    rates = sorted({run.control_rate for run in runs})
    for col, panel in enumerate(("a", "b")):
        cases = [run for run in runs if run.case.panel == panel]
        if not cases:
            continue
        for run in sorted(cases, key=lambda r: (r.discretization, r.control_rate)):  # implicit drawn on top
            color = RATE_COLORS[rates.index(run.control_rate) % len(RATE_COLORS)]
            res = run.result
            label = f"{_rate_text(run.control_rate)} {run.discretization}"
            ls = LAW_STYLE.get(run.discretization, "-")
            # The implicit runs nearly coincide across rates: slower rates wider, drawn first.
            width = 2.8 - 1.4 * rates.index(run.control_rate) / max(len(rates) - 1, 1) if ls == "--" else 0.9
            norm = np.max(np.abs(res.sigma), axis=1)
            t, n = _positive(res.t, norm)
            axes[0, col].semilogy(t, n, color=color, ls=ls, lw=width, label=label)
            t, h = _positive(res.t, res.hamiltonian)
            axes[1, col].semilogy(t, h, color=color, ls=ls, lw=width, label=label)
            t_mid = 0.5 * res.t[-1]
            shown = (res.t >= t_mid) & (res.t <= t_mid + 0.02)
            axes[2, col].step(res.t[shown], res.tau[shown, 0], where="post", color=color, ls=ls, lw=width,
                              label=f"$u_1$, {label}")  # fmt: skip
        title = cases[0].case.title
        axes[0, col].set_title(title, fontsize=10)
        axes[0, col].set_ylabel(rf"$\|\sigma\|_\infty$ [{SIGMA_UNIT}]")
        axes[1, col].set_ylabel(r"$\tilde H_{smc}$ [J]")
        axes[2, col].set_ylabel("torque $u_1$ [N m]")
        for row in range(3):
            axes[row, col].set_xlabel("time $t$ [s]")
            axes[row, col].grid(True, which="both", alpha=GRID_ALPHA)
            axes[row, col].legend(loc="upper right", fontsize=8, ncol=2)
        axes[2, col].margins(y=0.35)
        axes[2, col].legend(loc="upper center", ncol=2, fontsize=8)
        axes[2, col].set_title("20 ms in the middle of the run", fontsize=9)
    return fig


def figure_implicit(runs: Sequence[PaperRun]) -> Figure:
    """Torque total variation per second (left, log) and reaching times (right) of both laws at each rate."""
    fig, axes = new_figure(1, 2, (WIDTH, 4.6), "Explicit (the paper's law as printed) against implicit reaching step")
    left, right = axes[0]
    rates = sorted({run.control_rate for run in runs})
    laws = list(dict.fromkeys(run.discretization for run in runs))
    groups = [(panel, rate) for panel in ("a", "b") for rate in rates]
    width = 0.8 / max(len(laws), 1)
    hatches = {"explicit": "", "implicit": "//"}
    face = {"explicit": "tab:blue", "implicit": "navy"}
    for j, law in enumerate(laws):
        values = []
        for panel, rate in groups:
            match = [r for r in runs if r.case.panel == panel and r.control_rate == rate and r.discretization == law]
            run = match[0] if match else None
            values.append(run.result.metrics.chattering_index_total if run is not None else np.nan)
        x = np.arange(len(groups)) + (j - (len(laws) - 1) / 2) * width
        bars = left.bar(x, values, width, color=face.get(law, "gray"), hatch=hatches.get(law, ""),
                        edgecolor="white", label=law)  # fmt: skip
        left.bar_label(bars, labels=[f"{v:.3g}" if np.isfinite(v) else "" for v in values], fontsize=7, padding=1)
    left.set_yscale("log")
    left.set_xticks(np.arange(len(groups)), [f"({panel}) {_rate_text(rate)}" for panel, rate in groups])
    left.set_ylabel("total variation of u per second [N m/s]")
    left.set_title("torque total variation per second (whole run, both joints)", fontsize=10)
    left.grid(True, axis="y", which="both", alpha=GRID_ALPHA)
    left.legend(loc="upper left", fontsize=9)
    markers = {"a": "o", "b": "s"}
    for panel in ("a", "b"):
        for law in laws:
            same = sorted((r for r in runs if r.case.panel == panel and r.discretization == law),
                          key=lambda r: r.control_rate)  # fmt: skip
            if not same:
                continue
            right.plot(
                [r.control_rate for r in same],
                [r.result.metrics.reaching_time_max for r in same],
                marker=markers[panel],
                ls=LAW_STYLE.get(law, "-"),
                color=face.get(law, "gray"),
                mfc="none" if law == "implicit" else face.get(law, "gray"),
                ms=8,
                label=f"({panel}) {law}",
            )
    right.set_xscale("log")
    right.set_xticks(rates, [_rate_text(r) for r in rates])
    right.set_xlabel("control rate")
    right.set_ylabel("reaching time of the last component [s]")
    right.set_title("reaching time against the control rate", fontsize=10)
    right.set_ylim(bottom=0.0)
    right.grid(True, which="both", alpha=GRID_ALPHA)
    right.legend(loc="lower right", fontsize=9, ncol=2)
    return fig


def _columns(runs: Sequence[PaperRun], rate: float) -> list[list[PaperRun]]:
    """Per panel the runs at ``rate``, explicit first."""
    order = {"explicit": 0, "implicit": 1}
    columns = []
    for panel in sorted({run.case.panel for run in runs}):
        col = [run for run in runs if run.control_rate == rate and run.case.panel == panel]
        if col:
            columns.append(sorted(col, key=lambda r: order.get(r.discretization, 2)))
    return columns


def write_figures(runs: Sequence[PaperRun], out_dir: Path, main_rate: float | None = None) -> dict[str, Path]:
    """Write all figures as PNG into ``out_dir``; the paper's four at ``main_rate`` (default: slowest).

    The comparison figure (key ``"implicit"``) is written when both laws were run.

    Returns:
        Figure key to path (keys of :data:`FIGURE_FILES`).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rate = min(run.control_rate for run in runs) if main_rate is None else float(main_rate)
    columns = _columns(runs, rate)
    makers = {
        "angles": figure_angles,
        "sliding_variables": figure_sliding_variables,
        "inputs": figure_inputs,
        "hamiltonians": figure_hamiltonians,
    }
    paths = {}
    for key, maker in makers.items():
        paths[key] = save_figure(maker(columns), out_dir / FIGURE_FILES[key])
    paths["rate_dependence"] = save_figure(figure_rate_dependence(runs), out_dir / FIGURE_FILES["rate_dependence"])
    if len({run.discretization for run in runs}) > 1:
        paths["implicit"] = save_figure(figure_implicit(runs), out_dir / FIGURE_FILES["implicit"])
    return paths
