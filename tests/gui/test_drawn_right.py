"""Issue 22 §3, "nothing is drawn wrong", on the scene: what the nodes and the cell texture
show for the door scenario and the start marker on a changing map.  The whole viewer on
127.0.0.1 (the ``app`` fixture), driven as its callbacks drive it."""

from __future__ import annotations

import json

import numpy as np

from app.scene.geometry import WORLD
from app.scene.markers import point_of
from app.scene.palette import DETECTED, OPENED, SPAN, VISIT0
from tests.helpers import run_cli


def _cells_of(app, handle) -> set[tuple[int, int]]:
    pts = np.asarray(handle.points, float)
    pts = pts[pts[:, 2] > -1]  # a point under the grid is an empty node's placeholder
    cell = WORLD / app.view.side
    return {(int(x // cell), int(y // cell)) for x, y, _ in pts}


def _layer_cells(app, layer) -> set[tuple[int, int]]:
    """The cells an append-only layer's visible nodes cover."""
    handles = [h for h, _, _ in layer.done + layer.small] + list(layer.slots)
    out: set[tuple[int, int]] = set()
    for h in handles:
        if h.visible:
            out |= _cells_of(app, h)
    return out


def _index(snap, xy) -> int:
    return int(np.flatnonzero((snap.cells[:, 0] == xy[0]) & (snap.cells[:, 1] == xy[1]))[0])


DOOR = ((4, 4), (5, 4))


def test_door_cells_the_agent_walked_through_are_drawn_visited(app) -> None:
    """After the door opens and is retried, its cells leave O: the texture shows them
    visited, no detection square is drawn on them, and O's count is the CLI's (the wall)."""
    c = app.controller
    c.load_static("door")
    c.run_to_end()
    app.refresh()
    s = c.snapshot()
    states = app.view.cell_states(s)
    for xy in DOOR:
        v = _index(s, xy)
        assert s.visit_count[v] > 0
        assert not s.detected[v]
        assert states[v] >= VISIT0 and states[v] != DETECTED
    det_cells = {tuple(int(u) for u in s.cells[v]) for v in np.flatnonzero(s.detected)}
    assert not det_cells & set(DOOR)
    assert _layer_cells(app, app.view.det) == det_cells  # O's dark squares: the wall only
    cli = json.loads(run_cli("run", "static_scenarios/door.json", "--json").stdout)
    assert s.metrics.detected == cli["metrics"]["detected"] == 14  # the wall's 14 cells


def test_a_detected_cell_that_opened_is_drawn_detected_open_now(app) -> None:
    """Between the door's opening (t = 40) and its retry, its cells are still in O but open:
    they get their own style, in the texture and as the white squares over O's."""
    c = app.controller
    c.load_static("door")
    c.run_to_end()
    c.scrub(35)  # sensed shut, still shut: plain O
    app.refresh()
    s = c.snapshot()
    assert all(s.detected[_index(s, xy)] for xy in DOOR)
    # the door shut now is drawn as the span that shuts it (ground truth shown)
    assert all(app.view.cell_states(s)[_index(s, xy)] == SPAN for xy in DOOR)
    assert app.view.dynamic.opened is None or _cells_of(app, app.view.dynamic.opened) == set()
    c.scrub(60)  # open since 40, not retried yet
    app.refresh()
    s = c.snapshot()
    assert all(s.detected[_index(s, xy)] for xy in DOOR)
    assert all(app.view.cell_states(s)[_index(s, xy)] == OPENED for xy in DOOR)
    assert _cells_of(app, app.view.dynamic.opened) == set(DOOR)
    # the wall is still plain O
    assert app.view.cell_states(s)[_index(s, (3, 4))] == DETECTED
    c.scrub(c.snapshot().total)
    app.refresh()
    assert _cells_of(app, app.view.dynamic.opened) == set()


def test_start_marker_sits_in_cell_zero_on_changing_maps(app) -> None:
    c = app.controller
    for name in ("door", "crossing_movers", "example1"):
        c.load_static(name)
        c.step(5)
        app.refresh()
        s = c.snapshot()
        x, y = (int(u) for u in s.cells[s.start])
        cell = WORLD / app.view.side
        pos = point_of(app.view.markers.start)
        assert np.allclose(pos[:2], ((x + 0.5) * cell, (y + 0.5) * cell)), (name, pos)


def _look_at_project(pose: dict, pts: np.ndarray, aspect: float = 1.6) -> np.ndarray:
    """(k, 2) screen points (0..1, y down) of world points, as the 3D camera sees them."""
    pos, at, up = (np.asarray(pose[k], float) for k in ("position", "look_at", "up"))
    f = (at - pos) / np.linalg.norm(at - pos)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    rel = np.asarray(pts, float) - pos
    th = np.tan(pose["fov"] / 2)
    depth = rel @ f
    return np.stack([0.5 + (rel @ r) / depth / (2 * th * aspect),
                     0.5 + (rel @ d) / depth / (2 * th)], axis=1)


def _inside(poly: np.ndarray, p: np.ndarray) -> bool:
    """Whether p is inside the convex polygon (vertices in order)."""
    signs = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        signs.append(np.sign((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])))
    signs = [s for s in signs if s != 0]
    return all(s == signs[0] for s in signs)


def test_3d_view_of_a_2d_map_puts_each_number_in_its_cell(app) -> None:
    """From the 3D camera, each waypoint number's anchor (its top-left corner) falls inside
    its own cell as seen: the floor of a free cell, the top of a block."""
    c, view = app.controller, app.view
    c.load_static("example1")
    c.step(24)
    view.set_3d(True)
    app.refresh()
    s = c.snapshot()
    pose = view.camera_pose_for(True)
    cell = WORLD / view.side
    top = 0.8 * cell  # the blocks' height
    blocks = view.blocks3d.shown
    assert blocks is not None and blocks.sum() >= 10
    frame = np.asarray(view._frame_labels.position, float)
    labels = [h for h in view._curve_nodes if h.name.startswith("/curve/labels/")]
    assert len(labels) == len(s.cells) == 64
    outside = []
    for h in labels:
        i = int(h.name.rsplit("/", 1)[1])
        x, y = (int(u) for u in s.cells[i])
        z = top if blocks[i] else 0.0
        face = np.array([(x, y, z), (x + 1, y, z), (x + 1, y + 1, z), (x, y + 1, z)],
                        float) * np.array([cell, cell, 1.0])
        anchor = _look_at_project(pose, (frame + np.asarray(h.position, float))[None])[0]
        if not _inside(_look_at_project(pose, face), anchor):
            outside.append((i, (x, y)))
    assert outside == [], f"numbers seen outside their cells: {outside}"


def test_the_voxel_view_opens_in_x_ray(app) -> None:
    """A 3D curve opens with its obstacles translucent, so the path and the agent inside
    the cube show; the View tab's X-ray box says so and turns it off."""
    from app.scene.voxels import XRAY_OPACITY

    c, view, panel = app.controller, app.view, app.panel
    c.load_static("warehouse_3d")
    c.step(40)
    app.refresh()
    assert view.voxel_mode and view.xray
    assert all(h.opacity == XRAY_OPACITY for h in view.voxels.obstacles.nodes)
    assert panel.view_tab.xray.value is True
    view.set_xray(False)
    app.refresh()
    assert all(h.opacity is None for h in view.voxels.obstacles.nodes)


def test_dubins_in_the_trajectory_box_makes_a_sensible_demo(app) -> None:
    """Picking Dubins on Example 1 gives an R just above d/2 and reversing (Reeds–Shepp):
    the car stays near its cells with few violations, and the folder says in one line why a
    forward-only car cannot follow the path (which, turned back on, loops everywhere)."""
    c, panel = app.controller, app.panel
    c.load_static("example1")
    c.run_to_end()
    tr = panel.run.trajectory
    panel.guard("Trajectory", lambda: tr.set_enabled(True), None)
    panel.guard("Trajectory", lambda: tr.apply(method="dubins"), None)
    app.refresh()
    s = tr.overlay.settings
    assert (s.method, s.turning_radius, s.reverse) == ("dubins", 0.6, True)
    assert tr.reverse.visible and tr.reverse.value and tr.why_md.visible
    assert "forward-only car (Dubins) cannot follow this path" in tr.why_md.content
    res = tr.overlay.result
    assert res is not None and not res.error, res and res.error
    cert = res.agents[0].certificate
    assert res.violations <= 3
    assert cert.min_clearance_boundary > -0.25  # no loop far outside the region
    assert cert.length < 1.5 * cert.grid_length
    panel.guard("Trajectory", lambda: tr.apply(reverse=False), None)  # forward only
    app.refresh()
    res = tr.overlay.result
    assert res.settings.reverse is False and res.violations >= 20
    panel.guard("Trajectory", lambda: tr.apply(method="arc"), None)
    app.refresh()
    assert not tr.reverse.visible and not tr.why_md.visible
