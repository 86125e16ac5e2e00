"""The Files tab: load a static scenario or upload one, download the scenario, the run and
the path, and save a picture of the canvas."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..scene.png import encode_rgba_png
from ..upload_limits import uploaded_file
from ..session import UserError
from ..session.trajectory import trajectory_csv, trajectory_json
from .cases_gallery import CasesGallery
from .common import TabContext
from .record_button import RecordButton
from .share_button import ShareButton

if TYPE_CHECKING:
    from viser import GuiButtonHandle, GuiDropdownHandle, GuiUploadButtonHandle

# viser 1.1 defines GuiInputHandle.value's setter apart from its getter, so mypy reads the
# property as read-only: each ``handle.value = ...`` here carries ``# type: ignore[misc]``.
CURRENT_MAP = "(the map shown)"  # the Scenario dropdown when the map is no static one as is


class FilesTab:
    """The Files tab's controls (built inside the tab's context) and what they do."""

    static: GuiDropdownHandle[str]
    btn_load: GuiButtonHandle
    upload: GuiUploadButtonHandle
    btn_dl_scenario: GuiButtonHandle
    btn_dl_run: GuiButtonHandle
    btn_dl_csv: GuiButtonHandle
    btn_dl_traj_csv: GuiButtonHandle
    btn_dl_traj_json: GuiButtonHandle
    btn_dl_png: GuiButtonHandle

    def __init__(self, ctx: TabContext) -> None:
        self.ctx = ctx
        self.controller = c = ctx.controller
        gui = ctx.gui
        names = tuple(c.static_names()) or ("(none)",)
        self.static_names = names
        # It shows the scenario loaded while the map is that scenario as is, and
        # CURRENT_MAP once it is edited or uploaded, so choosing any scenario loads it.
        self.static = gui.add_dropdown("Scenario", (CURRENT_MAP, *names),
                                       initial_value=CURRENT_MAP)
        self.btn_load = gui.add_button("Load scenario")
        self.upload = gui.add_upload_button(
            "Upload scenario (.json / .map)",
            mime_type=".json,.map,.yaml,.yml,.pgm,.png,application/json,text/plain",
            hint="a scenario .json, a MovingAI .map, or a ROS map: its .yaml and its image "
            "(.pgm / .png), one after the other")
        self.btn_dl_scenario = gui.add_button("Download scenario JSON")
        self.btn_dl_run = gui.add_button("Download run JSON")
        self.btn_dl_csv = gui.add_button("Download path CSV")
        self.btn_dl_traj_csv = gui.add_button(
            "Download trajectory CSV", hint="The smoothed path (Run tab, Trajectory) at the "
            "cursor: x, y, heading, curvature, s per sample")
        self.btn_dl_traj_json = gui.add_button(
            "Download trajectory JSON", hint="As sfc-viewer smooth --json: samples, "
            "certificate, fallbacks")
        self.btn_dl_png = gui.add_button("Save picture (PNG)")
        self.recorder = RecordButton(ctx)
        self.sharer = ShareButton(ctx)  # one HTML replay (issue 23)
        self.cases = CasesGallery(ctx)  # Save as test case, the gallery (issue 30)
        self._wire()

    def _wire(self) -> None:
        c = self.controller
        on = self.ctx.on
        on(self.static, "Scenario", lambda e: self.load_static(e.client, chosen=True))
        on(self.btn_load, "Scenario", lambda e: self.load_static(e.client), button=True)
        on(self.btn_dl_scenario, "Download",
           lambda e: self.download(e.client, "scenario.json", c.scenario_json()), button=True)
        on(self.btn_dl_run, "Download",
           lambda e: self.download(e.client, "run.json", c.run_json()), button=True)
        on(self.btn_dl_csv, "Download",
           lambda e: self.download(e.client, "path.csv", c.path_csv()), button=True)
        on(self.btn_dl_traj_csv, "Download",
           lambda e: self.download(e.client, "trajectory.csv",
                                   trajectory_csv(self.trajectory_now())), button=True)
        on(self.btn_dl_traj_json, "Download",
           lambda e: self.download(e.client, "trajectory.json",
                                   trajectory_json(self.trajectory_now())), button=True)
        on(self.btn_dl_png, "Picture", lambda e: self.picture(e.client), button=True)

        @self.upload.on_upload
        def _(event) -> None:
            if event.client is None:
                return
            f = uploaded_file(event)  # this tab's file: the button's value is every tab's
            self.ctx.guard("Upload", lambda: self.upload_file(event.client, f.name, f.content),
                           event.client, wait=True)  # a file is not a click: it waits its turn

    def sync(self, snap) -> None:
        """The Scenario dropdown: the static scenario the map was loaded from, while it is
        unedited (``snap.edited``, which Undo restores with the map); CURRENT_MAP after an
        edit or an upload."""
        name = snap.static_name
        pristine = bool(name) and name in self.static_names and not snap.edited
        options = self.static_names if pristine else (CURRENT_MAP, *self.static_names)
        if tuple(self.static.options) != options:
            self.static.options = options
        self.static.value = name if pristine else CURRENT_MAP  # type: ignore[misc]

    def trajectory_now(self):
        """The trajectory of the run at the cursor with the Trajectory settings (drawn or
        not)."""
        return self.ctx.view.trajectory.overlay.current(self.controller.snapshot())

    def load_static(self, client=None, chosen: bool = False) -> None:
        """Load the dropdown's scenario: on choosing one (``chosen``), or on Load."""
        name = self.static.value
        if name == "(none)":
            raise UserError("scenario: there are no static scenarios")
        if name == CURRENT_MAP:
            if chosen:
                return  # the map shown is already this
            raise UserError("scenario: choose one of the scenarios to load")
        self.ctx.stop_run()
        note = self.controller.load_static(name)
        if note:
            self.ctx.notify(client, "Load", note, color="yellow", error=False)

    def upload_file(self, client, name: str, content: bytes) -> None:
        self.ctx.stop_run()
        # A ROS map's yaml and image pair up within the tab that sent them.
        owner = getattr(client, "client_id", None)
        note = self.controller.load_upload(name, content, owner=owner)
        # viser's own "File uploaded successfully." is hidden (NOTICE_STYLE): this is the
        # one word on how the upload went, the red error being the other.
        if note:
            self.ctx.notify(client, "Upload", note, color="yellow", error=False)
        else:
            self.ctx.notify(client, "Upload", f"loaded {name}", color="green", error=False)

    def download(self, client, filename: str, content: bytes) -> None:
        client.send_file_download(filename, content, save_immediately=True)

    def picture(self, client) -> None:
        cam = client.camera
        h = int(min(max(cam.image_height or 720, 64), 2160))
        w = int(min(max(cam.image_width or 1280, 64), 3840))
        rgba = client.get_render(h, w, transport_format="png", timeout=30.0)
        client.send_file_download("sfc-viewer.png", encode_rgba_png(rgba), save_immediately=True)
