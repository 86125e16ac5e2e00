"""Static figures in the paper's style (``sfc-viewer figure``) and sweep plots
(``sfc-viewer plot``), with matplotlib, the optional ``[figures]`` extra.

A figure shows what the paper's Fig. "normal" shows: the grid, G faint, the SFC, the modified
path bold, the blocked cells shaded with the detected ones marked, and the waypoint numbers at
small iterations.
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


def _save(fig, out: Path) -> Path:
    """Lay out, write through a temporary file (a full disk leaves no half-written figure)
    and close the figure, whatever happens."""
    fig.tight_layout()
    try:
        write_atomic(out, lambda tmp: fig.savefig(tmp, format=out.suffix.lower()[1:]))
    finally:
        _pyplot().close(fig)
    return out


def draw_run(result: RunResult | TeamResult, out: Path, *, numbers: bool | None = None,
             trajectories: list | None = None) -> Path:
    """Write a figure of a finished run; numbers default to on at iterations <= 3.
    ``trajectories``: ``smooth_run``'s (trajectory, certificate) pairs, drawn over the path
    with their fallbacks and violations."""
    check_figure_output(out)
    plt = _pyplot()
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Rectangle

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
    for v in np.flatnonzero(blocked):
        (x, y), d = lo[v], sz[v]
        ax.add_patch(Rectangle((x, y), d, d, facecolor="#8d6e63" if detected[v] else "#bcaaa4",
                               edgecolor="none", zorder=1))
        if detected[v]:
            a, b = x + 0.2 * d, x + 0.8 * d
            ax.plot([a, b], [y + 0.2 * d, y + 0.8 * d], color="#3e2723", lw=1, zorder=2)
            ax.plot([a, b], [y + 0.8 * d, y + 0.2 * d], color="#3e2723", lw=1, zorder=2)
    if n <= 4096:
        ax.add_collection(PatchCollection(
            [Rectangle(tuple(lo[v]), sz[v], sz[v]) for v in range(n)], facecolor="none",
            edgecolor="#e0e0e0", linewidth=0.5, zorder=0))
        e = graph.edges
        ax.add_collection(LineCollection(list(np.stack([centres[e[:, 0]], centres[e[:, 1]]], 1)),
                                         colors="#cfd8dc", linewidths=0.4, zorder=0.5))
    ax.plot(centres[:, 0], centres[:, 1], color="#90caf9", lw=1.0, zorder=3,
            label=f"{result.curve} curve")
    if isinstance(result, TeamResult):  # each agent's path in its own colour
        cmap = plt.get_cmap("tab10")
        team = result.planner
        for i in range(team.k):
            path = centres[team.path(i)]
            ax.plot(path[:, 0], path[:, 1], color=cmap(i % 10), lw=2.0 if n <= 1024 else 1.0,
                    zorder=4, solid_capstyle="round", label=f"agent {i}")
            ax.plot(*centres[team.starts[i]], "o", color=cmap(i % 10), ms=7, zorder=5,
                    markeredgecolor="#000000")
    else:
        one = result.planner
        path = centres[one.path]
        ax.plot(path[:, 0], path[:, 1], color="#c62828", lw=2.4 if n <= 1024 else 1.2,
                zorder=4, solid_capstyle="round", label="modified path")
        ax.plot(*centres[one.start], "o", color="#2e7d32", ms=8, zorder=5, label="start")
        ax.plot(*centres[one.current], "s", color="#000000", ms=6, zorder=5, label="end")
    cert_line = ""
    if trajectories:
        from sfc_core.curves import get_curve

        side = get_curve(result.curve).side(result.iteration)
        for i, (traj, cert) in enumerate(trajectories):
            xy = traj.samples[:, :2] / side
            ax.plot(xy[:, 0], xy[:, 1], color="#1a237e", lw=1.2 if n <= 1024 else 0.6,
                    zorder=4.5, label=f"{traj.method} trajectory" if i == 0 else None)
            if traj.fallbacks:
                f = np.array([(fb.x, fb.y) for fb in traj.fallbacks]) / side
                ax.plot(f[:, 0], f[:, 1], "D", color="#ff8f00", ms=5, zorder=5.5,
                        markeredgecolor="#000000", lw=0,
                        label=f"fallback ({traj.fallbacks[0].kind})" if i == 0 else None)
            if cert.violations:
                v = xy[[w.sample for w in cert.violations]]
                ax.plot(v[:, 0], v[:, 1], "x", color="#d50000", ms=6, mew=1.5, zorder=6,
                        label="violation" if i == 0 else None)
        c = trajectories[0][1]
        cert_line = (f"\n{trajectories[0][0].method}: length {c.length:.1f} "
                     f"(grid {c.grid_length:.0f}), max curvature {c.max_curvature:.2f},\n"
                     f"min clearance {c.min_clearance_truth:.2f}, coverage loss "
                     f"{c.coverage_loss}, {c.fallbacks} fallbacks")
    if numbers:
        for i, (x, y) in enumerate(centres):
            ax.text(x, y - 0.28 * sz[i], str(i), ha="center", va="center", fontsize=7,
                    zorder=6, color="#37474f")
    m = result.metrics
    where = "mosaic" if graph.areas is not None else f"{result.curve} iteration {result.iteration}"
    tm = result.metrics if isinstance(result, TeamResult) else None
    headline = (f"\n{tm.agents} agents: makespan {tm.makespan}, speed-up {tm.speedup:.2f}"
                if tm else "")
    ax.set_title(f"{result.name}\n{where}{headline}, "
                 f"{planner.strategy}: {m.moves} moves, {m.unique} cells, "
                 f"{m.detected} detected{cert_line}", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=4, fontsize=8,
              frameon=False)
    return _save(fig, out)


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
    plt = _pyplot()
    panels = sorted({(int(r["side"]), float(r["clustering"])) for r in rows})
    curves = sorted({r["curve"] for r in rows})
    strategies = sorted({r["strategy"] for r in rows})
    colour = {c: plt.get_cmap("tab10")(i % 10) for i, c in enumerate(curves)}
    dash = {s: ("-", "--", ":", "-.")[i % 4] for i, s in enumerate(strategies)}
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4.2), squeeze=False)
    for ax, (side, clus) in zip(axes[0], panels):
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
            ax.plot(xs, mean, marker="o", ms=3, color=colour[curve], ls=dash[strategy],
                    label=f"{curve} / {strategy}")
            ax.fill_between(xs, mean - sd, mean + sd, color=colour[curve], alpha=0.08)
        ax.set_title(f"{side} x {side} cells, clustering {clus:g} (mean +- sd)", fontsize=10)
        ax.set_xlabel("blocked fraction" if x == "fraction" else "blocked cells")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, out)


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
