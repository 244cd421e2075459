"""A cache on disk of the searched default gains: the second ``pbsmc simulate`` on an arm starts at once.

:func:`cached_default_gains` returns what :func:`~pbsmc_apps.studies.defaults.default_gains`
would find, read from the cache when an entry of the same search exists. An entry is keyed by
the content of everything the search depends on (:func:`search_key`): the Pinocchio model
(each joint's type, parent and placement, each body's mass, centre of mass and inertia, the
position, velocity and effort limits, damping, friction, armature, gravity), the locked joints
and the positions they were locked at, the search box, the factor asked for (None: the search
chooses), the control rate, the seed and the search's other settings
(:func:`~search_gains` defaults), the library's source and version, the
versions of Pinocchio, NumPy and SciPy, and :data:`CACHE_FORMAT`. Any change to one of them
is another key.

Where: ``$PBSMC_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/pbsmc``, else ``~/.cache/pbsmc``;
one JSON file per entry under ``gains/`` (:func:`cache_dir`). Only a feasible result of a
search that finished (not stopped by its time limit) is stored. An entry that cannot be read
(corrupt, truncated, another format) is ignored with one warning line and the search runs
again; a cache that cannot be written costs one warning line. Writes go to a temporary file
in the same folder, then ``os.replace``: two processes never leave a half-written entry.
Clearing the cache is deleting the folder.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import os
import re
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from pbsmc_robot.feasibility.budget import SearchBudget
from pbsmc_robot.feasibility.gains_text import format_gains
from pbsmc_robot.feasibility.goal import GainGoal
from pbsmc_robot.feasibility.search import search_gains
from pbsmc_robot.model import RobotModel

CACHE_FORMAT = 1
"""Version of the entries' layout and of the key's recipe; raise it when either changes."""

ENV_VAR = "PBSMC_CACHE_DIR"
"""The environment variable that sets the cache folder (tests point it at a temporary one)."""

_EXPLICIT = ("robot", "factor", "control_rate", "region", "time_budget", "seed")
"""The parameters of ``search_gains`` that ``default_gains`` passes; the others' defaults enter the key."""


def cache_dir() -> Path:
    """The cache folder: ``$PBSMC_CACHE_DIR``, else ``$XDG_CACHE_HOME/pbsmc``, else ``~/.cache/pbsmc``."""
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "pbsmc"


# ---------------------------------------------------------------------------------- the key
def _floats(values: Any) -> list:
    """Numbers as nested lists of Python floats (exact in JSON: ``repr`` round-trips)."""
    return np.asarray(values, dtype=float).tolist()


def model_fingerprint(robot: RobotModel) -> dict:
    """What the search reads of the arm, JSON-ready: the reduced Pinocchio model and the locked joints."""
    model = robot.model
    joints = []
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        joints.append(
            {
                "name": str(model.names[j]),
                "type": model.joints[j].shortname(),
                "parent": int(model.parents[j]),
                "placement": _floats(model.jointPlacements[j].homogeneous),
                "mass": float(inertia.mass),
                "com": _floats(inertia.lever),
                "inertia": _floats(inertia.inertia),
            }
        )
    source = robot.urdf_source
    return {
        "nq": robot.nq,
        "nv": robot.nv,
        "joints": joints,
        "lower": _floats(model.lowerPositionLimit),
        "upper": _floats(model.upperPositionLimit),
        "velocity_limit": _floats(model.velocityLimit),
        "effort_limit": _floats(model.effortLimit),
        "damping": _floats(robot.damping),
        "friction": _floats(model.friction),
        "armature": _floats(model.armature),
        "gravity": _floats(model.gravity.linear),
        "locked": [[lock.name, lock.reason] for lock in robot.locked_joints],
        "locked_at": [] if source is None else [[name, list(q)] for name, q in source.locked_positions],
    }


def _search_settings() -> dict:
    """The defaults of :func:`~search_gains` that ``default_gains`` leaves as they are.

    The goal's and the budget's fields (:class:`~GainGoal`,
    :class:`~SearchBudget`) by name, beside the call's own defaults.
    """
    params = inspect.signature(search_gains).parameters
    settings = {name: p.default for name, p in params.items() if name not in (*_EXPLICIT, "goal", "budget")}
    settings |= dataclasses.asdict(GainGoal())
    settings |= {name: value for name, value in dataclasses.asdict(SearchBudget()).items() if name not in _EXPLICIT}
    return settings


