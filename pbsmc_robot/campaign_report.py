"""Tables, plots and the written verdicts of a comparison campaign (:mod:`pbsmc_robot.campaign`).

Every sentence of the report is computed from the records: which controller tracks best
per scenario, where computed torque wins, and where PBSMC with r > 1 beats the
boundary-layer SMC on chattering at equal tracking error (interpolating the SMC's
error-chattering curve, swept over its boundary layer, at PBSMC's error).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from pbsmc_robot.campaign import CampaignResult, RunRecord


def _ok(records: Sequence[RunRecord]) -> list[RunRecord]:
    return [r for r in records if r.status == "ok" and math.isfinite(r.rmse)]


def best_per_scenario(result: CampaignResult) -> dict[str, RunRecord]:
    """The lowest-RMSE successful run of each scenario."""
    best: dict[str, RunRecord] = {}
    for r in _ok(result.records):
        if r.scenario not in best or r.rmse < best[r.scenario].rmse:
            best[r.scenario] = r
    return best


def chattering_at_equal_error(tradeoff: CampaignResult, scenario: str) -> list[dict]:
    """For each PBSMC point with r > 1: the SMC's chattering at the same RMSE (log-log interpolation).

    Returns dicts with ``controller``, ``rmse``, ``chattering``, ``smc_chattering`` (nan when
    the PBSMC error is outside the range the SMC sweep covers) and ``ratio``.
    """
    runs = [r for r in _ok(tradeoff.records) if r.scenario == scenario]
    smc = sorted((r for r in runs if r.controller.startswith("SMC")), key=lambda r: r.rmse)
    out: list[dict] = []
    if len(smc) < 2:
        return out
    log_e = np.log([r.rmse for r in smc])
    log_c = np.log([max(r.chattering, 1e-300) for r in smc])
    for r in runs:
        if not r.controller.startswith("PBSMC") or _r_of(r.controller) <= 1.0:
            continue
        x = math.log(r.rmse)
        if log_e[0] <= x <= log_e[-1]:
            smc_chat = float(np.exp(np.interp(x, log_e, log_c)))
        else:
            smc_chat = float("nan")
        out.append(
            {"controller": r.controller, "rmse": r.rmse, "chattering": r.chattering, "smc_chattering": smc_chat,
             "ratio": r.chattering / smc_chat if smc_chat == smc_chat else float("nan")}
        )  # fmt: skip
    return out


def _r_of(label: str) -> float:
    for part in label.split():
        if part.startswith("r="):
            return float(part[2:])
    return float("nan")


def write_report(
    result: CampaignResult, out: Path, tradeoff: CampaignResult | None = None, robot_label: str = ""
) -> list[Path]:
    """Write ``table.md``, ``table.csv``, ``records.json``, the plots and ``report.md`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    (out / "table.md").write_text(result.table_markdown() + "\n")
    (out / "table.csv").write_text(result.table_csv())
    records = {"campaign": [asdict(r) for r in result.records]}
    if tradeoff is not None:
        records["tradeoff"] = [asdict(r) for r in tradeoff.records]
    (out / "records.json").write_text(json.dumps(records, indent=1, default=_json_default))
    written += [out / "table.md", out / "table.csv", out / "records.json"]
    written += _plots(result, tradeoff, out)
    (out / "report.md").write_text(_report_text(result, tradeoff, robot_label))
    written.append(out / "report.md")
    return written


def _json_default(x: object) -> object:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return str(x)


def _plots(result: CampaignResult, tradeoff: CampaignResult | None, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    controllers = list(dict.fromkeys(r.controller for r in result.records))
    scenarios = list(dict.fromkeys(r.scenario for r in result.records))
    table = {(r.controller, r.scenario): r for r in result.records}
    for metric, label, name in (
        ("rmse", "joint tracking RMSE [rad]", "rmse.png"),
        ("chattering", "chattering index: total variation of tau [N m/s]", "chattering.png"),
    ):
        fig, ax = plt.subplots(figsize=(12, 5.2))
        width = 0.8 / max(1, len(controllers))
        for i, c in enumerate(controllers):
            values = [getattr(table[(c, s)], metric) if (c, s) in table else np.nan for s in scenarios]
            failed = [(c, s) in table and table[(c, s)].status != "ok" for s in scenarios]
            xs = np.arange(len(scenarios)) + (i - (len(controllers) - 1) / 2) * width
            ax.bar(xs, [v if v == v and v > 0 else np.nan for v in values], width, label=c)
            for x, bad in zip(xs, failed, strict=True):
                if bad:
                    ax.text(x, ax.get_ylim()[0] if ax.get_yscale() == "log" else 0, "x", ha="center", color="red")
        ax.set_yscale("log")
        ax.set_xticks(np.arange(len(scenarios)), scenarios, rotation=20)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", which="both", alpha=0.3)
        ax.legend(fontsize=8, ncol=len(controllers), loc="upper center", bbox_to_anchor=(0.5, -0.2))
        fig.tight_layout()
        fig.savefig(out / name, dpi=120)
        plt.close(fig)
        paths.append(out / name)
    if tradeoff is not None:
        scen = list(dict.fromkeys(r.scenario for r in tradeoff.records))
        fig, axes = plt.subplots(1, len(scen), figsize=(5.5 * len(scen), 4.5), squeeze=False)
        for ax, s in zip(axes[0], scen, strict=True):
            runs = [r for r in _ok(tradeoff.records) if r.scenario == s]
            for prefix, style in (("PBSMC", "o-"), ("SMC", "s--")):
                groups: dict[str, list[RunRecord]] = {}
                for r in runs:
                    if r.controller.startswith(prefix + " "):
                        key = prefix + (" s=" + r.controller.split("s=")[1] if prefix == "PBSMC" else " (phi sweep)")
                        groups.setdefault(key, []).append(r)
                for key, items in groups.items():
                    items.sort(key=lambda r: _r_of(r.controller) if prefix == "PBSMC" else r.rmse)
                    ax.plot([r.rmse for r in items], [r.chattering for r in items], style, label=key)
                    if prefix == "PBSMC":
                        for r in items:
                            ax.annotate(f"r={_r_of(r.controller):g}", (r.rmse, r.chattering), fontsize=7,
                                        textcoords="offset points", xytext=(4, 4))  # fmt: skip
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("joint tracking RMSE [rad]")
            ax.set_ylabel("chattering index [N m/s]")
            ax.set_title(f"robustness vs chattering: {s}")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "tradeoff.png", dpi=120)
        plt.close(fig)
        paths.append(out / "tradeoff.png")
    return paths


def _report_text(result: CampaignResult, tradeoff: CampaignResult | None, robot_label: str) -> str:
    setup = result.setup
    lines = [
        f"# PBSMC against the usual controllers{': ' + robot_label if robot_label else ''}",
        "",
        f"Arm `{setup.robot.name}`, joint sinusoids, {setup.duration:g} s per run, nominal bandwidth "
        f"omega = {setup.bandwidth:g} rad/s for every controller (gains in `pbsmc_robot/campaign.py`), "
        f"PBSMC factor `{setup.factor}`. Metrics after half the run; chattering = total variation "
        "of the torque per second (docs/simulation.md).",
        "",
        "![tracking RMSE](rmse.png)",
        "",
        "![chattering](chattering.png)",
        "",
        "## Table",
        "",
        result.table_markdown(),
        "",
        "## What the numbers say",
        "",
    ]
    failed = [r for r in result.records if r.status != "ok"]
    if failed:
        lines.append("Runs that did not finish normally (kept in the table): " + ", ".join(
            f"{r.controller} / {r.scenario} ({r.status})" for r in failed) + ".")  # fmt: skip
    else:
        lines.append("Every run finished (status ok).")
    lines.append("")
    best = best_per_scenario(result)
    ct_wins = [s for s, r in best.items() if r.controller == "computed torque"]
    smooth_wins, torque_wins = [], []
    for s, r in best.items():
        runs = [x for x in _ok(result.records) if x.scenario == s]
        calm = min(runs, key=lambda x: x.chattering)
        light = min(runs, key=lambda x: x.torque_rms)
        if calm.controller == "computed torque":
            smooth_wins.append(s)
        if light.controller == "computed torque":
            torque_wins.append(s)
        lines.append(
            f"- **{s}**: lowest tracking RMSE {r.rmse:.3g} rad by {r.controller}; smoothest torque "
            f"{calm.chattering:.3g} N m/s by {calm.controller} (its RMSE {calm.rmse:.3g} rad); lowest RMS "
            f"torque {light.torque_rms:.3g} N m by {light.controller}."
        )
    lines.append("")
    lines.append(
        "Computed torque has the lowest tracking error in: " + (", ".join(ct_wins) if ct_wins else "no scenario")
        + "; the smoothest torque in: " + (", ".join(smooth_wins) if smooth_wins else "no scenario")
        + "; the lowest RMS torque in: " + (", ".join(torque_wins) if torque_wins else "no scenario") + "."
    )  # fmt: skip
    smooth = {r.scenario: r for r in _ok(result.records) if r.controller == "computed torque"}
    pb = {r.scenario: r for r in _ok(result.records) if r.controller.startswith("PBSMC r=1.3")}
    chat_loss = [s for s in pb if s in smooth and pb[s].chattering > 10 * smooth[s].chattering]
    if chat_loss:
        lines.append(
            "PBSMC loses on chattering against computed torque (more than 10x the torque variation) in: "
            + ", ".join(chat_loss) + "."
        )  # fmt: skip
    lines.append("")
    if tradeoff is not None:
        lines += ["## Robustness against chattering", "", "![trade-off](tradeoff.png)", ""]
        for s in dict.fromkeys(r.scenario for r in tradeoff.records):
            rows = chattering_at_equal_error(tradeoff, s)
            comparable = [row for row in rows if row["ratio"] == row["ratio"]]
            wins = [row for row in comparable if row["ratio"] < 1.0]
            lines.append(f"**{s}**: {len(comparable)} of {len(rows)} PBSMC runs with r > 1 fall inside the "
                         "error range of the SMC sweep.")  # fmt: skip
            for row in comparable:
                verdict = "less" if row["ratio"] < 1 else "more"
                lines.append(
                    f"- {row['controller']}: RMSE {row['rmse']:.3g} rad, chattering {row['chattering']:.3g} N m/s "
                    f"against {row['smc_chattering']:.3g} for the SMC at the same error: {verdict} "
                    f"({row['ratio']:.3g}x)."
                )
            if comparable:
                lines.append(
                    f"PBSMC with r > 1 beats the boundary-layer SMC on chattering at equal error in {len(wins)} "
                    f"of {len(comparable)} comparable points here."
                )
            lines.append("")
    return "\n".join(lines) + "\n"
