"""The frame check of issue 22 §1: every frame a tab shows is ONE state of the run.

The states come from ``sfc-viewer run --json`` (the CLI, run as a separate process on the
scenario the viewer has loaded), replayed here independently of the viewer: after the first
k events, V with its visit counts, O, the frontier A(V, G) - O (4-neighbours of V, on the
lattice, that are neither in V nor in O) and the agent's cell.  Every frame the tab renders is
read back (``CAPTURE_JS``: right after each animation frame that rendered, the WebGL
drawing buffer, which is what the page then shows; a screenshot would see only a few of
them) cell by cell (a few pixels in each cell, away from its centre where the curve,
the path and the route run, and away from its top-left corner where a waypoint number
sits), each pixel classed as the nearest cell colour of the view's palette, and the agent's
disc found where the frame drew it (its geometry through the camera: its colour is its
path's).  The frame matches prefix k when the agent stands on k's cell and every cell read
matches k's state.  A cell none of whose pixels is a cell colour (under the
agent, a marker or a label) is not read.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from app.scene.palette import (DETECTED, FREE, FRONTIER, FRONTIER_TRUTH, HEAT,
                               TRUTH, VISIT0)

MOVE, VISIT, DETECT = 0, 1, 2  # run --json's events.kinds order (checked in load)
COLOUR_TOL = 12  # summed |RGB| distance from a palette colour to class a pixel as it
# Where a cell is read, as fractions of the cell from its low corner (x right, y up): three
# points off the centre lines and off the top-left corner.
SAMPLES = ((0.22, 0.22), (0.78, 0.22), (0.78, 0.78))


@dataclasses.dataclass
class Run:
    """A run --json read as its prefixes."""

    side: int
    cells: np.ndarray  # (n, 2) waypoint -> (x, y)
    start: int
    blocked: np.ndarray  # (n,) bool ground truth
    kind: np.ndarray
    cell: np.ndarray
    json: dict
    target: np.ndarray | None = None  # events.target: p of each event (-1: none)

    @property
    def events(self) -> int:
        return len(self.kind)

    def target_at(self, k: int, state: np.ndarray | None = None) -> int:
        """The target p the view draws after the first k events (-1: none): while the agent
        walks a route (the last event a move), that walk's p; between two targets the next
        one, min(A(V, G) - O), the first of the frontier (``markers``); none once the run
        is over.  ``state``: ``states(k)``, when known."""
        if k and self.kind[k - 1] == MOVE:
            return int(self.target[k - 1])
        if k >= self.events:
            return -1
        state = self.states(k) if state is None else state
        front = np.flatnonzero(np.isin(state, (FRONTIER, FRONTIER_TRUTH)))
        return int(front[0]) if len(front) else -1

    def routes(self) -> list[tuple[int, ...]]:
        """Per prefix k, the route R = [c, ..., p] still to walk (() between targets): the
        cell the last move reached, the moves after it, p."""
        out: list[tuple[int, ...]] = [()] * (self.events + 1)
        for k in range(1, self.events + 1):
            if self.kind[k - 1] != MOVE:
                continue
            j = k
            while j < self.events and self.kind[j] == MOVE:
                j += 1
            out[k] = (int(self.cell[k - 1]), *map(int, self.cell[k:j]),
                      int(self.target[k - 1]))
        return out

    def agent_at(self) -> np.ndarray:
        """(events + 1,) the agent's waypoint after each prefix."""
        out = np.empty(self.events + 1, np.int64)
        cur = self.start
        out[0] = cur
        for i, (k, c) in enumerate(zip(self.kind, self.cell)):
            if k in (MOVE, VISIT):
                cur = int(c)
            out[i + 1] = cur
        return out

    def states(self, k: int) -> np.ndarray:
        """Palette index of every waypoint after the first k events (show_truth on, one
        agent, a static map)."""
        n = len(self.cells)
        visits = np.zeros(n, np.int64)
        visits[self.start] = 1
        det = np.zeros(n, bool)
        for kd, c in zip(self.kind[:k], self.cell[:k]):
            if kd in (MOVE, VISIT):
                visits[c] += 1
            elif kd == DETECT:
                det[c] = True
        grid = np.full((self.side, self.side), -1, np.int64)
        grid[self.cells[:, 0], self.cells[:, 1]] = np.arange(n)
        vis_xy = np.zeros((self.side, self.side), bool)
        vis_xy[self.cells[:, 0], self.cells[:, 1]] = visits > 0
        near = np.zeros_like(vis_xy)
        near[1:, :] |= vis_xy[:-1, :]
        near[:-1, :] |= vis_xy[1:, :]
        near[:, 1:] |= vis_xy[:, :-1]
        near[:, :-1] |= vis_xy[:, 1:]
        front = near[self.cells[:, 0], self.cells[:, 1]] & (visits == 0) & ~det
        s = np.full(n, FREE, np.int64)
        s[self.blocked] = TRUTH
        s[front] = np.where(self.blocked[front], FRONTIER_TRUTH, FRONTIER)
        s[det] = DETECTED
        v = visits > 0
        s[v] = VISIT0 - 1 + np.minimum(visits[v], HEAT)
        return s


def run_cli(scenario_json: bytes, tmp: Path) -> Run:
    """``sfc-viewer run <scenario> --json`` in a child process."""
    path = tmp / "frame_check_scenario.json"
    path.write_bytes(scenario_json)
    out = subprocess.run([sys.executable, "-m", "app.cli", "run", str(path), "--json"],
                         capture_output=True, check=True, timeout=600).stdout
    d = json.loads(out)
    kinds = d["events"]["kinds"]
    assert kinds[:3] == ["move", "visit", "detect"], kinds
    cells = np.asarray(d["cells"], np.int64)
    blocked = np.zeros(len(cells), bool)
    blocked[np.asarray(d["initial_blocked"], np.int64)] = True
    return Run(side=int(d["side"]), cells=cells, start=int(d["start"]), blocked=blocked,
               kind=np.asarray(d["events"]["kind"], np.int64),
               cell=np.asarray(d["events"]["cell"], np.int64), json=d,
               target=np.asarray(d["events"]["target"], np.int64))


