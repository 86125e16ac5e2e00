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
        self.page = page  # screenshots and the mouse
        self.doc = page  # the player's document: the page, or an iframe of it
        self.offset = np.zeros(2)  # the document's top left on the page
        self.requests: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))
        page.set_default_timeout(TIMEOUT_MS)

    def open(self, path: Path) -> None:
        self.page.goto(path.as_uri())
        self.ready()

    def open_frame(self, frame, element) -> None:
        """Play the page an iframe holds (``element``: its iframe on the outer page)."""
        self.doc = frame
        box = element.bounding_box()
        self.offset = np.array([box["x"], box["y"]])
        self.ready()

    def ready(self) -> None:
        p = self.doc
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
        if self.doc is self.page:
            self.doc.locator(self.PAUSE).first.click()
        else:  # in an iframe Playwright's click never lands: the player's own Space key
            self.doc.evaluate("() => window.dispatchEvent(new KeyboardEvent('keydown', "
                              "{code: 'Space'}))")
        self.doc.locator(self.PLAY).first.wait_for()

    def time_box(self):
        return self.doc.locator("input.mantine-NumberInput-input").first

    def now(self) -> float:
        return float(self.time_box().input_value())

    def seek(self, t: float) -> None:
        """Type a time into the player's box (it pauses there)."""
        box = self.time_box()
        box.fill(f"{t:.2f}")
        self.doc.wait_for_function(
            "(t) => Math.abs(parseFloat(document.querySelector("
            "'input.mantine-NumberInput-input').value) - t) < 0.06", arg=t)

    def scrub(self, share: float) -> float:
        """Click the scrubber ``share`` of the way along; the time it shows then."""
        # The time box keeps the focus after typing; its blur would commit its old value.
        self.doc.evaluate("() => document.activeElement && document.activeElement.blur()")
        box = self.doc.locator(".mantine-Slider-track").first.bounding_box()
        before = self.now()
        self.page.mouse.click(box["x"] + box["width"] * share, box["y"] + box["height"] / 2)
        self.doc.wait_for_function(
            "(t) => parseFloat(document.querySelector('input.mantine-NumberInput-input')"
            ".value) !== t", arg=before)
        return self.now()

    def to_last_frame(self, rep) -> None:
        """Into the last frame's hold (typed into the scrub bar's time box: a click on the
        scrubber's very end makes viser's player loop to the start, paused)."""
        self.seek((rep.frames - 1) / 10 + 1.0)

    def play(self) -> None:
        self.doc.locator(self.PLAY).first.click()
        self.doc.locator(self.PAUSE).first.wait_for()

    def cell_points(self, cells: np.ndarray, side: int) -> np.ndarray:
        """Page (x, y) of a point inside each cell: its lower right quarter, clear of the
        waypoint number (top left), the curve and the path (through the centre)."""
        c = 10.0 / side
        world = [((x + 0.8) * c, (y + 0.2) * c, 0.0) for x, y in cells.tolist()]
        return np.array(self.doc.evaluate(
            """(pts) => { const m = window.__viserMutable; const cam = m.camera;
            const ref = m.nodeRefFromName['/border']; ref.updateWorldMatrix(true, false);
            const r = m.canvas.getBoundingClientRect();
            return pts.map(([x, y, z]) => {
              const v = cam.position.clone().set(x, y, z); ref.localToWorld(v); v.project(cam);
              return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height]; });
            }""", world)) + self.offset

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
    # software GL here: the page's canvas is not multisampled (app/page_patch.py)
    assert replay.page.evaluate("""() => [window.__sfcSoftwareGL(), window.__viserMutable
        .canvas.getContext('webgl2').getContextAttributes().antialias]""") == [True, False]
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


def run_notebook(path: Path, cwd: Path) -> list:
    """Run a notebook's code cells in order, in one namespace, from ``cwd`` (as a kernel
    would; nbclient is not needed), and return the value each cell ends with, as a notebook
    shows it."""
    import ast
    import json
    import os

    ns: dict = {}
    shown = []
    old = os.getcwd()
    os.chdir(cwd)
    try:
        for cell in json.loads(path.read_text())["cells"]:
            if cell["cell_type"] != "code":
                continue
            tree = ast.parse("".join(cell["source"]))
            last = tree.body[-1] if tree.body and isinstance(tree.body[-1], ast.Expr) else None
            body = tree.body[:-1] if last is not None else tree.body
            exec(compile(ast.Module(body, []), "<cell>", "exec"), ns)
            if last is not None:
                shown.append(eval(compile(ast.Expression(last.value), "<cell>", "eval"), ns))
    finally:
        os.chdir(old)
    return shown


