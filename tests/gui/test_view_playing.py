"""While playing at teaching speeds (<= 100 steps/s), every frame the view draws shows the
state at its step: the cell image (V, O, the frontier), the detections, p and R; the panel's
step counter trails by at most half a second (issue 9, item 2).

Driven like the viewer's loop (tick, snapshot, draw), in simulated time: the view's and the
panel's throttles read a clock that advances one frame per frame."""

from __future__ import annotations

import io
import re
import time

import numpy as np
import pytest
from PIL import Image

from app.scene.markers import point_of, shown
from app.scene.palette import DETECTED, FRONTIER, FRONTIER_TRUTH, HEAT, VISIT0


def _decoded_states(png: bytes, side: int) -> np.ndarray:
    """The palette index at each cell's centre of a cell base texture, as an (side, side)
    array indexed [x, y]."""
    img = np.asarray(Image.open(io.BytesIO(png)))
    assert img.ndim == 2, "the cell image is an indexed PNG"
    f = img.shape[0] // side
    assert img.shape == (side * f, side * f)
    centre = img[f // 2::f, f // 2::f]  # [y, x]
    return centre.T


def shown_states(view, snap, base=None) -> np.ndarray:
    """Per waypoint, the cell state a tab draws from what the scene holds: the shown base
    texture (or ``base``), with each overlay cloud's points over it."""
    layer = view.cell_layer
    cells = np.asarray(snap.cells)
    side = int(snap.side)
    b = base or layer.shown
    got = _decoded_states(b.node._data, side)[cells[:, 0], cells[:, 1]].astype(np.int64)
    order = view._order
    for (state, _), node in layer._clouds.items():
        pts = np.asarray(node.points, float)
        pts = pts[np.abs(pts).max(axis=1) < 1e3]  # not parked far away
        xy = np.floor(pts[:, :2] / view._cell).astype(int)
        got[order[xy[:, 1], xy[:, 0]]] = state
    return got


def _check_frame(app, snap, marks: bool = True) -> None:
    """The frame drawn for ``snap`` shows its step: the cells, the agent; with ``marks``
    (at teaching speed) O's points, p and R too."""
    view = app.view
    cells = np.asarray(snap.cells)
    layer = view.cell_layer
    bases = [layer.shown] + ([layer.pending] if layer.pending is not None else [])
    for base in bases:  # whichever base a tab draws, the overlay makes it this step's
        got = shown_states(view, snap, base)
        visited = np.asarray(snap.visit_count) > 0
        is_visit = (got >= VISIT0) & (got < VISIT0 + HEAT)  # the visit shades, no other
        np.testing.assert_array_equal(is_visit, visited, err_msg=f"V at step {snap.t}")
        heat = VISIT0 - 1 + np.minimum(np.asarray(snap.visit_count)[visited], HEAT)
        np.testing.assert_array_equal(got[visited], heat, err_msg=f"heat at step {snap.t}")
        detected = np.asarray(snap.detected, bool)
        np.testing.assert_array_equal(got == DETECTED, detected,
                                      err_msg=f"O at step {snap.t}")
        frontier = np.zeros(len(cells), bool)
        frontier[np.asarray(snap.frontier, np.int64)] = True
        np.testing.assert_array_equal(np.isin(got, (FRONTIER, FRONTIER_TRUTH)), frontier,
                                      err_msg=f"frontier at step {snap.t}")
    # The agent's marker stands on the agent's cell.
    np.testing.assert_allclose(point_of(view.agent)[:2], view.centre(snap.current), atol=1e-5,
                               err_msg=f"agent at step {snap.t}")
    if not marks:
        return
    # O is also drawn as points over the image: every detection of this step is there.
    assert view.det.count == int(detected.sum()), f"detections at step {snap.t}"
    # p: the target walked to, or between targets the next one, min(A(V,G) - O).
    p = snap.target if snap.target is not None else (
        int(snap.frontier[0]) if len(snap.frontier) else None)
    if p is not None and getattr(snap.mode, "value", snap.mode) != "finished":
        assert shown(view.target), f"p hidden at step {snap.t}"
        np.testing.assert_allclose(point_of(view.target)[:2], view.centre(p), atol=1e-5,
                                   err_msg=f"p at step {snap.t}")
    # R: a detour (more than one step) is drawn, from where it began to p, through c.
    if len(snap.route) > 2 and snap.target is not None:
        assert shown(view.route), f"R hidden at step {snap.t} ({len(snap.route)} cells)"
        end = np.asarray(view.route.points)[-1, 1, :2]
        np.testing.assert_allclose(end, view.centre(snap.target), atol=1e-5,
                                   err_msg=f"R's end at step {snap.t}")
        assert snap.current in view.markers.route_cells


@pytest.mark.parametrize("iteration, speed, frames", [
    (5, 5.0, 60 * 12), (5, 100.0, 60 * 6),
    (8, 5.0, 20 * 12),  # a cell image over the fast-play budget's 8 KB from the start
])
def test_every_frame_shows_its_step_while_playing(app, iteration, speed, frames) -> None:
    c, view, panel = app.controller, app.view, app.panel
    c.load_static("sparse_300")
    if iteration != 5:
        c.set_iteration(iteration)
        c.set_random(0.25, 0.6, 7)
    app.refresh()
    side = int(c.snapshot().side)
    assert view.last_png is not None and side == 2 ** iteration
    assert iteration != 8 or len(view.last_png) > 8192
    sim = [time.perf_counter()]  # on from the clock the view has read so far
    view.clock = panel.clock = lambda: sim[0]
    c.set_speed(speed)
    c.play()
    dt = 1.0 / view.frame_rate(speed)
    history: list[tuple[float, int]] = []  # (time, step) of every frame
    routes = detections = 0
    for _ in range(frames):
        sim[0] += dt
        c.tick(dt)
        snap = c.snapshot()
        drawn = app.frames
        app.refresh(snap)
        assert app.frames == drawn + 1, f"step {snap.t} was not drawn"  # no frame dropped
        assert getattr(snap.mode, "value", snap.mode) == "running"
        _check_frame(app, snap)
        routes += len(snap.route) > 2
        history.append((sim[0], int(snap.clock)))
        # The panel's step counter: at most half a second behind.
        shown = int(re.search(r"step ([\d,]+) /", panel.status.content).group(1)
                    .replace(",", ""))
        due = max(s for t, s in history if t <= sim[0] - 0.5 + 1e-9) if \
            history[0][0] <= sim[0] - 0.5 + 1e-9 else 0
        assert shown >= due, f"panel shows step {shown} at {sim[0] - history[0][0]:.2f} s, " \
                             f"half a second ago it was {due}"
        detections = int(np.asarray(snap.detected).sum())
    # The run was long enough to see the things checked above change.
    assert history[-1][1] >= speed * frames * dt * 0.95
    assert routes > 0 and detections > 5


def test_fast_play_on_a_big_grid_sends_few_bases(app) -> None:
    """Above teaching speed a big grid's cell base is re-sent only when the overlay has
    grown past REBAKE cells, not every frame, and every frame still shows its step."""
    from app.scene.cells import REBAKE

    c, view, panel = app.controller, app.view, app.panel
    c.set_iteration(8)
    c.set_random(0.25, 0.6, 7)
    app.refresh()
    sim = [time.perf_counter()]  # on from the clock the view has read so far
    view.clock = panel.clock = lambda: sim[0]
    c.set_speed(1000)
    c.play()
    dt = 1.0 / view.frame_rate(1000)
    before = view.image_refreshes
    for i in range(300):
        sim[0] += dt
        c.tick(dt)
        snap = c.snapshot()
        app.refresh(snap)
        assert view.cell_layer.overlay_cells <= REBAKE + 1000 * dt * 8
        if i % 50 == 0:
            _check_frame(app, snap, marks=False)
    assert 0 < view.image_refreshes - before < 60


def test_iteration_10_at_teaching_speed_draws_every_frame_at_the_full_rate(app) -> None:
    """Iteration 10 at 100 steps/s: each frame shows the state of its step, and none is
    dropped to save bytes (the old texture build drew it at 10 frames a second, and sent
    a 200 KB image a frame): the loop's rate stays at the big-grid rate, each refresh
    draws, and what a frame sends is the overlay's change, not the whole grid."""
    c, view, panel = app.controller, app.view, app.panel
    c.set_iteration(10)
    c.set_random(0.25, 0.6, 3)
    app.refresh()
    sim = [time.perf_counter()]  # on from the clock the view has read so far
    view.clock = panel.clock = lambda: sim[0]
    c.set_speed(100)
    c.play()
    sent = []
    for _ in range(40):
        dt = 1.0 / view.frame_rate()
        sim[0] += dt
        c.tick(dt)
        snap = c.snapshot()
        bytes0, drawn = view.traffic.total, app.frames
        app.refresh(snap)
        assert app.frames == drawn + 1, f"step {snap.t} was not drawn"
        sent.append(view.traffic.total - bytes0)
        _check_frame(app, snap)
    assert snap.t >= 40 * 100 / 30 * 0.9  # the run went on at its speed
    assert view.frame_rate() >= 20.0
    assert np.median(sent) < 50_000, sent  # not a 1024 x 1024 image a frame


def test_3d_blocks_follow_o_at_teaching_speed_and_only_o(app) -> None:
    """In 3D the blocks show O (the flat detections are hidden): at 5 steps/s their colours
    follow each detection, and they are re-sent only when O changes, not with every image."""
    from app.scene.palette import BLOCK_DETECTED_RGB

    c, view, panel = app.controller, app.view, app.panel
    c.set_iteration(7)
    c.set_random(0.25, 0.6, 7)
    view.set_3d(True)
    app.refresh()
    sim = [time.perf_counter()]
    view.clock = panel.clock = lambda: sim[0]
    c.set_speed(5)
    c.play()
    dt = 1.0 / view.frame_rate()
    sends = changes = 0
    last_det = int(np.asarray(c.snapshot().detected).sum())
    for _ in range(60 * 10):
        before = view.traffic.bytes.get("blocks", 0)
        sim[0] += dt
        c.tick(dt)
        snap = c.snapshot()
        app.refresh(snap)
        det = int(np.asarray(snap.detected).sum())
        cols = np.asarray(view.blocks.batched_colors)
        assert int((cols == np.array(BLOCK_DETECTED_RGB)).all(axis=1).sum()) == det, snap.t
        sends += view.traffic.bytes.get("blocks", 0) > before
        changes += det != last_det
        last_det = det
    assert snap.t >= 45 and changes >= 3
    assert sends == changes, (sends, changes, snap.t)


@pytest.mark.parametrize("iteration", [6, 8, 10])
def test_marks_are_at_least_12_px_on_big_grids(app, iteration) -> None:
    """Issue 22 §5: from 64 x 64 on, the agent, the target and the start are at least
    12 px on an 800 px tall canvas under the 2D camera (a point of point_size s is 2 s
    wide; p's square spans its segments)."""
    import math

    from app.scene.geometry import camera_pose_for

    c, view = app.controller, app.view
    c.set_iteration(iteration)
    c.set_random(0.2, 0.0, 3)
    c.step(3)
    app.refresh()
    pose = camera_pose_for(False)
    px_per_unit = 800 / (2 * pose["position"][2] * math.tan(pose["fov"] / 2))
    assert 2 * view.agent.point_size * px_per_unit >= 12
    assert 2 * view.markers.start.point_size * px_per_unit >= 12
    sq = np.asarray(view.target.points).reshape(-1, 3)
    assert (sq[:, 0].max() - sq[:, 0].min()) * px_per_unit >= 12


def test_the_frame_after_play_says_running(app) -> None:
    """Play's first frame brings the status line ("running"), even when the text was
    synced a moment before (issue 28: held to the 2 Hz text throttle, a class's Play showed
    in its status half a second late); while playing, the text then waits its turn."""
    c, panel = app.controller, app.panel
    sim = [time.perf_counter()]
    panel.clock = lambda: sim[0]
    app.refresh()  # the text is synced now ("ready")
    assert "running" not in panel.status.content
    c.set_speed(20)
    c.play()
    sim[0] += 0.01  # one frame later: far under 1 / TEXT_HZ
    app.refresh(c.snapshot())
    assert "**running**" in panel.status.content
    sim[0] += 0.01
    c.tick(0.5)  # ten steps on
    app.refresh(c.snapshot())
    assert "step 0 /" in panel.status.content or "step 1 /" in panel.status.content, \
        "while playing, the text keeps to its throttle"


def test_the_panel_shows_the_metrics_of_its_step_after_a_pause_and_at_the_end(app) -> None:
    """The snapshot's metrics and coverage series are computed when the panel reads them
    (issue 28), a few times a second while playing: after a pause and at the end of a run
    the panel's table, its key numbers and the coverage plot are those of the step shown,
    equal to a twin session stepped there and read at once."""
    from app.session import Controller

    c, panel = app.controller, app.panel
    sim = [time.perf_counter()]
    app.view.clock = panel.clock = lambda: sim[0]
    c.set_speed(40)
    c.play()

    def play(seconds: float) -> None:
        for _ in range(int(seconds * 60)):
            sim[0] += 1 / 60
            c.tick(1 / 60)
            app.refresh(c.snapshot())

    def shown() -> dict:
        table = panel.run.metrics_md.content
        key = panel.now.html.content
        return {"moves": re.search(r"\| moves \| ([\d,]+) \|", table).group(1),
                "coverage": re.search(r"\| coverage of reachable \| ([\d.]+) %", table)
                .group(1),
                "key moves": re.search(r"<span>moves</span><b>([\d,]+)</b>", key).group(1)}

    def twin_at(t: int | None) -> tuple[dict, list]:
        twin = Controller(autosave=False)
        try:
            twin.step(t) if t else twin.run_to_end()
            s = twin.snapshot()
            return dict(s.metrics), list(s.coverage_series)
        finally:
            twin.close()

    play(1.0)
    c.pause()
    app.refresh(c.snapshot())
    t = int(c.snapshot().t)
    assert 0 < t < int(c.snapshot().total) or not c.snapshot().finished
    m, _ = twin_at(t)
    assert shown() == {"moves": f"{m['moves']:,}", "coverage": f"{m['coverage']:.1f}",
                       "key moves": f"{m['moves']:,}"}, f"after the pause at step {t}"
    c.play()
    play(30.0)
    snap = c.snapshot()
    assert getattr(snap.mode, "value", snap.mode) == "finished", "the run did not end"
    app.refresh(snap)
    m, series = twin_at(None)
    assert shown() == {"moves": f"{m['moves']:,}", "coverage": f"{m['coverage']:.1f}",
                       "key moves": f"{m['moves']:,}"}, "at the end of the run"
    xs, ys = panel.run.uplot.data
    assert panel.run.uplot.visible
    np.testing.assert_allclose(xs, [p[0] for p in series])
    np.testing.assert_allclose(ys, [p[1] for p in series])


def test_an_iteration_change_resizes_the_marks_without_making_them_again(app, tmp_path) -> None:
    """A new grid keeps the agent's, the start's, p's and R's nodes, and run B's agent and
    start (made anew they were a fifth of an iteration change's frame in every tab of a
    class, issue 28), sized and placed as nodes made for that grid are."""
    from app.viewer import build_app

    c, view = app.controller, app.view
    app.refresh()

    def marks(v):
        mk, b = v.markers, v.compare
        return (mk.agent.disc, mk.agent.ring, mk.start, mk.target, mk.route, b.agent.disc,
                b.agent.ring, b.start)

    nodes = marks(view)
    fresh = build_app("127.0.0.1", 0, None, tmp_path / "fresh.json", start_loop=False)
    try:
        fresh.refresh()
        for k in (5, 4, 6):
            c.set_iteration(k)
            c.step(9)
            app.refresh()
            assert marks(view) == nodes
            assert not any(n._impl.removed for n in nodes)
            fm = fresh.view.markers
            for n in marks(fresh.view):
                n.remove()  # so the reference's marks are made anew for its new grid
            fresh.controller.set_iteration(k)
            fresh.controller.step(9)
            fresh.refresh()
            assert fm.agent.disc is not nodes[0]
            for got, want in zip(nodes, marks(fresh.view)):
                assert got.name == want.name
                for prop in ("point_size", "points", "colors", "thickness", "visible",
                             "point_shape", "position"):
                    if not hasattr(want, prop):
                        continue
                    g, w = getattr(got, prop), getattr(want, prop)
                    if isinstance(w, str):
                        assert g == w, f"{want.name}.{prop} at {k}"
                    elif prop == "points" and np.abs(np.asarray(w, float)).min() >= 1e3:
                        # parked out of sight (FAR), where a ring sits a hair under its disc
                        assert np.abs(np.asarray(g, float)).min() >= 1e3, want.name
                    else:
                        np.testing.assert_allclose(np.asarray(g, float), np.asarray(w, float),
                                                   err_msg=f"{want.name}.{prop} at {k}")
            _check_frame(app, c.snapshot())
    finally:
        fresh.stop()