def run_cli_on_curve(run_a: Run, curve: str, tmp: Path, agents: int = 1) -> Run:
    """``run --json`` of run A's map and start cell on another ``curve`` of the same side
    (Compare's run B, ``session.compare``: the same blocked cells and the same start
    cell, in B's own numbering), the obstacles given as cells; ``agents``: B's agent
    count (the others placed by the split, as the viewer's B places them)."""
    doc = {"name": "compare B", "curve": curve, "iteration": int(np.log2(run_a.side)),
           "start": 0,
           "obstacles": {"cells": run_a.cells[run_a.blocked].tolist()}}
    if agents > 1:
        doc["agents"] = agents
    start_xy = run_a.cells[run_a.start].tolist()
    (tmp / "b").mkdir(exist_ok=True)
    b = run_cli(json.dumps(doc).encode(), tmp / "b")
    at = [i for i, xy in enumerate(b.cells.tolist()) if xy == start_xy]
    if at != [b.start]:
        doc["start"] = at[0]
        b = run_cli(json.dumps(doc).encode(), tmp / "b")
    assert b.cells[b.start].tolist() == start_xy
    assert {tuple(v) for v in b.cells[b.blocked].tolist()} == \
        {tuple(v) for v in run_a.cells[run_a.blocked].tolist()}
    return b


@dataclasses.dataclass
class Frame:
    """What one screenshot shows."""

    agent: int | None  # the waypoint under the agent's disc
    seen: np.ndarray  # (n,) palette index read per waypoint, -1 where not read
    agent_px: int
    rgb: np.ndarray | None = None  # (n, samples, 3) the pixels read, where known


# Installed before the page's own scripts (``context.add_init_script``): wraps
# requestAnimationFrame so that after each callback that rendered a new frame (three.js'
# renderer.info frame counter moved) the drawing buffer is read at the sample points, and
# the agent's colour located; ``__sfcFrames.take()`` hands the frames over.
CAPTURE_JS = r"""
(() => {
  const F = window.__sfcFrames = {on: false, pts: null, agent: [0, 0, 0], tol: 60,
                                  out: [], last: -1, err: null, buf: null};
  const raf = window.requestAnimationFrame.bind(window);
  window.requestAnimationFrame = (cb) => raf((t) => {
    cb(t);
    if (F.on) { try { F.grab(); } catch (e) { F.err = String(e); } }
  });
  F.setup = (a) => { F.pts = a.pts; F.agentNode = a.agentNode; F.marks = a.marks || [];
                     F.out = []; F.last = -1; F.on = true; };
  F.stop = () => { F.on = false; };
  F.take = () => { const o = F.out; F.out = []; return {frames: o, err: F.err}; };
  F.grab = () => {
    const tp = window.__viserTestpoints;
    if (!tp || !tp.rendererInfo) return;
    const fr = tp.rendererInfo.render.frame;
    if (fr === F.last) return;
    F.last = fr;
    const m = window.__viserMutable;
    const cv = m && m.canvas;
    if (!cv) return;
    const gl = cv.getContext('webgl2');
    const W = gl.drawingBufferWidth, H = gl.drawingBufferHeight;
    const sx = W / cv.clientWidth, sy = H / cv.clientHeight, p = F.pts;
    // (points are inside the canvas: Reader passes only those)
    const px = (i) => Math.min(W - 1, Math.floor(p[2 * i] * sx));
    const py = (i) => Math.max(0, H - 1 - Math.floor(p[2 * i + 1] * sy));
    // Only the box round the sample points is read (the grids, not the whole canvas):
    // reading the drawing buffer is most of what a frame's capture costs in software GL.
    let x0 = W, x1 = 0, y0 = H, y1 = 0;
    for (let i = 0; i < p.length / 2; i++) {
      const x = px(i), y = py(i);
      if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
    }
    const bw = Math.max(1, x1 - x0 + 1), bh = Math.max(1, y1 - y0 + 1);
    if (!F.buf || F.buf.length !== bw * bh * 4) F.buf = new Uint8Array(bw * bh * 4);
    gl.readPixels(Math.min(x0, W - 1), Math.min(y0, H - 1), bw, bh, gl.RGBA,
                  gl.UNSIGNED_BYTE, F.buf);
    const b = F.buf;
    const rgb = new Uint8Array(p.length / 2 * 3);
    for (let i = 0; i < p.length / 2; i++) {
      const o = 4 * ((py(i) - y0) * bw + (px(i) - x0));
      rgb[3 * i] = b[o]; rgb[3 * i + 1] = b[o + 1]; rgb[3 * i + 2] = b[o + 2];
    }
    let str = '';
    for (let i = 0; i < rgb.length; i += 8192) {
      str += String.fromCharCode.apply(null, rgb.subarray(i, i + 8192));
    }
    // The agent's disc: where this frame drew its point (its geometry and the node's
    // world matrix as rendered, through the camera), in canvas CSS pixels.  (Its colour is
    // its path's, so the pixels alone do not find it.)
    let n = 0, ax = -1, ay = -1;
    const g = m.nodeRefFromName && m.nodeRefFromName[F.agentNode];
    if (g && m.camera) {
      g.traverse((o) => {
        if (n || !o.isPoints || !o.geometry || !o.geometry.attributes.position) return;
        const a = o.geometry.attributes.position;
        const v = new o.position.constructor(a.getX(0), a.getY(0), a.getZ(0));
        o.localToWorld(v);
        v.project(m.camera);
        if (Math.abs(v.x) <= 1 && Math.abs(v.y) <= 1 && o.visible) {
          n = 1; ax = (v.x + 1) / 2 * cv.clientWidth; ay = (1 - v.y) / 2 * cv.clientHeight;
        }
      });
    }
    // Every other mark (``F.marks``: agents, movers, run B's agent, p's square, the route
    // R): the scene (x, y, z) of each point it drew in this frame (a point cloud's points,
    // line segments' ends; its geometry under the node's world matrix as rendered), or
    // nothing when it, or a node above it, is hidden.
    const marks = [];
    const root = m.nodeRefFromName && m.nodeRefFromName[''];
    for (const name of (root ? F.marks : [])) {
      const pts = [];
      const h = m.nodeRefFromName && m.nodeRefFromName[name];
      let on = !!h;
      for (let o = h; o; o = o.parent) if (!o.visible) on = false;
      let done = false;
      const put = (o, a, i) => {
        const v = new o.position.constructor(a.getX(i), a.getY(i), a.getZ(i));
        o.localToWorld(v);
        root.worldToLocal(v);  // three.js' y-up world -> the scene's (viser's root node)
        pts.push(v.x, v.y, v.z);
      };
      if (on) h.traverse((o) => {
        if (done || !o.visible || !o.geometry) return;
        const at = o.geometry.attributes;
        if (o.isPoints && at.position) {
          done = true;  // the node's own cloud (a ring below it repeats its points)
          for (let i = 0; i < Math.min(at.position.count, 256); i++) put(o, at.position, i);
        } else if ((o.isLineSegments2 || o.type === 'LineSegments2') && at.instanceStart) {
          // p's square and the route R: each segment's two ends, in order
          done = true;
          for (let i = 0; i < Math.min(at.instanceStart.count, 1024); i++) {
            put(o, at.instanceStart, i);
            put(o, at.instanceEnd, i);
          }
        }
      });
      marks.push(pts);
    }
    F.out.push({frame: fr, t: performance.now(), rgb: btoa(str), n: n, x: ax, y: ay,
                marks: marks});
    if (F.out.length > 400) F.out.shift();
  };
})();
"""


