"""Quickstart: the paper's 2-DoF arm (Section 6) and its PBSMC controller.

Implements Feedback_Org2Err + Feedback_v (erratum 2 form) with sigma = K q~ + eta~ and
U = 2 ||sigma||_2^1.3 (Ex_s-norm_powered_r). Run: python examples/quickstart.py
"""

from __future__ import annotations

from pbsmc_apps.studies.quickstart import run_quickstart


def main() -> str:
    report = run_quickstart()
    print(report)
    return report


if __name__ == "__main__":
    main()
