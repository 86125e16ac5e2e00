"""Every frame a tab shows is ONE state of the run (issue 22 §1), in real Chromium with
software GL: screenshots taken while playing are read cell by cell, and the agent's disc
found, and each must be one event prefix of ``sfc-viewer run --json`` (framecheck.py).
The finished run must show the final state.  Frames are sampled as fast as Playwright
takes screenshots; a tab that cannot keep up may skip states, never mix two."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest
from conftest import Page
from framecheck import AGENT_TOL, CAPTURE_JS, Matcher, Reader, run_cli

from app.scene.palette import AGENT_RGB

pytestmark = pytest.mark.browser


def _pixels(page) -> np.ndarray:
    import imageio.v3 as iio

    return iio.imread(io.BytesIO(page.page.screenshot(clip=page.canvas_box())))


def _palette(view) -> np.ndarray:
    get = getattr(view, "cell_palette", None)
    if get is not None:
        return get()
    from app.scene.palette import PALETTE

    return PALETTE


def _reader(page, run) -> Reader:
    view = page.app.view
    return Reader(view, page.client().camera, run, _palette(view), page.canvas_box())


def _check_frames(pages, run, shots_dir, label: str, *,
                  max_seconds: float = 40.0) -> tuple[list[int], list[str]]:
    """Every frame each page renders while the run plays (``CAPTURE_JS``), until it
    finishes (or the budget is spent) and its last frames are in.  Returns the prefixes
    matched (per page the least one >= the one before) and the failures."""
    c = pages[0].app.controller
    matcher = Matcher(run)
    readers = [_reader(p, run) for p in pages]
    for p, r in zip(pages, readers):
        p.page.evaluate("(a) => window.__sfcFrames.setup(a)",
                        {"pts": r.points(), "agent": [int(v) for v in AGENT_RGB],
                         "tol": AGENT_TOL})
    last = [0] * len(pages)
    seen_k: list[int] = []
    fails: list[str] = []
    c.play()
    t0 = time.time()
    done_at = None
    while True:
        time.sleep(0.5)
        for i, (p, r) in enumerate(zip(pages, readers)):
            got = p.page.evaluate("() => window.__sfcFrames.take()")
            assert not got["err"], got["err"]
            for f in got["frames"]:
                ks, why = matcher.match(r.read_rgb(f["rgb"], f["n"], f["x"], f["y"]))
                ahead = [k for k in ks if k >= last[i]]
                if not ks:
                    fails.append(f"tab {i} frame {f['frame']}: {why}")
                elif not ahead:
                    fails.append(f"tab {i} frame {f['frame']}: went back from prefix "
                                 f"{last[i]} to {ks}")
                else:
                    last[i] = ahead[0]
                    seen_k.append(ahead[0])
        if done_at is None and (c.snapshot().mode.value != "running"
                                or time.time() - t0 > max_seconds):
            done_at = time.time()
        elif done_at is not None and time.time() - done_at > 2.0:
            break
    for p in pages:
        p.page.evaluate("() => window.__sfcFrames.stop()")
    return seen_k, fails


def _check_final(pages, run, shots_dir, label: str) -> None:
    """Once the run has finished, every tab shows the state after the last event."""
    c = pages[0].app.controller
    deadline = time.time() + 120
    while c.snapshot().mode.value != "finished":
        assert time.time() < deadline, "the run did not finish"
        time.sleep(0.2)
    matcher = Matcher(run)
    final = matcher.state(run.events)
    for i, p in enumerate(pages):
        reader = _reader(p, run)
        deadline = time.time() + 60
        while True:  # the last frames may still be on their way
            img = _pixels(p)
            frame = reader.read(img)
            ks, why = matcher.match(frame)
            if any(np.array_equal(matcher.state(k), final) and
                   matcher.agent_at[k] == matcher.agent_at[-1] for k in ks):
                break
            if time.time() > deadline:
                import imageio.v3 as iio

                iio.imwrite(shots_dir / f"frames_{label}_final_tab{i}.png", img)
                raise AssertionError(f"tab {i}: the finished run shows prefixes {ks}, not "
                                     f"the final state ({run.events} events): {why}")
            time.sleep(0.5)


def _play(pages, run, shots_dir, label: str, speed: float, *, min_frames: int,
          finish: bool = True, max_seconds: float = 40.0) -> list[int]:
    c = pages[0].app.controller
    for p in pages:
        p.wait_frames(3)
    c.set_speed(speed)
    try:
        seen, fails = _check_frames(pages, run, shots_dir, label, max_seconds=max_seconds)
    finally:
        if not finish:
            c.pause()
    assert not fails, f"{len(fails)} of {len(seen) + len(fails)} frames are no one " \
                      "state of the run:\n" + "\n".join(fails[:10])
    assert len(seen) >= min_frames, f"only {len(seen)} frames rendered"
    assert len(set(seen)) >= min(3, len(seen)), f"the frames saw too little: {seen}"
    if finish:
        _check_final(pages, run, shots_dir, label)
    pages[0].page.screenshot(path=str(shots_dir / f"frames_{label}.png"))
    return seen


@pytest.fixture(scope="module")
def page(browser, viewer):
    """A tab a little smaller than the other tests' (screenshots come faster)."""
    ctx = browser.new_context(viewport={"width": 1100, "height": 760})
    ctx.add_init_script(CAPTURE_JS)
    p = Page(ctx.new_page(), viewer)
    p.open()
    yield p
    ctx.close()


def _example1(page, tmp_path):
    c = page.app.controller
    c.load_static("example1")
    page.wait_server(lambda s: s.iteration == 3 and s.t == 0, what="Example 1 loaded")
    return run_cli(c.scenario_json(), tmp_path)


@pytest.mark.parametrize("speed, min_frames", [(5, 10), (20, 4), (50, 2)])
def test_every_frame_is_one_state_example1(page, tmp_path, shots_dir, speed, min_frames):
    run = _example1(page, tmp_path)
    assert run.events == 66
    page.page.get_by_role("tab", name="Run").click()
    _play([page], run, shots_dir, f"example1_{speed}", speed, min_frames=min_frames)


def test_every_frame_is_one_state_64x64_20_percent(page, tmp_path, shots_dir):
    c = page.app.controller
    c.load_static("example1")
    c.set_iteration(6)
    c.set_random(0.2, 0.0, 11)
    page.wait_server(lambda s: s.iteration == 6 and s.t == 0, what="iteration 6")
    run = run_cli(c.scenario_json(), tmp_path)
    assert run.side == 64 and 0.15 < run.blocked.mean() < 0.25
    seen = _play([page], run, shots_dir, "64x64", 20, min_frames=10, finish=False,
                 max_seconds=30)
    assert max(seen) > 40


def test_every_frame_is_one_state_in_three_tabs(browser, viewer, tmp_path, shots_dir):
    contexts, pages = [], []
    try:
        for _ in range(3):
            ctx = browser.new_context(viewport={"width": 1000, "height": 760})
            ctx.add_init_script(CAPTURE_JS)
            p = Page(ctx.new_page(), viewer)
            p.open()
            contexts.append(ctx)
            pages.append(p)
        run = _example1(pages[0], tmp_path)
        _play(pages, run, shots_dir, "three_tabs", 10, min_frames=3)
    finally:
        for ctx in contexts:
            ctx.close()
