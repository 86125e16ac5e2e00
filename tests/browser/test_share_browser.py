"""The shared replay page (issue 23) in real Chromium, from file:// with the network blocked:
its first frame draws Example 1's grid, play advances it, the scrubber reaches the last frame
with the run's final V and O, and a mover scenario and a 2-agent run replay too.  Cell
colours are sampled from screenshots at points projected through the page's own camera, and
compared with the viewer's palette index of each cell at that step (``cell_states``)."""

from __future__ import annotations

import io
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import TIMEOUT_MS

from app.pipeline.replay import ShareOptions, build_replay
from app.scene.palette import DETECTED, PALETTE
from app.scene.texture import cell_states
from app.session import Controller

pytestmark = pytest.mark.browser

LOCAL = ("file:", "data:", "blob:")
TOL = 14  # per channel: the texture's filtering and the canvas' colour handling


def controller(scenario: str, **options) -> Controller:
    c = Controller(Path("static_scenarios") / f"{scenario}.json" if "/" not in scenario
                   else Path(scenario), autosave=False)
    if "agents" in options:
        c.set_agents(options["agents"])
    c.run_to_end()
    return c


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """The replay files the tests open: (path, the controller of the same run)."""
    out = tmp_path_factory.mktemp("share")
    made = {}
    for key, scenario, opts in [("example1", "example1", {}),
                                ("movers", "crossing_movers", {}),
                                ("two", "example1", {"agents": 2})]:
        r = build_replay(scenario, ShareOptions(**opts))
        path = out / f"{key}.html"
        r.save(path)
        made[key] = (path, controller(scenario, **opts), r)
    return made


class Replay:
    def __init__(self, page) -> None:
        self.page = page
        self.requests: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))

    def open(self, path: Path) -> None:
        p = self.page
        p.set_default_timeout(TIMEOUT_MS)
        p.goto(path.as_uri())
        p.wait_for_function("() => window.__viserMutable && "
                            "window.__viserMutable.nodeRefFromName['/border'] && "
                            "('/replay/head' in window.__viserMutable.nodeRefFromName)")
        p.wait_for_function("() => window.__viserTestpoints.rendererInfo.render.frame > 2")
        p.add_style_tag(content=".mantine-Notification-root{display:none!important}")
        # The player starts playing on its real-time clock; a slow page (software GL on a
        # loaded machine) jumps ahead, so every step below starts from a pause.
        self.pause()

    PLAY = "button:has(svg.tabler-icon-player-play-filled)"
    PAUSE = "button:has(svg.tabler-icon-player-pause-filled)"

    def pause(self) -> None:
        self.page.locator(self.PAUSE).first.click()
        self.page.locator(self.PLAY).first.wait_for()

    def time_box(self):
        return self.page.locator("input.mantine-NumberInput-input").first

    def now(self) -> float:
        return float(self.time_box().input_value())

    def seek(self, t: float) -> None:
        """Type a time into the player's box (it pauses there)."""
        box = self.time_box()
        box.fill(f"{t:.2f}")
        self.page.wait_for_function(
            "(t) => Math.abs(parseFloat(document.querySelector("
            "'input.mantine-NumberInput-input').value) - t) < 0.06", arg=t)

    def scrub(self, share: float) -> float:
        """Click the scrubber ``share`` of the way along; the time it shows then."""
        # The time box keeps the focus after typing; its blur would commit its old value.
        self.page.evaluate("() => document.activeElement && document.activeElement.blur()")
        box = self.page.locator(".mantine-Slider-track").first.bounding_box()
        before = self.now()
        self.page.mouse.click(box["x"] + box["width"] * share, box["y"] + box["height"] / 2)
        self.page.wait_for_function(
            "(t) => parseFloat(document.querySelector('input.mantine-NumberInput-input')"
            ".value) !== t", arg=before)
        return self.now()

    def to_last_frame(self, rep) -> None:
        """Into the last frame's hold (typed into the scrub bar's time box: a click on the
        scrubber's very end makes viser's player loop to the start, paused)."""
        self.seek((rep.frames - 1) / 10 + 1.0)

    def play(self) -> None:
        self.page.locator(self.PLAY).first.click()
        self.page.locator(self.PAUSE).first.wait_for()

    def cell_points(self, cells: np.ndarray, side: int) -> np.ndarray:
        """Page (x, y) of a point inside each cell: its lower right quarter, clear of the
        waypoint number (top left), the curve and the path (through the centre)."""
        c = 10.0 / side
        world = [((x + 0.8) * c, (y + 0.2) * c, 0.0) for x, y in cells.tolist()]
        return np.array(self.page.evaluate(
            """(pts) => { const m = window.__viserMutable; const cam = m.camera;
            const ref = m.nodeRefFromName['/border']; ref.updateWorldMatrix(true, false);
            const r = m.canvas.getBoundingClientRect();
            return pts.map(([x, y, z]) => {
              const v = cam.position.clone().set(x, y, z); ref.localToWorld(v); v.project(cam);
              return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height]; });
            }""", world))

    def pixels(self) -> np.ndarray:
        import imageio.v3 as iio

        png = self.page.screenshot()
        return iio.imread(io.BytesIO(png))[..., :3].astype(np.int16)

    def colours_at(self, pts: np.ndarray) -> np.ndarray:
        img = self.pixels()
        xy = np.round(pts).astype(int)
        return img[xy[:, 1], xy[:, 0]]

    def wait_cells(self, snap, share: float = 0.95, timeout: float = 60.0,
                   alternatives=()) -> np.ndarray:
        """Poll screenshots until at least ``share`` of the cells show the colour of their
        state in ``snap`` (or in one of the ``alternatives``); returns the per-cell match."""
        wants = [PALETTE[cell_states(s, True)].astype(np.int16) for s in (snap, *alternatives)]
        pts = self.cell_points(np.asarray(snap.cells), int(snap.side))
        deadline = time.time() + timeout
        while True:
            got = self.colours_at(pts)
            oks = [np.abs(got - want).max(axis=1) <= TOL for want in wants]
            best = int(np.argmax([o.mean() for o in oks]))
            ok, want = oks[best], wants[best]
            if ok.mean() >= share or time.time() > deadline:
                assert ok.mean() >= share, (f"{ok.mean():.2f} of the cells match; first "
                                            f"misses: {np.flatnonzero(~ok)[:8].tolist()}, "
                                            f"got {got[~ok][:4].tolist()} want "
                                            f"{want[~ok][:4].tolist()}")
                return ok
            time.sleep(0.5)


