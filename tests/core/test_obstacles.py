"""Obstacle sources: exact rasterisation, seeded clutter, MovingAI maps, and their union."""

from __future__ import annotations

from pathlib import Path

import igraph as ig
import numpy as np
import pytest
from helpers import STATIC
from hypothesis import given, settings
from hypothesis import strategies as st

from sfc_core.curves import curve_cells
from sfc_core.grid import index_grid, lattice_graph
from sfc_core.map import (
    Circle,
    Obstacles,
    Polygon,
    RandomSpec,
    Rect,
    build_mask,
    build_mask_report,
    check_shape,
    grid_to_mask,
    mask_from_cells,
    mask_from_indices,
    parse_movingai,
    place_map,
    random_mask,
    rasterize_circle,
    rasterize_polygon,
    rasterize_rect,
    rasterize_shape,
    shape_mask,
)


def cells_of(grid: np.ndarray) -> set[tuple[int, int]]:
    """The (x, y) cells set in a [y, x] mask."""
    return {(int(x), int(y)) for y, x in np.argwhere(grid)}


# --------------------------------------------------------------------------- indices, cells


def test_indices_mask() -> None:
    mask = mask_from_indices(16, [0, 3, 3, 15])
    assert mask.dtype == bool and mask.shape == (16,)
    assert np.flatnonzero(mask).tolist() == [0, 3, 15]
    assert not mask_from_indices(4, []).any()


@pytest.mark.parametrize("bad, message", [(16, "indices[1]: 16 is outside 0..15"),
                                          (-1, "indices[1]: -1 is outside 0..15"),
                                          (10**30, "indices[1]: 10000000000")])
def test_indices_out_of_range(bad: int, message: str) -> None:
    with pytest.raises(ValueError, match=r"^" + message.replace("[", r"\[").replace("]", r"\]")):
        mask_from_indices(16, [2, bad])


def test_cells_mask_goes_through_the_curve_order() -> None:
    cells = curve_cells("hilbert", 2)
    mask = mask_from_cells(cells, [(0, 0), (3, 0), (1, 1)])
    order = index_grid(cells)
    assert set(np.flatnonzero(mask)) == {order[0, 0], order[0, 3], order[1, 1]}
    assert mask[0] and mask[15]  # hilbert starts bottom-left, ends bottom-right


def test_cells_outside_grid() -> None:
    with pytest.raises(ValueError, match=r"^cells\[1\]: \(4, 0\) is outside the 4 x 4 grid"):
        mask_from_cells(curve_cells("hilbert", 2), [(0, 0), (4, 0)])
    with pytest.raises(ValueError, match=r"^cells\[0\]: \(0, -1\)"):
        mask_from_cells(curve_cells("hilbert", 2), [(0, -1)])


def test_grid_to_mask_inverts_index_grid() -> None:
    cells = curve_cells("peano", 2)
    grid = np.zeros((9, 9), dtype=bool)
    grid[2, 7] = True  # y = 2, x = 7
    mask = grid_to_mask(cells, grid)
    assert np.flatnonzero(mask).tolist() == [index_grid(cells)[2, 7]]
    assert cells[mask].tolist() == [[7, 2]]


# --------------------------------------------------------------------------- rect


def test_rect_on_cell_borders_blocks_only_covered_cells() -> None:
    # [0.25, 0.5]^2 on a 4 x 4 grid is exactly cell (1, 1); its neighbours only touch it.
    assert cells_of(rasterize_rect([0.25, 0.25, 0.5, 0.5], (4, 4))) == {(1, 1)}
    assert cells_of(rasterize_rect([0.25, 0.0, 0.75, 0.5], (4, 4))) == {
        (1, 0), (2, 0), (1, 1), (2, 1)}


def test_rect_a_sliver_over_the_border_blocks_the_next_cell() -> None:
    assert cells_of(rasterize_rect([0.25, 0.25, 0.51, 0.5], (4, 4))) == {(1, 1), (2, 1)}


