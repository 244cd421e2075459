"""The gain cache of `pbsmc simulate` (pbsmc_apps.studies.gain_cache): hit, miss, corrupt entry, where, what.

One real gain search of the bundled planar arm (module fixture) fills a cache folder; the tests
copy that folder and check what a second call reads. A search that must not run is replaced by
one that fails the test; a search that must run by one that returns the real result, counted.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from pbsmc_apps import cli
from pbsmc_apps.studies import defaults, gain_cache
from pbsmc_apps.studies.defaults import default_joint_trajectory
from pbsmc_robot import RobotModel
from pbsmc_robot.feasibility.gains_text import format_gains

PLANAR_URDF = Path(__file__).resolve().parents[2] / "urdf" / "planar_2dof.urdf"


def _planar(urdf: Path = PLANAR_URDF) -> tuple[RobotModel, Any]:
    """The arm and the box of `pbsmc simulate --robot planar` (default amplitude)."""
    robot = RobotModel.from_urdf(urdf, lock_grippers=True)
    return robot, default_joint_trajectory(robot, amplitude=0.3)[1]


@pytest.fixture(scope="module")
def filled(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    """A cache folder holding the planar arm's entry, and the search that made it (real)."""
    folder = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(gain_cache.ENV_VAR, str(folder))
        robot, box = _planar()
        choice = gain_cache.cached_default_gains(robot, box)
    assert choice.source == "searched" and choice.cache_path is not None and choice.cache_path.exists()
    return folder, choice


