"""Teams on voxels (issue 13): K = 2..4 agents on random voxel maps keep every property of
the 2D team (``test_agents.check_team``: never two agents on one voxel, only waits or moves
through a face, no blocked voxel entered, Lemma 1 for the union of their visits, a finished
run), and the team's A* measures routes over x, y and z."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import claim, graph_for
from test_agents import check_team, random_cut
from test_planner_properties3d import THREE_D, voxel_map

from sfc_core.kernels.astar import route_astar, step_axes
from sfc_core.planner.agents import MultiAgentPlanner

# maps per (curve, iteration): many small cubes, some at order 3 (512 voxels)
TEAM_MAPS = {1: 40, 2: 120, 3: 40}


def test_at_least_600_team_maps():
    assert len(THREE_D) * sum(TEAM_MAPS.values()) >= 600


@pytest.mark.parametrize("curve", THREE_D)
@pytest.mark.parametrize("iteration,runs", sorted(TEAM_MAPS.items()))
def test_teams_on_random_voxel_maps_keep_every_property(curve, iteration, runs):
    graph = graph_for(curve, iteration)
    assert graph.dim == 3
    rng = np.random.default_rng([iteration, len(curve), 13])
    done = 0
    while done < runs:
        k = int(rng.integers(2, 5))
        blocked = voxel_map(graph, rng, int(rng.integers(graph.n)))
        free = np.flatnonzero(~blocked)
        if len(free) < k:
            continue
        starts = rng.choice(free, k, replace=False).tolist()
        m = MultiAgentPlanner(graph, blocked, starts, random_cut(rng, graph.n, k))
        m.run_to_end(max_steps=8 * graph.n * k)  # a deadlock would stop here unfinished
        check_team(graph, blocked, m)
        done += 1
    claim(done)


def _astar(graph, visits, c, p):
    n = graph.n
    xyz = graph.cells.astype(np.int32)
    scratch = [np.zeros(n, np.int32) for _ in range(4)]
    route, seen, parent, dist = (np.zeros(n, np.int32), *scratch[:3])
    closed, now, later = scratch[3], np.zeros(n, np.int32), np.zeros(n, np.int32)
    xs, ys, zs = xyz[:, 0].copy(), xyz[:, 1].copy(), xyz[:, 2].copy()
    axis = step_axes(graph.nbr_ptr, graph.nbr_idx, xs, ys, zs)
    rl = route_astar(graph.nbr_ptr, graph.nbr_idx, axis, visits, xs, ys, zs, c, p, 1, route,
                     seen, parent, dist, closed, now, later, n)
    return rl, route[:max(rl, 0)]


def test_the_route_ends_on_a_face_of_p_not_a_layer_off():
    # p sits right above c's column: x and y alone would call c's layer-mate below p "next to
    # p" and the team would step from there onto p, through no face.
    graph = graph_for("hilbert3d", 2)
    grid = {tuple(map(int, v)): i for i, v in enumerate(graph.cells)}
    visits = np.ones(graph.n, np.int32)
    c, p = grid[(0, 0, 0)], grid[(1, 0, 3)]
    visits[p] = 0
    rl, route = _astar(graph, visits, c, p)
    end = graph.cells[route[-1]]
    assert np.abs(end - graph.cells[p]).sum() == 1  # a face neighbour of p
    # and the route is a shortest one: 1 + 3 - 1 moves to p's nearest face, through faces
    assert rl == 3
    walk = graph.cells[np.concatenate([[c], route])]
    assert (np.abs(np.diff(walk, axis=0)).sum(axis=1) == 1).all()
