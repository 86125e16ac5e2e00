"""Static figures in the paper's style (``sfc-viewer figure``) and sweep plots
(``sfc-viewer plot``), with matplotlib, the optional ``[figures]`` extra.

A figure shows what the paper's Fig. "normal" shows: the grid, G faint, the SFC, the modified
path bold, the blocked cells shaded with the detected ones marked, and the waypoint numbers at
small iterations.  Its colours are the viewer's (``app.scene.palette``), as the recordings'
are: the same path, agents, start, obstacles and trajectory marks in all three.  Each number
sits in its cell's top-left corner with a white halo, clear of the path through the centres.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

from app.outputs import check_output, write_atomic
from sfc_core.run import RunResult, TeamResult

FORMATS = (".svg", ".png", ".pdf")


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise ValueError("figure: needs matplotlib; pip install 'sfc-viewer[figures]'") from None
    matplotlib.use("Agg")  # files only: never a window, never a display
    import matplotlib.pyplot as plt

    return plt


def check_figure_output(out: Path) -> None:
    """ValueError (bad path) or OutputError (the folder refuses a file), before any work."""
    if out.suffix.lower() not in FORMATS:
        raise ValueError(f"-o: {out.name} must end in {', '.join(FORMATS)}")
    check_output(out)


def _save(fig, out: Path, layout: bool = True) -> Path:
    """Lay out (unless the figure is laid out already), write through a temporary file (a
    full disk leaves no half-written figure) and close the figure, whatever happens."""
    if layout:
        fig.tight_layout()
    try:  # "tight": a legend placed outside the panels is kept in the file
        write_atomic(out, lambda tmp: fig.savefig(tmp, format=out.suffix.lower()[1:],
                                                  bbox_inches="tight"))
    finally:
        _pyplot().close(fig)
    return out


def _hex(rgb) -> str:
    return "#" + "".join(f"{int(c):02x}" for c in rgb)


hex_colour = _hex  # for the voxel figure (app/cli/figures3d.py)
pyplot = _pyplot


def draw_run(result: RunResult | TeamResult, out: Path, *, numbers: bool | None = None,
             trajectories: list | None = None) -> Path:
    """Write a figure of a finished run; numbers default to on at iterations <= 3.
    ``trajectories``: ``smooth_run``'s (trajectory, certificate) pairs, drawn over the path
    with their fallbacks and violations."""
    check_figure_output(out)
    if result.graph.cells.shape[1] == 3:  # voxels: small multiples of the z layers
        from app.cli.figures3d import voxel_figure

        if trajectories:
            raise ValueError("--trajectory: a trajectory is smoothed in the plane; this run "
                             "is on 3D voxels (leave --trajectory out)")
        return _save(voxel_figure(result, numbers=numbers), out, layout=False)
    return _save(run_figure(result, numbers=numbers, trajectories=trajectories), out)


def run_figure(result: RunResult | TeamResult, *, numbers: bool | None = None,
               trajectories: list | None = None):
    """The matplotlib figure ``draw_run`` writes (the caller closes it)."""
    plt = _pyplot()
    from matplotlib.artist import Artist
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    from app.scene.palette import (AGENT_COLOURS, AGENT_RING_RGB, CURVE_RGB, DETECTED,
                                   PALETTE, PATH_RGB, PIVOT_RGB, START_RGB, TRAJECTORY_RGB,
                                   TRUTH, VIOLATION_RGB)

    o_rgb, truth_rgb = _hex(PALETTE[DETECTED]), _hex(PALETTE[TRUTH])
    ring = _hex(AGENT_RING_RGB)

    graph, planner = result.graph, result.planner
    n = graph.n
    # Everything in unit-square coordinates, so a mosaic of mixed cell sizes draws the same way.
    sz = np.full(n, 1 / np.sqrt(n)) if graph.areas is None else np.sqrt(graph.areas)
    centres = graph.centres
    lo = centres - sz[:, None] / 2
    blocked = planner.blocked
    detected = planner.detected
    numbers = (n <= 64) if numbers is None else numbers
    size = 6.0 if n <= 256 else 8.0
    fig, ax = plt.subplots(figsize=(size, size))
    ax.set_aspect("equal")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xticks([])
    ax.set_yticks([])
    for v in np.flatnonzero(blocked | detected):
        (x, y), d = lo[v], sz[v]
        ax.add_patch(Rectangle((x, y), d, d, facecolor=o_rgb if detected[v] else truth_rgb,
                               edgecolor="none", zorder=1))
    if n <= 4096:
        ax.add_collection(PatchCollection(
            [Rectangle(tuple(lo[v]), sz[v], sz[v]) for v in range(n)], facecolor="none",
            edgecolor="#e0e0e0", linewidth=0.5, zorder=0))
        e = graph.edges
        ax.add_collection(LineCollection(list(np.stack([centres[e[:, 0]], centres[e[:, 1]]], 1)),
                                         colors="#cfd8dc", linewidths=0.4, zorder=0.5))
    ax.plot(centres[:, 0], centres[:, 1], color=_hex(CURVE_RGB), lw=1.0, zorder=3,
            label=f"{result.curve} curve")
    # As the viewer draws them: agent i's path and its disc (white ring) in AGENT_COLOURS[i],
    # the lone agent's in agent 0's; the start a diamond.
    if isinstance(result, TeamResult):
        team = result.planner
        ends = [(team.path(i), team.starts[i], AGENT_COLOURS[i % len(AGENT_COLOURS)],
                 f"agent {i}") for i in range(team.k)]
    else:
        one = result.planner
        ends = [(one.path, one.start, PATH_RGB, "modified path")]
    for path_idx, _start, rgb, label in ends:
        path = centres[np.asarray(path_idx)]
        ax.plot(path[:, 0], path[:, 1], color=_hex(rgb), lw=2.4 if n <= 1024 else 1.2,
                zorder=4, solid_capstyle="round", label=label)
        ax.plot(*path[-1], "o", color=_hex(rgb), ms=9, mec=ring, mew=2, zorder=5.2)
    starts = np.array([centres[s] for _, s, _, _ in ends])
    ax.plot(starts[:, 0], starts[:, 1], "D", color=_hex(START_RGB), ms=7, lw=0, zorder=5.1,
            label="start")
    cert_line = ""
    if trajectories:
        from sfc_core.curves import get_curve

        side = get_curve(result.curve).side(result.iteration)
        for i, (traj, cert) in enumerate(trajectories):
            xy = traj.samples[:, :2] / side
            ax.plot(xy[:, 0], xy[:, 1], color=_hex(TRAJECTORY_RGB), lw=1.2 if n <= 1024 else 0.6,
                    zorder=4.5, label=f"{traj.method} trajectory" if i == 0 else None)
            if traj.fallbacks:
                f = np.array([(fb.x, fb.y) for fb in traj.fallbacks]) / side
                ax.plot(f[:, 0], f[:, 1], "D", color=_hex(PIVOT_RGB), ms=5, zorder=5.5,
                        markeredgecolor="#000000", lw=0,
                        label=f"fallback ({traj.fallbacks[0].kind})" if i == 0 else None)
            if cert.violations:
                v = xy[[w.sample for w in cert.violations]]
                ax.plot(v[:, 0], v[:, 1], "x", color=_hex(VIOLATION_RGB), ms=6, mew=1.5, zorder=6,
                        label="violation" if i == 0 else None)
        c = trajectories[0][1]
        cert_line = (f"\n{trajectories[0][0].method}: length {c.length:.1f} "
                     f"(grid {c.grid_length:.0f}), max curvature {c.max_curvature:.2f},\n"
                     f"min clearance {c.min_clearance_truth:.2f}, coverage loss "
                     f"{c.coverage_loss}, {c.fallbacks} fallbacks")
    if numbers:
        # In the cell's top-left corner, as in the viewer, on a white plate (a halo that
        # keeps the number a text in an SVG): the path and the curve run through the
        # centres, so nothing strikes a number through.
        plate = dict(boxstyle="round,pad=0.12", facecolor="white", edgecolor="none",
                     alpha=0.85)
        for i, (x, y) in enumerate(centres):
            ax.text(x - 0.42 * sz[i], y + 0.42 * sz[i], str(i), ha="left", va="top",
                    fontsize=7, zorder=6, color="#37474f", bbox=plate)
    m = result.metrics
    where = "mosaic" if graph.areas is not None else f"{result.curve} iteration {result.iteration}"
    tm = result.metrics if isinstance(result, TeamResult) else None
    headline = (f"\n{tm.agents} agents: makespan {tm.makespan}, speed-up {tm.speedup:.2f}"
                if tm else "")
    ax.set_title(f"{result.name}\n{where}{headline}, "
                 f"{planner.strategy}: {m.moves} moves, {m.unique} cells, "
                 f"{m.detected} detected{cert_line}", fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    swatches: list[tuple[Artist, str]] = [
        (Patch(facecolor=o_rgb, edgecolor="none"), "detected obstacle (O)")]
    if (blocked & ~detected).any():
        swatches.append((Patch(facecolor=truth_rgb, edgecolor="none"),
                         "blocked, never sensed"))
    swatches.append((Line2D([], [], ls="", marker="o", color=_hex(ends[0][2]), ms=9, mec=ring,
                            mew=2), "agent at the end" if len(ends) == 1 else "agents at the end"))
    handles += [h for h, _ in swatches]
    labels += [t for _, t in swatches]
    ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=3,
              fontsize=8, frameon=False)
    return fig


MAX_CSV_BYTES = 16 << 20  # a sweep's CSV (100,000 rows are about 10 MB)


def read_rows(path: Path) -> list[dict]:
    """The rows of a sweep's CSV, read with the project's reader (regular files only: a FIFO
    hung and /dev/zero ran out of memory; at most MAX_CSV_BYTES)."""
    import io

    from sfc_core.map.files import read_text

    text = read_text(Path(path), "results", MAX_CSV_BYTES)
    try:
        rows = list(csv.DictReader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ValueError(f"results: {Path(path).name} is not a readable CSV: "
                         f"{str(exc)[:80]}") from None
    need = {"curve", "strategy", "iteration", "blocked_fraction", "clustering", "error"}
    if not rows or not need <= set(rows[0]):
        raise ValueError(f"results: {path} is not a sweep CSV (needs {', '.join(sorted(need))})")
    return rows


def agent_counts(rows: list[dict]) -> list[int]:
    """The sweep's values of K (a CSV from before issue 11 has one agent)."""
    return sorted({int(r.get("agents") or 1) for r in rows})


