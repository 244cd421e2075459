"""The compiled entries (pbsmc_robot.kernels.entries through pbsmc_robot.law): one signature each, for any input."""

from __future__ import annotations

import numpy as np
import pytest
from numba.core import types

import pbsmc_robot as pr
from pbsmc_robot import RobotModel, law
from pbsmc_robot.bundled import PAPER_GAINS
from pbsmc_robot.controllers.base import TrackingController
from pbsmc_robot.exceptions import ParameterError


class _PythonQuadratic(pr.Potential):
    """U = |sigma|^2 written in Python: the general path (and the Python reaching step, implicit)."""

    def value(self, sigma: np.ndarray) -> float:
        return float(sigma @ sigma)

    def gradient(self, sigma: np.ndarray) -> np.ndarray:
        return 2.0 * sigma


def _controllers(robot: RobotModel) -> list[TrackingController]:
    """A PBSMC (explicit, implicit) and a KPES controller on each path: fused, general, Python reaching step."""
    traj = pr.ConstantTrajectory(robot.neutral() + 0.1)
    surface = pr.LinearSurface(PAPER_GAINS)
    nonlinear = pr.NonlinearSurface(
        lambda qe, ee: PAPER_GAINS @ qe + ee, lambda qe, ee: PAPER_GAINS, lambda qe, ee: np.eye(robot.nv), robot.nv
    )
    out: list[TrackingController] = []
    for step in (pr.ExplicitStep(1e-3), pr.ImplicitStep(1e-3)):
        out.append(pr.PBSMCController(robot, traj, surface, pr.QuadraticPotential(10.0), discretization=step))
        out.append(pr.PBSMCController(robot, traj, nonlinear, pr.QuadraticPotential(10.0), discretization=step))
        out.append(pr.PBSMCController(robot, traj, surface, _PythonQuadratic(), discretization=step))
    out.append(pr.KPESController(robot, traj, surface, pr.QuadraticPotential(10.0), 1.0))
    out.append(pr.KPESController(robot, traj, nonlinear, pr.QuadraticPotential(10.0), 1.0))
    return out


def _inputs(robot: RobotModel, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """The same (q, p) as a writable, a read-only or a strided (non-contiguous) array."""
    q, p = robot.neutral() + 0.2, np.array([0.3, -0.2])
    if kind == "read-only":
        q, p = q.copy(), p.copy()
        q.flags.writeable = False
        p.flags.writeable = False
    elif kind == "strided":
        q, p = np.repeat(q, 2)[::2], np.repeat(p, 2)[::2]
        assert not q.flags.c_contiguous
    return q, p


def test_every_input_kind_calls_one_signature_per_entry(planar: RobotModel) -> None:
    """Writable, read-only and strided inputs: each entry has its one explicit signature, and the same torques."""
    torques: dict[str, list[np.ndarray]] = {}
    for kind in ("writable", "read-only", "strided"):
        torques[kind] = []
        for ctrl in _controllers(planar):
            q, p = _inputs(planar, kind)
            torques[kind].append(ctrl.compute(q, p, 0.0))
            torques[kind].append(ctrl.compute_from_velocity(q, p, 1e-3))
    for kind in ("read-only", "strided"):
        for a, b in zip(torques["writable"], torques[kind], strict=True):
            assert a.tobytes() == b.tobytes()
    ctrl = _controllers(planar)[0]
    for name, dispatcher in law.DISPATCHERS.items():
        assert dispatcher.signatures == [law.signature(name, ctrl._record, ctrl._terms.M)], name
        (signature,) = dispatcher.signatures
        vectors = [t for t in signature[:-1] if isinstance(t, types.Array) and t.ndim == 1]
        matrices = [t for t in signature[:-1] if isinstance(t, types.Array) and t.ndim == 2]
        assert vectors and all(not t.mutable and t.layout == "A" for t in vectors), signature
        assert all(not t.mutable and t.layout == "F" for t in matrices), signature  # Pinocchio's column-major M, U, C
        assert all(t.mutable for t in signature[-1])  # the record: the controller's own (writable) arrays


def test_a_path_gets_its_entries_only(planar: RobotModel) -> None:
    fused, general, python_reaching = _controllers(planar)[3:6]  # implicit: fused, nonlinear surface, Python potential
    assert fused._kernels.linear is law.DISPATCHERS["linear"]
    assert general._kernels.torque is law.DISPATCHERS["torque"]
    assert python_reaching._kernels.torque_from_step is law.DISPATCHERS["torque_from_step"]
    with pytest.raises(RuntimeError):
        fused._kernels.torque()
    with pytest.raises(RuntimeError):
        python_reaching._kernels.torque()


def test_the_record_is_the_controllers_storage(planar: RobotModel) -> None:
    ctrl = _controllers(planar)[0]
    parts = (ctrl._config, ctrl._mats, ctrl._vecs, ctrl._saved_mats, ctrl._saved_vecs)
    assert all(a is b for a, b in zip(ctrl._record, parts, strict=True))
    assert law.record(*parts) == ctrl._record


def test_configuration_names_its_law(planar: RobotModel) -> None:
    pbsmc, kpes = _controllers(planar)[0], _controllers(planar)[-2]
    assert (int(pbsmc._config[0]["law"]), int(kpes._config[0]["law"])) == (law.PBSMC, law.KPES)
    with pytest.raises(ParameterError):
        law.configuration(7, 0, pbsmc.potential.record, phi_q_diagonal=True, euclidean=True)
