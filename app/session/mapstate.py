"""The map a user drew is the source of truth; every other lattice shows a view derived
from it, and every map edit can be undone.

``DrawnMap`` is the map at the resolution where it was drawn (loaded, cleared, randomised):
its curve and iteration, its layers (``sfc_core.map.MapLayers``) and its start.  Switching
to another curve or iteration never rewrites it: the lattice shown is *derived*, the drawn
layers carried over by area (``MapLayers.carried``), and the user's own edits on that lattice
are an ``Overlay`` of cells forced blocked or free (and maybe a start of its own) over what is
carried.  So switching back gives the drawn map back exactly, and switching to a derived
lattice again gives its edits back too.  Clear, random clutter and a load draw a new map on
the lattice they happen on.

``MapState`` is everything a map edit can change (the lattice, the drawn map, the overlays,
the start, the title), immutable, so ``History`` keeps up to ``HISTORY_DEPTH`` of them for
Undo and Redo at the cost of references.  ``encode_state``/``decode_state`` write one to the
autosave exactly: shapes as shapes and the hand layer as zlib-compressed bytes.
"""

from __future__ import annotations

import base64
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgspec
import numpy as np

from sfc_core.map import MapLayers, Shape

HISTORY_DEPTH = 100  # undo steps kept (the issue asks for at least 50)
HISTORY_BYTES = 512 << 20  # ... unless they would hold more than this (huge mosaics)
AUTOSAVE_FORMAT = "sfc_viewer_autosave"  # the key, with the format's version, of an autosave
AUTOSAVE_HISTORY_BYTES = 16 << 20  # the Undo steps autosaved, newest first, within this
Lattice = tuple[str, int]  # (curve, iteration)


@dataclass(frozen=True, eq=False)
class DrawnMap:
    """The map where it was drawn: its lattice, layers and start waypoint."""

    curve: str
    iteration: int
    layers: MapLayers
    start: int

    @property
    def lattice(self) -> Lattice:
        return (self.curve, self.iteration)


@dataclass(frozen=True, eq=False)
class Overlay:
    """The user's edits on a derived lattice: flat cells (y * side + x) forced blocked or
    free over the carried map, and a start set there (None: the drawn start's place)."""

    on: np.ndarray
    off: np.ndarray
    start: int | None = None

    @property
    def empty(self) -> bool:
        return not self.on.size and not self.off.size and self.start is None

    def apply(self, layers: MapLayers) -> MapLayers:
        out = layers.with_cells(self.on, True) if self.on.size else layers
        return out.with_cells(self.off, False) if self.off.size else out


def overlay_between(carried: MapLayers, shown: MapLayers) -> Overlay:
    """The overlay of cells that turns the carried map into the one shown."""
    base, now = carried.grid().ravel(), shown.grid().ravel()
    return Overlay(np.flatnonzero(now & ~base), np.flatnonzero(base & ~now))


@dataclass(frozen=True, eq=False)
class MapState:
    """Everything a map edit changes.  ``drawn`` is None on a mosaic, whose layers are then
    their own source of truth (curve and iteration cannot change there)."""

    layout: Any  # sfc_core.layout.Layout
    layers: MapLayers
    start: int
    name: str
    description: str
    drawn: DrawnMap | None
    overlays: dict = field(default_factory=dict)  # Lattice -> Overlay, never mutated
    edited: bool = False
    origin: str | None = None  # the static scenario it came from
    # The scenario's "starts" (issue 11) as waypoints of this lattice, agent 0's first (it
    # is ``start``); () when the split places every agent but agent 0.
    starts: tuple[int, ...] = ()
    # The scenario's obstacles that change with time (issue 12): its ``dynamic`` entries as
    # plain JSON dicts, written for the drawn lattice, and (patience, retry, retries), None
    # where the file left them to their defaults.
    dynamic: tuple[dict, ...] = ()
    timing: tuple[int | None, int | None, int | None] = (None, None, None)

    @property
    def lattice(self) -> Lattice | None:
        lay = self.layout
        return None if lay.is_mosaic else (lay.curve, lay.iteration)

    @property
    def derived(self) -> bool:
        return self.drawn is not None and self.lattice != self.drawn.lattice


def blocked_count(layers: MapLayers) -> int:
    return int(layers.grid().sum())


