"""The docs' "The code" page (docs/architecture.md) matches the tree: one line per module,
no module left out, no line about a module that is gone."""

from __future__ import annotations

import re

from helpers import ROOT

PACKAGES = ("sfc_core", "app")


def _section() -> str:
    text = (ROOT / "docs" / "architecture.md").read_text()
    assert text.startswith("# The code"), 'docs/architecture.md is not the "The code" page'
    return text


def _named() -> list[str]:
    return re.findall(r"^\s*- `([\w/.]+)`", _section(), flags=re.M)


def _modules() -> set[str]:
    out = set()
    for pkg in PACKAGES:
        for p in (ROOT / pkg).rglob("*.py"):
            rel = p.relative_to(ROOT)
            if "__pycache__" in rel.parts:
                continue
            # a package's __init__ is its folder's line
            out.add(f"{rel.parent}/" if p.name == "__init__.py" else str(rel))
    return out


def test_every_module_has_its_line():
    missing = sorted(_modules() - set(_named()))
    assert not missing, f'modules not in docs/architecture.md: {missing}'


def test_every_line_names_a_module_that_exists():
    gone = sorted(n for n in _named() if not (ROOT / n).exists())
    assert not gone, f'"The code" names what is not in the tree: {gone}'
    twice = sorted({n for n in _named() if _named().count(n) > 1})
    assert not twice, f'"The code" names these twice: {twice}'
