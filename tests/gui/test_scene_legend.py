"""The legend drawn in the scene beside the grid (issue 22 §2): the panel's entries (only
what is drawn now), swatches in their colours, the visit counts' scale with its numbers;
the 2D camera frames the grid and the legend; off, nothing of it is left in the scene."""

from __future__ import annotations

import numpy as np

from app.scene.geometry import WORLD, project
from app.scene.legend import entries
from app.scene.palette import DETECTED, FREE, FRONTIER, HEAT, PALETTE, TRUTH, VISIT0
from app.scene.scene_legend import ROOT, WIDTH, X


def _nodes(view) -> dict:
    return {n.name: n for n in view.scene_legend.nodes}


def test_the_scene_legend_is_the_panels_and_follows_what_is_drawn(app) -> None:
    c, view = app.controller, app.view
    c.set_iteration(6)
    c.set_random(0.2, 0.0, 1)
    c.step(300)
    app.refresh()
    assert not view.scene_legend.nodes  # off by default
    view.set_scene_legend(True)
    app.refresh()
    want = entries(c.snapshot(), view)
    assert view.scene_legend.texts == [e.text for e in want]
    nodes = _nodes(view)
    swatches = nodes[f"{ROOT}/swatches"]
    cols = {tuple(int(v) for v in col) for col in np.asarray(swatches.colors).reshape(-1, 3)}
    for e in want:
        assert tuple(e.colours[0]) in cols, e.role
    # the visit scale: the counts under their swatches, up to the most a cell has now
    top = min(int(np.asarray(c.snapshot().visit_count).max()), HEAT)
    scale = sorted(n.text for name, n in nodes.items() if "/scale/" in name)
    assert top > 2 and len(scale) == top and (f"{top}+" in scale or str(top) in scale)
    assert {tuple(int(v) for v in PALETTE[VISIT0 + i]) for i in range(top)} <= cols
    # beside the grid, and the new tabs' camera sees it and the whole grid
    pts = np.asarray(swatches.points)
    assert (pts[:, 0] > WORLD).all()

    class Cam:
        fov = app.server.initial_camera.fov
        aspect = 1.15
        position = app.server.initial_camera.position
        look_at = app.server.initial_camera.look_at

    import viser.transforms as tf

    cam = Cam()
    # the initial camera looks straight down (a hair off): its orientation from look_at
    fwd = np.asarray(cam.look_at, float) - np.asarray(cam.position, float)
    fwd /= np.linalg.norm(fwd)
    up = np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    cam.wxyz = tf.SO3.from_matrix(np.stack([right, down, fwd], axis=1)).wxyz
    # the grid's corners, and where the legend's longest words end (most of WIDTH)
    corners = np.array([[0, 0, 0], [WORLD, WORLD, 0], [X + 0.8 * WIDTH, pts[:, 1].min(), 0]])
    u, v, depth = project(cam, corners)
    assert (depth > 0).all() and (u > 0).all() and (u < 1).all() and (v > 0).all() \
        and (v < 1).all(), (u, v)
    # a role that goes leaves the legend: the curve hidden
    assert any("curve" in t for t in view.scene_legend.texts)
    view.set_show_curve(False)
    app.refresh()
    assert not any("curve" in t for t in view.scene_legend.texts)
    view.set_scene_legend(False)
    assert not view.scene_legend.nodes
    assert X > WORLD


class _Camera:
    """A tab's camera as the view reads and sets it (viser's CameraHandle's parts)."""

    def __init__(self, client, width: int, height: int) -> None:
        self.client = client
        self.image_width, self.image_height = width, height
        self.fov, self.near, self.position, self.look_at = 0.3, 0.1, (0, 0, 1), (0, 0, 0)
        self.up_direction = (0, 0, 1)
        self.callbacks: list = []

    @property
    def aspect(self) -> float:
        return self.image_width / self.image_height

    def on_update(self, cb) -> None:
        self.callbacks.append(cb)

    def resize(self, width: int, height: int) -> None:
        """The tab's canvas changed: viser tells the server with a camera message."""
        self.image_width, self.image_height = width, height
        for cb in self.callbacks:
            cb(self)


class _Client:
    client_id = 7

    def __init__(self, width: int, height: int) -> None:
        self.camera = _Camera(self, width, height)


