"""A user's action before bulk work (``app.foreground``), and what made a class server's
burst of actions slow (issue 28): the waypoint numbers made by every tab at once, and viser
encoding each cell picture's placeholder.  A class tab's panel being built waits while
another tab's action is in flight, and goes on once that action's frame is drawn."""

from __future__ import annotations

import threading
import time

import pytest

from app import foreground
from app.foreground import Foreground, Yielding
from app.scene import numbers
from app.viewer import build_class

from class_client import ClassTab


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_an_action_is_in_flight_from_its_callback_to_a_frame_begun_after_it() -> None:
    clock = Clock()
    fg = Foreground(clock)
    key = object()
    assert not fg.busy()
    fg.begin(key)
    assert fg.busy()
    clock.now += 0.01
    fg.end(key)
    assert fg.busy()  # its frame is not out yet
    fg.drawn(key, started=clock.now - 0.005)  # a frame begun before it ended: not its
    assert fg.busy()
    fg.drawn(object(), started=clock.now + 0.01)  # another session's frame
    assert fg.busy()
    fg.drawn(key, started=clock.now + 0.001)
    assert not fg.busy()


def test_two_actions_of_one_session_and_one_that_never_draws() -> None:
    clock = Clock()
    fg = Foreground(clock)
    key = object()
    fg.begin(key)
    fg.begin(key)  # a guard inside a guard, or two tabs of one session
    fg.end(key)
    fg.drawn(key, started=clock.now + 1e-3)
    assert fg.busy()  # one is still working
    fg.end(key)
    clock.now += 1e-3
    fg.drawn(key, started=clock.now)
    assert not fg.busy()
    # A refused or idle action draws nothing: it stops counting after HOLD_S.
    fg.begin(key)
    fg.end(key)
    clock.now += foreground.HOLD_S - 1e-3
    assert fg.busy()
    clock.now += 2e-3
    assert not fg.busy()


class Api:
    """A GUI API that records its calls in order with the test's own marks."""

    def __init__(self, seq: list) -> None:
        self.seq = seq
        self.theme = "dark"

    def add_button(self, label: str) -> str:
        self.seq.append(("add", label))
        return label

    def flush(self) -> None:
        self.seq.append(("flush",))


def test_a_building_api_waits_for_the_action_in_flight_and_a_built_one_never_does(
        monkeypatch) -> None:
    monkeypatch.setattr(foreground, "HOLD_S", 60.0)  # only the drawn frame ends it
    fg = Foreground()
    seq: list = []
    api = Yielding(Api(seq), fg)
    key = object()
    fg.begin(key)
    api.add_button("before the build")  # not building: straight through
    api.building(True)
    t = threading.Thread(target=api.add_button, args=("during",))
    t.start()
    time.sleep(0.3)
    assert seq == [("add", "before the build")]  # held while the action is in flight
    api.flush()  # not an element: never held
    fg.end(key)
    seq.append(("drawn",))
    fg.drawn(key, started=time.perf_counter())
    t.join(5)
    assert seq == [("add", "before the build"), ("flush",), ("drawn",), ("add", "during")]
    assert api.theme == "dark"
    api.theme = "light"  # attributes are the real API's
    assert api.wrapped.theme == "light"
    assert fg.yielded_s > 0.25


def test_a_build_waits_in_all_no_longer_than_its_budget(monkeypatch) -> None:
    monkeypatch.setattr(foreground, "HOLD_S", 60.0)
    monkeypatch.setattr(foreground, "BUILD_YIELD_S", 0.2)
    fg = Foreground()
    seq: list = []
    api = Yielding(Api(seq), fg)
    fg.begin(object())  # an action that never ends
    api.building(True)
    t0 = time.perf_counter()
    for i in range(5):
        api.add_button(str(i))
    assert len(seq) == 5
    # the first call spent the budget, the others went straight through
    assert 0.2 <= fg.yielded_s < 0.3 and time.perf_counter() - t0 < 2.0


