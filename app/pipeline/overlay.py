"""What a replay shows beside the viewer's drawing: a replay carries the scene only, never the
GUI panel, so the title and step, the narration of the frame's last event (the event log's
line, in the paper's words) and a legend of only what this run draws are scene labels and
swatches beside the grid.  The camera frames the grid and the legend together."""

from __future__ import annotations

import math

import numpy as np

from app.scene.curve import CURVE_MAX_ITERATION, LABEL_MAX_ITERATION
from app.scene.geometry import WORLD
from app.scene.palette import (AGENT_COLOURS, AGENT_RGB, BLOCK_DETECTED_RGB, BLOCK_TRUTH_RGB,
                               CURVE_RGB, DETECTED, FREE, FRONTIER, FRONTIER_TRUTH, HEAT,
                               MOVER_RGB, MOVER_TRAIL_RGB, PALETTE, PATH_RGB, REGION_RGB,
                               ROUTE_RGB, SPAN_RGB, START_RGB, TRAJECTORY_RGB, TRUTH, VISIT0)

TEXT_H = 0.026 * WORLD  # the narration's letters, in scene units
LEGEND_H = 0.022 * WORLD
ROW = 0.034 * WORLD  # a legend row
LEGEND_X = 1.025 * WORLD  # the legend's swatches stand right of the grid
LEGEND_W = 0.46 * WORLD  # room for the longest entry
ASPECT = 1.6  # the page's width over height the camera frames for (a slide, an iframe)
MAX_AGENT_ROWS = 6


def legend_entries(first, last, trajectory: bool) -> list[tuple[tuple[int, ...], str]]:
    """(colour, text) of each thing this run's replay draws, from its first and last
    snapshots."""
    rgb = lambda c: tuple(int(v) for v in c)  # noqa: E731
    rows: list[tuple[tuple[int, ...], str]] = []
    voxels = getattr(last, "dim", 2) == 3
    blocked = bool(np.asarray(last.blocked).any())
    if voxels:
        if blocked:
            rows.append((rgb(BLOCK_TRUTH_RGB), "blocked, not yet detected"))
        if np.asarray(last.detected).any():
            rows.append((rgb(BLOCK_DETECTED_RGB), "detected obstacle O"))
    else:
        rows.append((rgb(PALETTE[FREE]), "free, not yet known"))
        if blocked:
            rows.append((rgb(PALETTE[TRUTH]), "blocked, not yet detected (truth)"))
        if np.asarray(last.detected).any():
            rows.append((rgb(PALETTE[DETECTED]), "detected obstacle O"))
        rows.append((rgb(PALETTE[FRONTIER]), "frontier A(V,G) − O"))
        if blocked:
            rows.append((rgb(PALETTE[FRONTIER_TRUTH]), "frontier cell that is blocked"))
    rows.append((rgb(PALETTE[VISIT0]), "visited V, once"))
    if int(np.asarray(last.visit_count).max(initial=0)) > 1:
        rows.append((rgb(PALETTE[VISIT0 + HEAT - 1]), f"visited {HEAT}+ times (darker: more)"))
    agents = last.agents
    if len(agents) > 1:
        for a in agents[:MAX_AGENT_ROWS]:
            rows.append((rgb(AGENT_COLOURS[a.index % len(AGENT_COLOURS)]),
                         f"agent {a.index}: path, marker, its segment's tint"))
        if len(agents) > MAX_AGENT_ROWS:
            rows.append((rgb(AGENT_COLOURS[MAX_AGENT_ROWS % len(AGENT_COLOURS)]),
                         f"… {len(agents)} agents, each its own colour"))
    elif len(agents) == 1:
        rows.append((rgb(AGENT_COLOURS[0]), "agent c and its modified path"))
        rows.append((rgb(ROUTE_RGB), "target p (box) and route R"))
    elif rgb(PATH_RGB) == rgb(AGENT_RGB):
        rows.append((rgb(AGENT_RGB), "agent c and its modified path"))
        rows.append((rgb(ROUTE_RGB), "target p (box) and route R"))
    else:
        rows.append((rgb(PATH_RGB), "modified path"))
        rows.append((rgb(AGENT_RGB), "agent c"))
        rows.append((rgb(ROUTE_RGB), "target p (box) and route R"))
    rows.append((rgb(START_RGB), "start"))
    if last.movers is not None and len(last.movers):
        rows.append((rgb(MOVER_RGB), "mover (an obstacle that walks)"))
        rows.append((rgb(MOVER_TRAIL_RGB), "a mover's next cells"))
    if getattr(last, "spans", None) is not None:
        rows.append((rgb(SPAN_RGB), "blocked at this step (by the schedule)"))
    if not voxels and int(last.side) <= 2 ** CURVE_MAX_ITERATION:
        numbers = (last.cell_block is None and last.iteration <= LABEL_MAX_ITERATION
                   and int(last.side) <= 2 ** LABEL_MAX_ITERATION)
        rows.append((rgb(CURVE_RGB), "original curve (faint)" + (", waypoint numbers"
                                                                 if numbers else "")))
    if last.regions:
        rows.append((rgb(REGION_RGB), "a mosaic region's border"))
    if trajectory:
        rows.append((rgb(TRAJECTORY_RGB), "smoothed trajectory"))
    return rows


def headline(snap, title: str) -> str:
    m = snap.metrics
    steps = "clock step" if snap.agents else "step"
    return (f"{title} · {steps} {snap.clock:,} / {snap.clock_total:,} · "
            f"{int(m['moves']):,} moves · coverage {float(m['coverage']):.0f} %")


