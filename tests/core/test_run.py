"""One home per concept (issue 10): the run document the CLI and the viewer both export, the
nearest iteration on another lattice, and the one rule for a list of names."""

from __future__ import annotations

import csv
import json

import pytest
from helpers import STATIC

from app.cli import main
from sfc_core.curves import CURVES
from sfc_core.experiments.sweep import parse_names
from sfc_core.layout import lattice_layout, nearest_iteration
from sfc_core.run import run_scenario
from sfc_core.scenario import load_scenario


def _without_timings(doc: dict) -> dict:
    doc = dict(doc, metrics={k: v for k, v in doc["metrics"].items()
                             if k not in ("seconds", "events")})
    return doc


@pytest.mark.parametrize("name,crossing", [("example1", "unified"),
                                           ("nonuniform_mosaic", "handover")])
def test_the_cli_and_the_viewer_export_one_run_document(ctl, name, crossing) -> None:
    """The CLI's ``run --json`` and the viewer's run.json of the same finished run agree on
    every key they share, and share every key but their own few."""
    cli_doc = run_scenario(load_scenario(STATIC / f"{name}.json"),
                           crossing=crossing).to_json_dict()
    ctl.load_static(name)
    if crossing == "handover":
        ctl.set_crossing("handover")
    ctl.run_to_end()
    viewer_doc = json.loads(ctl.run_json())
    assert set(cli_doc) - set(viewer_doc) <= {"name", "cells", "squares"}
    assert set(viewer_doc) - set(cli_doc) == {"scenario", "cursor"}
    shared = set(cli_doc) & set(viewer_doc) - {"curve", "iteration"}  # a mosaic's are named
    a = _without_timings(json.loads(json.dumps(cli_doc)))  # both as JSON: tuples are lists
    b = _without_timings(viewer_doc)
    assert {k: a[k] for k in shared} == {k: b[k] for k in shared}
    assert a["finished"] and a["edits"] == [] and len(a["path"]) == a["metrics"]["moves"] + 1
    if name == "example1":
        assert (a["curve"], a["iteration"]) == (b["curve"], b["iteration"]) == ("hilbert", 3)
        assert a["metrics"]["moves"] == 56


def test_the_nearest_iteration_on_another_lattice() -> None:
    """Peano (3^k) against the 2^k lattice, for the sweep and the viewer alike; a curve on
    the same lattice keeps its iteration."""
    assert [nearest_iteration("peano", 2**k) for k in range(1, 11)] == [
        1, 1, 2, 3, 3, 4, 4, 5, 6, 6]
    assert [nearest_iteration("moore", 2**k) for k in range(1, 11)] == list(range(1, 11))
    assert nearest_iteration("hilbert", lattice_layout("peano", 2).side) == 3  # 9 -> 8


def test_names_are_parsed_by_one_rule() -> None:
    assert parse_names(" hilbert, moore,hilbert ", "--curve", CURVES) == ("hilbert", "moore")
    with pytest.raises(ValueError, match=r"^--curve: 'snake' is not one of hilbert, "):
        parse_names("hilbert,snake", "--curve", CURVES)
    with pytest.raises(ValueError, match="^--curve: choose at least one"):
        parse_names(" , ", "--curve", CURVES)


def test_a_repeated_curve_is_swept_once(tmp_path, capsys) -> None:
    """``--curve hilbert,hilbert`` ran every map twice on hilbert (the CLI kept repeats,
    the viewer dropped them); now both drop them."""
    out = tmp_path / "r.csv"
    code = main(["sweep", "--curve", "hilbert,hilbert", "--strategy", "paper,paper",
                 "--iteration", "3", "--blocked", "0.1", "--runs", "2", "--workers", "1",
                 "--quiet", "-o", str(out)])
    capsys.readouterr()
    assert code == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2 and {r["curve"] for r in rows} == {"hilbert"}