@pytest.fixture
def cache(filled: tuple[Path, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the filled cache folder, as this test's ``$PBSMC_CACHE_DIR``."""
    folder = tmp_path / "cache"
    shutil.copytree(filled[0], folder)
    monkeypatch.setenv(gain_cache.ENV_VAR, str(folder))
    return folder


def _no_search(monkeypatch: pytest.MonkeyPatch) -> None:
    def searched(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the gain search ran: the cache should have answered")

    monkeypatch.setattr(defaults, "default_gains", searched)


def _counted_search(monkeypatch: pytest.MonkeyPatch, result: Any) -> list[RobotModel]:
    """Replace the search by one returning ``result`` (a real search's); the arms it was called on."""
    calls: list[RobotModel] = []

    def searched(robot: RobotModel, *args: Any, **kwargs: Any) -> Any:
        calls.append(robot)
        return result

    monkeypatch.setattr(defaults, "default_gains", searched)
    return calls


def test_a_second_call_reads_the_same_gains(filled: tuple[Path, Any], cache: Path, monkeypatch) -> None:
    _no_search(monkeypatch)
    robot, box = _planar()
    hit = gain_cache.cached_default_gains(robot, box)
    first = filled[1]
    assert hit.source == "cache" and hit.cache_path is not None and hit.cache_path.parent == cache / "gains"
    assert (hit.K == first.K).all() and hit.factor == first.factor and hit.structure == first.structure
    assert hit.margin == first.margin and hit.certified == first.certified and hit.text == first.text
    assert hit.line().startswith(f"gains: from the cache {hit.cache_path}: {format_gains(first.K)}")
    assert first.line().startswith("gains: searched in ") and f"cached in {first.cache_path}" in first.line()


def test_a_changed_model_or_option_misses(filled: tuple[Path, Any], cache: Path, tmp_path: Path, monkeypatch) -> None:
    calls = _counted_search(monkeypatch, filled[1].search)
    heavier = tmp_path / "heavier.urdf"
    text = PLANAR_URDF.read_text()
    assert text.count('<mass value="1.0"/>') == 2
    heavier.write_text(text.replace('<mass value="1.0"/>', '<mass value="1.5"/>', 1))  # one link's mass
    robot, box = _planar(heavier)
    miss = gain_cache.cached_default_gains(robot, box)
    assert len(calls) == 1 and miss.source == "searched" and miss.cache_path != filled[1].cache_path
    robot, box = _planar()
    for options in ({"control_rate": 500.0}, {"factor": "cholesky"}, {"seed": 1}):
        assert gain_cache.cached_default_gains(robot, box, **options).source == "searched"
    assert len(calls) == 4
    # The search box is in the key too.
    wider = default_joint_trajectory(robot, amplitude=0.5)[1]
    assert gain_cache.cached_default_gains(robot, wider).source == "searched" and len(calls) == 5


def test_a_corrupt_entry_is_ignored_with_a_warning_and_rewritten(
    filled: tuple[Path, Any], cache: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    [entry] = (cache / "gains").glob("*.json")
    calls = _counted_search(monkeypatch, filled[1].search)
    robot, box = _planar()
    for garbage in ('{"format": 1, "key_sha', json.dumps({**json.loads(entry.read_text()), "K": [[1.0]]})):
        entry.write_text(garbage)
        again = gain_cache.cached_default_gains(robot, box)
        [warning] = capsys.readouterr().err.splitlines()
        assert warning.startswith(f"warning: ignoring the unreadable gain cache entry {entry}")
        assert again.source == "searched" and again.cache_path == entry
        assert json.loads(entry.read_text())["K"] == filled[1].K.tolist()  # rewritten whole
    assert len(calls) == 2
    assert list((cache / "gains").iterdir()) == [entry]  # no temporary file left
    _no_search(monkeypatch)
    assert gain_cache.cached_default_gains(robot, box).source == "cache"


def test_an_unwritable_cache_costs_one_warning_and_no_partial_entry(
    filled: tuple[Path, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(gain_cache.ENV_VAR, str(tmp_path / "cache"))
    _counted_search(monkeypatch, filled[1].search)

    def refused(src: Any, dst: Any) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(gain_cache.os, "replace", refused)
    robot, box = _planar()
    choice = gain_cache.cached_default_gains(robot, box)
    [warning] = capsys.readouterr().err.splitlines()
    assert warning.startswith("warning: could not write the gain cache entry") and choice.cache_path is None
    assert choice.feasible and "not cached: could not write" in choice.line()
    assert list((tmp_path / "cache" / "gains").iterdir()) == []


def test_a_search_cut_by_its_budget_is_not_cached_and_no_cache_bypasses_it(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    robot, box = _planar()
    monkeypatch.setenv(gain_cache.ENV_VAR, str(tmp_path / "empty"))
    cut = gain_cache.cached_default_gains(robot, box, time_budget=0.001)  # a real, cut search
    assert cut.stopped_by_time_limit and cut.source == "searched" and cut.cache_path is None
    assert not (tmp_path / "empty" / "gains").exists() and "stopped by --search-budget" in cut.line()
    # --no-cache: the filled cache is neither read nor written.
    monkeypatch.setenv(gain_cache.ENV_VAR, str(cache))
    before = {p: p.read_bytes() for p in (cache / "gains").iterdir()}
    bypass = gain_cache.cached_default_gains(robot, box, time_budget=0.001, use_cache=False)
    assert bypass.source == "searched" and bypass.cache_path is None and "not cached: --no-cache" in bypass.line()
    assert {p: p.read_bytes() for p in (cache / "gains").iterdir()} == before


def test_where_the_cache_lives(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PBSMC_CACHE_DIR", str(tmp_path / "own"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert gain_cache.cache_dir() == tmp_path / "own"
    monkeypatch.delenv("PBSMC_CACHE_DIR")
    assert gain_cache.cache_dir() == tmp_path / "xdg" / "pbsmc"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert gain_cache.cache_dir() == tmp_path / "home" / ".cache" / "pbsmc"


def test_the_key_names_what_the_search_depends_on() -> None:
    robot, box = _planar()
    key = gain_cache.search_key(robot, box.widened(robot), None, 1000.0, 0)
    assert key["format"] == gain_cache.CACHE_FORMAT and key["factor"] is None and key["control_rate"] == 1000.0
    joint = key["model"]["joints"][0]
    assert {"type", "placement", "mass", "com", "inertia"} <= set(joint) and joint["type"] == "JointModelRZ"
    assert {"lower", "upper", "effort_limit", "locked", "locked_at"} <= set(key["model"])
    assert {"structure", "objective", "step_ratio", "n_samples", "n_check"} <= set(key["settings"])
    assert {"pbsmc_robot", "source_sha256", "pinocchio"} <= set(key["code"])
    locked = RobotModel.from_urdf(PLANAR_URDF, locked_joints=["joint2"])
    assert gain_cache.model_fingerprint(locked)["locked"] == [["joint2", "requested"]]


def test_simulate_says_where_its_gains_come_from(
    filled: tuple[Path, Any], cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """A cached search: one line, no search; --verbose adds the search's full report."""
    _no_search(monkeypatch)
    args = ["simulate", "--robot", "planar", "--duration", "0.05", "--no-html"]
    assert cli.main([*args, "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out.splitlines()
    [entry] = (cache / "gains").glob("*.json")
    assert out[0].startswith(f"gains: from the cache {entry}: {format_gains(filled[1].K)}")
    assert out[1].startswith("plant: ")  # one line of gains, then the run
    assert not any("certificate" in line or "check of these gains" in line for line in out)
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert metrics["gain_search"]["source"] == "cache" and metrics["gain_search"]["cache_path"] == str(entry)
    assert metrics["gains"] == format_gains(filled[1].K) and metrics["factor"] == filled[1].factor
    assert cli.main([*args, "--verbose", "--out", str(tmp_path / "b")]) == 0
    verbose = capsys.readouterr().out
    assert filled[1].text in verbose and "check of these gains on states the search did not use" in verbose


def test_given_gains_are_one_line_and_verbose_adds_their_check(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["simulate", "--robot", "planar", "--gains", "diag:13.2245,5.31644", "--factor", "symmetric",
            "--duration", "0.05", "--no-html"]  # fmt: skip
    assert cli.main([*args, "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("gains: given diag:13.2245,5.31644 (symmetric factor); checked: feasible, margin ")
    assert out[1].startswith("plant: ")
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert metrics["gain_search"]["source"] == "given"
    assert cli.main([*args, "--verbose", "--out", str(tmp_path / "b")]) == 0
    assert "certificate:" in capsys.readouterr().out


def test_the_search_report_names_the_speed_bound_apart_from_the_surface_modes(filled: tuple[Path, Any]) -> None:
    """The search's 50 1/s is the speed bound K is scaled to; the fastest surface mode (24 1/s) lies below it."""
    search = filled[1].search
    text = search.summary(verbose=True)
    assert "fastest mode" not in text
    assert search.fastest_mode == pytest.approx(search.feasibility.fastest_mode) and not search.too_fast
    assert search.fastest_mode_ratio == pytest.approx(search.step_ratio)  # the largest allowed, K is scaled to it
    assert search.modes is not None and search.modes.fastest <= search.fastest_mode
