"""The guided lesson (the Run tab's "Lesson: Example 1"): a run's decisions, one at a time,
told in the paper's terms (Sec. IV-A's V, A(V, G) - O, p and R; Sec. V's walk-through).

A decision is one choice of the target p: the events from the first one pursuing p to the
one that senses it.  Everything a text says is read off the run's own event log (kind,
cell, source, target) and G's neighbours, so a lesson on an edited map still tells the
truth; nothing of Algorithm 1's choice is re-done here.  Pure: no viser, no controller.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from sfc_core.planner import EventKind, frontier_mask

MINUS = "\u2212"  # the set difference's minus sign, as the paper prints it
SET_SHOWN = 16  # members of a set written out before the ellipsis
MAX_DECISIONS = 5000  # a lesson is for small maps; a long run's lesson stops here

_MOVE, _VISIT, _DETECT, _FINISH = (int(k) for k in (EventKind.MOVE, EventKind.VISIT,
                                                   EventKind.DETECT, EventKind.FINISH))


@dataclass(frozen=True)
class Decision:
    """One choice of p and its outcome.  ``t`` is the event count when p was chosen,
    ``t_sense`` the event count just before p was sensed (the agent on R[-2])."""

    number: int  # 1, 2, ...
    t: int
    t_sense: int
    current: int  # c when p was chosen
    visited: tuple[int, ...]  # V then, ascending
    frontier: tuple[int, ...]  # A(V, G) - O then, ascending
    detected: tuple[int, ...]  # O then, ascending
    target: int  # p
    route: tuple[int, ...]  # R = [c, ..., p]
    sensed_from: int  # R[-2]
    blocked: bool  # p was found blocked (joined O); else the agent moved onto it
    after: tuple[int, ...] = ()  # A(V, G) - O once p was sensed

    @property
    def plain(self) -> bool:
        """The curve's next waypoint, next to c, found free: the agent just follows the
        curve, as the paper tells it ("this happens till 21")."""
        return self.target == self.current + 1 and len(self.route) == 2 and not self.blocked


@dataclass(frozen=True)
class LessonStep:
    """What the lesson panel shows at one step: its title, its text (markdown), the event
    count the viewer's cursor goes to, and the cells the text names by role."""

    title: str
    text: str
    t: int
    highlight: dict[str, tuple[int, ...]] = field(default_factory=dict)


def fmt_set(cells, shown: int = SET_SHOWN) -> str:
    """A set in the paper's style: runs of five or more as "0, 1, …, 21"."""
    vals = sorted(int(v) for v in cells)
    parts: list[str] = []
    i = 0
    while i < len(vals):
        j = i
        while j + 1 < len(vals) and vals[j + 1] == vals[j] + 1:
            j += 1
        if j - i >= 4:
            parts += [str(vals[i]), str(vals[i] + 1), "…", str(vals[j])]
        else:
            parts += [str(v) for v in vals[i: j + 1]]
        i = j + 1
    if len(parts) > shown:
        parts = parts[:shown] + [f"… ({len(vals)} cells)"]
    return "{" + ", ".join(parts) + "}"


def decisions(kind: np.ndarray, cell: np.ndarray, source: np.ndarray, target: np.ndarray,
              graph, start: int, limit: int = MAX_DECISIONS) -> list[Decision]:
    """Every decision of a single agent's run on a static map, from its event log."""
    n = graph.n
    visits = np.zeros(n, np.int32)
    visits[start] = 1
    detected = np.zeros(n, bool)
    out: list[Decision] = []
    cur = int(start)
    t0 = 0
    moves: list[int] = []
    for i in range(len(kind)):
        k = int(kind[i])
        if k == _FINISH or len(out) >= limit:
            break
        c = int(cell[i])
        if k == _MOVE:
            moves.append(c)
            continue
        if k not in (_VISIT, _DETECT):  # waits and retries belong to changing maps
            raise ValueError("lesson: the run has events of a changing map; a lesson "
                             "tells a static map's run")
        p = int(target[i])
        vis = visits > 0
        front = frontier_mask(graph, vis, detected)
        out.append(Decision(
            number=len(out) + 1, t=t0, t_sense=i, current=cur,
            visited=tuple(np.flatnonzero(vis).tolist()),
            frontier=tuple(np.flatnonzero(front).tolist()),
            detected=tuple(np.flatnonzero(detected).tolist()), target=p,
            route=(cur, *moves, p), sensed_from=int(source[i]), blocked=k == _DETECT))
        for m in moves:
            visits[m] += 1
        cur = moves[-1] if moves else cur
        if k == _VISIT:
            visits[c] += 1
            cur = c
        else:
            detected[c] = True
        moves = []
        t0 = i + 1
        after = tuple(np.flatnonzero(frontier_mask(graph, visits > 0, detected)).tolist())
        out[-1] = dataclasses.replace(out[-1], after=after)
    return out


