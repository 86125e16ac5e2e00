"""Every "N random ..." figure the docs give names its test, and that test runs N cases.

The docs are README.md and docs/**/*.md.  A claim is a number followed, within two words,
by "random" or "hypothesis" ("2,000 random schedules", "7,200 hypothesis mutations"); "N+"
means at least N.  Its test is the first test named in backquotes after it in the same
paragraph (``tests/....py::test_name``, or a file ``tests/....py``: all of its tests), else
the last one named before it.  A test backs its figure by calling ``helpers.claim(count)``
with the number of cases it actually ran.

The quick check reads the docs and the test sources: every claim names a test that exists
and calls ``claim``.  The full check runs the named tests in a child pytest with
$SFC_README_CLAIMS set, sums what each test (all its parametrisations) reported, and
compares that with the figure.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers import CLAIMS_ENV, ROOT

CLAIM = re.compile(r"(?<![\w.,])(\d{1,3}(?:,\d{3})+|\d+)(\+?)\s+(?:[\w-]+\s+){0,2}?"
                   r"(?:random|hypothesis)\b")
TEST_REF = re.compile(r"`(tests/[\w/]+\.py)(?:::(\w+))?`")


@dataclass(frozen=True)
class Claim:
    doc: str  # the file, relative to the root
    line: int
    text: str  # the words of the claim, as written
    count: int
    at_least: bool
    path: str | None  # the test file named (None: no test named)
    name: str | None  # the test function (None: every test of the file)

    @property
    def node(self) -> str:
        return f"{self.path}::{self.name}" if self.name else str(self.path)

    def where(self) -> str:
        return f"{self.doc}:{self.line}: {self.text!r}"


def doc_files() -> list[Path]:
    docs = ROOT / "docs"
    return [ROOT / "README.md", *sorted(docs.rglob("*.md") if docs.is_dir() else [])]


def _paragraphs(text: str):
    """(first line number, text) of each paragraph: blank lines and list items split them;
    fenced code is left out."""
    start, lines, fenced = 1, [], False
    for i, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        item = re.match(r"\s*(?:[-*]|\d+\.)\s", line) is not None
        if not line.strip() or item:
            if lines:
                yield start, "\n".join(lines)
            start, lines = i, []
        if line.strip():
            if not lines:
                start = i
            lines.append(line)
    if lines:
        yield start, "\n".join(lines)


def claims() -> list[Claim]:
    out = []
    for doc in doc_files():
        rel = str(doc.relative_to(ROOT))
        for first, para in _paragraphs(doc.read_text(encoding="utf-8")):
            refs = list(TEST_REF.finditer(para))
            for m in CLAIM.finditer(para):
                after = [r for r in refs if r.start() >= m.end()]
                before = [r for r in refs if r.end() <= m.start()]
                ref = after[0] if after else before[-1] if before else None
                out.append(Claim(rel, first + para.count("\n", 0, m.start()),
                                 " ".join(m.group(0).split()), int(m.group(1).replace(",", "")),
                                 m.group(2) == "+", ref and ref.group(1),
                                 ref and ref.group(2)))
    return out


def _calls_claim(fn: ast.AST) -> bool:
    return any(isinstance(n, ast.Call) and getattr(n.func, "id", None) == "claim"
               for n in ast.walk(fn))


def _tests_of(path: str) -> dict[str, ast.FunctionDef]:
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
    return {n.name: n for n in tree.body
            if isinstance(n, ast.FunctionDef) and n.name.startswith("test_")}


def test_the_docs_make_claims():
    """The check is looking at the docs it should (a regex gone wrong finds nothing)."""
    found = claims()
    assert len(found) >= 8, [c.where() for c in found]
    assert any(c.doc == "README.md" for c in found) or (ROOT / "docs").is_dir()


def test_every_claim_names_a_test_that_reports_its_count():
    problems = []
    for c in claims():
        if c.path is None:
            problems.append(f"{c.where()} names no test (`tests/...py::test_name`)")
            continue
        if not (ROOT / c.path).is_file():
            problems.append(f"{c.where()} names {c.path}, which does not exist")
            continue
        tests = _tests_of(c.path)
        if c.name is not None and c.name not in tests:
            problems.append(f"{c.where()} names {c.node}, which does not exist")
        elif c.name is not None and not _calls_claim(tests[c.name]):
            problems.append(f"{c.where()}: {c.node} never calls helpers.claim(count)")
        elif c.name is None and not any(_calls_claim(f) for f in tests.values()):
            problems.append(f"{c.where()}: no test of {c.path} calls helpers.claim(count)")
    assert not problems, "\n".join(problems)


@pytest.mark.subprocess
def test_the_named_tests_run_the_counts_the_docs_give(tmp_path):
    """Runs every test a claim names (a child pytest: minutes of property tests) and holds
    each figure to the count the test reported.  A session that runs all those tests itself
    (``make test``) skips this and checks the counts they reported at its end instead
    (tests/conftest.py), rather than running them twice."""
    found = [c for c in claims() if c.path is not None]
    nodes = sorted({c.node for c in found})
    out = tmp_path / "claims.jsonl"
    env = dict(os.environ, **{CLAIMS_ENV: str(out)})
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-p", "no:xdist", *nodes], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=3600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    problems = count_problems(found, read_counts(out))
    assert not problems, "\n".join(problems)


def read_counts(path: Path) -> list[dict]:
    """The {"test", "count"} lines helpers.claim appended to ``path``."""
    lines = path.read_text(encoding="utf-8").splitlines() if path.exists() else []
    return [r for r in map(json.loads, lines) if "test" in r]


def count_problems(found: list[Claim], reported: list[dict]) -> list[str]:
    """One line for each claim whose test ran another number of cases than the docs say."""
    problems = []
    for c in found:
        prefix = f"{c.node}[" if c.name else f"{c.path}::"
        got = sum(r["count"] for r in reported
                  if r["test"] == c.node or r["test"].startswith(prefix))
        if got < c.count if c.at_least else got != c.count:
            problems.append(f"{c.where()}: {c.node} ran {got}")
    return problems
