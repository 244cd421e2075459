r"""Surface modes: how fast each direction of the tracking error decays on the sliding surface.

On :math:`\sigma = K\tilde q + \tilde\eta = 0` the error obeys
:math:`\dot{\tilde q} = T\tilde\eta = -T(q) K \tilde q` (``Error_PH_Sys`` with ``Definition_sigma``),
so the eigenvalues of :math:`T(q)K` (1/s) are the rates of the surface modes and their
eigenvectors the joint directions they move. A wide spread means that some joints converge
far slower than others: a slow mode with a time constant of seconds leaves that joint behind
a moving reference or a disturbance while the others track. :func:`surface_modes` samples
the region and reports the slowest and the fastest mode, their time constants and the joint
each mostly moves, and says when the slow one is slow (:data:`SLOW_MODE_SPREAD`,
:data:`SLOW_TIME_CONSTANT`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbsmc_robot._json import finite_or_none
from pbsmc_robot.feasibility import evaluation as ev
from pbsmc_robot.feasibility.region import JointRegion
from pbsmc_robot.model import RobotModel

SLOW_MODE_SPREAD = 20.0
"""A slowest mode more than this factor below the fastest one is reported as slow."""

SLOW_TIME_CONSTANT = 0.5
"""A slowest mode with a time constant above this (s) is reported as slow."""

MODE_SAMPLES = 1024
"""Sobol states over which the modes are sampled."""


@dataclass(frozen=True)
class SurfaceModes:
    r"""The slowest and fastest surface modes (eigenvalues of :math:`T(q)K`) over a region.

    Attributes:
        slowest: Smallest real part of an eigenvalue of :math:`T(q)K` over the samples, 1/s.
        fastest: Largest, 1/s.
        slowest_time_constant: ``1 / slowest``, s (inf if ``slowest <= 0``).
        fastest_time_constant: ``1 / fastest``, s.
        slowest_joint: The joint the slowest mode mostly moves (largest eigenvector entry).
        fastest_joint: Likewise for the fastest mode.
        spread: ``fastest / slowest`` (inf if ``slowest <= 0``).
        slow: Whether the slowest mode is slow (:data:`SLOW_MODE_SPREAD`, :data:`SLOW_TIME_CONSTANT`).
        samples: Number of states sampled.
    """

    slowest: float
    fastest: float
    slowest_time_constant: float
    fastest_time_constant: float
    slowest_joint: str
    fastest_joint: str
    spread: float
    slow: bool
    samples: int

    @property
    def slow_reason(self) -> str:
        """One sentence on the slow mode ('' when none is slow)."""
        if not self.slow:
            return ""
        return (
            f"slow surface mode: {self.slowest:.3g} 1/s (time constant {self.slowest_time_constant:.3g} s), "
            f"mostly {self.slowest_joint}, {self.spread:.3g}x slower than the fastest ({self.fastest:.3g} 1/s, "
            f"mostly {self.fastest_joint}): that joint lags a moving reference or a disturbance"
        )

    def summary(self) -> str:
        """One line for people."""
        line = (
            f"surface modes (eigenvalues of T(q) K over {self.samples} states): slowest {self.slowest:.3g} 1/s "
            f"(time constant {self.slowest_time_constant:.3g} s, mostly {self.slowest_joint}), fastest "
            f"{self.fastest:.3g} 1/s ({self.fastest_time_constant:.3g} s, mostly {self.fastest_joint}), "
            f"spread {self.spread:.3g}x"
        )
        return line + (f"\nwarning: {self.slow_reason}" if self.slow else "")

    def as_dict(self) -> dict[str, float | str | bool | int | None]:
        """JSON-ready dictionary (inf as None)."""
        return {
            "slowest": finite_or_none(self.slowest),
            "fastest": finite_or_none(self.fastest),
            "slowest_time_constant": finite_or_none(self.slowest_time_constant),
            "fastest_time_constant": finite_or_none(self.fastest_time_constant),
            "slowest_joint": self.slowest_joint,
            "fastest_joint": self.fastest_joint,
            "spread": finite_or_none(self.spread),
            "slow": self.slow,
            "samples": self.samples,
        }


def surface_modes(
    robot: RobotModel, region: JointRegion, K: np.ndarray, factor: str, *, seed: int = 2, n_samples: int = MODE_SAMPLES
) -> SurfaceModes:
    r"""Sample the eigenvalues of :math:`T(q)K` over ``region`` (module docstring).

    Args:
        robot: The arm.
        region: Joint region (tangent box).
        K: Surface gain ``(nv, nv)``.
        factor: Momentum factor of T(q).
        seed: Seed of the Sobol scrambling.
        n_samples: States sampled (rounded up to a power of two).
    """
    K = np.asarray(K, dtype=float)
    U = ev.sobol_unit(region.dim, n_samples, seed)
    T = ev.factors(robot, ev.configurations(robot, region, region.tangent(region.from_unit(U))), factor)
    values, vectors = np.linalg.eig(T @ K)
    rates = values.real
    slow_idx = divmod(int(np.argmin(rates)), rates.shape[1])
    fast_idx = divmod(int(np.argmax(rates)), rates.shape[1])
    names = robot.joint_names

    def joint(index: tuple[int, int]) -> str:
        sample, mode = index
        return names[int(np.argmax(np.abs(vectors[sample][:, mode])))]

    slowest, fastest = float(rates[slow_idx]), float(rates[fast_idx])
    spread = fastest / slowest if slowest > 0 else float("inf")
    slow_tc = 1.0 / slowest if slowest > 0 else float("inf")
    return SurfaceModes(
        slowest=slowest,
        fastest=fastest,
        slowest_time_constant=slow_tc,
        fastest_time_constant=1.0 / fastest if fastest > 0 else float("inf"),
        slowest_joint=joint(slow_idx),
        fastest_joint=joint(fast_idx),
        spread=spread,
        slow=bool(spread > SLOW_MODE_SPREAD or slow_tc > SLOW_TIME_CONSTANT),
        samples=int(U.shape[0]),
    )
