"""The viewer's test cases without a browser (issue 30): "Save as test case" writes the map
with an ``expect`` its own run meets (margin and strategy as set), never over another file;
the gallery draws each case's map and path and checks them as ``sfc-viewer check`` does."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import STATIC

from app.session import Controller, UserError
from app.session.cases import CaseGallery, file_stem, thumbnail
from sfc_core.case import evaluate
from sfc_core.run import run_scenario
from sfc_core.scenario import load_scenario


@pytest.fixture
def ctl():
    c = Controller(None, autosave=False)
    yield c
    c.close()


def test_save_writes_the_map_with_an_expect_its_run_meets(ctl, tmp_path) -> None:
    g = CaseGallery(tmp_path / "cases")
    path, expect = g.save_current(ctl, "Example 1: mine", 0.05)
    assert path == tmp_path / "cases" / "Example_1_mine.json"
    sc = load_scenario(path)
    assert sc.name == "Example 1: mine"
    assert expect == json.loads(path.read_text())["expect"]
    # 56 moves and 6 revisits, 5 % up; 9 detected and 4 never sensed, widened to a range
    assert expect["moves"] == {"max": 59} and expect["revisits"] == {"max": 7}
    assert expect["detected"] == {"between": [8, 10]}
    assert expect["reachable"] == {"equals": 51} and expect["finished"] is True
    assert "strategy" not in expect
    assert evaluate(sc).passed
    # the map is the one on screen
    assert (sc.blocked_mask() == load_scenario(STATIC / "example1.json").blocked_mask()).all()


def test_save_never_overwrites_and_pins_exactly_at_margin_0(ctl, tmp_path) -> None:
    g = CaseGallery(tmp_path)
    first, _ = g.save_current(ctl, "same", 0.0)
    second, expect = g.save_current(ctl, "same", 0.0)
    assert (first.name, second.name) == ("same.json", "same-2.json")
    assert expect["moves"] == {"max": 56} and expect["detected"] == {"equals": 9}


def test_save_keeps_the_strategy_and_a_team_of_the_viewer(ctl, tmp_path) -> None:
    g = CaseGallery(tmp_path)
    ctl.set_strategy("ba-star")
    _, expect = g.save_current(ctl, "ba", 0.0)
    assert expect["strategy"] == "ba-star" and expect["moves"] == {"max": 69}
    ctl.set_strategy("paper")
    ctl.set_agents(2)
    path, expect = g.save_current(ctl, "team", 0.0)
    sc = load_scenario(path)
    assert sc.agents == 2 and "makespan" in expect
    assert expect["makespan"] == {"max": run_scenario(sc).metrics.makespan}


@pytest.mark.parametrize("name, margin, needle", [
    ("", 0.05, "case name: give the case a name"),
    ("x" * 201, 0.05, "case name: 201 characters"),
    ("ok", -0.5, "save as test case: margin: -0.5"),
])
def test_bad_save_input_is_one_line(ctl, tmp_path, name, margin, needle) -> None:
    with pytest.raises(UserError, match="^" + needle.replace("(", r"\(")):
        CaseGallery(tmp_path).save_current(ctl, name, margin)
    assert not list(tmp_path.iterdir())


def test_file_stem() -> None:
    assert file_stem("Example 1: normal") == "Example_1_normal"
    assert file_stem("../../etc/passwd") == "etc_passwd"
    assert file_stem("...") == "case"


def test_thumbnail_shows_the_obstacles_and_the_path() -> None:
    sc = load_scenario(STATIC / "example1.json")
    img = thumbnail(sc, run_scenario(sc))[..., :3].astype(int)
    bare = thumbnail(sc)[..., :3].astype(int)
    dark = bare.sum(axis=2) < 200
    # 13 of 64 cells blocked: about that share of the picture is dark
    assert dark.mean() == pytest.approx(13 / 64, abs=0.03)
    # cell 22 is (1, 7): the top row, second column (y up, as the viewer draws it)
    assert dark[5, 18] and not dark[-5, 5]
    blue = (img[..., 2] - img[..., 0]) > 80
    assert blue.sum() > 300 and not (blue & dark).any()
    assert not ((bare[..., 2] - bare[..., 0]) > 80).any()


def test_gallery_lists_and_checks_a_folder(ctl, tmp_path) -> None:
    g = CaseGallery(tmp_path)
    g.save_current(ctl, "good", 0.1)
    doc = json.loads((tmp_path / "good.json").read_text())
    (tmp_path / "bad.json").write_text(json.dumps({**doc, "name": "bad",
                                                   "expect": {"moves": {"max": 3}}}))
    (tmp_path / "notes.json").write_text("{}")  # no expect: not a case
    cards, total = g.cases(tmp_path)
    assert total == 2 and [c.name for c in cards] == ["bad", "good"]
    assert all(c.status is None and c.thumb.startswith("data:image/png;base64,")
               for c in cards)
    rows = g.check(tmp_path)
    assert [r["status"] for r in rows] == ["fail", "pass"]
    cards, _ = g.cases(tmp_path)
    assert [(c.name, c.status) for c in cards] == [("bad", "fail"), ("good", "pass")]
    assert cards[0].detail == "moves 56 (expected <= 3)"
    assert np.all([c.error is None for c in cards])


def test_preview_is_what_a_save_writes(ctl, tmp_path) -> None:
    g = CaseGallery(tmp_path)
    for margin in (0.0, 0.1, 0.25):
        values, expect = g.preview(ctl, margin)
        _, saved = g.save_current(ctl, f"m{margin}", margin)
        assert expect == saved
        assert values["moves"] == 56
    ctl.load_static("door")
    values, expect = g.preview(ctl, 0.0)  # a new map: run afresh, not the cached one
    assert values["makespan"] == 438 and expect["makespan"] == {"max": 438}
