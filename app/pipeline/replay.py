"""A run as one self-contained HTML page that replays it with no server (issue 23): the
``share`` command, the viewer's Share button and the notebook's ``app.share`` all call this.

The page is viser's own player (``StateSerializer.as_html``: its client inlined, with play,
pause, speed and a scrubber), so nothing of a player is written here.  What it plays is the
viewer's own drawing: a headless ``Controller`` plans the run to its end, and the viewer's
``SceneView`` draws each frame's ``Snapshot`` into the scene of a private viser server that
nobody connects to (127.0.0.1, a free port), while viser's scene serializer records every
message, a sleep of 1 / fps between frames.  So the grid, the curve and its numbers, the
obstacles (truth and detected), V shaded by visits, the frontier, p, R, the path and the
agent, several agents, movers, mosaics and voxels look as they do in the viewer, and nothing
of Algorithm 1 is re-done.  The replay adds, in the scene (a replay carries no GUI panel), the
narration of each frame's last event in the paper's words and a legend of what is drawn
(``app.pipeline.overlay``).

A frame shows every ``steps_per_frame``-th step (by default enough that there are at most
``MAX_FRAMES``); a file over ``max_mb`` is drawn again with fewer frames, and its page says
so (as it says when a frame shows more than one step).  MB here is 10^6 bytes.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sfc_core.scenario import Scenario

MAX_FRAMES = 300  # the default steps per frame keeps a replay near this many frames
FPS_RANGE = (1, 60)
DEFAULT_FPS = 10
DEFAULT_MAX_MB = 50.0
HOLD_SECONDS = 2.0  # the last frame stays this long before the player loops
MB = 1_000_000
THIN_TRIES = 4  # at most this many drawings to get under the cap
_QUIET = threading.Lock()  # viser prints a banner to stdout; one private server at a time


class ShareError(ValueError):
    """A bad share option; the message starts with the option's name."""


def client_bytes() -> int:
    """The size of viser's client, which every replay holds whole."""
    import viser

    return (Path(viser.__file__).parent / "client" / "build" / "index.html").stat().st_size


@dataclass(frozen=True)
class ShareOptions:
    strategy: str | None = None  # None: the paper's rule
    agents: int | None = None  # None: the scenario's
    split: str | None = None  # None: the scenario's
    trajectory: str | None = None  # draw the smoothed trajectory: arc, dubins or spline
    steps_per_frame: int | None = None  # None: enough that there are <= MAX_FRAMES frames
    fps: int = DEFAULT_FPS
    max_mb: float = DEFAULT_MAX_MB
    title: str | None = None  # None: the scenario's name

    def checked(self) -> ShareOptions:
        """The options, or ShareError naming the first bad one (before any work)."""
        from app.session.agents import MAX_AGENTS, SPLIT_CHOICES
        from app.session.trajectory import METHODS
        from sfc_core.strategies import STRATEGIES

        if not FPS_RANGE[0] <= self.fps <= FPS_RANGE[1]:
            raise ShareError(f"--fps: {self.fps} must be within {FPS_RANGE[0]}..{FPS_RANGE[1]}")
        if self.steps_per_frame is not None and self.steps_per_frame < 1:
            raise ShareError(f"--steps-per-frame: {self.steps_per_frame} must be at least 1")
        floor = client_bytes() / MB
        if not (math.isfinite(self.max_mb) and self.max_mb > floor):
            raise ShareError(f"--max-mb: {self.max_mb:g} must be more than {floor:.2f} (viser's "
                             "client alone, which every file holds)")
        if self.strategy is not None and self.strategy not in STRATEGIES:
            raise ShareError(f"--strategy: {self.strategy!r} is not one of "
                             f"{', '.join(STRATEGIES)}")
        if self.agents is not None and not 1 <= self.agents <= MAX_AGENTS:
            raise ShareError(f"--agents: {self.agents} must be within 1..{MAX_AGENTS}")
        if self.split is not None and self.split not in SPLIT_CHOICES:
            raise ShareError(f"--split: {self.split!r} is not one of {', '.join(SPLIT_CHOICES)}")
        if self.trajectory is not None and self.trajectory not in METHODS:
            raise ShareError(f"--trajectory: {self.trajectory!r} is not one of "
                             f"{', '.join(METHODS)}")
        return self