def test_rect_snaps_float_borders() -> None:
    # 0.3 * 10 is 3.0000000000000004 in floating point; it still means the border at 3.
    assert cells_of(rasterize_rect([0.1, 0.1, 0.3, 0.3], (10, 10))) == {
        (1, 1), (2, 1), (1, 2), (2, 2)}


def test_rect_partly_outside_the_square_is_clipped() -> None:
    assert cells_of(rasterize_rect([-1.0, -1.0, 0.1, 0.1], (4, 4))) == {(0, 0)}
    assert not rasterize_rect([1.0, 0.0, 2.0, 1.0], (4, 4)).any()  # touches the right edge only


def test_degenerate_rect_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"^s\.rect: .* needs x0 < x1 and y0 < y1"):
        check_shape(Rect((0.5, 0.1, 0.5, 0.9)), field="s")


# --------------------------------------------------------------------------- circle


def test_circle_touching_does_not_block() -> None:
    # centre (0.5, 0.5), r = 0.25: the disc touches cells (3, 1) and (3, 2) at distance 0.25.
    assert cells_of(rasterize_circle([0.5, 0.5], 0.25, (4, 4))) == {
        (1, 1), (2, 1), (1, 2), (2, 2)}


def test_circle_slightly_larger_reaches_the_side_cells_not_the_corners() -> None:
    got = cells_of(rasterize_circle([0.5, 0.5], 0.26, (4, 4)))
    assert {(0, 1), (3, 2), (1, 3), (2, 0)} <= got
    assert not got & {(0, 0), (3, 3), (0, 3), (3, 0)}  # corners are sqrt(2) * 0.25 away
    assert len(got) == 12


def test_tiny_circle_blocks_its_cell_and_a_border_circle_both_sides() -> None:
    assert cells_of(rasterize_circle([0.6, 0.6], 0.01, (4, 4))) == {(2, 2)}
    assert cells_of(rasterize_circle([0.5, 0.6], 0.01, (4, 4))) == {(1, 2), (2, 2)}


def test_nonpositive_radius_is_rejected() -> None:
    for r in (0.0, -1.0):
        with pytest.raises(ValueError, match=r"^c\.radius: .* must be > 0"):
            check_shape(Circle((0.5, 0.5), r), field="c")


# --------------------------------------------------------------------------- polygon


def test_triangle_blocks_cells_below_the_diagonal() -> None:
    # x + y < 1: a cell overlaps iff its bottom-left corner is below the line; the cells on
    # the far side only touch it at a corner.
    got = rasterize_polygon([(0, 0), (1, 0), (0, 1)], (4, 4))
    expected = {(x, y) for x in range(4) for y in range(4) if x + y < 4}
    assert cells_of(got) == expected


def test_polygon_square_on_borders_equals_the_rect() -> None:
    square = [(0.25, 0.25), (0.75, 0.25), (0.75, 0.5), (0.25, 0.5)]
    rect = rasterize_rect([0.25, 0.25, 0.75, 0.5], (8, 8))
    assert (rasterize_polygon(square, (8, 8)) == rect).all()
    assert (rasterize_polygon(square[::-1], (8, 8)) == rasterize_polygon(square, (8, 8))).all()


def test_concave_polygon_equals_union_of_rects() -> None:
    ell = [(0.0, 0.0), (0.75, 0.0), (0.75, 0.25), (0.25, 0.25), (0.25, 1.0), (0.0, 1.0)]
    union = rasterize_rect([0, 0, 0.75, 0.25], (8, 8)) | rasterize_rect([0, 0, 0.25, 1], (8, 8))
    assert (rasterize_polygon(ell, (8, 8)) == union).all()


