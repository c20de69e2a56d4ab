"""The package's modules import each other without cycles, and the names
that ``motes`` exports stay what they are whatever was imported.

The import graph is read from the source with ``ast``: an edge from module
M to every ``motes`` module an ``import`` statement in M loads, including
the packages above the target that are not above M (importing
``motes.scene.models`` runs ``motes/scene/__init__.py`` first). Imports
under ``if TYPE_CHECKING:`` are never executed and are left out. Two
graphs are checked: the imports a module runs when it is loaded (at module
level), and those plus the imports inside functions (lazy, run on first
use). ``importlib.import_module`` with a computed name (the lazy names of
``motes/__init__.py``) is not seen; the second test covers what it loads.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import motes

PACKAGE = Path(motes.__file__).resolve().parent


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()
COMPILED = {"motes._motes"}  # the extension: it imports nothing of the package
RUNS = {"motes.__main__"}  # runs the command line when imported


def _is_module(name: str) -> bool:
    return name in MODULES or name in COMPILED


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(module: str, path: Path, lazy: bool) -> set[str]:
    """The motes modules that ``module`` imports (module level, or every level)."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    found: set[str] = set()

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for orelse in child.orelse:
                    visit(orelse, in_function)
                continue
            inner = in_function or isinstance(
                child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
            )
            if isinstance(child, (ast.Import, ast.ImportFrom)) and (lazy or not inner):
                found.update(_targets(module, is_package, child))
            visit(child, inner)

    visit(tree, False)
    found.discard(module)
    return found


def _targets(module: str, is_package: bool, node: ast.Import | ast.ImportFrom) -> set[str]:
    names: list[str] = []
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            parts = module.split(".")
            keep = len(parts) - node.level + (1 if is_package else 0)
            base = ".".join(parts[:keep] + ([base] if base else []))
        for a in node.names:
            sub = f"{base}.{a.name}"
            names.append(sub if _is_module(sub) else base)
    out = set()
    own = module.split(".")
    for name in names:
        if name != "motes" and not name.startswith("motes."):
            continue
        parts = name.split(".")
        for end in range(1, len(parts) + 1):
            target = ".".join(parts[:end])
            if target == module or not _is_module(target):
                continue
            # a package above the importer is being loaded already: passing
            # through it is no edge (importing a name from it is one)
            if end < len(parts) and own[:end] == parts[:end]:
                continue
            out.add(target)
    return out


def _graph(lazy: bool) -> dict[str, set[str]]:
    return {m: _imports(m, p, lazy) for m, p in MODULES.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` (a list of modules, the first repeated last), or None."""
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def walk(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                return path[path.index(n) :] + [n]
            if n not in state:
                found = walk(n)
                if found:
                    return found
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            found = walk(m)
            if found:
                return found
    return None


def test_the_checker_finds_a_cycle_and_reads_the_edges():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    graph = _graph(lazy=False)
    assert {"motes.scene.models", "motes.scene.document"} <= graph["motes.scene.problems"]
    assert "motes.scene" in graph["motes.viewer.session"]  # Scene, at module level
    assert "motes.scene" not in graph["motes.scene.compile"]  # only for type checks
    assert "motes.bench" in _graph(lazy=True)["motes.cli"]  # inside _bench
    assert "motes.bench" not in graph["motes.cli"]


@pytest.mark.parametrize("lazy", [False, True], ids=["module level", "with lazy imports"])
def test_the_package_has_no_import_cycle(lazy):
    graph = _graph(lazy)
    assert len(graph) >= 30, sorted(graph)
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle or [])


def test_every_module_imports_on_its_own():
    """Each module, first in a fresh interpreter: no order of imports needed."""
    names = [m for m in MODULES if m not in RUNS and not m.startswith("motes.bench.peer_")]
    names.append("motes.bench.peer_numpy")
    code = "import importlib, sys\nfor name in sys.argv[1:]:\n    importlib.import_module(name)\n"
    for name in names:
        r = subprocess.run(
            [sys.executable, "-c", code, name], capture_output=True, text=True, timeout=60
        )
        assert r.returncode == 0, f"{name}: {r.stderr[-600:]}"


def test_the_names_motes_exports_survive_importing_every_module():
    # a subpackage would replace the attribute of the same name (motes.bake is a function)
    for info in pkgutil.walk_packages(motes.__path__, "motes."):
        if info.name not in RUNS and not info.name.startswith("motes.bench.peer_"):
            importlib.import_module(info.name)
    from motes.bakes import reader, systems, writer
    from motes.scene import Scene
    from motes.viewer import server

    assert motes.bake is systems.bake and motes.resume is writer.resume
    assert motes.open_bake is reader.open_bake and motes.Bake is reader.Bake
    assert motes.view is server.view and motes.Scene is Scene
    assert callable(motes.export) and motes.export.__module__ == "motes._export"
    for name in motes.__all__:
        assert getattr(motes, name) is not None, name
