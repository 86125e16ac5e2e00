"""Issue 22 §3, one agent colour scheme: every role drawn over the cells has its own colour,
the first four agents are told apart with deuteranopia too, and what the scene really draws
(a lone agent in every mode, four agents, the movers, Compare's run B) follows it."""

from __future__ import annotations

import itertools

import numpy as np

from app.scene.colour_vision import closest_pair, delta_e, lab
from app.scene.palette import (AGENT_COLOURS, AGENT_RGB, COMPARE_RGB, MOVER_RGB, PALETTE,
                               PATH_RGB, ROLE_COLOURS, VISIT0, FRONTIER, DETECTED, FREE, TRUTH,
                               HEAT)

APART = 20.0  # CIE76: clearly two colours on a projector (2.3 is just noticeable)


def test_the_deuteranopia_simulation_is_machados() -> None:
    # Pure red and green collapse to two yellowish browns of about the lightness of their
    # luminance; blue stays blue: Machado et al. (2009) at severity 1.
    red, green = lab([(255, 0, 0)], deuteranopia=True)[0], lab([(0, 255, 0)],
                                                               deuteranopia=True)[0]
    assert abs(red[1]) < 15 and abs(green[1]) < 15  # little red-green left on a*
    assert red[2] > 40 and green[2] > 40  # both yellow
    assert delta_e((0, 0, 0), (255, 255, 255), deuteranopia=True) > 99
    assert delta_e((0, 0, 255), (0, 0, 255), deuteranopia=True) == 0
    assert delta_e((0xE6, 0x39, 0x46), (0x2B, 0x93, 0x48)) > 50  # red vs green ...
    assert delta_e((0xE6, 0x39, 0x46), (0x2B, 0x93, 0x48), deuteranopia=True) < 35  # ... less


def test_no_two_roles_share_a_colour() -> None:
    d, i, j = closest_pair(list(ROLE_COLOURS.values()))
    names = list(ROLE_COLOURS)
    assert d >= APART, f"{names[i]} and {names[j]} look alike (Delta E {d:.1f})"


def test_the_first_four_agents_are_apart_with_deuteranopia() -> None:
    four = AGENT_COLOURS[:4]
    d, i, j = closest_pair(four, deuteranopia=True)
    assert d >= APART, f"agents {i} and {j}: Delta E {d:.1f} with deuteranopia"
    # ... and from the movers and Compare's run B, which are drawn with them
    for a, other in itertools.product(four, (MOVER_RGB, COMPARE_RGB)):
        assert delta_e(a, other, deuteranopia=True) >= APART / 2, (a, other)


def test_agents_stand_out_from_every_cell_state() -> None:
    cells = [PALETTE[k] for k in (FREE, TRUTH, DETECTED, FRONTIER)] + \
        [PALETTE[VISIT0 + h] for h in range(HEAT)]
    for i, a in enumerate(AGENT_COLOURS[:4]):
        d = min(delta_e(a, c) for c in cells)
        assert d >= APART, f"agent {i} is too near a cell state (Delta E {d:.1f})"
    # every agent, the sixteen, is apart from every other
    assert closest_pair(AGENT_COLOURS)[0] >= APART


def test_a_lone_agent_is_agent_zero() -> None:
    assert AGENT_RGB == PATH_RGB == AGENT_COLOURS[0]


def _rgb(handle) -> tuple[int, int, int]:
    c = np.asarray(handle.colors).reshape(-1, 3)[0]
    return tuple(int(v) for v in c)


