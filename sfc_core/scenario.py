"""Scenario files: the JSON contract, its validation, and atomic saving.

A scenario is the curve, its iteration, the start waypoint and the obstacles::

    {"name": "...", "description": "...", "curve": "hilbert", "iteration": 3, "start": 0,
     "obstacles": {"indices": [...], "cells": [[x, y], ...], "shapes": [...],
                   "random": {"fraction": 0.1, "seed": 7}, "map": "relative/path.map"}}

The curve says whether the scenario is 2D or 3D (``get_curve(curve).dim``): on a 3D curve
cells are ``[x, y, z]``, shapes are the unit cube's (box, sphere, cylinder) and ``floors``
stacks MovingAI maps as its layers; a field of the other dimension is refused by name.

Optional keys add several agents (``agents``, ``starts``, ``split``) and a map that changes
with time (``dynamic``, ``patience``, ``retry``, ``retries``; see ``sfc_core.map.dynamic``);
each is left out of a saved file when unset, so an old file round-trips as it was.

Scenarios come from users' files and uploads, so a bad one must give ONE readable message that
starts with the field at fault (``obstacles.indices[3]: 70 is outside 0..63``), never a
traceback: ``ScenarioError``.  msgspec checks the structure (unknown keys, types); the meaning
(ranges, the map file, a blocked start) is checked by building the mask once, at load time, so
a Scenario that exists is a valid one.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from .curves import check_iteration, curve_cells, get_curve
from .expect import Expect
from .grid import index_grid
from .map import Obstacles, build_mask_report, parse_movingai, place_map, read_file
from .map.build import check_dimension, curve_dim
from .map.shapes import SHAPES_3D
from .map.dynamic import (
    DynamicEntry,
    Schedule,
    check_entries,
    check_timing,
    compile_schedule,
)

__all__ = [
    "Scenario", "ScenarioError", "ScenarioSpec", "load_scenario", "parse_scenario",
    "atomic_write", "save_scenario", "scenario_from_movingai", "with_overrides",
    "scenario_from_ros", "scenario_from_ros_file",
]


class ScenarioError(ValueError):
    """An invalid scenario; the message is ``"<field>: <what is wrong>"``."""

    @property
    def field(self) -> str:
        return str(self).split(": ", 1)[0]


class RegionSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """One region of a mosaic: a square of the unit square, in visiting order."""

    rect: tuple[float, float, float, float]
    iteration: int
    curve: str = "hilbert"
    obstacles: Obstacles = msgspec.field(default_factory=Obstacles)


class ScenarioSpec(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The file as written: structure only, no meaning checked yet."""

    name: str = "untitled"
    description: str = ""
    curve: str = "hilbert"
    iteration: int = 3
    start: int = 0
    obstacles: Obstacles = msgspec.field(default_factory=Obstacles)
    regions: list[RegionSpec] | None = None  # a mosaic; None: one region, curve^iteration
    # Several agents on one curve (issue 11); None: left out of the file, one agent.
    agents: int | None = None
    starts: list[int | tuple[int, ...]] | None = None  # a waypoint, or a cell [x, y(, z)]
    split: str | None = None  # "balanced" (None) or "equal"
    # Obstacles that appear, vanish and move (issue 12); None: left out of the file, static.
    dynamic: list[DynamicEntry] | None = None
    patience: int | None = None  # steps to wait on a blocked route cell (None: 3)
    retry: int | None = None  # steps before a detected cell is tried again (None: 4 x side)
    retries: int | None = None  # tries of a detected cell at most (None: 3)
    # What a run must show: the file is a test case (issue 30; sfc_core.expect).
    expect: Expect | None = None


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario.  ``base_dir`` is where a relative map path is resolved."""

    spec: ScenarioSpec
    base_dir: Path
    _mask: np.ndarray = field(repr=False)
    warnings: tuple[str, ...] = ()
    mosaic: Any = None  # sfc_core.mosaic.Mosaic when the scenario has regions
    _schedules: dict[int | None, Schedule] = field(default_factory=dict, repr=False)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def description(self) -> str:
        return self.spec.description

    @property
    def curve(self) -> str:
        return self.spec.curve

    @property
    def iteration(self) -> int:
        return self.spec.iteration

    @property
    def start(self) -> int:
        return self.spec.start

    @property
    def obstacles(self) -> Obstacles:
        return self.spec.obstacles

    @property
    def agents(self) -> int:
        """K, the agents sharing the curve (1 unless the file says more)."""
        return 1 if self.spec.agents is None else self.spec.agents

    @property
    def split(self) -> str:
        return self.spec.split or "balanced"

    @property
    def starts(self) -> list[int]:
        """The waypoint of each start the file gives (cells turned into their waypoints),
        agents 0..len-1; the others start where ``split_curve`` puts them."""
        if not self.spec.starts:
            return []
        grid = index_grid(self.cells())
        return [int(s) if isinstance(s, int) else int(grid[tuple(s[::-1])])
                for s in self.spec.starts]

    @property
    def dynamic(self) -> list[DynamicEntry]:
        """The ``dynamic`` entries as written ([] when the map never changes)."""
        return list(self.spec.dynamic or [])

    @property
    def patience(self) -> int:
        """Steps an agent waits on a blocked route cell before it re-routes (default 3)."""
        return DEFAULT_PATIENCE if self.spec.patience is None else self.spec.patience

    @property
    def retry(self) -> int:
        """Steps before a detected cell goes back into the frontier (default 4 x the side)."""
        if self.spec.retry is not None:
            return self.spec.retry
        return 4 * int(index_grid(self.cells()).shape[-1])

    @property
    def retries(self) -> int:
        """Times a detected cell is tried again at most (default 3)."""
        return DEFAULT_RETRIES if self.spec.retries is None else self.spec.retries

    def schedule(self, horizon: int | None = None) -> Schedule:
        """The ``dynamic`` entries compiled for the planner (computed once per horizon; the
        entries were checked at load time, so this cannot fail)."""
        if horizon not in self._schedules:
            cells = self.cells()
            grid = index_grid(cells)
            self._schedules[horizon] = compile_schedule(
                self.spec.dynamic, grid, self._mask, grid.shape[1], len(cells), horizon)
        return self._schedules[horizon]

    def blocked_mask(self) -> np.ndarray:
        """Length-N bool array over waypoint indices: the union of every obstacle source."""
        return self._mask.copy()

    def cells(self) -> np.ndarray:
        """The curve's (N, 2) cell of every waypoint, (N, 3) on a 3D curve (read-only,
        shared); for a mosaic, each cell's lower-left corner on the finest lattice."""
        if self.mosaic is not None:
            return self.mosaic.graph.cells
        return curve_cells(self.curve, self.iteration)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (lists, not tuples); obstacle sources left out when unused."""
        d = msgspec.json.decode(msgspec.json.encode(self.spec, enc_hook=_as_builtin))
        for key in ("regions", "agents", "starts", "split", "dynamic", "patience", "retry",
                    "retries", "expect"):
            if d.get(key) is None:
                d.pop(key, None)
        return d

    def to_json(self) -> bytes:
        """Indented UTF-8 JSON that ``parse_scenario`` reads back to an equal spec."""
        return (_format(self.to_dict()) + "\n").encode()

    def relocated(self, directory: str | Path) -> Scenario:
        """The same scenario with a relative map path rewritten to be relative to
        ``directory``, so that saving it elsewhere still finds the map."""
        directory = Path(directory)
        spec, map_path = self.spec, self.spec.obstacles.map

        def moved(ref: str) -> str:
            if Path(ref).is_absolute():
                return ref
            return Path(os.path.relpath(self.base_dir / ref, directory)).as_posix()

        if map_path is not None or spec.obstacles.floors:
            obstacles = msgspec.structs.replace(
                spec.obstacles, map=None if map_path is None else moved(map_path),
                floors=[moved(f) for f in spec.obstacles.floors])
            spec = msgspec.structs.replace(spec, obstacles=obstacles)
        if spec.obstacles.ros_map is not None:
            spec = msgspec.structs.replace(spec, obstacles=msgspec.structs.replace(
                spec.obstacles, ros_map=moved(spec.obstacles.ros_map)))
        return Scenario(spec, directory, self._mask, self.warnings, self.mosaic,
                        self._schedules)


# --------------------------------------------------------------------------- reading

_AT = re.compile(r"^(?P<what>.*?)(?: - at `\$(?P<path>[^`]*)`)?$", re.S)


def _msgspec_message(message: str) -> str:
    """``Object contains unknown field `foo` - at `$.obstacles``` -> ``obstacles: unknown
    field 'foo'``: field first, as every other message."""
    m = _AT.match(message)
    assert m is not None  # the pattern matches any string
    where = (m["path"] or "").lstrip(".") or "scenario"
    what = re.sub(r"^Object contains unknown field `(.*)`$", r"unknown field '\1'", m["what"])
    what = re.sub(r"^Object missing required field `(.*)`$", r"missing field '\1'", what)
    what = what.replace("`", "")
    what = what[:1].lower() + what[1:]
    if re.fullmatch(r"obstacles\.shapes\[\d+\]\.type", where):
        what += ("; expected 'rect', 'circle' or 'polygon' (2D), or 'box', 'sphere' or "
                 "'cylinder' (3D)")
    return f"{where}: {what}"


MAX_REGIONS = 4096  # a mosaic's regions (their overlap check is quadratic)
MAX_MOSAIC_CELLS = 4 << 20  # a mosaic's cells in all; one lattice is at most 1024 x 1024
BIG_LIST = 1 << 16  # bytes: an "indices" list this long is read straight into int64
_INDICES = re.compile(rb'"indices"\s*:\s*\[')
_LIST_CHARS = b"0123456789,-"
_SPACE = b" \t\r\n"
_LEADING_ZERO = (re.compile(rb",0[0-9]"), re.compile(rb"-0[0-9]"))  # "01" is not JSON
_BIG = 10 ** 18  # numpy saturates past int64: 19 digits or more are msgspec's to judge


def _plain_ints(body: bytes) -> np.ndarray | None:
    """The integers of a JSON list's inside, or None unless it is nothing but plain
    integers of at most 18 digits (then msgspec reads it and names what is wrong).  Checked
    with bytes methods, which make one copy at most: a regex for the whole list keeps a
    backtracking mark per element (40x the text in memory), numpy masks several copies."""
    if body.translate(None, _LIST_CHARS + _SPACE):
        return None  # something other than digits, commas, minus signs and spaces
    if any(b"-" + sp in body for sp in (b" ", b"\t", b"\r", b"\n")):
        return None  # "- 1" is not JSON
    c = body.translate(None, _SPACE)
    if (not c or c[:1] == b"," or c[-1:] in (b",", b"-") or b",," in c or b"--" in c
            or b"-," in c or c.count(b"-") != c.count(b",-") + (c[:1] == b"-")
            or (c[:1] == b"0" and c[1:2].isdigit()) or any(r.search(c) for r in _LEADING_ZERO)):
        return None  # an empty element, a stray minus sign, "01", or a number past int64
    commas = c.count(b",")
    del c
    try:
        with warnings.catch_warnings():  # "1 2": numpy stops early (a warning or an error)
            warnings.simplefilter("ignore", DeprecationWarning)
            arr = np.fromstring(body, dtype=np.int64, sep=",")
    except ValueError:
        return None
    if arr.size != commas + 1 or ((arr >= _BIG) | (arr <= -_BIG)).any():
        return None
    return arr


def _as_builtin(obj: Any) -> Any:
    """An int64 array lifted from a big file (``_lift_big_lists``) encodes as its list."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot encode {type(obj).__name__}")