def test_the_legend_is_in_the_scene_where_the_window_is_too_short_for_the_panels(
        app, monkeypatch) -> None:
    # The panel's legend ends about 300 px down the page on Example 1 (panel_fit): a tab
    # 800 px high shows it there; one 260 px high does not, so the scene draws it.
    from app.gui.panel_fit import legend_bottom_px

    c, view, panel = app.controller, app.view, app.panel
    client = _Client(892, 800)
    monkeypatch.setattr(app.server, "get_clients", lambda: {client.client_id: client})
    view.apply_camera(client.camera)
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    px = view.panel_legend_px
    assert px == legend_bottom_px(panel.status.content, 1, list(panel.now.legend_texts))
    assert 250 < px < 400, px
    assert view.legend_mode == "auto" and not view.scene_legend.nodes
    client.camera.resize(892, 260)  # the window made short: drawn, and framed
    assert view.scene_legend.enabled and view.scene_legend.texts == [
        e.text for e in entries(c.snapshot(), view)]
    assert client.camera.look_at[0] > WORLD / 2 + 0.1 * WORLD  # the view takes the legend in
    # presentation mode's larger type needs more of the page
    panel.set_presentation(True)
    assert view.panel_legend_px > px + 30
    panel.set_presentation(False)
    client.camera.resize(892, 800)
    assert not view.scene_legend.enabled and not view.scene_legend.nodes
    assert abs(client.camera.look_at[0] - WORLD / 2) < 1e-6
    # the View tab's override: always, or never, whatever the window
    view.set_legend_mode("on")
    assert view.scene_legend.nodes
    view.set_legend_mode("off")
    client.camera.resize(892, 260)
    assert not view.scene_legend.nodes
    view.set_legend_mode("auto")
    assert view.scene_legend.nodes


def test_a_tab_whose_canvas_narrows_is_framed_again_for_compares_two_grids(
        app, monkeypatch) -> None:
    # The tab's first camera message came before the panel docked beside the canvas
    # (1100 px wide, then 712): framed for the wide canvas, B's right columns were out
    # of view until the camera was framed again for the canvas as it is.
    import math

    from app.scene.compare_grid import OFFSET

    c, view = app.controller, app.view
    client = _Client(1100, 760)
    monkeypatch.setattr(app.server, "get_clients", lambda: {client.client_id: client})
    c.set_compare("moore", None)
    app.refresh()
    view.apply_camera(client.camera)

    def b_in_view() -> bool:
        cam = client.camera
        half_w = math.tan(cam.fov / 2) * cam.position[2] * cam.aspect
        return (cam.look_at[0] - half_w <= 0.0
                and OFFSET + WORLD <= cam.look_at[0] + half_w)

    assert b_in_view()
    client.camera.resize(712, 760)
    assert b_in_view()
    # a user's own camera move on the same canvas is left alone
    client.camera.position = (1.0, 2.0, 3.0)
    client.camera.resize(712, 760)
    assert client.camera.position == (1.0, 2.0, 3.0)


def test_with_compare_at_1280x800_the_legend_goes_under_the_grids_and_the_transport_up(
        app, monkeypatch) -> None:
    # Compare with three agents a side at 1280 x 800 (the canvas 892 x 800): the panel's
    # legend fits, but the Timeline under it ends about 880 px down (two rows of numbers,
    # four lines of narration), out of view.  The scene draws the legend under both grids,
    # in two columns, and the panel leaves its own out; with Compare off it comes back.
    from app.gui.panel_fit import transport_bottom_px
    from app.scene.compare_grid import OFFSET

    c, view, panel = app.controller, app.view, app.panel
    client = _Client(892, 800)
    monkeypatch.setattr(app.server, "get_clients", lambda: {client.client_id: client})
    view.apply_camera(client.camera)
    c.load_static("example1")
    c.set_agents(3)
    c.set_compare("moore", None)
    c.step(12)
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    assert view.panel_legend_px < 800 < view.panel_transport_px, (
        view.panel_legend_px, view.panel_transport_px)
    assert view.panel_transport_px > transport_bottom_px(view.panel_legend_px, 4, 0) - 1
    lg = view.scene_legend
    assert lg.enabled and lg.below and lg.texts
    pts = np.asarray(_nodes(view)[f"{ROOT}/swatches"].points)
    assert (pts[:, 1] < 0).all(), "the legend is not under the grids"
    assert (pts[:, 0] >= 0).all() and (pts[:, 0] < OFFSET + WORLD).all()
    assert lg.scale > 1.2, lg.scale  # larger than beside them: readable
    assert "sfc-legend" not in panel.now.html.content, "the panel still shows its legend"
    assert "sfc-narration" in panel.now.narration.content
    c.set_compare("off")
    c.set_agents(1)
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    app.refresh()
    assert not view.scene_legend.enabled
    assert "sfc-legend" in panel.now.html.content


