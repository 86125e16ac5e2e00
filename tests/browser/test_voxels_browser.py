"""The 3D viewer in real Chromium (issue 13): a 3D curve draws voxels as batched boxes, the
planner steps, the layer slider and x-ray change the picture, and a click toggles the voxel
under the pointer."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("playwright")

from app.scene.palette import DETECTED, FRONTIER_TRUTH, PALETTE, TRUTH  # noqa: E402
from app.scene.texture import cell_states  # noqa: E402
from app.scene.view import Z_MARK_WORLD  # noqa: E402
from sfc_core.curves import CURVES  # noqa: E402

pytestmark = pytest.mark.skipif("hilbert3d" not in CURVES,
                                reason="needs the 3D curves (branch h1, '3d curves:')")


def _world(view, x, y, z):
    c = view._cell
    return np.array([[(x + 0.5) * c, (y + 0.5) * c, (z + 0.5) * c]])


def _page_xy(page, world):
    view = page.app.view
    u, v, depth = view.project(page.client().camera, world)
    assert depth[0] > 0
    box = page.canvas_box()
    return box["x"] + float(u[0]) * box["width"], box["y"] + float(v[0]) * box["height"]


_SLICE_JS = """(side) => {
  const m = window.__viserMutable, g = m.nodeRefFromName['/voxels/slice'];
  if (!g || !g.visible) return null;
  let img = null;
  g.traverse((o) => { if (o.material && o.material.map && o.material.map.image)
                        img = o.material.map.image; });
  if (!img || !img.width) return null;
  const c = document.createElement('canvas');
  c.width = img.width; c.height = img.height;
  const ctx = c.getContext('2d');
  ctx.drawImage(img, 0, 0);
  const d = ctx.getImageData(0, 0, c.width, c.height).data, f = c.width / side, rgb = [];
  for (let y = 0; y < side; y++) {  // row y of the image is cell row y (viser: row 0 at -y)
    const row = [];
    for (let x = 0; x < side; x++) {
      const i = 4 * (Math.floor((y + 0.5) * f) * c.width + Math.floor((x + 0.5) * f));
      row.push([d[i], d[i + 1], d[i + 2]]);
    }
    rgb.push(row);
  }
  let boxes = 0;
  for (const [name, node] of Object.entries(m.nodeRefFromName))
    if (/^[/]voxels[/](obstacles|visited|free)[/]/.test(name) && node && node.visible) boxes++;
  return {z: g.position.z, rgb: rgb, boxes_shown: boxes};
}"""


def _page_slice(page, z: int, want: np.ndarray, timeout: float = 30.0) -> dict:
    """The slice as the page has it (its height, its texture's colour at each cell's
    centre, how many box nodes are visible): once it is at layer z's height with the
    colours ``want`` (a texture is decoded a few frames after it arrives), or as it is at
    the timeout."""
    import time

    view = page.app.view
    deadline = time.time() + timeout
    got = None
    while True:
        got = page.page.evaluate(_SLICE_JS, view.voxels.side)
        if got:
            got["rgb"] = np.array(got["rgb"], np.uint8)
            if (abs(got["z"] - (z + 0.5) * view._cell) < 1e-6
                    and np.array_equal(got["rgb"], want)) or time.time() > deadline:
                return got
        elif time.time() > deadline:
            raise AssertionError(f"the page shows no slice (layer {z} wanted)")
        time.sleep(0.2)


def test_voxels_step_slice_xray_click(page, shots_dir):
    pg = page.page
    pg.add_style_tag(content=".mantine-Notification-root{display:none!important}")
    ctl = page.app.controller
    flat = page.canvas_pixels()
    ctl.set_curve("hilbert3d")
    ctl.set_iteration(4)
    snap = page.wait_server(lambda s: getattr(s, "dim", 2) == 3 and s.side == 16,
                            what="the 3D curve")
    pg.wait_for_function("() => window.__viserMutable.nodeRefFromName['/voxels/obstacles/0']")
    page.wait_frames(3)
    page.wait_pixels_change(flat, min_changed=5000)
    pg.screenshot(path=str(shots_dir / "voxels_3d.png"))
    # The obstacle boxes are drawn, and the 2D texture is hidden.
    view = page.app.view
    assert view.voxel_mode and view.voxels.obstacles.count == int(
        np.count_nonzero(snap.blocked | snap.detected))
    assert not view.cells.visible
    # Step the planner from the GUI: the agent moves and visited voxels appear.
    pg.get_by_role("tab", name="Run").click()
    for _ in range(5):
        pg.get_by_role("button", name="Step", exact=True).click()
    snap = page.wait_server(lambda s: s.t >= 5, what="five steps")
    page.wait_frames(3)
    assert view.voxels.visited.count == len(np.unique(snap.path))
    # The drone's trajectory (issue 26): Show trajectory draws the smoothed curve in 3D;
    # its vertices, read from the page's scene, are the smoothed samples in voxel space
    # (the ones a line needs on screen), and it climbs out of the start's layer.
    from app.scene.trajectory import SCREEN_PX_3D, drawn_indices

    ctl.step(55)
    snap = page.wait_server(lambda s: s.t >= 60, what="sixty steps")
    pg.get_by_label("Show trajectory", exact=True).check()
    page.wait_text("max curvature")
    res = page.wait_server(lambda s: view.trajectory.drawn is not None
                           and view.trajectory.drawn.t == snap.t, what="the trajectory")
    res = view.trajectory.drawn
    samples = np.asarray(res.agents[0].trajectory.samples, np.float64)
    want = samples[drawn_indices(samples, SCREEN_PX_3D / 16), :3] * view._cell
    deadline = time.time() + 30
    got = np.zeros((0, 3))
    while time.time() < deadline:
        got = np.asarray(pg.evaluate(_CURVE_JS) or [], np.float64).reshape(-1, 3)
        if got.shape == want.shape and np.allclose(got, want, atol=1e-3):
            break
        time.sleep(0.2)
    np.testing.assert_allclose(got, want, atol=1e-3)
    assert np.ptp(got[:, 2]) >= view._cell  # a 3D line, not one in a plane
    pg.screenshot(path=str(shots_dir / "voxels_trajectory.png"))
    pg.get_by_label("Show trajectory", exact=True).uncheck()
    # X-ray: on at first (the obstacles translucent, so the run shows through them); off
    # makes them solid, and the picture changes.
    pg.get_by_role("tab", name="View").click()
    assert pg.get_by_label("X-ray").is_checked()
    assert view.xray and view.voxels.obstacles.nodes[0].opacity is not None
    pg.screenshot(path=str(shots_dir / "voxels_xray.png"))
    before = page.canvas_pixels()
    pg.get_by_label("X-ray").uncheck()
    page.wait_server(lambda s: not view.xray, what="x-ray off")
    after = page.wait_pixels_change(before, min_changed=2000)
    assert view.voxels.obstacles.nodes[0].opacity is None
    # One layer: the slice image at z = 8 replaces the boxes.
    pg.get_by_label("One layer").check()
    box = page.slider_number_box("Layer z")
    box.fill("8")
    box.press("Enter")
    page.wait_server(lambda s: view.slice_z == 8, what="layer 8")
    page.wait_pixels_change(after, min_changed=2000)
    page.wait_frames(3)
    pg.screenshot(path=str(shots_dir / "voxels_slice.png"))
    # What the page shows: the slice at layer 8's height, every box layer hidden, and its
    # texture, read back in the page, holds layer 8's cells (blocked ones in an obstacle
    # colour, and no others).
    snap = ctl.snapshot()
    grid = np.asarray(snap.voxel_grid)
    want = PALETTE[cell_states(snap, view.show_truth)[grid[8]]]
    shown = _page_slice(page, 8, want)
    assert shown["z"] == pytest.approx((8 + 0.5) * view._cell)
    assert shown["boxes_shown"] == 0
    np.testing.assert_array_equal(shown["rgb"], want)
    obstacle = [tuple(PALETTE[i]) for i in (TRUTH, DETECTED, FRONTIER_TRUTH)]
    drawn_blocked = np.array([[tuple(c) in obstacle for c in row] for row in shown["rgb"]])
    np.testing.assert_array_equal(drawn_blocked,
                                  np.asarray(snap.blocked | snap.detected)[grid[8]])
    # Click a voxel of the layer that the agent has not sensed: it toggles.
    snap = ctl.snapshot()
    grid = np.asarray(snap.voxel_grid)
    seen = (np.asarray(snap.visit_count) > 0) | np.asarray(snap.detected)
    cand = [(x, y) for y in range(4, 12) for x in range(4, 12)
            if not seen[grid[8, y, x]] and grid[8, y, x] != snap.start]
    x, y = cand[0]
    was = bool(snap.blocked[grid[8, y, x]])
    px, py = _page_xy(page, _world(view, x, y, 8))
    version = snap.version
    pg.mouse.click(px, py)
    snap = page.wait_server(lambda s: s.version > version, what="the click's toggle")
    assert bool(snap.blocked[grid[8, y, x]]) != was
    page.wait_frames(3)
    pg.screenshot(path=str(shots_dir / "voxels_slice_clicked.png"))
    assert all(u.startswith("http://127.0.0.1") or u.startswith("ws://127.0.0.1")
               or u.startswith("data:") or u.startswith("blob:") for u in page.requests)
    # Back to a 2D curve: the 2D viewer as before.
    pg.get_by_label("One layer").uncheck()
    ctl.set_curve("hilbert")
    page.wait_server(lambda s: getattr(s, "dim", 2) == 2, what="the 2D curve")
    page.wait_frames(3)
    assert page.wait_server(lambda s: not view.voxel_mode and view.cells.visible,
                            what="the 2D view")
    assert not view.voxels.obstacles.nodes


def test_uploading_warehouse_3d_draws_its_voxels(page, shots_dir, docs_shot):
    """A 3D scenario file through the Files tab's upload: the viewer switches to voxels and
    draws the warehouse's racks, pillars and lamp as boxes."""
    from pathlib import Path

    from sfc_core.scenario import load_scenario

    pg = page.page
    pg.add_style_tag(content=".mantine-Notification-root{display:none!important}")
    path = Path(__file__).resolve().parents[2] / "static_scenarios" / "warehouse_3d.json"
    want = load_scenario(path).blocked_mask()
    page.wait_frames(3)
    flat = page.canvas_pixels()
    pg.get_by_role("tab", name="Files").click()
    pg.locator("input[type=file]").first.set_input_files(str(path))
    snap = page.wait_server(lambda s: getattr(s, "dim", 2) == 3, what="warehouse_3d loaded")
    assert snap.scenario_name == "Warehouse (3D)"
    np.testing.assert_array_equal(snap.blocked, want)
    pg.wait_for_function("() => window.__viserMutable.nodeRefFromName['/voxels/obstacles/0']")
    page.wait_frames(3)
    page.wait_pixels_change(flat, min_changed=5000)
    pg.screenshot(path=str(shots_dir / "voxels_warehouse.png"))
    view = page.app.view
    assert view.voxel_mode and not view.cells.visible
    assert view.voxels.obstacles.count == int(np.count_nonzero(want)) > 0
    # A team on voxels (issue 26): the Agents control splits the curve as in 2D; each
    # agent's marker stands in its own voxel in the page (its point, read from the page's
    # scene, is the voxel's centre), and its path is drawn in its colour.
    pg.get_by_role("tab", name="Run").click()
    box = pg.get_by_label("Agents", exact=True)
    box.fill("3")
    box.press("Enter")
    page.wait_server(lambda s: s.k == 3 and len(s.agents) == 3, what="3 agents on voxels")
    for _ in range(4):
        pg.get_by_role("button", name="Step", exact=True).click()
    snap = page.wait_server(lambda s: s.t == 4, what="four clock steps")
    want = {i: (np.asarray(snap.cells[int(a.current)], float) + 0.5) * view._cell
            for i, a in enumerate(snap.agents)}
    deadline = time.time() + 30
    got: dict = {}
    while time.time() < deadline:
        got = pg.evaluate(_MARKERS_JS, 3) or {}
        if len(got) == 3 and all(np.allclose(np.array(got[str(i)]) - (0, 0, Z_MARK_WORLD),
                                             want[i], atol=1e-3) for i in range(3)):
            break
        time.sleep(0.2)
    pg.screenshot(path=str(shots_dir / "voxels_team.png"))
    assert len(got) == 3, got
    for i in range(3):
        np.testing.assert_allclose(np.array(got[str(i)]) - (0, 0, Z_MARK_WORLD), want[i],
                                   atol=1e-3)
    assert len(view.team.layers) == 3 and not len(view._drawn_path)
    assert all(len(d) == len(a.path) for d, a in zip(view.team.drawn, snap.agents))
    # Compare on voxels (issue 26): B on another 3D curve (B curve offers the 3D curves
    # only), drawn as a second cube right of A's with B's three agents in their voxels of
    # B's cube, as the page's scene has them; B's grid and both metric columns in the panel.
    from app.scene.voxels import COMPARE_RIGHT

    pg.get_by_label("B curve", exact=True).click()
    assert pg.get_by_role("option", name="moore", exact=True).count() == 0
    pg.get_by_role("option", name="gilbert3d", exact=True).click()
    pg.get_by_label("Compare with run B").check()
    page.wait_server(lambda s: s.compare is not None and s.compare.curve == "gilbert3d"
                     and s.t == 0, what="compare on, B on gilbert3d")
    for _ in range(3):
        pg.get_by_role("button", name="Step", exact=True).click()
    snap = page.wait_server(lambda s: s.t == 3 and s.compare.t == 3, what="three steps")
    cmp = snap.compare
    assert len(cmp.agents) == 3
    want_b = {i: (np.asarray(cmp.cells[int(a.current)], float) + 0.5) * view._cell
            + (COMPARE_RIGHT, 0.0, 0.0) for i, a in enumerate(cmp.agents)}
    deadline = time.time() + 30
    got = {}
    while time.time() < deadline:
        got = pg.evaluate(_B_MARKERS_JS, 3) or {}
        if len(got) == 3 and all(np.allclose(got[str(i)], want_b[i], atol=1e-3)
                                 for i in range(3)):
            break
        time.sleep(0.2)
    body = page.wait_text("B: gilbert3d iteration 4 (16×16×16 voxels)",
                          "A: hilbert3d, paper", "B: gilbert3d, paper")
    pg.screenshot(path=str(shots_dir / "voxels_compare.png"))
    docs_shot(pg, "voxels_compare")
    assert len(got) == 3, got
    for i in range(3):
        np.testing.assert_allclose(got[str(i)], want_b[i], atol=1e-3)
    assert "| metric | A | B |" not in body  # the table is rendered, not its markdown
    assert pg.evaluate("() => !!window.__viserMutable.nodeRefFromName"
                       "['/compare_vox/voxels/obstacles/0']")