class Reader:
    """Reads one grid's cells in the frames of one tab whose camera does not move: ``run``'s
    cells, ``cell`` scene units wide (the view's), ``offset`` to the right in the scene
    (Compare's run B beside A).  Each sample is classed as the nearest colour of
    ``palette`` (by default the states a lone agent's run on a static map shows: not the
    grid line's colour, the agents' tints or the changing map's), then mapped through
    ``coarse`` when given (palette index -> class, -1: not read)."""

    def __init__(self, view, camera, run: Run, palette: np.ndarray, box: dict, *,
                 cell: float | None = None, offset: float = 0.0,
                 coarse: np.ndarray | None = None) -> None:
        self.run = run
        pal = np.asarray(palette, np.int16)
        self.palette = pal if coarse is not None else pal[:VISIT0 + HEAT]
        self.coarse = coarse
        side = run.side
        c = cell if cell is not None else (
            float(view._cell) if hasattr(view, "_cell") else 10.0 / side)
        self.cell = c
        self.offset = offset
        pts = []
        for fx, fy in SAMPLES:
            w = np.zeros((len(run.cells), 3))
            w[:, 0] = (run.cells[:, 0] + fx) * c + offset
            w[:, 1] = (run.cells[:, 1] + fy) * c
            pts.append(w)
        centres = np.zeros((len(run.cells), 3))
        centres[:, :2] = (run.cells + 0.5) * c
        centres[:, 0] += offset
        self.grid = np.full((side, side), -1, np.int64)
        self.grid[run.cells[:, 0], run.cells[:, 1]] = np.arange(len(run.cells))
        self.w, self.h = int(round(box["width"])), int(round(box["height"]))
        self.uv = []
        for w in pts:
            u, v, depth = view.project(camera, w)
            assert (depth > 0).all()
            self.uv.append((np.round(u * self.w).astype(int), np.round(v * self.h).astype(int)))
        # The cells all of whose sample points are on the canvas: only those are read.
        self.on = np.ones(len(run.cells), bool)
        for u, v in self.uv:
            self.on &= (u >= 0) & (u < self.w) & (v >= 0) & (v < self.h)
        u, v, _ = view.project(camera, centres)
        self.centre_px = np.stack([u * self.w, v * self.h], axis=1)
        self.cell_px = float(np.hypot(*(self.centre_px[1] - self.centre_px[0]))) if len(
            run.cells) > 1 else 1.0

    @property
    def n_values(self) -> int:
        """RGB triples this grid's samples take in a captured frame."""
        return len(self.uv) * int(self.on.sum())

    def cells_at(self, xyz) -> list[int]:
        """The waypoints under a mark's points (world (x, y, z) flat, as ``CAPTURE_JS``
        gives them), in its order; points parked out of sight or off this grid are left
        out."""
        p = np.asarray(xyz, float).reshape(-1, 3)
        p = p[(np.abs(p).max(axis=1) < 1e3) & (p[:, 2] > -1e-3)]
        ij = np.floor(np.c_[(p[:, 0] - self.offset) / self.cell, p[:, 1] / self.cell]
                      ).astype(np.int64)
        side = self.run.side
        ok = (ij >= 0).all(axis=1) & (ij < side).all(axis=1)
        return [int(self.grid[i, j]) for i, j in ij[ok]]

    def square_at(self, xyz) -> list[int]:
        """The waypoint p's square stands on (its segments' ends, centred on the cell; its
        corners lie on the cell's edges), [] when it is hidden."""
        p = np.asarray(xyz, float).reshape(-1, 3)
        p = p[(np.abs(p).max(axis=1) < 1e3) & (p[:, 2] > -1e-3)]
        return self.cells_at(p.mean(axis=0)) if len(p) else []

    def route_at(self, xyz) -> list[int]:
        """The waypoints the route R's segments join, in order ([] when it is hidden)."""
        out: list[int] = []
        for v in self.cells_at(xyz):
            if not out or out[-1] != v:
                out.append(v)
        return out

    def mark_cells(self, kind: str, xyz) -> list[int]:
        """A mark's waypoints: "point" (a marker's points), "square" (p), "route" (R)."""
        return {"point": self.cells_at, "square": self.square_at,
                "route": self.route_at}[kind](xyz)

    def points(self) -> list[float]:
        """The sample points in canvas CSS pixels, (x, y) flat, in read_rgb's order."""
        xy = np.concatenate([np.stack([u[self.on], v[self.on]], axis=1) for u, v in self.uv])
        return xy.astype(float).ravel().tolist()

    def read_rgb(self, rgb: str, n: int, x: float, y: float) -> Frame:
        """A captured frame (``CAPTURE_JS``: base64 RGB at ``points()``) as read."""
        import base64

        got = np.frombuffer(base64.b64decode(rgb) if isinstance(rgb, str) else rgb,
                            np.uint8).astype(np.int16)
        a = np.full((len(self.uv), len(self.on), 3), -1, np.int16)
        a[:, self.on] = got.reshape(len(self.uv), -1, 3)
        votes_a = np.full((len(self.on), len(self.uv)), -1, np.int64)
        votes_a[self.on] = self.classify(got.reshape(-1, 3)).reshape(len(self.uv), -1).T
        f = self._frame(votes_a, n, None if n < 1 else np.array([x, y]))
        f.rgb = a.transpose(1, 0, 2)
        return f

    def classify(self, rgb: np.ndarray) -> np.ndarray:
        # A frame holds a few dozen distinct colours among thousands of samples: each is
        # classed once (the distance to every palette colour, per sample, was half of the
        # 256 x 256 case's CPU).
        rgb = rgb.astype(np.int32)
        packed = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
        uniq, inv = np.unique(packed, return_inverse=True)
        u = np.stack([uniq >> 16, (uniq >> 8) & 255, uniq & 255], axis=1).astype(np.int16)
        d = np.abs(u[:, None, :] - self.palette[None, :, :]).sum(axis=2)
        best = d.argmin(axis=1)
        got = np.where(d[np.arange(len(u)), best] <= COLOUR_TOL, best, -1)
        if self.coarse is not None:
            got = np.where(got >= 0, self.coarse[np.maximum(got, 0)], -1)
        return got[inv.ravel()]

    def _frame(self, votes_a: np.ndarray, agent_px: int, p: np.ndarray | None) -> Frame:
        seen = np.full(len(self.run.cells), -1)
        for j in range(votes_a.shape[1]):
            col = votes_a[:, j]
            take = (seen == -1) & (col >= 0)
            seen[take] = col[take]
        # Pixels of two different cell colours inside one cell: keep it as a conflict
        # (-2), which no state matches.
        for j in range(votes_a.shape[1]):
            col = votes_a[:, j]
            seen[(col >= 0) & (seen >= 0) & (col != seen)] = -2
        agent = None
        if p is not None:
            d = np.hypot(*(self.centre_px - p).T)
            if d.min() < 0.5 * self.cell_px:
                agent = int(d.argmin())
        return Frame(agent=agent, seen=seen, agent_px=int(agent_px))


