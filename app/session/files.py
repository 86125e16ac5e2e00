"""Scenario files: the static scenarios, uploads (a scenario .json or a MovingAI .map), and
the current map written back as scenario JSON.

A file is read, parsed and rasterised without the controller's lock (a big one must not
stall the other tabs); only making the result the map takes the lock.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
from collections.abc import Iterator
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

from sfc_core.describe import CLIP_CHARS, clip
from sfc_core.layout import lattice_layout, mosaic_layout
from sfc_core.map import MapLayers, movingai_size
from sfc_core.mosaic import mosaic_shapes
from sfc_core.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
    scenario_from_movingai,
    scenario_from_ros,
    scenario_from_ros_file,
)

from .agents import MAX_AGENTS
from .inputs import UserError
from .mapstate import DrawnMap, MapState
from .regions import check_mosaic_size, mosaic_dict, mosaic_layers
from .voxels import is_3d

if TYPE_CHECKING:
    from .controller import Controller

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parent.parent.parent
STATIC_DIR = REPO / "static_scenarios"
DEFAULT_STATIC = "example1"
MAX_UPLOAD = 64 << 20

# Example 1 of the paper, used when static_scenarios/example1.json is missing.
BUILTIN_EXAMPLE1 = {
    "name": "Example 1: normal obstacles",
    "description": "The paper's Example 1 (Sec. V).",
    "curve": "hilbert",
    "iteration": 3,
    "start": 0,
    "obstacles": {"indices": [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]},
}


def state_from(sc: Scenario, origin: str | None = None) -> MapState:
    """The map state a scenario gives, drawn on its own lattice (all computed before
    anything is replaced)."""
    if sc.mosaic is not None:
        check_mosaic_size(sc.mosaic.regions, "scenario")
        try:
            layout = mosaic_layout(sc.mosaic)
        except ValueError as e:  # `sfc-viewer run` plans it; the viewer cannot draw it
            raise UserError(f"scenario: {e}; the viewer draws a mosaic on one lattice "
                            "(sfc-viewer run plans it all the same)") from None
        layers = mosaic_layers(layout, sc.blocked_mask(), mosaic_shapes(sc))
        return MapState(layout, layers, int(sc.start), sc.name, sc.description, None,
                        {}, False, origin)
    layout = lattice_layout(sc.curve, sc.iteration)
    full = np.zeros(layout.side * layout.side, dtype=bool)
    full[layout.flat] = sc.blocked_mask()
    layers = MapLayers.from_blocked(sc.obstacles.shapes, full.reshape(layout.side, layout.side))
    # Agent 0's given start is where the run starts (``sfc_core.run`` starts there too).
    starts = tuple(sc.starts)
    start = starts[0] if starts else int(sc.start)
    drawn = DrawnMap(layout.curve, layout.iteration, layers, start)
    spec = sc.spec  # not sc.to_dict(): that lists every blocked cell again, as Python ints
    timing = (spec.patience, spec.retry, spec.retries)
    dynamic = tuple(sc.to_dict().get("dynamic") or ()) if spec.dynamic else ()
    return MapState(layout, layers, start, sc.name, sc.description, drawn, {}, False, origin,
                    starts, dynamic, timing)


def import_note(name: str, content: bytes, sc: Scenario, state: MapState) -> str:
    """What a load did to the file's map, in one line for the notification: a MovingAI
    map's padding or cropping and a start moved off a blocked cell, e.g. "AR0607SR.map:
    60×46 placed on 64×64, 4 columns and 18 rows padded as blocked; start moved from 0
    (blocked) to 97 (5, 12)"; for a scenario file, its warnings."""
    if Path(name).suffix.lower() != ".map":
        return f"{name}: " + "; ".join(sc.warnings) if sc.warnings else ""
    h, w = movingai_size(content.decode("utf-8-sig"))  # the loader parsed the rows
    side = state.layout.side
    parts = []
    if (w, h) != (side, side):
        padded = [f"{side - w} column{'s' * (side - w != 1)}" if w < side else "",
                  f"{side - h} row{'s' * (side - h != 1)}" if h < side else ""]
        cropped = [f"{w - side} column{'s' * (w - side != 1)}" if w > side else "",
                   f"{h - side} row{'s' * (h - side != 1)}" if h > side else ""]
        where = f"{w}×{h} placed on {side}×{side}"
        for what, verb in ((padded, "padded as blocked"), (cropped, "cropped")):
            what = [x for x in what if x]
            if what:
                where += f", {' and '.join(what)} {verb}"
        parts.append(where)
    if state.start != 0:
        x, y = (int(v) for v in state.layout.cells[state.start])
        parts.append(f"start moved from 0 (blocked) to {state.start} ({x}, {y})")
    return f"{name}: " + "; ".join(parts) if parts else ""


