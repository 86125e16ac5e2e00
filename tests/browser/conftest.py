"""End-to-end fixtures: the viewer in-process on 127.0.0.1 (port 0) and Debian's headless
chromium driven by Playwright (never ``playwright install``: its download cannot work here).

Software WebGL (SwiftShader) is slow, so timeouts are generous and the scenes small
(iteration <= 6).  Every request the page makes is recorded, to check the viewer is offline.
"""

from __future__ import annotations

import io
import os
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = os.environ.get("SFC_CHROMIUM", "/usr/bin/chromium")
LAUNCH_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
TIMEOUT_MS = 90_000


def pytest_collection_modifyitems(config, items):
    reason = None
    if not Path(CHROMIUM).exists():
        reason = f"{CHROMIUM} is missing: apt-get install chromium (make test does it)"
    else:
        try:
            from playwright import sync_api  # noqa: F401
        except ImportError:
            reason = "playwright is not installed: pip install playwright"
    for item in items:
        if "browser" in str(item.fspath) and item.get_closest_marker("browser") is None:
            item.add_marker(pytest.mark.browser)
        if reason and item.get_closest_marker("browser") is not None:
            item.add_marker(pytest.mark.skip(reason=reason))


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=LAUNCH_ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def viewer(tmp_path_factory):
    from app.viewer import build_app

    app = build_app("127.0.0.1", 0, None, tmp_path_factory.mktemp("autosave") / "last.json")
    yield app
    app.stop()


class Page:
    """A Playwright page on the viewer, with the helpers the tests share."""

    def __init__(self, page, app) -> None:
        self.page = page
        self.app = app
        self.requests: list[str] = []
        page.on("request", lambda r: self.requests.append(r.url))

    # -- loading
    def open(self) -> None:
        page = self.page
        page.set_default_timeout(TIMEOUT_MS)
        page.goto(self.app.url)
        page.wait_for_function("() => !document.body.innerText.includes('Connecting...')")
        page.wait_for_function(
            "() => window.__viserMutable && window.__viserMutable.nodeRefFromName['/cells']")
        self.wait_frames(3)
        page.wait_for_function(
            "() => window.__viserTestpoints.rendererInfo.render.triangles > 0")
        # The "software WebGL" notice covers the canvas' top left.
        page.add_style_tag(content=".mantine-Notification-root{display:none!important}")
        deadline = time.time() + 30
        while time.time() < deadline and not self.client_camera_ready():
            time.sleep(0.1)

    def load_example1(self, tab: str = "Run") -> None:
        """Example 1 on the server, at t = 0, with ``tab`` open and a few frames drawn."""
        self.app.controller.load_static("example1")
        self.wait_server(lambda s: s.iteration == 3 and s.t == 0, what="Example 1 loaded")
        self.page.get_by_role("tab", name=tab).click()
        self.wait_frames(3)

    def wait_text(self, *parts: str, timeout: float = 30.0) -> str:
        """Poll the page's text until it holds every one of ``parts``; the text seen."""
        deadline = time.time() + timeout
        body = ""
        while time.time() < deadline:
            body = self.page.inner_text("body")
            if all(p in body for p in parts):
                return body
            time.sleep(0.1)
        raise AssertionError(f"the page never showed {[p for p in parts if p not in body]!r}")

    def frame(self) -> int:
        return int(self.page.evaluate("() => window.__viserTestpoints.rendererInfo.render.frame"))

    def wait_frames(self, n: int) -> None:
        self.page.wait_for_function(
            "(n) => window.__viserTestpoints && window.__viserTestpoints.rendererInfo"
            " && window.__viserTestpoints.rendererInfo.render.frame >= n",
            arg=self.frame_safe() + n)

    def frame_safe(self) -> int:
        try:
            return self.frame()
        except Exception:
            return 0

    def slider_number_box(self, label: str):
        """The number box next to a viser slider (its <label for=...> names the slider root,
        a div, which Playwright's get_by_label does not resolve)."""
        page = self.page
        lab = page.locator("label", has_text=label).first
        lab.wait_for(state="visible")
        slider_id = lab.get_attribute("for")
        return page.locator(f'[id="{slider_id}"]').locator("xpath=..").locator(
            "input.mantine-NumberInput-input")

    # -- the server side of this page
    def client(self):
        clients = list(self.app.server.get_clients().values())
        assert clients, "no client connected"
        return clients[-1]

    def client_camera_ready(self) -> bool:
        try:
            cam = self.client().camera
            return cam.image_width > 0 and float(cam.fov) > 0
        except Exception:
            return False

    def snapshot(self):
        return self.app.controller.snapshot()

    def wait_server(self, predicate, timeout: float = 30.0, what: str = "condition"):
        deadline = time.time() + timeout
        while time.time() < deadline:
            snap = self.snapshot()
            if predicate(snap):
                return snap
            time.sleep(0.05)
        raise AssertionError(f"server: timed out waiting for {what}")

    # -- pixels
    def canvas_box(self) -> dict:
        return self.page.locator("canvas").first.bounding_box()

    def canvas_pixels(self) -> np.ndarray:
        import imageio.v3 as iio

        box = self.canvas_box()
        png = self.page.screenshot(clip=box)
        return iio.imread(io.BytesIO(png))[..., :3].astype(np.int16)

    def cell_xy(self, x: int, y: int) -> tuple[float, float]:
        """Page coordinates of cell (x, y)'s centre, through this client's camera."""
        view = self.app.view
        u, v, depth = view.project(self.client().camera, view.cell_centres_world([(x, y)]))
        assert depth[0] > 0
        box = self.canvas_box()
        return box["x"] + float(u[0]) * box["width"], box["y"] + float(v[0]) * box["height"]

    def wait_pixels_change(self, before: np.ndarray, region=None, timeout: float = 30.0,
                           min_changed: int = 20) -> np.ndarray:
        """Poll screenshots until at least ``min_changed`` pixels (in ``region`` = (x0, y0,
        x1, y1) canvas pixels, or anywhere) differ from ``before``."""
        deadline = time.time() + timeout
        while True:
            now = self.canvas_pixels()
            if now.shape == before.shape:
                diff = np.abs(now - before).sum(axis=2) > 30
                if region is not None:
                    x0, y0, x1, y1 = (int(round(v)) for v in region)
                    diff = diff[max(y0, 0):y1, max(x0, 0):x1]
                if int(diff.sum()) >= min_changed:
                    return now
            if time.time() > deadline:
                raise AssertionError("the canvas did not change")
            time.sleep(0.25)