def test_in_presentation_mode_the_legend_shows_the_cells_high_contrast_colours(app) -> None:
    # Presentation mode draws the cells in their high-contrast colours (white free cells, a
    # darker ground truth, ...); the legend's swatches were the usual palette's.
    from app.scene.contrast import HIGH_CONTRAST

    c, view, panel = app.controller, app.view, app.panel
    c.load_static("example1")
    c.step(24)
    panel.set_presentation(True)
    try:
        got = {e.role: e.colours[0] for e in entries(c.snapshot(), view)}
        for role, k in (("free", FREE), ("truth", TRUTH), ("detected", DETECTED),
                        ("frontier", FRONTIER)):
            assert got[role] == tuple(int(v) for v in HIGH_CONTRAST[k]), role
    finally:
        panel.set_presentation(False)
    got = {e.role: e.colours[0] for e in entries(c.snapshot(), view)}
    assert got["free"] == tuple(int(v) for v in PALETTE[FREE])


def test_presentation_modes_opening_narration_counts_toward_the_transport(app, monkeypatch):
    # At t = 0 presentation mode's narration is the opening text, six lines of 16 px type:
    # the Timeline ends below 800 px (the docs' shot showed the panel down to the speed),
    # so the legend goes into the scene; in the usual type the panel holds both.
    c, view, panel = app.controller, app.view, app.panel
    client = _Client(892, 800)
    monkeypatch.setattr(app.server, "get_clients", lambda: {client.client_id: client})
    view.apply_camera(client.camera)
    c.load_static("example1")
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    assert view.panel_transport_px < 800 and not view.scene_legend.enabled
    panel.set_presentation(True)
    try:
        panel.sync(c.snapshot(), force=True)
        assert view.panel_transport_px > 800 and view.scene_legend.enabled
    finally:
        panel.set_presentation(False)
def test_the_legend_beside_the_grid_keeps_its_size_and_framing_while_entries_come_and_go(
        ) -> None:
    """A lone agent's legend holds 5 to 12 rows during a run (R comes and goes with each
    detour): sized and framed for the rows of the moment, the camera moved mid-run, which
    the frame check caught on Example 1 in a 1100 x 760 tab (cells read off their places)."""
    from app.scene.scene_legend import framing, legend_scale

    pose = {"fov": 0.8, "position": (5.0, 5.0, 20.0), "look_at": (5.0, 5.0, 0.0)}
    for aspect in (1.0, 1.45, 2.2):
        scales = {legend_scale(aspect, rows) for rows in range(5, 13)}
        assert len(scales) == 1, (aspect, scales)
        scale = scales.pop()
        poses = {tuple(framing(pose, aspect, rows, scale=scale)["position"])
                 for rows in range(5, 13)}
        assert len(poses) == 1, (aspect, poses)


def test_pausing_a_run_moves_neither_the_legend_nor_the_camera(app, monkeypatch) -> None:
    """The panel's status gains lines once paused (the 64 x 64 run's note on its long
    path): its estimate of where the transport ends was worked out again then, which put
    the legend into the scene of a 760 px tab, and the grid moved, as the teacher paused.
    The estimate is made before a run plays and kept until the next fresh run."""
    c, view, panel = app.controller, app.view, app.panel
    c.set_iteration(6)
    c.set_random(0.2, 0.0, 11)
    client = _Client(1100, 800)
    monkeypatch.setattr(app.server, "get_clients", lambda: {client.client_id: client})
    view.apply_camera(client.camera)
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    ready = view.panel_transport_px
    client.camera.resize(1100, int(ready) + 10)  # a tab just tall enough for the panel
    assert not view.scene_legend.enabled
    look = tuple(client.camera.look_at)
    c.set_speed(20)
    c.play()
    c.tick(15.0)  # 300 steps: the path is long
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    c.pause()
    app.refresh()
    panel.sync(c.snapshot(), force=True)
    assert c.snapshot().mode.value == "paused"
    assert view.panel_transport_px == ready
    assert not view.scene_legend.enabled and tuple(client.camera.look_at) == look