def _lift_big_lists(data: bytes) -> tuple[bytes, int, list[np.ndarray]]:
    """Every long ``"indices": [...]`` list of plain integers, parsed into an int64 array
    and replaced in the text by a two-number marker list, so msgspec never builds millions
    of Python ints (about 35 bytes each, against 8 in the array).  The marker holds a number
    no file can mean by chance (a nonce past any index) and the array's place in the list
    returned with the nonce."""
    out: list[bytes] = []
    arrays: list[np.ndarray] = []
    pos = 0
    nonce = -(1 << 62) - int.from_bytes(os.urandom(6), "little")
    for m in _INDICES.finditer(data):
        if m.start() < pos:
            continue
        lo = m.end()
        hi = data.find(b"]", lo)
        if hi < 0 or hi - lo < BIG_LIST:
            continue
        arr = _plain_ints(data[lo:hi])
        if arr is None:
            continue
        out += [data[pos:lo], b"%d,%d" % (nonce, len(arrays))]
        arrays.append(arr)
        pos = hi
    if not arrays:
        return data, nonce, []
    out.append(data[pos:])
    return b"".join(out), nonce, arrays


def _put_back(spec: ScenarioSpec, nonce: int, arrays: list[np.ndarray]) -> ScenarioSpec:
    """The lifted arrays in place of their markers (msgspec structs take any value)."""

    def fix(obs: Obstacles) -> Obstacles:
        ind = obs.indices
        if isinstance(ind, list) and len(ind) == 2 and ind[0] == nonce:
            return msgspec.structs.replace(obs, indices=arrays[ind[1]])
        return obs

    def fix_entry(e: DynamicEntry) -> DynamicEntry:
        ind = e.indices
        if isinstance(ind, list) and len(ind) == 2 and ind[0] == nonce:
            return msgspec.structs.replace(e, indices=arrays[ind[1]])
        return e

    regions = None if spec.regions is None else [
        msgspec.structs.replace(r, obstacles=fix(r.obstacles)) for r in spec.regions]
    dynamic = None if spec.dynamic is None else [fix_entry(e) for e in spec.dynamic]
    return msgspec.structs.replace(spec, obstacles=fix(spec.obstacles), regions=regions,
                                   dynamic=dynamic)