class Matcher:
    """Which prefixes of the run a frame is."""

    def __init__(self, run: Run) -> None:
        self.run = run
        self.agent_at = run.agent_at()
        self._cache: dict[int, np.ndarray] = {}

    def state(self, k: int) -> np.ndarray:
        if k not in self._cache:
            self._cache[k] = self.run.states(k)
        return self._cache[k]

    def match(self, frame: Frame) -> tuple[list[int], str]:
        """The prefixes k this frame is; with none, why (the closest prefix's misfits)."""
        if frame.agent is None:
            return [], "no agent disc drawn on the canvas"
        ks = np.flatnonzero(self.agent_at == frame.agent)
        if not len(ks):
            return [], f"the agent stands on {frame.agent}, where the run never goes"
        read = frame.seen != -1
        best = None
        out = []
        for k in ks.tolist():
            bad = np.flatnonzero(read & (frame.seen != self.state(k)))
            if not len(bad):
                out.append(k)
            elif best is None or len(bad) < len(best[1]):
                best = (k, bad)
        if out:
            return out, ""
        assert best is not None
        k, bad = best
        exp = self.state(k)
        ex = ", ".join(f"{int(b)}: saw {int(frame.seen[b])} want {int(exp[b])}"
                       + ("" if frame.rgb is None else f" {frame.rgb[b].tolist()}")
                       for b in bad[:6])
        return [], (f"agent on {frame.agent} (prefixes {ks.tolist()[:12]}); closest prefix {k} "
                    f"has {len(bad)} of {int(read.sum())} cells read wrong ({ex})")


# ---- driving a run in the browser and checking its frames
def _palette(view) -> np.ndarray:
    """The colours the view draws the cells in (presentation mode has its own)."""
    from app.scene.palette import PALETTE

    pal = getattr(view, "cell_palette", PALETTE)
    return np.asarray(pal() if callable(pal) else pal)


def _reader(page, run, **kw) -> Reader:
    view = page.app.view
    return Reader(view, page.client().camera, run, _palette(view), page.canvas_box(), **kw)


class TargetRouteCheck:
    """Whether the target p and the route R a frame draws are prefix k's (``Run.target_at``,
    ``Run.routes``): p exactly; R hidden while the route left is one step or none (only a
    detour is drawn), else R as drawn when the walk's first frame showed it, which is the
    route at some prefix j <= k of the same walk (it is drawn once per target)."""

    def __init__(self, run: Run, state) -> None:
        self.run, self.state = run, state  # state(k): run.states(k), cached
        self.r = run.routes()
        # the prefix each walk began at (its first move), per prefix inside it
        self.walk = np.arange(run.events + 1)
        for k in range(2, run.events + 1):
            if run.kind[k - 1] == MOVE and run.kind[k - 2] == MOVE:
                self.walk[k] = self.walk[k - 1]

    def p(self, k: int) -> int:
        return self.run.target_at(k, self.state(k))

    def ok(self, k: int, p: list[int], r: list[int]) -> bool:
        want_p = [] if self.p(k) < 0 else [self.p(k)]
        if p != want_p:
            return False
        if len(self.r[k]) <= 2:
            return r == []
        return any(tuple(r) == self.r[j] for j in range(int(self.walk[k]), k + 1))

    def why(self, ks: list[int], p: list[int], r: list[int]) -> str:
        want = "; ".join(f"{k}: p {self.p(k)} R {list(self.r[k])}" for k in ks[:4])
        return f"p drawn on {p}, R on {r}; the prefixes the cells are ({want}) differ"


