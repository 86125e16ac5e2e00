"""A class server (issue 28): per-tab sessions, following the presenter, handing out a map,
the cap, freeing a session after its tabs left, and saved sessions.  Real viewers on
127.0.0.1 with scripted websocket tabs (``class_client.ClassTab``) that answer what viser's
browser client answers; actions are the tabs' own button presses where a tab has one."""

from __future__ import annotations

import re
import time

import pytest

from app.viewer import build_class

from class_client import ClassTab

NAME = re.compile(r"^\*\*(.+?)(?: \(edited\))?\*\* · .*\n\*\*\w+\*\* · step ", re.M)


@pytest.fixture
def make(tmp_path):
    apps, tabs = [], []

    def _make(**kw):
        kw.setdefault("sessions", "per-tab")
        a = build_class("127.0.0.1", 0, None, tmp_path / "last.json", **kw)
        apps.append(a)
        return a

    def _tab(a, **kw):
        t = ClassTab(a.port, **kw)
        tabs.append(t)
        t.wait_for(lambda: _served(a, t))
        return t

    yield _make, _tab
    for t in tabs:
        t.close()
    for a in apps:
        a.stop()


def _served(a, t):
    """The server's Tab for a scripted tab, once its panel is built."""
    for tab in list(a.classroom.tabs.values()):
        if t.sid is not None and tab.sid == t.sid and tab.app is not None:
            return tab
    return None


def _step_of(t) -> int:
    return t.steps[-1][1] if t.steps else -1


def _press_step(t, n: int = 1, shown_by=None) -> None:
    """Press Step ``n`` times as a user does: each once ``shown_by`` (the tab itself, or a
    follower of it) shows the last one's step.  Pressed back to back, a click that came
    while the one before was still working (the run's first step plans it: over 0.3 s on
    a loaded machine) is refused by design (``Panel.guard``), and the test waited in vain
    (CI of cf4eca0)."""
    shown_by = t if shown_by is None else shown_by
    for _ in range(n):
        t.wait_for(lambda: _step_of(shown_by) >= 0)
        before = _step_of(shown_by)
        t.click("Step")
        t.wait_for(lambda b=before: _step_of(shown_by) > b)


def test_each_tab_after_the_first_has_its_own_map_run_and_undo(make) -> None:
    mk, tab = make
    a = mk()
    p, s1, s2 = tab(a), tab(a), tab(a)
    kinds = [_served(a, t).kind for t in (p, s1, s2)]
    assert kinds == ["presenter", "own", "own"]
    c1, c2 = _served(a, s1).controller, _served(a, s2).controller
    assert len({id(a.controller), id(c1), id(c2)}) == 3
    _press_step(s1, 3)
    assert _step_of(s1) == 3
    assert c1.snapshot().clock == 3
    assert c2.snapshot().clock == 0 and a.controller.snapshot().clock == 0
    # A map edit in one session is not in another, and its Undo is its own.
    c2.toggle_cell(5, 5)
    assert c2.snapshot().undo_label is not None
    assert c1.snapshot().undo_label is None and a.controller.snapshot().undo_label is None
    assert c1.scenario_json() != c2.scenario_json()
    time.sleep(0.5)  # frames in flight arrive
    assert _step_of(p) == 0 and _step_of(s2) == 0


