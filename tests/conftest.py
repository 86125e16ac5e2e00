"""Fixtures shared by the controller and server-level tests: a Controller with its autosave
in the test's own folder, and the whole viewer (controller, view, panel) on 127.0.0.1 with
no render loop, driven by ``app.refresh()``."""

from __future__ import annotations

import pytest


@pytest.fixture
def ctl(tmp_path):
    from app.session import Controller

    c = Controller(autosave_path=tmp_path / "autosave.json")
    yield c
    c.close()


@pytest.fixture
def app(tmp_path):
    from app.viewer import build_app

    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    yield a
    a.stop()


def pytest_collection_modifyitems(session, config, items):
    # `--dist loadfile --no-loadscope-reorder` hands the files out in this order (without the
    # flag xdist reorders them by their number of tests, which put the long browser files
    # last): longest first by tests/durations.json, so that no worker starts a long file while
    # the others are nearly done.  A file not yet measured counts as its kind's usual cost.
    from durations import load

    measured = load()
    heavy = {item.path for item in items if item.get_closest_marker("subprocess")}

    def seconds(item) -> float:
        rel = item.path.relative_to(config.rootpath).as_posix()
        if rel in measured:
            return measured[rel]
        return 60.0 if "/browser/" in rel else 20.0 if item.path in heavy else 1.0

    # Longest first within each kind, and the browser files and the others merged so that
    # each kind is handed out at the same share of its own total: sorted longest first
    # over all, the eight longest files were browser files, so the four workers started
    # four Chromiums playing at once (a playing tab takes all the CPU it is given): a
    # clean CI took 8:33 and 981 CPU s against 7:08 and 813 with the old table, whose
    # stale figures happened to mix them.
    files: dict = {}
    for item in items:
        files.setdefault(item.path, []).append(item)
    kinds: dict[bool, list] = {True: [], False: []}
    for path, group in files.items():
        kinds["/browser/" in path.as_posix()].append((seconds(group[0]), path))
    for k in kinds.values():
        k.sort(key=lambda f: -f[0])
    total = {k: sum(f[0] for f in v) or 1.0 for k, v in kinds.items()}
    done = {True: 0.0, False: 0.0}
    order = []
    while kinds[True] or kinds[False]:
        k = min((k for k in kinds if kinds[k]), key=lambda k: done[k] / total[k])
        sec, path = kinds[k].pop(0)
        done[k] += sec
        order.append(path)
    items[:] = [item for path in order for item in files[path]]


# The docs' "N random ..." figures (tests/test_readme_claims.py) are held to the counts their
# tests report.  A session that runs every one of those tests whole checks them at its end
# from this run's own counts instead of running them a second time in a child pytest: the
# controller names one file for the counts in $SFC_README_CLAIMS before the workers start,
# and each worker appends to it.
_RERUN = "tests/test_readme_claims.py::test_the_named_tests_run_the_counts_the_docs_give"


def pytest_configure(config):
    import os
    import tempfile

    from helpers import CLAIMS_ENV

    if hasattr(config, "workerinput") or os.environ.get(CLAIMS_ENV):
        return
    fd, path = tempfile.mkstemp(prefix="sfc-claims-", suffix=".jsonl")
    os.close(fd)
    os.environ[CLAIMS_ENV] = config._sfc_claims = path


def pytest_deselected(items):
    _deselected.update(item.nodeid for item in items)


_deselected: set[str] = set()


def pytest_collection_finish(session):
    import json
    import os

    from helpers import CLAIMS_ENV
    from test_readme_claims import claims

    ids = [item.nodeid for item in session.items]
    rerun = [item for item in session.items if item.nodeid == _RERUN]
    if not rerun or not os.environ.get(CLAIMS_ENV):
        return

    def whole(c) -> bool:
        mine = (f"{c.node}[", f"{c.path}::") if c.name is None else (f"{c.node}[",)
        named = lambda i: i == c.node or i.startswith(mine)  # noqa: E731
        return any(map(named, ids)) and not any(map(named, _deselected))

    if all(whole(c) for c in claims() if c.path is not None):
        rerun[0].add_marker(pytest.mark.skip(
            reason="this session runs every test the docs' figures name: their counts are "
                   "checked at its end (tests/conftest.py)"))
        with open(os.environ[CLAIMS_ENV], "a", encoding="utf-8") as f:
            f.write(json.dumps({"whole": True}) + "\n")


def pytest_sessionfinish(session, exitstatus):
    import json
    import os
    from pathlib import Path

    path = getattr(session.config, "_sfc_claims", None)
    if path is None:
        return
    from test_readme_claims import claims, count_problems

    lines = Path(path).read_text(encoding="utf-8").splitlines()
    os.unlink(path)
    # Only a whole, passing session has every count: a failed or stopped one says so already.
    if exitstatus != 0 or not any(json.loads(line).get("whole") for line in lines):
        return
    reported = [r for r in map(json.loads, lines) if "test" in r]
    problems = count_problems([c for c in claims() if c.path is not None], reported)
    if problems:
        session.config._sfc_claim_problems = problems
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    problems = getattr(config, "_sfc_claim_problems", None)
    if problems:
        terminalreporter.section("the docs' figures against the counts their tests ran",
                                 red=True)
        for line in problems:
            terminalreporter.write_line(f"FAILED {line}")