def _decode(data: bytes) -> ScenarioSpec:
    if data.startswith(b"\xef\xbb\xbf"):  # a BOM, as some editors write
        data = data[3:]
    nonce = 0
    lifted: list[np.ndarray] = []
    if len(data) > BIG_LIST:
        data, nonce, lifted = _lift_big_lists(data)
    try:
        spec = msgspec.json.decode(data, type=ScenarioSpec)
    except (msgspec.ValidationError, msgspec.DecodeError) as e:
        try:  # name a bad byte before anything msgspec says about it
            data.decode("utf-8")
        except UnicodeDecodeError as u:
            raise ScenarioError(
                f"scenario: not UTF-8 text (bad byte at offset {u.start})") from None
        if isinstance(e, msgspec.ValidationError):
            raise ScenarioError(_msgspec_message(str(e))) from None
        raise ScenarioError(f"scenario: not valid JSON ({e})") from None
    return _put_back(spec, nonce, lifted) if lifted else spec


def _validated_mosaic(spec: ScenarioSpec, base_dir: Path) -> Scenario:
    from .mosaic import Region, build_mosaic, mosaic_mask

    assert spec.regions is not None  # a mosaic scenario is one with regions
    try:
        if len(spec.regions) > MAX_REGIONS:
            raise ValueError(f"regions: {len(spec.regions):,} regions, over the limit of "
                             f"{MAX_REGIONS:,}")
        if curve_dim(spec.curve) == 3:
            raise ValueError(f"regions: a mosaic tiles the unit square with 2D curves; curve "
                             f"{spec.curve!r} is 3D (leave 'curve' out, or drop 'regions')")
        total = 0
        for i, r in enumerate(spec.regions):  # the size, from the numbers, before building
            try:
                check_iteration(r.curve, r.iteration)
            except ValueError as e:
                raise ValueError(f"regions[{i}].{e}") from None
            if curve_dim(r.curve) == 3:
                raise ValueError(f"regions[{i}].curve: {r.curve!r} is 3D; a mosaic's regions "
                                 "are squares of 2D curves")
            total += get_curve(r.curve).side(r.iteration) ** 2
        if total > MAX_MOSAIC_CELLS:
            raise ValueError(f"regions: {total:,} cells in all, over the limit of "
                             f"{MAX_MOSAIC_CELLS:,} (4 x 1024 x 1024)")
        for i, r in enumerate(spec.regions):  # 3D shapes and floors before to_local sees them
            check_dimension(r.curve, r.obstacles, f"regions[{i}].obstacles")
        for j, shape in enumerate(spec.obstacles.shapes):
            if isinstance(shape, SHAPES_3D):
                raise ValueError(f"obstacles.shapes[{j}]: a {type(shape).__name__.lower()} is "
                                 "3D; a mosaic is 2D (use rect, circle or polygon)")
        if spec.obstacles.floors:
            raise ValueError("obstacles.floors: floors stack maps as the layers of a 3D curve;"
                             " a mosaic is 2D")
        regions = [Region(r.rect, r.iteration, r.curve) for r in spec.regions]
        mosaic = build_mosaic(regions)
        n = mosaic.graph.n
        if not 0 <= spec.start < n:
            raise ValueError(f"start: {spec.start} is outside 0..{n - 1}")
        mask, found = mosaic_mask(mosaic, [r.obstacles for r in spec.regions], spec.obstacles,
                                  base_dir, spec.start)
        if mask[spec.start]:
            raise ValueError(f"start: waypoint {spec.start} is blocked")
        _check_agents(spec, mask, None, mosaic_regions=len(spec.regions))
        _check_dynamic(spec, mask, None, mosaic_regions=len(spec.regions))
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    mask.setflags(write=False)
    return Scenario(spec, base_dir, mask, tuple(found), mosaic)


