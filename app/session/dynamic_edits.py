"""Edits of the obstacles that change with time (issue 12), made while paused: "obstacle
from now", "vanish from now" and a mover drawn cell by cell.

Each edit is an entry of the scenario's ``dynamic`` list (``MapState.dynamic``), so it is
saved with the map and Undo takes it back; the map the user drew stays the source of
truth.  The run keeps its steps up to the cursor (nothing changed before it: the planner is
replayed on the new schedule and must give the same positions) and the steps after it are
dropped, as after any edit made scrubbed back.  Runs under the controller's lock.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.map.dynamic import INFINITY, check_entries

from .agents import AgentsRun
from .inputs import UserError
from .mode import Mode

if TYPE_CHECKING:
    from .controller import Controller

OBSTACLE, VANISH, MOVER = "obstacle from now", "vanish from now", "mover"


def _check_paused(ctl: Controller, action: str) -> None:
    maps = ctl.maps
    if ctl.mode == Mode.RUNNING or ctl.bulk is not None:
        raise UserError(f"{action}: pause first (the map changes from the paused step on)")
    if ctl.comparison.run_b is not None:
        raise UserError(f"{action}: turn compare off first (run B has its own lattice)")
    lay = maps.layout
    if lay.is_mosaic or maps.drawn is None:
        raise UserError(f"{action}: a mosaic's map does not change with time in the viewer")
    if maps.drawn.lattice != (lay.curve, lay.iteration):
        c, k = maps.drawn.lattice
        raise UserError(f"{action}: the map was drawn on {c} iteration {k}; its obstacles "
                        "change with time there only (go back to it, or keep this view)")


def _step_now(ctl: Controller) -> int:
    """The cursor's clock step (a classic run's cursor counts events: its moves so far)."""
    run = ctl.run
    t = min(ctl.cursor, run.total)
    return t if isinstance(run, AgentsRun) else run.moves_at(t)


def _blocked_at(ctl: Controller, wp: int, s: int) -> str | None:
    """What blocks waypoint wp at step s: "static", "span", "mover" or None."""
    run = ctl.run
    if ctl.maps.layers.render(ctl.maps.layout, run.start)[wp]:
        return "static"
    if isinstance(run, AgentsRun) and run.dynamic:
        if run.spans_at(s)[wp]:
            return "span"
        if wp in run.movers_at(s):
            return "mover"
    return None


def _install(ctl: Controller, entries: list[dict], s: int, label: str,
             layers: Any = None) -> None:
    """``entries`` become the map's dynamic list (and ``layers`` its static layers), the run
    replayed on them to step s; undoable under ``label``."""
    maps = ctl.maps
    before = maps.capture()
    old_run = ctl.run
    lay = maps.layout
    new_layers = maps.layers if layers is None else layers
    mask = new_layers.render(lay, old_run.start)
    dyn = ctl.dynamic_for(lay, mask, (tuple(entries), maps.timing, maps.drawn))
    if dyn is None:
        raise UserError(f"{label}: internal error (no schedule)")
    if isinstance(old_run, AgentsRun) and old_run.dynamic and layers is None:
        run = old_run
        try:
            run.reschedule(dyn["schedule"], s)
        except RuntimeError as e:
            raise UserError(f"{label}: {e}") from None
    else:
        # A first entry on a static map, or a static cell made to vanish: a new planner
        # from step 0 (the same split, so the agents do what they did), run up to s.
        run = ctl.fresh_run(lay, mask, old_run.start, maps.starts,
                            dynamic=(tuple(entries), maps.timing, maps.drawn))
        if isinstance(old_run, AgentsRun) and isinstance(run, AgentsRun):
            run.adopt_split(old_run)
        run.advance(s)
        if not isinstance(run, AgentsRun) or not _same_moves(old_run, run, s, ctl.cursor):
            raise UserError(f"{label}: replaying the run to step {s} on the new map did not "
                            "give the same moves (the map was edited during the run; Reset "
                            "and add it at the step you want)")
    maps.dynamic = tuple(entries)
    if layers is not None:
        maps.layers = layers
    maps.note_view()
    if ctl.run is not run:
        ctl.set_run(run)
    ctl.set_cursor(s)
    ctl.settle()
    maps.remember(before, label)  # Undo: the map without the entry, a fresh run at 0


def _same_moves(old, new: AgentsRun, s: int, cursor: int) -> bool:
    if new.total < s:
        return False
    if isinstance(old, AgentsRun):
        return bool(old.total >= s and np.array_equal(old.rec.pos[: s + 1],
                                                     new.rec.pos[: s + 1]))
    if old.edits:
        return False
    return bool(np.array_equal(old.path_at(min(cursor, old.total)), new.agent_path(0, s)))


def obstacle_from_now(ctl: Controller, x: Any, y: Any) -> str:
    """Cell (x, y) blocked from the cursor's step on; returns the notice."""
    cx, cy, wp = ctl.maps.cell(x, y, OBSTACLE)
    _check_paused(ctl, OBSTACLE)
    s = _step_now(ctl)
    what = _blocked_at(ctl, wp, s)
    if what == "static":
        raise UserError(f"{OBSTACLE}: ({cx}, {cy}) is a static obstacle already")
    if what == "span":
        raise UserError(f"{OBSTACLE}: ({cx}, {cy}) is blocked at step {s} already")
    if wp == ctl.run.start and s == 0:
        raise UserError(f"{OBSTACLE}: ({cx}, {cy}) is the start; the agent stands there")
    entries = [dict(e) for e in ctl.maps.dynamic]
    entries.append({"cells": [[cx, cy]], "appear": s})
    _install(ctl, entries, s, f"obstacle ({cx}, {cy}) from step {s}")
    return (f"({cx}, {cy}) is blocked from step {s} on: dynamic[{len(entries) - 1}] of the "
            "scenario (saved with it; Undo takes it back)")


