"""``sfc-viewer figure`` of a run on voxels: small multiples of the z layers.

One panel a layer, bottom layer first, as the 2D figure draws a grid: the visited voxels V
shaded by visit count, the detected obstacles O, the blocked voxels never sensed, the path's
moves within the layer, and the curve's crossings between layers marked where the path
leaves the layer (up or down) and where it arrives.  Colours are the viewer's
(``app.scene.palette``).  Each panel's title counts what it shows, and each group of marks
carries an SVG id (``crossing-up-z3``, ...), so a reader (or a test) can find them.
"""

from __future__ import annotations

import math

import numpy as np

from sfc_core.run import RunResult, TeamResult

UP, DOWN, ARRIVE = "^", "v", "o"


def layer_counts(cells: np.ndarray, path: np.ndarray, detected: np.ndarray) -> list[dict]:
    """Per layer z: visited voxels, detected voxels, moves up and down out of it and
    arrivals into it, from one path (waypoints) on voxels ``cells`` (n, 3)."""
    depth = int(cells[:, 2].max()) + 1
    z = cells[path, 2]
    dz = np.diff(z)
    visited_z = cells[np.unique(path), 2]
    out = []
    for k in range(depth):
        out.append({
            "visited": int(np.count_nonzero(visited_z == k)),
            "detected": int(np.count_nonzero(cells[np.flatnonzero(detected), 2] == k)),
            "up": int(np.count_nonzero((z[:-1] == k) & (dz > 0))),
            "down": int(np.count_nonzero((z[:-1] == k) & (dz < 0))),
            "arrive": int(np.count_nonzero((z[1:] == k) & (dz != 0))),
        })
    return out