@pytest.fixture
def replay(browser):
    ctx = browser.new_context(viewport={"width": 1000, "height": 800})
    # The network is blocked: only the page itself and what it makes in memory may load.
    ctx.route("**/*", lambda route: route.continue_() if route.request.url.startswith(LOCAL)
              else route.abort())
    r = Replay(ctx.new_page())
    yield r
    ctx.close()


def test_example1_plays_offline_from_its_first_frame_to_the_final_v_and_o(pages, replay,
                                                                          shots_dir):
    path, ctl, rep = pages["example1"]
    replay.open(path)
    # The first frame: Example 1's grid at t = 0 (the truth's 13 blocked cells, the start).
    replay.seek(0.0)
    ctl.scrub(0)
    first = ctl.snapshot()
    replay.wait_cells(first)
    replay.page.screenshot(path=str(shots_dir / "share_example1_first.png"))
    before = replay.pixels()
    # Play advances the scene.
    replay.play()
    replay.page.wait_for_function("() => parseFloat(document.querySelector("
                                  "'input.mantine-NumberInput-input').value) > 1.5")
    replay.pause()  # (a slow page may have looped on meanwhile: the time is not checked)
    after = replay.pixels()
    assert (np.abs(after - before).sum(axis=2) > 40).sum() > 500
    # The scrubber, half way: the frame at the time it shows (to a tenth of a second, a
    # frame's length at 10 fps: this frame or the one before).
    t = replay.scrub(0.5)
    assert 0.5 < t < (rep.frames - 1) / 10
    k = round(t * 10)
    ctl.scrub(k)
    at = ctl.snapshot()
    ctl.scrub(k - 1)
    replay.wait_cells(at, share=0.97, alternatives=[ctl.snapshot()])
    # The last frame: the run's final V and O.
    replay.to_last_frame(rep)
    ctl.scrub(ctl.snapshot().clock_total)
    last = ctl.snapshot()
    ok = replay.wait_cells(last, share=0.97)
    detected = np.flatnonzero(np.asarray(last.detected))
    assert len(detected) and ok[detected].all()
    replay.page.screenshot(path=str(shots_dir / "share_example1_last.png"))
    assert replay.requests and all(u.startswith(LOCAL) for u in replay.requests), \
        sorted({u.split(":")[0] for u in replay.requests})


def test_the_first_frame_is_not_the_last(pages, replay):
    """The sampling can tell frames apart: t = 0 does not pass for the final state."""
    path, ctl, _ = pages["example1"]
    replay.open(path)
    replay.seek(0.0)
    ctl.scrub(ctl.snapshot().clock_total)
    with pytest.raises(AssertionError):
        replay.wait_cells(ctl.snapshot(), share=0.9, timeout=3.0)


@pytest.mark.parametrize("key", ["movers", "two"])
def test_a_mover_scenario_and_two_agents_replay_to_their_end(pages, replay, shots_dir, key):
    path, ctl, rep = pages[key]
    replay.open(path)
    replay.to_last_frame(rep)
    ctl.scrub(ctl.snapshot().clock_total)
    last = ctl.snapshot()
    # Movers and their trails stand over some cells; the rest show the final V and O.
    ok = replay.wait_cells(last, share=0.9)
    assert replay.now() == pytest.approx((rep.frames - 1) / 10 + 1.0, abs=0.06)  # still there
    det = np.flatnonzero(cell_states(last, True) == DETECTED)
    assert len(det) and ok[det].mean() >= 0.8
    replay.page.screenshot(path=str(shots_dir / f"share_{key}_last.png"))
    assert all(u.startswith(LOCAL) for u in replay.requests)
