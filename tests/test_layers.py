"""Lower layers never import higher ones (DESIGN.md section 6)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "cablerobot"

#: rank of each subpackage; a module may import only from packages of lower or equal rank
RANK = {
    "errors": 0, "_validation": 0, "data": 0, "_ccore": 0, "core_c": 0, "model": 1, "kinematics": 2,
    "statics": 3,
    "analysis": 4, "control": 4, "simulation": 5, "studies": 6, "viz": 6, "cli": 7,
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text("utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            if parts[0] == "cablerobot" and len(parts) > 1:
                found.add(parts[1])
    return found


MODULES = sorted(p for p in SRC.rglob("*.py") if p.parent != SRC or p.name != "__init__.py")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_upward_imports(path: Path) -> None:
    rel = path.relative_to(SRC)
    own = rel.parts[0].removesuffix(".py")
    if own not in RANK:
        pytest.fail(f"{rel}: package {own!r} has no rank in tests/test_layers.py")
    upward = sorted(p for p in _imports(path) if RANK.get(p, -1) > RANK[own])
    assert not upward, f"{rel} ({own}) imports higher layers {upward}"
