"""Every name the documentation's Python blocks import from the library exists where they import it from.

The blocks of README.md and docs/**/*.md are examples a user copies: each must parse, each
``from pbsmc_robot... import X`` (and ``pbsmc_apps``) must name a module that has X, and each
``pr.X`` (``import pbsmc_robot as pr``) must be a name of the top level. They are not run (most
need an arm's driver or minutes of simulation).
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

import pbsmc_robot

REPO = Path(__file__).resolve().parents[2]
PAGES = sorted([REPO / "README.md", *(REPO / "docs").rglob("*.md")])
BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


def python_blocks(page: Path) -> list[str]:
    return BLOCK.findall(page.read_text())


def test_the_pages_hold_python_blocks() -> None:
    assert sum(len(python_blocks(page)) for page in PAGES) >= 10


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_library_name_a_block_imports_exists(page: Path) -> None:
    missing = []
    for block in python_blocks(page):
        tree = ast.parse(block)  # a block that does not parse fails here
        aliases = {a.asname or a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names
                   if a.name == "pbsmc_robot"}  # fmt: skip
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in ("pbsmc_robot", "pbsmc_apps"):
                module = importlib.import_module(node.module or "")
                missing += [f"{node.module}.{a.name}" for a in node.names if not hasattr(module, a.name)
                            and not _is_module(f"{node.module}.{a.name}")]  # fmt: skip
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
                if not hasattr(pbsmc_robot, node.attr):
                    missing.append(f"pbsmc_robot.{node.attr}")
    assert missing == []


def _is_module(name: str) -> bool:
    try:
        importlib.import_module(name)
    except ImportError:
        return False
    return True
