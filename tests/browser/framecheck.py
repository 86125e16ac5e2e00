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

    @property
    def events(self) -> int:
        return len(self.kind)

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
               cell=np.asarray(d["events"]["cell"], np.int64), json=d)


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
  F.setup = (a) => { F.pts = a.pts; F.agentNode = a.agentNode; F.out = [];
                     F.last = -1; F.on = true; };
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
    if (!F.buf || F.buf.length !== W * H * 4) F.buf = new Uint8Array(W * H * 4);
    gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, F.buf);
    const sx = W / cv.clientWidth, sy = H / cv.clientHeight, b = F.buf, p = F.pts;
    // (points are inside the canvas: Reader passes only those)
    const rgb = new Uint8Array(p.length / 2 * 3);
    for (let i = 0; i < p.length / 2; i++) {
      const x = Math.min(W - 1, Math.floor(p[2 * i] * sx));
      const y = Math.max(0, H - 1 - Math.floor(p[2 * i + 1] * sy));
      const o = 4 * (y * W + x);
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
    F.out.push({frame: fr, t: performance.now(), rgb: btoa(str), n: n, x: ax, y: ay});
    if (F.out.length > 400) F.out.shift();
  };
})();
"""


class Reader:
    """Reads screenshots of one tab whose camera does not move."""

    def __init__(self, view, camera, run: Run, palette: np.ndarray, box: dict) -> None:
        self.run = run
        # Only the states a lone agent's run on a static map shows (not the grid line's
        # colour, the agents' tints or the changing map's).
        self.palette = np.asarray(palette, np.int16)[:VISIT0 + HEAT]
        side = run.side
        c = float(view._cell) if hasattr(view, "_cell") else 10.0 / side
        pts = []
        for fx, fy in SAMPLES:
            w = np.zeros((len(run.cells), 3))
            w[:, 0] = (run.cells[:, 0] + fx) * c
            w[:, 1] = (run.cells[:, 1] + fy) * c
            pts.append(w)
        centres = np.zeros((len(run.cells), 3))
        centres[:, :2] = (run.cells + 0.5) * c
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

    def points(self) -> list[float]:
        """The sample points in canvas CSS pixels, (x, y) flat, in read_rgb's order."""
        xy = np.concatenate([np.stack([u[self.on], v[self.on]], axis=1) for u, v in self.uv])
        return xy.astype(float).ravel().tolist()

    def read_rgb(self, rgb: str, n: int, x: float, y: float) -> Frame:
        """A captured frame (``CAPTURE_JS``: base64 RGB at ``points()``) as read."""
        import base64

        got = np.frombuffer(base64.b64decode(rgb), np.uint8).astype(np.int16)
        a = np.full((len(self.uv), len(self.on), 3), -1, np.int16)
        a[:, self.on] = got.reshape(len(self.uv), -1, 3)
        votes_a = np.stack([np.where(a[j, :, 0] < 0, -1, self.classify(a[j]))
                            for j in range(len(self.uv))], axis=1)
        f = self._frame(votes_a, n, None if n < 1 else np.array([x, y]))
        f.rgb = a.transpose(1, 0, 2)
        return f

    def classify(self, rgb: np.ndarray) -> np.ndarray:
        d = np.abs(rgb[:, None, :].astype(np.int16) - self.palette[None, :, :]).sum(axis=2)
        best = d.argmin(axis=1)
        return np.where(d[np.arange(len(rgb)), best] <= COLOUR_TOL, best, -1)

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


def _reader(page, run) -> Reader:
    view = page.app.view
    return Reader(view, page.client().camera, run, _palette(view), page.canvas_box())


