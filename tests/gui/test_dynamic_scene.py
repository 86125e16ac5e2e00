"""Issue 12 on the scene and the Edit tab: the spans blocked at the cursor's step and the
movers are drawn where the snapshot says, and the click modes add the scenario's entries,
with one message naming the action for a bad click.  The whole viewer on 127.0.0.1 (the
``app`` fixture), driven as its callbacks drive it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from app.gui.edit_tab import CLICK_MOVER, CLICK_OBSTACLE_NOW, CLICK_VANISH_NOW
from app.scene.geometry import WORLD


def drawn_cells(app, handle) -> set[tuple[int, int]]:
    """The cells a point cloud's points sit on (points under the grid are the hidden one)."""
    pts = np.asarray(handle.points, float)
    pts = pts[pts[:, 2] > -1]
    cell = WORLD / app.view.side
    return {(int(x // cell), int(y // cell)) for x, y, _ in pts}


def cell_xy(snap, v: int) -> tuple[int, int]:
    x, y = snap.cells[v]
    return int(x), int(y)


def click_at(app, x: float, y: float):
    """A click straight down onto the point (x, y) of the grid, in cells."""
    cell = WORLD / app.view.side
    return SimpleNamespace(ray_origin=((x + 0.5) * cell, (y + 0.5) * cell, 20.0),
                           ray_direction=(0.0, 0.0, -1.0), client=None)


def test_spans_and_movers_are_drawn_at_the_cursors_step(app) -> None:
    c = app.controller
    c.load_static("door")
    c.run_to_end()
    c.scrub(30)
    app.refresh()
    dyn = app.view.dynamic
    assert drawn_cells(app, dyn.spans) == {(4, 4), (5, 4)}
    c.scrub(50)
    app.refresh()
    assert drawn_cells(app, dyn.spans) == set()
    assert dyn.movers is None  # the door has no movers

    c.load_static("crossing_movers")
    c.run_to_end()
    for t in (3, 40, 217):
        c.scrub(t)
        app.refresh()
        s = c.snapshot()
        assert drawn_cells(app, dyn.movers) == {cell_xy(s, v) for v in s.movers}
        trail = {cell_xy(s, v) for v in s.mover_trail.ravel()} - drawn_cells(app, dyn.movers)
        assert drawn_cells(app, dyn.trail) == trail
    c.load_static("example1")  # a static map: the nodes go
    app.refresh()
    assert dyn.movers is None and dyn.spans is None


def test_click_modes_add_the_entries_and_name_the_action_when_bad(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("door")
    c.step(12)
    app.refresh()
    panel.click_mode.value = CLICK_OBSTACLE_NOW
    panel.guard("Click", lambda: panel.edit.click(click_at(app, 10, 2)), None)
    assert panel.errors == []
    assert {"cells": [[10, 2]], "appear": 12} in c.maps.dynamic
    assert "(10, 2) is blocked from step 12 on" in panel.notices[-1]
    # Off the grid: one message, naming the action, and nothing changed.
    before = c.maps.dynamic
    panel.guard("Click", lambda: panel.edit.click(click_at(app, 40, 2)), None)
    assert len(panel.errors) == 1
    assert panel.errors[0].startswith("Click: obstacle from now: cell (40, 2) is outside")
    assert c.maps.dynamic == before

    panel.click_mode.value = CLICK_VANISH_NOW
    panel.guard("Click", lambda: panel.edit.click(click_at(app, 5, 4)), None)
    assert {"cells": [[5, 4]], "appear": 0, "vanish": 12} in c.maps.dynamic
    panel.guard("Click", lambda: panel.edit.click(click_at(app, -3, 0)), None)
    assert panel.errors[-1].startswith("Click: vanish from now: cell (-3, 0) is outside")

    panel.click_mode.value = CLICK_MOVER
    panel.edit.show_mover_controls()
    assert panel.edit.btn_mover_done.visible
    for x in (8, 9, 10):
        panel.guard("Click", lambda x=x: panel.edit.click(click_at(app, x, 7)), None)
    panel.guard("Click", lambda: panel.edit.click(click_at(app, 99, 7)), None)
    assert panel.errors[-1].startswith("Click: mover: cell (99, 7) is outside")
    assert "3 cells" in panel.edit.mover_md.content
    panel.guard("Mover", lambda: panel.edit.mover_done(None), None)
    assert c.maps.dynamic[-1] == {"mover": [[8, 7], [9, 7], [10, 7]], "start": 12,
                                  "loop": False}
    assert panel.edit.mover_cells == []
    app.refresh()
    assert drawn_cells(app, app.view.dynamic.movers) == {(8, 7)}