MAX_AGENTS = 64
SPLITS = ("balanced", "equal")  # sfc_core.planner.split.SPLITS, which imports numba


def _check_agents(spec: ScenarioSpec, mask: np.ndarray, cells: np.ndarray | None,
                  mosaic_regions: int = 0) -> None:
    """``agents``, ``starts`` and ``split``: ValueError naming the field.  ``cells`` is the
    curve's cells (for a start given as [x, y]); None on a mosaic, which runs one agent."""
    k = 1 if spec.agents is None else spec.agents
    if not 1 <= k <= MAX_AGENTS:
        raise ValueError(f"agents: {k} must be within 1..{MAX_AGENTS}")
    if spec.split is not None and spec.split not in SPLITS:
        raise ValueError(f"split: {spec.split!r} must be one of {', '.join(SPLITS)}")
    if cells is None and (k > 1 or spec.starts):
        what = "agents" if k > 1 else "starts"
        raise ValueError(f"{what}: several agents run on one curve only, and this scenario is "
                         f"a mosaic of {mosaic_regions} regions (one agent, from 'start')")
    starts = spec.starts or []
    if len(starts) > k:
        raise ValueError(f"starts: {len(starts)} starts for {k} agent{'s' * (k > 1)}; "
                         "give one per agent at most, or raise 'agents'")
    free = int(mask.size - np.count_nonzero(mask))
    if k > free:
        raise ValueError(f"agents: {k} agents but only {free} free cell{'s' * (free != 1)}")
    if not starts:
        return
    assert cells is not None
    n = len(cells)
    grid = index_grid(cells)
    sizes = grid.shape[::-1]  # (width, height[, depth])
    owner: dict[int, int] = {}
    for i, s in enumerate(starts):
        if isinstance(s, int):
            if not 0 <= s < n:
                raise ValueError(f"starts[{i}]: {s} is outside 0..{n - 1}")
            v, where = s, f"waypoint {s}"
        else:
            shown = ", ".join(map(str, s))
            if len(s) != len(sizes):
                raise ValueError(f"starts[{i}]: cell [{shown}] has {len(s)} coordinate"
                                 f"{'s' * (len(s) != 1)}; the grid is {len(sizes)}D, so a "
                                 f"cell is [{', '.join('xyz'[:len(sizes)])}]")
            if not all(0 <= c < m for c, m in zip(s, sizes)):
                raise ValueError(f"starts[{i}]: cell [{shown}] is outside the "
                                 f"{' x '.join(map(str, sizes))} grid")
            v = int(grid[tuple(s[::-1])])
            where = f"cell [{shown}] (waypoint {v})"
        if mask[v]:
            raise ValueError(f"starts[{i}]: {where} is blocked")
        if v in owner:
            raise ValueError(f"starts[{i}]: {where} is agent {owner[v]}'s start too; "
                             "two agents cannot share a start")
        owner[v] = i


