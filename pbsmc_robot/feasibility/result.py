r"""The result of a feasibility check: :class:`FeasibilityResult`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pbsmc_robot._json import finite_or_none
from pbsmc_robot.exceptions import ParameterError
from pbsmc_robot.feasibility.budget import CheckBudget
from pbsmc_robot.feasibility.certificate import Certificate, CertificateStatus, SkipReason, StopReason
from pbsmc_robot.feasibility.region import JointRegion
from pbsmc_robot.model import RobotModel
from pbsmc_robot.surfaces import LinearSurface, SlidingSurface
from pbsmc_robot.transform import MomentumTransform


@dataclass(frozen=True)
class FeasibilityResult:
    r"""Is :math:`\tilde\Lambda \succ \varepsilon I` (``asm_positive_Lambda_Tracking``) over the region?

    Attributes:
        feasible: True if every evaluated state has :math:`\lambda_{\min}(\tilde\Lambda) > 0`.
            A sampled verdict unless :attr:`status` is :attr:`~CertificateStatus.CERTIFIED`.
        margin: :math:`\varepsilon`, the smallest eigenvalue of :math:`\tilde\Lambda` found, 1/s.
        worst_q: Configuration where it occurs, shape ``(nq,)`` (Pinocchio's q).
        worst_angles: The same in tangent coordinates around the neutral configuration,
            shape ``(nv,)``, rad or m (joint angles; continuous joints as angles).
        worst_q_err: :math:`\tilde q` there, shape ``(nv,)`` (nonlinear surfaces; None otherwise).
        worst_eta_err: :math:`\tilde\eta` there, shape ``(nv,)`` (nonlinear surfaces; None otherwise).
        certificate: The certification attempt: its :class:`CertificateStatus`, bound, detail,
            boxes and why it stopped (:attr:`status`, :attr:`lower_bound`, :attr:`status_detail`
            read it).
        n_evaluated: Number of states at which :math:`\tilde\Lambda` was evaluated.
        time_s: Wall time of the check, s.
        factor: The momentum factor, ``"cholesky"`` or ``"symmetric"``.
        method: How the margin was found (samples, local minimisation, branch and bound).
        largest_eigenvalue: Largest eigenvalue of :math:`\tilde\Lambda` found, 1/s.
        gain_rate: Largest spectral radius of :math:`\Phi_\eta^{-1}\Phi_q T` (K T) found, 1/s.
        region: The region checked (joint box, joints not sampled and why).
        surface: The surface checked.
        robot: The arm.
        budget: The budget the check ran with (:class:`~pbsmc_robot.feasibility.budget.CheckBudget`:
            samples, local minimisations, seed, certificate boxes and tolerance, time limit).
    """

    feasible: bool
    margin: float
    worst_q: np.ndarray
    worst_angles: np.ndarray
    worst_q_err: np.ndarray | None
    worst_eta_err: np.ndarray | None
    certificate: Certificate
    n_evaluated: int
    time_s: float
    factor: str
    method: str
    largest_eigenvalue: float
    gain_rate: float
    region: JointRegion = field(repr=False)
    surface: SlidingSurface = field(repr=False)
    robot: RobotModel = field(repr=False)
    budget: CheckBudget | None = field(default=None, repr=False)

    @property
    def status(self) -> CertificateStatus:
        """The certificate's status, str-valued (``"certified"``, ``"incomplete: budget"``...)."""
        return self.certificate.status

    @property
    def status_text(self) -> str:
        """The status as the output writes it: ``"not attempted: <why>"``, else the status's value."""
        return self.certificate.status_text

    @property
    def status_detail(self) -> str:
        """How the bound was obtained, or why not."""
        return self.certificate.detail

    @property
    def lower_bound(self) -> float:
        r"""Certified lower bound of :math:`\lambda_{\min}` over the region, 1/s (``-inf`` unless certified)."""
        return float(self.certificate.lower_bound)

    @property
    def certified(self) -> bool:
        """True if :attr:`lower_bound` is proven over the whole region."""
        return self.status is CertificateStatus.CERTIFIED

    @property
    def fastest_mode(self) -> float:
        r"""About the law's fastest rate: max of :attr:`largest_eigenvalue` and :attr:`gain_rate`, 1/s."""
        return max(self.largest_eigenvalue, self.gain_rate)

    def verify(self) -> float:
        r"""Recompute :math:`\lambda_{\min}(\tilde\Lambda)` at the worst state, without the optimizer.

        Uses :meth:`MomentumTransform.factor_at` at :attr:`worst_q` and the surface's
        Jacobians at :attr:`worst_q_err`, :attr:`worst_eta_err`; it should equal
        :attr:`margin` to rounding, and be non-positive when :attr:`feasible` is False.
        """
        T = MomentumTransform(self.robot, self.factor).factor_at(self.worst_q).T
        if isinstance(self.surface, LinearSurface):
            phi_q, phi_eta = self.surface.K, np.eye(self.robot.nv)
        elif self.worst_q_err is not None and self.worst_eta_err is not None:
            _, phi_q, phi_eta = self.surface.evaluate(self.worst_q_err, self.worst_eta_err)
        else:
            raise ParameterError("a nonlinear surface's result needs worst_q_err and worst_eta_err")
        A = phi_q @ T @ phi_eta.T
        return float(np.linalg.eigvalsh(A + A.T)[0])

    def certificate_text(self) -> str:
        """The certificate in words: what is proven, and what the margin rests on when nothing is.

        For example ``"not certified: a rigorous bound over the whole joint range would need
        about 4.1e28 pieces of it checked, the budget allows 20000; Lambda~ > 0 is established at
        the 32799 states evaluated, not between them: the margin is an estimate, not a proof"``.
        """
        cert = self.certificate
        sampled = (
            f"Lambda~ > 0 is established at the {self.n_evaluated} states evaluated, not between them: "
            "the margin is an estimate, not a proof"
            if self.feasible
            else "the worst pose found is a counterexample"
        )
        if cert.status is CertificateStatus.CERTIFIED:
            how = (
                "by covering it with pieces on each of which a rigorous bound limits how far Lambda~ can fall"
                if cert.n_boxes
                else "from the links' masses, inertias and lengths (a bound, not samples)"
            )
            return (
                f"certified: lambda_min(Lambda~) >= {self.lower_bound:.6g} 1/s at every configuration of the "
                f"joint range, proven {how}"
            )
        if cert.skip is SkipReason.INFEASIBLE or (cert.status is CertificateStatus.REFUTED and not self.feasible):
            return (
                f"none needed: the worst pose is a counterexample, lambda_min(Lambda~) = {self.margin:.6g} "
                "1/s <= 0 there (recomputed directly, not estimated)"
            )
        if cert.status is CertificateStatus.INCOMPLETE:
            return f"not certified: {_incomplete_words(cert)}; {sampled}"
        if cert.status is CertificateStatus.NOT_ATTEMPTED:
            if cert.skip is SkipReason.NONLINEAR_SURFACE:
                why = "no rigorous bound is known for a nonlinear surface's Jacobians"
            elif cert.skip is SkipReason.NO_INERTIA_BOUND:
                why = (
                    "a joint of this arm has no inertia bound (only 1-DoF revolute, continuous and prismatic joints do)"
                )
            else:
                why = cert.detail
            return f"not attempted ({why}); {sampled}"
        return f"{cert.status_text}; {sampled}"

    def summary(self, verbose: bool = False, *, headline: bool = True) -> str:
        """A few plain lines for people: verdict, margin, worst pose, the certificate in words.

        Args:
            verbose: Add the solver's details: the certificate's status and how it was
                obtained (boxes of the branch and bound), the fastest mode's two parts, the
                method (Sobol states, local minimisation) and every note on the region.
            headline: Start with the verdict line (``verdict: FEASIBLE (...)``).
        """
        verdict = "FEASIBLE" if self.feasible else "INFEASIBLE"
        names = self.region.joint_names
        pose = ", ".join(f"{name}={angle:+.4f}" for name, angle in zip(names, self.worst_angles, strict=True))
        lines = (
            [f"verdict: {verdict} ({self.factor} factor, {self.robot.name}, nv = {self.robot.nv})"] if headline else []
        )
        lines += [
            f"margin eps = {self.margin:.6g} 1/s (smallest eigenvalue of Lambda~ found, {self.n_evaluated} states, "
            f"{self.time_s:.2f} s)",
            f"worst pose (rad/m): {pose}",
        ]
        if self.worst_q_err is not None:
            q_err = np.round(self.worst_q_err, 4).tolist()
            eta_err = np.round(self.worst_eta_err, 4).tolist()  # type: ignore[arg-type]
            lines.append(f"worst q~ = {q_err}, eta~ = {eta_err}")
        lines.append(f"certificate: {self.certificate_text()}")
        region = self.region.describe().splitlines()
        if not verbose:
            lines.append(f"fastest mode ~ {self.fastest_mode:.4g} 1/s")
            lines += [f"region: {line}" for line in region if line.startswith("not sampled")]
            return "\n".join(lines)
        bound = f"{self.lower_bound:.6g}" if math.isfinite(self.lower_bound) else "none"
        lines.append(f"certificate status: {self.status_text}; lower bound {bound}")
        if self.status is not CertificateStatus.NOT_ATTEMPTED:  # whose status text ends with the detail
            lines.append(f"  {self.status_detail}")
        lines += [
            f"fastest mode ~ {self.fastest_mode:.4g} 1/s (lambda_max(Lambda~) {self.largest_eigenvalue:.4g}, "
            f"spectral radius of K T {self.gain_rate:.4g})",
            f"method: {self.method}",
        ]
        lines += [f"region: {line}" for line in region]
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (arrays as lists, infinities as None)."""
        return {
            "robot": self.robot.name,
            "joint_names": list(self.region.joint_names),
            "factor": self.factor,
            "surface": repr(self.surface),
            "gains": self.surface.K.tolist() if isinstance(self.surface, LinearSurface) else None,
            "feasible": bool(self.feasible),
            "margin": finite_or_none(self.margin),
            "worst_q": self.worst_q.tolist(),
            "worst_angles": self.worst_angles.tolist(),
            "worst_q_err": None if self.worst_q_err is None else self.worst_q_err.tolist(),
            "worst_eta_err": None if self.worst_eta_err is None else self.worst_eta_err.tolist(),
            "lower_bound": finite_or_none(self.lower_bound),
            "status": self.status_text,
            "status_detail": self.status_detail,
            "n_evaluated": int(self.n_evaluated),
            "time_s": float(self.time_s),
            "method": self.method,
            "largest_eigenvalue": finite_or_none(self.largest_eigenvalue),
            "gain_rate": finite_or_none(self.gain_rate),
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


def _incomplete_words(cert: Certificate) -> str:
    """Why an incomplete certificate stopped, and how much it proved, in words."""
    if cert.stop is StopReason.NOT_STARTED:
        needed, allowed = _plain(f"{cert.boxes_needed:.1e}"), _plain(str(cert.max_boxes))
        return (
            f"a rigorous bound over the whole joint range would need about {needed} pieces of it checked, "
            f"the budget allows {allowed}"
        )
    if cert.stop is StopReason.TIME_LIMIT:
        stop = "the time limit was reached"
    else:
        stop = f"its budget of {cert.max_boxes} pieces ran out" if cert.max_boxes else "its budget ran out"
    if cert.covered == 0.0:
        return f"{stop} before the rigorous bound proved Lambda~ > 0 on any part of the joint range"
    percent = f"{100 * cert.covered:.3g}"  # as the detail writes it; "part of" when it needs an exponent
    share = "part of" if "e" in percent else f"{percent}% of"
    return f"the rigorous bound proved Lambda~ > 0 on {share} the joint range before {stop}"


def _plain(number: str) -> str:
    """``"4.1e+28"`` as ``"4.1e28"``, ``"2.0e+04"`` as ``"20000"``: numbers for reading."""
    value = float(number)
    if value < 1e6:
        return f"{value:.0f}"
    mantissa, exponent = f"{value:.1e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
