"""The legend of what is drawn now (issue 22 §2): one entry per colour the scene shows at
this frame, in the paper's words, and none for what is not drawn.

``entries(snap, view)`` reads the same snapshot the scene draws and the view's switches
(ground truth, the curve, the sensing disc, the trajectory), so the legend cannot list a
colour the grid does not show, nor miss one it does.  Colours are the palette's; the panel
renders them as swatches (``legend_html``), never as hex codes.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np

from .curve import CURVE_MAX_ITERATION
from .palette import (AGENT_COLOURS, AGENT_RGB, COMPARE_RGB, CURVE_RGB, FRONTIER,
                      FRONTIER_TRUTH, HANDOVER_RGB, HEAT, MOVER_RGB, PALETTE, PATH_RGB,
                      PIVOT_RGB, REGION_RGB, ROUTE_RGB, SENSING_RGB, SPAN_RGB, START_RGB,
                      TARGET_B_RGB, compare_agent_colours,
                      THREE_POINT_RGB, TINT0, TRAJECTORY_RGB, TRUTH, VIOLATION_RGB, VISIT0,
                      DETECTED, FREE, FOOTPRINT_RGB, OPENED_RGB, hex_rgb)
from .path import PATH_LINES_MAX_SIDE, compare_target
from .texture import opened_cells



@dataclass(frozen=True)
class Entry:
    """One legend row: its role (a stable key, for tests), its swatch colours (one, or a
    ramp) and shape ("cell", "line", "disc", "box", "ring", "diamond", "hollow"), and the words."""

    role: str
    colours: tuple[tuple[int, int, int], ...]
    shape: str
    text: str
    labels: tuple[str, ...] = ()  # a scale's number under each swatch (the visit counts)


def _rgb(c) -> tuple[int, int, int]:
    r, g, b = (int(v) for v in c)
    return (r, g, b)


def entries(snap, view=None) -> list[Entry]:
    """What the scene draws for ``snap`` now, in drawing order (cells, lines, markers)."""
    show_truth = True if view is None else bool(view.show_truth)
    show_curve = True if view is None else bool(view.show_curve)
    # the cells' colours as drawn (presentation mode's high contrast has its own)
    pal = getattr(view, "cell_palette", None)
    if pal is None:
        pal = PALETTE
    out: list[Entry] = []

    def add(role: str, colours, shape: str, text: str, labels: tuple[str, ...] = ()) -> None:
        cols = tuple(_rgb(c) for c in (colours if isinstance(colours, list) else [colours]))
        out.append(Entry(role, cols, shape, text, labels))

    blocked = np.asarray(snap.blocked, bool)
    detected = np.asarray(snap.detected, bool)
    vc = np.asarray(snap.visit_count)
    visited = vc > 0
    frontier = np.asarray(snap.frontier, np.int64)
    in_frontier = np.zeros(len(blocked), bool)
    in_frontier[frontier] = True
    spans = getattr(snap, "spans", None)
    spans = np.asarray(spans, bool) if spans is not None and show_truth else None
    several = len(snap.agents) > 1
    truth_shown = blocked & show_truth
    unknown = ~(visited | detected | in_frontier | truth_shown)
    if spans is not None:
        unknown &= ~spans

    # -- cells
    if several and unknown.any():
        add("segments", [pal[TINT0 + a.index] for a in snap.agents
                         if a.segment is not None] or [pal[FREE]], "cell",
            "not yet known, tinted by the agent whose segment it is")
    elif unknown.any():
        add("free", pal[FREE], "cell", "not yet known")
    if (truth_shown & ~visited & ~detected & ~in_frontier).any():
        add("truth", pal[TRUTH], "cell", "blocked, not yet detected (ground truth)")
    if spans is not None and spans.any():
        add("span", SPAN_RGB, "cell", "blocked at this step (a door shut, an obstacle "
            "that comes and goes)")
    opened = opened_cells(snap) & ~visited if show_truth else np.zeros(len(blocked), bool)
    if (detected & ~visited & ~opened).any():
        add("detected", pal[DETECTED], "cell", "detected obstacle, in O")
    if opened.any():
        add("opened", [pal[DETECTED], OPENED_RGB], "hollow",
            "detected, open now: in O, but the map has opened it since")
    fr_free = in_frontier & ~detected & ~visited
    fr_blocked = fr_free & truth_shown
    if (fr_free & ~fr_blocked).any():
        add("frontier", pal[FRONTIER], "cell",
            "frontier A(V, G) − O: where the next target p is chosen")
    if fr_blocked.any():
        add("frontier_truth", pal[FRONTIER_TRUTH], "cell",
            "frontier cell that is in fact blocked (ground truth)")
    if visited.any():
        top = int(min(int(vc.max()), HEAT))
        if top <= 1:
            add("visited", pal[VISIT0], "cell", "visited, in V")
        else:
            ramp = [pal[VISIT0 + i] for i in range(top)]
            most = f"{HEAT}+" if top == HEAT else str(top)
            counts = tuple(str(i + 1) for i in range(top - 1)) + (most,)
            add("visited", ramp, "scale", "visited, in V: times (darker: more)", counts)
    if getattr(snap, "regions", None):
        add("regions", REGION_RGB, "line", "region borders of the mosaic")

    # -- lines
    side = int(snap.side)
    if show_curve and side <= 2 ** CURVE_MAX_ITERATION and getattr(snap, "dim", 2) == 2:
        add("curve", CURVE_RGB, "line", "the space-filling curve, waypoints in order")
    if not several and len(snap.path) > 1 and side <= PATH_LINES_MAX_SIDE:
        add("path", PATH_RGB, "line", "modified path: the agent's walk so far")
    if not several and len(snap.route) > 1:
        add("route", ROUTE_RGB, "line", "route R to the cell before p")
    if getattr(snap, "handovers", ()):
        add("handover", HANDOVER_RGB, "line", "handover between regions")

    # -- markers
    if several:
        add("agents", [AGENT_COLOURS[a.index % len(AGENT_COLOURS)] for a in snap.agents],
            "disc", f"{len(snap.agents)} agents, each its own colour (path, disc and "
            "target; a square: stopped)")
    else:
        add("agent", AGENT_RGB, "disc", "agent c")
        # As the scene marks it (markers.Markers): between two targets p is the next one,
        # min(A(V, G) - O), the frontier's first cell.
        finished = getattr(snap.mode, "value", snap.mode) == "finished"
        if snap.target is not None or (len(frontier) and not finished):
            add("target", ROUTE_RGB, "box", "target p = min(A(V, G) − O), sensed next")
    add("start", START_RGB, "diamond", "start")
    movers = getattr(snap, "movers", None)
    if movers is not None and (np.asarray(movers) >= 0).any():
        add("movers", MOVER_RGB, "disc", "moving obstacles (movers) and their next cells")
    if snap.compare is not None:
        beside = getattr(view, "compare_layout", "side by side") == "side by side"
        kb = len(getattr(snap.compare, "agents", None) or ())
        where = ", on its own grid (right)" if beside else ""
        if kb > 1:  # B's agents in B's greens (palette.COMPARE_AGENT_COLOURS)
            add("compare", compare_agent_colours(kb), "disc",
                f"run B: its {kb} agents, each its own green (path and disc){where}")
        else:
            add("compare", COMPARE_RGB, "disc",
                f"run B: its path and agent{where}" if beside
                else "run B: its path (thin) and agent")
        # as path.ComparePath draws B's agent 0's, and agents.AgentLayers B's others'
        if compare_target(snap.compare) is not None or any(
                a.target is not None for a in (getattr(snap.compare, "agents", None) or ())):
            add("compare_target", TARGET_B_RGB, "box",
                "run B's target p and route R")
    if view is not None and getattr(view, "sensing_radius", None) is not None:
        add("sensing", SENSING_RGB, "ring", "sensing disc of radius s")
    overlay = getattr(getattr(view, "trajectory", None), "overlay", None)
    if overlay is not None and overlay.enabled:
        add("trajectory", TRAJECTORY_RGB, "line", "smoothed trajectory")
        add("footprint", FOOTPRINT_RGB, "cell", "the robot's swept footprint")
        res = overlay.result
        if res is not None and res.violations:
            add("violation", VIOLATION_RGB, "line", "a certificate violation")
        if res is not None and res.fallbacks:
            add("fallback", [PIVOT_RGB, THREE_POINT_RGB], "disc",
                "where it pivots in place or makes a three-point turn")
    return out


def _scale(colours, labels, size: int) -> str:
    """A colour map's swatches side by side, each with its number under it."""
    return "".join(
        f'<span class="sfc-step"><span class="sw" style="width:{size}px;height:{size}px;'
        f'border-radius:0;background:{hex_rgb(c)}"></span><i>{html.escape(t)}</i></span>'
        for c, t in zip(colours, labels))


