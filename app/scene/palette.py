"""The scene's colours: the cell palette (one index per cell state), the line and marker
colours, and the legend the panel shows."""

from __future__ import annotations

import numpy as np

FREE, TRUTH, DETECTED, FRONTIER, FRONTIER_TRUTH = 0, 1, 2, 3, 4
VISIT0 = 5  # VISIT0 + min(count, HEAT) - 1
HEAT = 6
GRIDLINE = VISIT0 + HEAT
TINT0 = GRIDLINE + 1  # TINT0 + i: a free, unknown cell of agent i's segment
REGION_RGB = (0x1F, 0x3A, 0x93)  # a mosaic's region borders

# Several agents (issue 11): one colour per agent (path, marker and segment tint), none of
# them the cells' blues, the frontier's yellow or the route's orange.
AGENT_COLOURS: list[tuple[int, int, int]] = [
    (0xE6, 0x39, 0x46), (0x2B, 0x93, 0x48), (0x9D, 0x4E, 0xDD), (0xC2, 0x18, 0x5B),
    (0x8C, 0x56, 0x4B), (0x00, 0x89, 0x7B), (0x80, 0x80, 0x00), (0xFF, 0x5D, 0xA2),
    (0x1B, 0x43, 0x32), (0x80, 0x00, 0x00), (0x3A, 0x0C, 0xA3), (0xB8, 0x86, 0x0B),
    (0x0E, 0x74, 0x90), (0x65, 0xA3, 0x0D), (0x6D, 0x59, 0x7A), (0x4A, 0x4E, 0x69),
]
TINT_SHARE = 0.22  # a segment's tint: this share of its agent's colour over a free cell

PALETTE = np.array(
    [
        (0xF6, 0xF5, 0xF0),  # free, unknown
        (0x9A, 0xA3, 0xB5),  # blocked, not yet detected (ground truth)
        (0x1F, 0x1F, 0x24),  # detected obstacle O
        (0xFF, 0xD1, 0x66),  # frontier A(V,G) - O
        (0xC9, 0xA8, 0x5A),  # frontier cell that is blocked (not yet sensed)
        (0xD4, 0xE6, 0xF7),  # visited once
        (0xAC, 0xCB, 0xEC),  # twice
        (0x82, 0xAE, 0xDE),  # 3
        (0x5B, 0x8F, 0xCC),  # 4
        (0x3C, 0x6F, 0xB0),  # 5
        (0x25, 0x4F, 0x8A),  # 6 or more
        (0xD2, 0xD0, 0xC8),  # grid line
    ],
    dtype=np.uint8,
)
PALETTE = np.concatenate([PALETTE, np.round(
    (1 - TINT_SHARE) * PALETTE[FREE] + TINT_SHARE * np.array(AGENT_COLOURS)).astype(np.uint8)])
