"""Test cases in the viewer (issue 30): the current map saved with an ``expect`` made from its
run, and a folder of cases shown as a gallery (a thumbnail of each map and its path, its
name, pass or fail once checked).

Everything here is the pipeline's: the run is ``sfc_core``'s (``sfc_core.case.measure``,
the very run ``sfc-viewer check`` makes), the check is ``sfc_core.experiments.check``'s.
The Files tab (``app.gui.cases_gallery``) only shows what this module returns.

The cases folder is ``$SFC_VIEWER_CASES``, else ``~/.sfc-viewer/cases`` (beside the
autosave); it is the server's, never a path a browser names.
"""

from __future__ import annotations

import base64
import json
import os
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.case import measure
from sfc_core.expect import KINDS, OVERRIDES, expect_from_values
from sfc_core.experiments.check import find_cases, run_case
from sfc_core.scenario import Scenario, ScenarioError, load_scenario, parse_scenario, save_scenario

from ..scene.png import encode_rgba_png
from .inputs import UserError

if TYPE_CHECKING:
    from .controller import Controller

CASES_ENV = "SFC_VIEWER_CASES"
MAX_SHOWN = 48  # cards in the gallery; the rest are counted
THUMB = 96  # px: a thumbnail's side
MAX_THUMB_CELLS = 1 << 20  # a bigger map is drawn without its path
BASE_KEYS = ["coverage", "moves", "revisits", "detected", "undetected", "finished",
             "reachable"]
_NAME = re.compile(r"[^A-Za-z0-9_-]+")


def default_cases_dir() -> Path:
    env = os.environ.get(CASES_ENV)
    return Path(env).expanduser() if env else Path.home() / ".sfc-viewer" / "cases"


def file_stem(name: str) -> str:
    """A case's file name from its name: letters, digits, ``-`` and ``_`` (``Example 1:
    normal`` -> ``Example_1_normal``), at most 64, never empty or hidden."""
    stem = _NAME.sub("_", name.strip()).strip("_")[:64]
    return stem or "case"


def keys_for(sc: Scenario, agents: int) -> list[str]:
    """The bounds a saved case holds: the coverage, the cost and the counts; a team's or a
    changing map's makespan, and on a changing map the cells never free when sensed."""
    keys = list(BASE_KEYS)
    if agents > 1 or sc.dynamic:
        keys.append("makespan")
    if sc.dynamic:
        keys.append("never_free_when_sensed")
    return [k for k in KINDS if k in keys]


def case_document(scenario_json: bytes, strategy: str, margin: float, name: str
                  ) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the case file, the run's values): the map as scenario JSON named ``name``, with an
    ``expect`` its own run meets with ``margin`` (a share: 0.05 is 5 %) of slack.  The run
    is made as ``check`` will make it, with ``strategy`` as an override unless it is the
    paper's.  UserError naming the field on a bad margin."""
    doc = json.loads(scenario_json)
    doc["name"] = name
    overrides = {"strategy": strategy} if strategy != "paper" else {}
    try:
        probe = parse_scenario(json.dumps({**doc, "expect": {**overrides, "finished": True}}))
        values, _ = measure(probe, keys_for(probe, probe.agents))
        expect = {**overrides, **expect_from_values(values, margin,
                                                    keys=keys_for(probe, probe.agents))}
        parse_scenario(json.dumps({**doc, "expect": expect}))  # the file loads as written
    except ValueError as e:  # ScenarioError is one; a margin out of range is the other
        message = str(e)
        raise UserError(f"save as test case: {message}") from None
    return {**doc, "expect": expect}, values


def save_case(folder: Path, doc: dict[str, Any]) -> Path:
    """Write the case atomically as ``folder/<name>.json``; an existing file is never
    overwritten (``-2``, ``-3``, ... are added)."""
    stem = file_stem(doc.get("name", "case"))
    path = folder / f"{stem}.json"
    n = 2
    while path.exists():
        path = folder / f"{stem}-{n}.json"
        n += 1
    try:
        folder.mkdir(parents=True, exist_ok=True)
        return save_scenario(doc, path)
    except OSError as e:
        raise UserError(f"save as test case: cannot write in {folder}: {e.strerror}") from None
    except ScenarioError as e:
        raise UserError(f"save as test case: {e}") from None


