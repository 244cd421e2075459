"""The paper's numerical example (Section 6), reproduced figure by figure.

Planar 2-DoF arm of Table 1 (urdf/planar_2dof.urdf) tracking the circle
x_d = 1 + 0.5 cos t, y_d = 0.5 sin t through the paper's inverse kinematics, with
Feedback_Org2Err + Feedback_v, sigma = K q~ + eta~, K = [[2, 0], [2, 2]], q(0) = p(0) = 0,
and the potentials Ex_s-norm_powered_r (U = 2||sigma||_2^1.3) and Ex_1-norm_powered_1
(U = 2||sigma||_1), at two control rates, each with the paper's law sampled as printed
(explicit) and with the implicit reaching step (implicit, period = 1/control rate). Writes
the four figures (fig:angle, fig:sliding_variable, fig:input, fig:Hamiltonian) with both
laws side by side, a rate figure, an explicit-against-implicit figure, metrics.json and
report.md.

Run: python examples/paper_planar_arm.py [OUT_DIR]   (same as `pbsmc reproduce-paper`)
"""

from __future__ import annotations

import sys
from pathlib import Path

from pbsmc_apps.studies.reproduction import DEFAULT_OUT, Reproduction, reproduce_paper


def main(
    out_dir: str | Path = DEFAULT_OUT,
    duration: float = 10.0,
    control_rates: tuple[float, ...] = (1000.0, 10000.0),
    discretizations: tuple[str, ...] = ("explicit", "implicit"),
) -> Reproduction:
    result = reproduce_paper(out_dir, duration, control_rates, discretizations=discretizations)
    for verdict in result.verdicts:
        print(f"{verdict.status:>17}: {verdict.claim}")
    print(f"report: {result.files['report']}")
    return result


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else DEFAULT_OUT)
