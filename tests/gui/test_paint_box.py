"""Issue 22 §3, Shift+drag: the box paints every cell it covers, not only those whose centre
falls inside it (dragging from near the centre of (4, 5) to near that of (5, 7) showed a box
over six cells and painted two), under the 2D camera and the 3D one."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from app.scene.geometry import WORLD, camera_pose_for, project


def _camera(pose: dict, aspect: float = 1.4) -> SimpleNamespace:
    """A client camera (position, wxyz, fov, aspect) looking as ``pose`` says."""
    pos, at, up = (np.asarray(pose[k], float) for k in ("position", "look_at", "up"))
    f = (at - pos) / np.linalg.norm(at - pos)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    m = np.column_stack([r, d, f])  # camera (OpenCV: x right, y down, z forward) to world
    w = np.sqrt(max(1e-12, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = (m[2, 1] - m[1, 2]) / (4 * w)
    y = (m[0, 2] - m[2, 0]) / (4 * w)
    z = (m[1, 0] - m[0, 1]) / (4 * w)
    return SimpleNamespace(position=tuple(pos), wxyz=(w, x, y, z), fov=pose["fov"],
                           aspect=aspect)


def _screen(cam, cell: float, xy) -> tuple[float, float]:
    u, v, _ = project(cam, np.array([[xy[0] * cell, xy[1] * cell, 0.0]]))
    return float(u[0]), float(v[0])


def _box(app, cam, a, b):
    """The paint callback's event for a drag from grid point a to b (in cells)."""
    cell = WORLD / app.view.side
    return SimpleNamespace(client=SimpleNamespace(camera=cam), screen_min=_screen(cam, cell, a),
                           screen_max=_screen(cam, cell, b))


def test_the_camera_helper_projects_like_the_view() -> None:
    cam = _camera(camera_pose_for(False))
    u, v, depth = project(cam, np.array([[WORLD / 2, WORLD / 2, 0.0], [WORLD / 2, WORLD, 0.0]]))
    assert depth.min() > 0 and abs(u[0] - 0.5) < 1e-3 and abs(v[0] - 0.5) < 1e-3
    assert v[1] < v[0]  # +y is up on screen


def test_shift_drag_paints_every_cell_the_box_covers(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("example1")
    app.refresh()
    cam = _camera(camera_pose_for(False))
    before = c.snapshot().blocked.copy()
    panel.guard("Paint", lambda: panel.edit.rect(_box(app, cam, (4.4, 5.4), (5.4, 7.4)), True),
                None)
    s = c.snapshot()
    painted = {tuple(int(u) for u in s.cells[i]) for i in np.flatnonzero(s.blocked & ~before)}
    assert painted == {(x, y) for x in (4, 5) for y in (5, 6, 7)} - {
        tuple(int(u) for u in s.cells[i]) for i in np.flatnonzero(before)}
    assert len(painted) == 6  # all six were free


def test_the_box_covers_the_cells_it_overlaps_in_3d(app) -> None:
    view = app.view
    app.controller.load_static("example1")
    app.refresh()
    cam = _camera(camera_pose_for(True))
    cell = WORLD / view.side
    # a box over the middle of cell (2, 2) only, and one across the corner of four cells
    inner = view.cells_in_screen_rect(cam, _screen(cam, cell, (2.3, 2.3)),
                                      _screen(cam, cell, (2.7, 2.7)))
    assert {tuple(map(int, p)) for p in inner} == {(2, 2)}
    corner = view.cells_in_screen_rect(cam, _screen(cam, cell, (3.9, 3.9)),
                                       _screen(cam, cell, (4.1, 4.1)))
    assert {tuple(map(int, p)) for p in corner} >= {(3, 3), (4, 3), (3, 4), (4, 4)}


def test_the_fast_cover_equals_testing_every_cell() -> None:
    """cells_covered reads the interior off and tests only the footprint's ring: on random
    boxes, under the 2D and the 3D camera, it finds what testing every cell finds."""
    from app.scene.rectpick import _grid, _overlaps, cells_covered

    rng = np.random.default_rng(4)
    side = 32
    cell = WORLD / side
    every = _grid(0, side, 0, side)
    for mode_3d in (False, True):
        cam = _camera(camera_pose_for(mode_3d))
        for _ in range(60):
            a, b = rng.uniform(0.05, 0.95, 2), rng.uniform(0.05, 0.95, 2)
            smin, smax = tuple(np.minimum(a, b)), tuple(np.maximum(a, b))
            fast = {tuple(map(int, p)) for p in cells_covered(cam, side, cell, smin, smax)}
            slow = every[_overlaps(cam, every, cell, 0.0, (*smin, *smax))]
            assert fast == {tuple(map(int, p)) for p in slow}, (mode_3d, smin, smax)


def test_a_box_in_a_voxel_layer_covers_what_it_overlaps(app) -> None:
    from app.scene.voxels import voxel_camera_pose

    c, view = app.controller, app.view
    c.load_static("warehouse_3d")
    app.refresh()
    view.set_slice(8)
    app.refresh()
    cam = _camera(voxel_camera_pose())
    cell = WORLD / view.side
    z = 8.5 * cell  # the layer's plane, through its voxels' centres

    def at(x, y):
        u, v, _ = project(cam, np.array([[x * cell, y * cell, z]]))
        return float(u[0]), float(v[0])

    from app.scene.rectpick import _grid, _overlaps

    a, b = at(4.4, 5.4), at(5.4, 7.4)
    smin, smax = tuple(np.minimum(a, b)), tuple(np.maximum(a, b))
    got = {tuple(map(int, p)) for p in view.voxels_in_screen_rect(cam, smin, smax)}
    every = _grid(0, view.side, 0, view.side)
    want = {tuple(map(int, p)) for p in every[_overlaps(cam, every, cell, z, (*smin, *smax))]}
    assert got == want
    # ... more than the voxels whose centres fall in the box (the old rule)
    centres = np.column_stack([(every + 0.5) * cell, np.full(len(every), z)])
    u, v, _ = project(cam, centres)
    inside = (u >= smin[0]) & (u <= smax[0]) & (v >= smin[1]) & (v <= smax[1])
    assert {tuple(map(int, p)) for p in every[inside]} < got
    assert {(x, y) for x in (4, 5) for y in (5, 6, 7)} <= got