def narration(snap) -> str:
    return snap.log[-1] if snap.log else "start: nothing visited yet"


class ReplayOverlay:
    """The title, the narration and the legend, as scene nodes under ``/replay``."""

    def __init__(self, scene, title: str, note: str = "") -> None:
        self.scene = scene
        self.title = title
        self.note = note
        self.head = None
        self.line = None
        self.rows: list[tuple[tuple[int, ...], str]] = []

    def build(self, first, last, view, trajectory: bool = False) -> None:
        """The legend and the camera, from the run's first and last snapshots (after the
        view drew the first)."""
        sc = self.scene
        voxels = getattr(first, "dim", 2) == 3
        self.rows = legend_entries(first, last, trajectory)
        # viser rebuilds every label of a group (same depth test, same font bucket) when one
        # label's text changes: the two that change each frame get a group of their own
        # (depth-tested; nothing lies over them), or the legend would be rebuilt each frame
        # and, on a slow client, never be drawn.
        if voxels:
            # Seen obliquely: the text at a fixed size on screen, over the cube's top back
            # edge; the legend a column down the right of the cube (rows step down in z).
            def font(h: float, changing: bool = False) -> dict:
                return dict(font_size_mode="screen", font_screen_scale=h / TEXT_H * 1.1,
                            depth_test=changing)

            head_at = (-0.1 * WORLD, -0.1 * WORLD, 1.25 * WORLD)
            line_at = head_at
            line_anchor = "top-left"
            note_at = (WORLD, 0.0, -0.05 * WORLD)
            rows_at = [(1.2 * WORLD, 0.85 * WORLD, WORLD - (i + 0.5) * 0.075 * WORLD)
                       for i in range(len(self.rows))]
            text_off = np.array([0.0, 0.05 * WORLD, 0.0])
            title_at = (1.2 * WORLD, 0.85 * WORLD, 1.02 * WORLD)
            swatch = 0.02 * WORLD
        else:
            def font(h: float, changing: bool = False) -> dict:
                return dict(font_size_mode="scene", font_scene_height=h, depth_test=changing)

            head_at = (0.0, WORLD + 0.075 * WORLD, 0.02)
            line_at = (0.0, WORLD + 0.04 * WORLD, 0.02)
            line_anchor = "bottom-left"
            note_at = (0.0, -0.02 * WORLD, 0.02)
            rows_at = [(LEGEND_X, WORLD - (i + 0.5) * ROW, 0.02) for i in range(len(self.rows))]
            text_off = np.array([0.022 * WORLD, 0.0, 0.0])
            title_at = (LEGEND_X - 0.01 * WORLD, WORLD + 0.004 * WORLD, 0.02)
            swatch = 0.011 * WORLD
        self.head = sc.add_label("/replay/head", headline(first, self.title), position=head_at,
                                 anchor="bottom-left", **font(TEXT_H, True))
        self.line = sc.add_label("/replay/narration", narration(first), position=line_at,
                                 anchor=line_anchor, **font(0.85 * TEXT_H, True))
        if self.note:
            sc.add_label("/replay/note", self.note, position=note_at, anchor="top-left",
                         **font(0.8 * TEXT_H))
        pts = np.array(rows_at, np.float32).reshape(-1, 3)
        cols = np.array([c for c, _ in self.rows], np.uint8).reshape(-1, 3)
        sc.add_label("/replay/legend/title", "legend", position=title_at, anchor="bottom-left",
                     **font(LEGEND_H))
        sc.add_point_cloud("/replay/legend/swatches", pts, cols, point_size=swatch,
                           point_shape="square")
        for i, (_, text) in enumerate(self.rows):
            sc.add_label(f"/replay/legend/{i}", text, position=tuple(pts[i] + text_off),
                         anchor="center-left", **font(LEGEND_H))
        if voxels:
            self.frame_voxels(view.server)
        else:
            self.frame_camera(view.server, len(self.rows))

    def frame_voxels(self, server) -> None:
        """The viewer's oblique view of the cube, from further back and turned right, so the
        title over the cube and the legend right of it are in view."""
        cam = server.initial_camera
        look = np.array([0.62, 0.55, 0.5]) * WORLD
        pos = np.array(cam.position, float)
        base = np.array(cam.look_at, float)
        cam.look_at = tuple(look)
        cam.position = tuple(look + 1.25 * (pos - base))

    def frame_camera(self, server, rows: int) -> None:
        """Straight down on the grid and the legend (as the viewer looks, a hair off the
        vertical so that up on the screen is +y), wide enough for both."""
        x0, x1 = -0.02 * WORLD, LEGEND_X + LEGEND_W
        y0 = (-0.06 if self.note else -0.02) * WORLD
        y1 = WORLD + 0.11 * WORLD
        y0 = min(y0, WORLD - (rows + 1) * ROW)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        fov = math.radians(14)
        half = max((y1 - y0) / 2, (x1 - x0) / 2 / ASPECT) * 1.03
        h = half / math.tan(fov / 2)
        cam = server.initial_camera
        cam.fov = fov
        cam.position = (cx, cy - 1e-3 * h, h)
        cam.look_at = (cx, cy, 0.0)
        cam.up = (0.0, 0.0, 1.0)

    def update(self, snap) -> None:
        if self.head is None or self.line is None:
            return
        for node, text in ((self.head, headline(snap, self.title)),
                           (self.line, narration(snap))):
            if node.text != text:  # each assignment is a message
                node.text = text