@dataclass
class Replay:
    """A replay page and what it holds."""

    html: str
    name: str
    frames: int
    steps_per_frame: int
    total: int  # the run's steps (events; clock steps with several agents or movers)
    thinned: bool  # steps_per_frame was raised to stay under max_mb
    seconds: float  # to plan, draw and serialize
    max_mb: float
    notes: list[str] = field(default_factory=list)

    @property
    def bytes(self) -> int:
        return len(self.html.encode("utf-8"))

    def save(self, out: Path | str) -> Path:
        """Write the page to ``out`` through a temporary file (a full disk leaves no half
        file); OutputError (an OSError) naming ``out`` when it cannot be written."""
        from app.outputs import write_atomic

        out = Path(out)
        data = self.html.encode("utf-8")
        def write(tmp: Path) -> None:
            tmp.write_bytes(data)

        write_atomic(out, write)
        return out


def resolve_scenario(scenario: Scenario | str | Path) -> Scenario | Path:
    """A Scenario, a file, or the name of a static scenario ("example1")."""
    from app.session.files import STATIC_DIR
    from sfc_core.scenario import Scenario

    if isinstance(scenario, Scenario):
        return scenario
    path = Path(scenario)
    if not path.exists() and path.suffix == "" and (STATIC_DIR / f"{path.name}.json").is_file():
        return STATIC_DIR / f"{path.name}.json"
    return path


def planned_controller(scenario: Scenario | str | Path, options: ShareOptions,
                       cancel: Callable[[], bool] | None = None):
    """A headless Controller (no autosave) on ``scenario`` with the options' strategy and
    agents, its run planned to the end.  UserError (a ValueError) naming the field for a bad
    scenario."""
    from app.session import Controller

    ctl = Controller(resolve_scenario(scenario), autosave=False)
    if options.strategy is not None:
        ctl.set_strategy(options.strategy)
    if options.agents is not None or options.split is not None:
        k = options.agents if options.agents is not None else ctl.agents
        if options.split is not None:
            ctl.set_team_choice(k, options.split)
        elif k != ctl.agents:
            ctl.set_agents(k)
    event = threading.Event()
    if cancel is not None:
        watcher = threading.Thread(target=_watch_cancel, args=(cancel, event), daemon=True)
        watcher.start()
    try:
        got = ctl.run_to_end(cancel=event)
    finally:
        event.set()  # stops the watcher
    if got == "cancelled" or (cancel is not None and cancel()):
        raise InterruptedError("share: cancelled")
    return ctl


def _watch_cancel(cancel: Callable[[], bool], event: threading.Event) -> None:
    while not event.wait(0.1):
        if cancel():
            event.set()


def frame_times(total: int, steps_per_frame: int) -> list[int]:
    """The steps t the frames show: 0, N, 2N, ... and always the last one."""
    ts = list(range(0, total + 1, steps_per_frame))
    if ts[-1] != total:
        ts.append(total)
    return ts


@contextlib.contextmanager
def _quiet():
    """viser's banner and "Server stopped" go to stdout whatever ``verbose`` says; a private
    server's would read as another viewer to serve."""
    with _QUIET, contextlib.redirect_stdout(io.StringIO()):
        yield


def draw_html(ctl, steps_per_frame: int, options: ShareOptions, title: str, note: str,
              progress: Callable[[int, int], None] | None = None,
              cancel: Callable[[], bool] | None = None) -> tuple[str, int]:
    """The replay page of ``ctl``'s planned run, a frame every ``steps_per_frame`` steps;
    (html, frames)."""
    import viser

    from app.scene import SceneView

    from .overlay import ReplayOverlay

    total = ctl.snapshot().clock_total
    ts = frame_times(total, steps_per_frame)
    with _quiet():
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        serializer = server.get_scene_serializer()
        view = SceneView(server)
        if options.trajectory is not None:
            view.trajectory.overlay.set_settings(method=options.trajectory)
            view.trajectory.overlay.set_enabled(True)
        overlay = ReplayOverlay(server.scene, title, note)
        ctl.scrub(total)
        last = ctl.snapshot()
        for i, t in enumerate(ts):
            if cancel is not None and cancel():
                raise InterruptedError("share: cancelled")
            if i:
                serializer.insert_sleep(1.0 / options.fps)
            ctl.scrub(t)
            snap = ctl.snapshot()
            with server.atomic():
                view.draw(snap)
                if i == 0:
                    overlay.build(snap, last, view, options.trajectory is not None)
                overlay.update(snap)
            if progress is not None:
                progress(i + 1, len(ts))
        serializer.insert_sleep(HOLD_SECONDS)
        html = serializer.as_html()
    finally:
        with _quiet():
            server.stop()
    return page(html, title, len(ts), steps_per_frame, total), len(ts)


