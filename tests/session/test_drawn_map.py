"""The map a user drew is the source of truth (issue 9, item 1): a curve or iteration change
shows a view derived from it and never rewrites it, the panel is told what the carry-over
did, and every map edit can be undone and redone, also after a restart."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.session import Controller, UserError
from app.session.autosave import session_path
from app.session.mapstate import HISTORY_DEPTH


def blocked_cells(snap) -> set[tuple[int, int]]:
    return {tuple(int(v) for v in snap.cells[i]) for i in np.flatnonzero(snap.blocked)}


def view(ctl: Controller) -> tuple:
    s = ctl.snapshot()
    start = tuple(int(v) for v in s.cells[s.start])
    return (s.curve, s.iteration, frozenset(blocked_cells(s)), start)


def test_the_issue_reproduction_switching_curve_and_back_keeps_the_map(ctl) -> None:
    ctl.load_static("example1")
    ctl.toggle_cell(4, 4)
    ctl.toggle_cell(2, 5)
    drawn = blocked_cells(ctl.snapshot())
    assert len(drawn) == 15 and {(4, 4), (2, 5), (5, 2)} <= drawn  # (5, 2) is waypoint 55
    ctl.set_curve("peano")
    s = ctl.snapshot()
    assert (s.curve, s.side) == ("peano", 9)
    assert s.drawn_lattice == ("hilbert", 3)
    assert s.lattice_note.startswith("peano 9×9: a view carried over by area from the map "
                                     "drawn on hilbert 8×8")
    assert "switching back to hilbert iteration 3 restores the drawn map" in s.lattice_note
    assert s.edited
    ctl.set_curve("hilbert")
    s = ctl.snapshot()
    assert blocked_cells(s) == drawn
    assert s.lattice_note == ""


def test_iteration_down_and_up_gives_example1_back(ctl) -> None:
    ex1 = blocked_cells(ctl.snapshot())
    assert len(ex1) == 13
    ctl.set_iteration(2)
    s = ctl.snapshot()
    assert "its 13 blocked cells (20.3 % of the area) became" in s.lattice_note
    ctl.set_iteration(3)
    assert blocked_cells(ctl.snapshot()) == ex1  # was 20 cells before the fix


def test_a_lossless_carry_over_says_so(ctl) -> None:
    ctl.set_iteration(4)
    assert "its 13 blocked cells carried over as 52 (the same area)" in ctl.snapshot().lattice_note


def test_edits_on_a_derived_view_stay_there_and_can_be_kept_as_the_map(ctl) -> None:
    ex1 = blocked_cells(ctl.snapshot())
    ctl.set_iteration(4)
    ctl.toggle_cell(15, 15)
    here = blocked_cells(ctl.snapshot())
    assert "1 cell edited here" in ctl.snapshot().lattice_note
    ctl.set_iteration(3)
    assert blocked_cells(ctl.snapshot()) == ex1  # the drawn map is untouched
    ctl.set_iteration(4)
    assert blocked_cells(ctl.snapshot()) == here  # and the view keeps its edit
    ctl.keep_view()
    s = ctl.snapshot()
    assert s.drawn_lattice == ("hilbert", 4) and s.lattice_note == ""
    assert s.undo_label == "keep the hilbert 16×16 view as the map"
    ctl.set_iteration(3)  # now derived from iteration 4: (15, 15) is a quarter of (7, 7)
    s = ctl.snapshot()
    assert blocked_cells(s) == ex1 and s.drawn_lattice == ("hilbert", 4)
    ctl.set_iteration(4)
    assert blocked_cells(ctl.snapshot()) == here
    with pytest.raises(UserError, match="keep view: the map shown is already"):
        ctl.keep_view()
    assert [ctl.undo() for _ in range(3)] == [
        "iteration 4", "iteration 3", "keep the hilbert 16×16 view as the map"]
    assert ctl.snapshot().drawn_lattice == ("hilbert", 3)  # the map drawn there again


def test_undo_and_redo_every_kind_of_edit(ctl) -> None:
    steps = [
        (lambda: ctl.toggle_cell(4, 4), "toggle (4, 4)"),
        (lambda: ctl.paint_rect(0, 6, 1, 7, True), "paint 4 cells"),
        (lambda: ctl.set_start(3, 0), "start (3, 0)"),
        (lambda: ctl.set_random(0.2, 0.0, 1), "random obstacles 20 %, seed 1"),
        (lambda: ctl.clear_obstacles(), "clear all obstacles"),
        (lambda: ctl.set_iteration(4), "iteration 4"),
        (lambda: ctl.set_curve("peano"), "curve peano"),
        (lambda: ctl.load_static("example1"), "load example1"),
        (lambda: ctl.split_region(0), "split into 4"),
    ]
    seen = [view(ctl)]
    for act, label in steps:
        act()
        assert ctl.snapshot().undo_label == label
        seen.append(view(ctl))
    for k in range(len(steps) - 1, -1, -1):
        assert ctl.undo() == steps[k][1]
        assert view(ctl) == seen[k]
    assert ctl.snapshot().undo_label is None
    with pytest.raises(UserError, match="undo: nothing to undo"):
        ctl.undo()
    for k, (_, label) in enumerate(steps):
        assert ctl.redo() == label
        assert view(ctl) == seen[k + 1]
    with pytest.raises(UserError, match="redo: nothing to redo"):
        ctl.redo()


def test_a_new_edit_drops_the_redo_stack_and_undo_is_at_least_50_deep(ctl) -> None:
    assert HISTORY_DEPTH >= 50
    for i in range(60):
        ctl.toggle_cell(i % 8, 7 - (i // 8) % 2)  # row 7 and 6 cells, on and off
    undo, redo = ctl.history_labels
    assert len(undo) == 60 and redo == []
    for _ in range(60):
        ctl.undo()
    assert blocked_cells(ctl.snapshot()) == blocked_cells(Controller(autosave=False).snapshot())
    ctl.redo()
    ctl.toggle_cell(6, 6)
    assert ctl.history_labels[1] == []


def test_undo_of_an_online_edit_branches_the_run_where_it_happened(ctl) -> None:
    ctl.step(10)
    t = ctl.snapshot().t
    ctl.toggle_cell(7, 7)
    assert ctl.snapshot().blocked[ctl.waypoint_at(7, 7)]
    ctl.step(20)
    ctl.undo()
    s = ctl.snapshot()
    assert (s.t, s.mode.value) == (t, "paused")  # back to the edit's step, not t = 0
    assert not s.blocked[ctl.waypoint_at(7, 7)]
    ctl.step(s.total + 1000)  # and the run goes on to the paper's Example 1 result
    assert ctl.snapshot().metrics["moves"] == 56


def test_the_undo_history_survives_a_restart(tmp_path) -> None:
    path = tmp_path / "last.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(4, 4)
    a.set_curve("peano")
    a.toggle_cell(8, 8)
    a.set_curve("hilbert")
    a.set_iteration(2)
    labels, shown = a.history_labels, view(a)
    a.close()
    assert json.loads(path.read_text())["iteration"] == 2  # the autosave stays a scenario
    b = Controller(autosave_path=path)
    s = b.snapshot()
    assert view(b) == shown and b.history_labels == labels
    assert s.restored_at is not None and s.drawn_lattice == ("hilbert", 3)
    b.set_curve("peano")  # the peano view's own edit came back with the session
    b.set_iteration(2)
    assert (8, 8) in blocked_cells(b.snapshot())
    while b.snapshot().undo_label is not None:
        b.undo()
    assert view(b) == view(Controller(autosave=False))
    b.close()


def test_a_torn_or_damaged_session_restores_the_map_alone(tmp_path) -> None:
    path = tmp_path / "last.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(4, 4)
    a.close()
    session_path(path).write_text('{"sfc_viewer_autosave": 1, "current": 3')
    b = Controller(autosave_path=path)
    assert (4, 4) in blocked_cells(b.snapshot()) and b.history_labels == ([], [])
    assert any("damaged Undo history" in w for w in b.startup_warnings)
    b.close()
    path.write_text(path.read_text().replace('"iteration":3', '"iteration":3 '))
    c = Controller(autosave_path=path)  # the pair no longer matches: the map alone
    assert (4, 4) in blocked_cells(c.snapshot()) and c.history_labels == ([], [])
    c.close()


def test_start_from_the_example_instead_of_the_restored_session(tmp_path) -> None:
    path = tmp_path / "last.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(4, 4)
    a.close()
    b = Controller(autosave_path=path)
    assert b.snapshot().restored_at is not None and b.snapshot().edited
    b.start_fresh()
    s = b.snapshot()
    assert s.restored_at is None and not s.edited and (4, 4) not in blocked_cells(s)
    b.undo()
    assert (4, 4) in blocked_cells(b.snapshot())  # the session is one Undo away
    b.close()


# --------------------------------------------------------------------------- properties

LATTICES = [("hilbert", 2), ("hilbert", 3), ("hilbert", 4), ("peano", 1), ("peano", 2),
            ("zorder", 3), ("moore", 3), ("boustrophedon", 4)]

ops = st.one_of(
    st.tuples(st.just("switch"), st.sampled_from(LATTICES)),
    st.tuples(st.just("toggle"), st.tuples(st.floats(0, 0.999), st.floats(0, 0.999))),
    st.tuples(st.just("paint"), st.tuples(st.floats(0, 0.999), st.floats(0, 0.999),
                                          st.floats(0, 0.999), st.floats(0, 0.999),
                                          st.booleans())),
    st.tuples(st.just("start"), st.tuples(st.floats(0, 0.999), st.floats(0, 0.999))),
    st.tuples(st.just("random"), st.integers(0, 5)),
    st.tuples(st.just("clear"), st.none()),
    st.tuples(st.just("step"), st.integers(1, 30)),
)


def _apply(ctl: Controller, op) -> bool:
    """Apply one operation; False if the controller refused it (a UserError)."""
    kind, arg = op
    side = ctl.snapshot().side
    try:
        if kind == "switch":
            curve, k = arg
            if ctl.snapshot().curve != curve:
                ctl.set_curve(curve)
            ctl.set_iteration(k)
        elif kind == "toggle":
            ctl.toggle_cell(int(arg[0] * side), int(arg[1] * side))
        elif kind == "paint":
            ctl.paint_rect(*(int(v * side) for v in arg[:4]), arg[4])
        elif kind == "start":
            ctl.set_start(int(arg[0] * side), int(arg[1] * side))
        elif kind == "random":
            ctl.set_random(0.25, 0.3, arg)
        elif kind == "clear":
            ctl.clear_obstacles()
        elif kind == "step":
            ctl.step(arg)
    except UserError:
        return False
    return True


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(ops, min_size=1, max_size=25))
def test_returning_to_the_drawn_lattice_restores_the_map_exactly(seq) -> None:
    """Over random edit and switch sequences: whenever the view comes back to the lattice
    the map is drawn on, it is exactly the map as last edited there; and a derived view the
    user comes back to, with the drawn map unchanged since, is exactly as it was left."""
    ctl = Controller(autosave=False)
    drawn_at, drawn_map = ("hilbert", 3), view(ctl)
    left: dict = {}  # lattice -> the view when it was last left
    for op in seq:
        before = view(ctl)
        here = before[:2]
        if not _apply(ctl, op):
            assert view(ctl) == before  # a refused edit changes nothing
            continue
        now = view(ctl)
        if op[0] == "switch":
            if now[:2] != here:
                left[here] = before
            if now[:2] == drawn_at:
                assert now == drawn_map
            elif now[:2] in left:
                assert now == left[now[:2]]
        elif op[0] in ("random", "clear") or here == drawn_at:
            if now != before:  # a new map drawn here, or the drawn map edited
                drawn_at, drawn_map = here, now
                left = {}  # every derived view follows the drawn map
        assert ctl.snapshot().drawn_lattice == drawn_at


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(ops, min_size=1, max_size=15))
def test_undo_walks_back_through_every_edit_and_redo_forward(seq) -> None:
    ctl = Controller(autosave=False)
    seen = [view(ctl)]
    for op in seq:
        # a switch is a curve change and an iteration change: one undo step each
        parts = ([("curve", op[1][0]), ("iteration", op[1][1])] if op[0] == "switch"
                 else [op])
        for part in parts:
            n = len(ctl.history_labels[0])
            try:
                if part[0] == "curve":
                    ctl.set_curve(part[1])
                elif part[0] == "iteration":
                    ctl.set_iteration(part[1])
                else:
                    _apply(ctl, part)
            except UserError:
                pass
            if len(ctl.history_labels[0]) > n:
                seen.append(view(ctl))
    for k in range(len(seen) - 2, -1, -1):
        ctl.undo()
        assert view(ctl) == seen[k]
    for k in range(1, len(seen)):
        ctl.redo()
        assert view(ctl) == seen[k]


# --------------------------------------------------------------------------- autosave faults


def test_a_failing_autosave_is_shown_in_the_viewer_and_clears_when_it_works(tmp_path) -> None:
    """(issue 17, item 2) A read-only or full disk used to fail silently; the panel now
    shows why, and says so again when writes work."""
    from app.viewer import build_app

    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the autosave's folder should be")
    a = build_app("127.0.0.1", 0, None, blocker / "last.json", start_loop=False)
    try:
        c = a.controller
        c.toggle_cell(4, 4)
        c.flush_autosave()
        s = c.snapshot()
        assert s.autosave_error and s.autosave_error.startswith(
            f"autosave: cannot write {str(blocker / 'last.json')!r}")
        assert "your edits are not being saved" in s.autosave_error
        a.refresh()
        assert a.panel.problem_md.visible and "cannot write" in a.panel.problem_md.content
        blocker.unlink()
        blocker.mkdir()
        c.toggle_cell(4, 4)
        c.flush_autosave()
        assert c.snapshot().autosave_error is None
        a.refresh()
        assert not a.panel.problem_md.visible
    finally:
        a.stop()


def test_a_corrupt_autosave_is_kept_as_a_backup_before_it_is_overwritten(tmp_path) -> None:
    path = tmp_path / "last.json"
    path.write_bytes(b'{"iteration": 3, "obstacles": {"indices": [1, 2')
    c = Controller(autosave_path=path)
    warning = next(w for w in c.startup_warnings if w.startswith("autosave: ignored"))
    backups = list(tmp_path.glob("last.json.corrupt-*"))
    assert len(backups) == 1 and backups[0].read_bytes().startswith(b'{"iteration": 3')
    assert f"kept it as {str(backups[0])!r}" in warning
    c.toggle_cell(4, 4)
    c.close()
    assert json.loads(path.read_text())["iteration"] == 3  # overwritten, the backup stays
    assert backups[0].exists()


def test_the_undo_stack_does_not_keep_old_runs_alive(ctl) -> None:
    import gc
    import weakref

    ctl.step(10)
    ctl.toggle_cell(7, 7)  # an online edit: its undo step remembers the run
    old = weakref.ref(ctl.run)
    ctl.reset()
    ctl.toggle_cell(6, 6)  # not online: a fresh run replaces the old one
    gc.collect()
    assert old() is None
    assert ctl.history_labels[0][-2:] == ["toggle (7, 7)", "toggle (6, 6)"]


def test_the_undo_stack_is_bounded_in_memory_too() -> None:
    from app.session.mapstate import History

    c = Controller(autosave=False)
    c.set_iteration(8)  # 65,536 cells: each hand layer 64 KB
    c.maps.history = History(max_bytes=1 << 20)  # a small budget, to see it bind
    for i in range(40):
        c.toggle_cell(i, 200)
    assert 1 <= len(c.history_labels[0]) < 40
    assert c.maps.history.nbytes() <= 1 << 20
    c.undo()  # what is kept still undoes
    assert c.snapshot().undo_label is not None


def test_the_panel_says_the_session_was_restored_and_offers_the_example(tmp_path) -> None:
    import time as _time

    from app.viewer import build_app

    path = tmp_path / "last.json"
    a = Controller(autosave_path=path)
    a.toggle_cell(4, 4)
    a.close()
    app = build_app("127.0.0.1", 0, None, path, start_loop=False)
    try:
        p = app.panel
        app.refresh()
        at = app.controller.snapshot().restored_at
        assert p.restored_md.visible and p.btn_fresh.visible
        assert p.restored_md.content == (
            f"*Restored your last session (autosaved "
            f"{_time.strftime('%H:%M', _time.localtime(at))}).*")
        assert p.btn_fresh.label == "Start from Example 1 instead"
        assert "(edited)" in p.status.content
        app.controller.start_fresh()
        app.refresh()
        assert not p.restored_md.visible and not p.btn_fresh.visible
        assert "(edited)" not in p.status.content
    finally:
        app.stop()