def scenario_dict(state: MapState, *, lists: bool = True, agents: int = 1,
                  split: str = "balanced") -> dict:
    """The map as a scenario: shapes stay shapes (so a later iteration change re-rasterises
    them) unless a shape cell was erased by hand or covers the start, then every blocked
    cell.  With ``lists=False`` the cells stay an (k, 2) array, so the caller can turn them
    into lists (``with_lists``) after releasing the lock.  ``agents`` and ``split`` (the
    Agents and Split controls) and the state's starts are written when they say more than
    one agent from the start; a mosaic runs one agent in a file, so it has none of them."""
    layers, layout = state.layers, state.layout
    if layout.is_mosaic:
        return mosaic_dict(state)
    at_start = layout.flat[state.start]
    erased = (layers.hand < 0) & layers.shape_grid
    erased.ravel()[at_start] |= bool(layers.grid().ravel()[at_start])
    obstacles: dict[str, Any] = {}
    if layers.shapes and not erased.any():
        obstacles["shapes"] = [msgspec.to_builtins(shape) for shape in layers.shapes]
        extra = (layers.hand > 0) & ~layers.shape_grid
    else:
        extra = layers.grid()
        extra.ravel()[at_start] = False
    ys, xs = np.nonzero(extra)
    if len(xs):
        cells = np.stack([xs, ys], axis=1)
        obstacles["cells"] = cells.tolist() if lists else cells
    out: dict[str, Any] = {
        "name": state.name,
        "description": state.description,
        "curve": layout.curve,
        "iteration": layout.iteration,
        "start": state.start,
        "obstacles": obstacles,
    }
    if agents > 1:
        out["agents"] = int(agents)
    if split != "balanced":
        out["split"] = split
    starts = state.starts[:max(int(agents), 1)]
    if len(starts) > 1 or (starts and agents > 1):  # one start alone is "start"
        out["starts"] = [[int(v) for v in layout.cells[s]] for s in starts]
    # The entries are written for the drawn lattice: another lattice's file leaves them out.
    if state.dynamic and not state.derived:
        out["dynamic"] = [dict(e) for e in state.dynamic]
        for key, v in zip(("patience", "retry", "retries"), state.timing):
            if v is not None:
                out[key] = int(v)
    return out


def with_lists(d: dict) -> dict:
    """``d`` with a cells array (``scenario_dict(lists=False)``) turned into lists."""
    if "obstacles" not in d:
        return d
    cells = d["obstacles"].get("cells")
    if isinstance(cells, np.ndarray):
        d["obstacles"]["cells"] = cells.tolist()
    return d


ROS_YAML = (".yaml", ".yml")
ROS_IMAGES = (".pgm", ".png")


def pair_scenario(yaml_name: str, yaml_bytes: bytes, image: bytes, curve: str) -> Scenario:
    """The scenario of an uploaded ROS yaml and image; ScenarioError -> UserError."""
    try:
        return scenario_from_ros(yaml_bytes.decode("utf-8-sig"), image,
                                 Path(yaml_name).stem or "map", curve=curve,
                                 yaml_name=yaml_name)
    except ScenarioError as e:
        raise UserError(f"upload {yaml_name}: {e}") from None