def test_no_tab_ever_receives_another_sessions_state(make) -> None:
    """Each session shows a scenario of its own; in every message any tab received, every
    status line names its own session's scenario (or the first one all start from), and
    every cell picture (the texture a tab draws the map from) carries one of its own
    session's maps, never another's."""
    mk, tab = make
    a = mk()
    p, s1, s2 = tab(a, arrays=True), tab(a, arrays=True), tab(a, arrays=True)
    names = [n for n in a.controller.static_names() if n != "example1"]
    controllers = {"p": a.controller, "s1": _served(a, s1).controller,
                   "s2": _served(a, s2).controller}
    maps = {k: [_obstacles(c.snapshot())] for k, c in controllers.items()}
    # Three maps that differ from each other and from the first one, each with obstacles.
    picks: dict[str, str] = {}
    for key, c in controllers.items():
        for name in names:
            if name in picks.values():
                continue
            c.load_static(name)
            m = _obstacles(c.snapshot())
            mine = m[1].any() and all(not _same(m, o) for v in maps.values() for o in v)
            maps[key].append(m)  # every map this session had, its tab may have shown
            if mine:
                picks[key] = name
                break
        assert key in picks, "no scenario with a map of its own left"
    # Each tab shows its loaded map before its first Step: pressed earlier, the load and
    # the step came in one frame, whose new cell picture already held step 1 and left
    # nothing over it to check (s2 in the CI of a4b2865: "no obstacle drawn over").
    for key, t in (("p", p), ("s1", s1), ("s2", s2)):
        want = _title(a, picks[key])
        t.wait_for(lambda t=t, want=want: want in {
            m.group(1) for m in NAME.finditer(t.status_text)} and _step_of(t) == 0)
    for t in (p, s1, s2):
        _press_step(t, 2)
    seen: dict[str, set[str]] = {}
    time.sleep(0.5)
    for key, t in (("p", p), ("s1", s1), ("s2", s2)):
        t.wait_for(lambda t=t: _step_of(t) == 2)
        with t.lock:
            log = list(t.log)
        got = set()
        for _, msg in log:
            for text in _texts(msg):
                got |= {m.group(1) for m in NAME.finditer(text)}
        seen[key] = got
        assert got, f"{key}: no status line seen"
    first = {"Example 1: normal obstacles"}
    titles = {k: _title(a, v) for k, v in picks.items()}
    for key, got in seen.items():
        assert got <= first | {titles[key]}, (key, got, titles)
        assert titles[key] in got
    for key, t in (("p", p), ("s1", s1), ("s2", s2)):
        with t.lock:
            bases = _bases([m for _, m in t.log])
        assert bases, f"{key}: no cell picture seen"
        for i, img in enumerate(bases):
            # One of this session's maps (the picks differ from every map any session had,
            # so another session's pick never passes for one of these).
            other = [k for k, v in maps.items() if k != key and _shows(img, v[-1])]
            assert any(_shows(img, m) for m in maps[key]), \
                f"{key}: cell picture {i} of {len(bases)} is not of its session's maps " \
                f"(it shows the map of {other or 'no session'})"
        assert _shows(bases[-1], maps[key][-1]), f"{key}: its last picture is not its map"
        # The cells drawn over the picture (point clouds, a cloud per state): every
        # obstacle cloud's cells are obstacles of one of the session's maps.
        clouds = _obstacle_clouds([m for _, m in t.log])
        assert clouds, f"{key}: no obstacle drawn over the picture"
        for i, pts in enumerate(clouds):
            assert any(_on_obstacles(pts, m) for m in maps[key]), \
                f"{key}: obstacle cloud {i} of {len(clouds)} is not on its session's maps"


def _obstacles(snap):
    """(side, the obstacles as a bool grid [y, x]) of a snapshot's map."""
    import numpy as np

    side = int(snap.side)
    grid = np.zeros((side, side), bool)
    xy = np.asarray(snap.cells, int)
    grid[xy[:, 1], xy[:, 0]] = np.asarray(snap.blocked, bool)
    return side, grid


def _same(m, o) -> bool:
    return m[0] == o[0] and bool((m[1] == o[1]).all())


def _bases(messages: list[dict]) -> list:
    """Every cell picture (a ``/cells/base/`` image) the messages carry, as palette
    indices (H, W), whether sent with its node or as an update of it."""
    import io

    import numpy as np
    from PIL import Image

    out = []
    for m in messages:
        if "/base/" not in str(m.get("name", "")):
            continue
        part = m.get("props") if m.get("type") == "ImageMessage" else m.get("updates")
        data = part.get("_data") if isinstance(part, dict) else None
        if isinstance(data, bytes | bytearray) and len(data) > 8:
            im = Image.open(io.BytesIO(bytes(data)))
            if im.size == (2, 2):
                continue  # the placeholder the node is made with, before its picture
            assert im.mode == "P", im.mode  # a palette PNG: its pixels are cell states
            out.append(np.asarray(im))
    return out


def _obstacle_clouds(messages: list[dict]) -> list:
    """The points (n, 2) of every obstacle cloud drawn over the cell picture (``/cells/over/``
    of an obstacle state), as sent with the node or in an update of it; parked ones left
    out."""
    import numpy as np

    from app.scene.palette import DETECTED, FRONTIER_TRUTH, TRUTH

    out = []
    for m in messages:
        name = str(m.get("name", ""))
        if not name.startswith("/cells/over/"):
            continue
        if int(name.rsplit("/", 1)[1].split("_")[0]) not in (TRUTH, FRONTIER_TRUTH, DETECTED):
            continue
        part = m.get("props") if m.get("type") == "PointCloudMessage" else m.get("updates")
        pts = part.get("points") if isinstance(part, dict) else None
        if isinstance(pts, np.ndarray):
            pts = pts.astype(np.float64).reshape(-1, 3)[:, :2]
            pts = pts[np.abs(pts).max(axis=1) < 1e3]
            if len(pts):
                out.append(pts)
    return out