def _check_frames(pages, run, shots_dir, label: str, *,
                  max_seconds: float = 40.0) -> tuple[list[int], list[str], list]:
    """Every frame each page renders while the run plays (``CAPTURE_JS``), until it
    finishes (or the budget is spent) and its last frames are in.  Returns the prefixes
    matched (per page the least one >= the one before), the failures and each page's
    last frame."""
    c = pages[0].app.controller
    matcher = Matcher(run)
    readers = [_reader(p, run) for p in pages]
    for p, r in zip(pages, readers):
        p.page.evaluate("(a) => window.__sfcFrames.setup(a)",
                        {"pts": r.points(), "agentNode": "/marks/agent"})
    last = [0] * len(pages)
    last_frame: list = [None] * len(pages)
    seen_k: list[int] = []
    fails: list[str] = []
    c.play()
    t0 = time.time()
    done_at = None
    quiet_since = time.time()
    while True:
        time.sleep(0.5)
        got_any = False
        for i, (p, r) in enumerate(zip(pages, readers)):
            got = p.page.evaluate("() => window.__sfcFrames.take()")
            assert not got["err"], got["err"]
            got_any |= bool(got["frames"])
            for f in got["frames"]:
                frame = r.read_rgb(f["rgb"], f["n"], f["x"], f["y"])
                last_frame[i] = frame
                ks, why = matcher.match(frame)
                ahead = [k for k in ks if k >= last[i]]
                if not ks:
                    fails.append(f"tab {i} frame {f['frame']}: {why}")
                elif not ahead:
                    fails.append(f"tab {i} frame {f['frame']}: went back from prefix "
                                 f"{last[i]} to {ks}")
                else:
                    last[i] = ahead[0]
                    seen_k.append(ahead[0])
        if got_any:
            quiet_since = time.time()
        if done_at is None and (c.snapshot().mode.value != "running"
                                or time.time() - t0 > max_seconds):
            done_at = time.time()
        elif done_at is not None:
            # Over when every tab has applied the last frame sent and rendered nothing
            # new for a while (or a minute has passed).
            sync = pages[0].app.sync
            applied = all(f >= sync.frame for f in sync.acked().values())
            if applied and time.time() - quiet_since > 2.0 or time.time() - done_at > 60:
                break
    for p in pages:
        p.page.evaluate("() => window.__sfcFrames.stop()")
    return seen_k, fails, last_frame


def _check_final(run, last: list) -> None:
    """Once the run has finished, the last frame each tab rendered (the one it shows) is
    the state after the last event."""
    matcher = Matcher(run)
    final = matcher.state(run.events)
    for i, frame in enumerate(last):
        assert frame is not None, f"tab {i} rendered no frame"
        ks, why = matcher.match(frame)
        assert any(np.array_equal(matcher.state(k), final)
                   and matcher.agent_at[k] == matcher.agent_at[-1] for k in ks), \
            f"tab {i}: the finished run shows prefixes {ks}, not the final state " \
            f"({run.events} events): {why}"


def play(pages, run, shots_dir, label: str, speed: float, *, min_frames: int,
         finish: bool = True, max_seconds: float = 40.0) -> list[int]:
    """Play the loaded run at ``speed`` on the controller; every frame each page renders
    must be one prefix of ``run`` (never going back), and with ``finish`` the finished
    run's screenshot the final state.  Returns the prefixes seen."""
    c = pages[0].app.controller
    for p in pages:
        p.wait_frames(3)
    c.set_speed(speed)
    try:
        seen, fails, last = _check_frames(pages, run, shots_dir, label,
                                          max_seconds=max_seconds)
    finally:
        if not finish:
            c.pause()
    assert not fails, f"{len(fails)} of {len(seen) + len(fails)} frames are no one " \
                      "state of the run:\n" + "\n".join(fails[:10])
    assert len(seen) >= min_frames, f"only {len(seen)} frames rendered"
    assert len(set(seen)) >= min(3, len(seen)), f"the frames saw too little: {seen}"
    if finish:
        assert c.snapshot().mode.value == "finished", "the run did not finish"
        _check_final(run, last)
    pages[0].page.screenshot(path=str(shots_dir / f"frames_{label}.png"))
    return seen
