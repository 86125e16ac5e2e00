"""Maze and room generators: seeded, every free cell reachable, the start cell free, and the
scenario field ``obstacles.generate``."""

from __future__ import annotations

import json

import igraph as ig
import numpy as np
import pytest

from sfc_core.grid import index_grid
from sfc_core.map.generate import KINDS, generate_grid
from sfc_core.scenario import ScenarioError, parse_scenario


def free_components(grid: np.ndarray) -> int:
    """Connected components of the free cells under 4-neighbour moves (igraph)."""
    h, w = grid.shape
    ids = -np.ones(grid.shape, dtype=np.int64)
    free = np.argwhere(~grid)
    ids[free[:, 0], free[:, 1]] = np.arange(len(free))
    edges = []
    right = ~grid[:, :-1] & ~grid[:, 1:]
    up = ~grid[:-1, :] & ~grid[1:, :]
    for y, x in np.argwhere(right):
        edges.append((ids[y, x], ids[y, x + 1]))
    for y, x in np.argwhere(up):
        edges.append((ids[y, x], ids[y + 1, x]))
    g = ig.Graph(n=len(free), edges=edges)
    return len(g.connected_components())


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("side, corridor", [(8, 1), (16, 1), (32, 2), (64, 3), (128, 1)])
@pytest.mark.parametrize("seed", [0, 1, 7])
def test_every_free_cell_is_reachable(kind, side, corridor, seed):
    grid = generate_grid(kind, side, seed, corridor)
    assert grid.shape == (side, side)
    assert not grid[0, 0]  # the curve's start
    assert 0.1 < grid.mean() < 0.8  # walls, and room to move
    assert free_components(grid) == 1


@pytest.mark.parametrize("kind", KINDS)
def test_seeded_and_different_per_seed(kind):
    a = generate_grid(kind, 32, 5)
    assert (a == generate_grid(kind, 32, 5)).all()
    assert (a != generate_grid(kind, 32, 6)).any()


def test_a_maze_is_perfect_and_corridors_are_as_wide_as_asked():
    grid = generate_grid("maze", 32, 2, 1)
    free = int((~grid).sum())
    edges = int((~grid[:, :-1] & ~grid[:, 1:]).sum() + (~grid[:-1] & ~grid[1:]).sum())
    assert edges == free - 1  # a spanning tree of its free cells: one way between any two
    wide = generate_grid("maze", 32, 2, 3)
    assert not wide[0:3, 0:3].any()  # the first room is 3 x 3 free


def test_the_scenario_field():
    doc = {"iteration": 5, "obstacles": {"generate": {"kind": "rooms", "seed": 3,
                                                      "corridor": 2}}}
    sc = parse_scenario(json.dumps(doc))
    g = sc.blocked_mask()[index_grid(sc.cells())]
    assert (g == generate_grid("rooms", 32, 3, 2)).all()
    assert sc.to_dict()["obstacles"] == doc["obstacles"]
    for bad, msg in [({"kind": "cave"}, r"^obstacles\.generate\.kind: 'cave' must be one of"),
                     ({"kind": "maze", "corridor": 0}, r"^obstacles\.generate\.corridor: 0"),
                     ({"kind": "maze", "corridor": 9}, r"^obstacles\.generate\.corridor: 9 "
                      r"leaves room"),
                     ({"kind": "maze", "seed": -1}, r"^obstacles\.generate\.seed: -1"),
                     ({"kind": "maze", "size": 3}, r"^obstacles\.generate: unknown field 'size'")]:
        with pytest.raises(ScenarioError, match=msg):
            parse_scenario(json.dumps({"iteration": 3, "obstacles": {"generate": bad}}))
    with pytest.raises(ScenarioError, match=r"^obstacles\.generate: .* 2D layer"):
        parse_scenario(json.dumps({"curve": "hilbert3d", "iteration": 2,
                                   "obstacles": {"generate": {"kind": "maze"}}}))
