r"""Model layer: a fully-actuated arm described by Pinocchio.

:class:`RobotModel` wraps a ``pin.Model`` of 1-DoF joints (revolute, prismatic,
continuous) and supplies every dynamic quantity the controllers need: the inertia
matrix :math:`M(q)`, its momentum factor :math:`T(q)` with
:math:`T T^\top = M^{-1}` (``Definition_T``), the Coriolis matrix :math:`C(q, v)`,
gravity :math:`g(q)`, the URDF joint damping :math:`D_0`, the factor rate
:math:`\dot T` and the momentum-coordinate damping :math:`D(q, \eta)` of
``Square_PH_sys``. Nothing about a particular arm is derived by hand: it all comes
from Pinocchio (CRBA, its :math:`U D U^\top` factorization, RNEA-based Coriolis).

Units: SI. ``q`` has shape ``(nq,)``; ``v``, ``p``, ``eta`` shape ``(nv,)``; with
continuous joints ``nq != nv`` and differences of configurations are taken with
``pin.difference``.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Callable, Iterable, Sequence
from functools import partial
from typing import Any

import numpy as np
import pinocchio as pin

from pbsmc_robot import momentum
from pbsmc_robot.exceptions import (
    DimensionError,
    ModelError,
    NonFiniteError,
    SingularInertiaError,
    UnsupportedModelError,
)

FACTORS = ("cholesky", "symmetric")
"""Names of the momentum factors T(q): the paper's lower-triangular one and M^{-1/2}."""

# Bound once: the control step calls them at 1 kHz.
_crba = pin.crba
_decompose = pin.cholesky.decompose
_solve = pin.cholesky.solve
_coriolis = pin.computeCoriolisMatrix
_gravity = pin.computeGeneralizedGravity


def factor_code(factor: str) -> int:
    """Map a factor name to the integer code used inside the compiled kernels.

    Raises:
        ParameterError: If ``factor`` is not ``"cholesky"`` or ``"symmetric"``.
    """
    from pbsmc_robot.exceptions import ParameterError

    if factor == "cholesky":
        return momentum.CHOLESKY
    if factor == "symmetric":
        return momentum.SYMMETRIC
    raise ParameterError(f"factor must be one of {FACTORS}, got {factor!r}")


def as_vector(x: Any, name: str, size: int) -> np.ndarray:
    """Coerce ``x`` to a finite float vector of shape ``(size,)``.

    Raises:
        DimensionError: If the shape is not ``(size,)``.
        NonFiniteError: If an entry is NaN or infinite.
    """
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise DimensionError(name, (size,), arr.shape)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(name, np.flatnonzero(~np.isfinite(arr)))
    return arr


def _reduced_visuals(
    full: pin.Model, locked_ids: list[int], q_ref: np.ndarray, load: Callable[[], pin.GeometryModel]
) -> pin.GeometryModel:
    geometry = load()
    if locked_ids:
        _, geometry = pin.buildReducedModel(full, geometry, locked_ids, q_ref)
    return geometry


def _mimic_joints_in_urdf(path: str) -> list[str]:
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError):
        return []
    return [j.get("name", "") for j in root.iter("joint") if j.find("mimic") is not None]


