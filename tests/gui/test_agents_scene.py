"""Several agents in the scene (issue 11): each agent's target p and route R, in its own
colour, drawn by the single agent's code (``markers.TargetRoute``), in 2D and in 3D; the
route R at step t is the cells the agent walks to p, as the planner recorded them."""

from __future__ import annotations

import numpy as np
import pytest

from app.scene.palette import AGENT_COLOURS
from app.scene.markers import point_of, shown


def _walk(positions: np.ndarray, targets: np.ndarray, t: int, i: int, p: int) -> list[int]:
    """The cells agent i stands on from step t until it reaches p or turns elsewhere."""
    out = [int(positions[t, i])]
    s = t
    while out[-1] != p and s + 1 < len(positions) and targets[s, i] == p:
        s += 1
        if positions[s, i] != out[-1]:
            out.append(int(positions[s, i]))
    if out[-1] != p:
        out.append(p)
    return out


def test_each_agents_route_is_what_it_walks(app) -> None:
    c = app.controller
    c.load_static("sparse_300")
    c.set_agents(3)
    c.step(5)
    live = c.snapshot()
    p = c.run.planner
    for a in live.agents:  # at the live end: the planner's own rest of R
        if a.target is not None:
            assert list(a.route) == p.routes[a.index]
    c.run_to_end()
    rec = c.run.rec
    total = c.run.total
    seen = 0
    for t in range(0, total + 1, 3):
        c.scrub(t)
        for a in c.snapshot().agents:
            if a.target is None:
                assert a.route == ()
                continue
            assert list(a.route) == _walk(rec.pos[: total + 1], rec.targets, t, a.index,
                                          a.target)
            seen += len(a.route) > 2
    assert seen > 0  # some detours were there to check


@pytest.mark.parametrize("mode_3d", [False, True])
def test_each_agents_target_and_route_are_drawn_in_its_colour(app, mode_3d) -> None:
    c, view = app.controller, app.view
    c.load_static("sparse_300")
    view.set_3d(mode_3d)
    c.set_agents(3)
    app.refresh()
    drawn_routes = 0
    for _ in range(120):
        c.step(1)
        snap = c.snapshot()
        app.refresh(snap)
        team = view.team
        assert len(team.targets) == 3
        assert not shown(view.target) and not shown(view.route)  # the single agent's
        for a in snap.agents:
            tr = team.targets[a.index]
            # under the frames 3D lifts with the single agent's p and R
            assert tr.target.name.startswith("/marks/") and tr.route.name.startswith("/path/")
            assert tuple(np.asarray(tr.target.colors).reshape(-1, 3)[0]) == AGENT_COLOURS[a.index]
            if a.target is None:
                assert not shown(tr.target)
                continue
            assert shown(tr.target), f"agent {a.index}'s p hidden at step {snap.t}"
            np.testing.assert_allclose(point_of(tr.target)[:2], view.centre(a.target),
                                       atol=1e-6)
            if len(a.route) > 2:
                assert shown(tr.route), f"agent {a.index}'s R hidden at step {snap.t}"
                pts = np.asarray(tr.route.points)
                np.testing.assert_allclose(pts[-1, 1, :2], view.centre(a.target), atol=1e-5)
                assert a.current in tr.route_cells
                rgb = np.asarray(tr.route.colors).reshape(-1, 3)[0]
                assert tuple(rgb) == AGENT_COLOURS[a.index]
                drawn_routes += 1
        if snap.mode.value == "finished":
            break
    assert drawn_routes > 0
    # back to one agent: the team's p and R go, the single agent's come back
    c.set_agents(1)
    c.step(1)
    app.refresh()
    assert view.team.targets == [] and shown(view.target)