class SingleCheck:
    """A lone agent on a static map: a frame is prefix k when the agent's disc stands on
    k's cell, every cell read is k's state (``Matcher``) and p's square and the route R
    are k's (``TargetRouteCheck``); its clock is k."""

    marks: tuple[str, ...] = ("/marks/target", "/path/route")
    mark_grid: tuple[int, ...] = (0, 0)  # the reader (grid) each mark stands on
    mark_kind: tuple[str, ...] = ("square", "route")

    def __init__(self, run: Run) -> None:
        self.run = run
        self.matcher = Matcher(run)
        self.pr = TargetRouteCheck(run, self.matcher.state)
        self.last = run.events

    def readers(self, page) -> list[Reader]:
        return [_reader(page, self.run)]

    def match(self, frames: list[Frame], marks: list[list[int]]) -> tuple[list[int], str]:
        ks, why = self.matcher.match(frames[0])
        if not ks:
            return ks, why
        out = [k for k in ks if self.pr.ok(k, marks[0], marks[1])]
        return (out, "") if out else ([], self.pr.why(ks, marks[0], marks[1]))

    def unseen_routes(self, seen: list[int]) -> list[int]:
        """The prefixes at which R comes or goes (the first step of a detour of more than
        one step, and the step after it ends, when R must be hidden again) that no frame
        was matched at: a check that saw none of them says nothing of R's timing (on
        Example 1 R is drawn at three prefixes only)."""
        r = self.pr.r
        edges = [k for k in range(1, self.run.events + 1)
                 if (len(r[k]) > 2) != (len(r[k - 1]) > 2)]
        got = set(seen)
        return [k for k in edges if k not in got]

    def is_final(self, frames: list[Frame], marks: list[list[int]]) -> tuple[bool, str]:
        ks, why = self.match(frames, marks)
        m = self.matcher
        final = m.state(self.run.events)
        ok = any(np.array_equal(m.state(k), final) and m.agent_at[k] == m.agent_at[-1]
                 for k in ks)
        return ok, f"prefixes {ks}, not the final state ({self.run.events} events): {why}"


class CompareCheck:
    """Compare side by side: run A on its grid, run B on its own grid ``offset`` to the
    right (B's cells read there, B's agent from ``/marks/agent_b``, B's p and R from
    ``/marks/target_b`` and ``/path/route_b``), both on one clock t, each run showing
    min(t, its own events) (``session.compare``).  A frame is clock t when A's half
    (cells, agent, p, R) is A's prefix min(t, A) and B's half B's prefix min(t, B)."""

    marks = ("/marks/agent_b", "/marks/target", "/path/route", "/marks/target_b",
             "/path/route_b")
    mark_grid = (1, 0, 0, 1, 1)
    mark_kind = ("point", "square", "route", "square", "route")

    def __init__(self, run_a: Run, run_b: Run, offset: float) -> None:
        self.a, self.b, self.offset = run_a, run_b, offset
        self.ma, self.mb = Matcher(run_a), Matcher(run_b)
        self.pra = TargetRouteCheck(run_a, self.ma.state)
        self.prb = TargetRouteCheck(run_b, self.mb.state)
        self.last = max(run_a.events, run_b.events)

    def readers(self, page) -> list[Reader]:
        return [_reader(page, self.a),
                _reader(page, self.b, cell=10.0 / self.b.side, offset=self.offset)]

    @staticmethod
    def _with_pr(got: tuple[list[int], str], pr: TargetRouteCheck, p: list[int],
                 r: list[int]) -> tuple[list[int], str]:
        ks, why = got
        if not ks:
            return ks, why
        out = [k for k in ks if pr.ok(k, p, r)]
        return (out, "") if out else ([], pr.why(ks, p, r))

    def _halves(self, frames, marks):
        fb = frames[1]
        fb.agent = marks[0][0] if len(marks[0]) == 1 else None
        return (self._with_pr(self.ma.match(frames[0]), self.pra, marks[1], marks[2]),
                self._with_pr(self.mb.match(fb), self.prb, marks[3], marks[4]))

    def match(self, frames: list[Frame], marks: list[list[int]]) -> tuple[list[int], str]:
        (ka, wa), (kb, wb) = self._halves(frames, marks)
        ea, eb = self.a.events, self.b.events
        sa, sb = set(ka), set(kb)
        ts = [t for t in range(self.last + 1) if min(t, ea) in sa and min(t, eb) in sb]
        if ts:
            return ts, ""
        return [], (f"A's half is prefix {ka[:8]} {wa}; B's half is prefix {kb[:8]} {wb}: "
                    "no one step of the shared clock")

    def is_final(self, frames, marks) -> tuple[bool, str]:
        ts, why = self.match(frames, marks)
        return self.last in ts, f"clock {ts[:8]}, not the final step {self.last}: {why}"


def _team_names(i: int) -> tuple[str, str, str]:
    """Run A's agent i: its marker, its p's square and its route R."""
    return f"/marks/agents/{i}", f"/marks/agents_target/{i}", f"/path/agents_route/{i}"


def _team_b_names(i: int) -> tuple[str, str, str]:
    """Compare's run B's agent i: agent 0 is drawn as B's lone agent is
    (``path.ComparePath``), the others by ``view.team_b`` (``agents.AgentLayers``)."""
    if i == 0:
        return "/marks/agent_b", "/marks/target_b", "/path/route_b"
    j = i - 1
    return f"/marks/agents_b/{j}", f"/marks/agents_b_target/{j}", f"/path/agents_b_route/{j}"


