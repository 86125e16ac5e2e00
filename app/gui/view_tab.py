"""The View tab: ground truth on or off, the curve, 2D or 3D, the camera, and what the
scene leaves out at this size."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .common import TabContext

if TYPE_CHECKING:
    from viser import GuiButtonHandle, GuiCheckboxHandle, GuiMarkdownHandle


class ViewTab:
    """The View tab's controls (built inside the tab's context) and what they do."""

    truth: GuiCheckboxHandle
    show_curve: GuiCheckboxHandle
    mode3d: GuiCheckboxHandle
    btn_camera: GuiButtonHandle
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
        self.notice_md = gui.add_markdown("")
        on = ctx.on
        on(self.truth, "Ground truth", lambda e: view.set_show_truth(self.truth.value))
        on(self.show_curve, "Curve", lambda e: view.set_show_curve(self.show_curve.value))
        on(self.mode3d, "3D view", lambda e: self.set_3d(e.client))
        on(self.btn_camera, "Camera", lambda e: view.apply_camera(e.client.camera),
           button=True)

    def set_3d(self, client) -> None:
        self.view.set_3d(self.mode3d.value)
        self.view.apply_camera(None)  # new tabs
        if client is not None:
            self.view.apply_camera(client.camera)

    def sync(self) -> None:
        """The scene's notice (what it leaves out at this size), when it changed."""
        notice = self.view.notice
        if notice != self._last_notice:
            self._last_notice = notice
            self.notice_md.content = f"*{notice}*" if notice else ""