def page(html: str, title: str, frames: int, steps_per_frame: int, total: int) -> str:
    """viser's page with our title and, for scripts and tests, what the replay holds."""
    import html as html_lib
    import json

    info = json.dumps({"title": title, "frames": frames, "steps_per_frame": steps_per_frame,
                       "steps": total, "generator": "sfc-viewer share"})
    html = html.replace("<title>Viser</title>",
                        f"<title>{html_lib.escape(title)} · sfc-viewer replay</title>", 1)
    from ..page_patch import patch_text

    html = patch_text(html)  # a student's laptop with no GPU: no multisampling
    head_end = html.index("</head>")
    return (html[:head_end] + f"<script>window.__SFC_REPLAY__={info};</script>"
            + html[head_end:])


def build_replay(scenario: Scenario | str | Path, options: ShareOptions = ShareOptions(), *,
                 controller=None,
                 progress: Callable[[int, int], None] | None = None,
                 cancel: Callable[[], bool] | None = None) -> Replay:
    """The replay of ``scenario``'s run (or of ``controller``'s, already planned).  A page
    over ``options.max_mb`` is drawn again with fewer frames, up to THIN_TRIES times;
    ShareError naming ``--max-mb`` when even the fewest frames do not fit."""
    options = options.checked()
    t0 = time.perf_counter()
    ctl = controller if controller is not None else planned_controller(scenario, options,
                                                                       cancel)
    snap = ctl.snapshot()
    total = int(snap.clock_total)
    title = options.title or snap.scenario_name or "run"
    cap = int(options.max_mb * MB)
    spf = options.steps_per_frame or max(1, math.ceil(total / MAX_FRAMES))
    thinned = False
    base = client_bytes()
    html, frames = "", 0
    for attempt in range(THIN_TRIES):
        note = frame_note(spf, total, options.max_mb, thinned)
        html, frames = draw_html(ctl, spf, options, title, note, progress, cancel)
        size = len(html.encode("utf-8"))
        if size <= cap:
            break
        if spf >= max(total, 1) or attempt == THIN_TRIES - 1:
            raise ShareError(
                f"--max-mb: {options.max_mb:g} MB cannot hold this run ({size / MB:.1f} MB at "
                f"{frames} frames, a frame every {spf:,} steps); raise --max-mb or "
                "--steps-per-frame")
        # The frames' share of the file scales with their count; aim a tenth under the cap.
        ratio = (size - base) / max(0.9 * cap - base, 1)
        spf = min(max(total, 1), max(spf + 1, math.ceil(spf * ratio)))
        thinned = True
    note = frame_note(spf, total, options.max_mb, thinned)
    notes = [note] if note else []
    return Replay(html, title, frames, spf, total, thinned, time.perf_counter() - t0,
                  options.max_mb, notes)


def frame_note(spf: int, total: int, max_mb: float, thinned: bool) -> str:
    """What the page says under the grid of the frames it left out ("" when none)."""
    if thinned:
        return (f"Frames thinned to stay under {max_mb:g} MB: one frame every {spf:,} steps "
                f"of {total:,} (--steps-per-frame, --max-mb).")
    if spf > 1:
        return f"One frame every {spf:,} steps of {total:,} (--steps-per-frame)."
    return ""


def share_controller(live, options: ShareOptions = ShareOptions(), **kw) -> Replay:
    """The replay of the viewer's current map and settings (``live``, its Controller): the
    map as its scenario JSON, the strategy, agents and split in force, planned afresh in a
    private controller (the live run is left alone)."""
    from sfc_core.scenario import parse_scenario

    with live.lock:
        doc = live.scenario_json()
        strategy = live.strategy
        name = live.maps.name or "run"
    scenario = parse_scenario(doc)
    opts = ShareOptions(**{**options.__dict__, "strategy": options.strategy or strategy,
                           "title": options.title or name})
    return build_replay(scenario, opts, **kw)


def recording(html: str) -> dict:
    """The recording a replay page holds, decoded as viser's player reads it (base64, then
    zstd, then msgpack): ``durationSeconds`` and ``messages``, a list of (time, message)."""
    import base64
    import re

    import msgspec
    import zstandard

    found = re.search(r'window\.__VISER_EMBED_DATA__="([^"]+)"', html)
    if found is None:
        raise ValueError("replay: the page holds no viser recording")
    raw = base64.b64decode(found.group(1))
    size = int.from_bytes(raw[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=size)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + n])


def label_texts(doc: dict, name: str) -> list[tuple[float, str]]:
    """Each (time, text) a label of the recording shows, in order."""
    out = []
    for t, m in doc["messages"]:
        if m.get("name") != name:
            continue
        if m["type"] == "LabelMessage":
            out.append((t, m["props"]["text"]))
        elif m["type"] == "SceneNodeUpdateMessage" and "text" in m.get("updates", {}):
            out.append((t, m["updates"]["text"]))
    return out
