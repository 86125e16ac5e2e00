"""``sfc-viewer record``: a GIF (and an MP4 with imageio-ffmpeg) whose frames are the run
as the viewer draws it, and one-line refusals of bad options (exit code 2)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT, run_cli

pytest.importorskip("PIL")
from PIL import Image  # noqa: E402

from app.pipeline.record import (AGENT_I, LEGEND_ROWS, PATH_I, REC_PALETTE, ROUTE_I,  # noqa: E402
                                 FrameRenderer, RecordOptions, frame_times, have_ffmpeg,
                                 legend_height, legend_width, run_state, scenario_run)
from app.scene.palette import DETECTED, PALETTE, VISIT0  # noqa: E402
from sfc_core.scenario import load_scenario  # noqa: E402

EX1 = str(ROOT / "static_scenarios" / "example1.json")


def test_frame_times_cover_the_run_and_end_on_its_last_event():
    assert frame_times(66, None) == list(range(67))
    assert frame_times(66, 50) == [0, 50, 66]
    ts = frame_times(10_000, None)
    assert ts[0] == 0 and ts[-1] == 10_000 and len(ts) <= 301


def test_gif_of_example1_has_a_frame_per_event(tmp_path):
    out = tmp_path / "run.gif"
    r = run_cli("record", EX1, "-o", str(out), "--size", "320", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "67 frames of 66 events" in r.stderr
    im = Image.open(out)
    assert im.format == "GIF" and im.size == (320 + legend_width(320), 320 + 32)
    # the held end merges into the last frame: one frame per event count 0..66
    assert im.n_frames == 67
    im.seek(im.n_frames - 1)
    last = np.asarray(im.convert("RGB"))
    # the finished run: the detected obstacles' colour and the path's are on the picture
    colours = {tuple(c) for c in last.reshape(-1, 3)[::7].tolist()}
    assert tuple(PALETTE[DETECTED]) in colours
    assert tuple(REC_PALETTE[PATH_I]) in colours


def test_each_gif_frame_decodes_to_the_frame_rendered(tmp_path):
    """The GIF keeps only each frame's changed pixels (the rest transparent over the frame
    before): decoded, every frame is still the rendered one, pixel for pixel."""
    from app.pipeline.record import write_gif

    run = scenario_run(load_scenario(EX1))
    r = FrameRenderer(run.layout, run.start, RecordOptions(size=160), "x")
    frames = [r.render(run_state(run, t)) for t in range(0, len(run.planner.log) + 1, 3)]
    out = tmp_path / "run.gif"
    write_gif(iter(frames), out, 10)
    im = Image.open(out)
    assert im.n_frames == len(frames)
    for i, want in enumerate(frames):
        im.seek(i)
        got = np.asarray(im.convert("RGB"))
        assert (got == REC_PALETTE[want]).all(), i


def test_frames_show_what_the_timeline_holds():
    sc = load_scenario(EX1)
    run = scenario_run(sc)
    r = FrameRenderer(run.layout, run.start, RecordOptions(size=400), "x")
    px = 400 // 8

    def at(img, v):  # the palette index at the centre of waypoint v's cell, off the path
        x, y = run.layout.cells[v]
        return img[32 + int((7 - y) * px + px * 0.2), int(x * px + px * 0.2)]

    # t = 23: 22 detected from 21, the agent on 21 walking to 20 to sense 23
    for t in range(len(run.planner.log) + 1):
        state = run_state(run, t)
        img = r.render(state)
        for v in np.flatnonzero(state.detected):
            assert at(img, v) in (DETECTED, DETECTED + len(PALETTE)), (t, v)
        for v in np.flatnonzero(state.visit_count > 0):
            assert at(img, v) % len(PALETTE) >= VISIT0, (t, v)
        x, y = state.cells[state.current]
        assert img[32 + int((7.5 - y) * px), int((x + 0.5) * px)] == AGENT_I
        if state.target is not None:
            assert (img == ROUTE_I).any(), t


@pytest.mark.skipif(not have_ffmpeg(), reason="imageio-ffmpeg is not installed")
def test_mp4_through_imageio_ffmpeg(tmp_path):
    out = tmp_path / "run.mp4"
    r = run_cli("record", EX1, "-o", str(out), "--size", "160", "--steps-per-frame", "4",
                "--quiet")
    assert r.returncode == 0, r.stderr
    data = out.read_bytes()
    assert data[4:8] == b"ftyp"
    import imageio_ffmpeg

    meta = next(imageio_ffmpeg.read_frames(str(out)))
    assert tuple(meta["size"]) == (160 + legend_width(160), max(160, legend_height(160)) + 32)


@pytest.mark.parametrize("args, option", [
    (["-o", "x.avi"], "-o:"),
    (["-o", "x.gif", "--fps", "0"], "--fps:"),
    (["-o", "x.gif", "--fps", "120"], "--fps:"),
    (["-o", "x.gif", "--steps-per-frame", "0"], "--steps-per-frame:"),
    (["-o", "x.gif", "--size", "10"], "--size:"),
    (["-o", "x.gif", "--size", "64", "--numbers"], "--numbers:"),
    (["-o", "no/such/folder/x.gif"], "-o:"),
])
def test_bad_options_exit_2_naming_the_option(args, option, tmp_path):
    args = [a if not a.endswith((".gif", ".avi")) or "/" in a else str(tmp_path / a)
            for a in args]
    r = run_cli("record", EX1, *args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"sfc-viewer: error: {option}"), r.stderr


def test_a_scenario_a_recording_cannot_draw_is_refused_by_name(tmp_path):
    r = run_cli("record", str(ROOT / "static_scenarios" / "warehouse_3d.json"), "-o",
                str(tmp_path / "x.gif"))
    assert r.returncode == 2 and "curve:" in r.stderr and "3D" in r.stderr


@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 KB tmpfs (root in a container that allows mounts), else the test is skipped."""
    import subprocess

    where = tmp_path / "tiny"
    where.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(where)],
                          capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    yield where
    subprocess.run(["umount", str(where)], check=False)