def plot_sweep(csv_path: Path, out: Path, *, metric: str = "length",
               x: str | None = None) -> Path:
    """Metric against density (``x``: the blocked fraction, or the number of blocked cells as
    in the authors' experiment), one line per curve and strategy, a band of +- 1 sd; one
    panel per grid size and clustering.  A sweep with an agents axis (``x`` "agents", the
    default then) draws makespan and speed-up against K instead (``plot_agents``)."""
    rows = [r for r in read_rows(csv_path) if not r["error"]]
    if not rows:
        raise ValueError(f"results: {csv_path} has no successful rows")
    ks = agent_counts(rows)
    if x is None:
        x = "agents" if len(ks) > 1 else "fraction"
    if x not in ("fraction", "count", "agents"):
        raise ValueError(f"--x: {x!r} must be fraction, count or agents")
    if x == "agents":
        if len(ks) < 2:
            raise ValueError(f"--x: agents needs a sweep over several agent counts; "
                             f"{csv_path.name} has K = {ks[0]} only (sweep --agents 1,2,4,8)")
        return plot_agents(rows, out)
    check_figure_output(out)
    rows = [r for r in rows if int(r.get("agents") or 1) == 1] or rows
    if metric not in rows[0]:
        raise ValueError(f"--metric: {metric!r} is not a column of {csv_path.name}")
    return _save(sweep_figure(rows, metric, x), out)


