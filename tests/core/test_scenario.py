"""Scenario files: every static scenario loads, every bad one gets ONE message naming the
field, and saving is atomic and round-trips."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from helpers import STATIC

from sfc_core.curves import curve_cells
from sfc_core.grid import lattice_graph
from sfc_core.map import Circle, Polygon, Rect
from sfc_core.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
    save_scenario,
    scenario_from_movingai,
    with_overrides,
)

ALL_STATIC = sorted(STATIC.glob("*.json"))


def parse(obj: object, base_dir: Path | None = None) -> Scenario:
    return parse_scenario(json.dumps(obj).encode(), base_dir)


def error_of(obj: object, base_dir: Path | None = None) -> str:
    with pytest.raises(ScenarioError) as info:
        parse(obj, base_dir) if not isinstance(obj, bytes) else parse_scenario(obj, base_dir)
    assert isinstance(info.value, ValueError) and info.value.__cause__ is None
    return str(info.value)


# --------------------------------------------------------------------------- static scenarios


def test_static_scenarios_are_all_there() -> None:
    names = {p.stem for p in ALL_STATIC}
    assert names == {
        "example1", "sparse_100", "sparse_200", "sparse_300", "investigation_3",
        "investigation_5", "nonuniform_4", "nonuniform_2", "nonuniform_1", "annulus",
        "tight_space", "movingai_demo", "movingai_arena", "nonuniform_mosaic", "door",
        "crossing_movers",
        "warehouse_3d", "two_floors_3d", "warehouse_forklifts_3d",
    }


@pytest.mark.parametrize("path", ALL_STATIC, ids=lambda p: p.stem)
def test_every_static_scenario_loads(path: Path) -> None:
    s = load_scenario(path)
    raw = json.loads(path.read_text())
    assert raw["name"] and len(raw["description"]) > 40  # says where it comes from
    assert s.name == raw["name"]
    if path.stem == "movingai_arena":  # a real 49 x 49 benchmark map on the 64 x 64 lattice
        assert len(s.warnings) == 1 and "padded as blocked" in s.warnings[0]
    else:
        assert s.warnings == ()
    mask = s.blocked_mask()
    assert mask.shape == (len(s.cells()),) and mask.any() and not mask[s.start]
    assert parse_scenario(s.to_json(), STATIC).spec == s.spec  # the written form round-trips


@pytest.mark.parametrize(
    "stem, iteration, indices",
    [("example1", 3, [22, 23, 24, 25, 49, 50, 55, 56, 59, 60, 61, 62, 63]),
     ("investigation_3", 3, [32, 33, 46, 47, 48, 51, 52, 53]),
     ("investigation_5", 5, [130, 134, 135, 184, 185, *range(188, 196), 204, 205, 209, 210,
                             212, 215, 216]),
     ("nonuniform_4", 4, [*range(40, 44), *range(52, 56), *range(92, 96), *range(164, 178),
                          209, 210, 221, 222, 240, 241, 242, *range(252, 256)]),
     ("nonuniform_2", 2, [12, 15]),
     ("nonuniform_1", 1, [1])],
)
def test_index_scenarios_block_exactly_their_indices(stem: str, iteration: int,
                                                     indices: list[int]) -> None:
    s = load_scenario(STATIC / f"{stem}.json")
    assert (s.curve, s.iteration, s.start) == ("hilbert", iteration, 0)
    assert np.flatnonzero(s.blocked_mask()).tolist() == indices


@pytest.mark.parametrize("count", [100, 200, 300])
def test_sparse_scenarios_block_exactly_count(count: int) -> None:
    s = load_scenario(STATIC / f"sparse_{count}.json")
    assert s.iteration == 5 and s.blocked_mask().sum() == count
    assert (s.blocked_mask() == load_scenario(STATIC / f"sparse_{count}.json").blocked_mask()).all()


def test_annulus_pocket_is_unreachable() -> None:
    s = load_scenario(STATIC / "annulus.json")
    mask = s.blocked_mask()
    reach = lattice_graph(s.cells()).reachable(s.start, mask)
    cells = s.cells()
    pocket = (cells[:, 0] >= 5) & (cells[:, 0] <= 10) & (cells[:, 1] >= 5) & (cells[:, 1] <= 10)
    assert s.iteration == 4 and not mask[pocket].any()
    assert not reach[pocket].any()
    assert (~mask & ~reach).sum() == pocket.sum() == 36


def test_movingai_demo_uses_its_map() -> None:
    s = load_scenario(STATIC / "movingai_demo.json")
    assert s.obstacles.map == "maps/demo.map" and s.iteration == 4
    cells = s.cells()
    blocked = {tuple(c) for c in cells[s.blocked_mask()]}
    assert (1, 14) in blocked  # file row 2, column 2 is '@'; row 2 from the top is y = 14
    assert (0, 0) not in blocked and (0, 15) not in blocked


# --------------------------------------------------------------------------- the contract


def test_defaults() -> None:
    s = parse({})
    assert (s.curve, s.iteration, s.start) == ("hilbert", 3, 0)
    assert (s.name, s.description) == ("untitled", "")
    assert s.blocked_mask().shape == (64,) and not s.blocked_mask().any()
    assert s.cells().shape == (64, 2)


def test_shapes_are_a_tagged_union() -> None:
    s = parse({"obstacles": {"shapes": [
        {"type": "rect", "rect": [0, 0, 0.5, 0.5]},
        {"type": "circle", "center": [0.8, 0.8], "radius": 0.1},
        {"type": "polygon", "points": [[0.6, 0.1], [0.9, 0.1], [0.9, 0.4]]},
    ]}, "start": 21})
    assert [type(x) for x in s.obstacles.shapes] == [Rect, Circle, Polygon]
    assert s.blocked_mask()[0]


def test_blocked_mask_is_a_copy() -> None:
    s = parse({"obstacles": {"indices": [3]}})
    m = s.blocked_mask()
    m[:] = True
    assert s.blocked_mask().sum() == 1


def test_other_curves() -> None:
    s = parse({"curve": "peano", "iteration": 2, "obstacles": {"cells": [[8, 8]]}})
    assert s.blocked_mask().sum() == 1 and len(s.cells()) == 81


def test_overrides_rebuild_shapes_for_the_new_grid() -> None:
    s = load_scenario(STATIC / "tight_space.json")
    finer = with_overrides(s, iteration=4)
    assert (finer.iteration, finer.curve, finer.start) == (4, "hilbert", 0)
    # the wall's column of 8 cells and the bar's 7 cells minus the 1-cell gap
    assert len(finer.blocked_mask()) == 256 and finer.blocked_mask().sum() == 8 + 6
    assert with_overrides(s) is s
    assert with_overrides(s, curve="peano").cells().shape == (729, 2)
    with pytest.raises(ScenarioError, match=r"^iteration: 11 is outside 1\.\.10"):
        with_overrides(s, iteration=11)
    with pytest.raises(ScenarioError, match=r"^obstacles\.indices\[0\]: 22 is outside 0\.\.15"):
        with_overrides(load_scenario(STATIC / "example1.json"), iteration=2)
    with pytest.raises(ScenarioError, match=r"^start: waypoint 22 is blocked"):
        with_overrides(load_scenario(STATIC / "example1.json"), start=22)


# --------------------------------------------------------------------------- error messages


@pytest.mark.parametrize(
    "obj, expected",
    [
        ({"foo": 1}, "scenario: unknown field 'foo'"),
        ({"obstacles": {"foo": 1}}, "obstacles: unknown field 'foo'"),
        ({"obstacles": {"random": {"count": 1, "sead": 2}}},
         "obstacles.random: unknown field 'sead'"),
        ({"iteration": "3"}, "iteration: expected int, got str"),
        ({"start": True}, "start: expected int, got bool"),
        ({"obstacles": {"indices": [1, "2"]}}, "obstacles.indices[1]: expected int, got str"),
        ({"obstacles": {"cells": [[1, 2, 3]]}},
         "obstacles.cells[0]: (1, 2, 3) has 3 coordinates; curve 'hilbert' is 2D, so a cell "
         "is (x, y)"),
        ({"obstacles": {"shapes": [{"type": "hexagon"}]}},
         "obstacles.shapes[0].type: invalid value 'hexagon';"
         " expected 'rect', 'circle' or 'polygon' (2D), or 'box', 'sphere' or 'cylinder' (3D)"),
        ({"obstacles": {"shapes": [{"rect": [0, 0, 1, 1]}]}},
         "obstacles.shapes[0]: missing field 'type'"),
        ({"obstacles": {"shapes": [{"type": "circle", "center": [0, 0]}]}},
         "obstacles.shapes[0]: missing field 'radius'"),
        ({"curve": "spiral"}, "curve: 'spiral' is not one of"),
        ({"iteration": 0}, "iteration: 0 is outside 1..10 for curve 'hilbert'"),
        ({"curve": "peano", "iteration": 7}, "iteration: 7 is outside 1..6 for curve 'peano'"),
        ({"start": 64}, "start: 64 is outside 0..63"),
        ({"start": -1}, "start: -1 is outside 0..63"),
        ({"obstacles": {"indices": [1, 2, 3, 70]}}, "obstacles.indices[3]: 70 is outside 0..63"),
        ({"obstacles": {"indices": [-4]}}, "obstacles.indices[0]: -4 is outside 0..63"),
        ({"obstacles": {"cells": [[0, 1], [8, 0]]}},
         "obstacles.cells[1]: (8, 0) is outside the 8 x 8 grid"),
        ({"start": 5, "obstacles": {"indices": [5]}}, "start: waypoint 5 is blocked"),
        ({"obstacles": {"shapes": [{"type": "rect", "rect": [0, 0, 0.2, 0.2]}]}},
         "start: waypoint 0 is blocked"),
        ({"obstacles": {"shapes": [{"type": "circle", "center": [0.5, 0.5], "radius": -1}]}},
         "obstacles.shapes[0].radius: -1 must be > 0"),
        ({"obstacles": {"shapes": [{"type": "rect", "rect": [0.5, 0.5, 0.4, 0.9]}]}},
         "obstacles.shapes[0].rect: [0.5, 0.5, 0.4, 0.9] needs x0 < x1 and y0 < y1"),
        ({"obstacles": {"shapes": [{"type": "polygon", "points": [[0, 0], [1, 1]]}]}},
         "obstacles.shapes[0].points: a polygon needs at least 3 points, got 2"),
        ({"obstacles": {"random": {"fraction": 1.2}}},
         "obstacles.random.fraction: 1.2 must be in [0, 1]"),
        ({"obstacles": {"random": {"fraction": -0.5}}},
         "obstacles.random.fraction: -0.5 must be in [0, 1]"),
        ({"obstacles": {"random": {"seed": 3}}},
         "obstacles.random: give exactly one of count or fraction"),
        ({"obstacles": {"random": {"count": 99}}}, "obstacles.random.count: 99 must be in 0..63"),
        ([1, 2], "scenario: expected object, got array"),
    ],
)
def test_validation_errors_name_the_field(obj: object, expected: str) -> None:
    assert error_of(obj).startswith(expected)


def test_error_field_property() -> None:
    with pytest.raises(ScenarioError) as info:
        parse({"obstacles": {"indices": [99]}})
    assert info.value.field == "obstacles.indices[0]"


@pytest.mark.parametrize(
    "data, expected",
    [(b'{"iteration": 3,,}', "scenario: not valid JSON (JSON is malformed"),
     (b"", "scenario: not valid JSON"),
     (b"\xff\xfe{}", "scenario: not UTF-8 text (bad byte at offset 0)"),
     ('{"name": "caf\u00e9"}'.encode("latin-1"),
      "scenario: not UTF-8 text (bad byte at offset 13)")],
)
def test_undecodable_files(data: bytes, expected: str) -> None:
    assert error_of(data).startswith(expected)


def test_a_utf8_bom_is_accepted() -> None:
    assert parse_scenario(b'\xef\xbb\xbf{"name": "bom"}').name == "bom"


def test_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"^scenario: '.*nope\.json' does not exist"):
        load_scenario(tmp_path / "nope.json")
    with pytest.raises(ScenarioError, match=r"^scenario: .* is a directory, not a regular file"):
        load_scenario(tmp_path)  # a directory


def test_missing_map_file(tmp_path: Path) -> None:
    msg = error_of({"obstacles": {"map": "maps/none.map"}}, tmp_path)
    assert msg.startswith("obstacles.map: ") and "none.map' does not exist" in msg


@pytest.mark.parametrize(
    "content, expected",
    [(b"type octile\nheight 1\nwidth 2\nmap\n.x\n",
      "obstacles.map: bad.map: row 1, column 2 (line 5): invalid character;"),
     (b"type octile\nheight 3\nwidth 2\nmap\n..\n",
      "obstacles.map: bad.map: map: 1 rows but the header says height 3"),
     (b"hello",
      "obstacles.map: bad.map: line 1: expected a 'type', 'height', 'width' or 'map' line"),
     (b"type octile\nheight 1\nwidth 1\nmap\n\xff\n", "obstacles.map: bad.map is not UTF-8 text")],
)
def test_bad_map_contents(tmp_path: Path, content: bytes, expected: str) -> None:
    (tmp_path / "bad.map").write_bytes(content)
    assert error_of({"obstacles": {"map": "bad.map"}}, tmp_path).startswith(expected)


def test_map_is_relative_to_the_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "m.map").write_text("type octile\nheight 2\nwidth 2\nmap\n@.\n..\n")
    (tmp_path / "s.json").write_text(json.dumps(
        {"iteration": 1, "obstacles": {"map": "sub/m.map"}}))
    s = load_scenario(tmp_path / "s.json")
    assert np.flatnonzero(s.blocked_mask()).tolist() == [1]  # (0, 1), the top-left cell
    assert s.warnings == ()


def test_map_smaller_than_grid_warns(tmp_path: Path) -> None:
    (tmp_path / "m.map").write_text("type octile\nheight 2\nwidth 3\nmap\n...\n...\n")
    s = parse({"iteration": 2, "obstacles": {"map": "m.map"}}, tmp_path)
    assert len(s.warnings) == 1
    assert s.warnings[0].startswith("obstacles.map: map is 3 wide x 2 tall")
    assert s.blocked_mask().sum() == 16 - 6


# --------------------------------------------------------------------------- MovingAI scenario


def test_scenario_from_movingai_picks_the_smallest_fitting_iteration() -> None:
    rows = ["." * 10] * 12
    rows[0] = "@" * 10
    text = "type octile\nheight 12\nwidth 10\nmap\n" + "\n".join(rows) + "\n"
    s = scenario_from_movingai(text, "room")
    assert (s.name, s.curve, s.iteration, s.start) == ("room", "hilbert", 4, 0)
    assert len(s.warnings) == 1 and "10 wide x 12 tall" in s.warnings[0]
    assert "6 column(s) on the right padded" in s.warnings[0]
    cells = s.cells()
    blocked = {tuple(c) for c in cells[s.blocked_mask()]}
    assert (0, 11) in blocked and (0, 10) not in blocked and (10, 0) in blocked
    again = parse_scenario(s.to_json())
    assert (again.blocked_mask() == s.blocked_mask()).all()


def test_scenario_from_movingai_moves_a_blocked_start() -> None:
    text = "type octile\nheight 2\nwidth 2\nmap\n..\n@.\n"
    s = scenario_from_movingai(text, "x")
    assert s.iteration == 1 and s.start == 1 and not s.blocked_mask()[1]
    assert any(w.startswith("map: start: waypoint 0 is blocked") for w in s.warnings)


def test_scenario_from_movingai_errors() -> None:
    with pytest.raises(ScenarioError, match=r"^map: row 1, column 1"):
        scenario_from_movingai("type octile\nheight 1\nwidth 1\nmap\n?\n", "x")
    with pytest.raises(ScenarioError, match=r"^map: every cell is blocked"):
        scenario_from_movingai("type octile\nheight 1\nwidth 1\nmap\n@\n", "x")
    with pytest.raises(ScenarioError, match=r"^curve: 'nope'"):
        scenario_from_movingai("type octile\nheight 1\nwidth 1\nmap\n.\n", "x", curve="nope")


def test_scenario_from_movingai_on_peano() -> None:
    s = scenario_from_movingai("type octile\nheight 4\nwidth 4\nmap\n" + "....\n" * 4, "p", "peano")
    assert s.iteration == 2 and len(s.cells()) == 81


# --------------------------------------------------------------------------- round trip, save


def test_to_dict_round_trips() -> None:
    src = {"name": "n", "description": "d", "curve": "moore", "iteration": 4, "start": 0,
           "obstacles": {"indices": [3], "cells": [[5, 6]],
                         "shapes": [{"type": "circle", "center": [0.5, 0.5], "radius": 0.1}],
                         "random": {"fraction": 0.1, "seed": 7, "clustering": 0.5}}}
    s = parse(src)
    assert s.to_dict() == src
    assert json.loads(s.to_json()) == src
    again = parse_scenario(s.to_json())
    assert again.spec == s.spec and (again.blocked_mask() == s.blocked_mask()).all()


def test_to_dict_omits_unused_sources() -> None:
    assert parse({"obstacles": {"indices": [1]}}).to_dict()["obstacles"] == {"indices": [1]}


def test_save_round_trip_is_atomic(tmp_path: Path) -> None:
    s = load_scenario(STATIC / "example1.json")
    target = tmp_path / "copy.json"
    assert save_scenario(s, target) == target
    back = load_scenario(target)
    assert back.spec == s.spec and (back.blocked_mask() == s.blocked_mask()).all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy.json"]  # no temp file left
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_save_keeps_the_old_file_when_the_write_fails(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "s.json"
    save_scenario({"name": "old"}, target)
    os.chmod(target, 0o600)
    before = target.read_bytes()

    def boom(src: str, dst: str) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(ScenarioError, match=r"^scenario: cannot write .*No space left"):
        save_scenario({"name": "new"}, target)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]
    save_scenario({"name": "new"}, target)
    assert load_scenario(target).name == "new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o600  # overwriting keeps the mode


def test_save_validates_a_dict_first(tmp_path: Path) -> None:
    target = tmp_path / "bad.json"
    with pytest.raises(ScenarioError, match=r"^obstacles\.indices\[0\]: 64 is outside 0\.\.63"):
        save_scenario({"obstacles": {"indices": [64]}}, target)
    with pytest.raises(ScenarioError, match=r"^scenario: cannot be written as JSON"):
        save_scenario({"name": object()}, target)
    assert not target.exists()


def test_save_elsewhere_rewrites_the_map_path(tmp_path: Path) -> None:
    s = load_scenario(STATIC / "movingai_demo.json")
    target = tmp_path / "deep" / "demo.json"
    target.parent.mkdir()
    save_scenario(s, target)
    saved = json.loads(target.read_text())
    moved = (target.parent / saved["obstacles"]["map"]).resolve()
    assert moved == (STATIC / "maps" / "demo.map").resolve()
    assert (load_scenario(target).blocked_mask() == s.blocked_mask()).all()


def test_cells_match_the_curve() -> None:
    s = load_scenario(STATIC / "example1.json")
    assert (s.cells() == curve_cells("hilbert", 3)).all()


@pytest.mark.parametrize("count", [100, 200, 300])
def test_sparse_scenarios_leave_the_start_in_the_open(count):
    """The paper's sparse maps show the agent sweeping nearly the whole region, so the seeded
    stand-ins must not wall the start in."""
    s = load_scenario(STATIC / f"sparse_{count}.json")
    blocked = s.blocked_mask()
    assert blocked.sum() == count
    reachable = lattice_graph(s.cells()).reachable(s.start, blocked).sum()
    assert reachable >= 0.97 * (1024 - count)


# --------------------------------------------------------------------------- several agents


def test_agents_starts_and_split_are_read_and_round_trip() -> None:
    src = {"name": "k", "description": "", "curve": "hilbert", "iteration": 3, "start": 0,
           "obstacles": {"indices": [5]}, "agents": 4, "starts": [[1, 1], 6], "split": "equal"}
    s = parse(src)
    assert (s.agents, s.split) == (4, "equal")
    assert s.starts == [2, 6]  # cell (1, 1) is waypoint 2 on hilbert iteration 3
    assert s.to_dict() == src and json.loads(s.to_json()) == src
    assert parse_scenario(s.to_json()).spec == s.spec


def test_one_agent_by_default_and_no_new_keys_written() -> None:
    s = parse({"iteration": 2})
    assert (s.agents, s.starts, s.split) == (1, [], "balanced")
    assert not {"agents", "starts", "split"} & set(s.to_dict())
    explicit = parse({"iteration": 2, "agents": 1})  # written as given, not dropped
    assert explicit.to_dict()["agents"] == 1 and explicit.agents == 1


@pytest.mark.parametrize("extra, message", [
    ({"agents": 0}, "agents: 0 must be within 1..64"),
    ({"agents": 65}, "agents: 65 must be within 1..64"),
    ({"agents": "4"}, "agents: expected int | null, got str"),
    ({"agents": 2, "starts": [1, 2, 3]},
     "starts: 3 starts for 2 agents; give one per agent at most, or raise 'agents'"),
    ({"starts": [1, 2]},
     "starts: 2 starts for 1 agent; give one per agent at most, or raise 'agents'"),
    ({"agents": 3, "starts": [0, 1, [8, 0]]}, "starts[2]: cell [8, 0] is outside the 8 x 8 grid"),
    ({"agents": 3, "starts": [0, 1, -1]}, "starts[2]: -1 is outside 0..63"),
    ({"agents": 3, "starts": [0, 1, 5]}, "starts[2]: waypoint 5 is blocked"),
    ({"agents": 3, "starts": [0, 1, [1, 1]]}, "starts[2]: cell [1, 1] (waypoint 2) is blocked"),
    ({"agents": 3, "starts": [0, 1, [0, 0]]},
     "starts[2]: cell [0, 0] (waypoint 0) is agent 0's start too; two agents cannot share a "
     "start"),
    ({"agents": 3, "starts": [0, "a"]}, "starts[1]: expected int | array, got str"),
    ({"agents": 2, "split": "fair"}, "split: 'fair' must be one of balanced, equal"),
])
def test_bad_agents_values_name_the_field(extra: dict, message: str) -> None:
    assert error_of({"iteration": 3, "obstacles": {"indices": [2, 5]}, **extra}) == message


def test_more_agents_than_free_cells_is_refused() -> None:
    blocked = list(range(3, 16))
    assert error_of({"iteration": 2, "agents": 4, "obstacles": {"indices": blocked}}) == (
        "agents: 4 agents but only 3 free cells")
    assert parse({"iteration": 2, "agents": 3, "obstacles": {"indices": blocked}}).agents == 3


def test_a_mosaic_runs_one_agent() -> None:
    quads = [(0, 0, .5, .5), (0, .5, .5, 1), (.5, .5, 1, 1), (.5, 0, 1, .5)]
    regions = [{"rect": list(q), "iteration": 2} for q in quads]
    message = error_of({"regions": regions, "agents": 2})
    assert message.startswith("agents: several agents run on one curve only")
    assert "mosaic of 4 regions" in message
    assert error_of({"regions": regions, "starts": [1]}).startswith(
        "starts: several agents run on one curve only")


def test_overrides_revalidate_agents() -> None:
    s = parse({"iteration": 3, "agents": 2, "starts": [0, 63]})
    assert with_overrides(s, agents=4, split="equal").agents == 4
    with pytest.raises(ScenarioError, match=r"^starts\[1\]: 63 is outside 0..15$"):
        with_overrides(s, iteration=2)
    with pytest.raises(ScenarioError, match=r"^starts: 2 starts for 1 agent"):
        with_overrides(s, agents=1)


# --------------------------------------------------------------------------- a changing map


def test_dynamic_fields_are_read_and_round_trip() -> None:
    src = {"name": "d", "description": "", "curve": "hilbert", "iteration": 3, "start": 0,
           "obstacles": {"indices": [5]},
           "dynamic": [{"cells": [[1, 1]], "appear": 0, "vanish": None},
                       {"indices": [9, 10], "vanish": 40},
                       {"mover": [[0, 1], [1, 1]], "loop": True},
                       {"random_movers": 2, "seed": 3, "from": 1}],
           "patience": 0, "retry": 7, "retries": 1}
    s = parse(src)
    assert s.to_dict() == src and json.loads(s.to_json()) == src  # a null vanish is kept
    assert parse_scenario(s.to_json()).spec == s.spec
    assert (s.patience, s.retry, s.retries) == (0, 7, 1)
    sched = s.schedule(horizon=5)
    assert sched.movers == 3 and sched.walk_start.tolist() == [0, 1, 1]
    assert sched is s.schedule(horizon=5)  # compiled once
    assert sched.spans_at(0)[[2, 9, 10]].all() and not sched.spans_at(40)[[9, 10]].any()


def test_a_static_scenario_has_no_new_keys_and_the_defaults() -> None:
    s = parse({"iteration": 3})
    assert not {"dynamic", "patience", "retry", "retries"} & set(s.to_dict())
    assert (s.dynamic, s.patience, s.retry, s.retries) == ([], 3, 32, 3)  # retry: 4 x side
    assert s.schedule().movers == 0 and not s.schedule().spans_at(0).any()
    assert with_overrides(s, iteration=4).retry == 64


def test_a_long_dynamic_indices_list_is_read_like_the_obstacles_one() -> None:
    many = list(range(1, 4096)) * 4  # long enough to be lifted into an array unparsed
    s = parse({"iteration": 6, "dynamic": [{"indices": many, "appear": 2}]})
    sched = s.schedule()
    assert sched.spans_at(2)[1:4096].all() and not sched.spans_at(1).any()
    assert parse_scenario(s.to_json()).to_dict() == s.to_dict()