def test_many_tabs_asking_for_one_grids_numbers_at_once_make_them_once(monkeypatch) -> None:
    """Fifteen tabs of a class changing to iteration 4 at once each missed the cache and
    made the same mesh (a third of the burst's time)."""
    import numpy as np

    made = []
    real = numbers.textured_glb

    def slow(*a, **k):
        made.append(1)
        time.sleep(0.05)  # long enough for every thread to miss the cache
        return real(*a, **k)

    monkeypatch.setattr(numbers, "textured_glb", slow)
    numbers._numbers_glb.cache_clear()
    cells = np.array([(x, y) for y in range(8) for x in range(8)])
    out: list[bytes] = []
    ts = [threading.Thread(target=lambda: out.append(numbers.numbers_glb(cells, 1.0, 0.01, 0.0)))
          for _ in range(8)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(10)
    assert len(out) == 8 and len(set(out)) == 1
    assert len(made) == 1
    numbers._numbers_glb.cache_clear()


@pytest.fixture
def klass(tmp_path):
    apps, tabs = [], []

    def _tab(a):
        t = ClassTab(a.port)
        tabs.append(t)
        # built: its panel under the class bar, and its loop drawing
        t.wait_for(lambda: (tab := _tab_of(a, t)) is not None and tab.app is not None)
        return t

    a = build_class("127.0.0.1", 0, None, tmp_path / "last.json", sessions="per-tab")
    apps.append(a)
    yield a, _tab
    for t in tabs:
        t.close()
    a.stop()


def _tab_of(a, t):
    for tab in list(a.classroom.tabs.values()):
        if tab.sid == t.sid:
            return tab
    return None


def test_a_follow_press_builds_its_panel_only_once_another_tabs_action_is_drawn(
        klass, monkeypatch) -> None:
    """The second own tab presses Follow while the first tab's action is in flight (held
    open here): its old panel is not cleared and the follower's is not built until that
    action's frame is drawn; then it is built at once."""
    monkeypatch.setattr(foreground, "HOLD_S", 60.0)
    monkeypatch.setattr(foreground, "BUILD_YIELD_S", 60.0)
    from app import classroom

    monkeypatch.setattr(classroom, "BUILD_YIELD_S", 60.0)
    a, tab = klass
    tab(a)  # the presenter
    s1, s2 = tab(a), tab(a)
    c1 = _tab_of(a, s1).controller
    foreground.FOREGROUND.begin(c1)  # s1's click, working
    try:
        s2.click("Follow the presenter")
        time.sleep(1.5)
        assert not s2.find("My own session from here")
        assert s2.find("Follow the presenter")  # its own panel is still there, not cleared
        foreground.FOREGROUND.end(c1)
        _tab_of(a, s1).app.request_redraw()  # its frame
        s2.wait_for(lambda: s2.find("My own session from here"), timeout=30)
    finally:
        foreground.FOREGROUND.end(c1)
        foreground.FOREGROUND.drawn(c1, started=time.perf_counter() + 1)
    assert _tab_of(a, s2).kind == "follow"


def test_a_cell_picture_is_one_message_with_its_own_png(klass, monkeypatch) -> None:
    """The picture a tab draws the map from comes in the node's own message, its PNG ours
    (a palette image, not viser's encoding of a placeholder); without the app's maker
    (``app.image_message``) it takes the public path, the bytes set after the node."""
    import io

    from PIL import Image

    from app.scene import image_node

    def pictures(t) -> list[tuple[str, tuple[int, int], str]]:
        out = []
        with t.lock:
            log = [m for _, m in t.log]
        for m in log:
            if "/base/" not in str(m.get("name", "")):
                continue
            part = m.get("props") if m.get("type") == "ImageMessage" else m.get("updates")
            data = part.get("_data") if isinstance(part, dict) else None
            if isinstance(data, bytes | bytearray):
                im = Image.open(io.BytesIO(bytes(data)))
                out.append((m["type"], im.size, im.mode))
        return out

    a, tab = klass
    p = tab(a)
    got = p.wait_for(lambda: pictures(p))
    assert got[0][0] == "ImageMessage" and got[0][2] == "P" and got[0][1] != (2, 2)
    monkeypatch.setattr(image_node, "one_message", None)
    s1 = tab(a)
    got = s1.wait_for(lambda: len(pictures(s1)) >= 2 and pictures(s1))
    assert got[0][:2] == ("ImageMessage", (2, 2))  # the placeholder, then ours
    assert got[1][2] == "P" and got[1][1] != (2, 2)