# Obstacles that change with time (issue 12): a cell a span blocks at the cursor's step (a
# door shut, an obstacle from now), in a brown none of the other states use; the movers.
SPAN = len(PALETTE)
SPAN_RGB = (0x8D, 0x5B, 0x2E)
# A detected cell that is open now (a door that opened after it was sensed shut, a mover's
# cell it has left): still in O until it is sensed again, drawn as a pale square inside O's
# dark one, so the map shows what the agent does not know yet.
OPENED = SPAN + 1
OPENED_RGB = (0xA8, 0xE6, 0xCF)
PALETTE = np.concatenate([PALETTE, np.array([SPAN_RGB, OPENED_RGB], np.uint8)])
MOVER_RGB = (0x6A, 0x1B, 0x9A)
MOVER_TRAIL_RGB = (0xC8, 0xA8, 0xDC)
PATH_RGB = (0xE6, 0x39, 0x46)
CURVE_RGB = (0x8A, 0x8F, 0x98)
ROUTE_RGB = (0xF7, 0x7F, 0x00)
TARGET_RGB = (0xF7, 0x7F, 0x00)
AGENT_RGB = (0x06, 0xA7, 0x7D)
START_RGB = (0x11, 0x8A, 0xB2)
COMPARE_RGB = (0x7B, 0x2C, 0xBF)  # compare mode's run B: path and agent
HANDOVER_RGB = (0x00, 0x5F, 0x73)  # a mosaic's handover crossings: the B -> C steps
SENSING_RGB = (0x2A, 0x9D, 0x8F)  # the sensing disc around the agent
# The smoothed trajectory (issue 14): its curve, the robot's swept footprint, violations of
# its certificate and the corners it could not smooth (pivot in place, three-point turn).
TRAJECTORY_RGB = (0x14, 0x21, 0x3D)
FOOTPRINT_RGB = (0x2B, 0x93, 0x48)
VIOLATION_RGB = (0xFF, 0x00, 0x00)
PIVOT_RGB = (0xD6, 0x33, 0x84)
THREE_POINT_RGB = (0x6A, 0x4C, 0x93)
BLOCK_DETECTED_RGB = (0x2A, 0x2A, 0x30)
BLOCK_TRUTH_RGB = (0x70, 0x7A, 0x90)


def hex_rgb(rgb) -> str:
    r, g, b = (int(c) for c in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


LEGEND = [
    (hex_rgb(PALETTE[FREE]), "free, not yet known"),
    (hex_rgb(PALETTE[TRUTH]), "blocked, not yet detected (ground truth)"),
    (hex_rgb(PALETTE[DETECTED]), "detected obstacle (O)"),
    (hex_rgb(OPENED_RGB), "detected, open now: in O, but the map has opened it since "
     "(sensed again on a retry)"),
    (hex_rgb(PALETTE[FRONTIER]), "frontier A(V,G) − O"),
    (hex_rgb(PALETTE[FRONTIER_TRUTH]), "frontier cell that is actually blocked (ground truth)"),
    (hex_rgb(PALETTE[VISIT0]), "visited (V), once"),
    (hex_rgb(PALETTE[VISIT0 + HEAT - 1]), f"visited {HEAT}+ times (revisit heat)"),
    (hex_rgb(PATH_RGB), "modified path (bold; when long, its older part is an image)"),
    (hex_rgb(CURVE_RGB), "original curve (faint)"),
    (hex_rgb(ROUTE_RGB), "target p (box) and route R"),
    (hex_rgb(AGENT_RGB), "agent c"),
    (hex_rgb(START_RGB), "start"),
    (hex_rgb(COMPARE_RGB), "compare: run B's path (thin) and agent"),
    (hex_rgb(SENSING_RGB), "sensing disc of radius s (when shown)"),
    (hex_rgb(AGENT_COLOURS[1]), "several agents: each its own colour (path, marker, "
     "faint tint of its segment; a square marker: stopped)"),
    (hex_rgb(TRAJECTORY_RGB), "trajectory (when shown): the smoothed curve; with several "
     "agents a dark shade of each one's colour"),
    (hex_rgb(FOOTPRINT_RGB), "trajectory: the robot's swept footprint (shaded)"),
    (hex_rgb(VIOLATION_RGB), "trajectory: a certificate violation (curvature or clearance)"),
    (hex_rgb(PIVOT_RGB), "trajectory fallback: pivot in place (diamond); three-point turn "
     f"(square, {hex_rgb(THREE_POINT_RGB)})"),
]


def legend_html() -> str:
    rows = "".join(
        f'<div style="display:flex;align-items:center;gap:6px;margin:1px 0">'
        f'<span style="display:inline-block;width:14px;height:14px;border-radius:2px;'
        f'border:1px solid #888;background:{colour}"></span>'
        f'<span style="font-size:12px">{text}</span></div>'
        for colour, text in LEGEND
    )
    return f'<div style="padding:2px 8px">{rows}</div>'