def _on_obstacles(pts, m) -> bool:
    """Whether every point stands on an obstacle of map ``m`` (at its cells' centres)."""
    import numpy as np

    from app.scene.geometry import WORLD

    side, grid = m
    xy = pts / (WORLD / side)
    cell = np.floor(xy).astype(int)
    if (cell < 0).any() or (cell >= side).any() or np.abs(xy - cell - 0.5).max() > 0.01:
        return False
    return bool(grid[cell[:, 1], cell[:, 0]].all())


def _shows(img, m) -> bool:
    """Whether a cell picture is of map ``m``: its side, and obstacles (ground truth, or
    detected) exactly where the map has them, read at each cell's centre."""
    from app.scene.palette import DETECTED, FRONTIER_TRUTH, TRUTH

    side, grid = m
    h = img.shape[0]
    if img.shape[0] != img.shape[1] or h % side:
        return False
    f = h // side
    centre = img[f // 2::f, f // 2::f][:side, :side]
    shown = (centre == TRUTH) | (centre == FRONTIER_TRUTH) | (centre == DETECTED)
    return bool((shown == grid).all())


def _title(a, name: str) -> str:
    import json

    from app.session.files import STATIC_DIR

    return json.loads((STATIC_DIR / f"{name}.json").read_text()).get("name", name)


def _texts(msg: dict) -> list[str]:
    out = []
    for part in (msg.get("props", {}), msg.get("updates", {})):
        for k in ("markdown", "_markdown", "content"):
            v = part.get(k) if isinstance(part, dict) else None
            if isinstance(v, str):
                out.append(v)
    return out


def test_a_follower_mirrors_the_presenter_refuses_clicks_and_can_take_its_own(make) -> None:
    mk, tab = make
    a = mk(sessions="follow")
    p, f = tab(a), tab(a)
    assert _served(a, f).kind == "follow"
    a.controller.toggle_cell(6, 6)
    _press_step(p, 2, shown_by=f)
    assert _step_of(f) == 2  # the follower shows the presenter's step
    f.click("Step")  # refused: read-only
    follower_app = _served(a, f).app  # held: a tab's app is None again once detached
    f.wait_for(lambda: follower_app.panel.refused_clicks >= 1)
    time.sleep(0.5)
    assert a.controller.snapshot().clock == 2
    presenter_map = a.controller.scenario_json()
    f.click("My own session from here")
    own = f.wait_for(lambda: (t if (t := _served(a, f)) is not None and t.kind == "own"
                              else None))
    assert own.controller is not a.controller
    assert own.controller.scenario_json() == presenter_map  # the presenter's map ...
    assert own.controller.snapshot().clock == 2  # ... at the presenter's step
    f.wait_for(lambda: f.find("Follow the presenter"))
    f.click("Step")  # its Step moves its own run only
    f.wait_for(lambda: own.controller.snapshot().clock == 3)
    assert a.controller.snapshot().clock == 2


_FIELD = {"3D view": "mode3d", "Show curve": "show_curve", "Zoom": "zoom",
          "Presentation mode": "presentation"}


def test_a_follower_mirrors_the_presenters_view_tab_live(make) -> None:
    """The presenter's View-tab switches (2D/3D, curve, zoom, presentation mode) show in
    every follower's view and its own controls, in a follower that was there and in one that
    comes later; the follower's own switches stay refused."""
    mk, tab = make
    a = mk(sessions="follow")
    p, f = tab(a), tab(a)
    fv = _served(a, f).app.view
    assert _served(a, f).kind == "follow" and not fv.mode_3d and fv.show_curve
    room, panel = a.classroom, _served(a, p).app.panel
    for label, value in (("3D view", True), ("Show curve", False), ("Zoom", "4×"),
                         ("Presentation mode", True)):
        p.set_value(label, value)  # one at a time, as a user does (the panel's guard)
        p.wait_for(lambda label=label, value=value: panel.busy is None and (
            room.presenter_view._asdict()[_FIELD[label]] == value))
    f.wait_for(lambda: fv.mode_3d and not fv.show_curve and fv.presentation
               and fv.camera_follow.zoom == 4)
    # ... and the follower's own panel shows the switches as the presenter set them.
    f.wait_for(lambda: f.value("3D view") is True and f.value("Show curve") is False
               and f.value("Zoom") == "4×" and f.value("Presentation mode") is True)
    late = tab(a)
    lv = _served(a, late).app.view
    late.wait_for(lambda: lv.mode_3d and not lv.show_curve and lv.presentation)
    p.set_value("3D view", False)
    f.wait_for(lambda: not fv.mode_3d and not lv.mode_3d)
    # A follower's own switch is refused and changes nothing, there or at the presenter.
    refused = _served(a, f).app.panel.refused_clicks
    f.set_value("Show curve", True)
    f.wait_for(lambda: _served(a, f).app.panel.refused_clicks > refused)
    time.sleep(0.3)
    assert not fv.show_curve and not _served(a, p).app.view.show_curve


def test_the_presenter_hands_out_its_map_to_every_own_session(make) -> None:
    mk, tab = make
    a = mk()
    p, s1, s2 = tab(a), tab(a), tab(a)
    a.controller.toggle_cell(4, 2)
    a.controller.toggle_cell(2, 4)
    want = a.controller.scenario_json()
    assert _served(a, s1).controller.scenario_json() != want
    p.click("Hand out this map")
    for t in (s1, s2):
        t.wait_for(lambda t=t: _served(a, t).controller.scenario_json() == want)


def test_the_tab_over_the_cap_is_told_the_class_is_full(make) -> None:
    mk, tab = make
    a = mk(max_sessions=2)
    p = tab(a)
    tab(a), tab(a)  # two students
    late = ClassTab(a.port)
    try:
        late.wait_for(lambda: any("class server is full" in x for x in late.texts()))
        assert a.classroom.refused_full == 1 and a.classroom.students() == 2
        assert not [t for t in a.classroom.tabs.values() if t.sid == late.sid]
    finally:
        late.close()
    again = tab(a, sid=p.sid)  # still serving: the presenter's (reloaded) tab is never refused
    assert _served(a, again).kind == "presenter"


def test_a_session_is_freed_after_its_tab_left_and_comes_back_from_its_autosave(make) -> None:
    mk, tab = make
    a = mk(grace_s=1.0)
    tab(a)
    s = tab(a)
    served = _served(a, s)
    served.controller.toggle_cell(3, 6)
    edited = served.controller.scenario_json()
    # Back within the grace: the same live session.
    s.close()
    s.wait_for(lambda: not _served(a, s))
    back = tab(a, sid=s.sid)
    assert _served(a, back).controller is served.controller
    back.close()
    sid = s.sid
    t0 = time.monotonic()
    back.wait_for(lambda: sid not in a.classroom.sessions, timeout=60)
    assert time.monotonic() - t0 < 60  # freed within the minute the issue allows
    assert a.classroom.freed == 1
    # Later: from its autosave (its own folder), with the edit.
    again = tab(a, sid=sid)
    c = _served(a, again).controller
    assert c is not served.controller and c.scenario_json() == edited


def test_saved_sessions_are_capped_oldest_first(make, tmp_path) -> None:
    import os

    mk, _ = make
    a = mk()
    room = a.classroom
    room.max_saved = 2
    root = room.sessions_dir
    for i in range(4):
        d = root / f"saved-session-{i:02d}-abcdef"
        d.mkdir(parents=True)
        (d / "last.json").write_text("{}" * (10 + i))
        os.utime(d / "last.json", (1000 + i, 1000 + i))
    dropped = room.trim_saved()
    assert sorted(d.name for d in dropped) == ["saved-session-00-abcdef",
                                               "saved-session-01-abcdef"]
    room.max_saved, room.max_saved_bytes = 100, 30
    assert [d.name for d in room.trim_saved()] == ["saved-session-02-abcdef"]


def test_with_tokens_the_presenters_token_presents_whoever_comes_first(make) -> None:
    mk, tab = make
    a = mk(token="students-token-1")
    s = tab(a, token="students-token-1")
    p = tab(a, token=a.tokens.presenter)
    assert _served(a, s).kind == "own" and _served(a, p).kind == "presenter"
    assert _served(a, p).controller is a.controller
    # the students' tab never got the presenter's token
    with s.lock:
        assert not any(a.tokens.presenter in repr(m) for _, m in s.log)


def test_new_panels_are_built_one_at_a_time(make, monkeypatch) -> None:
    """Tabs pressing Follow at once get their new panels one after another
    (``Classroom.build_lock``): built together, a class's panels shared the interpreter with
    the clicks of the tabs already working, and those waited behind them (issue 28)."""
    import threading

    import app.classroom as classroom

    mk, tab = make
    a = mk()
    _presenter, s1, s2, s3 = tab(a), tab(a), tab(a), tab(a)
    inside, most, lock = [0], [0], threading.Lock()
    build = classroom.build_tab

    def counted(*args, **kw):
        with lock:
            inside[0] += 1
            most[0] = max(most[0], inside[0])
        try:
            time.sleep(0.3)  # long enough for the others' presses to arrive meanwhile
            return build(*args, **kw)
        finally:
            with lock:
                inside[0] -= 1

    monkeypatch.setattr(classroom, "build_tab", counted)
    for t in (s1, s2, s3):
        t.click("Follow the presenter")
    for t in (s1, s2, s3):
        t.wait_for(lambda t=t: (x := _served(a, t)) is not None and x.kind == "follow",
                   timeout=120)
    assert most[0] == 1, f"{most[0]} panels were built at once"
