r"""The result of a feasibility check: :class:`FeasibilityResult`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.feasibility.region import JointRegion
from pbsmc_robot.model import RobotModel
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface


@dataclass(frozen=True)
class FeasibilityResult:
    r"""Is :math:`\tilde\Lambda \succ \varepsilon I` (``asm_positive_Lambda_Tracking``) over the region?

    Attributes:
        feasible: True if every evaluated state has :math:`\lambda_{\min}(\tilde\Lambda) > 0`.
            A sampled verdict unless :attr:`status` is ``"certified"``.
        margin: :math:`\varepsilon`, the smallest eigenvalue of :math:`\tilde\Lambda` found, 1/s.
        worst_q: Configuration where it occurs, shape ``(nq,)`` (Pinocchio's q).
        worst_angles: The same in tangent coordinates around the neutral configuration,
            shape ``(nv,)``, rad or m (joint angles; continuous joints as angles).
        worst_q_err: :math:`\tilde q` there, shape ``(nv,)`` (nonlinear surfaces; None otherwise).
        worst_eta_err: :math:`\tilde\eta` there, shape ``(nv,)`` (nonlinear surfaces; None otherwise).
        lower_bound: Certified lower bound of :math:`\lambda_{\min}` over the region, 1/s
            (``-inf`` unless certified).
        status: ``"certified"``, ``"incomplete: budget"``, ``"not attempted: <why>"`` or
            ``"refuted"``.
        status_detail: How the bound was obtained, or why not.
        n_evaluated: Number of states at which :math:`\tilde\Lambda` was evaluated.
        time_s: Wall time of the check, s.
        factor: The momentum factor, ``"cholesky"`` or ``"symmetric"``.
        method: How the margin was found (samples, local minimisation, branch and bound).
        largest_eigenvalue: Largest eigenvalue of :math:`\tilde\Lambda` found, 1/s.
        gain_rate: Largest spectral radius of :math:`\Phi_\eta^{-1}\Phi_q T` (K T) found, 1/s.
        region: The region checked (joint box, joints not sampled and why).
        surface: The surface checked.
        robot: The arm.
    """

    feasible: bool
    margin: float
    worst_q: np.ndarray
    worst_angles: np.ndarray
    worst_q_err: np.ndarray | None
    worst_eta_err: np.ndarray | None
    lower_bound: float
    status: str
    status_detail: str
    n_evaluated: int
    time_s: float
    factor: str
    method: str
    largest_eigenvalue: float
    gain_rate: float
    region: JointRegion = field(repr=False)
    surface: SlidingSurface = field(repr=False)
    robot: RobotModel = field(repr=False)

    @property
    def certified(self) -> bool:
        """True if :attr:`lower_bound` is proven over the whole region."""
        return self.status == "certified"

    @property
    def fastest_mode(self) -> float:
        r"""About the law's fastest rate: max of :attr:`largest_eigenvalue` and :attr:`gain_rate`, 1/s."""
        return max(self.largest_eigenvalue, self.gain_rate)

    def verify(self) -> float:
        r"""Recompute :math:`\lambda_{\min}(\tilde\Lambda)` at the worst state, without the optimizer.

        Uses :meth:`RobotModel.momentum_factor` at :attr:`worst_q` and the surface's
        Jacobians at :attr:`worst_q_err`, :attr:`worst_eta_err`; it should equal
        :attr:`margin` to rounding, and be non-positive when :attr:`feasible` is False.
        """
        T = self.robot.momentum_factor(self.worst_q, self.factor)
        if isinstance(self.surface, LinearSurface):
            phi_q, phi_eta = self.surface.K, np.eye(self.robot.nv)
        elif self.worst_q_err is not None and self.worst_eta_err is not None:
            _, phi_q, phi_eta = self.surface.evaluate(self.worst_q_err, self.worst_eta_err)
        else:
            raise ParameterError("a nonlinear surface's result needs worst_q_err and worst_eta_err")
        A = phi_q @ T @ phi_eta.T
        return float(np.linalg.eigvalsh(A + A.T)[0])

    def summary(self) -> str:
        """A few lines for people: verdict, margin, worst pose, certificate."""
        verdict = "FEASIBLE" if self.feasible else "INFEASIBLE"
        names = self.region.joint_names
        pose = ", ".join(f"{name}={angle:+.4f}" for name, angle in zip(names, self.worst_angles, strict=True))
        lines = [
            f"verdict: {verdict} ({self.factor} factor, {self.robot.name}, nv = {self.robot.nv})",
            f"margin eps = {self.margin:.6g} 1/s (smallest eigenvalue of Lambda~ found, {self.n_evaluated} states, "
            f"{self.time_s:.2f} s)",
            f"worst pose (rad/m): {pose}",
        ]
        if self.worst_q_err is not None:
            q_err = np.round(self.worst_q_err, 4).tolist()
            eta_err = np.round(self.worst_eta_err, 4).tolist()  # type: ignore[arg-type]
            lines.append(f"worst q~ = {q_err}, eta~ = {eta_err}")
        bound = f"{self.lower_bound:.6g}" if math.isfinite(self.lower_bound) else "none"
        lines.append(f"certificate: {self.status}; lower bound {bound}")
        if not self.status.endswith(self.status_detail):
            lines.append(f"  {self.status_detail}")
        lines += [
            f"fastest mode ~ {self.fastest_mode:.4g} 1/s (lambda_max(Lambda~) {self.largest_eigenvalue:.4g}, "
            f"spectral radius of K T {self.gain_rate:.4g})",
            f"method: {self.method}",
        ]
        region = self.region.describe()
        if region:
            lines += [f"region: {line}" for line in region.splitlines()]
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (arrays as lists, infinities as None)."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "robot": self.robot.name,
            "joint_names": list(self.region.joint_names),
            "factor": self.factor,
            "surface": repr(self.surface),
            "gains": self.surface.K.tolist() if isinstance(self.surface, LinearSurface) else None,
            "feasible": bool(self.feasible),
            "margin": num(self.margin),
            "worst_q": self.worst_q.tolist(),
            "worst_angles": self.worst_angles.tolist(),
            "worst_q_err": None if self.worst_q_err is None else self.worst_q_err.tolist(),
            "worst_eta_err": None if self.worst_eta_err is None else self.worst_eta_err.tolist(),
            "lower_bound": num(self.lower_bound),
            "status": self.status,
            "status_detail": self.status_detail,
            "n_evaluated": int(self.n_evaluated),
            "time_s": float(self.time_s),
            "method": self.method,
            "largest_eigenvalue": num(self.largest_eigenvalue),
            "gain_rate": num(self.gain_rate),
            "region": {
                "lower": self.region.lower.tolist(),
                "upper": self.region.upper.tolist(),
                "sampled": [self.region.joint_names[j] for j in self.region.sampled],
                "not_sampled": [
                    {"joint": j.name, "structural": j.structural, "reason": j.reason} for j in self.region.inactive
                ],
                "folded": [self.region.joint_names[j] for j in self.region.folded],
            },
        }