DEFAULT_PATIENCE = 3
DEFAULT_RETRIES = 3
MAX_STEPS_SETTING = (1 << 31) - 1  # patience, retry, retries: the kernel keeps them in int32


# Why a changing map is refused where it is, and what to do instead (docs/guide/map-kinds.md).
MOSAIC_NO_CLOCK = (
    "a mosaic has no clock: the paper's handover (Sec. V) senses each cell once per region, "
    "so a door that opens later would stay in O, and the clocked planner needs equal cells; "
    "drop 'regions' and run the map on one curve at its finest iteration")


def _check_dynamic(spec: ScenarioSpec, mask: np.ndarray, cells: np.ndarray | None,
                   mosaic_regions: int = 0) -> None:
    """``dynamic``, ``patience``, ``retry`` and ``retries``: ValueError naming the field.
    ``cells`` is the curve's cells; None on a mosaic, whose planner has no clock."""
    settings = (("patience", spec.patience, 0), ("retry", spec.retry, 1),
                ("retries", spec.retries, 0))
    for name, value, low in settings:
        if value is None:
            continue
        if value < low:
            raise ValueError(f"{name}: {value} is negative" if low == 0 else
                             f"{name}: {value} must be at least {low}")
        if value > MAX_STEPS_SETTING:
            raise ValueError(f"{name}: {value} is over the limit of {MAX_STEPS_SETTING:,}")
    used = [name for name, value, _ in settings if value is not None]
    if spec.dynamic is not None:
        used.insert(0, "dynamic")
    if cells is None:
        if used:
            raise ValueError(f"{used[0]}: {MOSAIC_NO_CLOCK} (this scenario is a mosaic of "
                             f"{mosaic_regions} regions)")
        return
    check_timing(spec.patience, spec.retry, spec.retries, index_grid(cells).shape[-1])
    if spec.dynamic:
        check_entries(spec.dynamic, index_grid(cells), mask)


