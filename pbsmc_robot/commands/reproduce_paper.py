"""``pbsmc reproduce-paper``: Section 6 of the paper, figures, metrics and a report."""

from __future__ import annotations

import argparse

NAME = "reproduce-paper"
HELP = (
    "simulate the paper's Section 6 (planar arm, both potentials, two control rates, the paper's explicit law and "
    "the implicit one); write figures, metrics, report"
)
LAWS = ("explicit", "implicit")


def _rates(text: str) -> tuple[float, ...]:
    try:
        rates = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"rates must be comma-separated numbers in Hz, got {text!r}") from exc
    if not rates or any(not r > 0 for r in rates):
        raise argparse.ArgumentTypeError(f"rates must be positive, got {text!r}")
    return rates


def _laws(text: str) -> tuple[str, ...]:
    laws = tuple(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))
    if not laws or any(law not in LAWS for law in laws):
        raise argparse.ArgumentTypeError(f"laws must be comma-separated among {', '.join(LAWS)}, got {text!r}")
    return laws


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options: output folder, duration, control rates, plant oversampling, laws."""
    parser.add_argument("--out", default=None, help="output folder (default out/reproduce-paper)")
    parser.add_argument("--duration", type=_positive, default=10.0, help="simulated time of each run, s (default 10)")
    parser.add_argument(
        "--rates",
        type=_rates,
        default=(1000.0, 10000.0),
        help="control rates in Hz, comma-separated; the four figures use the slowest (default 1000,10000)",
    )
    parser.add_argument("--plant-oversampling", type=int, default=5, help="plant steps per control period (default 5)")
    parser.add_argument(
        "--laws",
        type=_laws,
        default=LAWS,
        help="discretizations of the law, comma-separated: explicit (the paper's, as printed) and implicit "
        "(the implicit reaching step, period 1/rate); default explicit,implicit",
    )


def run(args: argparse.Namespace) -> int:
    """Run the reproduction and print the verdicts and the written files."""
    from pbsmc_robot.reproduction import DEFAULT_OUT, reproduce_paper

    if args.plant_oversampling < 1:
        print("error: --plant-oversampling must be >= 1")
        return 2
    result = reproduce_paper(
        DEFAULT_OUT if args.out is None else args.out,
        args.duration,
        args.rates,
        args.plant_oversampling,
        args.laws,
    )
    for verdict in result.verdicts:
        print(f"{verdict.status:>17}: {verdict.claim}")
    for key, path in result.files.items():
        print(f"wrote {path}  ({key})")
    return 0
