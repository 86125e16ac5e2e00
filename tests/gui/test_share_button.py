"""The Files tab's Share as HTML button (issue 23), driven through the panel (no browser):
the page is the share pipeline's, of the map as drawn and the settings in force, made on a
private controller while the live run stays where it is."""

from __future__ import annotations

import json
import re

from app.pipeline.replay import label_texts, recording
from app.session import Controller
from sfc_core.scenario import parse_scenario


def _made(btn) -> tuple[str, dict]:
    btn.thread.join(120)
    assert not btn.busy and btn.last is not None
    html = btn.last.decode("utf-8")
    info = json.loads(re.search(r"window\.__SFC_REPLAY__=(\{.*?\});", html).group(1))
    return html, info


def test_share_button_sends_the_whole_run_and_leaves_the_live_one(app):
    c = app.controller
    c.load_static("example1")
    c.step(5)
    btn = app.panel.files.sharer
    btn.share(None)
    assert btn.btn.disabled
    html, info = _made(btn)
    assert c.snapshot().clock == 5 and not c.snapshot().finished  # the live run
    assert not btn.btn.disabled and btn.btn.label == "Share as HTML"
    assert btn.last_name == "sfc-viewer-example-1-normal-obstacles.html"
    assert info["frames"] == 67 and info["steps"] == 66
    heads = label_texts(recording(html), "/replay/head")
    assert heads[-1][1].startswith("Example 1: normal obstacles · step 66 / 66")


def test_share_button_replays_the_map_as_drawn_and_the_agents_in_force(app):
    c = app.controller
    c.load_static("example1")
    c.toggle_cell(2, 0)  # an obstacle the user drew
    c.set_agents(2)
    want = Controller(parse_scenario(c.scenario_json()), autosave=False)
    want.run_to_end()
    total = want.snapshot().clock_total
    btn = app.panel.files.sharer
    btn.share(None)
    html, info = _made(btn)
    assert info["steps"] == total != 66
    heads = label_texts(recording(html), "/replay/head")
    assert f"clock step {total} / {total}" in heads[-1][1]
    legend = {t for i in range(20) for _, t in label_texts(recording(html),
                                                           f"/replay/legend/{i}")}
    assert "agent 1: path, marker, its segment's tint" in legend


def test_link_params_load_the_scenario_and_set_the_speed(app):
    from app.gui.link_params import parse

    assert parse("?scenario=door&speed=20&speed=50&other=1") == {"scenario": "door",
                                                                 "speed": "50"}
    assert parse("") == {} and parse("?scenario=") == {}
    links = app.links
    links.apply(12345, {"scenario": "door", "speed": "50"})  # a tab that has gone: no notice
    snap = app.controller.snapshot()
    assert snap.static_name == "door" and snap.speed == 50
    version = snap.version
    links.apply(12345, {"scenario": "door"})  # the scenario shown: not reloaded
    assert app.controller.snapshot().version == version
    before = len(app.panel.errors)
    links.apply(12345, {"scenario": "nope"})
    links.apply(12345, {"speed": "fast"})
    links.apply(12345, {"speed": "0"})
    errs = app.panel.errors[before:]
    assert len(errs) == 3 and "link: scenario='nope' is not a static" in errs[0]
    assert "speed='fast' is not a number" in errs[1] and "speed: 0 is outside" in errs[2]
    assert app.controller.snapshot().static_name == "door"
