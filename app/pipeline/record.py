"""Recorded runs, for ``sfc-viewer record`` and the viewer's Record button alike: a run
rendered frame by frame as the viewer draws it (cells in the viewer's palette, the faint
curve, the bold modified path, the agent c, the target p and the route R) into a GIF, or an
MP4 where imageio-ffmpeg is installed (the ``[figures]`` extra).  A recording carries no
panel, so each frame has the legend of what it draws (issue 22 §2) in a column right of the
grid: only the entries that frame shows, in its colours, never a colour code.

Every frame is read off the viewer's own timeline (``app.session.timeline.Run``: its walker,
path, route and ground truth at t) and coloured by the viewer's ``cell_states``, so nothing
of Algorithm 1 is re-done here.  Frames are palette images in one fixed palette: a GIF needs
no colour quantisation (exact colours, and the encoder's frame differencing stays cheap).
"""

from __future__ import annotations

import copy
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from app.scene.palette import (AGENT_RGB, CURVE_RGB, DETECTED, FREE, FRONTIER, FRONTIER_TRUTH,
                               GRIDLINE, HEAT, PALETTE, PATH_RGB, ROUTE_RGB, START_RGB, TRUTH,
                               VISIT0)
from app.scene.texture import cell_states

FORMATS = (".gif", ".mp4")
FPS_RANGE = (1, 50)  # a GIF frame lasts whole hundredths of a second: 50 fps at most
SIZE_RANGE = (64, 4096)
MAX_FRAMES = 300  # the default steps per frame keeps a recording near this many frames
NUMBERS_MIN_PX = 14  # a cell narrower than this has no room for its waypoint number
HEADER_PX = 32
HOLD_SECONDS = 1.0  # the last frame stays this long, so a looping GIF shows the end

# The recording's palette: the viewer's cell palette, the same states under the faint
# curve, then the line and marker colours.
NB = len(PALETTE)
CURVE_SHARE = 0.55  # the curve's share of its colour over a cell: faint, as in the viewer
_BLEND = np.round((1 - CURVE_SHARE) * PALETTE + CURVE_SHARE * np.array(CURVE_RGB)).astype(
    np.uint8)
PATH_I, ROUTE_I, AGENT_I, START_I, TEXT_I, WHITE_I = range(2 * NB, 2 * NB + 6)
REC_PALETTE = np.concatenate([PALETTE, _BLEND, np.array(
    [PATH_RGB, ROUTE_RGB, AGENT_RGB, START_RGB, (0x26, 0x32, 0x38), (0xFF, 0xFF, 0xFF)],
    np.uint8)])


# The legend's rows: (role, words); a role is drawn when the frame shows it.
LEGEND_ROWS = (
    ("free", "not yet known"), ("truth", "blocked, not yet detected"),
    ("detected", "detected obstacle, in O"), ("frontier", "frontier A(V, G) - O"),
    ("frontier_truth", "frontier cell, in fact blocked"),
    ("visited", "visited, in V (darker: more)"), ("curve", "the space-filling curve"),
    ("path", "modified path"), ("route", "route R to the cell before p"),
    ("target", "target p, sensed next"), ("agent", "agent c"), ("start", "start"))
_CELL_ROLES = {"free": FREE, "truth": TRUTH, "detected": DETECTED, "frontier": FRONTIER,
               "frontier_truth": FRONTIER_TRUTH}


def legend_font_px(size: int) -> int:
    """The legend's type size for a grid ``size`` px wide."""
    return int(min(max(size / 50, 11), 24))


def legend_width(size: int) -> int:
    """The legend column's width (even: an mp4's yuv420p needs even sides)."""
    return legend_font_px(size) * 19 // 2 * 2