# --------------------------------------------------------------------------- thumbnails


def _paths(result) -> list[np.ndarray]:
    planner = result.planner
    if hasattr(planner, "k"):  # a team: each agent's path
        return [np.asarray(planner.path(i)) for i in range(planner.k)]
    return [np.asarray(getattr(result, "path", None) if getattr(result, "path", None)
                       is not None else planner.path)]


PATH_COLOURS = np.array([[31, 119, 180], [214, 39, 40], [44, 160, 44], [148, 103, 189],
                         [255, 127, 14], [23, 190, 207]], np.uint8)


def thumbnail(sc: Scenario, result=None) -> np.ndarray:
    """(THUMB, THUMB, 4) RGBA: the map (blocked cells dark, free light) and each agent's path
    through the cell centres, as the viewer draws them (row 0 at the top, y up).  A 3D map
    is seen from above (a column is dark when any voxel of it is blocked)."""
    img = np.full((THUMB, THUMB, 4), 255, np.uint8)
    graph_cells = np.asarray(sc.cells())
    blocked = sc.blocked_mask()
    if sc.mosaic is not None:
        centres = np.asarray(sc.mosaic.graph.centres)[:, :2]
        areas = np.asarray(sc.mosaic.graph.areas)
        half = np.sqrt(areas) / 2
        for i in np.flatnonzero(blocked)[:65536]:
            x0, y0 = ((centres[i] - half[i]) * THUMB).astype(int)
            x1, y1 = np.ceil((centres[i] + half[i]) * THUMB).astype(int)
            img[THUMB - y1:THUMB - y0, x0:x1, :3] = 60
    else:
        xy = graph_cells[:, :2]
        side = int(xy.max()) + 1
        dense = np.zeros((side, side), bool)
        np.logical_or.at(dense, (xy[:, 1], xy[:, 0]), blocked)
        # pixel -> cell, so any side fits THUMB (a big map is sampled)
        idx = (np.arange(THUMB) * side) // THUMB
        grid = dense[idx][:, idx][::-1]
        img[grid, :3] = 60
        centres = (xy + 0.5) / side
    if result is None or len(blocked) > MAX_THUMB_CELLS:
        return img
    for a, path in enumerate(_paths(result)):
        if len(path) < 2:
            continue
        pts = centres[path] * THUMB
        step_px = float(np.abs(np.diff(pts, axis=0)).max())  # the longest step, in pixels
        per_step = int(min(np.ceil(step_px) + 1, THUMB))
        thick = THUMB / np.sqrt(len(centres)) >= 6  # a small grid: a 2-pixel line
        steps = np.linspace(0.0, 1.0, per_step + 1)[:-1]
        seg = (pts[:-1, None, :] * (1 - steps[None, :, None])
               + pts[1:, None, :] * steps[None, :, None])
        allp = np.concatenate([seg.reshape(-1, 2), pts[-1:]])
        px = np.clip(allp[:, 0].astype(int), 0, THUMB - 1)
        py = np.clip(THUMB - 1 - allp[:, 1].astype(int), 0, THUMB - 1)
        colour = PATH_COLOURS[a % len(PATH_COLOURS)]
        img[py, px, :3] = colour
        if thick:
            img[py, np.minimum(px + 1, THUMB - 1), :3] = colour
            img[np.maximum(py - 1, 0), px, :3] = colour
    return img


def thumbnail_uri(img: np.ndarray) -> str:
    return "data:image/png;base64," + base64.b64encode(encode_rgba_png(img)).decode()


# --------------------------------------------------------------------------- the gallery


@dataclass
class Case:
    """One card of the gallery."""

    path: Path
    name: str
    thumb: str  # a data: URI of the PNG thumbnail
    error: str | None = None  # the file does not load
    status: str | None = None  # pass / fail / error once checked
    detail: str = ""  # the failed bounds, or the error

    @property
    def has_expect(self) -> bool:
        return self.error is None


_BLANK = thumbnail_uri(np.full((THUMB, THUMB, 4), 230, np.uint8))


