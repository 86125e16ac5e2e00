"""The scene's colours: the cell palette (one index per cell state), the line and marker
colours, and the legend the panel shows."""

from __future__ import annotations

import numpy as np

FREE, TRUTH, DETECTED, FRONTIER, FRONTIER_TRUTH = 0, 1, 2, 3, 4
VISIT0 = 5  # VISIT0 + min(count, HEAT) - 1
HEAT = 6
GRIDLINE = VISIT0 + HEAT
TINT0 = GRIDLINE + 1  # TINT0 + i: a free, unknown cell of agent i's segment
REGION_RGB = (0x00, 0x00, 0x00)  # a mosaic's region borders

# One colour scheme for every mode (issue 22): each role drawn over the cells has its own
# colour (``ROLE_COLOURS``, checked pairwise in the tests).  Agent i's path and marker share
# AGENT_COLOURS[i] (the marker has a white ring, so it reads on its own path), and a lone
# agent is agent 0 whatever draws it: the classic run, a changing map, Compare's run A.  The
# first four are told apart with deuteranopia too (Machado et al. 2009, ``colour_vision``):
# red, bluish green, wine, indigo; none is a cell state's blue, the frontier's yellow, the
# route's orange, the movers' violet or Compare's run B's blue.
AGENT_COLOURS: list[tuple[int, int, int]] = [
    (0xE6, 0x39, 0x46), (0x00, 0x9E, 0x73), (0x88, 0x22, 0x55), (0x33, 0x22, 0x88),
    # agents 4..15: apart from the above and from each other (CIE76 >= 30), not checked
    # for colour blindness
    (0x0B, 0xE6, 0x0B), (0x6B, 0x8C, 0x07), (0xCA, 0xE6, 0x0B), (0xE6, 0x7E, 0xD9),
    (0x7E, 0xE6, 0x7E), (0x0B, 0x0B, 0xE6), (0x40, 0x59, 0x31), (0xE6, 0x7E, 0x8B),
    (0xE6, 0x0B, 0x94), (0x59, 0x04, 0x04), (0x8B, 0x7E, 0xE6), (0x8C, 0x07, 0x8C),
]
TINT_SHARE = 0.22  # a segment's tint: this share of its agent's colour over a free cell

PALETTE = np.array(
    [
        (0xF6, 0xF5, 0xF0),  # free, unknown
        (0x9A, 0xA3, 0xB5),  # blocked, not yet detected (ground truth)
        (0x1F, 0x1F, 0x24),  # detected obstacle O
        (0xFF, 0xD1, 0x66),  # frontier A(V,G) - O
        (0xC9, 0xA8, 0x5A),  # frontier cell that is blocked (not yet sensed)
        *([(0, 0, 0)] * 6),  # visited 1 .. 6+ times: VISIT_RAMP, below
        (0xD2, 0xD0, 0xC8),  # grid line
    ],
    dtype=np.uint8,
)