def legend_height(size: int) -> int:
    return (len(LEGEND_ROWS) * legend_font_px(size) * 3 // 2 + 16) // 2 * 2


class RecordError(ValueError):
    """A bad recording option; the message starts with the option's name."""


@dataclass(frozen=True)
class RecordOptions:
    fps: int = 20
    steps_per_frame: int | None = None  # None: enough that there are <= MAX_FRAMES frames
    size: int = 800
    numbers: bool = False

    def checked(self, side: int) -> RecordOptions:
        """The options, or RecordError naming the first bad one."""
        if not FPS_RANGE[0] <= self.fps <= FPS_RANGE[1]:
            raise RecordError(f"--fps: {self.fps} must be within {FPS_RANGE[0]}..{FPS_RANGE[1]}")
        if self.steps_per_frame is not None and self.steps_per_frame < 1:
            raise RecordError(f"--steps-per-frame: {self.steps_per_frame} must be at least 1")
        if not SIZE_RANGE[0] <= self.size <= SIZE_RANGE[1]:
            raise RecordError(f"--size: {self.size} must be within "
                              f"{SIZE_RANGE[0]}..{SIZE_RANGE[1]} pixels")
        if self.numbers and self.size / side < NUMBERS_MIN_PX:
            raise RecordError(
                f"--numbers: a cell is {self.size / side:.1f} px at --size {self.size} on a "
                f"{side} x {side} grid; numbers need {NUMBERS_MIN_PX} px (a larger --size, "
                f"at least {math.ceil(NUMBERS_MIN_PX * side)}, or a smaller grid)")
        return self


def check_output(out: Path) -> str:
    """The format ("gif" or "mp4"), or RecordError naming ``-o``; an mp4 needs
    imageio-ffmpeg.  The folder is checked by ``app.outputs.check_output``."""
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise RecordError(f"-o: {out.name} must end in .gif or .mp4")
    if suffix == ".mp4" and not have_ffmpeg():
        raise RecordError(f"-o: {out.name} needs imageio-ffmpeg (pip install "
                          "'sfc-viewer[figures]'); a .gif needs nothing more")
    return suffix[1:]


def have_ffmpeg() -> bool:
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


def frame_times(total: int, steps_per_frame: int | None) -> list[int]:
    """The event counts t the frames show: 0, N, 2N, ... and always the last one."""
    n = steps_per_frame or max(1, math.ceil(total / MAX_FRAMES))
    ts = list(range(0, total + 1, n))
    if ts[-1] != total:
        ts.append(total)
    return ts


class FrameRenderer:
    """Draws one frame of a run: a palette-index image (H, W), header strip on top."""

    def __init__(self, layout, start: int, options: RecordOptions, title: str = "",
                 show_truth: bool = True) -> None:
        from PIL import Image, ImageDraw

        self.Image, self.ImageDraw = Image, ImageDraw
        self.layout = layout
        self.start = int(start)
        self.title = title
        self.show_truth = show_truth
        side = layout.side
        s = int(options.size) // 2 * 2  # even sides: an mp4's yuv420p needs them
        self.s = s
        self.cell_px = s / side
        self.legend_w = legend_width(s)
        self.height = max(s, legend_height(s)) + HEADER_PX
        self.width = s + self.legend_w
        # where each pixel of the square lands on the finest lattice; row 0 is the top
        # (largest y), as on the screen
        pix = (np.arange(s) * side) // s
        self.own = layout.order[pix[::-1]][:, pix]  # (s, s) waypoint under each pixel
        edge = np.zeros((s, s), bool)
        if self.cell_px >= 8:  # grid lines between cells, as the viewer draws them
            edge[1:, :] |= self.own[1:, :] != self.own[:-1, :]
            edge[:, 1:] |= self.own[:, 1:] != self.own[:, :-1]
        self.edge = edge
        cells = np.asarray(layout.cells, np.float64)
        block = (np.ones(len(cells)) if layout.block is None
                 else np.asarray(layout.block, np.float64))
        cx = (cells[:, 0] + block / 2) * self.cell_px
        cy = s - (cells[:, 1] + block / 2) * self.cell_px
        self.centres = np.stack([cx, cy], axis=1)
        self.path_w = int(max(2, min(8, round(self.cell_px / 6))))
        self.curve = self._mask_layer(lambda d: d.line(self._pts(np.arange(len(cells))),
                                                       fill=1, width=max(1, self.path_w // 2)))
        self.numbers = None
        if options.numbers:
            font = self._font(max(8, int(self.cell_px * 0.24)))
            inset = 0.08 * self.cell_px
            half = self.cell_px / 2

            def draw_numbers(d) -> None:  # in each cell's top-left corner, clear of the path
                for v, (x, y) in enumerate(self.centres.tolist()):
                    d.text((x - half + inset, y - half + inset), str(v), fill=1, font=font,
                           anchor="lt")

            self.numbers = self._mask_layer(draw_numbers)
        self._path_img = Image.new("L", (s, s), 0)
        self._path_draw = ImageDraw.Draw(self._path_img)
        self._path_drawn = 0  # path points already painted into _path_img
        self.font = self._font(15)
        self.legend_font = self._font(legend_font_px(s))
        self.legend_roles: tuple[str, ...] = ()  # the last frame's legend (tests read it)

    def _font(self, size: int):
        from PIL import ImageFont

        try:
            return ImageFont.load_default(size=size)
        except TypeError:  # Pillow without FreeType: its one bitmap size
            return ImageFont.load_default()

    def _pts(self, waypoints) -> list[tuple[float, float]]:
        return [tuple(p) for p in self.centres[np.asarray(waypoints, np.int64)].tolist()]

    def _mask_layer(self, draw: Callable) -> np.ndarray:
        img = self.Image.new("L", (self.s, self.s), 0)
        draw(self.ImageDraw.Draw(img))
        return np.asarray(img, bool)

    def _paint_path(self, path: np.ndarray) -> np.ndarray:
        """The path's mask, painted on from the last frame (frames only go forward; a
        shorter path than painted repaints it)."""
        n = len(path)
        if n < self._path_drawn:
            self._path_img.paste(0, (0, 0, self.s, self.s))
            self._path_drawn = 0
        a = max(0, self._path_drawn - 1)
        if n - a >= 2:
            self._path_draw.line(self._pts(path[a:n]), fill=1, width=self.path_w,
                                 joint="curve")
        self._path_drawn = n
        return np.asarray(self._path_img, bool)

    def render(self, state) -> np.ndarray:
        """The frame of ``state`` (the snapshot-shaped namespace ``run_state`` gives)."""
        states = cell_states(state, self.show_truth)
        img = states[self.own]
        img[self.edge] = GRIDLINE
        img[self.curve] += NB  # the faint curve: each state's blend with the curve colour
        img[self._paint_path(state.path)] = PATH_I
        if self.numbers is not None:  # white on a detected (dark) cell, else dark
            dark = states[self.own] == DETECTED
            img[self.numbers & ~dark] = TEXT_I
            img[self.numbers & dark] = WHITE_I
        canvas = np.full((self.height, self.width), WHITE_I, np.uint8)
        canvas[HEADER_PX:HEADER_PX + self.s, :self.s] = img
        im = self.Image.fromarray(canvas, "P")
        d = self.ImageDraw.Draw(im)
        off = np.array([0.0, HEADER_PX])
        cp = self.cell_px
        r = max(3.0, 0.26 * cp)
        if state.route and len(state.route) >= 2:
            d.line([tuple(p) for p in (self.centres[state.route] + off).tolist()],
                   fill=ROUTE_I, width=max(2, self.path_w // 2))
        if state.target is not None:
            x, y = self.centres[state.target] + off
            h = 0.42 * cp * (1 if self.layout.block is None else self.layout.block[state.target])
            d.rectangle((x - h, y - h, x + h, y + h), outline=ROUTE_I,
                        width=max(2, int(cp / 10)))
        # As the viewer draws them: the start a diamond, the agent a disc in its path's
        # colour on a white ring.
        x, y = self.centres[self.start] + off
        d.polygon([(x, y - r * 0.8), (x + r * 0.8, y), (x, y + r * 0.8), (x - r * 0.8, y)],
                  fill=START_I)
        x, y = self.centres[state.current] + off
        ring = max(1.5, 0.25 * r)
        d.ellipse((x - r - ring, y - r - ring, x + r + ring, y + r + ring), fill=WHITE_I)
        d.ellipse((x - r, y - r, x + r, y + r), fill=AGENT_I)
        head = f"step {state.t:,} / {state.total:,}  ·  {state.moves:,} moves"
        d.text((8, HEADER_PX / 2), f"{self.title}  ·  {head}" if self.title else head,
               fill=TEXT_I, font=self.font, anchor="lm")
        self._draw_legend(d, state, states)
        return np.asarray(im)

    def roles_shown(self, state, states: np.ndarray) -> tuple[str, ...]:
        """The legend's roles this frame draws (``states``: its cells' palette indices)."""
        present = set(np.unique(states).tolist())
        shown = {r for r, i in _CELL_ROLES.items() if i in present}
        if any(VISIT0 <= i < VISIT0 + HEAT for i in present):
            shown.add("visited")
        shown |= {"curve", "agent", "start"}
        if len(state.path) > 1:
            shown.add("path")
        if state.route and len(state.route) >= 2:
            shown.add("route")
        if state.target is not None:
            shown.add("target")
        return tuple(r for r, _ in LEGEND_ROWS if r in shown)

    def _draw_legend(self, d, state, states: np.ndarray) -> None:
        """The legend column right of the grid: a swatch and the words of each role the
        frame shows, top down."""
        f = legend_font_px(self.s)
        x0 = self.s + f // 2
        y = HEADER_PX + f // 2
        words = dict(LEGEND_ROWS)
        self.legend_roles = roles = self.roles_shown(state, states)
        for role in roles:
            cy = y + f * 3 // 4
            box = (x0, cy - f // 2, x0 + f, cy + f // 2)
            if role in _CELL_ROLES:
                d.rectangle(box, fill=_CELL_ROLES[role], outline=GRIDLINE)
            elif role == "visited":  # the ramp, lightest to darkest
                w = f / 3
                for k in range(3):
                    i = VISIT0 + round(k * (HEAT - 1) / 2)
                    d.rectangle((x0 + k * w, box[1], x0 + (k + 1) * w, box[3]), fill=i)
            elif role == "curve":
                d.line((x0, cy, x0 + f, cy), fill=NB + FREE, width=max(2, f // 5))
            elif role in ("path", "route"):
                d.line((x0, cy, x0 + f, cy), fill=PATH_I if role == "path" else ROUTE_I,
                       width=max(2, f // 4))
            elif role == "target":
                d.rectangle(box, outline=ROUTE_I, width=max(2, f // 6))
            elif role == "agent":
                d.ellipse(box, fill=AGENT_I)
            else:  # the start's diamond
                r = f / 2
                d.polygon([(x0 + r, cy - r), (x0 + f, cy), (x0 + r, cy + r), (x0, cy)],
                          fill=START_I)
            d.text((x0 + f * 3 // 2, cy), words[role], fill=TEXT_I, font=self.legend_font,
                   anchor="lm")
            y += f * 3 // 2


def run_state(run, t: int) -> SimpleNamespace:
    """The run at event count t, in the shape ``cell_states`` and ``render`` read: what
    the viewer's snapshot holds, from the same timeline calls."""
    w = run.walk_to(t)
    path = run.path_at(t)
    current = int(path[-1])
    target, route = run.target_route(t, current)
    return SimpleNamespace(
        cells=run.layout.cells, agents=(), blocked=run.mask_at(t), spans=None,
        frontier=np.array(w.front, np.int32), detected=w.detected.copy(),
        visit_count=w.visits.copy(), path=path, current=current, target=target,
        route=route, t=t, total=run.total, moves=run.moves_at(t))


def private_copy(run):
    """A copy of a viewer run for a recording in the background: the live run goes on
    changing under its lock while the copy is walked.  The layout and graphs are read-only
    and shared."""
    memo: dict = {id(run.layout): run.layout}
    for obj in (run.layout, run.layout.graph, run.planner.graph,
                getattr(run.layout, "mosaic", None)):
        if obj is None:
            continue
        memo[id(obj)] = obj
        for v in vars(obj).values():
            memo[id(v)] = v
    # The snapshot fields still waiting to read the live run (``truth.keep_reading``) hold
    # the controller's lock, which cannot be copied: they are the live run's, not the copy's.
    memo[id(run.readers)] = type(run.readers)()
    return copy.deepcopy(run, memo)


@dataclass
class RecordResult:
    path: Path
    frames: int
    events: int
    seconds: float
    bytes: int


def frames_of(run, options: RecordOptions, title: str, *,
              progress: Callable[[int, int], None] | None = None,
              cancel: Callable[[], bool] | None = None) -> Iterator[np.ndarray]:
    """Every frame of a finished (or partial) run, then the last one held HOLD_SECONDS."""
    renderer = FrameRenderer(run.layout, run.start, options, title)
    ts = frame_times(run.total, options.steps_per_frame)
    frame = np.zeros((0, 0), np.uint8)
    for i, t in enumerate(ts):
        if cancel is not None and cancel():
            raise InterruptedError("record: cancelled")
        frame = renderer.render(run_state(run, t))
        if progress is not None:
            progress(i + 1, len(ts))
        yield frame
    for _ in range(max(0, round(HOLD_SECONDS * options.fps) - 1)):
        yield frame


def write_gif(frames: Iterator[np.ndarray], out: Path, fps: int) -> None:
    """Each frame after the first keeps only the pixels that changed: the others are one
    transparent index past the palette, over the frame before (disposal 1).  Example 1's
    67 frames: 418 KB written whole, 166 KB so, the same pictures decoded."""
    from PIL import Image

    clear = len(REC_PALETTE)  # the transparent index
    assert clear < 256, "a GIF's palette holds 256 colours: none left for transparency"
    pal = REC_PALETTE.ravel().tolist() + [0, 0, 0]

    def images():
        prev: np.ndarray | None = None
        im = None
        for f in frames:
            if im is not None and prev is not None and np.array_equal(f, prev):
                yield im  # the same again (painting its changes twice is no change)
                continue
            shown = f
            if prev is not None and prev.shape == f.shape:
                shown = f.copy()
                shown[f == prev] = clear
            prev = f
            im = Image.fromarray(shown, "P")
            im.putpalette(pal)
            yield im

    it = images()
    first = next(it)
    # Pillow merges identical consecutive frames into one longer one (the held end).
    first.save(out, format="GIF", save_all=True, append_images=it,
               duration=round(1000 / fps), loop=0, optimize=False, transparency=clear,
               disposal=1)


def write_mp4(frames: Iterator[np.ndarray], out: Path, fps: int) -> None:
    import imageio_ffmpeg

    writer = None
    try:
        try:
            for f in frames:
                rgb = REC_PALETTE[f]
                if writer is None:
                    h, w = f.shape
                    # ffmpeg quiet: a failure is our one line, not its own lines first
                    writer = imageio_ffmpeg.write_frames(
                        str(out), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                        macro_block_size=2, quality=7, output_params=["-f", "mp4"],
                        ffmpeg_log_level="quiet")
                    writer.send(None)
                writer.send(np.ascontiguousarray(rgb))
        finally:
            if writer is not None:
                writer.close()
    except OSError as e:
        raise _why_ffmpeg_failed(e, out) from None


def _why_ffmpeg_failed(exc: OSError, out: Path) -> OSError:
    """ffmpeg's failure with its reason: imageio-ffmpeg raises a bare IOError (it was
    "cannot write ...: OSError" after ffmpeg's own lines, issue 25, item 9)."""
    import errno

    if exc.strerror:
        return exc
    try:
        st = os.statvfs(out.parent)
        full = st.f_bavail * st.f_frsize < (1 << 20)
    except OSError:
        full = False
    if full:
        return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return OSError(errno.EIO, "ffmpeg could not write the video")


def record_run(run, out: Path, options: RecordOptions, *, title: str = "",
               progress: Callable[[int, int], None] | None = None,
               cancel: Callable[[], bool] | None = None) -> RecordResult:
    """Render ``run`` (a ``timeline.Run``, stepped as far as it should be shown) into
    ``out`` (.gif or .mp4), through a temporary file: a failure leaves no half file."""
    from app.outputs import write_atomic

    fmt = check_output(out)
    options.checked(run.layout.side)
    t0 = time.perf_counter()
    count = [0]

    def counted(i: int, n: int) -> None:
        count[0] = n
        if progress is not None:
            progress(i, n)

    frames = frames_of(run, options, title, progress=counted, cancel=cancel)
    writer = write_gif if fmt == "gif" else write_mp4
    write_atomic(out, lambda tmp: writer(frames, tmp, options.fps))
    return RecordResult(out, count[0], run.total, time.perf_counter() - t0,
                        out.stat().st_size)


def scenario_run(scenario, strategy: str = "paper"):
    """The viewer's timeline of a scenario's run, planned to the end; RecordError for what
    a recording does not draw (several agents, a map that changes, voxels)."""
    from app.session.timeline import Run
    from sfc_core.layout import lattice_layout, mosaic_layout

    if scenario.agents > 1:
        raise RecordError(f"scenario: {scenario.name!r} has {scenario.agents} agents; a "
                          "recording shows one agent's run")
    if scenario.dynamic:
        raise RecordError(f"scenario: {scenario.name!r} changes with time (dynamic); a "
                          "recording shows a static map")
    if scenario.mosaic is None and scenario.cells().shape[1] == 3:
        raise RecordError(f"curve: {scenario.curve!r} is 3D; a recording draws 2D curves")
    layout = (mosaic_layout(scenario.mosaic) if scenario.mosaic is not None
              else lattice_layout(scenario.curve, scenario.iteration))
    starts = scenario.starts
    run = Run(layout, scenario.blocked_mask(), starts[0] if starts else scenario.start,
              strategy)
    while run.advance(1 << 20):
        pass
    return run