def test_the_lesson_notebook_shows_its_replays_inline(browser, tmp_path, shots_dir):
    """examples/lesson.ipynb: Example 1 and the movers, each an iframe with its page in
    srcdoc (``_repr_html_``), playing offline to its last frame; and its save cell's file."""
    root = Path(__file__).resolve().parents[2]
    shown = run_notebook(root / "examples" / "lesson.ipynb", tmp_path)
    inline = [v for v in shown if hasattr(v, "_repr_html_")]
    assert len(inline) == 2 and (tmp_path / "example1.html").stat().st_size > 500_000
    ctx = browser.new_context(viewport={"width": 1100, "height": 1300})
    ctx.route("**/*", lambda route: route.continue_() if route.request.url.startswith(LOCAL)
              else route.abort())
    try:
        page = ctx.new_page()
        r = Replay(page)
        page.set_content("<html><body style='margin:0'>" + "".join(
            f"<div style='margin:8px'>{v._repr_html_()}</div>" for v in inline)
            + "</body></html>")
        frames = page.locator("iframe")
        assert frames.count() == 2
        for i, (value, scenario) in enumerate(zip(inline, ["example1", "crossing_movers"])):
            element = frames.nth(i)
            element.scroll_into_view_if_needed()
            r.open_frame(element.element_handle().content_frame(), element)
            r.to_last_frame(value.page)
            ctl = controller(scenario)
            ctl.scrub(ctl.snapshot().clock_total)
            r.wait_cells(ctl.snapshot(), share=0.9)
            page.screenshot(path=str(shots_dir / f"share_notebook_{i}.png"))
        # (Chromium reports no request of a srcdoc iframe here; the route above would
        # have refused any that left the page.)
        assert all(u.startswith(LOCAL + ("about:",)) for u in r.requests), \
            sorted({u.split(":")[0] for u in r.requests})
    finally:
        ctx.close()


def test_the_viewer_share_button_downloads_the_page(page):
    """Files > Share as HTML: the page of the run on screen arrives as a download."""
    page.load_example1(tab="Files")
    with page.page.expect_download(timeout=TIMEOUT_MS) as got:
        page.page.get_by_role("button", name="Share as HTML").click()
    dl = got.value
    assert dl.suggested_filename == "sfc-viewer-example-1-normal-obstacles.html"
    text = Path(dl.path()).read_text(encoding="utf-8")
    assert text.startswith("<!doctype html>") and '"generator": "sfc-viewer share"' in text
    assert '"steps": 66' in text and "window.__VISER_EMBED_DATA__" in text
    assert all(u.startswith("http://127.0.0.1") or u.startswith(("data:", "blob:"))
               for u in page.requests)


def test_a_link_opens_its_scenario_at_its_speed(browser, viewer):
    """``?scenario=NAME&speed=S`` (viser gives the server no URL: the tab sends its own)."""
    ctx = browser.new_context(viewport={"width": 1000, "height": 800})
    try:
        p = ctx.new_page()
        p.set_default_timeout(TIMEOUT_MS)
        p.goto(viewer.url + "?scenario=crossing_movers&speed=20")
        deadline = time.time() + 90
        while time.time() < deadline:
            snap = viewer.controller.snapshot()
            if snap.static_name == "crossing_movers" and snap.speed == 20:
                break
            time.sleep(0.2)
        assert snap.static_name == "crossing_movers" and snap.speed == 20
        before = len(viewer.panel.errors)
        p.goto(viewer.url + "?scenario=nope&speed=3")
        deadline = time.time() + 90
        while time.time() < deadline and len(viewer.panel.errors) == before:
            time.sleep(0.2)
        assert any("link: scenario='nope' is not a static scenario" in e
                   for e in viewer.panel.errors[before:])
        assert viewer.controller.snapshot().static_name == "crossing_movers"
    finally:
        ctx.close()
