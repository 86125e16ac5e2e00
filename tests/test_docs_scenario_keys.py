"""The scenario format's reference (docs/scenarios.md, made from docs/scenario_keys.py) has a
row for every field of the structs that read a scenario file, and every row's bad value is
refused with one line that names its key."""

from __future__ import annotations

import sys

import pytest

from helpers import ROOT

sys.path.insert(0, str(ROOT / "docs"))

import hooks  # noqa: E402  (docs/hooks.py, the mkdocs hook that makes the page)
from scenario_keys import KEYS  # noqa: E402

hooks._importable()


def test_every_field_of_every_struct_has_a_row():
    rows = {(s, k) for s, k, _, _ in KEYS}
    fields = {(s, f) for s in hooks.STRUCTS for f in hooks.struct_fields(s)}
    missing = sorted(fields - rows)
    assert not missing, f"scenario keys with no row in docs/scenario_keys.py: {missing}"
    gone = sorted(rows - fields)
    assert not gone, f"rows in docs/scenario_keys.py for keys that are gone: {gone}"


@pytest.mark.parametrize("struct,key,patch", [(s, k, p) for s, k, _, p in KEYS],
                         ids=[f"{s}.{k}" for s, k, _, _ in KEYS])
def test_each_bad_value_gets_one_line_naming_its_key(struct, key, patch):
    err = hooks.bad_value_error(patch)
    assert "\n" not in err
    assert key in err.split(":", 1)[0], f"{err!r} does not name {key}"


def test_the_page_is_built_from_them():
    page = (ROOT / "docs" / "scenarios.md").read_text()
    assert hooks.SCENARIO_KEYS in page
    table = hooks.scenario_reference()
    for _, key, _, _ in KEYS:
        assert f"| `{key}` |" in table