def test_long_agent_paths_are_drawn_as_their_tails(app) -> None:
    """At 128 x 128 only each agent's recent path is lines, as the single agent's is; the
    older part is carried by the visit shading, and the lines stay few (a tab's frame does
    not grow with K paths)."""
    from app.scene.path_image import PATH_LIVE_MAX

    c, view = app.controller, app.view
    c.set_iteration(7)
    c.set_random(0.05, 0.0, 3)
    c.set_agents(2)
    c.run_to_end()
    app.refresh()
    team = view.team
    snap = c.snapshot()
    for a in snap.agents:
        layer, image = team.layers[a.index], team.images[a.index]
        assert layer.count <= PATH_LIVE_MAX
        assert image.baked + layer.count == len(a.path) - 1
        assert len(a.path) - 1 > PATH_LIVE_MAX  # long enough to be cut
        assert image.baked > 0 and layer.count >= PATH_LIVE_MAX // 2
        assert tuple(layer.style["color"]) == AGENT_COLOURS[a.index]
    c.scrub(10)  # back before the cut: the lines are the whole path again
    app.refresh()
    for a in c.snapshot().agents:
        layer, image = team.layers[a.index], team.images[a.index]
        assert image.baked + layer.count == len(a.path) - 1 <= 10


def test_a_team_on_voxels_draws_each_agents_p_and_not_the_single_agents(app) -> None:
    """On voxels, as in 2D: a team's p are each agent's own square in its voxel, and the
    single agent's p, R and disc are not drawn (an orange square stayed at the start)."""
    c, view = app.controller, app.view
    c.load_static("warehouse_3d")
    c.set_agents(3)
    targets = 0
    for _ in range(12):
        c.step(1)
        snap = c.snapshot()
        app.refresh(snap)
        assert view.voxel_mode and len(snap.agents) == 3
        assert not shown(view.target) and not shown(view.route), f"step {snap.t}"
        assert len(view.team.targets) == 3
        for a in snap.agents:
            tr = view.team.targets[a.index]
            if a.target is None:
                assert not shown(tr.target)
                continue
            targets += 1
            assert shown(tr.target), f"agent {a.index}'s p hidden at step {snap.t}"
            at, voxel = point_of(tr.target), view.centre(a.target)
            np.testing.assert_allclose(at[:2], voxel[:2], atol=1e-5)
            assert abs(at[2] - voxel[2]) < 0.5 * view._cell, "p stands outside its voxel"
    assert targets > 0


def test_compares_b_draws_each_of_its_agents_p_and_r(app) -> None:
    # Run B with three agents beside A: B's agent 0's p and R were drawn (ComparePath),
    # its agents 1 and 2 had none.  Each is now drawn where B's snapshot has it, in B's
    # target colour: p on the agent's target, R (a detour of two steps or more) ending
    # on p, through cells B has visited, the agent on it two steps or more before p.
    from app.scene.palette import TARGET_B_RGB

    c, view = app.controller, app.view
    c.set_compare("moore", None, agents=3)
    app.refresh()
    centres = view.compare.centres

    def cell(pt) -> int:
        return int(np.argmin(np.hypot(*(centres[:, :2] - np.asarray(pt)[:2]).T)))

    shown_p = shown_r = 0
    for _ in range(400):
        s = c.snapshot()
        cmp = s.compare
        assert len(view.team_b.targets) == len(cmp.agents) - 1 == 2
        visited = np.asarray(cmp.visit_count) > 0
        for i, tr in enumerate(view.team_b.targets):
            a = cmp.agents[i + 1]
            assert tuple(int(v) for v in np.asarray(tr.target.colors).reshape(-1, 3)[0]) \
                == TARGET_B_RGB
            p = None if tr.target_at is None else cell(tr.target_at)
            assert p == a.target, (s.clock, i)
            shown_p += p is not None
            if tr.route_shown:
                shown_r += 1
                pts = np.asarray(tr.route.points).reshape(-1, 3)
                r = []
                for v in map(cell, pts):
                    if not r or r[-1] != v:
                        r.append(v)
                assert r[-1] == p and visited[r[:-1]].all(), (s.clock, i, r)
                assert int(a.current) in r[:-2], (s.clock, i, r, a.current)
        if s.finished and cmp.finished:
            break
        c.step(1)
        app.refresh()
    assert shown_p > 10 and shown_r > 3, (shown_p, shown_r)
