"""The plots of a comparison campaign: RMSE and chattering bars, the trade-off and the horizon sweep."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pbsmc_apps.studies._figure import GRID_ALPHA, new_figure, save_figure
from pbsmc_apps.studies.campaign.runner import CampaignResult, RunRecord
from pbsmc_apps.studies.campaign.tables import _family, _ok, _one, _pbsmc, _same, smoothest
from pbsmc_apps.studies.campaign.tuning import SMC_FAMILY
from pbsmc_apps.studies.campaign.verdicts import ENCODER_SCENARIO_NAME, NOISE_SCENARIO_NAME, NOISE_TARGET_FACTOR
from pbsmc_robot.discretization import DEFAULT_DISTURBANCE_GAIN


def _plots(result: CampaignResult, tradeoff: CampaignResult | None, out: Path) -> list[Path]:
    paths = []
    controllers = list(dict.fromkeys(r.controller for r in result.records))
    scenarios = list(dict.fromkeys(r.scenario for r in result.records))
    table = {(r.controller, r.scenario): r for r in result.records}
    for metric, label, name in (
        ("rmse", "joint tracking RMSE [rad]", "rmse.png"),
        ("chattering", "chattering index: total variation of tau [N m/s]", "chattering.png"),
    ):
        fig, axes = new_figure(1, 1, (12, 5.6))
        ax = axes[0, 0]
        ax.set_yscale("log")
        width = 0.8 / max(1, len(controllers))
        for i, c in enumerate(controllers):
            values = [getattr(table[(c, s)], metric) if (c, s) in table else np.nan for s in scenarios]
            failed = [(c, s) in table and table[(c, s)].status != "ok" for s in scenarios]
            xs = np.arange(len(scenarios)) + (i - (len(controllers) - 1) / 2) * width
            ax.bar(xs, [v if v == v and v > 0 else np.nan for v in values], width, label=c,
                   color=f"C{i % 10}")  # fmt: skip
            for x, bad in zip(xs, failed, strict=True):
                if bad:  # a red x at the foot of the axes where the run did not finish
                    ax.text(x, 0.01, "x", ha="center", color="red", transform=ax.get_xaxis_transform())
        ax.set_xticks(np.arange(len(scenarios)), scenarios, rotation=20)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", which="both", alpha=GRID_ALPHA)
        fig.legend(loc="outside lower center", fontsize=8, ncol=min(4, len(controllers)))
        paths.append(save_figure(fig, out / name))
    if tradeoff is not None:
        paths.append(_tradeoff_plot(tradeoff, out))
    return paths


def _tradeoff_plot(tradeoff: CampaignResult, out: Path) -> Path:
    scen = list(dict.fromkeys(r.scenario for r in tradeoff.records))
    fig, axes = new_figure(1, len(scen), (6.5 * len(scen), 5.4))
    styles = {
        ("explicit", 1.0): ("o-", "tab:blue"), ("explicit", 2.0): ("o-", "tab:orange"),
        ("implicit", 1.0): ("^--", "tab:green"), ("implicit", 2.0): ("^--", "tab:red"),
    }  # fmt: skip
    handles: dict[str, Any] = {}
    for ax, s in zip(axes[0], scen, strict=True):
        runs = [r for r in _ok(tradeoff.records) if r.scenario == s]
        groups: dict[tuple[str, float], list[RunRecord]] = {}
        for r in _pbsmc(runs):
            groups.setdefault((r.discretization, r.s), []).append(r)
        for key, items in groups.items():
            items.sort(key=lambda r: r.r)
            style, color = styles.get(key, ("x-", "tab:gray"))
            name = f"PBSMC {key[0]} s={key[1]:g}, r = {items[0].r:g} (large open marker) ... {items[-1].r:g}"
            (line,) = ax.plot([r.rmse for r in items], [r.chattering for r in items], style, color=color, label=name)
            handles.setdefault(line.get_label(), line)
            # the lowest r of the curve as a large open marker (point labels overlap where the runs cluster)
            ax.plot([items[0].rmse], [items[0].chattering], style[0], color=color, markersize=11,
                    markerfacecolor="none", markeredgewidth=1.5)  # fmt: skip
        smc = sorted(_family(runs, SMC_FAMILY), key=lambda r: r.rmse)
        if smc:
            (line,) = ax.plot([r.rmse for r in smc], [r.chattering for r in smc], "s:", color="black",
                              label=_smc_sweep_name(smc))  # fmt: skip
            handles.setdefault(line.get_label(), line)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("joint tracking RMSE [rad]")
        ax.set_ylabel("chattering index [N m/s]")
        ax.set_title(f"robustness vs chattering: {s}")
        ax.grid(True, which="both", alpha=GRID_ALPHA)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=min(3, len(handles)),
               fontsize=9)  # fmt: skip
    return save_figure(fig, out / "tradeoff.png")


def _smc_sweep_name(smc: Sequence[RunRecord]) -> str:
    """Legend of the SMC curve: the range of its boundary layers (``params``), in units of omega."""
    scales = [float(r.params["boundary_layer_scale"]) for r in smc if "boundary_layer_scale" in r.params]
    if not scales:
        return "SMC, boundary layer"
    return f"SMC, boundary layer phi = {min(scales):g} ... {max(scales):g} omega"


def _horizon_plot(result: CampaignResult, horizon: CampaignResult, out: Path) -> Path:
    scen = list(dict.fromkeys(r.scenario for r in horizon.records))
    runs = _pbsmc(horizon.records, "implicit")
    gains = sorted({r.disturbance_gain for r in runs}, reverse=True)
    panels = [(name, "chattering", "chattering index [N m/s]") for name in (NOISE_SCENARIO_NAME, ENCODER_SCENARIO_NAME)]
    panels += [(s, "rmse", "joint tracking RMSE [rad]") for s in scen]
    panels = [p for p in panels if p[0] in scen]

    def drawn(panel: tuple[str, str, str]) -> bool:  # a panel of failed runs only has nothing to draw
        values = [getattr(r, panel[1]) for r in runs if r.scenario == panel[0]]
        return any(math.isfinite(x) and x > 0 for x in values)

    panels = [p for p in panels if drawn(p)]
    if not panels:
        panels = [(NOISE_SCENARIO_NAME, "chattering", "chattering index [N m/s]")]
    fig, axes = new_figure(1, len(panels), (5.6 * len(panels), 4.9))
    horizons = sorted({r.horizon_periods for r in runs})
    handles: dict[str, Any] = {}
    for ax, (s, metric, ylabel) in zip(axes[0], panels, strict=True):
        for i, a in enumerate(gains):
            items = sorted((r for r in runs if r.scenario == s and _same(r.disturbance_gain, a)),
                           key=lambda r: r.horizon_periods)  # fmt: skip
            default = " (default)" if _same(a, DEFAULT_DISTURBANCE_GAIN) else (" (estimate off)" if a == 0 else "")
            (line,) = ax.plot([r.horizon_periods for r in items], [getattr(r, metric) for r in items], "o-",
                              color=f"C{i}", label=f"implicit r=1, alpha={a:g}{default}")  # fmt: skip
            handles.setdefault(line.get_label(), line)
        refs = [("explicit r=1", _one(result.records, "explicit", 1.0, s), "tab:gray", "--")]
        calm = smoothest(result.records, s)
        if calm is not None:
            refs.append(("the scenario's smoothest controller", calm, "black", ":"))
        for name, rec, color, dash in refs:
            if rec is not None:
                line = ax.axhline(getattr(rec, metric), color=color, linestyle=dash, label=name)
                handles.setdefault(name, line)
        if metric == "chattering" and calm is not None:
            line = ax.axhline(NOISE_TARGET_FACTOR * calm.chattering, color="tab:purple", linestyle="-.",
                              label=f"{NOISE_TARGET_FACTOR:g}x the smoothest")  # fmt: skip
            handles.setdefault(line.get_label(), line)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(horizons, [f"{x:g}" for x in horizons])
        ax.set_xlabel("horizon h' / h")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{'torque variation' if metric == 'chattering' else 'RMSE'}: {s}")
        ax.grid(True, which="both", alpha=GRID_ALPHA)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncol=3, fontsize=9)
    return save_figure(fig, out / "horizon.png")
