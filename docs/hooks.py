"""mkdocs hooks: the pages that are made, not written, so they cannot drift.

- ``<!-- cli-reference -->``: the help of every ``sfc-viewer`` command, read from the argparse
  parsers themselves.
- ``<!-- readme -->``: the README, with its links made relative to ``docs/``, as the home page.
- ``<!-- scenario-reference -->``: every scenario key with its type and default (from the
  msgspec structs) and the error a bad value really gets (from ``parse_scenario``).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

MARK = "<!-- cli-reference -->"
README = "<!-- readme -->"
ROOT = Path(__file__).resolve().parents[1]


def _importable() -> None:
    """The package, and scenario_keys beside this file (at call time: mkdocstrings resets
    sys.path while it collects)."""
    for p in (ROOT, ROOT / "docs"):
        if str(p) not in sys.path:
            sys.path.insert(0, str(p))


def cli_reference() -> str:
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal; the page must not vary
    from app.cli.main import build_parser, subcommands

    parser = build_parser()
    parser.prog = "sfc-viewer"
    out = ["## sfc-viewer", "", "```text", parser.format_help().rstrip(), "```", ""]
    for name, (help_line, sub) in subcommands(parser).items():
        sub.prog = f"sfc-viewer {name}"
        out += [f"## sfc-viewer {name}", "", help_line, "",
                "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def on_page_markdown(markdown: str, page, config, files) -> str:
    _importable()
    if MARK in markdown:
        markdown = markdown.replace(MARK, cli_reference())
    if README in markdown:
        markdown = markdown.replace(README, readme_as_home())
    if SCENARIO_KEYS in markdown:
        markdown = markdown.replace(SCENARIO_KEYS, scenario_reference())
    return markdown


def readme_as_home() -> str:
    text = (ROOT / "README.md").read_text()
    return re.sub(r"\]\(docs/", "](", text)


SCENARIO_KEYS = "<!-- scenario-reference -->"
STRUCTS = {
    "ScenarioSpec": ("sfc_core.scenario", ""),
    "Obstacles": ("sfc_core.map.shapes", "obstacles."),
    "RandomSpec": ("sfc_core.map.shapes", "obstacles.random."),
    "GenerateSpec": ("sfc_core.map.generate", "obstacles.generate."),
    "RegionSpec": ("sfc_core.scenario", "regions[]."),
    "DynamicEntry": ("sfc_core.map.dynamic", "dynamic[]."),
}


def struct_fields(name: str) -> dict[str, tuple[str, str]]:
    """field -> (its type, its default) as msgspec sees the struct."""
    import importlib

    import msgspec

    cls = getattr(importlib.import_module(STRUCTS[name][0]), name)
    out = {}
    for f in msgspec.inspect.type_info(cls).fields:
        kind = _type_name(f.type)
        if f.required:
            default = "required"
        elif f.default_factory is not msgspec.NODEFAULT:
            default = json_default(f.default_factory())
        elif f.default is msgspec.UNSET or f.default is msgspec.NODEFAULT:
            default = "–"
        else:
            default = "null" if f.default is None else json_default(f.default)
        out[f.encode_name] = (kind, default)
    return out


def json_default(value) -> str:
    import json

    import msgspec

    try:
        return json.dumps(msgspec.to_builtins(value))
    except TypeError:
        return "–"


def _type_name(t) -> str:
    import msgspec.inspect as mi

    if isinstance(t, mi.UnionType):
        names = list(dict.fromkeys(
            _type_name(x) for x in t.types if not isinstance(x, (mi.NoneType,))
            and type(x).__name__ != "UnsetType"))
        nullable = any(isinstance(x, mi.NoneType) for x in t.types)
        return " or ".join(names) + (" or null" if nullable else "")
    simple = {mi.StrType: "string", mi.IntType: "integer", mi.FloatType: "number",
              mi.BoolType: "boolean"}
    for k, v in simple.items():
        if isinstance(t, k):
            return v
    if isinstance(t, (mi.ListType, mi.VarTupleType)):
        item = _type_name(t.item_type)
        return f"list of ({item})" if " or " in item else f"list of {item}"
    if isinstance(t, mi.TupleType):
        return "[" + ", ".join(_type_name(x) for x in t.item_types) + "]"
    if isinstance(t, mi.StructType):
        return "object"
    return type(t).__name__.removesuffix("Type").lower()


def bad_value_error(patch: dict) -> str:
    """The one line a bad value really gets (paths made relative to the scenario's folder)."""
    import json
    import tempfile

    from scenario_keys import BASE
    from sfc_core.scenario import ScenarioError, parse_scenario

    with tempfile.TemporaryDirectory() as tmp:
        try:
            parse_scenario(json.dumps({**BASE, **patch}), base_dir=tmp)
        except ScenarioError as e:
            return str(e).replace(str(Path(tmp).resolve()) + "/", "").replace(tmp + "/", "")
    raise AssertionError(f"{patch} is accepted: it is no example of a bad value")


def scenario_reference() -> str:
    from scenario_keys import KEYS

    out = []
    for struct in STRUCTS:
        prefix = STRUCTS[struct][1]
        fields = struct_fields(struct)
        out += [f"### `{prefix.rstrip('.') or 'the top level'}`", "",
                "| key | type | default | what it is, bounds | a bad value gets |",
                "|---|---|---|---|---|"]
        for s, key, what, patch in KEYS:
            if s != struct:
                continue
            kind, default = fields[key]
            err = bad_value_error(patch).replace("|", "\\|")
            out.append(f"| `{key}` | {kind} | `{default}` | {what} | `{err}` |")
        out.append("")
    return "\n".join(out)