def vanish_from_now(ctl: Controller, x: Any, y: Any) -> str:
    """The obstacle on cell (x, y) gone from the cursor's step on; returns the notice."""
    maps = ctl.maps
    cx, cy, wp = maps.cell(x, y, VANISH)
    _check_paused(ctl, VANISH)
    s = _step_now(ctl)
    what = _blocked_at(ctl, wp, s)
    if what is None:
        raise UserError(f"{VANISH}: ({cx}, {cy}) is free at step {s}; nothing to vanish")
    if what == "mover":
        raise UserError(f"{VANISH}: ({cx}, {cy}) holds a mover at step {s}; a mover walks on "
                        "(edit its entry in the scenario file to change its walk)")
    entries = [dict(e) for e in maps.dynamic]
    layers = None
    if what == "static":
        # A static cell that vanishes at s is an obstacle for 0 <= t < s.
        layers = maps.layers.with_cells(np.array([maps.layout.flat[wp]]), False)
        if s > 0:
            entries.append({"cells": [[cx, cy]], "appear": 0, "vanish": s})
    else:
        entries = _cut_spans(entries, cx, cy, wp, s)
    if what == "static" and s == 0:  # gone from the start: simply erased from the map
        maps.toggle_cell(cx, cy)
        return f"({cx}, {cy}) is free from step 0: erased from the static map"
    _install(ctl, entries, s, f"vanish ({cx}, {cy}) from step {s}", layers)
    return (f"({cx}, {cy}) is free from step {s} on: the scenario's dynamic entries say so "
            "(saved with it; Undo takes it back)")


def _cut_spans(entries: list[dict], cx: int, cy: int, wp: int, s: int) -> list[dict]:
    """The entries with cell (x, y)'s spans that hold at step s ended at s (the cell taken
    out of a many-cell entry into one of its own)."""
    out: list[dict] = []
    for e in entries:
        if "cells" not in e and "indices" not in e:
            out.append(e)
            continue
        t0 = int(e.get("appear", 0))
        t1 = e.get("vanish")
        until = INFINITY if t1 is None else int(t1)
        cells = [list(c) for c in e.get("cells", [])]
        idx = [int(v) for v in e.get("indices", [])]
        here = [cx, cy] in cells or wp in idx
        if not here or not t0 <= s < until:
            out.append(e)
            continue
        rest = dict(e)
        if "cells" in e:
            rest["cells"] = [c for c in cells if c != [cx, cy]]
        if "indices" in e:
            rest["indices"] = [v for v in idx if v != wp]
        if rest.get("cells") or rest.get("indices"):
            out.append(rest)
        if s > t0:
            out.append({"cells": [[cx, cy]], "appear": t0, "vanish": s})
    return out


def add_mover(ctl: Controller, cells: Any, loop: Any = False) -> str:
    """A mover along ``cells`` (4-neighbours in turn, or repeats) from the cursor's step
    on; returns the notice.  UserError naming ``mover`` on bad cells."""
    maps = ctl.maps
    try:
        seq = [tuple(c) for c in cells]
    except TypeError:
        raise UserError(f"{MOVER}: cells must be a list of (x, y) pairs") from None
    if not seq:
        raise UserError(f"{MOVER}: click at least one cell first")
    xy = []
    for i, c in enumerate(seq):
        if len(c) != 2:
            raise UserError(f"{MOVER}: cells[{i}] must be an (x, y) pair, got {c!r}")
        cx, cy, _ = maps.cell(c[0], c[1], f"{MOVER}: cells[{i}]")
        xy.append([cx, cy])
    _check_paused(ctl, MOVER)
    s = _step_now(ctl)
    loop = bool(loop)
    if loop and len(xy) > 1 and abs(xy[0][0] - xy[-1][0]) + abs(xy[0][1] - xy[-1][1]) > 1:
        raise UserError(f"{MOVER}: a loop's last cell {tuple(xy[-1])} is not next to its "
                        f"first {tuple(xy[0])} (add the way back, or untick Loop)")
    entries = [dict(e) for e in maps.dynamic]
    entry = {"mover": xy, "start": s, "loop": loop}
    mask = maps.layers.render(maps.layout, ctl.run.start)
    try:
        check_entries([entry], maps.layout.order, mask, field=MOVER)
    except ValueError as e:
        raise UserError(str(e).replace(f"{MOVER}[0].mover", f"{MOVER}: cells", 1)
                        .replace(f"{MOVER}[0].", f"{MOVER}: ", 1)) from None
    entries.append(entry)
    _install(ctl, entries, s, f"mover of {len(xy)} cells from step {s}")
    return (f"a mover walks {len(xy)} cell{'s' * (len(xy) != 1)} from step {s} on"
            f"{' in a loop' if loop else ', then stays'}: dynamic[{len(entries) - 1}] of the "
            "scenario (saved with it; Undo takes it back)")