# Series colours a reader tells apart on white (Okabe & Ito's, yellow left out, and Tol's
# muted), in that order; each strategy has its own line style and marker as well.
SERIES_COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#000000", "#E69F00",
                  "#56B4E9", "#882255", "#999933", "#44AA99", "#AA4499", "#332288")
STRATEGY_STYLES = (("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"))


def sweep_figure(rows: list[dict], metric: str, x: str):
    """``plot_sweep``'s figure: a grid of panels (grid size x clustering, at most three a
    row, four as 2 x 2), one legend beside them naming every curve / strategy once."""
    plt = _pyplot()
    import math

    panels = sorted({(int(r["side"]), float(r["clustering"])) for r in rows})
    curves = sorted({r["curve"] for r in rows})
    strategies = sorted({r["strategy"] for r in rows})
    colour = {c: SERIES_COLOURS[i % len(SERIES_COLOURS)] for i, c in enumerate(curves)}
    style = {s: STRATEGY_STYLES[i % len(STRATEGY_STYLES)] for i, s in enumerate(strategies)}
    ncols = 2 if len(panels) == 4 else min(3, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows), squeeze=False)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    handles: dict[str, object] = {}
    for ax, (side, clus) in zip(axes.ravel(), panels):
        series: dict[tuple, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
        for r in rows:
            if int(r["side"]) == side and float(r["clustering"]) == clus:
                xv = float(r["blocked_fraction"])
                if x == "count":
                    xv = round(xv * int(r["cells"]))
                series[(r["curve"], r["strategy"])][xv].append(float(r[metric]))
        for (curve, strategy), pts in sorted(series.items()):
            xs = np.array(sorted(pts))
            mean = np.array([np.mean(pts[v]) for v in xs])
            sd = np.array([np.std(pts[v], ddof=1) if len(pts[v]) > 1 else 0.0 for v in xs])
            ls, marker = style[strategy]
            label = f"{curve} / {strategy}"
            (line,) = ax.plot(xs, mean, marker=marker, ms=4, color=colour[curve], ls=ls,
                              lw=1.5, label=label)
            handles.setdefault(label, line)
            ax.fill_between(xs, mean - sd, mean + sd, color=colour[curve], alpha=0.08)
        ax.set_title(f"{side} x {side} cells, clustering {clus:g} (mean +- sd)", fontsize=10)
        ax.set_xlabel("blocked fraction" if x == "fraction" else "blocked cells")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    # One legend for every panel, outside them (right of the grid): none covers the data.
    fig.legend(list(handles.values()), list(handles), loc="center left",
               bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False,
               title="curve / strategy", title_fontsize=9)
    return fig


def plot_agents(rows: list[dict], out: Path) -> Path:
    """Makespan and speed-up against K, one line per curve, split, grid size and blocked
    fraction (mean +- 1 sd over the maps); the speed-up panel shows the ideal K dashed.  A
    one-agent row belongs to every split's line (its split is "")."""
    check_figure_output(out)
    plt = _pyplot()
    splits = sorted({r["split"] for r in rows if r.get("split")}) or ["balanced"]
    series: dict[tuple, dict[int, list[tuple[float, float]]]] = defaultdict(
        lambda: defaultdict(list))
    for r in rows:
        if r["strategy"] != "paper":
            continue
        k = int(r.get("agents") or 1)
        for sp in ([r["split"]] if r.get("split") else splits):
            key = (r["curve"], sp, int(r["side"]), float(r["blocked_fraction"]),
                   float(r["clustering"]))
            series[key][k].append((float(r["makespan"]), float(r["speedup"])))
    if not series:
        raise ValueError("results: no rows of the paper's rule to plot against K")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.4))
    cmap = plt.get_cmap("tab10")
    dash = {sp: ("-", "--", ":", "-.")[i % 4] for i, sp in enumerate(splits)}
    colours: dict[tuple, object] = {}
    for (curve, sp, side, frac, clus), pts in sorted(series.items()):
        colour = colours.setdefault((curve, side, frac, clus), cmap(len(colours) % 10))
        ks = np.array(sorted(pts))
        for ax, j in ((left, 0), (right, 1)):
            vals = [np.array([p[j] for p in pts[k]]) for k in ks]
            mean = np.array([v.mean() for v in vals])
            sd = np.array([v.std(ddof=1) if len(v) > 1 else 0.0 for v in vals])
            ax.plot(ks, mean, marker="o", ms=3, color=colour, ls=dash[sp],
                    label=f"{curve} {side}x{side}, {frac:g} blocked"
                          + (f", cl. {clus:g}" if clus else "") + f", {sp}")
            ax.fill_between(ks, mean - sd, mean + sd, color=colour, alpha=0.08)
    every_k = sorted({k for pts in series.values() for k in pts})
    right.plot(every_k, every_k, color="#9e9e9e", ls="--", lw=1, label="ideal (K)")
    for ax, label in ((left, "makespan (steps)"),
                      (right, "speed-up (one agent's moves / makespan)")):
        ax.set_xscale("log", base=2)
        ax.set_xticks(every_k, [str(k) for k in every_k])
        ax.set_xlabel("agents K")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    left.set_title("makespan against K (mean +- sd)", fontsize=10)
    right.set_title("speed-up against K (mean +- sd)", fontsize=10)
    right.legend(fontsize=7)
    return _save(fig, out)