def test_polygon_through_a_corner_and_a_big_cell_without_vertices() -> None:
    # A thin diamond around the grid line x = 0.5 touching corners: edges pass through cell
    # corners (2, 2) etc. and must not block the diagonal neighbours.
    diamond = [(0.5, 0.25), (0.75, 0.5), (0.5, 0.75), (0.25, 0.5)]
    assert cells_of(rasterize_polygon(diamond, (4, 4))) == {(1, 1), (2, 1), (1, 2), (2, 2)}
    # A huge triangle containing the whole grid: no vertex or edge inside any cell.
    assert rasterize_polygon([(-5, -5), (5, -5), (0, 5)], (4, 4)).all()


def test_polygon_with_zero_area_or_too_few_points_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"^p\.points: the polygon has zero area"):
        check_shape(Polygon([(0, 0), (0.5, 0.5), (1, 1)]), field="p")
    with pytest.raises(ValueError, match=r"^p\.points: the polygon has zero area"):
        check_shape(Polygon([(0.1, 0.1), (0.2, 0.2), (0.3, 0.3)]), field="p")
    with pytest.raises(ValueError, match=r"^p\.points: a polygon needs at least 3 points"):
        check_shape(Polygon([(0, 0), (1, 1)]), field="p")


def brute_force_polygon(pts: np.ndarray, side: int) -> np.ndarray:
    """Reference: every cell against every edge (strict Liang-Barsky), plus the even-odd
    test of every centre.  Slow and obvious, unlike the scanline code under test."""
    out = np.zeros((side, side), dtype=bool)
    edges = list(zip(pts, np.roll(pts, -1, axis=0)))
    for y in range(side):
        for x in range(side):
            enters = False
            for a, b in edges:
                lo, hi = 0.0, 1.0  # closed t range of the segment
                t_open = [-np.inf, np.inf]
                for p, d, c in ((a[0], b[0] - a[0], x), (a[1], b[1] - a[1], y)):
                    if d == 0:
                        if not c < p < c + 1:
                            t_open = [np.inf, -np.inf]
                        continue
                    t1, t2 = sorted(((c - p) / d, (c + 1 - p) / d))
                    t_open = [max(t_open[0], t1), min(t_open[1], t2)]
                if t_open[0] < t_open[1] and t_open[0] < hi and t_open[1] > lo:
                    enters = True
            cx, cy = x + 0.5, y + 0.5
            crossings = sum(
                1 for a, b in edges
                if (a[1] > cy) != (b[1] > cy)
                and cx < a[0] + (cy - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            )
            out[y, x] = enters or crossings % 2 == 1
    return out


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(-2, 10), st.integers(-2, 10)), min_size=3, max_size=7))
def test_polygon_matches_brute_force_on_lattice_vertices(corners: list[tuple[int, int]]) -> None:
    """Vertices on cell corners are the degenerate cases: edges along borders, through
    corners, self-crossing polygons (even-odd)."""
    pts = np.array(corners, dtype=float) / 8
    got = rasterize_polygon(pts, (8, 8))
    assert (got == brute_force_polygon(pts * 8, 8)).all()


def clipped_area(poly: np.ndarray, x: int, y: int) -> float:
    """Area of a simple polygon clipped to the cell [x, x+1] x [y, y+1] (Sutherland-Hodgman)."""
    out = [tuple(p) for p in poly]
    for axis, bound, keep_below in ((0, x, False), (0, x + 1, True),
                                    (1, y, False), (1, y + 1, True)):
        src, out = out, []
        for i, cur in enumerate(src):
            prev = src[i - 1]
            inside = lambda q: q[axis] <= bound if keep_below else q[axis] >= bound  # noqa: E731
            if inside(cur) != inside(prev):
                t = (bound - prev[axis]) / (cur[axis] - prev[axis])
                out.append(tuple(prev[k] + t * (cur[k] - prev[k]) for k in (0, 1)))
            if inside(cur):
                out.append(cur)
        if not out:
            return 0.0
    q = np.array(out)
    return 0.5 * abs(np.dot(q[:, 0], np.roll(q[:, 1], -1)) - np.dot(q[:, 1], np.roll(q[:, 0], -1)))


