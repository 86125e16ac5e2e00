"""``sfc-viewer share`` (issue 23): one self-contained HTML page that replays a run, on
viser's serializer.  The page's recording is decoded here as viser's player reads it, so the
frames, the narration and the legend are checked without a browser (the browser tests play
it in Chromium)."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest
from helpers import STATIC

from app import page_patch
from app.cli import main
from app.pipeline.replay import (ShareOptions, build_replay, client_bytes, label_texts,
                                 recording)
from app.session import Controller

EXAMPLE1 = STATIC / "example1.json"


def one_line(err: str, *needles: str) -> None:
    assert "Traceback" not in err, err
    assert err.count("\n") == 1 and err.startswith("sfc-viewer: error: "), err
    for n in needles:
        assert n in err, (n, err)


def share(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["share", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def final_log(path: Path, **kw):
    c = Controller(path, autosave=False)
    for k, v in kw.items():
        getattr(c, f"set_{k}")(v)
    c.run_to_end()
    return c.snapshot()


def test_example1_page_replays_every_event_with_its_narration(tmp_path, capsys):
    out = tmp_path / "run.html"
    code, stdout, err = share(capsys, str(EXAMPLE1), "-o", str(out), "--json")
    assert code == 0, err
    summary = json.loads(stdout)
    end = final_log(EXAMPLE1)
    assert summary["steps"] == end.total == 66
    assert summary["frames"] == 67 and summary["steps_per_frame"] == 1
    assert not summary["thinned"] and summary["bytes"] == out.stat().st_size < 6_000_000
    html = out.read_text()
    assert "Example 1: normal obstacles · sfc-viewer replay</title>" in html
    # no multisampling on a software renderer, set before viser's script makes its canvas
    head = html[:html.index("</head>")]
    assert head.index(page_patch.SCRIPT.decode()) < head.index("window.__VISER_EMBED_DATA__")
    doc = recording(html)
    # A frame every 1/fps seconds (fps 10), then the last one held before the loop.
    assert doc["durationSeconds"] == pytest.approx(66 / 10 + 2.0)
    heads = label_texts(doc, "/replay/head")
    assert [t for t, _ in heads] == pytest.approx([i / 10 for i in range(67)])
    assert heads[-1][1].startswith("Example 1: normal obstacles · step 66 / 66 · ")
    lines = [text for _, text in label_texts(doc, "/replay/narration")]
    assert lines[-1] == end.log[-1] == "at cell 58: A(V, G) - O is empty; finished"
    assert lines[30] == Controller_line(EXAMPLE1, 30)
    legend = {text for name in [f"/replay/legend/{i}" for i in range(20)]
              for _, text in label_texts(doc, name)}
    assert {"detected obstacle O", "frontier A(V,G) − O", "visited V, once",
            "agent c and its modified path", "target p (box) and route R",
            "original curve (faint), waypoint numbers"} <= legend
    assert not any("agent 1" in t or "mover" in t for t in legend)  # not drawn: not listed
    # the viewer's own drawing is in it: the waypoint numbers, the path
    names = {m.get("name") for _, m in doc["messages"]}
    assert {"/curve/numbers", "/replay/legend/swatches"} <= names
    assert any(str(n).startswith("/path/seg") for n in names)


def Controller_line(path: Path, t: int) -> str:
    c = Controller(path, autosave=False)
    c.run_to_end()
    c.scrub(t)
    return c.snapshot().log[-1]


def test_two_agents_and_movers_list_what_they_draw(tmp_path):
    two = build_replay(EXAMPLE1, ShareOptions(agents=2))
    legend = {text for i in range(20) for _, text in label_texts(recording(two.html),
                                                                    f"/replay/legend/{i}")}
    assert {"agent 0: path, marker, its segment's tint",
            "agent 1: path, marker, its segment's tint"} <= legend
    assert two.total == final_log(EXAMPLE1, agents=2).clock_total
    movers = build_replay("crossing_movers")  # a static scenario's name
    doc = recording(movers.html)
    legend = {text for i in range(20) for _, text in label_texts(doc, f"/replay/legend/{i}")}
    assert "mover (an obstacle that walks)" in legend
    names = {m.get("name") for _, m in doc["messages"]}
    assert any("mover" in str(n) for n in names), sorted(map(str, names))[:40]
    assert movers.frames <= 301 and movers.steps_per_frame == -(-movers.total // 300)
    assert [t for _, t in label_texts(doc, "/replay/note")] == movers.notes == [
        f"One frame every {movers.steps_per_frame} steps of {movers.total} (--steps-per-frame)."]


def test_a_large_run_is_thinned_under_the_cap_and_says_so(tmp_path):
    cap = (client_bytes() + 60_000) / 1e6
    r = build_replay("crossing_movers", ShareOptions(max_mb=cap, steps_per_frame=1))
    assert r.thinned and r.bytes <= cap * 1e6
    assert r.steps_per_frame > 1 and r.frames < r.total + 1
    assert r.notes and f"one frame every {r.steps_per_frame:,} steps" in r.notes[0]
    texts = [text for _, text in label_texts(recording(r.html), "/replay/note")]
    assert texts == r.notes  # the page says so
    free = build_replay("crossing_movers", ShareOptions(steps_per_frame=1))
    assert not free.thinned and free.frames == free.total + 1 and free.bytes > cap * 1e6


@pytest.mark.parametrize("argv, needles", [
    (["nope.json"], ["scenario:", "nope.json"]),
    ([str(EXAMPLE1), "--max-mb", "0"], ["--max-mb: 0 must be more than"]),
    ([str(EXAMPLE1), "--fps", "0"], ["--fps: 0"]),
    ([str(EXAMPLE1), "--steps-per-frame", "0"], ["--steps-per-frame: 0"]),
    ([str(EXAMPLE1), "--agents", "99"], ["--agents: 99"]),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, needles):
    out = tmp_path / "run.html"
    code, _, err = share(capsys, *argv, "-o", str(out))
    assert code == 2
    one_line(err, *needles)
    assert not out.exists()


@pytest.mark.parametrize("where, needle", [("/proc/run.html", "/proc"),
                                           ("missing/run.html", "does not exist"),
                                           ("run.gif", "must end in .html")])
def test_an_unwritable_output_is_one_line_and_exit_2(tmp_path, capsys, where, needle):
    code, _, err = share(capsys, str(EXAMPLE1), "-o", str(tmp_path / where)
                         if not where.startswith("/") else where)
    assert code == 2
    one_line(err, "-o", needle)


def test_a_disk_that_fills_is_one_line_exit_2_and_keeps_the_old_file(tmp_path, capsys,
                                                                    monkeypatch):
    out = tmp_path / "run.html"
    out.write_text("the previous replay")
    real = Path.write_bytes

    def filling(self, data):  # half the page goes in, then the disk is full
        real(self, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_bytes", filling)
    code, _, err = share(capsys, str(EXAMPLE1), "-o", str(out))
    assert code == 2
    one_line(err, "-o", str(out), "No space left on device")
    assert out.read_text() == "the previous replay"
    assert [p.name for p in tmp_path.iterdir()] == ["run.html"]  # no temporary file left


def test_frames_show_every_nth_step_and_the_last():
    r = build_replay(EXAMPLE1, ShareOptions(steps_per_frame=20, fps=4))
    heads = label_texts(recording(r.html), "/replay/head")
    assert r.frames == 5
    assert [text.split(" · ")[1] for _, text in heads] == [
        "step 0 / 66", "step 20 / 66", "step 40 / 66", "step 60 / 66", "step 66 / 66"]
    assert [t for t, _ in heads] == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])


def test_the_docs_example1_file_is_a_replay_of_example1_under_6_mb():
    """docs/share/example1.html (linked from the README): made by `sfc-viewer share example1`
    and committed only because it is under 6 MB."""
    path = STATIC.parent / "docs" / "share" / "example1.html"
    assert path.stat().st_size < 6_000_000
    html = path.read_text(encoding="utf-8")
    heads = label_texts(recording(html), "/replay/head")
    assert len(heads) == 67 and heads[-1][1].startswith("Example 1: normal obstacles · step 66")


def test_voxels_and_a_mosaic_replay_with_their_own_drawing():
    vox = build_replay("two_floors_3d", ShareOptions(steps_per_frame=2000))
    doc = recording(vox.html)
    names = {str(m.get("name")) for _, m in doc["messages"]}
    assert any(n.startswith("/voxels") for n in names), sorted(names)[:30]
    legend = {t for i in range(20) for _, t in label_texts(doc, f"/replay/legend/{i}")}
    assert "blocked, not yet detected" in legend and "frontier A(V,G) − O" not in legend
    assert label_texts(doc, "/replay/head")[-1][1].startswith("Two floors (3D) · step 4,328")
    mosaic = build_replay("nonuniform_mosaic", ShareOptions(steps_per_frame=100))
    doc = recording(mosaic.html)
    legend = {t for i in range(20) for _, t in label_texts(doc, f"/replay/legend/{i}")}
    assert "a mosaic region's border" in legend
    assert "/regions" in {m.get("name") for _, m in doc["messages"]}


def test_trajectory_is_drawn_and_listed():
    r = build_replay("example1", ShareOptions(trajectory="arc", steps_per_frame=33))
    doc = recording(r.html)
    legend = {t for i in range(20) for _, t in label_texts(doc, f"/replay/legend/{i}")}
    assert "smoothed trajectory" in legend
    def curves(d) -> int:  # the smoothed curve's line nodes
        return sum(m["type"] == "LineSegmentsMessage" and str(m.get("name")).startswith(
            "/trajectory/curve") for _, m in d["messages"])

    assert curves(doc) >= 2  # redrawn as the path grows
    assert curves(recording(build_replay("example1", ShareOptions(steps_per_frame=33)).html)) == 0


def test_a_64x64_run_at_20_percent_fits_in_25_mb(tmp_path):
    """Issue 23's size bar (the benchmark records the time)."""
    doc = {"name": "64x64 at 20%", "curve": "hilbert", "iteration": 6, "start": 0,
           "obstacles": {"random": {"fraction": 0.2, "seed": 0}}}
    path = tmp_path / "c.json"
    path.write_text(json.dumps(doc))
    r = build_replay(path)
    assert r.total > 1000 and r.frames <= 301 and not r.thinned
    assert r.bytes <= 25_000_000
