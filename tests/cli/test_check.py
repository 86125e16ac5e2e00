"""``sfc-viewer check`` (issue 30): the shipped scenarios are a regression suite of their own;
a folder of cases gives a table, JUnit XML that a standard parser reads (xml.etree against the
schema's element names), ``--json``, and exit codes 0 (all pass), 1 (any fails), 2 (bad
input)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from helpers import STATIC, run_cli

from sfc_core.experiments.check import run_case as REAL_RUN_CASE

EXAMPLE1 = json.loads((STATIC / "example1.json").read_text())
BARE = {k: v for k, v in EXAMPLE1.items() if k != "expect"}


def write(path: Path, expect: dict | None, **extra) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {**BARE, **extra}
    if expect is not None:
        doc["expect"] = expect
    path.write_text(json.dumps(doc))
    return path


def junit(path: Path) -> ET.Element:
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 1
    return suites[0]


# --------------------------------------------------------------------------- the shipped suite


def test_the_static_scenarios_pass_their_own_expectations(tmp_path) -> None:
    """Every shipped scenario has an ``expect`` (Example 1's from the paper: 56 moves, 100 %
    coverage; the others from their own runs), and each one holds."""
    out = tmp_path / "static.xml"
    ran = run_cli("check", "static_scenarios", "--workers", "1", "--junit", str(out))
    assert ran.returncode == 0, ran.stdout + ran.stderr
    files = sorted(STATIC.glob("*.json"))
    assert all("expect" in json.loads(f.read_text()) for f in files)
    lines = [line for line in ran.stdout.splitlines() if line.startswith(("PASS", "FAIL"))]
    assert len(lines) == len(files) and all(line.startswith("PASS ") for line in lines)
    assert f"{len(files)} cases: {len(files)} passed, 0 failed, 0 errors" in ran.stdout
    suite = junit(out)
    assert suite.get("tests") == str(len(files)) and suite.get("failures") == "0"
    ex1 = next(c for c in suite.iter("testcase") if c.get("file").endswith("example1.json"))
    assert ex1.get("name") == "Example 1: normal obstacles"
    assert ex1.get("classname") == "static_scenarios.example1"
    assert "moves <= 56: got 56" in ex1.findtext("system-out")
    assert "coverage >= 100: got 100" in ex1.findtext("system-out")
    assert EXAMPLE1["expect"]["moves"] == {"max": 56}  # the paper's figure
    assert EXAMPLE1["expect"]["coverage"] == {"min": 100}


# --------------------------------------------------------------------------- pass and fail


def test_a_failing_case_exits_1_and_names_the_bound_and_the_value(tmp_path) -> None:
    write(tmp_path / "cases" / "ok.json", {"moves": {"max": 56}, "finished": True})
    write(tmp_path / "cases" / "deep" / "er" / "tight.json",
          {"moves": {"max": 50}, "detected": {"equals": 9}}, name="too tight")
    out = tmp_path / "r.xml"
    ran = run_cli("check", str(tmp_path / "cases"), "--workers", "1", "--junit", str(out))
    assert ran.returncode == 1, ran.stdout + ran.stderr
    fail = next(line for line in ran.stdout.splitlines() if line.startswith("FAIL"))
    assert "tight.json" in fail and "FAIL moves 56 (<= 50)" in fail and "detected 9 (= 9)" in fail
    assert "[too tight]" in fail
    assert "2 cases: 1 passed, 1 failed, 0 errors" in ran.stdout
    suite = junit(out)
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("2", "1", "0")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert set(cases) == {"Example 1: normal obstacles", "too tight"}
    assert cases["Example 1: normal obstacles"].find("failure") is None
    failure = cases["too tight"].find("failure")
    assert failure is not None and failure.get("type") == "bound"
    assert failure.get("message") == "moves: got 56, expected <= 50"
    assert float(cases["too tight"].get("time")) >= 0
    assert cases["too tight"].get("classname") == "cases.deep.er.tight"
    assert cases["too tight"].get("file") == str(tmp_path / "cases" / "deep" / "er" / "tight.json")


def test_the_pool_gives_the_same_rows_as_one_process(tmp_path) -> None:
    for i, cap in enumerate([56, 55, 60, 10]):
        write(tmp_path / f"c{i}.json", {"moves": {"max": cap}})
    one = run_cli("check", str(tmp_path), "--workers", "1", "--json")
    two = run_cli("check", str(tmp_path), "--workers", "2", "--json", "--quiet")
    assert one.returncode == two.returncode == 1
    a, b = json.loads(one.stdout), json.loads(two.stdout)
    strip = [[{k: v for k, v in r.items() if k != "seconds"} for r in d["cases"]] for d in (a, b)]
    assert strip[0] == strip[1]
    assert [r["status"] for r in a["cases"]] == ["pass", "fail", "pass", "fail"]
    assert b["summary"]["workers"] == 2


def test_json_document_keys(tmp_path) -> None:
    write(tmp_path / "a.json", {"moves": {"max": 100}, "coverage": {"min": 99.5},
                                "agents": 2})
    (tmp_path / "other.json").write_text('{"not": "a case"}')
    ran = run_cli("check", str(tmp_path), "--workers", "1", "--json")
    assert ran.returncode == 0, ran.stderr
    doc = json.loads(ran.stdout)
    assert set(doc) == {"cases", "summary", "exit"} and doc["exit"] == 0
    assert set(doc["summary"]) == {"cases", "passed", "failed", "errors", "skipped",
                                   "problems", "workers", "seconds"}
    assert doc["summary"]["skipped"] == [str(tmp_path / "other.json")]
    (row,) = doc["cases"]
    assert set(row) == {"file", "label", "name", "status", "error", "bounds", "run",
                        "seconds"}
    assert row["label"] == f"{tmp_path.name}/a.json"
    assert row["run"] == {"curve": "hilbert", "iteration": 3, "agents": 2, "strategy": "paper"}
    assert [b["key"] for b in row["bounds"]] == ["coverage", "moves"]
    moves = row["bounds"][1]
    assert moves["bound"] == {"max": 100} and moves["text"] == "<= 100" and moves["passed"]
    assert moves["value"] > 56  # the team's moves, summed over its two agents


# --------------------------------------------------------------------------- bad input: exit 2


def test_a_bad_case_file_exits_2_with_its_field_and_the_others_still_run(tmp_path) -> None:
    write(tmp_path / "ok.json", {"moves": {"max": 56}})
    write(tmp_path / "bad.json", {"moves": {"min": 56}})
    (tmp_path / "broken.json").write_text('{"expect": ')
    out = tmp_path / "r.xml"
    ran = run_cli("check", str(tmp_path), "--workers", "1", "--junit", str(out))
    assert ran.returncode == 2
    assert "Traceback" not in ran.stdout + ran.stderr
    lines = ran.stdout.splitlines()
    assert any(line.startswith("ERROR") and "bad.json" in line and "expect.moves: takes a "
               "maximum" in line for line in lines), ran.stdout
    assert any(line.startswith("ERROR") and "broken.json" in line and "not valid JSON" in line
               for line in lines), ran.stdout
    assert any(line.startswith("PASS") and "ok.json" in line for line in lines)
    errors = [c.find("error") for c in junit(out).iter("testcase")]
    assert sum(e is not None for e in errors) == 2


@pytest.mark.parametrize("args, needle", [
    (["nowhere"], "nowhere: no such file or folder"),
    (["tests/cli"], "check: no scenario with an `expect` under tests/cli"),
    (["static_scenarios", "--workers", "0"], "--workers: 0 must be within"),
    (["static_scenarios", "--scheduler", "localhost"], "--scheduler: 'localhost'"),
    (["static_scenarios", "--junit", "static_scenarios"], "--junit: static_scenarios is a "
     "directory"),
    (["static_scenarios", "--junit", "no/such/dir/out.xml"], "--junit: folder no/such/dir"),
])
def test_bad_input_exits_2_with_one_line(args, needle) -> None:
    ran = run_cli("check", *args)
    assert ran.returncode == 2, ran.stdout + ran.stderr
    assert ran.stderr.count("\n") == 1 and ran.stderr.startswith("sfc-viewer: error: ")
    assert needle in ran.stderr, ran.stderr
    assert "Traceback" not in ran.stderr


def test_a_file_named_without_expect_is_bad_input(tmp_path) -> None:
    plain = write(tmp_path / "plain.json", None)
    ran = run_cli("check", str(plain))
    assert ran.returncode == 2
    assert "expect: the scenario has none" in ran.stdout


def test_hidden_folders_are_not_walked(tmp_path) -> None:
    write(tmp_path / ".git" / "x.json", {"moves": {"max": 1}})
    write(tmp_path / "a.json", {"moves": {"max": 56}})
    ran = run_cli("check", str(tmp_path), "--workers", "1")
    assert ran.returncode == 0 and "1 cases: 1 passed" in ran.stdout


@pytest.mark.subprocess  # a scheduler and two worker processes
def test_the_same_rows_on_a_local_dask_cluster(tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    for i, cap in enumerate([56, 55, 60]):
        write(tmp_path / f"c{i}.json", {"moves": {"max": cap}})
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        dask = run_cli("check", str(tmp_path), "--scheduler", cluster.scheduler_address,
                       "--json")
        ran_there = {p: tp.states for p, tp in cluster.scheduler.task_prefixes.items()}
    assert "run_case" in ran_there, ran_there  # the cases ran on the cluster, not here
    local = run_cli("check", str(tmp_path), "--workers", "1", "--json")
    assert dask.returncode == local.returncode == 1, dask.stderr
    rows = [[{k: v for k, v in r.items() if k != "seconds"} for r in json.loads(x.stdout)["cases"]]
            for x in (dask, local)]
    assert rows[0] == rows[1] and [r["status"] for r in rows[0]] == ["pass", "fail", "pass"]
    assert json.loads(dask.stdout)["summary"]["workers"].startswith("tcp://127.0.0.1:")


def test_a_run_that_raises_is_an_error_row_and_exit_1(tmp_path, monkeypatch) -> None:
    import sfc_core.case as case

    real = case.evaluate

    def flaky(sc):
        if sc.name == "boom":
            raise MemoryError("simulated")
        return real(sc)

    monkeypatch.setattr(case, "evaluate", flaky)
    write(tmp_path / "a.json", {"moves": {"max": 56}})
    write(tmp_path / "b.json", {"moves": {"max": 56}}, name="boom")
    out = tmp_path / "r.xml"
    ran = run_cli("check", str(tmp_path), "--workers", "1", "--junit", str(out))
    assert ran.returncode == 1, ran.stdout + ran.stderr  # the code under test failed
    assert "ERROR b.json" in ran.stdout.replace(str(tmp_path) + "/", "")
    assert "run: MemoryError: simulated" in ran.stdout
    (error,) = [c.find("error") for c in junit(out).iter("testcase") if c.find("error") is not None]
    assert error.get("type") == "run" and error.get("message") == "run: MemoryError: simulated"


def test_serve_cases_names_the_viewers_folder(tmp_path, monkeypatch) -> None:
    import app.viewer

    seen = {}

    def fake_serve(**kw):
        from app.session.cases import default_cases_dir

        seen["dir"] = default_cases_dir()
        return 0

    monkeypatch.setattr(app.viewer, "serve", fake_serve)
    monkeypatch.setenv("SFC_VIEWER_CASES", "unset")  # so the test's own setting is undone
    monkeypatch.delenv("SFC_VIEWER_CASES")
    assert run_cli("serve", "--port", "0", "--cases", str(tmp_path / "mine")).returncode == 0
    assert seen["dir"] == tmp_path / "mine"
    plain = tmp_path / "plain"
    plain.write_text("x")
    ran = run_cli("serve", "--cases", str(plain))
    assert ran.returncode == 2 and ran.stderr.startswith("sfc-viewer: error: --cases: ")


def _dies_on_b(path: str) -> dict:
    import os

    if path.endswith("b.json"):
        os._exit(3)  # a worker killed mid-case (the OOM killer, a segfault)
    return REAL_RUN_CASE(path)


@pytest.mark.subprocess  # forked workers
def test_a_worker_that_dies_is_that_cases_error_and_the_rest_run(tmp_path, monkeypatch) -> None:
    import sfc_core.experiments.check as check

    for name in ("a", "b", "c", "d"):
        write(tmp_path / f"{name}.json", {"moves": {"max": 56}})
    monkeypatch.setattr(check, "run_case", _dies_on_b)
    rows = check.run_check(check.find_cases([tmp_path]).cases, workers=2)
    assert [Path(r["file"]).name for r in rows] == ["a.json", "b.json", "c.json", "d.json"]
    assert [r["status"] for r in rows] == ["pass", "error", "pass", "pass"]
    assert rows[1]["error"] == "worker crashed on this case (twice)"


def test_a_folder_walk_reads_no_more_than_it_must(tmp_path) -> None:
    """A FIFO named like a case is reported, not waited on; a JSON list and a JSON file
    bigger than any scenario are left out, as files without `expect` are."""
    import os

    from sfc_core.experiments.check import find_cases
    from sfc_core.map.files import MAX_SCENARIO_BYTES

    write(tmp_path / "a.json", {"moves": {"max": 56}})
    os.mkfifo(tmp_path / "fifo.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with open(tmp_path / "huge.json", "wb") as fh:
        fh.truncate(MAX_SCENARIO_BYTES + 1)
    found = find_cases([tmp_path])
    assert [p.name for p in found.cases] == ["a.json", "fifo.json"]
    assert sorted(p.name for p in found.skipped) == ["huge.json", "list.json"]
    ran = run_cli("check", str(tmp_path), "--workers", "1")
    assert ran.returncode == 2
    assert "fifo.json" in ran.stdout and "is a FIFO, not a regular file" in ran.stdout