def _why(d: Decision, strategy: str) -> str:
    p, c = d.target, d.current
    if strategy != "paper":
        return (f"The run's rule is **{strategy}**, not the paper's minimum: it chose "
                f"p = {p} among A(V, G) {MINUS} O.")
    why = (f"**Why {p}:** the paper's minimum rule, p = min(A(V, G) {MINUS} O): the lowest "
           f"waypoint number next to V that is neither visited nor a detected obstacle.")
    nxt = c + 1
    if p == nxt:
        why += f" It is the curve's next waypoint after c = {c}, so the agent follows the curve."
    elif nxt in d.detected:
        why += (f" The curve's next waypoint after c = {c}, {nxt}, is a detected obstacle "
                f"(in O), so the smallest number left is {p}.")
    elif nxt in d.visited:
        why += (f" The curve's next waypoint after c = {c}, {nxt}, is already visited, so "
                f"the smallest number left is {p}.")
    else:
        why += (f" The curve's next waypoint after c = {c}, {nxt}, is not next to V, so the "
                f"smallest number left is {p}.")
    return why


def _route(d: Decision) -> str:
    p, r = d.target, d.route
    if len(r) == 2:
        return f"**Route:** R = [{r[0]}, {p}]: p is next to c, so the agent senses it from {r[0]}."
    inner = ", ".join(map(str, r))
    return (f"**Route:** R = [{inner}], the shortest route to p through visited (known free) "
            f"cells: {len(r) - 2} move{'s' * (len(r) > 3)} to R[{MINUS}2] = {d.sensed_from}, "
            f"and p is sensed from there.")


def _sensed(d: Decision) -> str:
    p, s = d.target, d.sensed_from
    if d.blocked:
        return (f"**Sensed:** from {s}, {p} is **blocked**: {p} joins O, and the agent, "
                f"still on {s}, chooses again.")
    return f"**Sensed:** from {s}, {p} is **free**: the agent moves onto {p}, and V gains {p}."


def decision_text(d: Decision, strategy: str = "paper",
                  corner: tuple[int, ...] = ()) -> str:
    """The lesson's text at decision d (markdown); ``corner``: cells diagonal to V that
    A(V, G) leaves out, worth a word early in the lesson."""
    lines = [
        f"V = {fmt_set(d.visited)}  ",
        f"A(V, G) {MINUS} O = {fmt_set(d.frontier)}  ",
        f"c = {d.current}, chosen **p = {d.target}**",
        "",
        _why(d, strategy),
        "",
        _route(d),
        "",
        _sensed(d),
        "",
        f"Now A(V, G) {MINUS} O = {fmt_set(d.after)}.",
    ]
    if corner:
        one = len(corner) == 1
        lines += ["", f"*{fmt_set(corner)} touch{'es' if one else ''} V only at a corner: G "
                  f"joins cells that share a side, so {'it is' if one else 'they are'} not in "
                  "A(V, G) (the paper's own lists name such cells too).*"]
    return "\n".join(lines)


def corner_cells(d: Decision, cells: np.ndarray | None) -> tuple[int, ...]:
    """Unvisited, undetected cells diagonal to V and not in A(V, G) - O (a 2D lattice)."""
    if cells is None or np.asarray(cells).shape[1] != 2:
        return ()
    where = {(int(x), int(y)): v for v, (x, y) in enumerate(np.asarray(cells).tolist())}
    skip = set(d.visited) | set(d.frontier) | set(d.detected)
    out = set()
    for v in d.visited:
        x, y = (int(c) for c in cells[v])
        for dx in (-1, 1):
            for dy in (-1, 1):
                w = where.get((x + dx, y + dy))
                if w is not None and w not in skip:
                    out.add(w)
    return tuple(sorted(out))