_MARKERS_JS = """(k) => {
  const m = window.__viserMutable, out = {};
  for (let i = 0; i < k; i++) {
    const g = m.nodeRefFromName['/marks/agents/' + i];
    if (!g) continue;
    g.traverse((o) => { const p = o.geometry && o.geometry.attributes &&
                                  o.geometry.attributes.position;
                        if (p && p.count >= 1 && !(i in out))  // the disc, not its ring
                          out[i] = [p.getX(0), p.getY(0), p.getZ(0)]; });
  }
  return out;
}"""


# B's agents' markers where the page draws them: each disc's point in the scene's z-up
# coordinates, through every node's own transform up to and including B's cube's frame
# (which stands at COMPARE_RIGHT) and the marks' frame (which takes Z_MARK back).
_B_MARKERS_JS = """(k) => {
  const m = window.__viserMutable, out = {}, cube = m.nodeRefFromName['/compare_vox'];
  if (!cube) return out;
  for (let i = 0; i < k; i++) {
    const g = m.nodeRefFromName['/compare_vox/marks/agents/' + i];
    if (!g) continue;
    g.traverse((o) => { const p = o.geometry && o.geometry.attributes &&
                                  o.geometry.attributes.position;
                        if (!p || p.count < 1 || (i in out)) return;
                        const v = o.position.clone().set(p.getX(0), p.getY(0), p.getZ(0));
                        let n = o;
                        while (n) { n.updateMatrix(); v.applyMatrix4(n.matrix);
                                    if (n === cube) break; n = n.parent; }
                        if (n === cube) out[i] = [v.x, v.y, v.z]; });
  }
  return out;
}"""


# The trajectory's curve where the page draws it: its polyline's vertices (each segment's
# start, then the last one's end) in the scene's z-up coordinates (viser's root node).
_CURVE_JS = """() => {
  const m = window.__viserMutable, root = m.nodeRefFromName[''];
  const h = m.nodeRefFromName['/trajectory/curve/0'];
  if (!h || !root) return null;
  let out = null;
  h.traverse((o) => {
    const at = o.geometry && o.geometry.attributes;
    if (out || !at || !at.instanceStart) return;
    const put = (a, i) => {
      const v = new o.position.constructor(a.getX(i), a.getY(i), a.getZ(i));
      o.localToWorld(v);
      root.worldToLocal(v);
      out.push([v.x, v.y, v.z]);
    };
    out = [];
    const n = at.instanceStart.count;
    for (let i = 0; i < n; i++) put(at.instanceStart, i);
    if (n) put(at.instanceEnd, n - 1);
  });
  return out;
}"""