def _tab(browser, viewer, width: int, height: int, capture: bool):
    """A tab of its own context at ``width`` x ``height``, open on the viewer; ``capture``:
    framecheck.py reads back each frame it draws, when a test asks."""
    from framecheck import CAPTURE_JS

    ctx = browser.new_context(viewport={"width": width, "height": height})
    if capture:
        ctx.add_init_script(CAPTURE_JS)
    p = Page(ctx.new_page(), viewer)
    p.open()
    yield p
    ctx.close()


@pytest.fixture(scope="module")
def page(browser, viewer):
    yield from _tab(browser, viewer, 1400, 900, capture=True)


@pytest.fixture(scope="module")
def class_page(browser, viewer):
    """The page at 1280 x 800, a class's projector (issue 22)."""
    yield from _tab(browser, viewer, 1280, 800, capture=False)


@pytest.fixture(scope="module")
def frame_page(browser, viewer):
    """The frame check's tab, a little smaller than the other tests' so that screenshots
    come faster."""
    yield from _tab(browser, viewer, 1100, 760, capture=True)


DOCS_SHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


@pytest.fixture(scope="session")
def docs_shot(shots_dir):
    """``docs_shot(page, name)`` saves a screenshot the docs show: into docs/screenshots when
    ``SFC_DOCS_SHOTS=1`` (``make screenshots``), else beside the other shots, so that
    ``make test`` never writes into the tree.  Saved as a palette PNG, to keep the README's
    images small (they are looked at, not measured)."""
    from PIL import Image

    out = DOCS_SHOTS if os.environ.get("SFC_DOCS_SHOTS") == "1" else shots_dir / "docs"
    out.mkdir(parents=True, exist_ok=True)

    def save(pw_page, name: str, width: int = 1024) -> Path:
        # the software-GL notice (hidden by Page.open's style) came back over a docs shot
        # (that notice alone: never the container every other notification shows in)
        pw_page.evaluate("""() => { for (const e of document.querySelectorAll(
            '.mantine-Notification-root')) if ((e.textContent || '').includes('Software WebGL'))
            e.style.setProperty('display', 'none', 'important'); }""")
        img = Image.open(io.BytesIO(pw_page.screenshot())).convert("RGB")
        if img.width > width:
            img = img.resize((width, round(img.height * width / img.width)), Image.LANCZOS)
        path = out / f"{name}.png"
        img.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
        return path

    return save


@pytest.fixture(scope="session")
def shots_dir() -> Path:
    out = Path(os.environ.get("SFC_SHOTS", "/tmp/sfc-viewer-shots"))
    out.mkdir(parents=True, exist_ok=True)
    return out
