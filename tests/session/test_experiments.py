"""The Experiments tab: the background sweep runner (same rows as ``run_sweep``, CSV as the
CLI writes it, plot series, cancel, refusals, crashes) and the panel on a real viser server,
driven through its handles' callbacks with a stand-in client."""

from __future__ import annotations

import csv
import io
import statistics
import threading

import numpy as np
import pytest

import app.session.experiments as experiments
from app.session.experiments import (
    ExperimentError,
    ExperimentRunner,
    blocked_range,
    parse_names,
    total_runs,
)
from sfc_core.experiments.sweep import COLUMNS, SweepSpec, run_sweep, tasks

SPEC = SweepSpec(curves=("hilbert", "boustrophedon"), strategies=("paper", "nearest"),
                 iterations=(3,), blocked=(0.0, 0.1, 0.3), clusterings=(0.0,), runs=2, seed=5)
WAIT = 120.0  # seconds: a bound on the wait, never an assertion on time


def stable(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def finish(runner: ExperimentRunner):
    assert runner.join(WAIT), "the experiment did not finish"
    return runner.status()


# ------------------------------------------------------------------------- the runner
def test_rows_are_those_of_run_sweep():
    seen = []
    runner = ExperimentRunner(on_change=seen.append)
    assert runner.start(SPEC) == total_runs(SPEC) == 24
    st = finish(runner)
    assert (st.running, st.done, st.total, st.error, st.cancelled) == (False, 24, 24, "", False)
    assert st.finished and st.fraction == 1.0 and st.elapsed >= 0.0
    assert stable(runner.rows()) == stable(run_sweep(SPEC, workers=1))
    # told at the start, after every map, and at the end
    assert seen[0].running and seen[0].done == 0
    assert [s.done for s in seen if s.running][1:] == list(range(4, 25, 4))
    assert seen[-1].finished and seen[-1].done == 24


def test_csv_has_the_cli_columns():
    runner = ExperimentRunner()
    runner.start(SPEC)
    finish(runner)
    reader = csv.DictReader(io.StringIO(runner.csv_bytes().decode("utf-8")))
    assert reader.fieldnames == COLUMNS
    got = list(reader)
    rows = runner.rows()
    assert len(got) == len(rows) == 24
    for g, r in zip(got, rows):
        assert g["curve"] == r["curve"] and g["strategy"] == r["strategy"]
        assert float(g["blocked_fraction"]) == r["blocked_fraction"]
        assert int(g["revisits"]) == r["revisits"] and g["error"] == ""


def test_series_are_means_per_curve_and_strategy():
    runner = ExperimentRunner()
    empty_x, empty = runner.series("revisits")
    assert len(empty_x) == 0 and empty == {}
    runner.start(SPEC)
    finish(runner)
    xs, by_label = runner.series("revisits")
    assert xs.tolist() == [0.0, 0.1, 0.3]
    assert list(by_label) == ["hilbert / paper", "hilbert / nearest",
                              "boustrophedon / paper", "boustrophedon / nearest"]
    for ys in by_label.values():
        assert ys.shape == xs.shape and ys.dtype == np.float64 and not np.isnan(ys).any()
    want = statistics.fmean(r["revisits"] for r in runner.rows()
                            if r["curve"] == "hilbert" and r["strategy"] == "nearest"
                            and r["blocked_fraction"] == 0.3)
    assert by_label["hilbert / nearest"][2] == pytest.approx(want)
    assert by_label["hilbert / paper"][0] == 0.0  # no obstacle: no revisit on a Hilbert curve
    _, cov = runner.series("coverage")
    assert all((v == 100.0).all() for v in cov.values())  # Lemma 1
    with pytest.raises(ExperimentError, match="^metric:"):
        runner.series("nope")


def test_series_label_several_iterations_and_clusterings():
    spec = SweepSpec(curves=("hilbert",), strategies=("paper",), iterations=(2, 3),
                     blocked=(0.1,), clusterings=(0.0, 0.5), runs=1, seed=1)
    runner = ExperimentRunner()
    runner.start(spec)
    finish(runner)
    _, by_label = runner.series("moves")
    assert sorted(by_label) == sorted(f"hilbert / paper k={k} c={c:g}"
                                      for k in (2, 3) for c in (0.0, 0.5))


def test_cancel_keeps_the_rows_done_and_stops():
    per_map = len(SPEC.curves) * len(SPEC.strategies)
    runner = ExperimentRunner()
    # Cancel as soon as the first map's rows are in: deterministic, no sleeping.
    runner.on_change = lambda st: runner.cancel() if st.done >= per_map else None
    runner.start(SPEC)
    st = finish(runner)
    assert st.cancelled and not st.running and st.error == ""
    assert st.done == per_map < st.total
    first = run_sweep(SweepSpec(**{**SPEC.__dict__, "blocked": (0.0,), "runs": 1}), workers=1)
    assert stable(runner.rows()) == stable(first)
    assert runner.cancel() is False  # nothing running any more
    # and it can run again afterwards, from scratch
    runner.on_change = None
    runner.start(SPEC)
    assert finish(runner).done == 24


def test_refuses_too_large_and_bad_sweeps():
    runner = ExperimentRunner()
    big = SweepSpec(curves=("hilbert", "moore"), strategies=("paper", "nearest", "ba-star"),
                    iterations=(3,), blocked=tuple(i / 20 for i in range(11)), runs=10)
    assert total_runs(big) == 660 > experiments.MAX_RUNS
    with pytest.raises(ExperimentError, match=r"^runs: 660 runs .* more than the 600"):
        runner.start(big)
    with pytest.raises(ExperimentError, match=r"^runs: 24 runs"):
        ExperimentRunner(max_runs=10).start(SPEC)
    with pytest.raises(ExperimentError, match="^curve: 'nope'"):
        runner.start(SweepSpec(("nope",), ("paper",), (3,), (0.1,)))
    with pytest.raises(ExperimentError, match="^strategy:"):
        runner.start(SweepSpec(("hilbert",), ("fast",), (3,), (0.1,)))
    with pytest.raises(ExperimentError, match="^blocked:"):
        runner.start(SweepSpec(("hilbert",), ("paper",), (3,), (1.5,)))
    with pytest.raises(ExperimentError, match="^iteration:"):
        runner.start(SweepSpec(("hilbert",), ("paper",), (11,), (0.1,)))
    assert isinstance(ExperimentError("x"), ValueError)
    st = runner.status()
    assert not st.running and not st.finished and st.done == 0  # nothing was started


def test_refuses_a_second_start_while_running():
    gate = threading.Event()
    runner = ExperimentRunner()

    def hold(st):  # keep the sweep thread inside its first map until released
        if threading.current_thread().name == "sfc-experiment" and st.running:
            gate.wait(WAIT)

    runner.on_change = hold
    runner.start(SPEC)
    try:
        assert runner.status().running
        with pytest.raises(ExperimentError, match="^run: an experiment is already running"):
            runner.start(SPEC)
    finally:
        gate.set()
    st = finish(runner)
    assert st.done == 24 and stable(runner.rows()) == stable(run_sweep(SPEC, workers=1))


def test_a_crash_in_the_thread_is_an_error_status(monkeypatch):
    def boom(spec, workers, on_rows):
        on_rows([{"curve": "hilbert", "error": ""}])
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(experiments, "run_sweep", boom)
    runner = ExperimentRunner()
    runner.start(SPEC)
    st = finish(runner)
    assert not st.running and st.error == "RuntimeError: disk on fire" and st.done == 1


def test_a_failing_listener_does_not_stop_the_sweep():
    def bad(st):
        raise KeyError("listener")

    runner = ExperimentRunner(on_change=bad)
    runner.start(SPEC)
    st = finish(runner)
    assert st.done == 24 and st.error == ""


def test_blocked_range_and_names():
    assert blocked_range(0, 0.4, 0.1) == (0.0, 0.1, 0.2, 0.3, 0.4)
    assert blocked_range(0, 0.45, 0.1) == (0.0, 0.1, 0.2, 0.3, 0.4)  # stop not on the grid
    assert blocked_range(0.2, 0.2, 0) == (0.2,)
    with pytest.raises(ExperimentError, match="^blocked stop:"):
        blocked_range(0.5, 0.1, 0.1)
    with pytest.raises(ExperimentError, match="^blocked step:"):
        blocked_range(0.0, 0.4, 0)
    with pytest.raises(ExperimentError, match="^blocked step:"):
        blocked_range(0.0, 0.4, -0.1)
    with pytest.raises(ExperimentError, match="^blocked step:"):
        blocked_range(0.0, 0.9, 1e-9)
    with pytest.raises(ExperimentError, match="^blocked start:"):
        blocked_range(None, 0.4, 0.1)
    assert parse_names(" hilbert, boustrophedon,hilbert ", "curves",
                       ("hilbert", "boustrophedon")) == ("hilbert", "boustrophedon")
    with pytest.raises(ExperimentError, match="^curves: 'x'"):
        parse_names("hilbert,x", "curves", ("hilbert",))
    with pytest.raises(ExperimentError, match="^curves: choose"):
        parse_names(" , ", "curves", ("hilbert",))
    assert len(tasks(SPEC)) == 6


# ------------------------------------------------------------------------- the panel
class FakeClient:
    """Stands in for a viser ClientHandle: records notifications and downloads."""

    def __init__(self) -> None:
        self.notes: list[tuple[str, str, str | None]] = []
        self.files: list[tuple[str, bytes]] = []

    def add_notification(self, title, body, **kw):
        self.notes.append((title, body, kw.get("color")))

    def send_file_download(self, filename, content, **kw):
        self.files.append((filename, content))


def fire(handle, client):
    """Run the callbacks registered on a handle as viser does for a user's click or edit."""
    from viser._gui_handles import GuiEvent

    callbacks = list(handle._impl.update_cb)
    assert callbacks, "no callback registered"
    for cb in callbacks:
        cb(GuiEvent(client=client, client_id=0, target=handle))


@pytest.fixture
def panel():
    viser = pytest.importorskip("viser")
    from app.gui.experiments_tab import build_experiments_tab

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        tabs = server.gui.add_tab_group()
        server.gui.add_markdown("after the tab group")
        p = build_experiments_tab(server, tabs.add_tab("Experiments"),
                                  get_map_info=lambda: {"curve": "moore", "iteration": 3})
        yield p
        p.close()
    finally:
        server.stop()


def set_inputs(p, curves=("hilbert", "boustrophedon"), strategies=("paper",), k=3,
               blocked=(0.0, 0.2, 0.1), runs=2, seed=3):
    for name, box in p.curve_boxes.items():
        box.value = name in curves
    for name, box in p.strategy_boxes.items():
        box.value = name in strategies
    p.iteration.value = k
    p.blocked_start.value, p.blocked_stop.value, p.blocked_step.value = blocked
    p.runs.value = runs
    p.seed.value = seed


def test_panel_runs_plots_and_downloads(panel):
    p, client = panel, FakeClient()
    assert not p.uplot.visible and p.btn_download.disabled
    set_inputs(p)
    fire(p.btn_run, client)
    assert p.runner.join(WAIT)
    spec = SweepSpec(("hilbert", "boustrophedon"), ("paper",), (3,), (0.0, 0.1, 0.2),
                     (0.0,), runs=2, seed=3)
    assert p.spec() == spec
    assert stable(p.runner.rows()) == stable(run_sweep(spec, workers=1))
    assert client.notes[-1][0] == "Experiment" and client.notes[-1][2] == "green"
    assert client.notes[-1][1].startswith("12 runs in")
    assert p.errors == []
    # the plot: x = blocked fractions, one series per curve / strategy
    assert p.uplot.visible
    data = p.uplot.data
    assert len(data) == 3 and [len(a) for a in data] == [3, 3, 3]
    assert data[0].tolist() == [0.0, 0.1, 0.2]
    assert [s["label"] for s in p.uplot.series] == ["blocked fraction", "hilbert / paper",
                                                    "boustrophedon / paper"]
    xs, by_label = p.runner.series("revisits")
    assert np.array_equal(data[1], by_label["hilbert / paper"])
    assert not p.progress.visible and not p.btn_cancel.visible and not p.btn_run.disabled
    assert p.status_md.content.startswith("**done** · 12 / 12 runs")
    # another metric
    p.metric.value = "coverage"
    fire(p.metric, client)
    assert all(a.tolist() == [100.0] * 3 for a in p.uplot.data[1:])
    # the CSV
    assert not p.btn_download.disabled
    fire(p.btn_download, client)
    name, content = client.files[-1]
    assert name == "sweep.csv" and content == p.runner.csv_bytes()
    reader = csv.DictReader(io.StringIO(content.decode()))
    assert reader.fieldnames == COLUMNS and len(list(reader)) == 12
    # a new set of lines replaces the plot in place
    order = p.uplot.order
    set_inputs(p, curves=("hilbert",), strategies=("paper", "nearest"))
    fire(p.btn_run, client)
    assert p.runner.join(WAIT)
    assert [s["label"] for s in p.uplot.series][1:] == ["hilbert / paper", "hilbert / nearest"]
    assert p.uplot.order == order and len(p.uplot.data) == 3 and p.errors == []


def test_panel_bad_values_are_notified(panel):
    p, client = panel, FakeClient()

    def expect(prefix):
        fire(p.btn_run, client)
        title, body, color = client.notes[-1]
        assert (title, color) == ("Run experiment", "red") and body.startswith(prefix), body
        assert not p.runner.status().running

    set_inputs(p, curves=())
    expect("curves:")
    set_inputs(p, strategies=())
    expect("strategies:")
    set_inputs(p, blocked=(0.0, 0.4, 0.0))
    expect("blocked step:")
    set_inputs(p, blocked=(0.5, 0.1, 0.1))
    expect("blocked stop:")
    set_inputs(p, blocked=(0.9, 1.2, 0.1))
    expect("blocked: 1")
    set_inputs(p, runs=0)
    expect("runs per setting: 0")
    set_inputs(p, runs=601)
    expect("runs per setting: 601 is outside 1..600")
    set_inputs(p, seed=-1)
    expect("seed:")
    set_inputs(p, curves=tuple(p.curve_boxes), strategies=("paper", "nearest"), runs=50)
    expect("runs: ")  # too many runs
    assert "more than the 600" in client.notes[-1][1]
    assert "more than the 600 allowed" in p.estimate_md.content
    fire(p.btn_download, client)
    assert client.notes[-1][:2] == ("Download CSV", "download: there are no rows yet; press "
                                    "Run experiment")
    fire(p.btn_cancel, client)
    assert client.notes[-1][1] == "cancel: no experiment is running"
    assert client.files == [] and p.runner.status().done == 0


def test_panel_cancel_and_second_run(panel):
    p, client = panel, FakeClient()
    gate = threading.Event()
    release = p.runner.on_change

    def hold(st):  # the panel's own listener, then wait inside the first map
        release(st)
        if threading.current_thread().name == "sfc-experiment" and st.running:
            gate.wait(WAIT)

    p.runner.on_change = hold
    set_inputs(p, runs=5)
    fire(p.btn_run, client)
    try:
        assert p.runner.status().running and p.btn_cancel.visible and p.btn_run.disabled
        assert p.progress.visible
        fire(p.btn_run, client)
        assert client.notes[-1][1].startswith("run: an experiment is already running")
        fire(p.btn_cancel, client)
        assert client.notes[-1][1] == "cancelling after the current map"
    finally:
        gate.set()
    st = finish(p.runner)
    assert st.cancelled and 0 < st.done < st.total
    assert client.notes[-1][2] == "yellow" and client.notes[-1][1].startswith("cancelled:")
    assert p.status_md.content.startswith("**cancelled**")
    fire(p.btn_download, client)  # partial rows download too
    assert len(list(csv.DictReader(io.StringIO(client.files[-1][1].decode())))) == st.done


def test_panel_uses_the_viewers_map(panel):
    p, client = panel, FakeClient()
    assert p.btn_use_map.visible
    set_inputs(p, curves=("hilbert",), k=5)
    fire(p.btn_use_map, client)
    assert p.curve_boxes["moore"].value and p.curve_boxes["hilbert"].value
    assert p.iteration.value == 3 and client.notes == []
    p.get_map_info = lambda: {"curve": "hilbert", "iteration": 9}
    fire(p.btn_use_map, client)
    assert client.notes[-1][1].startswith("iteration: the viewer's iteration 9")


def test_panel_ignores_programmatic_updates(panel):
    """viser calls on_update with client=None when the server sets a value; no notice."""
    p = panel
    p.curve_boxes["hilbert"].value = False
    p.curve_boxes["boustrophedon"].value = False
    p.metric.value = "moves"
    assert p.errors == [] and not p.runner.status().running


def test_panel_sweeps_3d_curves_on_their_own_voxel_map(panel):
    # Issue 13: the tab's curve list has the 3D curves; they sweep on one voxel map per seed
    # (paired among themselves), the 2D ones on their own.
    p, client = panel, FakeClient()
    set_inputs(p, curves=("hilbert", "hilbert3d", "boustrophedon3d"), k=3,
               blocked=(0.0, 0.2, 0.1), runs=2)
    fire(p.btn_run, client)
    assert p.runner.join(WAIT) and p.errors == []
    rows = p.runner.rows()
    assert {r["curve"] for r in rows} == {"hilbert", "hilbert3d", "boustrophedon3d"}
    assert all(r["error"] == "" and r["coverage"] == 100.0 for r in rows)
    assert {r["cells"] for r in rows if r["curve"].endswith("3d")} == {512}
    spec = SweepSpec(("hilbert", "hilbert3d", "boustrophedon3d"), ("paper",), (3,),
                     (0.0, 0.1, 0.2), (0.0,), runs=2, seed=3)
    assert stable(rows) == stable(run_sweep(spec, workers=1))
    assert [s["label"] for s in p.uplot.series][1:] == [
        "hilbert / paper", "hilbert3d / paper", "boustrophedon3d / paper"]
    # a 3D map too big for the viewer's process is refused by name, before anything runs
    set_inputs(p, curves=("hilbert3d",), k=7)
    fire(p.btn_run, client)
    title, body, color = client.notes[-1]
    assert color == "red" and body.startswith(
        "iteration: 7 gives hilbert3d 2,097,152 voxels a map; this tab sweeps 3D curves up "
        "to iteration 6")
    assert len(p.runner.rows()) == len(rows)
    # the viewer's 3D curve is ticked by "Use the viewer's curve and iteration"
    p.get_map_info = lambda: {"curve": "gilbert3d", "iteration": 4}
    fire(p.btn_use_map, client)
    assert p.curve_boxes["gilbert3d"].value and p.iteration.value == 4