def test_a_camera_the_user_moved_stays_while_the_legends_entries_come_and_go(
        app, monkeypatch) -> None:
    """The legend's rows change as R comes and goes and the first obstacle is detected:
    the view used to point every camera again whenever they did, though the framing was the
    same (it is sized for ROWS_BESIDE), which put back a camera a user (or the big-grid
    frame test, in the CI of c429120) had moved, mid-run."""
    c, view = app.controller, app.view
    client = _Client(1100, 800)
    monkeypatch.setattr(app.server, "get_clients", lambda: {client.client_id: client})
    view.apply_camera(client.camera)
    view.set_legend_mode("on")
    app.refresh()
    framed = tuple(client.camera.look_at)
    client.camera.look_at = moved = (1.0, 2.0, 0.0)  # the user pans
    rows = set()
    for _ in range(40):
        c.step()
        app.refresh()
        rows.add(view.scene_legend.rows)
        assert tuple(client.camera.look_at) == moved, (c.snapshot().t, rows)
    assert len(rows) >= 2, rows  # the entries did change
    assert framed != moved


class _Node:
    def __init__(self, scene, name: str, **props) -> None:
        self.scene, self.name = scene, name
        self.__dict__.update(props)

    def remove(self) -> None:
        self.scene.live.pop(self.name, None)


class _Scene:
    """Records what a fresh legend draws (names and props, no viser)."""

    def __init__(self) -> None:
        self.live: dict[str, _Node] = {}

    def add_label(self, name, text, position, anchor, **kw) -> _Node:
        n = self.live[name] = _Node(self, name, text=text, position=position, anchor=anchor,
                                    **kw)
        return n

    def add_point_cloud(self, name, points, colors, point_size, **kw) -> _Node:
        n = self.live[name] = _Node(self, name, points=points, colors=colors,
                                    point_size=point_size)
        return n


def _drawn(nodes) -> dict:
    out = {}
    for n in nodes:
        if n.name.endswith("/swatches"):
            out[n.name] = (np.asarray(n.points, np.float32).round(5).tobytes(),
                           np.asarray(n.colors, np.uint8).tobytes(), float(n.point_size))
        else:
            out[n.name] = (n.text, tuple(round(float(v), 5) for v in n.position), n.anchor,
                           round(float(n.font_scene_height), 6))
    return out


def test_a_legend_updated_in_place_is_the_one_drawn_afresh_and_keeps_its_nodes(app) -> None:
    """Over a run whose legend grows, shrinks and changes its visit scale, and over a new
    grid, the legend's nodes say what a legend drawn from nothing says, and the labels that
    stay keep their nodes (a class's tabs made and removed them at every change)."""
    from app.scene.scene_legend import SceneLegend

    c, view = app.controller, app.view
    c.set_iteration(5)
    c.set_random(0.2, 0.0, 3)
    view.set_scene_legend(True)
    app.refresh()
    legend = view.scene_legend
    kept = changed = 0
    for step in range(60):
        before = {n.name: n for n in legend.nodes}
        texts = {n.name: getattr(n, "text", None) for n in legend.nodes}
        if step == 30:
            c.set_iteration(4)
        else:
            c.step(7)
        app.refresh()
        fresh = SceneLegend(_Scene())
        fresh.enabled = True
        fresh.update(entries(c.snapshot(), view), legend.x, legend.scale, legend.below)
        assert _drawn(legend.nodes) == _drawn(fresh.nodes), step
        assert legend.texts == fresh.texts and legend.rows == fresh.rows
        # nothing of an old legend is left in the scene (viser's registry, private)
        names = {n for n in app.server.scene._handle_from_node_name if n.startswith(ROOT + "/")}
        ours = {n.name for n in legend.nodes}
        # and the empty frame viser made for the scale's labels' path, which it keeps
        assert ours <= names <= ours | {f"{ROOT}/scale"}, step
        for n in legend.nodes:
            if before.get(n.name) is n:
                kept += 1
                changed += texts[n.name] not in (None, getattr(n, "text", None))
    assert kept > 100 and changed > 0  # labels reused, some with new words
