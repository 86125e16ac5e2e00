"""Every command the README and the docs show runs, and every figure they quote for a
shipped scenario is what ``run --json`` gives.

- Fenced blocks tagged ``sh`` (or ``bash``, ``console``, ``shell``) are examples: each
  ``sfc-viewer ...`` line in them runs, in-process, from a folder that holds the shipped
  scenarios, and must exit 0; a line that would start the viewer runs with ``--help``.
  Each ``make ...`` line must name a target of the Makefile (``make -n``).
- Fenced blocks tagged ``text`` are synopses: every ``--flag`` on an ``sfc-viewer CMD`` line
  must be one of that command's flags.
- Untagged fences are not allowed: a block must say which of the two it is.
- The table "The shipped scenarios" in docs/scenarios.md is checked row by row against
  ``run --json``.  (This is how "door.json runs 730 steps" would have been caught: it runs
  438.)
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import shlex
import subprocess
from pathlib import Path

import pytest

from helpers import ROOT

RUNNABLE = {"sh", "bash", "console", "shell"}
SYNOPSIS = {"text"}
DATA = {"json", "python", "yaml", "html", "csv", "toml"}


def _pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _fences(path: Path) -> list[tuple[str, int, list[str]]]:
    """(info, first line number, lines) of each fenced block."""
    out, info, start, body = [], None, 0, []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        m = re.match(r"^\s*```(\S*)\s*$", line)
        if m and info is None:
            info, start, body = m.group(1), n, []
        elif re.match(r"^\s*```\s*$", line) and info is not None:
            out.append((info, start, body))
            info = None
        elif info is not None:
            body.append(line)
    return out


def _command_lines(body: list[str]) -> list[str]:
    """Whole commands: ``$ `` prompts dropped, comments cut, backslash continuations joined."""
    cmds, cur = [], ""
    for raw in body:
        line = raw.strip()
        if line.startswith("$ "):
            line = line[2:]
        cur = f"{cur} {line}".strip() if cur else line
        if cur.endswith("\\"):
            cur = cur[:-1].rstrip()
            continue
        if cur:
            cmds.append(cur)
        cur = ""
    if cur:
        cmds.append(cur)
    return [shlex.split(c, comments=True) for c in cmds if c]


def _synopsis_lines(body: list[str]) -> list[str]:
    """The ``sfc-viewer`` lines of a text block, with their indented continuations."""
    out, inside = [], False
    for line in body:
        if line.lstrip().startswith("sfc-viewer"):
            inside = True
        elif not (inside and line.startswith((" ", "\t")) and line.strip()):
            inside = False
        if inside:
            out.append(line)
    # a continuation line is joined to its command by a trailing backslash
    joined: list[str] = []
    for line in out:
        if joined and not line.lstrip().startswith("sfc-viewer"):
            joined[-1] = joined[-1].rstrip("\\ ") + " " + line.strip()
        else:
            joined.append(line)
    return joined


def _blocks(kind: set[str]):
    """One param per block: its commands run in order, in one folder (a sweep's CSV is then
    there for the plot on the next line)."""
    for page in _pages():
        for info, line, body in _fences(page):
            if info in kind:
                if info in SYNOPSIS:  # a synopsis among other text: its sfc-viewer lines
                    body = _synopsis_lines(body)
                cmds = [argv for argv in _command_lines(body) if argv]
                if cmds:
                    yield pytest.param(cmds, id=f"{page.relative_to(ROOT)}:{line}")


def test_every_fence_says_what_it_is():
    bare = [f"{p.relative_to(ROOT)}:{line}" for p in _pages() for info, line, _ in _fences(p)
            if info not in RUNNABLE | SYNOPSIS | DATA]
    assert not bare, f"fences with no (or an unknown) tag, say sh, text or json: {bare}"


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    from app.cli.main import build_parser, subcommands

    parser = build_parser()
    return {"": parser} | {name: sub for name, (_, sub) in subcommands(parser).items()}


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


@pytest.mark.parametrize("cmds", list(_blocks(RUNNABLE)))
def test_every_example_runs(cmds, tmp_path, monkeypatch):
    (tmp_path / "static_scenarios").symlink_to(ROOT / "static_scenarios")
    monkeypatch.chdir(tmp_path)
    for argv in cmds:
        _run_example(argv)


def _run_example(argv: list[str]) -> None:
    if argv[0] == "make":
        targets = [a for a in argv[1:] if "=" not in a and not a.startswith("-")]
        done = subprocess.run(["make", "-n", *argv[1:]], cwd=ROOT, capture_output=True,
                              text=True)
        assert done.returncode == 0, f"make {targets}: {done.stderr.strip()}"
        for a in argv[1:]:  # ARGS="--port 8090" reaches the command make would run
            if a.startswith("ARGS="):
                assert a[5:] in done.stdout, f"{a} is not passed on: {done.stdout}"
        return
    assert argv[0] == "sfc-viewer", f"an example that is neither make nor sfc-viewer: {argv}"
    from app.cli.main import main

    args = argv[1:]
    subs = _subparsers()
    if not args or args[0] not in subs or args[0] == "serve":
        args = [*args, "--help"]  # it would start the viewer
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(args)
        except SystemExit as e:  # --help
            code = e.code or 0
    assert code == 0, f"sfc-viewer {' '.join(args)} exited {code}: {err.getvalue()[-500:]}"


@pytest.mark.parametrize("cmds", list(_blocks(SYNOPSIS)))
def test_every_synopsis_names_real_flags(cmds):
    for argv in cmds:
        if argv[0] == "sfc-viewer":
            _check_synopsis(argv)


def _check_synopsis(argv: list[str]) -> None:
    subs = _subparsers()
    name = argv[1] if len(argv) > 1 and argv[1] in subs else ""
    known = _flags(subs[name]) | (_flags(subs[""]) if name in ("", "serve") else set())
    named = {re.split(r"[=\[\]|]", a.lstrip("["))[0] for a in argv if
             a.lstrip("[").startswith("--")}
    unknown = sorted(f for f in named if f and f not in known)
    assert not unknown, f"sfc-viewer {name}: no such flags {unknown}"


def _scenario_table() -> list[dict[str, str]]:
    text = (ROOT / "docs" / "scenarios.md").read_text()
    m = re.search(r"^## The shipped scenarios\n(.*?)(?=^## |\Z)", text, flags=re.S | re.M)
    assert m, 'docs/scenarios.md has no "## The shipped scenarios" table'
    rows = [r for r in m.group(1).splitlines() if r.startswith("|")]
    head = [h.strip() for h in rows[0].strip("|").split("|")]
    return [dict(zip(head, (c.strip() for c in r.strip("|").split("|")))) for r in rows[2:]]


def _number(text: str) -> float | None:
    text = text.replace(",", "").replace("%", "").strip()
    return None if text in ("", "–", "-") else float(text)


def test_the_shipped_scenarios_table_is_what_run_gives():
    from app.cli.main import main

    rows = _scenario_table()
    files = sorted(p.name for p in (ROOT / "static_scenarios").glob("*.json"))
    assert sorted(r["file"].strip("`") for r in rows) == files, "one row per shipped scenario"
    columns = {"moves": "moves", "revisits": "revisits", "detected": "detected",
               "coverage": "coverage", "steps": "makespan"}
    for row in rows:
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
            assert main(["run", str(ROOT / "static_scenarios" / row["file"].strip("`")),
                         "--fields", "metrics"]) == 0
        got = json.loads(out.getvalue())["metrics"]
        for col, key in columns.items():
            want = _number(row[col])
            if want is None:
                assert key not in got, f"{row['file']}: {col} is left blank but run gives it"
            else:
                assert got[key] == pytest.approx(want), f"{row['file']}: {col}"


def test_the_readmes_images_are_small_and_exist():
    text = (ROOT / "README.md").read_text()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert images, "the README shows no picture"
    sizes = {i: (ROOT / i).stat().st_size for i in images}
    assert sum(sizes.values()) < 1_000_000, f"README images over 1 MB: {sizes}"
    assert len(text.splitlines()) <= 260, "the README is for users: about 250 lines at most"


def _shipped_figures() -> dict[str, dict[str, int]]:
    """Each shipped scenario's moves and steps as ``run --json`` gives them (steps: the
    clock's count on a map that changes, else the run's events)."""
    from app.cli.main import main

    out = {}
    for path in sorted((ROOT / "static_scenarios").glob("*.json")):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
            assert main(["run", str(path), "--fields", "metrics,events"]) == 0
        doc = json.loads(buf.getvalue())
        m = doc["metrics"]
        events = doc["events"]  # columns of equal length
        n_events = len(events["kind"]) if isinstance(events, dict) else len(events)
        out[path.stem] = {"moves": m["moves"], "steps": m.get("makespan", n_events)}
    out["Example 1"] = out["example1"]
    return out


def test_prose_figures_of_shipped_scenarios_are_what_run_gives():
    """A sentence that names a shipped scenario (``door.json``, ``example1``, "Example 1")
    and gives "N steps" or "N moves" of it must give run's own figure: "door.json runs to
    its end (438 steps, 358 moves)"."""
    figures = _shipped_figures()
    wrong = []
    for page in _pages():
        text = re.sub(r"```.*?```", " ", page.read_text(), flags=re.S).replace("\n", " ")
        for sentence in re.split(r"(?<=[.;:|])\s+", text):
            named = [n for n in figures if re.search(rf"(?<![\w/-]){re.escape(n)}(\.json)?\b"
                                                     rf"(?![\w-])", sentence)]
            if len(named) != 1 or re.search(r"agents|--\w|iteration \d|trajectory", sentence):
                continue  # two scenarios, or another run of it than its own: not checked
            for value, unit in re.findall(r"(\d[\d,]*) (steps|moves)\b(?!/)", sentence):
                if int(value.replace(",", "")) != figures[named[0]][unit]:
                    wrong.append(f"{page.relative_to(ROOT)}: {named[0]} {value} {unit}, run "
                                 f"gives {figures[named[0]][unit]}: {sentence[:100]}")
    assert not wrong, "\n".join(wrong)