def map_paths(spec: ScenarioSpec) -> list[tuple[str, str]]:
    """Every map a scenario names, as (field, path)."""
    out = [("obstacles.map", spec.obstacles.map)] if spec.obstacles.map is not None else []
    out += [(f"obstacles.floors[{i}]", f) for i, f in enumerate(spec.obstacles.floors)]
    if spec.obstacles.ros_map is not None:
        out.append(("obstacles.ros_map", spec.obstacles.ros_map))
    for i, r in enumerate(spec.regions or []):
        if r.obstacles.map is not None:
            out.append((f"regions[{i}].obstacles.map", r.obstacles.map))
        if r.obstacles.ros_map is not None:
            out.append((f"regions[{i}].obstacles.ros_map", r.obstacles.ros_map))
    return out


def check_confined(spec: ScenarioSpec, base_dir: Path, root: Path) -> None:
    """Every map the (decoded) scenario names lies inside ``root``, symlinks resolved:
    an uploaded scenario may not make the server read its other files."""
    root = Path(root).resolve()
    for where, ref in map_paths(spec):
        if "\0" in ref or Path(ref).is_absolute():
            raise ScenarioError(f"{where}: {ref!r} must be a path relative to "
                                f"{root.name}/ (an uploaded scenario may only name maps there;"
                                " upload the .map file itself instead)")
        try:
            target = (Path(base_dir) / ref).resolve()
        except (OSError, RuntimeError, ValueError):
            target = None
        if target is None or not target.is_relative_to(root):
            raise ScenarioError(f"{where}: {ref!r} is outside {root.name}/; an uploaded "
                                "scenario may only name maps there (upload the .map file "
                                "itself instead)")
        if where.endswith("ros_map"):  # the yaml names its image: that must be inside too
            _check_ros_image(where, target, root)


def _check_ros_image(where: str, yaml_path: Path, root: Path) -> None:
    """A confined ros_map's image lies inside ``root`` too (an unreadable yaml is left to
    the load, which names what is wrong with it)."""
    from .map.ros import image_path, parse_ros_yaml

    try:
        meta = parse_ros_yaml(read_file(yaml_path, where).decode("utf-8-sig"), yaml_path.name)
        target = image_path(yaml_path, meta).resolve()
    except (ValueError, OSError, RuntimeError, UnicodeDecodeError):
        return
    if not target.is_relative_to(root):
        # The yaml's own words are not echoed (issue 25, item 8): the image it names is.
        raise ScenarioError(f"{where}: {yaml_path.name}: image: the image it names is outside "
                            f"{root.name}/; an uploaded scenario may only name maps there "
                            "(upload the yaml and its image instead)")


def _validated(spec: ScenarioSpec, base_dir: Path, warnings: list[str] | None = None,
               confine: Path | None = None) -> Scenario:
    """Check everything the structure cannot say, by building the mask once."""
    if confine is not None:
        check_confined(spec, base_dir, confine)
    if spec.regions is not None:
        return _with_expect(_validated_mosaic(spec, base_dir))
    try:
        check_iteration(spec.curve, spec.iteration)  # "curve: ..." / "iteration: ..."
        n = get_curve(spec.curve).side(spec.iteration) ** curve_dim(spec.curve)
        if not 0 <= spec.start < n:
            raise ValueError(f"start: {spec.start} is outside 0..{n - 1}")
        mask, found = build_mask_report(
            spec.curve, spec.iteration, spec.obstacles, base_dir, start=spec.start
        )
        if mask[spec.start]:
            raise ValueError(f"start: waypoint {spec.start} is blocked")
        _check_agents(spec, mask, curve_cells(spec.curve, spec.iteration))
        _check_dynamic(spec, mask, curve_cells(spec.curve, spec.iteration))
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    mask.setflags(write=False)
    return _with_expect(Scenario(spec, base_dir, mask, tuple(found + (warnings or []))))


def _with_expect(sc: Scenario) -> Scenario:
    """``sc`` once its ``expect`` is checked (``sfc_core.expect.check_expect``), and the run
    its overrides ask for is made once, so a scenario they do not fit (a curve on another
    lattice, more agents than free cells) is refused at load time."""
    expect = sc.spec.expect
    if expect is not None:
        from .expect import check_expect

        try:
            check_expect(sc)
        except ValueError as e:
            raise ScenarioError(str(e)) from None
        if expect.curve is not None or expect.agents is not None:
            try:
                target_scenario(sc)
            except ValueError as e:  # ScenarioError is one
                key = "curve" if expect.curve is not None else "agents"
                raise ScenarioError(f"expect.{key}: the run it asks for does not fit this "
                                    f"scenario: {e}") from None
    return sc


def target_scenario(sc: Scenario) -> Scenario:
    """The scenario as ``expect``'s overrides run it (itself when there are none), its own
    ``expect`` left out (it is about this run, not a further one)."""
    from dataclasses import replace

    expect = sc.spec.expect
    if expect is None or (expect.curve is None and expect.agents is None):
        return sc
    bare = replace(sc, spec=msgspec.structs.replace(sc.spec, expect=None))
    return with_overrides(bare, curve=expect.curve, agents=expect.agents)