class TeamCheck:
    """A run on the shared clock (several agents, a changing map): a frame is step t when
    agent i's marker (``/marks/agents/i``) stands on ``positions[i][t]``, the movers'
    markers (``/marks/movers``) on the movers' cells at t, and every cell read is step t's
    coarse class (``classes``): visited (some agent has stood on it by t), in O, on the
    frontier A(V, G) - O (a 4-neighbour of V in neither), or none of these; and each
    agent's own target p and route R (``/marks/agents_target/i``, ``/path/agents_route/i``)
    hold at t (``pr_faults``).

    O's steps are read off the document where it has them: a changing map's
    ``detected_at`` (a detection at step s shows from s + 1; the cell goes back into the
    frontier ``retry`` steps later, so after that it may be either until sensed again).  A
    static run's document has no detection steps (it stays as it was, issue 12), so there
    a blocked neighbour of V may be in O or on the frontier; a free one is on the
    frontier exactly."""

    def __init__(self, run: Run, doc: dict, *, movers: bool = False,
                 retry: int | None = None, names=None) -> None:
        from app.scene.palette import GRIDLINE, OPENED, PALETTE, SPAN

        self.run = run
        self.pos = np.asarray([a["positions"] for a in doc["agents"]], np.int64)
        self.T = self.pos.shape[1] - 1
        self.last = self.T
        k = len(self.pos)
        names = names or _team_names  # agent i -> its (marker, p, R) nodes
        self.marks = tuple(names(i)[0] for i in range(k)) + (
            ("/marks/movers",) if movers else ())
        self.pr_at = len(self.marks)  # each agent's p and R follow: (p, R) per agent
        self.marks += tuple(x for i in range(k) for x in names(i)[1:])
        self.mark_grid = (0,) * len(self.marks)
        self.mark_kind = ("point",) * self.pr_at + ("square", "route") * k
        self.movers = None
        if movers:
            mv = [np.asarray(m, np.int64) for m in doc["movers"]]
            self.movers = [np.sort(mv[min(t, len(mv) - 1)][mv[min(t, len(mv) - 1)] >= 0])
                           for t in range(self.T + 1)]
        n = len(run.cells)
        seen = np.zeros((self.T + 1, n), bool)
        seen[np.arange(self.T + 1)[:, None], self.pos.T] = True
        self.visited = np.logical_or.accumulate(seen, axis=0)
        self.classes, self.either = self._classes(doc, retry or 4 * run.side)
        # Coarse classes (``classes``' numbers); the grid line, the white "open now" (the
        # agents' rings are white too) and a span's brown (the truth over O) are not read.
        coarse = np.zeros(len(PALETTE), np.int64)
        coarse[VISIT0:VISIT0 + HEAT] = self.C_VISITED
        coarse[[FRONTIER, FRONTIER_TRUTH]] = self.C_FRONTIER
        coarse[DETECTED] = self.C_O
        coarse[[GRIDLINE, OPENED, SPAN]] = -1
        self.coarse = coarse

    C_OTHER, C_VISITED, C_FRONTIER, C_O = 0, 1, 2, 3  # the coarse classes

    def _classes(self, doc: dict, retry: int) -> tuple[np.ndarray, np.ndarray]:
        """(T + 1, n) each cell's class at each step, and where O or the frontier are both
        right."""
        run, T = self.run, self.T
        n = len(run.cells)
        det = np.concatenate([np.asarray(a["detected"], np.int64) for a in doc["agents"]])
        timed = all("detected_at" in a for a in doc["agents"])
        at = np.concatenate([np.asarray(a["detected_at"], np.int64) for a in doc["agents"]]
                            ) if timed else np.full(len(det), 10 ** 9, np.int64)
        grid = np.zeros((run.side, run.side), bool)
        x, y = run.cells[:, 0], run.cells[:, 1]
        out = np.zeros((T + 1, n), np.int8)
        either = np.zeros((T + 1, n), bool)
        for t in range(T + 1):
            v = self.visited[t]
            o = np.zeros(n, bool)
            o[det[(at + 1 <= t) & (t <= at + retry)]] = True
            late = np.zeros(n, bool)
            late[det[t > at + retry]] = True
            grid[:] = False
            grid[x, y] = v
            near = np.zeros_like(grid)
            near[1:] |= grid[:-1]
            near[:-1] |= grid[1:]
            near[:, 1:] |= grid[:, :-1]
            near[:, :-1] |= grid[:, 1:]
            nv = near[x, y] & ~v
            out[t] = np.where(v, self.C_VISITED, np.where(o, self.C_O, np.where(
                nv, self.C_FRONTIER, self.C_OTHER)))
            either[t] = ~v & ((late & ~o) | (nv & run.blocked if not timed else False))
        return out, either

    def readers(self, page) -> list[Reader]:
        return [_reader(page, self.run, coarse=self.coarse)]

    def _marks_at(self, marks: list[list[int]]) -> np.ndarray:
        k = len(self.pos)
        ok = np.ones(self.T + 1, bool)
        for i in range(k):
            if len(marks[i]) != 1:
                return np.zeros(self.T + 1, bool)
            ok &= self.pos[i] == marks[i][0]
        if self.movers is not None:
            got = np.sort(np.asarray(marks[k], np.int64))
            ok &= np.array([len(m) == len(got) and bool((m == got).all())
                            for m in self.movers])
        return ok

    def pr_faults(self, t: int, marks: list[list[int]]) -> list[str]:
        """What is wrong with the agents' own p and R as drawn, at step t.  The run
        document has no agent's target, so p and R are held to what Algorithm 1 makes
        them: p is not yet visited (a p drawn a step late stands on the cell just reached);
        R, drawn once per detour, ends on p, runs between 4-neighbours through visited
        cells and has the agent on it at least two steps before p (R is hidden for the
        last step, so an R a step late shows the agent one step from p)."""
        out = []
        vis = self.visited[t]
        xy = self.run.cells
        for i in range(len(self.pos)):
            p, r = marks[self.pr_at + 2 * i], marks[self.pr_at + 2 * i + 1]
            if len(p) > 1:
                out.append(f"agent {i}: p on {p}")
            elif p and vis[p[0]]:
                out.append(f"agent {i}: p on {p[0]}, visited by step {t}")
            if not r:
                continue
            pos = int(self.pos[i][t])
            if not p or r[-1] != p[0]:
                out.append(f"agent {i}: R {r} does not end on p {p}")
            elif not vis[r[:-1]].all():
                out.append(f"agent {i}: R {r} runs through unvisited cells")
            elif pos not in r[:-2]:
                out.append(f"agent {i}: on {pos}, not two steps or more before p on R {r}")
            elif (np.abs(np.diff(xy[r], axis=0)).sum(axis=1) != 1).any():
                out.append(f"agent {i}: R {r} joins cells that are not neighbours")
        return out

    def match(self, frames: list[Frame], marks: list[list[int]]) -> tuple[list[int], str]:
        got, why = self._match_cells(frames, marks)
        if not got:
            return got, why
        ok = [t for t in got if not self.pr_faults(t, marks)]
        if ok:
            return ok, ""
        return [], f"at step {got[0]} the agents' p and R are wrong: " + "; ".join(
            self.pr_faults(got[0], marks)[:4])

    def _match_cells(self, frames: list[Frame], marks: list[list[int]]
                     ) -> tuple[list[int], str]:
        f = frames[0]
        ts = np.flatnonzero(self._marks_at(marks))
        if not len(ts):
            return [], (f"the markers stand on {marks}, which no step shows (agents at step "
                        "0: " + str(self.pos[:, 0].tolist()) + ")")
        read = f.seen != -1
        o_or_f = np.isin(f.seen, (self.C_FRONTIER, self.C_O))
        out, best = [], None
        for t in ts.tolist():
            bad = np.flatnonzero(read & (f.seen != self.classes[t])
                                 & ~(self.either[t] & o_or_f))
            if not len(bad):
                out.append(t)
            elif best is None or len(bad) < len(best[1]):
                best = (t, bad)
        if out:
            return out, ""
        assert best is not None
        t, bad = best
        ex = ", ".join(f"{int(b)}: saw {int(f.seen[b])} want {int(self.classes[t][b])}"
                       + ("" if f.rgb is None else f" {f.rgb[b].tolist()}") for b in bad[:6])
        return [], (f"markers at steps {ts.tolist()[:12]}; closest step {t} has {len(bad)} of "
                    f"{int(read.sum())} cells read wrong (1: visited, 2: frontier, 3: O; {ex})")

    def is_final(self, frames, marks) -> tuple[bool, str]:
        ts, why = self.match(frames, marks)
        return self.T in ts, f"steps {ts[:8]}, not the final step {self.T}: {why}"