def test_the_scene_draws_each_role_in_its_colour(app) -> None:
    """What the nodes really carry: the lone agent is one colour in the classic run and on a
    changing map; four agents, the movers and Compare's run B are all apart."""
    c, view = app.controller, app.view
    c.load_static("example1")
    c.step(5)
    app.refresh()
    lone_classic = _rgb(view.markers.agent)
    assert view.markers.agent.visible
    c.load_static("door")
    c.step(5)
    app.refresh()
    assert view.team.markers and len(view.team.markers) == 1
    lone_changing = _rgb(view.team.markers[0])
    assert lone_classic == lone_changing == tuple(view.team.layers[0].style["color"])

    c.load_static("crossing_movers")
    c.set_agents(4)
    # B with one agent against A's four: B on another curve would run a changing map static,
    # which Compare refuses (issue 26)
    c.set_compare(agents=1)
    c.step(30)
    app.refresh()
    shown = {f"agent {i}": _rgb(m) for i, m in enumerate(view.team.markers)}
    assert len(shown) == 4
    shown["movers"] = _rgb(view.dynamic.movers)
    assert view.agent_b.visible, "run B's agent is not drawn"
    shown["compare: run B"] = _rgb(view.agent_b)
    pr = view.compare.p_r
    for _ in range(30):  # B's lone agent on the shared clock marks p only on a detour
        if pr.target_at is not None:
            break
        c.step(1)
        app.refresh()
    assert pr.target_at is not None, "run B's target p is not drawn"
    shown["compare: run B's target p and route R"] = _rgb(pr.target)
    shown["start"] = _rgb(view.markers.start)
    names = list(shown)
    d, i, j = closest_pair(list(shown.values()))
    assert d >= APART, f"on screen, {names[i]} and {names[j]} look alike (Delta E {d:.1f})"


def test_run_bs_agents_are_apart_in_bs_greens() -> None:
    from app.scene.palette import COMPARE_AGENT_COLOURS

    b = COMPARE_AGENT_COLOURS
    assert b[0] == COMPARE_RGB
    for deut in (False, True):
        d, i, j = closest_pair(b, deuteranopia=deut)
        assert d >= APART, f"B's agents {i} and {j}: Delta E {d:.1f} (deuteranopia {deut})"
    cells = [PALETTE[k] for k in (FREE, TRUTH, DETECTED, FRONTIER)] + \
        [PALETTE[VISIT0 + h] for h in range(HEAT)]
    for i, c in enumerate(b):
        assert min(delta_e(c, x) for x in cells) >= APART, f"B's agent {i} near a cell state"
        for a in AGENT_COLOURS[:4]:
            assert delta_e(c, a) >= APART and delta_e(c, a, deuteranopia=True) >= APART / 2, \
                (i, a)


def test_compare_draws_each_of_bs_agents_in_its_own_colour(app) -> None:
    """Four agents against run B's three, side by side: every marker on screen (A's four,
    B's three, the start, both targets) is a colour of its own, B's agents in B's greens,
    and B's segments tinted in B's agents' tints (B's three were one deep green, tinted
    with A's agents' tints)."""
    from app.scene.palette import COMPARE_AGENT_COLOURS, tint_b

    c, view = app.controller, app.view
    c.load_static("example1")
    c.set_agents(4)
    c.set_compare("moore", None, agents=3)
    c.step(4)
    app.refresh()
    shown = {f"agent {i}": _rgb(m) for i, m in enumerate(view.team.markers)}
    assert len(shown) == 4
    assert view.agent_b.visible and len(view.team_b.markers) == 2
    shown["B's agent 0"] = _rgb(view.agent_b)
    shown.update({f"B's agent {i + 1}": _rgb(m) for i, m in enumerate(view.team_b.markers)})
    assert [shown[f"B's agent {i}"] for i in range(3)] == COMPARE_AGENT_COLOURS[:3]
    shown["start"] = _rgb(view.markers.start)
    names = list(shown)
    d, i, j = closest_pair(list(shown.values()))
    assert d >= APART, f"on screen, {names[i]} and {names[j]} look alike (Delta E {d:.1f})"
    states = np.asarray(view.compare_grid.states)
    assert {tint_b(i) for i in range(3)} <= set(states.tolist()), "B's segments not tinted B's"
    # B's grid has its start marked too, on B's start cell (it had none)
    start_b = view.compare.start
    assert start_b is not None and _rgb(start_b) == _rgb(view.markers.start)
    cmp = c.snapshot().compare
    np.testing.assert_allclose(np.asarray(start_b.points).reshape(-1, 3)[0, :2],
                               view.compare.centres[int(cmp.start), :2], atol=1e-5)
