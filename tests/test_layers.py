"""Lower layers never import higher ones (DESIGN.md section 6), and no modules import each other.

Every import counts: at module level, inside functions (lazy) and under ``TYPE_CHECKING``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "cablerobot"

#: rank of each subpackage; a module may import only from packages of lower or equal rank. ``deploy``
#: (the C export, ``cablerobot export-c``) sits on top of the library, below the command line only
RANK = {
    "errors": 0, "_validation": 0, "data": 0, "_ccore": 0, "core_c": 0, "atomic": 0, "output_folder": 0,
    "_memory": 0,
    "model": 1, "kinematics": 2,
    "statics": 3, "motion": 3,
    "analysis": 4, "control": 4, "simulation": 5, "studies": 6, "viz": 6, "deploy": 7, "cli": 8,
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


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


#: every module of the package by dotted name (packages by their ``__init__``)
ALL_MODULES = {_module_name(p): p for p in SRC.rglob("*.py")}
#: import cycles that are known and still to be broken: each a sorted tuple of its modules. A cycle
#: not listed fails the test; a listed one that is gone fails it too (remove it from here then)
KNOWN_CYCLES: set[tuple[str, ...]] = set()


def _module_imports(name: str, path: Path) -> set[str]:
    """The package's modules ``name`` imports: ``from P import M`` of a submodule ``M`` counts as
    ``P.M`` (not ``P``); the top-level ``cablerobot`` (the facade re-exporting the API, read for
    ``__version__``) is left out."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text("utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = {f"{node.module}.{a.name}" for a in node.names} & ALL_MODULES.keys()
            found |= subs or {node.module}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
    return {m for m in found if m in ALL_MODULES and m not in (name, "cablerobot")}


def _cycles(graph: dict[str, set[str]]) -> set[tuple[str, ...]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: set[tuple[str, ...]] = set()

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.add(tuple(sorted(comp)))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles():
    graph = {name: _module_imports(name, path) for name, path in ALL_MODULES.items() if name != "cablerobot"}
    found = _cycles(graph)
    new, gone = sorted(found - KNOWN_CYCLES), sorted(KNOWN_CYCLES - found)
    assert new == [], f"modules importing each other: {new}"
    assert gone == [], f"no longer a cycle, remove from KNOWN_CYCLES: {gone}"


def _imports_of(tmp_path: Path, text: str) -> set[str]:
    path = tmp_path / "mod.py"
    path.write_text(text, encoding="utf-8")
    return _module_imports("mod", path)


def test_cycle_finder_sees_lazy_and_type_checking_imports(tmp_path):
    """The finder counts an import inside a function and one under ``TYPE_CHECKING`` (the shape of the
    cycle controllers <-> _cstep had), and ``from P import M`` as the submodule ``P.M``."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}) == {("a", "b", "c")}
    lazy = "def f():\n    from cablerobot.control._cstep import CStep\n"
    assert _imports_of(tmp_path, lazy) == {"cablerobot.control._cstep"}
    typing_only = (
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from cablerobot.control.controllers import StdController\n"
    )
    assert _imports_of(tmp_path, typing_only) == {"cablerobot.control.controllers"}
    both = "from cablerobot import _ccore, control\nimport cablerobot\n"
    assert _imports_of(tmp_path, both) == {"cablerobot._ccore", "cablerobot.control"}


def test_deploy_is_imported_by_the_cli_only():
    users = sorted(
        name for name, path in ALL_MODULES.items()
        if not name.startswith(("cablerobot.deploy", "cablerobot.cli")) and name != "cablerobot"
        and any(m.startswith("cablerobot.deploy") for m in _module_imports(name, path))
    )  # fmt: skip
    assert users == []
