"""The app's layering, read from the source with ``ast``: no module of app/ uses a private
(underscore) name that another module of app/ or sfc_core defines, whether imported
(``from .x import _y``), reached through a module (``x._y``), inherited (``self._y`` for a
member only a base class in another module defines) or reached on another module's object
(``self.tab._y``); viser's own private attributes are allowed only with a comment saying
why; and app/session/, app/scene/ and sfc_core/ never import viser, sfc_core never app."""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

from helpers import ROOT

PACKAGES = ("app", "sfc_core")


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _modules(package: str, root: Path = ROOT) -> dict[str, Path]:
    out = {}
    for f in sorted((root / package).rglob("*.py")):
        rel = f.relative_to(root).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = f
    return out


def _absolute(name: str, path: Path, node: ast.ImportFrom) -> str:
    """The module an ``from ... import`` names, relative levels resolved."""
    if not node.level:
        return node.module or ""
    is_pkg = path.name == "__init__.py"
    parts = name.split(".")
    base = parts[: len(parts) - (not is_pkg) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _type_checking_only(tree: ast.Module) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:`` (never run)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                out |= {id(n) for n in ast.walk(sub)}
    return out


@dataclass
class Module:
    name: str
    path: Path
    tree: ast.Module
    lines: list[str]
    top: set[str] = field(default_factory=set)  # private names defined at module level
    members: set[str] = field(default_factory=set)  # private members of its classes
    modules: dict[str, str] = field(default_factory=dict)  # local name -> module it binds


def _read(name: str, path: Path, known: set[str]) -> Module:
    text = path.read_text()
    tree = ast.parse(text)
    m = Module(name, path, tree, text.splitlines())
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            m.top.add(node.name)
        for t in (node.targets if isinstance(node, ast.Assign) else
                  [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []):
            m.top |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        for node in cls.body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                m.members.add(node.name)
            for t in (node.targets if isinstance(node, ast.Assign) else
                      [node.target] if isinstance(node, ast.AnnAssign) else []):
                m.members |= {n.id for n in ast.walk(t) if isinstance(n, ast.Name)}
        for node in ast.walk(cls):  # self._x = ... in its methods
            for t in (node.targets if isinstance(node, ast.Assign) else
                      [node.target] if isinstance(node, (ast.AnnAssign, ast.AugAssign)) else []):
                for a in ast.walk(t):
                    if isinstance(a, ast.Attribute) and isinstance(a.value, ast.Name) \
                            and a.value.id in ("self", "cls"):
                        m.members.add(a.attr)
    m.top = {n for n in m.top if _private(n)}
    m.members = {n for n in m.members if _private(n)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.asname:
                    m.modules[a.asname] = a.name
                else:
                    m.modules[a.name.split(".")[0]] = a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(name, path, node)
            for a in node.names:
                if f"{base}.{a.name}" in known:
                    m.modules[a.asname or a.name] = f"{base}.{a.name}"
    return m


def _dotted_module(expr: ast.expr, m: Module, known: set[str]) -> str | None:
    """The module of ours an expression names (``timeline``, ``sfc_core.grid``), or None."""
    if isinstance(expr, ast.Name):
        mod = m.modules.get(expr.id)
        return mod if mod in known else None
    if isinstance(expr, ast.Attribute):
        base = _dotted_module(expr.value, m, known) or (
            m.modules.get(expr.value.id) if isinstance(expr.value, ast.Name) else None)
        if base and f"{base}.{expr.attr}" in known:
            return f"{base}.{expr.attr}"
    return None


def _commented(m: Module, line: int) -> bool:
    """A comment on the line (or its statement's line just above) says why."""
    here = m.lines[line - 1]
    above = m.lines[line - 2].strip() if line > 1 else ""
    return "#" in here or above.startswith("#")


def _accesses(tree: ast.Module):
    """(node, object expression or None, private name) for ``x._y`` and
    ``getattr(x, "_y")`` (and hasattr, setattr)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            yield node, node.value, node.attr
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                and node.func.id in ("getattr", "hasattr", "setattr") and len(node.args) >= 2 \
                and isinstance(node.args[1], ast.Constant) \
                and isinstance(node.args[1].value, str) and _private(node.args[1].value):
            yield node, node.args[0], node.args[1].value


def find_private_uses(root: Path = ROOT, check: tuple[str, ...] = ("app",)) -> list[str]:
    """Every use, in the packages ``check``, of a private name that another module of
    app/ or sfc_core defines, and every uncommented use of a foreign private attribute."""
    paths = {k: v for p in PACKAGES for k, v in _modules(p, root).items()}
    known = set(paths)
    mods = {k: _read(k, v, known) for k, v in paths.items()}
    owners: dict[str, set[str]] = {}  # private member -> modules whose classes define it
    for m in mods.values():
        for n in m.members:
            owners.setdefault(n, set()).add(m.name)
    ours = set(owners) | {n for m in mods.values() for n in m.top}
    bad = []
    for m in mods.values():
        if not m.name.startswith(check):
            continue
        where = f"{m.path.relative_to(root)}"
        for node in ast.walk(m.tree):
            if isinstance(node, ast.ImportFrom):
                base = _absolute(m.name, m.path, node)
                if base in known and base != m.name:
                    bad += [f"{where}:{node.lineno}: from {base} import {a.name}"
                            for a in node.names if _private(a.name)]
                elif base.startswith(PACKAGES) and _private(base.rpartition(".")[2]):
                    bad.append(f"{where}:{node.lineno}: imports the private module {base}")
                elif not base.startswith(PACKAGES) and not _commented(m, node.lineno) and (
                        any(_private(p) for p in base.split("."))
                        or any(_private(a.name) for a in node.names)):
                    bad.append(f"{where}:{node.lineno}: from {base} import "
                               f"{', '.join(a.name for a in node.names)}"
                               "  (a library's private: say why in a comment)")
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if not any(_private(p) for p in a.name.split(".")):
                        continue
                    if a.name.startswith(PACKAGES):
                        bad.append(f"{where}:{node.lineno}: import {a.name}")
                    elif not _commented(m, node.lineno):
                        bad.append(f"{where}:{node.lineno}: import {a.name}"
                                   "  (a library's private: say why in a comment)")
        for node, obj, name in _accesses(m.tree):
            line = f"{where}:{node.lineno}: {ast.unparse(node)}"
            mod = _dotted_module(obj, m, known)
            if mod is not None:
                if mod != m.name:
                    bad.append(line)
                continue
            mine = name in m.members or name in m.top
            if isinstance(obj, ast.Name) and obj.id in ("self", "cls"):
                if not mine and name in owners:  # a base class's private, inherited
                    bad.append(line)
            elif name in owners and not mine:  # another module's object
                bad.append(line)
            elif name not in ours and not _commented(m, node.lineno):
                bad.append(line + "  (a library's private: say why in a comment)")
    return sorted(set(bad))


def viser_imports(root: Path = ROOT) -> list[str]:
    """Modules of app/session, app/scene or sfc_core that import viser when run (imports
    under ``if TYPE_CHECKING:`` do not run), and modules of sfc_core that import app."""
    bad = []
    for package, banned in (("app/session", ("viser",)), ("app/scene", ("viser",)),
                            ("sfc_core", ("viser", "app"))):
        for name, path in _modules(package, root).items():
            tree = ast.parse(path.read_text())
            skip = _type_checking_only(tree)
            for node in ast.walk(tree):
                if id(node) in skip:
                    continue
                if isinstance(node, ast.Import):
                    targets = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    targets = [_absolute(name.replace("/", "."), path, node)]
                else:
                    continue
                bad += [f"{path.relative_to(root)}:{node.lineno}: imports {t}" for t in targets
                        if t.split(".")[0] in banned]
    return sorted(bad)


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    for p in PACKAGES:
        (tmp_path / p).mkdir(exist_ok=True)
    return tmp_path


def test_the_checker_sees_each_kind_of_private_use(tmp_path):
    root = _tree(tmp_path, {
        "app/__init__.py": "",
        "app/base.py": ("_LIMIT = 3\n"
                        "def _helper(): pass\n"
                        "class Base:\n"
                        "    def _hook(self): pass\n"
                        "    def __init__(self): self._state = 1\n"),
        "app/user.py": ("from .base import _helper, Base\n"
                        "from . import base\n"
                        "import app.base\n"
                        "class User(Base):\n"
                        "    def __init__(self, other):\n"
                        "        self.other = other\n"
                        "        self._mine = 0\n"
                        "    def run(self):\n"
                        "        self._hook()\n"
                        "        self.other._state\n"
                        "        getattr(self.other, '_state')\n"
                        "        self._mine\n"
                        "        base._LIMIT\n"
                        "        app.base._LIMIT\n"
                        "        self.other.handle._impl\n"
                        "        # viser keeps it private\n"
                        "        self.other.handle._data = 1\n"
                        "        from viser import _messages\n"
                        "        import viser._gui_handles  # its handle's type\n"),
        "sfc_core/__init__.py": "",
    })
    found = find_private_uses(root)
    assert found == sorted([
        "app/user.py:1: from app.base import _helper",
        "app/user.py:9: self._hook",
        "app/user.py:10: self.other._state",
        "app/user.py:11: getattr(self.other, '_state')",
        "app/user.py:13: base._LIMIT",
        "app/user.py:14: app.base._LIMIT",
        "app/user.py:15: self.other.handle._impl  (a library's private: say why in a comment)",
        "app/user.py:18: from viser import _messages  (a library's private: say why in a comment)",
    ])


def test_the_checker_sees_viser_imported_where_it_must_not_be(tmp_path):
    root = _tree(tmp_path, {
        "app/scene/view.py": ("from typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n"
                              "    import viser\n"
                              "def f():\n"
                              "    from viser import ViserServer\n"),
        "app/gui/panel.py": "import viser\n",
        "sfc_core/grid.py": "from app.session import Controller\n",
    })
    assert viser_imports(root) == ["app/scene/view.py:5: imports viser",
                                   "sfc_core/grid.py:1: imports app.session"]


def test_no_module_of_app_uses_another_modules_private_name():
    assert find_private_uses() == []


def test_session_scene_and_core_never_import_viser_and_core_never_imports_app():
    assert viser_imports() == []
