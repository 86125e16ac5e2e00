"""Issue 22 §2-3: the demo is in view.  Server-level checks of the panel's top block (the
transport, the narration, the key metrics and a legend of what is drawn), the one speed
control, busy feedback and the theme; the browser tests check the same at 1280x800."""

from __future__ import annotations


def test_the_theme_is_configured_once_with_the_panels_width(tmp_path, monkeypatch) -> None:
    # Two configure_theme calls (viewer.py's, then the panel's) raced in the browser: the
    # panel was 387 px or 323 px wide from one load to the next.
    import viser

    from app.viewer import build_app

    calls: list[dict] = []
    real = viser.GuiApi.configure_theme

    def spy(self, *args, **kwargs):
        calls.append(dict(kwargs))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(viser.GuiApi, "configure_theme", spy)
    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    try:
        assert len(calls) == 1, calls
        assert calls[0]["show_share_button"] is False
        assert calls[0]["control_width"] == "large"
    finally:
        a.stop()


def _until(predicate, what: str, timeout: float = 30.0) -> None:
    import time

    deadline = time.time() + timeout
    while not predicate():
        if time.time() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def test_a_long_action_says_it_is_working_and_refuses_other_clicks(app) -> None:
    # After a cancelled 1024² run, choosing a scenario showed nothing for 9 s, and the
    # clicks made meanwhile were applied afterwards.
    import threading

    panel, c = app.panel, app.controller
    release = threading.Event()
    entered = threading.Event()

    def slow_load() -> None:  # stands for a load that takes seconds
        entered.set()
        release.wait(30)

    t = threading.Thread(target=panel.guard, args=("Scenario", slow_load, None))
    t.start()
    try:
        entered.wait(10)
        _until(lambda: panel.busy_html.visible, "the busy line")
        assert "Scenario" in panel.busy_html.content and "working" in panel.busy_html.content
        before = c.snapshot().t
        stepped = []
        # A Step clicked meanwhile: not run now, not run later.
        b = threading.Thread(target=panel.guard,
                             args=("Step", lambda: stepped.append(c.step(1)), None))
        b.start()
        b.join(30)
        assert not b.is_alive(), "the refused click waited for the long action"
        assert stepped == []
        assert panel.notices[-1].startswith("Step: not done: Scenario is still working")
    finally:
        release.set()
        t.join(30)
    _until(lambda: not panel.busy_html.visible, "the busy line to go")
    assert panel.busy is None and stepped == [] and c.snapshot().t == before
    # Once it is done, the next click works at once.
    panel.guard("Step", lambda: c.step(1), None)
    assert c.snapshot().t == before + 1


def test_a_quick_action_shows_no_busy_line(app) -> None:
    panel, c = app.panel, app.controller
    shown = []
    panel.guard("Step", lambda: (c.step(1), shown.append(panel.busy_html.visible)), None)
    assert shown == [False] and not panel.busy_html.visible and panel.busy is None


def test_presentation_mode_enlarges_and_is_saved_with_the_view_settings(tmp_path) -> None:
    import json

    from app.scene.contrast import HIGH_CONTRAST
    from app.scene.palette import PALETTE
    from app.viewer import build_app

    autosave = tmp_path / "last.json"
    a = build_app("127.0.0.1", 0, None, autosave, start_loop=False)
    try:
        view, panel = a.view, a.panel
        a.refresh()
        size0 = float(view.agent.point_size)
        path0 = float(view.path.style["thickness"])

        def label_scale() -> float:
            # the 2D numbers are one mesh (app.scene.numbers): a quad a number, as tall
            # as its font; read the first quad's height from the GLB the tab is sent
            import numpy as np
            from helpers import read_glb

            (mesh,) = [h for h in view._curve_nodes if h.name.endswith("/numbers")]
            pos = read_glb(mesh.glb_data)[0]
            return float(np.ptp(pos[:4, 1]))

        font0 = label_scale()
        assert not view.presentation and view.cell_palette is PALETTE
        assert "sfc-big" not in panel.now.html.content
        panel.set_presentation(True)
        a.refresh()
        assert view.presentation and panel.view_tab.presentation.value
        assert float(view.agent.point_size) > 1.05 * size0  # 8 x 8: up to its cell's edge
        assert label_scale() > 1.5 * font0  # the waypoint numbers
        assert float(view.path.style["thickness"]) > 1.4 * path0
        assert "sfc-big" in panel.now.html.content
        # the cells are drawn in the high-contrast palette: its detected black is in the PNG
        assert (HIGH_CONTRAST != PALETTE).any() and view.cell_palette is HIGH_CONTRAST
        saved = json.loads((tmp_path / "view.json").read_text())
        assert saved["presentation"] is True
        panel.view_tab.truth.value = False  # type: ignore[misc]
        panel.save_view_settings()
    finally:
        a.stop()
    # The next start opens as it was left.
    b = build_app("127.0.0.1", 0, None, autosave, start_loop=False)
    try:
        assert b.view.presentation and b.panel.view_tab.presentation.value
        assert not b.view.show_truth and not b.panel.view_tab.truth.value
        assert "sfc-big" in b.panel.now.html.content
        b.panel.set_presentation(False)
        assert not b.view.presentation and b.view.cell_palette is PALETTE
    finally:
        b.stop()
    assert json.loads((tmp_path / "view.json").read_text())["presentation"] is False


