"""The map being edited, its derived views and its Undo history.

The map is a ``sfc_core.map.MapLayers``: the scenario's shapes rasterised at the current
iteration, and a hand layer of cells over them.  Clicks, rectangles, random clutter and
everything a file gives as indices, cells or a map go to the hand layer as *cells*, not
waypoint indices, so switching curves keeps the same map, and changing the iteration
carries it over by area (``app.session.mapstate``: the drawn map stays the source of truth,
other lattices show views derived from it).

Ground-truth edits while paused go to the live planner (``Run.record_edit``: only cells it
has not sensed can change what it does; cells it has visited cannot be blocked).  An edit
after scrubbing back to t branches the run at t.  With compare on, every edit restarts both
runs at t = 0: the two runs would no longer share one map history.
"""

from __future__ import annotations

import dataclasses
import weakref
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from sfc_core.layout import Layout, lattice_layout
from sfc_core.map import MapLayers, block_mean, random_mask

from .inputs import UserError, coord, integer, random_inputs
from .mapstate import DrawnMap, Entry, History, MapState, overlay_between
from .mode import Mode
from .timeline import Run

if TYPE_CHECKING:
    from .controller import Controller


def as_bool(value: Any, what: str) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise UserError(f"{what} must be true or false, got {value!r}")


def with_first(starts: tuple[int, ...], start: int,
               blocked: np.ndarray | None = None) -> tuple[int, ...]:
    """The agents' starts with agent 0's at ``start``; a start that lands on another's
    place (or on a blocked cell) is left to the split."""
    if not starts:
        return ()
    out = [int(start)]
    for s in starts[1:]:
        if s in out or (blocked is not None and blocked[s]):
            break  # the agents after it keep their indices only if none is dropped
        out.append(int(s))
    return tuple(out)