def parse_scenario(data: bytes | str, base_dir: str | Path | None = None, *,
                   confine: str | Path | None = None) -> Scenario:
    """A validated Scenario from JSON text; ``base_dir`` (default: the working directory)
    resolves a relative ``obstacles.map``; with ``confine``, every map must lie inside that
    folder (checked on the decoded scenario, so no encoding trick can slip past it).
    Raises ScenarioError."""
    if isinstance(data, str):
        data = data.encode()
    return _validated(_decode(bytes(data)), Path(base_dir) if base_dir else Path.cwd(),
                      confine=None if confine is None else Path(confine))


def load_scenario(
    path_or_bytes: str | os.PathLike[str] | bytes, base_dir: str | Path | None = None
) -> Scenario:
    """Load a scenario file (a map path is relative to its folder) or raw JSON bytes."""
    if isinstance(path_or_bytes, (bytes, bytearray, memoryview)):
        return parse_scenario(bytes(path_or_bytes), base_dir)
    path = Path(path_or_bytes)
    if path.suffix.lower() in (".yaml", ".yml"):  # a ROS map_server map opens as itself
        return scenario_from_ros_file(path)
    data = read_file(path, "scenario", ScenarioError)
    return parse_scenario(data, base_dir if base_dir is not None else path.parent)


def with_overrides(
    scenario: Scenario,
    *,
    curve: str | None = None,
    iteration: int | None = None,
    start: int | None = None,
    agents: int | None = None,
    split: str | None = None,
) -> Scenario:
    """The scenario with some settings replaced (None keeps one), validated afresh: shapes and
    maps are rasterised again for the new grid, and indices must still fit it.  Its
    ``expect`` is left out: it is about the file's own run, which this one is not (so
    ``run --curve hilbert3d`` on a case that bounds a 2D trajectory still runs)."""
    changes = {"curve": curve, "iteration": iteration, "start": start, "agents": agents,
               "split": split}
    changes = {k: v for k, v in changes.items() if v is not None}
    if not changes:
        return scenario
    return _validated(msgspec.structs.replace(scenario.spec, expect=None, **changes),
                      scenario.base_dir)


def scenario_from_movingai(text: str, name: str, curve: str = "hilbert") -> Scenario:
    """A self-contained scenario (blocked ``cells``) from a MovingAI map's text.

    The iteration is the smallest whose grid holds the map (the largest if none does); the
    start is waypoint 0 unless the map blocks it, then the first free waypoint.  Padding,
    cropping and a moved start are reported in ``warnings``.
    """
    try:
        rows = parse_movingai(text)
    except ValueError as e:
        raise ScenarioError("map: " + str(e)) from None
    k, grid, start, warnings = _fit_rows(
        rows, curve, "MovingAI map",
        " (a scenario's \"floors\" stacks maps as a 3D curve's layers)")
    blocked = _blocked_indices(grid, curve, k)
    spec = ScenarioSpec(
        name=name,
        description=f"MovingAI map, {rows.shape[1]} x {rows.shape[0]}, on {curve} iteration {k}",
        curve=curve,
        iteration=k,
        start=start,
        obstacles=Obstacles(indices=blocked),
    )
    return _validated(spec, Path.cwd(), [f"map: {w}" for w in warnings])


def _fit_rows(rows: np.ndarray, curve: str, what: str, hint: str = ""
              ) -> tuple[int, np.ndarray, int, list[str]]:
    """(iteration, [y, x] grid, start, warnings) of a map's rows (row 0 = top) on the
    smallest grid of ``curve`` that holds them (the largest if none does); the start is
    waypoint 0 unless the map blocks it, then the first free waypoint."""
    try:
        c = get_curve(curve)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    if curve_dim(curve) == 3:
        raise ScenarioError(f"curve: {curve!r} is 3D; a {what} opens on a 2D curve{hint}")
    need = max(rows.shape)
    fits = [k for k in range(c.min_iteration, c.max_iteration + 1) if c.side(k) >= need]
    k = fits[0] if fits else c.max_iteration
    grid, warnings = place_map(rows, c.side(k))
    cells = curve_cells(curve, k)
    free = np.flatnonzero(~grid[cells[:, 1], cells[:, 0]])
    if free.size == 0:
        raise ScenarioError("map: every cell is blocked")
    start = int(free[0])
    if start != 0:
        warnings.append(f"start: waypoint 0 is blocked by the map; starting at {start}")
    return k, grid, start, warnings