def test_mp4_on_a_full_disk_is_one_line_with_the_reason(tiny_disk):
    """ffmpeg's own lines came first, then "cannot write ...: OSError" (issue 25, item 9)."""
    if not have_ffmpeg():
        pytest.skip("needs imageio-ffmpeg")
    import subprocess
    import sys

    out = tiny_disk / "run.mp4"
    done = subprocess.run([sys.executable, "-m", "app.cli", "record",
                           str(ROOT / "static_scenarios" / "sparse_100.json"), "-o", str(out),
                           "--size", "400", "--quiet"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 1
    assert done.stderr == f"sfc-viewer: error: -o: cannot write {out}: No space left on device\n"
    assert not list(tiny_disk.iterdir())  # no half file


def test_each_frame_has_the_legend_of_what_it_draws():
    # A recording has no panel: the legend is in the frame, right of the grid, with only
    # the entries that frame shows.
    from app.scene.palette import FREE, FRONTIER

    run = scenario_run(load_scenario(EX1))
    r = FrameRenderer(run.layout, run.start, RecordOptions(size=320), "x")
    first = r.render(run_state(run, 0))
    roles0 = r.legend_roles
    last = r.render(run_state(run, run.total))
    roles1 = r.legend_roles
    assert {"free", "frontier", "truth", "agent", "start", "curve"} <= set(roles0)
    assert not {"detected", "path"} & set(roles0)
    assert {"detected", "path", "visited"} <= set(roles1)
    assert not {"free", "frontier", "target", "route"} & set(roles1)
    assert set(roles0) | set(roles1) <= {role for role, _ in LEGEND_ROWS}
    # ... drawn there: each row's swatch in its colour in the legend's column
    col0, col1 = first[:, 320:], last[:, 320:]
    assert (col0 == FREE).any() and (col0 == FRONTIER).any() and not (col0 == DETECTED).any()
    assert (col1 == DETECTED).any() and (col1 == PATH_I).any() and not (col1 == FRONTIER).any()
    assert first.shape == (320 + 32, 320 + legend_width(320))