def _swatch(colours, shape: str, size: int, labels: tuple[str, ...] = ()) -> str:
    if shape == "scale" and labels:
        return _scale(colours, labels, size)
    if len(colours) > 1 and shape in ("cell", "scale"):  # a ramp: the shades side by side
        w = max(4, size // 2)
        return "".join(f'<span class="sw" style="width:{w}px;height:{size}px;border-radius:0;'
                       f'background:{hex_rgb(c)}"></span>' for c in colours)
    if shape == "hollow":  # a light square inside a dark one (O's "open now")
        return (f'<span class="sw" style="width:{size}px;height:{size}px;'
                f'background:{hex_rgb(colours[1])};border:3px solid {hex_rgb(colours[0])}">'
                "</span>")
    if len(colours) > 1:
        return "".join(_swatch((c,), shape, size) for c in colours)
    c = hex_rgb(colours[0])
    if shape == "line":
        return (f'<span class="sw" style="width:{size + 4}px;height:3px;border:0;'
                f'background:{c}"></span>')
    if shape == "ring":
        return (f'<span class="sw" style="width:{size - 4}px;height:{size - 4}px;'
                f'background:transparent;border:2px solid {c}"></span>')
    if shape == "box":
        return (f'<span class="sw" style="width:{size}px;height:{size}px;'
                f'background:transparent;border:2px solid {c}"></span>')
    if shape == "diamond":
        d = int(size * 0.75)
        return (f'<span class="sw" style="width:{d}px;height:{d}px;margin:0 2px;border:0;'
                f'transform:rotate(45deg);background:{c}"></span>')
    radius = "50%" if shape == "disc" else "2px"
    return (f'<span class="sw" style="width:{size}px;height:{size}px;border-radius:{radius};'
            f'background:{c}"></span>')


def legend_html(items: list[Entry], size: int = 12) -> str:
    """The legend as compact rows of swatches and words (no colour codes)."""
    rows = "".join(
        f'<div class="sfc-legend-row" data-role="{e.role}">'
        f'<span class="sws">{_swatch(e.colours, e.shape, size, e.labels)}</span>'
        f'<span>{html.escape(e.text)}</span></div>' for e in items)
    return f'<div class="sfc-legend">{rows}</div>'