def _blocked_indices(grid: np.ndarray, curve: str, k: int) -> Any:
    """The waypoints a placed map blocks, as an int64 array (``indices``, which encodes as
    its list): a million blocked cells as (x, y) tuples took about 370 MB (issue 25)."""
    cells = curve_cells(curve, k)
    return np.flatnonzero(grid[cells[:, 1], cells[:, 0]]).astype(np.int64)


def scenario_from_ros(yaml_text: str, image: bytes, name: str, curve: str = "hilbert",
                      unknown: str = "blocked", yaml_name: str = "map.yaml") -> Scenario:
    """A self-contained scenario (blocked ``cells``) from a ROS map's yaml text and image
    bytes (an upload: the files are nowhere on disk), placed as a MovingAI map is."""
    from .map.ros import decode_ros

    try:
        ros = decode_ros(yaml_text, image, yaml_name)
    except ValueError as e:
        raise ScenarioError(f"ros_map: {e}") from None
    rows, meta = ros.rows(unknown), ros.meta
    del ros  # its full-size classes: the upload's memory is a small multiple of its size
    k, grid, start, warnings = _fit_rows(rows, curve, "ROS map")
    (height, width), resolution = rows.shape, meta.resolution
    del rows
    blocked = _blocked_indices(grid, curve, k)
    spec = ScenarioSpec(
        name=name, curve=curve, iteration=k, start=start,
        description=(f"ROS map {yaml_name}, {width} x {height} at "
                     f"{resolution:g} m per cell, on {curve} iteration {k}"),
        obstacles=Obstacles(indices=blocked))
    return _validated(spec, Path.cwd(), [f"ros_map: {w}" for w in warnings])


def scenario_from_ros_file(path: str | os.PathLike[str], curve: str = "hilbert") -> Scenario:
    """A scenario naming the yaml (``"obstacles": {"ros_map": name}``), so its resolution
    and origin stay known (``sfc-viewer export --mcap`` uses them)."""
    from .map.ros import read_ros_map

    path = Path(path)
    try:
        ros = read_ros_map(path, field="ros_map")
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    rows = ros.rows()
    k, _, start, warnings = _fit_rows(rows, curve, "ROS map")
    spec = ScenarioSpec(
        name=path.stem, curve=curve, iteration=k, start=start,
        description=(f"ROS map {path.name}, {rows.shape[1]} x {rows.shape[0]} at "
                     f"{ros.meta.resolution:g} m per cell, on {curve} iteration {k}"),
        obstacles=Obstacles(ros_map=path.name))
    return _validated(spec, path.parent, [w for w in warnings if w.startswith("start:")])


# --------------------------------------------------------------------------- writing


def _format(value: Any, level: int = 0) -> str:
    """JSON that stays readable: objects one key a line, but any list of numbers (or of
    pairs) on one line, and short objects inline."""
    flat = json.dumps(value, ensure_ascii=False)
    nested = isinstance(value, dict) or (
        isinstance(value, list) and any(isinstance(v, dict) for v in value)
    )
    if not nested or (level > 0 and len(flat) + 2 * level <= 88):
        return flat
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(value, dict):
        body = [f"{inner}{json.dumps(k)}: {_format(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(body) + "\n" + pad + "}"
    return "[\n" + ",\n".join(inner + _format(v, level + 1) for v in value) + "\n" + pad + "]"


def atomic_write(path: Path, data: bytes) -> None:
    """Write via a temp file in the same folder, fsync, then os.replace: a reader sees the
    old file or the new one, never half of one, even if we crash mid-write."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = path.stat().st_mode & 0o777 if path.exists() else 0o644
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)  # mkstemp makes 0600
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    try:  # make the rename itself durable; not possible on every platform
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError:
        pass


def save_scenario(scenario: Scenario | Mapping[str, Any], path: str | os.PathLike[str]) -> Path:
    """Validate, then write atomically.  A dict is checked exactly as a loaded file would be
    (its map path relative to ``path``'s folder); a Scenario's map path is rewritten so it
    still points at the same file from the new folder."""
    path = Path(path)
    if isinstance(scenario, Scenario):
        scenario = scenario.relocated(path.parent)
    else:
        try:
            data = msgspec.json.encode(dict(scenario))
        except (TypeError, ValueError) as e:
            raise ScenarioError(f"scenario: cannot be written as JSON ({e})") from None
        scenario = parse_scenario(data, path.parent)
    try:
        atomic_write(path, scenario.to_json())
    except OSError as e:
        raise ScenarioError(f"scenario: cannot write {str(path)!r}: {e.strerror}") from None
    return path
