"""The View tab: ground truth on or off, the curve, 2D or 3D, the camera, and what the
scene leaves out at this size."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

from ..scene.follow import ZOOMS, parse_zoom, zoom_label
from ..scene.scene_legend import LEGEND_AUTO, LEGEND_OFF, LEGEND_ON
from .common import TabContext

if TYPE_CHECKING:
    from viser import (GuiButtonHandle, GuiCheckboxHandle, GuiDropdownHandle,
                       GuiMarkdownHandle)


class ViewState(NamedTuple):
    """What the View tab's switches show: what a follower's tab mirrors (app.classroom)."""

    truth: bool
    show_curve: bool
    mode3d: bool
    zoom: str
    follow: bool
    scene_legend: str
    presentation: bool
    slice_on: bool
    slice_z: int
    xray: bool
    show_free: bool


VIEW_FIELDS = tuple(ViewState.__annotations__)  # each is the ViewTab control of that name
# "Legend in the scene": the dropdown's words for SceneView.legend_mode
LEGEND_LABELS = {LEGEND_AUTO: "when the panel cannot show it", LEGEND_ON: "always",
                 LEGEND_OFF: "never"}
LEGEND_OF_LABEL = {v: k for k, v in LEGEND_LABELS.items()}


class ViewTab:
    """The View tab's controls (built inside the tab's context) and what they do."""

    truth: GuiCheckboxHandle
    show_curve: GuiCheckboxHandle
    mode3d: GuiCheckboxHandle
    btn_camera: GuiButtonHandle
    zoom: GuiDropdownHandle
    follow: GuiCheckboxHandle
    scene_legend: GuiDropdownHandle
    presentation: GuiCheckboxHandle
    notice_md: GuiMarkdownHandle

    def __init__(self, ctx: TabContext) -> None:
        self.ctx = ctx
        self.view = view = ctx.view
        self._last_notice: str | None = None
        gui = ctx.gui
        self.truth = gui.add_checkbox("Show ground truth", view.show_truth,
                                      hint="Off: only what the agent knows")
        self.show_curve = gui.add_checkbox("Show curve", view.show_curve)
        self.mode3d = gui.add_checkbox("3D view", view.mode_3d)
        self.btn_camera = gui.add_button("Reset camera")
        # Large grids (issue 22 §5): come closer and go with the agent (2D view).
        self.zoom = gui.add_dropdown("Zoom", [zoom_label(z) for z in ZOOMS],
                                     initial_value=zoom_label(view.camera_follow.zoom),
                                     hint="Show a part of the grid this many times larger "
                                          "(2D view)")
        self.follow = gui.add_checkbox("Follow the agent", view.camera_follow.follow,
                                       hint="Keep the view centred on the agent while it "
                                            "moves (2D view; use with Zoom)")
        self.scene_legend = gui.add_dropdown(
            "Legend in the scene", tuple(LEGEND_LABELS.values()),
            initial_value=LEGEND_LABELS[view.legend_mode],
            hint="Draw the legend beside the grid (2D view): by default where the window "
                 "is too short for the panel's legend; always, so that it is in every "
                 "screenshot and picture; or never")
        self.presentation = gui.add_checkbox(
            "Presentation mode", view.presentation,
            hint="For a projector: larger numbers, markers and type, high-contrast cells "
                 "(saved with the view settings)")
        # A 3D curve's voxels (issue 13); shown only while the curve is 3D.
        self.voxels_folder = gui.add_folder("3D voxels", visible=False)
        with self.voxels_folder:
            self.slice_on = gui.add_checkbox(
                "One layer", False, hint="Show only the layer at z, drawn as the 2D grid; "
                "clicks toggle its voxels and Shift+drag paints a box in it")
            self.slice_z = gui.add_slider("Layer z", 0, 15, 1, 0)
            # On at first: solid boxes hide the path and the agent inside the cube.
            self.xray = gui.add_checkbox("X-ray", view.xray, hint="Obstacles translucent, so "
                                         "the path and the agent show through them")
            self.show_free = gui.add_checkbox("Show free voxels", False)
        self.notice_md = gui.add_markdown("")
        on = ctx.on
        on(self.truth, "Ground truth", lambda e: view.set_show_truth(self.truth.value))
        on(self.show_curve, "Curve", lambda e: view.set_show_curve(self.show_curve.value))
        on(self.mode3d, "3D view", lambda e: self.set_3d(e.client))
        on(self.btn_camera, "Camera", lambda e: self.reset_camera(e.client), button=True)
        on(self.zoom, "Zoom", lambda e: view.set_zoom(parse_zoom(self.zoom.value)))
        on(self.follow, "Follow the agent", lambda e: view.set_follow(self.follow.value))
        on(self.scene_legend, "Legend in the scene",
           lambda e: view.set_legend_mode(LEGEND_OF_LABEL[self.scene_legend.value]))
        on(self.slice_on, "Layer", lambda e: self.apply_slice())
        on(self.slice_z, "Layer", lambda e: self.apply_slice())
        on(self.xray, "X-ray", lambda e: view.set_xray(self.xray.value))
        on(self.show_free, "Free voxels", lambda e: view.set_show_free(self.show_free.value))
        self._voxel_side = 0

    def state(self) -> ViewState:
        return ViewState(*(getattr(self, f).value for f in VIEW_FIELDS))

    def mirror(self, state: ViewState, client) -> None:
        """Show ``state`` (another tab's switches) in this tab: its controls and its view,
        as if its own user had set them (nothing is saved: the settings are the other
        tab's).  ``client``: this tab's, whose camera follows a 2D/3D switch."""
        was = self.state()
        for f in VIEW_FIELDS:
            h: Any = getattr(self, f)
            if h.value != getattr(state, f):
                h.value = getattr(state, f)  # a programmatic update: no callback acts on it
        view = self.view
        if state.truth != was.truth:
            view.set_show_truth(state.truth)
        if state.show_curve != was.show_curve:
            view.set_show_curve(state.show_curve)
        if state.mode3d != was.mode3d:
            self.set_3d(client)
        if state.zoom != was.zoom:
            view.set_zoom(parse_zoom(state.zoom))
        if state.follow != was.follow:
            view.set_follow(state.follow)
        if state.scene_legend != was.scene_legend:
            view.set_legend_mode(LEGEND_OF_LABEL[state.scene_legend])
        if (state.slice_on, state.slice_z) != (was.slice_on, was.slice_z):
            self.apply_slice()
        if state.xray != was.xray:
            view.set_xray(state.xray)
        if state.show_free != was.show_free:
            view.set_show_free(state.show_free)

    def reset_camera(self, client) -> None:
        """The whole grid again: zoom back to 1 and follow off, then this tab's camera."""
        if self.zoom.value != zoom_label(1):
            self.zoom.value = zoom_label(1)  # type: ignore[misc]
        if self.follow.value:
            self.follow.value = False  # type: ignore[misc]
        self.view.set_zoom(1)
        self.view.set_follow(False)
        self.view.apply_camera(client.camera)

    def apply_slice(self) -> None:
        self.view.set_slice(int(self.slice_z.value) if self.slice_on.value else None)

    def set_3d(self, client) -> None:
        self.view.set_3d(self.mode3d.value)
        self.view.apply_camera(None)  # new tabs
        if client is not None:
            self.view.apply_camera(client.camera)

    def sync(self, snap=None) -> None:
        """The 3D controls for a 3D curve, and the scene's notice (what it leaves out at
        this size), when it changed."""
        side = int(snap.side) if snap is not None and getattr(snap, "dim", 2) == 3 else 0
        if side != self._voxel_side:
            self._voxel_side = side
            self.voxels_folder.visible = side > 0
            self.mode3d.visible = side == 0  # a 3D curve is always drawn in 3D
            if side:
                self.slice_z.max = side - 1
                if self.slice_z.value > side - 1:
                    self.slice_z.value = side - 1  # type: ignore[misc]
                self.apply_slice()
        notice = self.view.notice
        if notice != self._last_notice:
            self._last_notice = notice
            self.notice_md.content = f"*{notice}*" if notice else ""
