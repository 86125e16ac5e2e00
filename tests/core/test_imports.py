"""The core's layering: no import cycle in sfc_core (counting imports inside functions,
which once hid one between handover, mosaic and runner), the planner's and the kernels'
private names stay in their modules, and the strategy names load without numba."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from helpers import ROOT

MINE = ("sfc_core.planner", "sfc_core.kernels", "sfc_core.strategies", "sfc_core.grid")


def _modules(package: str) -> dict[str, Path]:
    out = {}
    for f in (ROOT / package).rglob("*.py"):
        rel = f.relative_to(ROOT).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = f
    return out


def _run_time_nodes(tree: ast.AST):
    """Every node but those under ``if TYPE_CHECKING:`` (annotations only: never run, so
    they cannot make an import order matter)."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))


def _imports(name: str, path: Path):
    """(module imported, names taken from it) for every import in the file."""
    is_pkg = path.name == "__init__.py"
    for node in _run_time_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, []
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")[: len(name.split(".")) - (not is_pkg) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            yield mod, [a.name for a in node.names]


def _graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {m: set() for m in mods}
    for m, path in mods.items():
        for mod, names in _imports(m, path):
            for target in [mod, *(f"{mod}.{n}" for n in names)]:
                while target and target not in mods:
                    target = target.rpartition(".")[0]
                if target and target != m:
                    edges[m].add(target)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected parts with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_sees_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_sfc_core_has_no_import_cycle():
    edges = _graph(_modules("sfc_core"))
    assert "sfc_core.grid" in edges["sfc_core.planner.handover"]  # the graph sees imports
    assert _cycles(edges) == []


def test_no_private_name_of_the_planner_or_kernels_is_imported_elsewhere():
    bad = []
    for package in ("sfc_core", "app", "tests", "benchmarks"):
        for m, path in _modules(package).items():
            for mod, names in _imports(m, path):
                if mod and mod.startswith(MINE) and not mod.startswith(m):
                    bad += [(m, mod, n) for n in names if n.startswith("_")]
    assert bad == []


def test_the_strategy_names_load_without_numba():
    code = "import sys, sfc_core.strategies; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "False"