def lab_to_srgb(lab: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (D65) to 8-bit sRGB, clipped to the gamut."""
    lab = np.asarray(lab, float).reshape(-1, 3)
    fy = (lab[:, 0] + 16) / 116
    f = np.stack([fy + lab[:, 1] / 500, fy, fy - lab[:, 2] / 200], axis=1)
    xyz = np.where(f > 6 / 29, f ** 3, 3 * (6 / 29) ** 2 * (f - 4 / 29))
    xyz *= np.array([0.95047, 1.0, 1.08883])
    m = np.array([[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415],
                  [0.0557, -0.2040, 1.0570]])
    lin = np.clip(xyz @ m.T, 0, 1)
    rgb = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    return np.round(rgb * 255).astype(np.uint8)


def visit_ramp(n: int = HEAT) -> np.ndarray:
    """The visit counts' colour map, (n, 3) uint8 from once to n+ times: perceptually
    sequential, in equal steps of CIE lightness L* (92 down to 30) at one blue hue with
    the chroma rising, so each revisit level is as far from the next as any other and the
    order reads without a key (issue 22 §5); blue, which no agent, the frontier nor the
    obstacles use."""
    t = np.linspace(0.0, 1.0, n)
    hue = np.radians(255.0)
    light = 92.0 - 62.0 * t
    chroma = 12.0 + 33.0 * t
    return lab_to_srgb(np.stack([light, chroma * np.cos(hue), chroma * np.sin(hue)], axis=1))


VISIT_RAMP = visit_ramp()
PALETTE[VISIT0: VISIT0 + HEAT] = VISIT_RAMP
PALETTE = np.concatenate([PALETTE, np.round(
    (1 - TINT_SHARE) * PALETTE[FREE] + TINT_SHARE * np.array(AGENT_COLOURS)).astype(np.uint8)])
# Obstacles that change with time (issue 12): a cell a span blocks at the cursor's step (a
# door shut, an obstacle from now), in a brown none of the other states use; the movers.
SPAN = len(PALETTE)
SPAN_RGB = (0x8D, 0x5B, 0x2E)
# A detected cell that is open now (a door that opened after it was sensed shut, a mover's
# cell it has left): still in O until it is sensed again, drawn as a white square inside O's
# dark one (hollow: open now), so the map shows what the agent does not know yet.
OPENED = SPAN + 1
OPENED_RGB = (0xFF, 0xFF, 0xFF)
PALETTE = np.concatenate([PALETTE, np.array([SPAN_RGB, OPENED_RGB], np.uint8)])
# Compare's run B (issue 22 §3): its agents in B's scheme of greens, agent 0 the deep green
# a lone B is drawn in; the four are apart from each other (with deuteranopia too), from
# every role below, from A's first four agents and from every cell state (CIE76 >= 20,
# tests/gui/test_palette_roles.py).  B's agents past four repeat them in order.
COMPARE_AGENT_COLOURS: list[tuple[int, int, int]] = [
    (0x1B, 0x5E, 0x20), (0x76, 0xB9, 0x00), (0x01, 0x3A, 0x20), (0x56, 0x82, 0x03)]
# ... and the faint tint of each B agent's segment on B's grid, as A's agents' (TINT0)
TINT_B0 = len(PALETTE)
PALETTE = np.concatenate([PALETTE, np.round(
    (1 - TINT_SHARE) * PALETTE[FREE] + TINT_SHARE * np.array(COMPARE_AGENT_COLOURS)
).astype(np.uint8)])


def compare_agent_colours(k: int) -> list[tuple[int, int, int]]:
    """The colours of run B's agents 0 .. k - 1."""
    n = len(COMPARE_AGENT_COLOURS)
    return [COMPARE_AGENT_COLOURS[i % n] for i in range(k)]


def tint_b(i: int) -> int:
    """The palette index of run B's agent i's segment tint."""
    return TINT_B0 + i % len(COMPARE_AGENT_COLOURS)


MOVER_RGB = (0xB0, 0x3B, 0xEB)
MOVER_TRAIL_RGB = (0xDF, 0xB8, 0xF6)
PATH_RGB = AGENT_COLOURS[0]  # the lone agent's path
CURVE_RGB = (0x8A, 0x8F, 0x98)
ROUTE_RGB = (0xF7, 0x7F, 0x00)
TARGET_RGB = (0xF7, 0x7F, 0x00)
AGENT_RGB = AGENT_COLOURS[0]  # ... and its marker
AGENT_RING_RGB = (0xFF, 0xFF, 0xFF)  # the ring round every agent's marker
START_RGB = (0x11, 0x8A, 0xB2)
COMPARE_RGB = COMPARE_AGENT_COLOURS[0]  # compare mode's run B: path and agent
# ... and B's target p and route R: a turquoise, apart from every other role and cell
# state (CIE76 >= 30; A's p and R are the orange above)
TARGET_B_RGB = (0x00, 0xCE, 0xD1)
ROUTE_B_RGB = TARGET_B_RGB
HANDOVER_RGB = (0x6F, 0x4E, 0x37)  # a mosaic's handover crossings: the B -> C steps
SENSING_RGB = (0x00, 0x6D, 0x77)  # the sensing disc around the agent
# The smoothed trajectory (issue 14): its curve, the robot's swept footprint, violations of
# its certificate and the corners it could not smooth (pivot in place, three-point turn).
TRAJECTORY_RGB = (0x14, 0x21, 0x3D)
FOOTPRINT_RGB = (0xA7, 0xC9, 0x57)
VIOLATION_RGB = (0xFF, 0x00, 0x00)
PIVOT_RGB = (0xD6, 0x33, 0x84)
THREE_POINT_RGB = (0x6A, 0x4C, 0x93)
BLOCK_DETECTED_RGB = (0x2A, 0x2A, 0x30)
BLOCK_TRUTH_RGB = (0x70, 0x7A, 0x90)
PAINT_BOX_RGB = (0xFF, 0x00, 0xFF)  # the cells a Shift/Ctrl+drag box will paint or erase

# Every role drawn as a mark over the cells (a line, a marker, a square): no two alike.
ROLE_COLOURS: dict[str, tuple[int, int, int]] = {
    **{f"agent {i}": AGENT_COLOURS[i] for i in range(4)},
    "target p and route R": TARGET_RGB,
    "start": START_RGB,
    "movers": MOVER_RGB,
    "compare: run B": COMPARE_RGB,
    **{f"compare: run B's agent {i}": COMPARE_AGENT_COLOURS[i] for i in range(1, 4)},
    "compare: run B's target p and route R": TARGET_B_RGB,
    "original curve": CURVE_RGB,
    "sensing disc": SENSING_RGB,
    "trajectory": TRAJECTORY_RGB,
    "trajectory footprint": FOOTPRINT_RGB,
    "trajectory violation": VIOLATION_RGB,
    "pivot in place": PIVOT_RGB,
    "three-point turn": THREE_POINT_RGB,
    "handover": HANDOVER_RGB,
    "region border": REGION_RGB,
    "paint box (while dragging)": PAINT_BOX_RGB,
}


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
    (hex_rgb(PATH_RGB), "agent c (disc, white ring) and its modified path (bold; when long, "
     "its older part is an image)"),
    (hex_rgb(CURVE_RGB), "original curve (faint)"),
    (hex_rgb(ROUTE_RGB), "target p (box) and route R"),
    (hex_rgb(START_RGB), "start"),
    (hex_rgb(COMPARE_RGB), "compare: run B's path (thin) and agent"),
    (hex_rgb(TARGET_B_RGB), "compare: run B's target p (box) and route R"),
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