def _code_versions() -> dict:
    """The library's version and a digest of its source, and the numerical packages' versions."""
    import numpy
    import pinocchio
    import scipy

    import pbsmc_robot

    digest = hashlib.sha256()
    root = Path(pbsmc_robot.__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return {
        "pbsmc_robot": pbsmc_robot.__version__,
        "source_sha256": digest.hexdigest(),
        "pinocchio": pinocchio.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
    }


def search_key(
    robot: RobotModel,
    region: tuple[np.ndarray, np.ndarray] | None,
    factor: str | None,
    control_rate: float,
    seed: int,
) -> dict:
    """Everything the search's result depends on, JSON-ready (module docstring); its hash names the entry."""
    return {
        "format": CACHE_FORMAT,
        "model": model_fingerprint(robot),
        "region": None if region is None else [_floats(region[0]), _floats(region[1])],
        "factor": factor,
        "control_rate": float(control_rate),
        "seed": int(seed),
        "settings": _search_settings(),
        "code": _code_versions(),
    }


def key_hash(key: dict) -> str:
    """SHA-256 of the key's canonical JSON, hex."""
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def entry_path(robot: RobotModel, digest: str) -> Path:
    """The entry's file: ``<cache_dir>/gains/<arm name>-<first 20 hex digits of the key hash>.json``."""
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", robot.name or "arm")[:40]
    return cache_dir() / "gains" / f"{name}-{digest[:20]}.json"


# ---------------------------------------------------------------------------------- the result
@dataclasses.dataclass(frozen=True)
class GainChoice:
    """The default gains of a run and where they came from.

    Attributes:
        K: Surface gain ``(nv, nv)``.
        factor: Momentum factor, ``"cholesky"`` or ``"symmetric"``.
        structure: ``"diagonal"`` etc. (the search's).
        feasible: The search's backing check found Lambda~ > 0 (K usable).
        margin: Its margin eps, 1/s.
        certified: The margin is proven over the whole region (not only at samples).
        search_time_s: Wall time of the search that found K, s (on a hit: the original search's).
        stopped_by_time_limit: ``time_budget`` cut the search (such results are never cached).
        text: The search's full report (``GainSearchResult.summary(verbose=True)``).
        source: ``"searched"`` or ``"cache"``.
        cache_path: The entry read or written; None when nothing was cached.
        cache_note: Why nothing was cached (or "" when it was, or on a hit).
        search: The :class:`~GainSearchResult` (None on a cache hit).
    """

    K: np.ndarray
    factor: str
    structure: str
    feasible: bool
    margin: float
    certified: bool
    search_time_s: float
    stopped_by_time_limit: bool
    text: str
    source: str
    cache_path: Path | None = None
    cache_note: str = ""
    search: Any = None

    @property
    def gains_text(self) -> str:
        """K in the command-line form (``--gains``)."""
        return format_gains(self.K)

    def line(self) -> str:
        """One printable line: where the gains came from, K, factor, margin, certified or not, time, cache."""
        proof = "certified" if self.certified else "not certified (margin from samples)"
        what = (
            f"{self.gains_text} ({self.factor} factor), margin {self.margin:.4g} 1/s, {proof}"
            if self.feasible
            else f"none feasible (best margin {self.margin:.4g} 1/s)"
        )
        if self.source == "cache":
            return f"gains: from the cache {self.cache_path}: {what}; searched in {self.search_time_s:.1f} s before"
        cut = "; stopped by --search-budget" if self.stopped_by_time_limit else ""
        stored = f"cached in {self.cache_path}" if self.cache_path is not None else f"not cached: {self.cache_note}"
        return f"gains: searched in {self.search_time_s:.1f} s{cut}: {what}; {stored}"

    def record(self) -> dict:
        """JSON-ready: where the gains came from (metrics.json's ``gain_search``)."""
        return {
            "source": self.source,
            "cache_path": None if self.cache_path is None else str(self.cache_path),
            "cache_note": self.cache_note or None,
            "search_time_s": self.search_time_s,
            "certified": bool(self.certified),
            "margin": float(self.margin) if np.isfinite(self.margin) else None,
            "stopped_by_time_limit": bool(self.stopped_by_time_limit),
        }


def _from_search(search: Any, note: str) -> GainChoice:
    return GainChoice(
        K=np.array(search.K, dtype=float),
        factor=search.factor,
        structure=search.structure,
        feasible=bool(search.feasible),
        margin=float(search.margin),
        certified=bool(search.feasibility.certified),
        search_time_s=float(search.time_s),
        stopped_by_time_limit=bool(search.stopped_by_time_limit),
        text=search.summary(verbose=True),
        source="searched",
        cache_note=note,
        search=search,
    )


# ---------------------------------------------------------------------------------- read, write
def _warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def _read(path: Path, digest: str, nv: int) -> GainChoice | None:
    """The entry at ``path`` if it holds this key's result; None if absent; a warning and None if unreadable."""
    if not path.exists():
        return None
    try:
        entry = json.loads(path.read_text())
        if entry.get("format") != CACHE_FORMAT or entry.get("key_sha256") != digest:
            return None  # another format, or a hash prefix shared with another key: a miss
        K = np.array(entry["K"], dtype=float)
        if K.shape != (nv, nv) or not np.all(np.isfinite(K)) or entry["factor"] not in ("cholesky", "symmetric"):
            raise ValueError(f"K of shape {K.shape} or factor {entry['factor']!r}")
        K.setflags(write=False)
        return GainChoice(
            K=K,
            factor=str(entry["factor"]),
            structure=str(entry["structure"]),
            feasible=True,
            margin=float(entry["margin"]),
            certified=bool(entry["certified"]),
            search_time_s=float(entry["search_time_s"]),
            stopped_by_time_limit=False,
            text=str(entry["text"]),
            source="cache",
            cache_path=path,
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:  # JSONDecodeError is a ValueError
        _warn(f"ignoring the unreadable gain cache entry {path} ({type(exc).__name__}: {exc}); searching again")
        return None


def _write(path: Path, key: dict, digest: str, choice: GainChoice) -> str:
    """Store ``choice`` at ``path`` atomically (temporary file, then ``os.replace``); "" or why it failed."""
    entry = {
        "format": CACHE_FORMAT,
        "key_sha256": digest,
        "key": key,
        "K": choice.K.tolist(),
        "factor": choice.factor,
        "structure": choice.structure,
        "margin": choice.margin,
        "certified": choice.certified,
        "search_time_s": choice.search_time_s,
        "text": choice.text,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=path.stem, suffix=".tmp", delete=False) as f:
            tmp = f.name
            json.dump(entry, f, indent=1)
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        _warn(f"could not write the gain cache entry {path} ({exc}); the next run searches again")
        return f"could not write {path}"
    return ""


def cached_default_gains(
    robot: RobotModel,
    box: Any,
    *,
    factor: str | None = None,
    control_rate: float = 1000.0,
    time_budget: float | None = None,
    seed: int = 0,
    use_cache: bool = True,
) -> GainChoice:
    """The default gains of :func:`~pbsmc_apps.studies.defaults.default_gains`, from the cache when it has them.

    Args:
        robot: The arm.
        box: The trajectory's :class:`~pbsmc_apps.studies.defaults.JointBox` (widened as the search widens it).
        factor, control_rate, time_budget, seed: As :func:`~pbsmc_apps.studies.defaults.default_gains`.
            A cached result (of a search that finished) is used whatever ``time_budget``.
        use_cache: False: neither read nor write the cache (``--no-cache``).
    """
    from pbsmc_apps.studies import defaults

    if not use_cache:
        return _from_search(
            defaults.default_gains(robot, box, factor=factor, control_rate=control_rate, time_budget=time_budget,
                                   seed=seed),
            "--no-cache",
        )  # fmt: skip
    region = None if box is None else box.widened(robot)
    key = search_key(robot, region, factor, control_rate, seed)
    digest = key_hash(key)
    path = entry_path(robot, digest)
    hit = _read(path, digest, robot.nv)
    if hit is not None:
        return hit
    search = defaults.default_gains(robot, box, factor=factor, control_rate=control_rate, time_budget=time_budget,
                                    seed=seed)  # fmt: skip
    if search.stopped_by_time_limit:
        return _from_search(search, "the search was cut by its time limit")
    if not search.feasible:
        return _from_search(search, "no feasible gains")
    choice = _from_search(search, "")
    failure = _write(path, key, digest, choice)
    return dataclasses.replace(choice, cache_note=failure) if failure else dataclasses.replace(choice, cache_path=path)
