"""Scenarios on a 3D curve: the curve says 3D, and every obstacle source speaks voxels
([x, y, z] cells, the unit cube's shapes, clutter over faces, MovingAI maps as floors); a
field of the other dimension is refused by name."""

from __future__ import annotations

import json
from pathlib import Path

import igraph as ig
import numpy as np
import pytest

from sfc_core.curves import curve_cells
from sfc_core.grid import lattice_graph
from sfc_core.map import parse_movingai, place_map, random_mask
from sfc_core.run import run_scenario
from sfc_core.scenario import (
    ScenarioError,
    parse_scenario,
    save_scenario,
    scenario_from_movingai,
    with_overrides,
)

ROOT = Path(__file__).resolve().parents[2]
MAPS = ROOT / "static_scenarios" / "maps"
DEMO = MAPS / "demo.map"
CURVES_3D = ["hilbert3d", "gilbert3d", "boustrophedon3d"]


def scenario(obstacles: dict | None = None, **kw):
    doc = {"curve": "hilbert3d", "iteration": 2, "obstacles": obstacles or {}, **kw}
    return parse_scenario(json.dumps(doc), MAPS)


def error(obstacles: dict | None = None, **kw) -> str:
    with pytest.raises(ScenarioError) as e:
        scenario(obstacles, **kw)
    return str(e.value)


def blocked_cells(s) -> set[tuple[int, ...]]:
    return {tuple(map(int, c)) for c in s.cells()[s.blocked_mask()]}


def test_cells_are_x_y_z() -> None:
    s = scenario({"cells": [[1, 2, 3], [0, 3, 1]]})
    assert blocked_cells(s) == {(1, 2, 3), (0, 3, 1)}
    assert s.cells().shape == (64, 3)


def test_a_cell_of_the_wrong_dimension_is_named() -> None:
    assert error({"cells": [[0, 0, 1]] * 4 + [[3, 9]]}) == (
        "obstacles.cells[4]: (3, 9) has 2 coordinates; curve 'hilbert3d' is 3D, so a cell "
        "is (x, y, z)")
    with pytest.raises(ScenarioError, match=r"^obstacles.cells\[1\]: \(1, 2, 3\) has 3 "
                       r"coordinates; curve 'hilbert' is 2D"):
        parse_scenario(json.dumps({"curve": "hilbert", "obstacles": {"cells": [[0, 1],
                                                                               [1, 2, 3]]}}))


def test_a_cell_outside_the_cube_is_named() -> None:
    assert error({"cells": [[4, 0, 0]]}) == (
        "obstacles.cells[0]: (4, 0, 0) is outside the 4 x 4 x 4 grid (x 0..3, y 0..3, z 0..3)")
    assert error({"cells": [[0, 0, -1]]}).startswith("obstacles.cells[0]: (0, 0, -1) is outside")


@pytest.mark.parametrize("curve", CURVES_3D)
def test_shapes_block_the_voxels_whose_centre_is_inside(curve: str) -> None:
    """Through the curve's own numbering: each waypoint's voxel centre decides."""
    shapes = [{"type": "box", "min": [0.1, 0.3, 0.0], "max": [0.6, 0.7, 0.45]},
              {"type": "sphere", "center": [0.8, 0.2, 0.7], "radius": 0.22},
              {"type": "cylinder", "center": [0.3, 0.8, 0.6], "radius": 0.15, "height": 0.5,
               "axis": "y"}]
    s = scenario({"shapes": shapes}, curve=curve, iteration=3)
    c = (s.cells() + 0.5) / 8
    box = np.all((c >= [0.1, 0.3, 0.0]) & (c <= [0.6, 0.7, 0.45]), axis=1)
    ball = np.linalg.norm(c - [0.8, 0.2, 0.7], axis=1) <= 0.22
    rod = (np.abs(c[:, 1] - 0.8) <= 0.25) & (np.hypot(c[:, 0] - 0.3, c[:, 2] - 0.6) <= 0.15)
    want = box | ball | rod
    assert want.sum() > 20 and want.sum() < 400  # a map worth the name
    np.testing.assert_array_equal(s.blocked_mask(), want)


@pytest.mark.parametrize("shape, kind", [
    ({"type": "rect", "rect": [0, 0, 0.5, 0.5]}, "rect"),
    ({"type": "circle", "center": [0.5, 0.5], "radius": 0.2}, "circle"),
    ({"type": "polygon", "points": [[0, 0], [1, 0], [0, 1]]}, "polygon"),
])
def test_a_2d_shape_on_a_3d_curve_is_named(shape: dict, kind: str) -> None:
    assert error({"shapes": [{"type": "box", "min": [0, 0, 0], "max": [1, 1, 0.2]}, shape]}) == (
        f"obstacles.shapes[1]: a {kind} is 2D; curve 'hilbert3d' is 3D (use box, sphere or "
        "cylinder)")


def test_a_3d_shape_on_a_2d_curve_is_named() -> None:
    with pytest.raises(ScenarioError) as e:
        parse_scenario(json.dumps({"curve": "hilbert", "obstacles": {"shapes": [
            {"type": "sphere", "center": [0.5, 0.5, 0.5], "radius": 0.2}]}}))
    assert str(e.value) == ("obstacles.shapes[0]: a sphere is 3D; curve 'hilbert' is 2D (use "
                            "rect, circle or polygon)")