@settings(max_examples=40, deadline=None)
@given(
    st.tuples(st.floats(0.2, 0.8), st.floats(0.2, 0.8)),
    st.lists(st.floats(0.05, 0.6), min_size=3, max_size=9),
    st.floats(0, 6.28),
)
def test_star_polygon_matches_clipped_area(centre: tuple[float, float], radii: list[float],
                                           turn: float) -> None:
    """A star-shaped (so simple) polygon blocks exactly the cells it overlaps with positive
    area, measured independently by clipping."""
    angles = turn + np.linspace(0, 2 * np.pi, len(radii), endpoint=False)
    r = np.array(radii)
    pts = np.stack([centre[0] + r * np.cos(angles), centre[1] + r * np.sin(angles)], axis=1)
    side = 8
    got = rasterize_polygon(pts, (side, side))
    for y in range(side):
        for x in range(side):
            area = clipped_area(pts * side, x, y)
            if area > 1e-7:
                assert got[y, x], (x, y, area)
            elif area < 1e-12:
                assert not got[y, x], (x, y, area)


@pytest.mark.parametrize(
    "shape",
    [Circle((0.43, 0.61), 0.27), Polygon([(0.1, 0.2), (0.9, 0.35), (0.4, 0.95), (0.45, 0.5)]),
     Rect((0.11, 0.3, 0.77, 0.52))],
)
def test_higher_iteration_hugs_the_shape(shape: Rect | Circle | Polygon) -> None:
    """A blocked fine cell always lies in a blocked coarse cell, and the blocked area shrinks."""
    areas = []
    for k in range(2, 8):
        fine = rasterize_shape(shape, (2 ** (k + 1),) * 2)
        coarse = rasterize_shape(shape, (2**k,) * 2)
        ys, xs = np.nonzero(fine)
        assert coarse[ys // 2, xs // 2].all()
        areas.append(fine.mean())
    assert all(a >= b for a, b in zip(areas, areas[1:])) and areas[-1] < areas[0]


def test_shape_mask_is_in_waypoint_order() -> None:
    cells = curve_cells("hilbert", 2)
    mask = shape_mask(cells, Rect((0.75, 0.0, 1.0, 0.25)))
    assert np.flatnonzero(mask).tolist() == [15]  # bottom-right cell, the curve's end


def test_polygon_on_a_large_grid_is_batched() -> None:
    cells = curve_cells("hilbert", 10)
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    r = np.where(np.arange(40) % 2, 0.45, 0.18)
    star = np.stack([0.5 + r * np.cos(t), 0.5 + r * np.sin(t)], axis=1).tolist()
    mask = shape_mask(cells, Polygon(star))
    assert 0.05 < mask.mean() < 0.5


# --------------------------------------------------------------------------- tight space


def _sealed_free(iteration: int) -> tuple[np.ndarray, np.ndarray]:
    from sfc_core.scenario import load_scenario

    spec = load_scenario(STATIC / "tight_space.json").obstacles
    mask = build_mask("hilbert", iteration, spec)
    reach = lattice_graph(curve_cells("hilbert", iteration)).reachable(0, mask)
    return mask, ~mask & ~reach


def test_tight_space_pocket_is_sealed_at_3_and_open_at_4() -> None:
    mask3, sealed3 = _sealed_free(3)
    assert sealed3.sum() == 9  # the 3 x 3 pocket behind the closed gap
    cells3 = curve_cells("hilbert", 3)
    assert {tuple(c) for c in cells3[sealed3]} == {(x, y) for x in (5, 6, 7) for y in (5, 6, 7)}
    mask4, sealed4 = _sealed_free(4)
    assert not sealed4.any()
    # ...and the pocket is really there at iteration 4: free cells in the top-right quarter.
    cells4 = curve_cells("hilbert", 4)
    pocket4 = (cells4[:, 0] >= 9) & (cells4[:, 1] >= 9)
    assert pocket4.sum() == 49 and not mask4[pocket4].any()


# --------------------------------------------------------------------------- random


def _components(mask: np.ndarray, cells: np.ndarray) -> list[int]:
    """Sizes of the 4-connected blobs of blocked cells."""
    e = lattice_graph(cells).edges
    keep = mask[e[:, 0]] & mask[e[:, 1]]
    g = ig.Graph(n=len(mask), edges=e[keep])
    return [len(c) for c in g.connected_components() if mask[c[0]]]


def test_random_is_deterministic_and_exact() -> None:
    a = random_mask(1024, count=300, seed=7)
    assert a.sum() == 300 and not a[0]
    assert (a == random_mask(1024, count=300, seed=7)).all()
    assert not (a == random_mask(1024, count=300, seed=8)).all()


def test_random_fraction_rounds_and_never_blocks_the_start() -> None:
    assert random_mask(64, fraction=0.1, seed=1).sum() == round(6.4)
    full = random_mask(64, fraction=1.0, seed=1, start=5)
    assert full.sum() == 63 and not full[5]
    assert random_mask(64, count=63, start=40).sum() == 63
    for seed in range(20):
        assert not random_mask(16, count=10, seed=seed, start=3)[3]


def test_clustering_grows_bigger_blobs() -> None:
    cells = curve_cells("hilbert", 5)
    n = len(cells)
    sizes = {}
    for c in (0.0, 0.5, 0.9):
        m = random_mask(n, count=150, clustering=c, seed=3, cells=cells, start=0)
        assert m.sum() == 150 and not m[0]
        assert (m == random_mask(n, count=150, clustering=c, seed=3, cells=cells)).all()
        comp = _components(m, cells)
        sizes[c] = (len(comp), float(np.mean(comp)))
    assert sizes[0.0][0] > sizes[0.5][0] > sizes[0.9][0]
    assert sizes[0.9][1] > 5 * sizes[0.0][1]


def test_clustering_beside_a_walled_in_start() -> None:
    # 2 x 2 grid, start 0: growth may be boxed in but still reaches the exact count.
    cells = curve_cells("hilbert", 1)
    m = random_mask(4, count=3, clustering=0.9, seed=0, cells=cells)
    assert m.tolist() == [False, True, True, True]


@pytest.mark.parametrize(
    "kwargs, message",
    [(dict(), r"^random: give exactly one of count or fraction"),
     (dict(count=3, fraction=0.1), r"^random: give exactly one of count or fraction"),
     (dict(fraction=1.5), r"^random\.fraction: 1\.5 must be in \[0, 1\]"),
     (dict(fraction=-0.1), r"^random\.fraction: -0\.1 must be in \[0, 1\]"),
     (dict(count=64), r"^random\.count: 64 must be in 0\.\.63"),
     (dict(count=-1), r"^random\.count: -1 must be in 0\.\.63"),
     (dict(count=3, clustering=1.0), r"^random\.clustering: 1 must be in \[0, 1\)"),
     (dict(count=3, clustering=0.5), r"^random\.clustering: needs the curve's cells"),
     (dict(count=3, seed=-2), r"^random\.seed: -2 must be >= 0")],
)
def test_random_errors_name_the_field(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        random_mask(64, **kwargs)


# --------------------------------------------------------------------------- MovingAI

MAP_3X2 = "type octile\nheight 2\nwidth 3\nmap\n@.T\n..S\n"


def test_parse_movingai_top_row_first() -> None:
    rows = parse_movingai(MAP_3X2)
    assert rows.tolist() == [[True, False, True], [False, False, False]]


def test_parse_movingai_all_characters_and_crlf() -> None:
    text = "type octile\r\nheight 1\r\nwidth 7\r\nmap\r\n@OTW.GS\r\n"
    assert parse_movingai(text).tolist() == [[True] * 4 + [False] * 3]


@pytest.mark.parametrize(
    "text, message",
    [("type octile\nheight 2\nwidth 3\nmap\n@.T\n.x.\n",
      r"^row 2, column 2 \(line 6\): invalid character; use \. G S"),
     ("type octile\nheight 2\nwidth 3\nmap\n@.T\n",
      r"^map: 1 rows but the header says height 2"),
     ("type octile\nheight 2\nwidth 3\nmap\n@.T\n....\n",
      r"^row 2 \(line 6\): 4 columns but the header says width 3"),
     ("type octile\nheight two\nwidth 3\nmap\n", r"^header: height must be a positive integer"),
     ("type octile\nwidth 3\nmap\n", r"^header: no 'height' line"),
     ("type octile\nheight 1\nwidth 1\n.\n",
      r"^line 4: expected a 'type', 'height', 'width' or 'map' line"),
     ("type octile\nheight 1\nwidth 1\n", r"^no 'map' line")],
)
def test_parse_movingai_errors(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_movingai(text)


def test_place_map_exact_size_flips_rows_up() -> None:
    rows = np.zeros((4, 4), dtype=bool)
    rows[0, 3] = True  # top-right of the file
    grid, warnings = place_map(rows, 4)
    assert warnings == [] and cells_of(grid) == {(3, 3)}


def test_place_map_pads_a_small_non_square_map_bottom_left() -> None:
    grid, warnings = place_map(parse_movingai(MAP_3X2), 4)
    # file row 2 ("..S") is y = 0, file row 1 ("@.T") is y = 1; x = 3 and y = 2, 3 are padding
    assert grid[0].tolist() == [False, False, False, True]
    assert grid[1].tolist() == [True, False, True, True]
    assert grid[2:].all()
    assert len(warnings) == 1
    w = warnings[0]
    assert "3 wide x 2 tall" in w and "4 x 4" in w and "bottom-left" in w
    assert "1 column(s) on the right padded as blocked" in w
    assert "2 row(s) at the top padded as blocked" in w


def test_place_map_crops_a_large_map_keeping_the_bottom_left() -> None:
    rows = np.zeros((6, 5), dtype=bool)
    rows[-1, 0] = True  # bottom-left of the file: stays at (0, 0)
    rows[0, :] = True  # top row: cropped away
    grid, warnings = place_map(rows, 4)
    assert cells_of(grid) == {(0, 0)}
    assert "1 column(s) on the right cropped" in warnings[0]
    assert "2 row(s) at the top cropped" in warnings[0]


def test_demo_map_loads_without_warnings() -> None:
    rows = parse_movingai((STATIC / "maps" / "demo.map").read_text())
    assert rows.shape == (16, 16) and not rows[-1, 0]
    assert place_map(rows, 16)[1] == []


# --------------------------------------------------------------------------- union


def test_build_mask_is_the_union_of_every_source(tmp_path: Path) -> None:
    (tmp_path / "m.map").write_text("type octile\nheight 2\nwidth 2\nmap\n.@\n..\n")
    spec = Obstacles(
        indices=[5],
        cells=[(3, 3)],
        shapes=[Rect((0.0, 0.5, 0.25, 0.75))],
        random=RandomSpec(count=2, seed=1),
        map="m.map",
    )
    cells = curve_cells("hilbert", 2)
    mask, warnings = build_mask_report("hilbert", 2, spec, tmp_path)
    parts = [
        mask_from_indices(16, [5]),
        mask_from_cells(cells, [(3, 3)]),
        shape_mask(cells, Rect((0.0, 0.5, 0.25, 0.75))),
        random_mask(16, count=2, seed=1),
    ]
    grid, _ = place_map(parse_movingai((tmp_path / "m.map").read_text()), 4)
    parts.append(grid_to_mask(cells, grid))
    assert (mask == np.logical_or.reduce(parts)).all()
    assert len(warnings) == 1 and warnings[0].startswith("obstacles.map: map is 2 wide x 2 tall")
    assert not build_mask("hilbert", 2, Obstacles()).any()


def test_build_mask_errors_carry_the_obstacles_prefix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^obstacles\.shapes\[1\]\.radius: -1 must be > 0"):
        build_mask("hilbert", 2, Obstacles(shapes=[Rect((0, 0, 1, 1)), Circle((0, 0), -1)]))
    with pytest.raises(ValueError, match=r"^obstacles\.map: .*nope\.map' does not exist"):
        build_mask("hilbert", 2, Obstacles(map="nope.map"), tmp_path)


@pytest.mark.parametrize("clustering", [0.0, 0.6])
def test_one_seed_blocks_the_same_cells_on_every_curve(clustering):
    """Paired comparisons: the random map is a set of cells, whatever the waypoint order."""
    def blocked_cells(curve):
        cells = curve_cells(curve, 4)
        m = random_mask(len(cells), fraction=0.3, clustering=clustering, seed=9, cells=cells,
                        start=int(index_grid(cells)[0, 0]))
        return {tuple(c) for c in cells[m].tolist()}

    reference = blocked_cells("hilbert")
    assert len(reference) == round(0.3 * 256) and (0, 0) not in reference
    for curve in ("moore", "zorder", "boustrophedon", "gilbert"):
        assert blocked_cells(curve) == reference


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.3, 1.3), st.floats(-0.3, 1.3)), min_size=3,
                max_size=12))