def voxel_figure(result: RunResult | TeamResult, *, numbers: bool | None = None):
    """The matplotlib figure of a finished voxel run (the caller saves and closes it)."""
    from app.cli.figures import hex_colour as _hex
    from app.cli.figures import pyplot

    plt = pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from app.scene.palette import (AGENT_COLOURS, AGENT_RING_RGB, DETECTED, FREE, HEAT,
                                   PALETTE, PATH_RGB, START_RGB, TRUTH, VISIT0)

    graph, planner = result.graph, result.planner
    cells = np.asarray(graph.cells, dtype=np.int64)
    side = int(cells[:, :2].max()) + 1
    depth = int(cells[:, 2].max()) + 1
    blocked = np.asarray(planner.blocked, bool)
    detected = np.asarray(planner.detected, bool)
    if isinstance(result, TeamResult):
        team = result.planner
        paths = [(np.asarray(team.path(i)), int(team.starts[i]),
                  AGENT_COLOURS[i % len(AGENT_COLOURS)], f"agent {i}") for i in range(team.k)]
    else:
        one = result.planner
        paths = [(np.asarray(one.path), int(one.start), PATH_RGB, "modified path")]
    every = np.concatenate([p for p, *_ in paths])
    visits = np.bincount(every, minlength=graph.n)
    state = np.full(graph.n, FREE, np.int64)
    seen = visits > 0
    state[seen] = VISIT0 + np.minimum(visits[seen], HEAT) - 1
    state[blocked & ~detected] = TRUTH
    state[detected] = DETECTED
    image = np.zeros((depth, side, side, 3), np.uint8)
    image[cells[:, 2], cells[:, 1], cells[:, 0]] = PALETTE[state]
    numbers = (side <= 4) if numbers is None else numbers

    ncols = math.ceil(math.sqrt(depth))
    nrows = math.ceil(depth / ncols)
    panel = 2.6 if side <= 16 else 3.4
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel * ncols, panel * nrows + 1.2),
                             squeeze=False, layout="constrained")
    for ax in axes.ravel()[depth:]:
        ax.set_visible(False)
    counts = [layer_counts(cells, p, detected) for p, *_ in paths]
    lw = 1.4 if side <= 8 else 0.9 if side <= 16 else 0.5
    ms = 6 if side <= 8 else 4 if side <= 16 else 2.5
    for k, ax in enumerate(axes.ravel()[:depth]):
        ax.imshow(image[k], origin="lower", extent=(0, side, 0, side), interpolation="nearest",
                  zorder=0)
        ax.set_xlim(0, side)
        ax.set_ylim(0, side)
        ax.patch.set_gid(f"panel-z{k}")  # the panel's frame: where its cells lie in an SVG
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        if side <= 32:
            ax.set_xticks(np.arange(side + 1), minor=True)
            ax.set_yticks(np.arange(side + 1), minor=True)
            ax.grid(which="minor", color="#e0e0e0", lw=0.3)
            ax.tick_params(which="minor", length=0)
        for a, (path, start, rgb, _label) in enumerate(paths):
            xy = cells[path, :2] + 0.5
            z = cells[path, 2]
            within = (z[:-1] == k) & (z[1:] == k)
            if within.any():
                seg = np.full((int(within.sum()) * 3, 2), np.nan)
                seg[0::3] = xy[:-1][within]
                seg[1::3] = xy[1:][within]
                ax.plot(seg[:, 0], seg[:, 1], color=_hex(rgb), lw=lw, zorder=2,
                        solid_capstyle="round", gid=f"path-a{a}-z{k}")
            dz = np.diff(z)
            for mask, marker, face, what in (
                    ((z[:-1] == k) & (dz > 0), UP, _hex(rgb), "up"),
                    ((z[:-1] == k) & (dz < 0), DOWN, _hex(rgb), "down"),
                    ((z[1:] == k) & (dz != 0), ARRIVE, "none", "arrive")):
                size = ms * (0.75 if what == "arrive" else 1.0)
                where = np.flatnonzero(mask)
                if not len(where):
                    continue
                at = xy[where + (1 if what == "arrive" else 0)]
                ax.plot(at[:, 0], at[:, 1], ls="", marker=marker, ms=size, mfc=face,
                        mec=_hex(rgb), mew=0.9, zorder=3, gid=f"crossing-{what}-a{a}-z{k}")
            if cells[start, 2] == k:
                ax.plot(*(cells[start, :2] + 0.5), "D", color=_hex(START_RGB), ms=ms + 1,
                        zorder=4, gid=f"start-a{a}")
            end = int(path[-1])
            if cells[end, 2] == k:
                ax.plot(*(cells[end, :2] + 0.5), "o", color=_hex(rgb), ms=ms + 3,
                        mec=_hex(AGENT_RING_RGB), mew=1.5, zorder=5, gid=f"end-a{a}")
        if numbers:
            for v in np.flatnonzero(cells[:, 2] == k):
                x, y = cells[v, :2]
                ax.text(x + 0.08, y + 0.92, str(v), ha="left", va="top", fontsize=6,
                        color="#37474f", zorder=6)
        c = [cs[k] for cs in counts]
        ax.set_title(f"z = {k}: V {sum(x['visited'] for x in c)}, O "
                     f"{c[0]['detected']}, up {sum(x['up'] for x in c)}, down "
                     f"{sum(x['down'] for x in c)}", fontsize=8)
    m = result.metrics
    tm = result.metrics if isinstance(result, TeamResult) else None
    team_line = (f", {tm.agents} agents: makespan {tm.makespan}, speed-up {tm.speedup:.2f}"
                 if tm else "")
    fig.suptitle(f"{result.name}\n{result.curve} iteration {result.iteration}, "
                 f"{side} x {side} x {depth} voxels{team_line}, {planner.strategy}: "
                 f"{m.moves} moves, {m.unique} voxels, {m.detected} detected; layers from "
                 f"z = 0 (bottom) up", fontsize=10)
    rgb0 = _hex(paths[0][2])
    handles = [
        (Patch(facecolor=_hex(PALETTE[VISIT0 + 1]), edgecolor="none"),
         "visited (V), darker: more visits"),
        (Patch(facecolor=_hex(PALETTE[DETECTED]), edgecolor="none"), "detected obstacle (O)"),
        (Line2D([], [], color=rgb0, lw=1.4), "path within a layer"),
        (Line2D([], [], ls="", marker=UP, mfc=rgb0, mec=rgb0, ms=6), "leaves for the layer above"),
        (Line2D([], [], ls="", marker=DOWN, mfc=rgb0, mec=rgb0, ms=6),
         "leaves for the layer below"),
        (Line2D([], [], ls="", marker=ARRIVE, mfc="none", mec=rgb0, ms=6),
         "arrives from another layer"),
        (Line2D([], [], ls="", marker="D", color=_hex(START_RGB), ms=6), "start"),
        (Line2D([], [], ls="", marker="o", color=rgb0, mec=_hex(AGENT_RING_RGB), mew=1.5,
                ms=8), "agent at the end"),
    ]
    if (blocked & ~detected).any():
        handles.insert(2, (Patch(facecolor=_hex(PALETTE[TRUTH]), edgecolor="none"),
                           "blocked, never sensed"))
    fig.legend([h for h, _ in handles], [t for _, t in handles], loc="outside lower center",
               ncol=4, fontsize=8, frameon=False)
    return fig