class CaseGallery:
    """The cases of a folder (the saved cases, or the shipped scenarios), thumbnails cached
    by file and modification time, and the last check's result of each."""

    def __init__(self, folder: Path | None = None) -> None:
        self.folder = Path(folder) if folder is not None else default_cases_dir()
        self._thumbs: dict[tuple[str, int, int], tuple[str, str]] = {}
        self._status: dict[str, tuple[str, str]] = {}
        self._preview: dict[tuple[int, str], tuple[dict, dict, list[str]]] = {}
        self.lock = threading.Lock()

    def has_cases(self, folder: Path) -> bool:
        return folder.is_dir() and bool(find_cases([folder]).cases)

    def cases(self, folder: Path) -> tuple[list[Case], int]:
        """(the cards, how many cases the folder holds in all) for ``folder``: every JSON
        file with an ``expect`` under it, in the order ``check`` runs them."""
        if not folder.is_dir():
            return [], 0
        found = find_cases([folder])
        out = []
        for path in found.cases[:MAX_SHOWN]:
            out.append(self._card(path))
        return out, len(found.cases)

    def _card(self, path: Path) -> Case:
        try:
            st = path.stat()
            key = (str(path), st.st_mtime_ns, st.st_size)
        except OSError as e:
            return Case(path, path.stem, _BLANK, f"{path.name}: {e.strerror}")
        with self.lock:
            cached = self._thumbs.get(key)
        error = None
        if cached is None:
            try:
                sc = load_scenario(path)
                if sc.spec.expect is None:
                    raise ScenarioError("expect: the scenario has none")
                from sfc_core.scenario import target_scenario
                from sfc_core.run import run_scenario

                target = target_scenario(sc)
                strategy = sc.spec.expect.strategy or "paper"
                result = run_scenario(target, strategy=strategy)
                cached = (sc.name, thumbnail_uri(thumbnail(target, result)))
            except (ScenarioError, ValueError) as e:
                cached, error = (path.stem, _BLANK), str(e)
            with self.lock:
                self._thumbs[key] = cached
        status, detail = self._status.get(str(path), (None, ""))
        if error is not None:
            status, detail = "error", error
        return Case(path, cached[0], cached[1], error, status, detail)

    def check(self, folder: Path, on_row: Callable[[dict[str, Any]], None] | None = None
              ) -> list[dict[str, Any]]:
        """Check every case of ``folder`` as ``sfc-viewer check`` does (in this process, one
        after the other: the viewer's kernels are loaded already)."""
        rows = []
        for path in find_cases([folder]).cases:
            row = run_case(str(path))
            if row["status"] == "fail":
                detail = "; ".join(f"{b['key']} {b['value']} (expected {b['text']})"
                                   for b in row["bounds"] if not b["passed"])
            elif row["status"] == "error":
                detail = row["error"] or ""
            else:
                detail = ", ".join(f"{b['key']} {b['value']}" for b in row["bounds"][:3])
            with self.lock:
                self._status[str(path)] = (row["status"], detail)
            rows.append(row)
            if on_row:
                on_row(row)
        return rows

    def preview(self, controller: Controller, margin: float) -> tuple[dict, dict]:
        """(the run's values, the ``expect`` a save would write) for the map on screen with
        ``margin``; the run is made once per map and strategy (cached), a new margin only
        widens its bounds again."""
        content = controller.scenario_json()
        key = (hash(content), controller.strategy)
        with self.lock:
            cached = self._preview.get(key)
        if cached is None:
            doc, values = case_document(content, controller.strategy, 0.0, "preview")
            cached = (values, {k: v for k, v in doc["expect"].items() if k in OVERRIDES},
                      [k for k in doc["expect"] if k in KINDS])
            with self.lock:
                self._preview = {key: cached}  # the last map only
        values, overrides, keys = cached
        try:
            expect = {**overrides, **expect_from_values(values, margin, keys=keys)}
        except ValueError as e:
            raise UserError(f"save as test case: {e}") from None
        return values, expect

    def save_current(self, controller: Controller, name: str, margin: float) -> tuple[Path,
                                                                                       dict]:
        """The map on screen saved as a case in the cases folder; returns (its path, its
        expect)."""
        if not isinstance(name, str) or not name.strip():
            raise UserError("case name: give the case a name")
        if len(name) > 200:
            raise UserError(f"case name: {len(name)} characters; 200 at most")
        content = controller.scenario_json()
        doc, _ = case_document(content, controller.strategy, margin, name.strip())
        path = save_case(self.folder, doc)
        return path, doc["expect"]