def carry_note(state: MapState, carried: MapLayers | None = None) -> str:
    """What the view on a derived lattice did to the drawn map, in a sentence ("" on the
    drawn lattice).  ``carried``: the drawn layers carried to this lattice, if known."""
    d = state.drawn
    if d is None or not state.derived:
        return ""
    side0 = d.layers.hand.shape[0]
    side1 = state.layout.side
    n0 = blocked_count(d.layers)
    if carried is None:
        carried = d.layers.carried(side1)
    n1 = blocked_count(carried)
    a0, a1 = n0 / side0 ** 2, n1 / side1 ** 2
    here = f"{state.layout.curve} {side1}×{side1}"
    there = f"{d.curve} {side0}×{side0}"
    if abs(a0 - a1) < 1e-12:
        how = (f"its {n0} blocked cells carried over exactly" if n0 == n1 else
               f"its {n0} blocked cells carried over as {n1} (the same area)")
    elif side1 == side0 and n1 < n0:
        how = f"{n0 - n1} of {n0} blocked cells merged"
    elif side1 == side0:
        how = f"{n1 - n0} blocked cells added to its {n0}"
    else:
        how = (f"its {n0} blocked cells ({100 * a0:.1f} % of the area) became {n1} "
               f"({100 * a1:.1f} %)")
    ov = state.overlays.get(state.lattice)
    edits = "" if ov is None or ov.empty else (
        f"; {ov.on.size + ov.off.size} cell{'s' if ov.on.size + ov.off.size != 1 else ''}"
        f"{' and the start' if ov.start is not None else ''} edited here"
        if ov.on.size + ov.off.size else "; the start set here")
    return (f"{here}: a view carried over by area from the map drawn on {there}: {how}{edits}; "
            f"switching back to {d.curve} iteration {d.iteration} restores the drawn map")


# --------------------------------------------------------------------------- history


@dataclass(frozen=True, eq=False)
class Entry:
    """One undo step: the state before (or, on the redo stack, after) an edit, what the
    edit was, and where an online edit happened (a weak reference to the run, which the stack
    must not keep alive, and the event count), so Undo can branch the run there instead of
    starting afresh."""

    state: MapState
    label: str
    run: Any = None  # weakref.ref to the run, or None
    t: int | None = None


def _arrays(state: MapState) -> list[np.ndarray]:
    """The big arrays a state holds (a mosaic's layout is its own; a lattice's is shared)."""
    out = [state.layers.hand, state.layers.shape_grid]
    if state.drawn is not None:
        out += [state.drawn.layers.hand, state.drawn.layers.shape_grid]
    lay = state.layout
    if lay.is_mosaic:
        out += [lay.cells, lay.order, lay.flat, lay.src, lay.graph.nbr_ptr, lay.graph.nbr_idx]
    return out


class History:
    """Undo and redo stacks of map states, ``depth`` deep, and fewer only where the steps
    would hold more than ``max_bytes`` of arrays (states share arrays that did not change,
    so a click at iteration 10 costs one 1M-cell hand layer, 1 MB)."""

    def __init__(self, depth: int = HISTORY_DEPTH, max_bytes: int = HISTORY_BYTES) -> None:
        self.depth = depth
        self.max_bytes = max_bytes
        self.undo: list[Entry] = []
        self.redo: list[Entry] = []

    def nbytes(self) -> int:
        seen: dict[int, int] = {}
        for e in self.undo + self.redo:
            for a in _arrays(e.state):
                seen[id(a)] = a.nbytes
        return sum(seen.values())

    def push(self, entry: Entry) -> None:
        self.undo.append(entry)
        del self.undo[:-self.depth]
        self.redo.clear()
        while len(self.undo) > 1 and self.nbytes() > self.max_bytes:
            del self.undo[0]

    def pop_undo(self, current: Entry) -> Entry | None:
        if not self.undo:
            return None
        e = self.undo.pop()
        self.redo.append(current)
        return e

    def pop_redo(self, current: Entry) -> Entry | None:
        if not self.redo:
            return None
        e = self.redo.pop()
        self.undo.append(current)
        del self.undo[:-self.depth]
        return e


# --------------------------------------------------------------------------- autosave


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(zlib.compress(np.ascontiguousarray(a).tobytes(), 6)).decode()


def _unb64(s: str, dtype, count: int | None = None) -> np.ndarray:
    raw = zlib.decompress(base64.b64decode(s.encode(), validate=True))
    a = np.frombuffer(raw, dtype=dtype).copy()
    if count is not None and a.size != count:
        raise ValueError(f"expected {count} values, got {a.size}")
    return a


def _shape_out(s) -> Any:
    if isinstance(s, tuple):  # a mosaic region's own shape, with its clip
        return {"shape": msgspec.to_builtins(s[0]), "clip": [float(v) for v in s[1]]}
    return msgspec.to_builtins(s)


def _shape_in(d: Any):
    if isinstance(d, dict) and "clip" in d:
        return (msgspec.convert(d["shape"], Shape), tuple(float(v) for v in d["clip"]))
    return msgspec.convert(d, Shape)


def encode_layers(layers: MapLayers) -> dict:
    side = layers.hand.shape[0]
    return {"side": side, "shapes": [_shape_out(s) for s in layers.shapes],
            "shape_grid": _b64(np.packbits(layers.shape_grid.ravel())),
            "hand": _b64(layers.hand.astype(np.int8))}