class CompareTeamCheck:
    """Compare side by side with several agents (on the shared clock, both runs): run A's
    grid, agents, p and R (``TeamCheck``) and run B's on its own grid ``offset`` to the
    right (``TeamCheck`` on B's run, B's nodes: ``_team_b_names``), both at one clock t,
    each run showing min(t, its own last step).  A frame is clock t when A's half is A's
    step min(t, T_A) and B's half B's step min(t, T_B): every B agent's marker, p and R
    from that one step of B's run."""

    def __init__(self, run_a: Run, run_b: Run, offset: float) -> None:
        self.a = TeamCheck(run_a, run_a.json)
        self.b = TeamCheck(run_b, run_b.json, names=_team_b_names)
        self.offset = offset
        self.n_a = len(self.a.marks)
        self.marks = self.a.marks + self.b.marks
        self.mark_grid = (0,) * self.n_a + (1,) * len(self.b.marks)
        self.mark_kind = self.a.mark_kind + self.b.mark_kind
        self.last = max(self.a.T, self.b.T)

    def readers(self, page) -> list[Reader]:
        return [_reader(page, self.a.run, coarse=self.a.coarse),
                _reader(page, self.b.run, cell=10.0 / self.b.run.side, offset=self.offset,
                        coarse=self.b.coarse)]

    def match(self, frames: list[Frame], marks: list[list[int]]) -> tuple[list[int], str]:
        ka, wa = self.a.match(frames[:1], marks[:self.n_a])
        kb, wb = self.b.match(frames[1:], marks[self.n_a:])
        sa, sb = set(ka), set(kb)
        ts = [t for t in range(self.last + 1)
              if min(t, self.a.T) in sa and min(t, self.b.T) in sb]
        if ts:
            return ts, ""
        return [], (f"A's half is step {ka[:8]} {wa}; B's half is step {kb[:8]} {wb}: no "
                    "one step of the shared clock")

    def is_final(self, frames, marks) -> tuple[bool, str]:
        ts, why = self.match(frames, marks)
        return self.last in ts, f"clock {ts[:8]}, not the final step {self.last}: {why}"


def _decode(f: dict, rs: list[Reader], check) -> tuple[list[Frame], list[list[int]]]:
    """One captured frame (``CAPTURE_JS``) as each grid's Frame and each mark's cells."""
    import base64

    raw = base64.b64decode(f["rgb"])
    frames, at = [], 0
    for j, r in enumerate(rs):
        part = raw[at: at + 3 * r.n_values]
        at += 3 * r.n_values
        frames.append(r.read_rgb(part, f["n"] if j == 0 else 0, f["x"], f["y"]))
    kinds = getattr(check, "mark_kind", ("point",) * len(check.marks))
    marks = [rs[g].mark_cells(kd, m) for g, kd, m in zip(check.mark_grid, kinds, f["marks"])]
    return frames, marks


def _capture(pages, check) -> list[list[Reader]]:
    """Start each page's frame capture at the check's sample points and marks."""
    readers = [check.readers(p) for p in pages]
    for p, rs in zip(pages, readers):
        pts = [x for r in rs for x in r.points()]
        p.page.evaluate("(a) => window.__sfcFrames.setup(a)",
                        {"pts": pts, "agentNode": "/marks/agent", "marks": list(check.marks)})
    return readers


def _applied(pages) -> bool:
    """Every tab still open has applied the last frame the server sent."""
    sync = pages[0].app.sync
    live = set(pages[0].app.server.get_clients())
    return all(f >= sync.frame for cid, f in sync.acked().items() if cid in live)


