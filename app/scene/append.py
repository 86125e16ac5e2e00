"""Append-only scene layers and the byte accounting of what the view hands to viser."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .view import SceneView


MSG_OVERHEAD = 200  # estimated bytes of a node-creating message besides its arrays
UPDATE_OVERHEAD = 64  # ... of a property update (points, position, visibility, remove)


@dataclass
class Traffic:
    """Bytes this view handed to viser, by layer (array payload + a per-message estimate)."""

    bytes: dict = field(default_factory=dict)
    messages: int = 0

    def add(self, key: str, nbytes: int, messages: int = 1,
            overhead: int = MSG_OVERHEAD) -> None:
        self.bytes[key] = self.bytes.get(key, 0) + int(nbytes) + overhead * messages
        self.messages += messages

    @property
    def total(self) -> int:
        return sum(self.bytes.values())

    def reset(self) -> None:
        self.bytes.clear()
        self.messages = 0


# -- append-only layers ----------------------------------------------------------------------
class AppendLayer:
    """Append-only geometry (line segments (k, 2, 3) or points (k, 3)) sent in chunks.

    New items go into one of ``fanout`` reusable *slot* nodes: a frame's items overwrite one
    slot's array (a small update message, no node created or removed).  When every slot has
    been used, their items are merged into one *final* node (sent once more) and the slots
    are reused; their stale copies stay drawn until overwritten, which looks the same.
    Final nodes smaller than ``final`` items (slow play: a few items per frame) are merged
    once more, ``fanout1`` at a time.  So an item is sent twice when frames bring at least
    final / fanout items (4 at the defaults), three times below that; appends of ``final``
    items or more go straight into final nodes (sent once).  A run of L items keeps at most
    about fanout + fanout1 + L / final nodes.  ``truncate`` (scrubbing back) re-sends only
    the node it cuts; ``rebuild`` sends everything at once in nodes of up to ``big`` items.
    """

    def __init__(self, view: SceneView, name: str, kind: str, *, fanout: int = 32,
                 final: int = 128, fanout1: int = 16, big: int = 8192) -> None:
        self.view = view
        self.name = name
        self.kind = kind  # "segments" | "points"
        self.fanout, self.final, self.fanout1, self.big = fanout, final, fanout1, big
        self.slots: list = []  # handles
        self.slot_items: list = []  # (items, start) live in each slot, or None (stale/empty)
        self.next_slot = 0
        self.small: list = []  # final nodes below `final` items, waiting to be merged
        self.done: list = []  # (handle, items, start), never merged again
        self.count = 0  # items drawn
        self._serial = 0
        self.style: dict = {}
        self.visible = True

    # -- nodes
    def _payload(self, items: np.ndarray) -> tuple[np.ndarray, int]:
        if self.kind == "segments":
            pts = np.ascontiguousarray(items, np.float32)
            return pts, pts.nbytes
        prec = self.style.get("precision", "float16")
        pts = np.ascontiguousarray(items, np.float32)
        return pts, items.shape[0] * 3 * (2 if prec == "float16" else 4)

    def _add_node(self, items: np.ndarray, visible: bool | None = None):
        self._serial += 1
        scene = self.view.scene
        name = f"{self.name}/n{self._serial}"
        vis = self.visible if visible is None else visible
        pts, nbytes = self._payload(items)
        if self.kind == "segments":
            handle = scene.add_line_segments(
                name, pts, self.style["color"], thickness=self.style["thickness"],
                thickness_units="screen", visible=vis)
        else:
            handle = scene.add_point_cloud(
                name, pts, self.style["color"], point_size=self.style["size"],
                point_shape=self.style.get("shape", "square"),
                precision=self.style.get("precision", "float16"), point_shading="flat",
                visible=vis)
        self.view.traffic.add(self.name, nbytes + 3, messages=2)  # create + visibility
        return handle

    def _set_items(self, handle, items: np.ndarray) -> None:
        pts, nbytes = self._payload(items)
        handle.points = pts
        self.view.traffic.add(self.name, nbytes, messages=1, overhead=UPDATE_OVERHEAD)

    def _remove(self, handle) -> None:
        handle.remove()
        self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)

    def _park(self, handle) -> None:
        """Empty a slot by moving its one item out of sight, not by hiding it: viser's
        client applies visibility a frame before points, so a slot shown again would
        flash its old items (``cells.py``)."""
        far = np.full((1, 2, 3) if self.kind == "segments" else (1, 3), -1e4, np.float32)
        self._set_items(handle, far)

    def _set_visible(self, handle, on: bool) -> None:
        if handle.visible != on:
            handle.visible = on
            self.view.traffic.add(self.name, 0, overhead=UPDATE_OVERHEAD)

    def _all_nodes(self):
        return [n for n in self.done] + [n for n in self.small]

    # -- appending
    def append(self, items: np.ndarray) -> None:
        if len(items) == 0:
            return
        start = self.count
        self.count += len(items)
        if len(items) >= self.final:
            for s in range(0, len(items), self.big):
                part = items[s: s + self.big]
                self.done.append((self._add_node(part), part, start + s))
            return
        if self.next_slot == self.fanout:
            self._merge_slots()
        i = self.next_slot
        self.next_slot += 1
        if i < len(self.slots):
            self._set_items(self.slots[i], items)
            self._set_visible(self.slots[i], self.visible)
            self.slot_items[i] = (items, start)
        else:
            self.slots.append(self._add_node(items))
            self.slot_items.append((items, start))

    def _merge_slots(self) -> None:
        live = [si for si in self.slot_items if si is not None]
        self.next_slot = 0
        if not live:
            return
        live.sort(key=lambda si: si[1])
        merged = np.concatenate([it for it, _ in live])
        node = (self._add_node(merged), merged, live[0][1])
        self.slot_items = [None] * len(self.slot_items)  # stale copies, now in `node`
        if len(merged) >= self.final:
            self.done.append(node)
            return
        self.small.append(node)
        if len(self.small) >= self.fanout1:
            self.small.sort(key=lambda n: n[2])
            items = np.concatenate([it for _, it, _ in self.small])
            for h, _, _ in self.small:
                self._remove(h)
            self.done.append((self._add_node(items), items, self.small[0][2]))
            self.small = []

    # -- going back
    def truncate(self, n: int) -> None:
        """Keep the first ``n`` items: untouched nodes stay, the one cut is re-sent."""
        if n >= self.count:
            return
        kept = []
        for handle, items, start in self._all_nodes():
            if start + len(items) <= n:
                kept.append((handle, items, start))
            else:
                self._remove(handle)
                if start < n:
                    part = items[: n - start].copy()
                    kept.append((self._add_node(part), part, start))
        self.done, self.small = kept, []
        for i, si in enumerate(self.slot_items):
            if si is None:  # stale copies: their items were in merged nodes, maybe cut now
                self._park(self.slots[i])
                continue
            items, start = si
            if start + len(items) <= n:
                continue
            if start < n:
                part = items[: n - start].copy()
                self._set_items(self.slots[i], part)
                self.slot_items[i] = (part, start)
            else:
                self._park(self.slots[i])
                self.slot_items[i] = None
        # Keep using slots after the live ones only (their order does not matter, but a
        # stale slot must not be mistaken for a live one).
        self.count = n

    def set_visible(self, on: bool) -> None:
        self.visible = bool(on)
        for handle, _, _ in self._all_nodes():
            self._set_visible(handle, self.visible)
        for handle in self.slots:
            self._set_visible(handle, self.visible)

    def clear(self) -> None:
        for handle, _, _ in self._all_nodes():
            self._remove(handle)
        for handle in self.slots:
            self._remove(handle)
        self.slots, self.slot_items, self.next_slot = [], [], 0
        self.done, self.small = [], []
        self.count = 0

    def rebuild(self, items: np.ndarray) -> None:
        """Everything at once, in nodes of up to ``big`` items."""
        self.clear()
        self.count = len(items)
        for s in range(0, len(items), self.big):
            part = items[s: s + self.big]
            self.done.append((self._add_node(part), part, s))

    @property
    def nodes(self) -> int:
        return len(self.done) + len(self.small) + len(self.slots)