def test_bad_3d_shapes_are_named_in_a_scenario() -> None:
    assert error({"shapes": [{"type": "cylinder", "center": [0.5, 0.5, 0.5], "radius": 0.1,
                              "height": 0.5, "axis": "w"}]}) == (
        "obstacles.shapes[0].axis: 'w' must be one of x, y, z")
    assert error({"shapes": [{"type": "box", "min": [0, 0], "max": [1, 1, 1]}]}).startswith(
        "obstacles.shapes[0].min: expected array of length 3")


def test_overriding_a_2d_scenario_onto_a_3d_curve_names_the_field() -> None:
    flat = parse_scenario(json.dumps({"curve": "hilbert", "iteration": 2, "obstacles": {
        "shapes": [{"type": "rect", "rect": [0.5, 0.5, 1, 1]}]}}))
    with pytest.raises(ScenarioError, match=r"^obstacles.shapes\[0\]: a rect is 2D"):
        with_overrides(flat, curve="hilbert3d")
    plain = parse_scenario(json.dumps({"curve": "hilbert", "iteration": 2,
                                       "obstacles": {"indices": [5, 9]}}))
    assert with_overrides(plain, curve="hilbert3d").blocked_mask().sum() == 2


def test_clutter_in_3d_is_exact_paired_and_keeps_the_start() -> None:
    masks = {}
    for curve in CURVES_3D:
        s = scenario({"random": {"count": 150, "clustering": 0.5, "seed": 3}}, curve=curve,
                     iteration=3)
        assert s.blocked_mask().sum() == 150 and not s.blocked_mask()[0]
        masks[curve] = blocked_cells(s)
    # one seed, the same voxels on every 3D curve (whose starts all sit at (0, 0, 0))
    assert masks["hilbert3d"] == masks["gilbert3d"] == masks["boustrophedon3d"]


def _components(cells: np.ndarray, blocked: np.ndarray) -> int:
    e = lattice_graph(cells).edges
    e = e[blocked[e[:, 0]] & blocked[e[:, 1]]]
    g = ig.Graph(n=len(cells), edges=e)
    return sum(1 for c in g.connected_components() if blocked[c[0]])


def test_clustered_clutter_grows_blobs_over_faces() -> None:
    """On a 3D graph: clustering 0.9 leaves about a tenth as many blobs as seeds would be,
    and the blobs are joined through the 6-neighbour faces."""
    cells = curve_cells("hilbert3d", 4)
    sparse = random_mask(len(cells), count=400, seed=5, cells=cells)
    blobby = random_mask(len(cells), count=400, clustering=0.9, seed=5, cells=cells)
    assert sparse.sum() == blobby.sum() == 400
    assert _components(cells, sparse) > 300
    assert _components(cells, blobby) <= 40  # 40 seeds, some grown together


def test_floors_stack_movingai_maps_as_layers() -> None:
    s = scenario({"floors": ["demo.map", "demo.map"]}, iteration=4)
    grid, _ = place_map(parse_movingai(DEMO.read_text()), 16)
    cells, mask = s.cells(), s.blocked_mask()
    for z in (0, 1):
        layer = np.zeros((16, 16), dtype=bool)
        on = cells[:, 2] == z
        layer[cells[on, 1], cells[on, 0]] = mask[on]
        np.testing.assert_array_equal(layer, grid)
    assert not mask[cells[:, 2] >= 2].any()  # above the last floor: free
    assert s.warnings == ()


def test_a_floor_smaller_than_the_layer_is_padded_and_said() -> None:
    s = scenario({"floors": ["demo.map"]}, iteration=5)
    assert s.warnings == ("obstacles.floors[0]: map is 16 wide x 16 tall but the grid is 32 x "
                          "32: placed at the bottom-left, 16 column(s) on the right padded as "
                          "blocked, 16 row(s) at the top padded as blocked",)
    cells, mask = s.cells(), s.blocked_mask()
    assert mask[(cells[:, 2] == 0) & (cells[:, 0] >= 16)].all()


def test_floor_errors_name_the_floor() -> None:
    assert error({"floors": ["demo.map"]}, iteration=3) == (
        "obstacles.floors[0]: demo.map is 16 wide x 16 tall, larger than the 8 x 8 layer; "
        "raise the iteration")
    assert error({"floors": ["demo.map"] * 5}, iteration=2).startswith(
        "obstacles.floors[4]: 5 floors but the grid has 4 layers (z 0..3)")
    assert error({"floors": ["demo.map", "nope.map"]}, iteration=4).startswith(
        "obstacles.floors[1]: ")
    assert "does not exist" in error({"floors": ["demo.map", "nope.map"]}, iteration=4)