def _check_at_rest(pages, check, ks: list[int]) -> list[str]:
    """Each prefix k of ``ks`` shown at rest: the finished run scrubbed to k - 1 and
    stepped once, as a user would with Step; a frame each page renders after it has
    applied that step must be prefix k (its cells, agent, p and R).  For the prefixes a
    busy machine skipped while playing (each lasts 0.2 s at 5 steps/s; at load 8 a frame
    took longer and missed one of the three where R comes or goes in 3 runs of 3).
    Leaves the run at its end."""
    c = pages[0].app.controller
    readers = _capture(pages, check)
    fails: list[str] = []
    try:
        for k in ks:
            deadline = time.time() + 30
            for change in (lambda k=k: c.scrub(k - 1), lambda: c.step(1)):
                sent, version = pages[0].app.sync.frame, c.version
                change()
                while c.version != version and (pages[0].app.sync.frame == sent
                                                 or not _applied(pages)):
                    assert time.time() < deadline, f"the tabs never applied step {k}"
                    time.sleep(0.1)
            for i, (p, rs) in enumerate(zip(pages, readers)):
                p.page.evaluate("() => window.__sfcFrames.take()")  # frames before it
                got: list = []
                while not got:
                    assert time.time() < deadline, f"tab {i} rendered no frame at step {k}"
                    time.sleep(0.2)
                    got = p.page.evaluate("() => window.__sfcFrames.take()")["frames"]
                ts, why = check.match(*_decode(got[-1], rs, check))
                if k not in ts:
                    fails.append(f"tab {i} at rest on step {k}: frame is {ts[:8]} {why}")
    finally:
        for p in pages:
            p.page.evaluate("() => window.__sfcFrames.stop()")
        c.scrub(c.clock_total())
    return fails


def _check_frames(pages, check, *, max_seconds: float = 40.0, pause: bool = False
                  ) -> tuple[list[int], list[str], list]:
    """Every frame each page renders while the run plays (``CAPTURE_JS``), until it
    finishes (or the budget is spent) and its last frames are in.  Returns the clock
    values matched (per page the least one >= the one before), the failures and each
    page's last frame (its grids' Frames and its marks' cells).  ``pause``: pause a run
    still playing when the budget is spent."""
    c = pages[0].app.controller
    readers = _capture(pages, check)
    last = [0] * len(pages)
    last_frame: list = [None] * len(pages)
    seen_k: list[int] = []
    fails: list[str] = []
    c.play()
    t0 = time.time()
    done_at = None
    applied_at: float | None = None
    frames_then = 0
    while True:
        time.sleep(0.5)
        for i, (p, rs) in enumerate(zip(pages, readers)):
            got = p.page.evaluate("() => window.__sfcFrames.take()")
            assert not got["err"], got["err"]
            for f in got["frames"]:
                frames, marks = _decode(f, rs, check)
                last_frame[i] = (frames, marks)
                ks, why = check.match(frames, marks)
                ahead = [k for k in ks if k >= last[i]]
                if not ks:
                    fails.append(f"tab {i} frame {f['frame']}: {why}")
                elif not ahead:
                    fails.append(f"tab {i} frame {f['frame']}: went back from {last[i]} to "
                                 f"{ks[:8]}")
                else:
                    last[i] = ahead[0]
                    seen_k.append(ahead[0])
        if done_at is None and (c.snapshot().mode.value != "running"
                                or time.time() - t0 > max_seconds):
            done_at = time.time()
            # The budget is spent on a run still playing: pause it, or it goes on sending
            # frames and "every tab has applied the last frame sent" waits out the minute
            # below (a 64 x 64 case took 97 s for its 30 s of play).  The frames to come
            # are still checked.
            if pause and c.snapshot().mode.value == "running":
                c.pause()
        elif done_at is not None:
            # Over when every tab has applied the last frame sent and rendered nothing
            # new for a while (or a minute has passed).
            # Over when every tab still open has applied the last frame sent and has
            # rendered a few frames since (the page renders on while idle, so "nothing new
            # for a while" never came and every case waited the whole minute).
            if _applied(pages) and applied_at is None:
                applied_at, frames_then = time.time(), len(seen_k) + len(fails)
            if applied_at is not None and time.time() - applied_at > 1.0 and \
                    len(seen_k) + len(fails) - frames_then >= 2 * len(pages) or \
                    time.time() - done_at > 60:
                break
    for p in pages:
        p.page.evaluate("() => window.__sfcFrames.stop()")
    return seen_k, fails, last_frame


def play(pages, run, shots_dir, label: str, speed: float, *, min_frames: int,
         finish: bool = True, max_seconds: float = 40.0, check=None,
         routes_seen: bool = False) -> list[int]:
    """Play the loaded run at ``speed`` on the controller; every frame each page renders
    must be one state of ``run`` (``check``, by default ``SingleCheck(run)``; never going
    back), and with ``finish`` the finished run's last frame the final state;
    ``routes_seen``: a frame at every prefix where R comes or goes is checked (played
    slowly enough that few states are skipped; a skipped one is shown at rest after the
    run, ``_check_at_rest``).  Returns the clock values seen."""
    check = SingleCheck(run) if check is None else check
    c = pages[0].app.controller
    for p in pages:
        p.wait_frames(3)
    c.set_speed(speed)
    try:
        seen, fails, last = _check_frames(pages, check, max_seconds=max_seconds,
                                          pause=not finish)
    finally:
        if not finish:
            c.pause()
    assert not fails, f"{len(fails)} of {len(seen) + len(fails)} frames are no one " \
                      "state of the run:\n" + "\n".join(fails[:10])
    assert len(seen) >= min_frames, f"only {len(seen)} frames rendered"
    assert len(set(seen)) >= min(3, len(seen)), f"the frames saw too little: {seen}"
    if finish:
        assert c.snapshot().mode.value == "finished", "the run did not finish"
        for i, fm in enumerate(last):
            assert fm is not None, f"tab {i} rendered no frame"
            ok, why = check.is_final(*fm)
            assert ok, f"tab {i}: the finished run shows {why}"
    pages[0].page.screenshot(path=str(shots_dir / f"frames_{label}.png"))
    if routes_seen:
        missed = check.unseen_routes(seen)
        rest = _check_at_rest(pages, check, missed) if missed else []
        assert not rest, f"{len(rest)} of the {len(missed)} prefixes where R comes or goes " \
                         "(skipped while playing) are drawn wrong at rest:\n" + "\n".join(rest)
    return seen
