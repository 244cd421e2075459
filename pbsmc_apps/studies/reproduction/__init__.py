"""The paper's numerical example (Section 6), reproduced: runs, figures, metrics, report.

:func:`reproduce_paper` is what ``pbsmc reproduce-paper`` and
``examples/paper_planar_arm.py`` call. It simulates both potentials of Section 6 at each
control rate, with the paper's law sampled as printed (``discretization="explicit"``) and
with the implicit reaching step (``discretization="implicit"``)
(:mod:`~pbsmc_apps.studies.reproduction.section6`), writes the paper's four figures with both laws
side by side, a rate figure and a figure of the two laws' chattering and reaching times
(:mod:`~pbsmc_apps.studies.reproduction.figures`), ``metrics.json``, and ``report.md`` whose
verdicts are computed from the metrics (:mod:`~pbsmc_apps.studies.reproduction.verdicts`: a
:class:`Status` and the numbers behind it, no prose) and written out by
:mod:`~pbsmc_apps.studies.reproduction.report`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from pbsmc_apps.studies.report_outline import report_outline
from pbsmc_apps.studies.reproduction.report import FIGURE_FILES, render_report, verdict_record
from pbsmc_apps.studies.reproduction.section6 import (
    DEFAULT_RATES,
    DISCRETIZATIONS,
    PAPER_CASES,
    PAPER_REACHING_TIME,
    PaperCase,
    PaperRun,
    reaching_time_bound,
    run_records,
    run_section6,
)
from pbsmc_apps.studies.reproduction.verdicts import Check, RunRecord, Status, Verdict, all_verdicts

DEFAULT_OUT = Path("out") / "reproduce-paper"
"""Folder written when no output folder is given (relative to the working directory)."""

DEFAULT_DURATION = 10.0
"""Simulated time of the default reproduction, s (the circle's period is 2 pi s)."""

_LAW_TEXT = {
    "explicit": "explicit (the paper's law sampled as printed: grad U(sigma_k) held over the period)",
    "implicit": "implicit (grad U(sigma_k) replaced by the g of the backward-Euler (proximal) step "
    "x = w - h' Lambda~ g, g in dU(x), w = sigma_k + h' dhat_k)",
}


@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce_paper` wrote and computed.

    Attributes:
        out_dir: The output folder.
        runs: The simulations, ordered by (rate, discretization, panel).
        records: Their JSON records (``metrics.json`` ``runs``).
        verdicts: The paper's claims' verdicts, then the implicit law's (``metrics.json`` has
            them with their evidence, :func:`~pbsmc_apps.studies.reproduction.report.verdict_record`).
        files: Written files by key (figure keys, ``"metrics"``, ``"report"``).
    """

    out_dir: Path
    runs: tuple[PaperRun, ...]
    records: tuple[dict, ...]
    verdicts: tuple[Verdict, ...]
    files: dict[str, Path]


def reproduce_paper(
    out_dir: str | Path | None = None,
    duration: float = DEFAULT_DURATION,
    control_rates: tuple[float, ...] = DEFAULT_RATES,
    plant_oversampling: int = 5,
    discretizations: tuple[str, ...] = DISCRETIZATIONS,
    progress: Callable[[str], None] | None = None,
) -> Reproduction:
    """Run Section 6 and write figures, ``metrics.json`` and ``report.md`` into ``out_dir``.

    Args:
        out_dir: Output folder (created); default :data:`DEFAULT_OUT`.
        duration: Simulated time of each run, s.
        control_rates: Controller rates, Hz; the paper's four figures use the slowest.
        plant_oversampling: Plant steps per control period.
        discretizations: Laws to run, among ``("explicit", "implicit")``; the paper's
            claims are checked on the explicit runs, the implicit ones against them.
        progress: Called with one line as each phase starts: each run
            (:func:`~pbsmc_apps.studies.reproduction.section6.run_section6`), the figures, the
            metrics and report. None: silent.

    Returns:
        The :class:`Reproduction`.
    """
    from pbsmc_robot import __version__

    out = Path(DEFAULT_OUT if out_dir is None else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress if progress is not None else (lambda line: None)
    runs = tuple(run_section6(duration, tuple(control_rates), plant_oversampling, tuple(discretizations), progress))
    records = tuple(run_records(runs))
    verdict_list = tuple(all_verdicts(records, PAPER_REACHING_TIME))
    from pbsmc_apps.studies.reproduction.figures import write_figures  # matplotlib, only when figures are drawn

    say(f"drawing the figures into {out} ...")
    files = dict(write_figures(runs, out))
    main_rate = min(run.control_rate for run in runs)
    setup = {
        "arm": "two-link horizontal arm of Table 1, `urdf/planar_2dof.urdf` (l = 1 m, m = 1 kg, J = 1/12 kg m^2, "
        "nu = 1/2 N m s/rad)",
        "target": "x_d = 1 + 0.5 cos t, y_d = 0.5 sin t through the paper's inverse kinematics",
        "controller": "Feedback_Org2Err + Feedback_v, sigma = K q~ + eta~, K = [[2, 0], [2, 2]], Cholesky factor T(q)",
        "potentials": "; ".join(f"({c.panel}) {c.text} ({c.label})" for c in PAPER_CASES),
        "initial state": "q(0) = p(0) = 0",
        "duration": f"{duration:g} s",
        "control rates": ", ".join(f"{r:g} Hz" for r in sorted({run.control_rate for run in runs}))
        + f" (zero-order hold); the four paper figures at {main_rate:g} Hz",
        "laws": "; ".join(_LAW_TEXT[d] for d in dict.fromkeys(run.discretization for run in runs)),
    }
    implicit = [run for run in runs if run.discretization == "implicit"]
    if implicit:
        same_horizon = all(run.horizon is not None and math.isclose(run.horizon, 1.0 / run.control_rate)
                           for run in implicit)  # fmt: skip
        horizons = "h' = h" if same_horizon else ", ".join(f"{run.horizon:g} s" for run in implicit)
        gains = sorted({f"{run.disturbance_gain:g}" for run in implicit if run.disturbance_gain is not None})
        setup["implicit law"] = (
            "period h = 1/control rate ("
            + ", ".join(f"{1.0 / rate:g} s" for rate in sorted({run.control_rate for run in implicit}))
            + "), horizon "
            f"{horizons}, disturbance gain alpha = {', '.join(gains)} (the controller's defaults); the step is "
            "derived in docs/math.md, 'Sampled-time implementation: the implicit reaching step'"
        )
    setup.update(
        {
            "plant": f"semi-implicit Euler (damping implicit) at {plant_oversampling} x the control rate, pin.aba",
            "lambda_min of Lambda~ along the runs": f"{min(run.lambda_min for run in runs):.4f} (from "
            "def:Lambda_tilde; erratum 1 of docs/math.md)",
            "versions": f"pbsmc_robot {__version__}, pinocchio {pin.__version__}, numpy {np.__version__}",
        }
    )
    say("writing metrics.json and report.md ...")
    metrics_path = out / "metrics.json"
    report_text = render_report(records, verdict_list, setup)
    payload = {
        "paper": "Sakata, Fujimoto, Maruta, Passivity-based sliding mode control for mechanical "
        "port-Hamiltonian systems, Section 6",
        "setup": setup,
        "runs": list(records),
        "verdicts": [verdict_record(v) for v in verdict_list],
        "report": report_outline(report_text),
    }
    metrics_path.write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")
    files["metrics"] = metrics_path
    report_path = out / "report.md"
    report_path.write_text(report_text)
    files["report"] = report_path
    return Reproduction(out, runs, records, verdict_list, files)


__all__ = [
    "DEFAULT_DURATION",
    "DEFAULT_OUT",
    "DEFAULT_RATES",
    "DISCRETIZATIONS",
    "FIGURE_FILES",
    "PAPER_CASES",
    "PaperCase",
    "PaperRun",
    "Check",
    "Reproduction",
    "RunRecord",
    "Status",
    "Verdict",
    "all_verdicts",
    "reaching_time_bound",
    "render_report",
    "reproduce_paper",
    "run_records",
    "run_section6",
]