def test_a_malformed_view_settings_file_is_ignored(tmp_path) -> None:
    from app.viewer import build_app

    (tmp_path / "view.json").write_text('{"presentation": "yes", "show_truth": false, ')
    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    try:
        assert not a.view.presentation and a.view.show_truth
    finally:
        a.stop()


def test_run_to_end_is_enabled_again_in_the_frame_after_a_cancel(app) -> None:
    # The frame the run's end asks for drew the buttons while the run's thread was still
    # alive, so Run to end stayed disabled after a Cancel (seen in Chromium under load).
    import threading

    panel, c = app.panel, app.controller
    c.set_iteration(6)
    drawn = threading.Event()

    def draw_now() -> None:  # the loop drawing at once, on the thread that asked
        app.refresh()
        if not panel.run.progress.visible:
            drawn.set()

    panel.request_redraw = draw_now
    # A run to end the user cancels at once (the plan itself is not what is tested).
    panel.run.controller = type("Cancelled", (), {
        "run_to_end": staticmethod(lambda progress, cancel: "cancelled"),
        "snapshot": c.snapshot})()
    panel.run.run_to_end(None)
    assert drawn.wait(30)
    panel.run.cancel_run(30)
    snap = c.snapshot()
    assert not snap.finished
    assert not panel.run.btn_run.disabled, "Run to end is still disabled after the cancel"


def test_the_legend_lists_what_is_drawn_and_nothing_else(app) -> None:
    import re

    import numpy as np

    from app.scene.legend import entries
    from app.scene.texture import cell_states

    c, view, panel = app.controller, app.view, app.panel

    def roles() -> list[str]:
        app.refresh()
        return [e.role for e in entries(c.snapshot(), view)]

    def cell_roles_drawn() -> set[str]:
        """The cell states the texture really holds, by legend role."""
        from app.scene import palette as pal

        s = set(np.unique(cell_states(c.snapshot(), view.show_truth)).tolist())
        name = {pal.FREE: "free", pal.TRUTH: "truth", pal.DETECTED: "detected",
                pal.FRONTIER: "frontier", pal.FRONTIER_TRUTH: "frontier_truth",
                pal.SPAN: "span", pal.OPENED: "opened"}
        out = {name[v] for v in s if v in name}
        if any(pal.VISIT0 <= v < pal.VISIT0 + pal.HEAT for v in s):
            out.add("visited")
        return out

    cell_roles = {"free", "truth", "detected", "frontier", "frontier_truth", "span",
                  "opened", "visited"}
    r = roles()
    assert set(r) & cell_roles == cell_roles_drawn()
    assert "detected" not in r and "path" not in r and "compare" not in r
    c.step(22)  # 22 sensed blocked: O, the path
    r = roles()
    assert {"detected", "path"} <= set(r) and set(r) & cell_roles == cell_roles_drawn()
    view.set_show_truth(False)
    r = roles()
    assert "truth" not in r and set(r) & cell_roles == cell_roles_drawn()
    view.set_show_truth(True)
    c.set_compare(None, "paper")
    assert "compare" in roles()
    c.set_compare(None, None)
    # The user sees swatches and words, never a colour code.
    text = re.sub(r"<[^>]+>", " ", panel.now.html.content)
    assert not re.search(r"#[0-9a-fA-F]{6}", text), text


def test_zoom_follow_and_the_scene_legend_are_saved_with_the_view_settings(tmp_path) -> None:
    import json

    from app.viewer import build_app

    autosave = tmp_path / "last.json"
    a = build_app("127.0.0.1", 0, None, autosave, start_loop=False)
    try:
        vt, view = a.panel.view_tab, a.view
        assert vt.zoom.value == "whole grid" and not vt.follow.value
        # as the View tab's controls do on a user's change (their callbacks)
        vt.zoom.value = "4×"  # type: ignore[misc]
        view.set_zoom(4)
        vt.follow.value = True  # type: ignore[misc]
        view.set_follow(True)
        vt.scene_legend.value = "always"  # type: ignore[misc]
        view.set_legend_mode("on")
        a.panel.save_view_settings()
        saved = json.loads((tmp_path / "view.json").read_text())
        assert (saved["zoom"], saved["follow"], saved["scene_legend"]) == (4, True, "on")
    finally:
        a.stop()
    # The next start opens zoomed in on the agent, following it, the legend in the scene.
    b = build_app("127.0.0.1", 0, None, autosave, start_loop=False)
    try:
        vt, view = b.panel.view_tab, b.view
        assert (view.camera_follow.zoom, view.camera_follow.follow) == (4, True)
        assert vt.zoom.value == "4×" and vt.follow.value
        assert view.legend_mode == "on" and vt.scene_legend.value == "always"
        b.refresh()
        cam = b.server.initial_camera  # new tabs: 1/4 of the grid, over the agent
        whole = view.camera_pose_for(False)
        assert float(cam.position[2]) < 0.3 * whole["position"][2]
    finally:
        b.stop()
    # A zoom the View tab does not offer, or a wrong type, is ignored (the default).
    (tmp_path / "view.json").write_text('{"zoom": 3, "follow": "yes", "scene_legend": 1}')
    c = build_app("127.0.0.1", 0, None, autosave, start_loop=False)
    try:
        assert c.view.camera_follow.zoom == 1 and not c.view.camera_follow.follow
        assert c.view.legend_mode == "auto"
    finally:
        c.stop()
