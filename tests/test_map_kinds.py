"""Issue 26, "no dead ends": the table of features x kinds of map in
docs/guide/map-kinds.md, held to what the program does.  Every cell is ✓, and its probe
must do the feature and show its result; or a refusal, and its probe must print exactly that
line (the CLI's stderr after "sfc-viewer: error: ", the viewer's notice); or – where the
feature does not read the map shown.  A row or cell without a probe, or a probe without a
cell, fails too."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, run_cli

PAGE = ROOT / "docs" / "guide" / "map-kinds.md"
KINDS = ("2D", "mosaic", "changing map", "voxels")
# The shipped scenario each column is tried on.
SCENARIO = {"2D": "example1", "mosaic": "nonuniform_mosaic", "changing map": "door",
            "voxels": "warehouse_3d"}


def table() -> dict[tuple[str, str], str]:
    """{(feature, kind): cell} of the page's table (the first whose header is KINDS)."""
    rows = [line for line in PAGE.read_text().splitlines() if line.startswith("|")]
    head = [c.strip() for c in rows[0].strip("|").split("|")]
    assert head[1:] == list(KINDS), head
    out = {}
    for line in rows[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        for kind, cell in zip(KINDS, cells[1:]):
            out[(cells[0], kind)] = cell
    return out


def path_of(kind: str) -> str:
    return str(ROOT / "static_scenarios" / f"{SCENARIO[kind]}.json")


class Refused(Exception):
    """A probe's refusal: the one line the user saw."""


def cli(*args: str) -> str:
    """Run the CLI; its stdout, or Refused with its one line of refusal."""
    r = run_cli(*args)
    if r.returncode == 0:
        return r.stdout
    err = r.stderr
    assert r.returncode == 2 and "Traceback" not in err and r.stdout == "", r
    assert err.startswith("sfc-viewer: error: ") and err.count("\n") == 1, err
    raise Refused(err[len("sfc-viewer: error: "):-1])


def viewer(action: Callable[[], object]) -> object:
    from app.session import UserError

    try:
        return action()
    except UserError as e:
        raise Refused(str(e)) from None


# -- the CLI rows ------------------------------------------------------------------------------
def figure(kind: str, tmp: Path) -> None:
    svg, png = tmp / "f.svg", tmp / "f.png"
    for out in (svg, png):
        try:
            cli("figure", path_of(kind), "-o", str(out))
        except Refused:
            assert not out.exists()
            raise
    root = ET.parse(svg).getroot()
    assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def smooth(kind: str, tmp: Path) -> None:
    doc = json.loads(cli("smooth", path_of(kind), "--json"))
    assert len(doc["samples"]) > 100 and doc["certificate"]["violations"] == []
    assert doc["certificate"]["coverage_loss"] == 0


def refine(kind: str, tmp: Path) -> None:
    rows = json.loads(cli("refine", path_of(kind), "--json"))
    assert rows and rows[-1]["sealed_area"] == 0 and rows[-1]["coverage"] == 100.0


DYNAMIC = {"2D": {"cells": [[4, 4]], "appear": 0, "vanish": 30},
           "mosaic": {"cells": [[4, 4]], "appear": 0, "vanish": 30},
           "changing map": None,  # door.json's own
           "voxels": {"indices": [40], "appear": 0, "vanish": 30}}


def dynamic(kind: str, tmp: Path) -> None:
    path = path_of(kind)
    if DYNAMIC[kind] is not None:
        doc = json.loads(Path(path).read_text())
        doc["dynamic"] = [DYNAMIC[kind]]
        path = str(tmp / "s.json")
        Path(path).write_text(json.dumps(doc))
    run = json.loads(cli("run", path, "--json"))
    # The clocked planner ran (its per-step positions), and covered every free cell.
    assert "positions" in run and run["metrics"]["coverage"] == 100.0


# -- the viewer rows (the session behind the panel: its notices are these messages) ----------
def several_agents(kind: str, ctl) -> None:
    ctl.load_static(SCENARIO[kind])
    viewer(lambda: ctl.set_agents(2))
    ctl.run_to_end()
    assert ctl.run.k == 2 and ctl.snapshot().mode == "finished"


def compare(choice: dict, check: Callable) -> Callable:
    def probe(kind: str, ctl) -> None:
        ctl.load_static(SCENARIO[kind])
        viewer(lambda: ctl.set_compare(**{k: v.get(kind, v[None]) if isinstance(v, dict)
                                           else v for k, v in choice.items()}))
        ctl.run_to_end()
        b = ctl.comparison.run_b
        assert b is not None and b.finished, kind
        check(kind, ctl, b)
    return probe


# B's other curve: one of the map's dimension (voxels: a 3D curve)
OTHER_CURVE = {None: "moore", "voxels": "gilbert3d"}


def b_on_other_curve(kind, ctl, b) -> None:
    a = ctl.voxels.layout or ctl.maps.layout
    assert b.layout.curve == OTHER_CURVE.get(kind, OTHER_CURVE[None]) != a.curve


def b_nearest(kind, ctl, b) -> None:
    assert b.strategy == "nearest" != ctl.run.strategy


def b_three(kind, ctl, b) -> None:
    assert b.k == 3 and getattr(ctl.run, "k", 1) == 1
    assert b.dynamic == (kind == "changing map")  # the schedule runs in B as well


CELL = {"2D": (3, 3, None), "mosaic": (5, 5, None), "changing map": (9, 9, None),
        "voxels": (1, 1, 3)}


def undo_autosaved(kind: str, tmp: Path) -> None:
    from app.session import Controller

    path = tmp / "autosave.json"
    c = Controller(autosave_path=path)
    try:
        c.load_static(SCENARIO[kind])
        before = c.snapshot().blocked.copy()
        x, y, z = CELL[kind]
        c.toggle_cell(x, y) if z is None else c.toggle_cell(x, y, z)
        assert not np.array_equal(c.snapshot().blocked, before)
    finally:
        c.close()  # writes the autosave
    again = Controller(autosave_path=path)
    try:
        assert not np.array_equal(again.snapshot().blocked, before)  # the edit restored
        assert "toggle" in viewer(again.undo)  # type: ignore[operator]
        assert np.array_equal(again.snapshot().blocked, before)
        again.redo()
        assert not np.array_equal(again.snapshot().blocked, before)
    finally:
        again.close()


def experiments(kind: str, app) -> None:
    from app.session.experiments import ExperimentError

    panel = app.panel.experiments
    three = kind == "voxels"
    curve = "hilbert3d" if three else "hilbert"
    for name, box in panel.curve_boxes.items():
        box.value = name == curve
    if three:  # the largest order the tab sweeps on voxels, a few seconds in the CLI
        panel.iteration.value = 6
        assert panel.spec().iterations == (6,)
    panel.iteration.value = 7
    try:
        spec = panel.spec()
    except ExperimentError as e:
        raise Refused(str(e)) from None
    assert spec.iterations == (7,) and spec.curves == (curve,)


PROBES: dict[str, tuple[str, Callable]] = {
    "`figure`": ("tmp", figure),
    "`smooth`": ("tmp", smooth),
    "`refine`": ("tmp", refine),
    "changing obstacles (`dynamic`)": ("tmp", dynamic),
    "viewer: several agents": ("ctl", several_agents),
    "viewer: Compare, B on another curve": (
        "ctl", compare({"curve": OTHER_CURVE}, b_on_other_curve)),
    "viewer: Compare, B with another strategy": (
        "ctl", compare({"strategy": "nearest"}, b_nearest)),
    "viewer: Compare, B with other agents": ("ctl", compare({"agents": 3}, b_three)),
    "viewer: Undo history kept by the autosave": ("tmp", undo_autosaved),
    "viewer: Experiments tab": ("app", experiments),
}
NOT_READ = {"viewer: Experiments tab"}  # sweeps maps of its own: "–" where it cannot differ


def test_every_row_has_a_probe_and_every_probe_a_row() -> None:
    assert {f for f, _ in table()} == set(PROBES)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("feature", list(PROBES))
def test_each_cell_is_what_the_program_does(feature, kind, request, tmp_path) -> None:
    cell = table()[(feature, kind)]
    fixture, probe = PROBES[feature]
    arg = tmp_path if fixture == "tmp" else request.getfixturevalue(fixture)
    if cell == "–":
        assert feature in NOT_READ, f"{feature} on {kind}: – is only for {NOT_READ}"
        return
    if cell == "✓":
        probe(kind, arg)  # raises Refused (or fails its checks) if it does not work
        return
    m = re.fullmatch(r"`([^`]+)`", cell)
    assert m, f"{feature} on {kind}: a cell is ✓, – or one `line of refusal`, not {cell!r}"
    with pytest.raises(Refused) as refused:
        probe(kind, arg)
    assert str(refused.value) == m[1]
    assert ";" in m[1], "a refusal says why, and what to do instead after a semicolon"
