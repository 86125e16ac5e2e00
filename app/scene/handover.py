"""A mosaic's handover crossing in the scene: the points A, B and C of each handover as
labels, and the B -> C step as a line once the agent has crossed."""

from __future__ import annotations

import numpy as np

from .append import Traffic
from .geometry import WORLD, Z_MARK, Z_ROUTE
from .palette import HANDOVER_RGB

# Where handover labels sharing a waypoint sit: the first above it, the next below, ...
HANDOVER_ANCHORS = ("bottom-center", "top-center", "center-left", "center-right")


class HandoverMarks:
    """The handover labels and lines drawn, by (handover j, "A" | "B" | "C" | "BC")."""

    def __init__(self, scene, traffic: Traffic) -> None:
        self.scene = scene
        self.traffic = traffic
        # (handover j, "A" | "B" | "C" | "BC") -> (key, scene node)
        self.nodes: dict = {}
        self._key: tuple | None = None

    def update(self, snap, centres: np.ndarray | None, grid_key) -> None:
        """The handovers A -> B -> C of the run so far, each point labelled from the event
        the agent reached it at (scrubbing back takes them away again), and the B -> C
        step drawn once the agent has crossed."""
        cen = centres
        t = int(snap.t)
        want: dict[tuple, tuple] = {}
        handovers = snap.handovers
        # Labels on one waypoint (C1 is often A2: the region entered at C is left from
        # there) go on different sides of it instead of on top of each other.
        sharing: dict[int, list] = {}
        for j, h in enumerate(handovers):
            for name, v in (("A", h.a), ("B", h.b), ("C", h.c)):
                sharing.setdefault(int(v), []).append((j, name))
        if cen is not None:
            for j, h in enumerate(handovers):
                for name, v, at in (("A", h.a, h.t_a), ("B", h.b, h.t_b), ("C", h.c, h.t_c)):
                    if t >= at:
                        side = sharing[int(v)].index((j, name))
                        anchor = HANDOVER_ANCHORS[min(side, len(HANDOVER_ANCHORS) - 1)]
                        want[(j, name)] = (v, anchor if len(sharing[int(v)]) > 1
                                           else "center-center")
                if t >= h.t_c:
                    want[(j, "BC")] = (h.b, h.c)
        key = (grid_key, tuple(sorted(want.items())))
        if key == self._key:
            return
        self._key = key
        for k in [k for k in self.nodes if k not in want
                  or self.nodes[k][0] != (grid_key, want[k])]:
            self.nodes.pop(k)[1].remove()
        for (j, name), cells in want.items():
            if (j, name) in self.nodes:
                continue
            assert cen is not None  # want is empty without the centres
            if name == "BC":
                seg = np.stack([cen[cells[0]], cen[cells[1]]])[None].copy()
                seg[:, :, 2] = Z_ROUTE * WORLD
                node = self.scene.add_line_segments(
                    f"/handover/{j}/BC", seg, HANDOVER_RGB, thickness=4.0,
                    thickness_units="screen")
                self.traffic.add("handover", seg.nbytes)
            else:
                x, y = (float(u) for u in cen[cells[0], :2])
                node = self.scene.add_label(
                    f"/handover/{j}/{name}", f"{name}{j + 1}", position=(x, y, Z_MARK * WORLD),
                    font_screen_scale=0.9, anchor=cells[1])
            self.nodes[(j, name)] = ((grid_key, cells), node)

