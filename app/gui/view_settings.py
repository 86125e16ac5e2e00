"""The view settings (the View tab's switches: ground truth, the curve, 3D, presentation
mode, the 2D camera's zoom and follow, the legend in the scene), kept beside the autosave
as ``view.json`` so that the next start opens the viewer as it was left: a projector's
presentation mode stays on, and a 1024 x 1024 map opens zoomed in on the agent.

A missing, unreadable or malformed file is ignored (the defaults apply, with one line in the
log); a write that fails is logged and never stops the viewer.  Without an autosave file
(``$SFC_VIEWER_AUTOSAVE`` off, or tests) the settings live for the session only."""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import msgspec

from sfc_core.scenario import atomic_write

from ..scene.follow import ZOOMS
from ..scene.scene_legend import LEGEND_AUTO, LEGEND_MODES

log = logging.getLogger("sfc_viewer")

FILE_NAME = "view.json"


@dataclass(frozen=True)
class ViewSettings:
    show_truth: bool = True
    show_curve: bool = True
    mode_3d: bool = False
    presentation: bool = False  # larger numbers, markers and type; high contrast
    zoom: int = 1  # the 2D view shows 1/zoom of the grid's side (app.scene.follow.ZOOMS)
    follow: bool = False  # the 2D view keeps the agent centred
    scene_legend: str = LEGEND_AUTO  # the legend in the scene: auto, on or off


def _valid(name: str, value: object) -> bool:
    """Whether ``value`` is one the field ``name`` can take (a bad one is left out)."""
    if name == "zoom":
        return type(value) is int and value in ZOOMS
    if name == "scene_legend":
        return value in LEGEND_MODES
    return isinstance(value, bool)


class ViewSettingsStore:
    """Reads and writes ``view.json`` next to the autosave (``path=None``: memory only)."""

    def __init__(self, autosave_path: Path | None) -> None:
        self.path = None if autosave_path is None else Path(autosave_path).with_name(FILE_NAME)
        self.settings = self._read()

    def _read(self) -> ViewSettings:
        if self.path is None or not self.path.exists():
            return ViewSettings()
        from sfc_core.map.files import read_file

        try:  # the project's reader: a FIFO or a device here must not hang the viewer
            raw = msgspec.json.decode(read_file(self.path, "view settings",
                                                max_bytes=1 << 20))
        except (OSError, ValueError, msgspec.DecodeError) as exc:
            log.warning("view settings: %s is unreadable (%s); using the defaults",
                        self.path, exc)
            return ViewSettings()
        if not isinstance(raw, dict):
            log.warning("view settings: %s is not an object; using the defaults", self.path)
            return ViewSettings()
        known = {f.name for f in fields(ViewSettings)}
        good = {k: v for k, v in raw.items() if k in known and _valid(k, v)}
        bad = sorted(k for k in raw if k in known and k not in good)
        if bad:
            log.warning("view settings: %s has bad values for %s; those use the defaults",
                        self.path, ", ".join(bad))
        return ViewSettings(**good)

    def update(self, **changes: object) -> ViewSettings:
        for k, v in changes.items():
            if not _valid(k, v):
                raise ValueError(f"view settings: {k}={v!r} is not a value it can take")
        new = replace(self.settings, **changes)  # type: ignore[arg-type]
        if new != self.settings:
            self.settings = new
            self._write()
        return new

    def _write(self) -> None:
        if self.path is None:
            return
        try:
            atomic_write(self.path, msgspec.json.encode(asdict(self.settings)))
        except OSError as exc:
            log.warning("view settings: cannot write %s: %s", self.path, exc)