class MapEditor:
    """The current map (lattice, layers, start, title, drawn map and overlays, where it
    came from) and every edit of it, each one undoable.  Runs under the controller's lock."""

    def __init__(self, ctl: Controller) -> None:
        self.ctl = ctl
        # Set by the first ``apply_state``, before the controller serves anyone.
        self.layout: Layout = None  # type: ignore[assignment]
        self.layers: MapLayers = None  # type: ignore[assignment]
        self.start = 0
        self.name = ""
        self.description = ""
        # The map as drawn (app.session.mapstate): a lattice other than the drawn one shows
        # a view derived from it, with the user's edits there as overlays.
        self.drawn: DrawnMap | None = None
        self.overlays: dict = {}
        self.edited = False
        # The static scenario the map came from (None: an upload or a file), restored with
        # the map by Undo; with ``edited`` it tells the Scenario dropdown what is shown.
        self.origin: str | None = None
        self.starts: tuple[int, ...] = ()  # the scenario's agents' starts (MapState.starts)
        self.dynamic: tuple[dict, ...] = ()  # the scenario's dynamic entries (MapState.dynamic)
        self.timing: tuple = (None, None, None)  # patience, retry, retries (MapState.timing)
        self.warnings: tuple[str, ...] = ()  # from the last load, or start-up
        self.history = History()
        self._carried_cache: tuple = (None, 0, None)  # (drawn, side, carried layers)

    # -- the state as a whole -------------------------------------------------------------
    def capture(self) -> MapState:
        return MapState(self.layout, self.layers, self.start, self.name, self.description,
                        self.drawn, self.overlays, self.edited, self.origin, self.starts,
                        self.dynamic, self.timing)

    def apply_state(self, state: MapState, run: Run | None = None) -> None:
        """Make ``state`` the map, with a fresh run at t = 0 (or ``run``, already on it)."""
        ctl = self.ctl
        was_3d = ctl.voxels.active
        ctl.voxels.leave()  # a load (or a 2D Undo) shows a 2D map
        layout = state.layout
        if run is None:
            mask = state.layers.render(layout, state.start)
            run = ctl.fresh_run(layout, mask, state.start, state.starts,
                                dynamic=(state.dynamic, state.timing, state.drawn))
        ctl.comparison.fit(layout)
        changed_grid = layout is not self.layout or was_3d
        self.layout, self.layers, self.start = layout, state.layers, state.start
        self.name, self.description = state.name, state.description
        self.drawn, self.overlays = state.drawn, state.overlays
        self.edited, self.origin = state.edited, state.origin
        self.starts = state.starts
        self.dynamic, self.timing = state.dynamic, state.timing
        self.warnings = ()
        if ctl.run is not run:
            ctl.set_run(run)
        ctl.changed(grid=changed_grid)

    def install(self, state: MapState, warnings: Iterable[str]) -> None:
        """A loaded scenario's state becomes the map, with its load warnings."""
        self.apply_state(state)
        self.warnings = tuple(warnings)

    # -- the drawn map and its derived views ------------------------------------------------
    def carried(self, drawn: DrawnMap, side: int) -> MapLayers:
        d, sd, layers = self._carried_cache
        if d is drawn and sd == side:
            return layers
        layers = drawn.layers.carried(side)
        self._carried_cache = (drawn, side, layers)
        return layers

    def view_on(self, drawn: DrawnMap, overlays: dict, layout: Layout) -> tuple[MapLayers, int]:
        """The layers and start shown on ``layout``: the drawn map there, else the drawn map
        carried over by area, with the overlay of the user's edits on that lattice."""
        key = (layout.curve, layout.iteration)
        if key == drawn.lattice:
            return drawn.layers, drawn.start
        layers = self.carried(drawn, layout.side)
        ov = overlays.get(key)
        if ov is not None:
            layers = ov.apply(layers)
        mask = layers.render(layout)
        start = self.map_start(lattice_layout(*drawn.lattice), layout, mask, drawn.start)
        if ov is not None and ov.start is not None and not mask[ov.start]:
            start = ov.start
        return layers, start

    def derive(self, state: MapState) -> MapState:
        if state.drawn is None:
            return state
        layers, start = self.view_on(state.drawn, state.overlays, state.layout)
        return dataclasses.replace(state, layers=layers, start=start,
                                   starts=with_first(state.starts, start))

    def note_view(self, *, redraw: bool = False) -> None:
        """The current lattice's layers and start (just edited) become the drawn map there,
        or, on a derived lattice, its overlay; ``redraw``: a new map drawn here (clear,
        random), so the overlays of other lattices go."""
        self.edited = True
        lay = self.layout
        if lay.is_mosaic:
            self.drawn, self.overlays = None, {}
            return
        key = (lay.curve, lay.iteration)
        d = self.drawn
        if redraw or d is None or d.lattice == key:
            self.drawn = DrawnMap(lay.curve, lay.iteration, self.layers, self.start)
            if redraw or d is None:
                self.overlays = {}
            return
        carried = self.carried(d, lay.side)
        ov = overlay_between(carried, self.layers)
        shown = ov.apply(carried).render(lay)
        derived_start = self.map_start(lattice_layout(*d.lattice), lay, shown, d.start)
        if self.start != derived_start:
            ov = dataclasses.replace(ov, start=self.start)
        overlays = {k: v for k, v in self.overlays.items() if k != key}
        if not ov.empty:
            overlays[key] = ov
        self.overlays = overlays

    def map_start(self, old: Layout, new: Layout, mask: np.ndarray, s: int | None = None,
                  keep_zero: bool = True) -> int:
        """Waypoint 0 stays waypoint 0 (the paper's agent starts where the curve does) when
        ``keep_zero``; any other start keeps its place: the lowest free waypoint on its
        area.  ``s`` defaults to run A's start."""
        s = self.ctl.run.start if s is None else int(s)
        if s == 0 and keep_zero:
            return 0
        x, y = (int(v) for v in old.cells[s])
        a, b = old.side, new.side
        x0, x1 = (x * b) // a, max((x * b) // a + 1, -((-(x + 1) * b) // a))
        y0, y1 = (y * b) // a, max((y * b) // a + 1, -((-(y + 1) * b) // a))
        cand = new.order[y0:y1, x0:x1].ravel()
        free = cand[~mask[cand]]
        return int(free.min() if free.size else cand.min())

    def relayout(self, curve: str, k: int) -> None:
        """Show the map on another lattice: the drawn map is never rewritten, the new
        lattice shows a view derived from it (on a lattice there is always a drawn map)."""
        old = self.layout
        if (old.curve, old.iteration) == (curve, k):
            return
        new_layout = lattice_layout(curve, k)
        drawn = self.drawn
        assert drawn is not None  # a lattice always has its drawn map (a mosaic never relayouts)
        self.ctl.pause_if_running()
        before = self.capture()
        layers, start = self.view_on(drawn, self.overlays, new_layout)
        mask = layers.render(new_layout)
        # The other agents' starts keep their places, as the start does (by area).
        starts = [start] + [self.map_start(old, new_layout, mask, s, keep_zero=False)
                            for s in self.starts[1:]]
        self.layout, self.layers, self.start = new_layout, layers, start
        self.starts = with_first(tuple(starts), start, mask) if self.starts else ()
        self.edited = True
        self.ctl.new_run()
        self.ctl.changed(grid=True)
        self.remember(before, f"curve {curve}" if curve != old.curve else f"iteration {k}")

    def keep_view(self) -> None:
        """Make the view shown on a derived lattice the drawn map (the map drawn on the
        other lattice is replaced; Undo brings it back)."""
        if self.drawn is None or self.capture().lattice == self.drawn.lattice:
            raise UserError("keep view: the map shown is already the drawn map")
        before = self.capture()
        lay = self.layout
        self.drawn = DrawnMap(lay.curve, lay.iteration, self.layers, self.start)
        self.overlays = {}
        self.edited = True
        self.remember(before, f"keep the {lay.curve} {lay.side}×{lay.side} view as the map")

    # -- Undo and Redo ----------------------------------------------------------------------
    def remember(self, before: MapState, label: str, run: Run | None = None,
                 t: int | None = None) -> None:
        """An edit happened: ``before`` goes on the Undo stack (an online one with the run
        and the event count it happened at)."""
        ref = None if run is None else weakref.ref(run)  # the stack must not keep runs alive
        self.history.push(Entry(before, label, ref, t))
        self.ctl.saving.restored_at = None  # an edit accepts the restored session
        self.ctl.changed(scenario=True)

    def _restore(self, entry: Entry) -> None:
        """Make the entry's state the map.  An online edit of the current run is undone (or
        redone) online: the run branches at the event count it happened at, as an edit
        after scrubbing back does; anything else starts a fresh run at t = 0."""
        ctl = self.ctl
        state = entry.state
        run = ctl.run
        if (entry.run is not None and entry.run() is run and entry.t is not None
                and ctl.comparison.run_b is None
                and state.layout is self.layout and entry.t <= run.total):
            mask = state.layers.render(state.layout, run.start)
            if state.start == run.start and not (mask & (run.walk_to(entry.t).visits > 0)).any():
                ctl.pause_if_running()
                if entry.t < run.total:
                    run.truncate(entry.t)
                run.record_edit(entry.t, mask)
                self.apply_state(state, run)
                ctl.set_cursor(entry.t)
                ctl.settle()
                return
        self.apply_state(state)

    def walk_history(self, action: str) -> str:
        """Undo or redo one step: the entry on top of the stack becomes the map, and the
        state it replaces goes on the other stack under the same label."""
        stack = self.history.undo if action == "undo" else self.history.redo
        if not stack:
            raise UserError(f"{action}: nothing to {action}")
        top = stack[-1]
        self.ctl.pause_if_running()
        now = Entry(self.capture(), top.label, top.run, top.t)
        entry = (self.history.pop_undo if action == "undo" else self.history.pop_redo)(now)
        assert entry is not None  # the stack was not empty
        self._restore(entry)
        self.ctl.changed(scenario=True)
        return entry.label

    # -- cells --------------------------------------------------------------------------------
    def cell(self, x: Any, y: Any, action: str) -> tuple[int, int, int]:
        """(x, y, the waypoint there), or UserError naming ``action`` outside the grid."""
        cx, cy = coord(x, f"{action}: x"), coord(y, f"{action}: y")
        side = self.layout.side
        if not (0 <= cx < side and 0 <= cy < side):
            raise UserError(
                f"{action}: cell ({cx}, {cy}) is outside the {side}x{side} grid"
                f" (x and y in 0..{side - 1})"
            )
        return cx, cy, int(self.layout.order[cy, cx])

    def flat_cells(self, cells: Iterable, action: str) -> np.ndarray:
        try:
            seq = list(cells)
        except TypeError:
            raise UserError(f"{action}: cells must be a list of (x, y) pairs") from None
        side = self.layout.side
        out = np.empty(len(seq), np.int64)
        for i, c in enumerate(seq):
            try:
                x, y = c
            except (TypeError, ValueError):
                raise UserError(f"{action}: cells[{i}] must be an (x, y) pair, got {c!r}") from None
            cx, cy = coord(x, f"{action}: cells[{i}].x"), coord(y, f"{action}: cells[{i}].y")
            if not (0 <= cx < side and 0 <= cy < side):
                raise UserError(
                    f"{action}: cells[{i}] ({cx}, {cy}) is outside the {side}x{side} grid"
                )
            out[i] = cy * side + cx
        return out

    # -- obstacle edits -----------------------------------------------------------------------
    def edit(self, action: str,
             make: Callable[[MapLayers, np.ndarray, np.ndarray], MapLayers],
             label: str | None = None, redraw: bool = False,
             title: str | None = None) -> None:
        """Apply an obstacle edit: online from t when paused (only unsensed cells matter),
        else a fresh run at t=0.  ``make(layers, shown, visited)`` returns the new layers,
        raising UserError before anything changes.  ``redraw``: the edit draws a new map
        (clear, random clutter) rather than changing the one shown, and ``title`` is its
        name (the scenario's no longer fits it); ``label`` names it on the Undo stack."""
        ctl = self.ctl
        before = self.capture()
        ctl.pause_if_running()
        run, layout = ctl.run, self.layout
        online = ctl.mode == Mode.PAUSED and ctl.comparison.run_b is None
        t = ctl.cursor if online else 0
        if online:
            shown = run.mask_at(t)
            visited = run.walk_to(t).visits > 0
            base = self.layers
            if shown is not run.head:  # scrubbed back before a later edit
                base = base.matching(shown, layout, run.start)
        else:
            shown = run.head
            visited = np.zeros(layout.n, dtype=bool)
            visited[run.start] = True
            visited[list(self.starts)] = True  # the scenario's starts stay free too
            base = self.layers
        new = make(base, shown, visited)
        if layout.is_mosaic:  # one value per (maybe coarse) cell, by area over its block
            new = new.on_blocks(layout, new.shape_grid.ravel()[layout.flat])
            fine = np.flatnonzero(visited[layout.order].ravel() & new.grid().ravel())
            new = new.with_cells(fine, False) if fine.size else new  # V stays free
        else:
            new = new.free_cells(layout, np.flatnonzero(visited))  # V stays free
        mask = new.render(layout, run.start)
        if np.array_equal(mask, shown):
            return
        if online and t > 0:
            if t < run.total:
                run.truncate(t)
            run.record_edit(t, mask)
            self.layers = new
            self.note_view(redraw=redraw)
            self._retitle(title)
            ctl.settle()
            self.remember(before, label or action, run, t)
        else:
            self.layers = new
            self.note_view(redraw=redraw)
            self._retitle(title)
            ctl.new_run()
            self.remember(before, label or action)

    def _retitle(self, title: str | None) -> None:
        """A map drawn anew (random clutter, a maze, cleared) is no longer the scenario it
        replaced: it takes its own name, and "(edited)" counts from here."""
        if title is None:
            return
        lay = self.layout
        self.name = f"{title} ({lay.side}×{lay.side})"
        self.description = ""
        self.origin = None
        self.edited = False

    def toggle_cell(self, x: Any, y: Any) -> None:
        cx, cy, wp = self.cell(x, y, "toggle")

        def make(layers, shown, visited):
            if wp == self.ctl.run.start:
                raise UserError(f"toggle: cell ({cx}, {cy}) is the start; move the start first")
            if wp in self.starts:
                raise UserError(f"toggle: cell ({cx}, {cy}) is agent {self.starts.index(wp)}'s "
                                "start (the scenario's starts); it stays free")
            if visited[wp]:
                raise UserError(
                    f"toggle: cell ({cx}, {cy}) was already visited by the agent; only cells it"
                    " has not sensed can change"
                )
            flat = self.layout.block_flat(wp)  # the cell at its region's resolution
            return layers.with_cells(flat, not bool(shown[wp]))

        self.edit("toggle", make, f"toggle ({cx}, {cy})")

    def paint(self, action: str, flat: np.ndarray, blocked: bool) -> None:
        if flat.size == 0:
            return
        layout, start = self.layout, self.ctl.run.start
        if layout.is_mosaic:
            # A coarse cell takes the paint when it covers at least half of it, and then
            # all of it, so erasing what was just painted undoes it.
            touched = np.zeros(layout.side * layout.side)
            touched[flat] = 1.0
            covered = block_mean(touched.reshape(layout.side, layout.side), layout)
            cells = np.flatnonzero(covered >= 0.5 - 1e-9)
            flat = np.flatnonzero(np.isin(layout.order.ravel(), cells[cells != start]))
        else:
            flat = flat[flat != layout.flat[start]]

        def make(layers, shown, visited):
            return layers.with_cells(flat, blocked)

        self.edit(action, make, f"{'paint' if blocked else 'erase'} {flat.size} cells")

    def set_cells(self, cells: Iterable[tuple[int, int]], blocked: Any) -> None:
        flat = self.flat_cells(cells, "paint")
        self.paint("paint", flat, as_bool(blocked, "paint: blocked"))

    def paint_rect(self, x0: Any, y0: Any, x1: Any, y1: Any, blocked: Any) -> None:
        xs = sorted((coord(x0, "paint: x0"), coord(x1, "paint: x1")))
        ys = sorted((coord(y0, "paint: y0"), coord(y1, "paint: y1")))
        value = as_bool(blocked, "paint: blocked")
        side = self.layout.side
        if xs[1] < 0 or ys[1] < 0 or xs[0] >= side or ys[0] >= side:
            raise UserError(
                f"paint: rectangle ({xs[0]}, {ys[0]})-({xs[1]}, {ys[1]}) is outside the"
                f" {side}x{side} grid"
            )
        gx = np.arange(max(xs[0], 0), min(xs[1], side - 1) + 1)
        gy = np.arange(max(ys[0], 0), min(ys[1], side - 1) + 1)
        flat = (gy[:, None] * side + gx[None, :]).ravel()
        self.paint("paint", flat, value)

    def clear(self) -> None:
        def make(layers, shown, visited):
            side = self.layout.side
            return MapLayers((), np.zeros((side, side), bool), np.zeros((side, side), np.int8))

        self.edit("clear", make, "clear all obstacles", redraw=True, title="Empty map")

    def set_random(self, fraction: Any, clustering: Any, seed: Any) -> None:
        f, c, s = random_inputs(fraction, clustering, seed)
        layout = self.layout
        try:
            if layout.is_mosaic:
                mask = self.ctl.mosaic.random_mask(f, c, s)
            else:
                mask = random_mask(layout.n, fraction=f, clustering=c, seed=s,
                                   start=self.ctl.run.start, cells=layout.cells)
        except ValueError as e:
            raise UserError(f"random: {e}") from None

        def make(layers, shown, visited):
            side = layout.side
            hand = mask[layout.order].astype(np.int8)  # a coarse cell's whole block
            return MapLayers((), np.zeros((side, side), bool), hand)

        self.edit("random", make, f"random obstacles {100 * f:g} %, seed {s}", redraw=True,
                  title=f"Random map: {100 * f:g} % obstacles, clustering {c:g}, seed {s}")

    def set_generated(self, kind: Any, seed: Any, corridor: Any) -> None:
        """Replace every obstacle by a seeded maze or floor of rooms (sfc_core.map.generate),
        its lattice shifted so that the start lies in a room: every free cell stays
        reachable from it."""
        from sfc_core.map.generate import KINDS, generate_grid

        if kind not in KINDS:
            raise UserError(f"generate: kind {kind!r} must be one of {', '.join(KINDS)}")
        s = integer(seed, "generate: seed")
        w = integer(corridor, "generate: corridor")
        layout = self.layout
        if layout.is_mosaic:
            raise UserError("generate: a mosaic has no single lattice to lay a maze on; "
                            "merge its regions first")
        side = layout.side
        sx, sy = (int(v) for v in layout.cells[self.ctl.run.start])
        u = w + 1
        ox, oy = (sx % u, sy % u) if w >= 1 else (0, 0)
        m = max(ox, oy)
        try:
            sub = generate_grid(str(kind), side - m, s, w)
        except ValueError as e:
            raise UserError(str(e)) from None
        grid = np.ones((side, side), dtype=bool)
        grid[oy:oy + side - m, ox:ox + side - m] = sub

        def make(layers, shown, visited):
            return MapLayers((), np.zeros((side, side), bool), grid.astype(np.int8))

        what = kind.replace('_', ' ')
        self.edit("generate", make, f"{what} seed {s}, corridor {w}", redraw=True,
                  title=f"{what.capitalize()}: seed {s}, corridor {w}")

    def set_start(self, x: Any, y: Any) -> None:
        cx, cy, wp = self.cell(x, y, "start")
        if self.ctl.run.head[wp]:
            raise UserError(f"start: cell ({cx}, {cy}) is blocked; free it first or pick another")
        if wp == self.start:
            return
        before = self.capture()
        self.start = wp
        self.starts = with_first(self.starts, wp)  # agent 0's start is the start
        self.note_view()
        self.ctl.new_run()
        self.remember(before, f"start ({cx}, {cy})")
