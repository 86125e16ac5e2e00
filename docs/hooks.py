"""mkdocs hooks: the pages that are made, not written, so they cannot drift.

- ``<!-- cli-reference -->``: the help of every ``sfc-viewer`` command, read from the argparse
  parsers themselves.
- ``<!-- readme -->``: the README, with its links made relative to ``docs/``, as the home page.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

MARK = "<!-- cli-reference -->"
README = "<!-- readme -->"
ROOT = Path(__file__).resolve().parents[1]


def cli_reference() -> str:
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal; the page must not vary
    sys.path.insert(0, str(ROOT))
    from app.cli.main import build_parser

    parser = build_parser()
    parser.prog = "sfc-viewer"
    out = ["## sfc-viewer", "", "```text", parser.format_help().rstrip(), "```", ""]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                sub.prog = f"sfc-viewer {name}"
                out += [f"## sfc-viewer {name}", "", helps.get(name) or "", "",
                        "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if MARK in markdown:
        markdown = markdown.replace(MARK, cli_reference())
    if README in markdown:
        markdown = markdown.replace(README, readme_as_home())
    return markdown


def readme_as_home() -> str:
    text = (ROOT / "README.md").read_text()
    return re.sub(r"\]\(docs/", "](", text)