def test_polygon_matches_brute_force_on_any_vertices(corners) -> None:
    pts = np.array(corners, dtype=float)
    x, y = pts[:, 0], pts[:, 1]
    if abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) < 1e-9:
        return  # zero area: refused by check_shape
    got = rasterize_polygon(pts, (7, 7))
    from sfc_core.map.raster import _snap

    assert (got == brute_force_polygon(_snap(pts * 7), 7)).all()


def test_a_polygon_of_many_edges_is_rasterised_in_batches_alike(monkeypatch) -> None:
    """The edges are walked in batches of bounded memory: any batch size gives the same
    cells (10^4 vertices of a spiky star)."""
    import sfc_core.map.raster as ob

    rng = np.random.default_rng(3)
    th = np.sort(rng.uniform(0, 2 * np.pi, 10_000))
    r = 0.25 + 0.2 * rng.uniform(size=th.size)
    pts = np.c_[0.5 + r * np.cos(th), 0.5 + r * np.sin(th)]
    whole = rasterize_polygon(pts, (256, 256))
    monkeypatch.setattr(ob, "OUTLINE_CHUNK", 777)
    assert (rasterize_polygon(pts, (256, 256)) == whole).all()


def test_a_polygon_too_big_for_its_grid_is_refused_naming_the_shape() -> None:
    from sfc_core.map import MAX_POLYGON_VERTICES, Obstacles, Polygon, build_mask

    rng = np.random.default_rng(0)
    spiky = Polygon(points=[tuple(p) for p in rng.uniform(size=(50_000, 2)).tolist()])
    with pytest.raises(ValueError, match=r"^obstacles\.shapes\[0\]: the polygon's outline "
                                         r"crosses about [\d,]+ cells on a 1024×1024 grid"):
        build_mask("hilbert", 10, Obstacles(shapes=[spiky]))
    assert build_mask("hilbert", 4, Obstacles(shapes=[spiky])).any()  # fine on 16 x 16
    huge = Polygon(points=[(0.0, 0.0), (1.0, 0.0)] * (MAX_POLYGON_VERTICES // 2 + 1))
    with pytest.raises(ValueError, match=r"^obstacles\.shapes\[0\]\.points: 100,002 vertices, "
                                         r"over the limit of 100,000"):
        build_mask("hilbert", 3, Obstacles(shapes=[huge]))