def test_maps_and_floors_of_the_wrong_dimension() -> None:
    assert error({"map": "demo.map"}).startswith(
        "obstacles.map: a MovingAI map is one 2D layer; curve 'hilbert3d' is 3D")
    with pytest.raises(ScenarioError, match=r"^obstacles.floors: floors stack maps as the "
                       r"layers of a 3D curve; curve 'hilbert' is 2D"):
        parse_scenario(json.dumps({"curve": "hilbert", "iteration": 4,
                                   "obstacles": {"floors": ["demo.map"]}}), MAPS)
    with pytest.raises(ScenarioError, match=r"^curve: 'hilbert3d' is 3D; a MovingAI map "
                       "opens on a 2D curve"):
        scenario_from_movingai(DEMO.read_text(), "demo", curve="hilbert3d")


def test_floors_are_confined_for_an_upload(tmp_path: Path) -> None:
    doc = {"curve": "hilbert3d", "iteration": 4,
           "obstacles": {"floors": ["demo.map", "../../secret.map"]}}
    with pytest.raises(ScenarioError, match=r"^obstacles.floors\[1\]: '\.\./\.\./secret.map' "
                       "is outside maps/"):
        parse_scenario(json.dumps(doc), MAPS, confine=MAPS)


def test_saving_elsewhere_keeps_the_floors(tmp_path: Path) -> None:
    s = scenario({"floors": ["demo.map"], "shapes": [
        {"type": "cylinder", "center": [0.5, 0.5, 0.5], "radius": 0.2, "height": 0.5}]},
        iteration=4)
    out = save_scenario(s, tmp_path / "sub" / "copy.json")
    back = parse_scenario(out.read_bytes(), out.parent)
    np.testing.assert_array_equal(back.blocked_mask(), s.blocked_mask())
    assert back.spec.obstacles.shapes == s.spec.obstacles.shapes  # axis "z" by default
    assert not Path(back.spec.obstacles.floors[0]).is_absolute()


def test_a_start_as_a_voxel_and_a_team_of_voxel_starts() -> None:
    s = scenario({"cells": [[1, 1, 1]]}, iteration=3, starts=[[7, 7, 7]])
    grid_of = {tuple(map(int, c)): v for v, c in enumerate(s.cells())}
    assert s.starts == [grid_of[(7, 7, 7)]]
    result = run_scenario(s)  # one agent, from starts[0]
    assert result.planner.start == grid_of[(7, 7, 7)] and result.metrics.coverage == 100.0
    assert error(starts=[[0, 0]]) == (
        "starts[0]: cell [0, 0] has 2 coordinates; the grid is 3D, so a cell is [x, y, z]")
    assert error(starts=[[0, 0, 4]]) == "starts[0]: cell [0, 0, 4] is outside the 4 x 4 x 4 grid"
    assert error({"cells": [[1, 0, 0]]}, starts=[[1, 0, 0]]).startswith(
        "starts[0]: cell [1, 0, 0] (waypoint ")
    team = scenario({"cells": [[1, 1, 1]]}, iteration=3, agents=2,
                    starts=[[7, 7, 7], [0, 0, 1]])  # a team on voxels: its A* counts z
    assert team.agents == 2 and team.starts == [grid_of[(7, 7, 7)], grid_of[(0, 0, 1)]]
    result = run_scenario(team)
    assert result.metrics.coverage == 100.0


def test_mosaics_refuse_3d_by_name() -> None:
    # A changing map runs on voxels since issue 26 (tests/core/test_dynamic_voxels.py).
    assert scenario({}, dynamic=[{"indices": [3], "appear": 2}]).schedule().spans_at(2)[3]
    region = {"rect": [0, 0, 1, 1], "iteration": 2, "curve": "hilbert3d"}
    with pytest.raises(ScenarioError, match=r"^regions\[0\].curve: 'hilbert3d' is 3D"):
        parse_scenario(json.dumps({"regions": [region]}))
    with pytest.raises(ScenarioError, match=r"^regions: a mosaic tiles the unit square"):
        parse_scenario(json.dumps({"curve": "hilbert3d", "regions": [
            {"rect": [0, 0, 1, 1], "iteration": 2}]}))
    with pytest.raises(ScenarioError, match=r"^obstacles.shapes\[0\]: a box is 3D; a mosaic"):
        parse_scenario(json.dumps({"regions": [{"rect": [0, 0, 1, 1], "iteration": 2}],
                                   "obstacles": {"shapes": [
                                       {"type": "box", "min": [0, 0, 0], "max": [1, 1, 1]}]}}))
    with pytest.raises(ScenarioError, match=r"^regions\[0\].obstacles.shapes\[0\]: a sphere"):
        parse_scenario(json.dumps({"regions": [{"rect": [0, 0, 1, 1], "iteration": 2,
                                                "obstacles": {"shapes": [
                                                    {"type": "sphere", "center": [0, 0, 0],
                                                     "radius": 1}]}}]}))


def test_a_3d_scenario_round_trips() -> None:
    s = scenario({"cells": [[1, 2, 3]], "random": {"fraction": 0.1, "seed": 2},
                  "shapes": [{"type": "box", "min": [0.5, 0, 0], "max": [1, 0.5, 0.5]}]})
    back = parse_scenario(s.to_json(), MAPS)
    assert back.spec == s.spec
    np.testing.assert_array_equal(back.blocked_mask(), s.blocked_mask())