class Files:
    """Loads and saves scenarios for the controller."""

    def __init__(self, ctl: Controller, static_dir: Path) -> None:
        self.ctl = ctl
        self.static_dir = Path(static_dir)
        # A ROS map comes as two uploads, the yaml and its image, in either order: the one
        # waiting for the other, by file name (the newest of each kind only), per tab: a
        # tab's half never pairs with another tab's.
        self._ros_yaml: dict[object, tuple[str, bytes]] = {}
        self._ros_image: dict[object, tuple[str, bytes]] = {}
        self._ros_lock = threading.Lock()

    def default_scenario(self) -> Scenario:
        path = self.static_dir / f"{DEFAULT_STATIC}.json"
        try:
            return load_scenario(path)
        except ScenarioError as e:
            log.warning("default scenario %s unusable (%s); using the built-in Example 1", path, e)
            return parse_scenario(msgspec.json.encode(BUILTIN_EXAMPLE1))

    def parse_file(self, filename: str, content: bytes, base_dir: Path, action: str,
                   trusted: bool, curve: str = "hilbert") -> Scenario:
        """Scenario from a .json or .map file's bytes; ScenarioError -> UserError."""
        name = Path(filename).name
        suffix = Path(name).suffix.lower()
        try:
            if suffix == ".map":
                try:
                    text = content.decode("utf-8-sig")
                except UnicodeDecodeError as e:
                    raise UserError(
                        f"{action}: {name} is not UTF-8 text (byte {e.start})") from None
                return scenario_from_movingai(text, Path(name).stem or "map", curve=curve)
            if suffix in ROS_YAML and trusted:  # --scenario floor.yaml: its image beside it
                return scenario_from_ros_file(base_dir / name, curve=curve)
            if suffix == ".json":
                # An uploaded scenario may name maps only inside static_scenarios/: checked
                # on the decoded scenario, by the loader itself.
                return parse_scenario(content, base_dir,
                                      confine=None if trusted else self.static_dir)
        except ScenarioError as e:
            message = str(e) if trusted else self.without_server_paths(str(e))
            raise UserError(f"{action} {name}: {message}") from None
        raise UserError(f"{action}: {clip(name)} is neither a scenario .json nor a MovingAI "
                        ".map")

    def without_server_paths(self, message: str) -> str:
        """A message for a tab, with no absolute path of the server's in it: the static
        folder's files are named from inside it (``'maps/x.yaml' is a FIFO``); a path the
        upload itself gave is its own words, shown as given."""
        for root in (self.static_dir, self.static_dir.resolve(), REPO):
            for prefix in (f"'{root}{os.sep}", f"{root}{os.sep}"):
                message = message.replace(prefix, "'" if prefix.startswith("'") else "")
        return message

    def install(self, sc: Scenario, origin: str | None = None) -> None:
        """Make ``sc`` the scenario, drawn where it says, run by the agents it says (under
        the lock).  A 3D scenario shows its voxels over the 2D map, which is kept (at
        start-up, the default scenario's)."""
        if is_3d(sc.curve):
            if self.ctl.maps.layout is None:
                self.install(self.default_scenario(), DEFAULT_STATIC)
            with self.agents_of(sc, "scenario"):
                self.ctl.voxels.load(sc, origin)
            return
        state = state_from(sc, origin)
        with self.agents_of(sc, "scenario"):
            self.ctl.maps.install(state, sc.warnings)

    @contextlib.contextmanager
    def agents_of(self, sc: Scenario, action: str) -> Iterator[str]:
        """The Agents and Split controls set to the scenario's ``agents`` and ``split`` for
        what the block installs, and put back if it raises; yields what changed, for the
        load's note ("" when nothing).  UserError naming the field, before anything
        changes, when the viewer cannot run that many."""
        ctl = self.ctl
        k, split = sc.agents, sc.split
        if k > MAX_AGENTS:
            raise UserError(f"{action}: agents: {k} agents; the viewer runs 1..{MAX_AGENTS} "
                            f"(sfc-viewer run takes up to 64)")
        if k > 1 and ctl.maps.layout is not None:  # at start-up: the default rule
            try:
                ctl.check_several(k, "agents")
            except UserError as e:
                raise UserError(f"{action}: {e}") from None
        old = ctl.team_choice
        ctl.set_team_choice(k, split)
        try:
            changed = [f"Agents {old[0]} -> {k}"] if k != old[0] else []
            if split != old[1]:
                changed.append(f"split {old[1]} -> {split}")
            yield ", ".join(changed)
        except BaseException:
            ctl.set_team_choice(*old)
            raise

    def static_names(self) -> list[str]:
        try:
            return sorted(p.stem for p in self.static_dir.glob("*.json") if p.is_file())
        except OSError:
            return []

    def load_static(self, name: Any) -> str:
        """See ``Controller.load_static``."""
        with self.ctl.lock:
            names = self.static_names()
        if not isinstance(name, str) or name not in names:
            raise UserError(f"load: no static scenario {name!r}; choose one of {', '.join(names)}")
        path = self.static_dir / f"{name}.json"
        try:
            sc = load_scenario(path)
        except ScenarioError as e:
            raise UserError(f"load {name}: {e}") from None
        if is_3d(sc.curve):
            return self._install_voxels(sc, f"load {name}", f"{name}.json", name)
        state = state_from(sc, name)
        return self._install_loaded(state, sc, f"load {name}", f"{name}.json", b"")

    def forget(self, owner: object) -> None:
        """Drop the ROS halves ``owner`` left waiting."""
        with self._ros_lock:
            self._ros_yaml.pop(owner, None)
            self._ros_image.pop(owner, None)

    def load_upload(self, filename: Any, content: Any, owner: object = None) -> str:
        """See ``Controller.load_upload``."""
        if not isinstance(filename, str) or not filename:
            raise UserError("upload: the file has no name")
        if isinstance(content, (bytearray, memoryview)):
            content = bytes(content)
        if not isinstance(content, bytes):
            raise UserError(f"upload: expected the file's bytes, got {type(content).__name__}")
        if len(content) > MAX_UPLOAD:
            raise UserError(f"upload: {Path(filename).name} is larger than {MAX_UPLOAD >> 20} MB")
        if not content.strip():
            raise UserError(f"upload: {Path(filename).name} is empty")
        with self.ctl.lock:
            curve = self.ctl.maps.layout.curve  # a .map goes on the curve in use
        if Path(filename).suffix.lower() in ROS_YAML + ROS_IMAGES:
            pair = self._ros_pair(Path(filename).name, content, owner)
            if isinstance(pair, str):
                return pair  # the other half is still to come
            sc = pair_scenario(*pair, curve)  # a bad half stays to be replaced
            self.forget(owner)
            state = state_from(sc, None)
            return self._install_loaded(state, sc, f"upload {pair[0]}", pair[0], b"")
        sc = self.parse_file(filename, content, self.static_dir, "upload", trusted=False,
                             curve=curve)
        name = Path(filename).name
        if is_3d(sc.curve):
            return self._install_voxels(sc, f"upload {name}", name, None)
        state = state_from(sc, None)
        return self._install_loaded(state, sc, f"upload {name}", name, content)

    def _install_voxels(self, sc: Scenario, label: str, shown: str,
                        origin: str | None) -> str:
        """A 3D scenario's load: its voxels are shown, the 2D map is kept as it was (the
        curve dropdown's 2D curves give it back).  Returns the load's note."""
        ctl = self.ctl
        note = f"{shown}: " + "; ".join(sc.warnings) if sc.warnings else ""
        before_version = ctl.version
        try:
            with ctl.lock:
                with self.agents_of(sc, label) as changed:
                    ctl.voxels.load(sc, origin)
                if changed:
                    note = "; ".join(x for x in (note, f"{shown}: {changed} (the file's)")
                                     if x)
                return note
        finally:
            if ctl.version != before_version:
                ctl.notify()

    def _ros_pair(self, name: str, content: bytes,
                  owner: object = None) -> tuple[str, bytes, bytes] | str:
        """(yaml name, yaml bytes, image bytes) once both halves of a ROS map are here from
        ``owner``, or the note that asks for the missing one."""
        from sfc_core.map.ros import parse_ros_yaml

        if Path(name).suffix.lower() in ROS_YAML:
            try:
                meta = parse_ros_yaml(content.decode("utf-8-sig"), name)
            except UnicodeDecodeError as e:
                raise UserError(f"upload: {name} is not UTF-8 text (byte {e.start})") from None
            except ValueError as e:
                raise UserError(f"upload {e}") from None
            wanted = PurePosixPath(meta.image.replace("\\", "/")).name
            with self._ros_lock:
                image = self._ros_image.get(owner)
                self._ros_yaml[owner] = (name, content)
            if image is not None and image[0] == wanted:
                return name, content, image[1]
            return f"{name}: now upload its image, {wanted[:CLIP_CHARS]}"
        with self._ros_lock:
            self._ros_image[owner] = (name, content)
            pending = self._ros_yaml.get(owner)
        if pending is not None:
            meta = parse_ros_yaml(pending[1].decode("utf-8-sig"), pending[0])
            if PurePosixPath(meta.image.replace("\\", "/")).name == name:
                return pending[0], pending[1], content
            return (f"{name}: {pending[0]} names the image {clip(meta.image)}, not {name}; "
                    "upload that image, or the yaml that names this one")
        return f"{name}: now upload the ROS map .yaml that names it"

    def _install_loaded(self, state: MapState, sc: Scenario, label: str, shown: str,
                        content: bytes) -> str:
        """The lock's part of a load: the state (computed without it) becomes the map."""
        ctl = self.ctl
        note = import_note(shown, content, sc, state)  # without the lock: it parses
        before_version = ctl.version
        try:
            with ctl.lock:
                before = ctl.maps.capture()
                with self.agents_of(sc, label) as changed:
                    ctl.maps.install(state, sc.warnings)
                ctl.maps.remember(before, label)  # which drops the restored-session offer
                if changed:  # the file's agents replace the controls' (the run says so)
                    note = "; ".join(x for x in (note, f"{shown}: {changed} (the file's)")
                                     if x)
                return note
        finally:
            if ctl.version != before_version:
                ctl.notify()

    def start_fresh(self) -> None:
        """Leave the restored session for the default scenario (undoable, like a load)."""
        maps = self.ctl.maps
        before = maps.capture()
        self.install(self.default_scenario(), DEFAULT_STATIC)
        maps.remember(before, f"load {DEFAULT_STATIC}")  # which drops the restored offer

    def scenario_json(self) -> bytes:
        """The current map as scenario JSON (validated: it loads back to the same map)."""
        with self.ctl.lock:
            if self.ctl.voxels.active:
                d = self.ctl.voxels.scenario_dict(lists=False)
            else:
                d = scenario_dict(self.ctl.maps.capture(), lists=False,
                                  agents=self.ctl.agents, split=self.ctl.split)
        return parse_scenario(msgspec.json.encode(with_lists(d))).to_json()