def _grouped(ds: list[Decision]) -> list[list[Decision]]:
    """Decisions as the lesson tells them: one by one, except that a run of plain ones
    (the agent following the curve) is told twice one by one and then as one step, with
    the decision that ends it (the paper's "this happens till 21, when an obstacle is
    detected at 22")."""
    out: list[list[Decision]] = []
    i = 0
    while i < len(ds):
        j = i
        while j < len(ds) and ds[j].plain:
            j += 1
        if j - i <= 2 + 1:  # too short a run to be worth telling in one step
            out += [[d] for d in ds[i: max(j, i + 1)]]
            i = max(j, i + 1)
            continue
        out += [[ds[i]], [ds[i + 1]]]
        end = j + 1 if j < len(ds) and ds[j].target == ds[j].current + 1 else j
        out.append(list(ds[i + 2: end]))
        i = end
    return out


def lesson_steps(kind, cell, source, target, graph, start: int, *, strategy: str = "paper",
                 name: str = "Example 1", total_moves: int | None = None,
                 limit: int = MAX_DECISIONS) -> list[LessonStep]:
    """The lesson: an introduction (t = 0), one step per decision, and the end."""
    ds = decisions(kind, cell, source, target, graph, start, limit)
    intro = (f"The agent starts on waypoint {start} of the curve and knows nothing of the map. "
             f"At each decision it takes the set A(V, G) {MINUS} O of cells next to the visited "
             f"set V that are not detected obstacles O, chooses the target p, walks the route "
             f"R to the cell before p and senses p from there.\n\n"
             f"This run makes **{len(ds)} decisions**. Press **Next** for the first.")
    steps = [LessonStep(f"Lesson: {name}", intro, 0, {"current": (int(start),)})]
    for group in _grouped(ds):
        d = group[-1]
        marks = {"target": (d.target,), "sensed_from": (d.sensed_from,),
                 "frontier": d.frontier, "route": d.route}
        if len(group) == 1:
            title = f"Decision {d.number} of {len(ds)}"
            corner = corner_cells(d, graph.cells) if d.number <= 2 else ()
            steps.append(LessonStep(title, decision_text(d, strategy, corner), d.t_sense,
                                    marks))
            continue
        run = group[:-1] if not group[-1].plain else group
        title = f"Decisions {group[0].number}–{d.number} of {len(ds)}"
        walked = fmt_set([x.target for x in run])
        text = (f"From c = {run[0].current} the agent **follows the curve**: at each of these "
                f"{len(run)} decisions p = min(A(V, G) {MINUS} O) is the curve's next "
                f"waypoint c + 1, next to c, and sensed free: it visits {walked}.")
        if run is not group:
            text += f"\n\nThen, at c = {d.current}:\n\n" + decision_text(d, strategy)
        else:
            text += f"\n\nNow V = {fmt_set(d.visited + (d.target,))}, A(V, G) {MINUS} O = " \
                    f"{fmt_set(d.after)}."
        steps.append(LessonStep(title, text, d.t_sense, marks))
    fin = [i for i in range(len(kind)) if int(kind[i]) == _FINISH]
    if fin and len(ds) < limit:
        t_end = fin[0] + 1
        visits = np.zeros(graph.n, np.int32)
        visits[start] = 1
        moved = np.asarray(kind[:t_end]) <= _VISIT
        np.add.at(visits, np.asarray(cell[:t_end])[moved], 1)
        nv = int((visits > 0).sum())
        moves = int(moved.sum()) if total_moves is None else total_moves
        steps.append(LessonStep(
            "The end", f"A(V, G) {MINUS} O is empty: every free cell connected to the start is "
            f"visited (the paper's Lemma 1), and the run ends.\n\n**{moves} moves**, "
            f"**{nv} cells** visited, **{len(ds)} decisions**, "
            f"{sum(d.blocked for d in ds)} of them finding an obstacle.", t_end, {}))
    return steps
