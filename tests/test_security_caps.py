"""docs/security.md's table of caps says each number its constant holds (issue 25): a
changed cap without its doc, or a doc row naming no constant, fails here."""

from __future__ import annotations

import importlib
import re

from helpers import ROOT

ROW = re.compile(r"^\| (?P<what>[^|]+) \| (?P<number>[^|]+) \| `(?P<const>[\w.]+)` \|$")


def rows() -> list[dict]:
    text = (ROOT / "docs" / "security.md").read_text()
    table = text.split("## Every cap, with its number", 1)[1]
    return [m.groupdict() for line in table.splitlines() if (m := ROW.match(line.strip()))]


def shown(value) -> list[str]:
    """How the table may write a value: an int with thousands separators, a float as
    ``%g``, a pair as ``lo .. hi``, seconds as "every N s"."""
    if isinstance(value, tuple):
        return [f"{value[0]:g} .. {value[1]:g}"]
    if isinstance(value, float):
        return [f"{value:g}", f"every {value:g} s"]
    return [f"{value:,}"]


def test_the_table_lists_the_caps_with_their_numbers() -> None:
    found = rows()
    assert len(found) >= 30
    for row in found:
        module, _, name = row["const"].rpartition(".")
        value = getattr(importlib.import_module(module), name)
        forms = shown(value)
        assert any(row["number"].startswith(f) for f in forms), \
            (row["const"], value, row["number"])
