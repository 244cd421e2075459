"""The library core and its apps: what ``import pbsmc_robot`` loads and what the core may import.

The core (``pbsmc_robot``) is what a controller in a 1 kHz process needs; the studies and the
command line (``pbsmc_apps``) are built on it and never the other way round.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CORE = REPO / "pbsmc_robot"

# Packages the core may import only inside a function (optional extras), never at module level.
OPTIONAL = {"matplotlib", "meshcat", "example_robot_data", "mujoco", "distributed", "dask", "umsgpack"}
# Never in the core: the apps, and the command line's tools.
FORBIDDEN = {"pbsmc_apps", "argparse"}


def _loaded_after(statement: str) -> list[str]:
    code = f"import sys, json; {statement}; print(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def test_importing_the_core_loads_no_app_and_no_optional_package() -> None:
    loaded = _loaded_after("import pbsmc_robot, pbsmc_robot.simulation, pbsmc_robot.feasibility")
    roots = {name.split(".")[0] for name in loaded}  # (argparse: numba loads it, so only the AST rule below)
    assert not roots & (OPTIONAL | {"pbsmc_apps"}), sorted(roots & (OPTIONAL | {"pbsmc_apps"}))


def test_the_apps_load_the_core_not_the_reverse() -> None:
    loaded = _loaded_after("import pbsmc_apps.cli")
    assert "pbsmc_robot" in loaded and "pbsmc_apps.commands" in loaded


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(module, at module level) for every import statement of ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    top = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, id(node) in top) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.module, id(node) in top))
    return found


@pytest.mark.parametrize("path", sorted(CORE.rglob("*.py")), ids=lambda p: str(p.relative_to(CORE)))
def test_core_module_imports_follow_the_layer_rule(path: Path) -> None:
    for module, top_level in _imports(path):
        root = module.split(".")[0]
        assert root not in FORBIDDEN, f"{path.relative_to(REPO)} imports {module}"
        assert not (top_level and root in OPTIONAL), f"{path.relative_to(REPO)} imports {module} at module level"


def test_the_rule_sees_a_violation(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("import matplotlib\n\ndef f():\n    from pbsmc_apps import cli\n")
    assert _imports(bad) == [("matplotlib", True), ("pbsmc_apps", False)]


def test_every_package_on_disk_is_listed_for_the_wheel() -> None:
    """A package missing from pyproject.toml's list is missing from `pip install .` (not from the tests' tree)."""
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    on_disk = {
        ".".join(init.parent.relative_to(REPO).parts)
        for root in ("pbsmc_robot", "pbsmc_apps")
        for init in (REPO / root).rglob("__init__.py")
    }
    assert on_disk <= listed, sorted(on_disk - listed)