class RobotModel:
    r"""A fully-actuated serial arm with Pinocchio dynamics.

    Build it with :meth:`from_urdf`, :meth:`from_example_robot_data` or
    :meth:`from_pinocchio`.

    Attributes:
        model: The (reduced) ``pin.Model``.
        data: A ``pin.Data`` owned by this object (not thread-safe).
        nq: Configuration size.
        nv: Velocity size (number of actuated joints).
        name: Human-readable name of the arm.
        damping: :math:`D_0` diagonal, shape ``(nv,)``, N m s/rad (URDF ``<dynamics damping>``).
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str = "",
        mimic_joints: Sequence[str] = (),
    ) -> None:
        if not isinstance(model, pin.Model):
            raise ModelError(f"expected a pinocchio.Model, got {type(model).__name__}")
        _check_joints(model, mimic_joints)
        self.model = model
        self.data = model.createData()
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.name = name or str(model.name)
        self.damping = np.array(model.damping, dtype=float).copy()
        if self.damping.shape != (self.nv,):
            self.damping = np.zeros(self.nv)
        self.is_euclidean = self.nq == self.nv
        # Views on the Pinocchio buffers: their storage is allocated once by
        # createData, so the views stay valid and save an attribute access per call.
        self._M = self.data.M
        self._U = self.data.U
        self._D = self.data.D
        self._C = self.data.C
        self._g = self.data.g
        self._check_inertia()
        self._visual_loader: Callable[[], pin.GeometryModel] | None = None
        self._visual_model: pin.GeometryModel | None = None

    # ------------------------------------------------------------------ loaders
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        locked_joints: Iterable[str] = (),
        gravity: bool = True,
        reference_configuration: np.ndarray | None = None,
    ) -> RobotModel:
        """Load an arm from a URDF file.

        Args:
            path: URDF file.
            locked_joints: Names of joints to lock (e.g. gripper fingers).
            gravity: Keep gravity (default) or set it to zero.
            reference_configuration: Configuration ``(nq,)`` of the full model at
                which locked joints are frozen; default the neutral configuration.

        Raises:
            ModelError: Missing or unparseable file, unknown joint name.
            UnsupportedModelError: Joints that are not 1-DoF, active mimic joints.
            SingularInertiaError: A zero-mass chain makes M(q) singular.
        """
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise ModelError(f"URDF file not found: {path!r}")
        try:
            full = pin.buildModelFromUrdf(path)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"could not parse URDF {path!r}: {exc}") from exc
        if full.njoints <= 1:
            raise ModelError(f"URDF {path!r} has no movable joint")
        name = os.path.splitext(os.path.basename(path))[0]

        def visuals() -> pin.GeometryModel:
            folder = os.path.dirname(os.path.abspath(path))
            dirs = [folder, os.path.dirname(folder), os.path.dirname(os.path.dirname(folder))]
            return pin.buildGeomFromUrdf(full, path, pin.GeometryType.VISUAL, package_dirs=dirs)

        return cls._build(
            full, locked_joints, gravity, reference_configuration, name, _mimic_joints_in_urdf(path), visuals
        )

    @classmethod
    def from_example_robot_data(cls, name: str, locked_joints: Iterable[str] = (), gravity: bool = True) -> RobotModel:
        """Load an arm of ``example_robot_data`` by name (``"ur5"``, ``"panda"``...).

        Raises:
            ModelError: Unknown robot name.
            UnsupportedModelError: Floating base, mimic joints left active...
        """
        try:
            import example_robot_data as erd
        except ImportError as exc:  # pragma: no cover - it is a dependency
            raise ModelError("example_robot_data is not installed: pip install example-robot-data-loaders") from exc
        try:
            wrapper = erd.load(name)
        except (ValueError, KeyError, ImportError, RuntimeError, OSError) as exc:
            known = ", ".join(sorted(getattr(erd, "ROBOTS", {}).keys())[:60])
            raise ModelError(f"unknown example-robot-data robot {name!r}; known: {known}") from exc
        urdf = getattr(wrapper, "urdf", "") or ""
        mimic = _mimic_joints_in_urdf(urdf) if urdf else []
        q_ref = getattr(wrapper, "q0", None)
        if q_ref is not None and np.asarray(q_ref).shape != (wrapper.model.nq,):
            q_ref = None
        return cls._build(wrapper.model, locked_joints, gravity, q_ref, name, mimic, lambda: wrapper.visual_model)

    @classmethod
    def from_pinocchio(cls, model: pin.Model, locked_joints: Iterable[str] = (), gravity: bool = True) -> RobotModel:
        """Wrap an existing ``pin.Model`` (it is copied, never modified)."""
        if not isinstance(model, pin.Model):
            raise ModelError(f"expected a pinocchio.Model, got {type(model).__name__}")
        return cls._build(pin.Model(model), locked_joints, gravity, None, str(model.name), [])

    @classmethod
    def _build(
        cls,
        full: pin.Model,
        locked_joints: Iterable[str],
        gravity: bool,
        reference_configuration: np.ndarray | None,
        name: str,
        mimic_joints: Sequence[str],
        visuals: Callable[[], pin.GeometryModel] | None = None,
    ) -> RobotModel:
        locked = list(locked_joints)
        if isinstance(locked_joints, str):
            locked = [locked_joints]
        model = full
        ids: list[int] = []
        q_ref = pin.neutral(full)
        if locked:
            for joint in locked:
                if not full.existJointName(joint):
                    names = [str(n) for n in full.names[1:]]
                    raise ModelError(f"cannot lock unknown joint {joint!r}; joints are {names}")
                ids.append(full.getJointId(joint))
            if reference_configuration is not None:
                q_ref = np.asarray(reference_configuration, float)
            if q_ref.shape != (full.nq,):
                raise DimensionError("reference_configuration", (full.nq,), q_ref.shape)
            model = pin.buildReducedModel(full, ids, q_ref)
        if not gravity:
            model.gravity.setZero()
        active_mimic = [j for j in mimic_joints if j not in locked]
        robot = cls(model, name=name, mimic_joints=active_mimic)
        if visuals is not None:
            robot._visual_loader = partial(_reduced_visuals, full, ids, q_ref, visuals)
        return robot

    # ------------------------------------------------------------ properties
    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in velocity order."""
        return [str(n) for n in self.model.names[1:]]

    @property
    def effort_limit(self) -> np.ndarray:
        """Joint effort limits ``(nv,)`` from the URDF, N m or N (inf where absent)."""
        lim = np.array(self.model.effortLimit, dtype=float)
        return np.where(lim > 0, lim, np.inf)

    @property
    def damping_matrix(self) -> np.ndarray:
        r""":math:`D_0 = \mathrm{diag}(\nu)`, shape ``(nv, nv)``, N m s/rad."""
        return np.diag(self.damping)

    def tangent_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint-range box in tangent coordinates around :meth:`neutral`, shapes ``(nv,)``.

        Bounded joints use the URDF limits; continuous joints (nq = 2) and joints with
        no finite limits span a full turn ``[-pi, pi]``.
        """
        lo = np.empty(self.nv)
        hi = np.empty(self.nv)
        q0 = pin.neutral(self.model)
        for jid in range(1, self.model.njoints):
            joint = self.model.joints[jid]
            iq, iv = joint.idx_q, joint.idx_v
            if joint.nq == 1:
                low = float(self.model.lowerPositionLimit[iq])
                up = float(self.model.upperPositionLimit[iq])
                if not (np.isfinite(low) and np.isfinite(up)) or up <= low or up - low > 1e6:
                    low, up = -np.pi, np.pi
                lo[iv], hi[iv] = low - q0[iq], up - q0[iq]
            else:
                lo[iv], hi[iv] = -np.pi, np.pi
        return lo, hi

    def visual_model(self) -> pin.GeometryModel:
        """The visual geometry (meshes) of the arm, reduced like the model; loaded on first use.

        Raises:
            ModelError: The arm was built without visual geometry (``from_pinocchio``) or
                its meshes cannot be loaded.
        """
        if self._visual_model is None:
            if self._visual_loader is None:
                raise ModelError(
                    f"{self.name!r} has no visual geometry: load it with from_urdf or from_example_robot_data"
                )
            try:
                self._visual_model = self._visual_loader()
            except (RuntimeError, ValueError, OSError) as exc:
                raise ModelError(f"could not load the visual geometry of {self.name!r}: {exc}") from exc
        return self._visual_model

    def end_effector_frame(self) -> str:
        """Name of the default end-effector frame on the last joint.

        The first body frame named like a tool (``tcp``, ``tool``, ``end_effector``,
        ``ee``, ``tip``, ``hand``, in that order of preference), else the last body frame.
        """
        model = self.model
        last_joint = model.njoints - 1
        candidates = [str(f.name) for f in model.frames if f.parentJoint == last_joint and f.type == pin.FrameType.BODY]
        if not candidates:
            candidates = [str(f.name) for f in model.frames if f.parentJoint == last_joint]
        for key in ("tcp", "tool", "end_effector", "ee", "tip", "hand"):
            for name in candidates:
                if key in name.lower():
                    return name
        return candidates[-1]

    # -------------------------------------------------------------- manifold
    def neutral(self) -> np.ndarray:
        """Neutral configuration ``(nq,)``."""
        return pin.neutral(self.model)

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """Tangent vector ``q1 (-) q0``, shape ``(nv,)`` (``pin.difference``)."""
        return pin.difference(self.model, as_vector(q0, "q0", self.nq), as_vector(q1, "q1", self.nq))

    def integrate(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        """Configuration ``q (+) dv``, shape ``(nq,)`` (``pin.integrate``)."""
        return pin.integrate(self.model, as_vector(q, "q", self.nq), as_vector(dv, "dv", self.nv))

    def configuration_from_tangent(self, dq: np.ndarray) -> np.ndarray:
        """Configuration ``neutral (+) dq``: joint angles to Pinocchio's ``q`` (nq,)."""
        return self.integrate(self.neutral(), dq)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly in the :meth:`tangent_bounds` box, ``(nq,)``."""
        lo, hi = self.tangent_bounds()
        return self.configuration_from_tangent(rng.uniform(lo, hi))

    # -------------------------------------------------------------- dynamics
    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia :math:`M(q)`, symmetric ``(nv, nv)``, from CRBA."""
        q = as_vector(q, "q", self.nq)
        pin.crba(self.model, self.data, q)
        upper = np.triu(self._M)
        return upper + np.triu(upper, 1).T

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""Coriolis matrix :math:`C(q, v)` ``(nv, nv)`` with :math:`\dot M = C + C^\top`."""
        q = as_vector(q, "q", self.nq)
        v = as_vector(v, "v", self.nv)
        return pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity :math:`g(q)` ``(nv,)``, N m."""
        q = as_vector(q, "q", self.nq)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def velocity_from_momentum(self, q: np.ndarray, p: np.ndarray) -> np.ndarray:
        """:math:`v = M(q)^{-1} p`, shape ``(nv,)``."""
        p = as_vector(p, "p", self.nv)
        self._factorize(as_vector(q, "q", self.nq))
        return pin.cholesky.solve(self.model, self.data, p)

    def momentum_from_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`p = M(q) v`, shape ``(nv,)``."""
        return self.inertia(q) @ as_vector(v, "v", self.nv)

    def momentum_factor(self, q: np.ndarray, factor: str = "cholesky") -> np.ndarray:
        r"""The factor :math:`T(q)` of ``Definition_T``: :math:`T T^\top = M^{-1}`, ``(nv, nv)``.

        ``"cholesky"``: the paper's lower-triangular factor (Section 6),
        :math:`T = U^{-\top} D^{-1/2}` from Pinocchio's :math:`M = U D U^\top`.
        ``"symmetric"``: :math:`T = M^{-1/2}` from the eigendecomposition of M.
        """
        return self._factor(q, factor)[1].copy()

    def momentum_factor_inverse(self, q: np.ndarray, factor: str = "cholesky") -> np.ndarray:
        r""":math:`R = T(q)^{-1}` with :math:`R^\top R = M(q)`, ``(nv, nv)``."""
        return self._factor(q, factor)[0].copy()

    def eta_from_momentum(self, q: np.ndarray, p: np.ndarray, factor: str = "cholesky") -> np.ndarray:
        r"""Momentum transform ``Def_suqare_coordinate``: :math:`\eta = T(q)^\top p`, ``(nv,)``."""
        return self._factor(q, factor)[1].T @ as_vector(p, "p", self.nv)

    def momentum_from_eta(self, q: np.ndarray, eta: np.ndarray, factor: str = "cholesky") -> np.ndarray:
        r"""Inverse momentum transform :math:`p = T(q)^{-\top} \eta = R^\top \eta`, ``(nv,)``."""
        return self._factor(q, factor)[0].T @ as_vector(eta, "eta", self.nv)

    def factor_rate(self, q: np.ndarray, v: np.ndarray, factor: str = "cholesky") -> np.ndarray:
        r"""Time derivative :math:`\dot T` of the factor along the motion with velocity v.

        Closed form (no finite differences): :math:`\dot T = -T Z` with
        :math:`Z = \dot R T` from :func:`pbsmc_robot.momentum.factor_rate_product`.
        """
        state = self.momentum_terms(q, v=v, factor=factor)
        return -state["T"] @ state["Z"]

    def eta_damping(self, q: np.ndarray, eta: np.ndarray, factor: str = "cholesky") -> np.ndarray:
        r""":math:`D(q, \eta)` of ``Square_PH_sys``: damping plus gyroscopic terms, ``(nv, nv)``.

        :math:`D = T^\top D_0 T - T^\top C^\top T - \dot T^\top T^{-\top}`, so that
        :math:`D + D^\top = 2 T^\top D_0 T`.
        """
        q = as_vector(q, "q", self.nq)
        T = self._factor(q, factor)[1]
        v = T @ as_vector(eta, "eta", self.nv)
        return self.momentum_terms(q, v=v, factor=factor)["D"]

    def momentum_terms(
        self, q: np.ndarray, v: np.ndarray, factor: str = "cholesky", qd_d: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """All momentum-coordinate terms at ``(q, v)`` as copies: R, T, Z, D, eta, eta_d.

        Calls the same compiled kernel as the controllers
        (:func:`pbsmc_robot.momentum.momentum_state`).
        """
        q = as_vector(q, "q", self.nq)
        v = as_vector(v, "v", self.nv)
        qd_d = np.zeros(self.nv) if qd_d is None else as_vector(qd_d, "qd_d", self.nv)
        code = factor_code(factor)
        n = self.nv
        mats = np.zeros((momentum.N_STATE_MATS, n, n))
        vecs = np.zeros((momentum.N_STATE_VECS, n))
        vecs[momentum.DAMPING] = self.damping
        self.update_terms(q, v, True)
        status = momentum.momentum_state(self._M, self._U, self._D, self._C, v, True, qd_d, code, True, mats, vecs)
        self.raise_for_status(status)
        Z = np.zeros((n, n))
        D = np.zeros((n, n))
        momentum.z_matrix(code, mats, Z)
        momentum.d_matrix(code, mats, self._C, self.damping, D)
        return {
            "R": mats[momentum.R].copy(),
            "T": mats[momentum.T].copy(),
            "Z": Z,
            "D": D,
            "eta": vecs[momentum.ETA].copy(),
            "eta_d": vecs[momentum.ETA_D].copy(),
        }

    # ------------------------------------------------------- hot-path helpers
    def update_terms(self, q: np.ndarray, x: np.ndarray, velocity_given: bool = False) -> None:
        """Fill Pinocchio's M, U D U^T, C(q, v) and g(q) buffers for one control step.

        Args:
            q: Configuration ``(nq,)``.
            x: Momentum p, or velocity v when ``velocity_given``, ``(nv,)``.
            velocity_given: See ``x``; otherwise v = M^-1 p from the factorization.

        No input checks: callers validate shapes (this is the 1 kHz path).
        """
        model, data = self.model, self.data
        _crba(model, data, q)
        _decompose(model, data)
        _coriolis(model, data, q, x if velocity_given else _solve(model, data, x))
        _gravity(model, data, q)

    def raise_for_status(self, status: int) -> None:
        """Turn a kernel status code into the library's exception."""
        if status == momentum.STATUS_SINGULAR:
            pivots = np.asarray(self._D, dtype=float)
            raise SingularInertiaError(
                f"M(q) of {self.name!r} is singular or not positive definite "
                f"(smallest U D U^T pivot {pivots.min():.3e}); a chain of zero-mass links?",
                float(pivots.min()),
            )

    def _factorize(self, q: np.ndarray) -> None:
        pin.crba(self.model, self.data, q)
        pin.cholesky.decompose(self.model, self.data)

    def _factor(self, q: np.ndarray, factor: str) -> tuple[np.ndarray, np.ndarray]:
        q = as_vector(q, "q", self.nq)
        code = factor_code(factor)
        self._factorize(q)
        n = self.nv
        R = np.zeros((n, n))
        T = np.zeros((n, n))
        status = momentum.factor(self._M, self._U, self._D, code, R, T, np.zeros(n), np.zeros((n, n)))
        self.raise_for_status(status)
        return R, T

    def _check_inertia(self) -> None:
        rng = np.random.default_rng(0)
        for q in (self.neutral(), self.random_configuration(rng)):
            self._factorize(q)
            pivots = np.asarray(self._D, dtype=float)
            scale = max(float(np.abs(np.diag(self._M)).max()), 1e-300)
            if not np.all(np.isfinite(pivots)) or pivots.min() <= 1e-12 * scale:
                raise SingularInertiaError(
                    f"M(q) of {self.name!r} is singular at q = {np.round(q, 4).tolist()}: smallest "
                    f"U D U^T pivot {pivots.min():.3e} (joints {self.joint_names}); a joint moves "
                    "only massless links? Give them mass or lock the joint",
                    float(pivots.min()),
                )

    def __reduce__(self) -> tuple:
        """Pickle as the (reduced) ``pin.Model`` and the name, e.g. for process pools.

        The copy owns a fresh ``pin.Data``; visual geometry is not carried over.
        """
        return (_rebuild, (self.model, self.name))

    def __repr__(self) -> str:
        return f"RobotModel(name={self.name!r}, nq={self.nq}, nv={self.nv}, joints={self.joint_names})"


def _rebuild(model: pin.Model, name: str) -> RobotModel:
    return RobotModel(model, name=name)


def _check_joints(model: pin.Model, mimic_joints: Sequence[str]) -> None:
    if model.njoints <= 1:
        raise UnsupportedModelError("the model has no movable joint")
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        kind = joint.shortname()
        jname = str(model.names[jid])
        if "Mimic" in kind:
            raise UnsupportedModelError(
                f"joint {jname!r} is a mimic joint ({kind}): the arm is not fully actuated; "
                "lock it with locked_joints=[...]"
            )
        if joint.nv != 1:
            hint = " (a floating base: this library controls fixed-base arms)" if "FreeFlyer" in kind else ""
            raise UnsupportedModelError(
                f"joint {jname!r} of type {kind} has {joint.nv} degrees of freedom{hint}; "
                "only 1-DoF joints (revolute, prismatic, continuous) are supported: "
                "lock it or remove it from the URDF"
            )
    names = [str(n) for n in model.names]
    for jname in mimic_joints:
        if jname in names:
            raise UnsupportedModelError(
                f"joint {jname!r} mimics another joint in the URDF, so the arm is not fully "
                f"actuated; lock it with locked_joints=[{jname!r}, ...] (e.g. gripper fingers)"
            )