def decode_layers(d: dict) -> MapLayers:
    side = int(d["side"])
    if not 1 <= side <= 4096:
        raise ValueError(f"side {side} is out of range")
    n = side * side
    grid = np.unpackbits(_unb64(d["shape_grid"], np.uint8))[:n].astype(bool)
    if grid.size != n:
        raise ValueError("shape_grid is too short")
    hand = _unb64(d["hand"], np.int8, n)
    if not np.isin(hand, (-1, 0, 1)).all():
        raise ValueError("hand holds values other than -1, 0, 1")
    shapes = tuple(_shape_in(s) for s in d["shapes"])
    return MapLayers(shapes, grid.reshape(side, side), hand.reshape(side, side))


def encode_state(state: MapState, mosaic_dict: Callable[[MapState], dict]) -> dict:
    """A JSON-ready dict of the state.  A mosaic's goes as its scenario (``mosaic_dict``),
    a lattice's as the drawn map, its overlays and the lattice shown."""
    out: dict[str, Any] = {"name": state.name, "description": state.description,
                           "edited": state.edited, "origin": state.origin}
    if state.drawn is None:
        out["mosaic"] = mosaic_dict(state)
        return out
    d = state.drawn
    lattice = state.lattice
    assert lattice is not None  # a drawn map's layout is a lattice
    out["lattice"] = list(lattice)
    out["drawn"] = {"curve": d.curve, "iteration": d.iteration, "start": d.start,
                    "layers": encode_layers(d.layers)}
    out["overlays"] = [
        {"curve": k[0], "iteration": k[1], "on": _b64(ov.on.astype(np.int64)),
         "off": _b64(ov.off.astype(np.int64)), "start": ov.start}
        for k, ov in state.overlays.items()]
    if state.starts:
        out["starts"] = [int(v) for v in state.starts]
    if state.dynamic:
        out["dynamic"] = [dict(e) for e in state.dynamic]
    if any(v is not None for v in state.timing):
        out["timing"] = list(state.timing)
    return out


def decode_state(d: dict, layout_of: Callable[[str, int], Any],
                 derive: Callable[[MapState], MapState],
                 mosaic_state: Callable[[dict, dict], MapState]) -> MapState:
    """The inverse of ``encode_state``; ValueError (or KeyError/TypeError) on damage.
    ``derive`` fills in the layers and start shown on the state's lattice."""
    meta: dict[str, Any]  # MapState's name, description, edited and origin
    meta = {"name": str(d.get("name", "")), "description": str(d.get("description", "")),
            "edited": bool(d.get("edited", False)),
            "origin": d.get("origin") if isinstance(d.get("origin"), str) else None}
    if "mosaic" in d:
        return mosaic_state(d["mosaic"], meta)
    dd = d["drawn"]
    layout0 = layout_of(str(dd["curve"]), int(dd["iteration"]))
    layers0 = decode_layers(dd["layers"])
    if layers0.hand.shape[0] != layout0.side:
        raise ValueError("the drawn layers do not fit their lattice")
    start0 = int(dd["start"])
    if not 0 <= start0 < layout0.n:
        raise ValueError(f"drawn start {start0} is outside the lattice")
    drawn = DrawnMap(layout0.curve, layout0.iteration, layers0, start0)
    overlays = {}
    for o in d.get("overlays", []):
        lay = layout_of(str(o["curve"]), int(o["iteration"]))
        n = lay.side * lay.side
        on, off = _unb64(o["on"], np.int64), _unb64(o["off"], np.int64)
        if (on.size and not (0 <= on.min() and on.max() < n)) or (
                off.size and not (0 <= off.min() and off.max() < n)):
            raise ValueError("an overlay cell is outside its lattice")
        s = o.get("start")
        if s is not None and not 0 <= int(s) < lay.n:
            raise ValueError("an overlay start is outside its lattice")
        overlays[(lay.curve, lay.iteration)] = Overlay(on, off, None if s is None else int(s))
    curve, k = d["lattice"]
    layout = layout_of(str(curve), int(k))
    starts = tuple(int(v) for v in d.get("starts", ()))
    if any(not 0 <= v < layout.n for v in starts) or len(set(starts)) != len(starts):
        raise ValueError("the agents' starts are outside the lattice or shared")
    dynamic = d.get("dynamic", [])
    timing = d.get("timing", [None, None, None])
    if not isinstance(dynamic, list) or not all(isinstance(e, dict) for e in dynamic):
        raise ValueError("the dynamic entries are not a list of objects")
    if not isinstance(timing, list) or len(timing) != 3 or not all(
            v is None or isinstance(v, int) for v in timing):
        raise ValueError("patience, retry and retries are damaged")
    state = MapState(layout, layers0, start0, meta["name"], meta["description"], drawn,
                     overlays, meta["edited"], meta["origin"], starts,
                     tuple(dynamic), tuple(timing))
    return derive(state)
