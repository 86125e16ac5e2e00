"""The app's layering (issue 23): three front ends, the command line (``app.cli``), the viewer
(``app.viewer``, ``app.gui``) and the notebook API (``app.share``), over one pipeline
(``app.pipeline``, ``app.session``, ``app.scene`` and the rest of ``app``).  A front end
imports no other front end, and nothing below them imports any front end.  Every import is
counted, those inside functions too (the record and trajectory pipelines hid there).

One import crosses by design: the command line's ``serve`` (also the bare ``sfc-viewer``)
starts the viewer.  It is the launcher, not shared code, and it is allowed in ``cmd_serve``
only."""

from __future__ import annotations

import ast
from pathlib import Path

from helpers import ROOT

FRONT_ENDS = {"cli": ("app.cli",), "viewer": ("app.viewer", "app.gui", "app.classroom"),
              "notebook": ("app.share",)}
# (importing module, function it is in, front end imported): the launcher above
ALLOWED = {("app.cli.commands", "cmd_serve", "viewer")}


def _modules() -> dict[str, Path]:
    out = {}
    for f in (ROOT / "app").rglob("*.py"):
        rel = f.relative_to(ROOT).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = f
    return out


def _front(module: str) -> str | None:
    for name, prefixes in FRONT_ENDS.items():
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return name
    return None


def imports(name: str, path: Path) -> list[tuple[str, str]]:
    """(module imported, the function it is imported in, or "") for every import in the
    file; relative imports resolved, ``from app import share`` read as ``app.share``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: list[tuple[str, str]] = []

    def visit(node: ast.AST, func: str) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            func = node.name
        if isinstance(node, ast.Import):
            out.extend((a.name, func) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((mod, func))
            out.extend((f"{mod}.{a.name}", func) for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child, func)

    visit(tree, "")
    return out


def crossings() -> list[str]:
    """Every import from one layer into a front end it may not reach."""
    bad = []
    for name, path in sorted(_modules().items()):
        mine = _front(name)
        for mod, func in imports(name, path):
            theirs = _front(mod)
            if theirs is None or theirs == mine:
                continue
            if (name, func, theirs) in ALLOWED:
                continue
            where = f"{name}.{func}" if func else name
            bad.append(f"{where} imports {mod} ({mine or 'below the front ends'} -> {theirs})")
    return bad


def test_no_front_end_imports_another_and_nothing_below_imports_one():
    assert crossings() == []


def test_the_three_front_ends_call_the_one_pipeline():
    """The replay pipeline has all three callers, the record pipeline both of its own."""
    mods = _modules()

    def users(target: str) -> set[str]:
        out = set()
        for name, path in mods.items():
            if any(m == target or m.startswith(target + ".") for m, _ in imports(name, path)):
                front = _front(name)
                if front:
                    out.add(front)
        return out

    assert users("app.pipeline.replay") == {"cli", "viewer", "notebook"}
    assert users("app.pipeline.record") == {"cli", "viewer"}
    assert users("app.pipeline.documents") >= {"cli"}


def test_the_check_sees_a_crossing(tmp_path):
    """The walker finds an import inside a function and a relative one (what hid the old
    crossings), so the test above can fail."""
    f = tmp_path / "record_button.py"
    f.write_text("from __future__ import annotations\n"
                 "def go():\n    from ..cli.record import record_run\n"
                 "from app import share\n")
    got = imports("app.gui.record_button", f)
    assert ("app.cli.record", "go") in got
    assert ("app.share", "") in got
