"""The trajectory methods against closed forms: arc's fillets and fallbacks, Dubins words
against circle-tangent geometry, Reeds-Shepp, the spline's curvature bound, and certify's
numbers on hand-made cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sfc_core.run import run_blocked
from sfc_core.trajectory import certify, smooth, smooth_run
from sfc_core.trajectory.dubins import WORDS, dubins_join, dubins_words, reeds_shepp_join


def centres(*cells):
    return np.array(cells, dtype=float) + 0.5


def length(join) -> float:
    return sum(ln for _, ln, _ in join)


# -- arc ------------------------------------------------------------------------------------
def test_a_quarter_turn_is_a_quarter_circle_tangent_to_both_legs():
    t = smooth(centres((0, 0), (1, 0), (1, 1)), turning_radius=0.5)
    s = t.samples
    assert s[-1, 4] == pytest.approx(0.5 + math.pi / 4 + 0.5)
    on_arc = s[:, 3] != 0
    # every arc sample is r from the corner's inner point (1, 1) ... a quarter circle
    d = np.hypot(s[on_arc, 0] - 1.0, s[on_arc, 1] - 1.0)
    assert np.allclose(d, 0.5)
    assert s[-1, 2] == pytest.approx(math.pi / 2) and not t.fallbacks


def test_a_u_turn_is_a_semicircle_at_half_a_cell_and_two_arcs_below():
    path = centres((0, 0), (1, 0), (1, 1), (0, 1))
    half = smooth(path, turning_radius=0.5).samples
    curved = half[half[:, 3] != 0]
    assert np.allclose(np.hypot(curved[:, 0] - 1.0, curved[:, 1] - 1.0), 0.5)  # one circle
    assert curved[-1, 4] - curved[0, 4] == pytest.approx(math.pi * 0.5, abs=0.06)
    small = smooth(path, turning_radius=0.25).samples
    straight_between = (small[:, 3] == 0) & (np.abs(small[:, 0] - 1.5) < 1e-9)
    assert straight_between.any()  # the middle leg keeps a straight between the two arcs
    assert small[-1, 4] == pytest.approx(3 - 4 * 0.25 + 2 * math.pi / 2 * 0.25)


def test_a_reversal_falls_back_and_revisit_legs_are_kept():
    path = centres((0, 0), (1, 0), (2, 0), (1, 0), (1, 1))
    pivot = smooth(path, fallback="pivot")
    assert [(f.index, f.kind) for f in pivot.fallbacks] == [(2, "pivot")]
    f = pivot.fallbacks[0]
    assert pivot.samples[f.stop, 2] - pivot.samples[f.sample, 2] == pytest.approx(math.pi)
    assert np.allclose(pivot.samples[f.sample:f.stop + 1, :2], [2.5, 0.5])
    three = smooth(path, turning_radius=0.5, fallback="three_point")
    g = three.fallbacks[0]
    assert g.kind == "three_point" and (three.gear[g.sample:g.stop] == -1).any()
    # it stays inside the reversal's cell [2, 3] x [0, 1]
    box = three.samples[g.sample:g.stop + 1, :2]
    assert box[:, 0].min() >= 2 - 1e-9 and box[:, 0].max() <= 3 + 1e-9
    assert box[:, 1].min() >= -1e-9 and box[:, 1].max() <= 1 + 1e-9
    # the revisited leg back to (1, 0) is driven, not cut
    assert np.any(np.hypot(pivot.samples[:, 0] - 1.5, pivot.samples[:, 1] - 0.5) < 1e-9)


@pytest.mark.parametrize("bad,field", [(dict(turning_radius=0.6), "turning_radius"),
                                       (dict(turning_radius=-1), "turning_radius"),
                                       (dict(method="dubins", turning_radius=0.5),
                                        "turning_radius"),
                                       (dict(spacing=0.1), "spacing"),
                                       (dict(method="bezier"), "method"),
                                       (dict(fallback="hop"), "fallback")])
def test_bad_values_name_their_field(bad, field):
    with pytest.raises(ValueError, match=f"^{field}:"):
        smooth(centres((0, 0), (1, 0)), **bad)


# -- dubins ---------------------------------------------------------------------------------
def tangent_lengths(goal, r):
    """LSL and RSR lengths from circle geometry: the outer tangent between the two left (or
    right) circles, plus the two arcs."""
    gx, gy, gth = goal
    out = {}
    for name, side in (("LSL", 1), ("RSR", -1)):
        c1 = np.array([0.0, side * r])
        c2 = np.array([gx - side * r * math.sin(gth), gy + side * r * math.cos(gth)])
        v = c2 - c1
        psi = math.atan2(v[1], v[0])
        a1 = (side * (psi - 0.0)) % (2 * math.pi)
        a2 = (side * (gth - psi)) % (2 * math.pi)
        out[name] = r * (a1 + a2) + float(np.hypot(*v))
    return out


def test_lsl_and_rsr_match_the_tangent_construction():
    rng = np.random.default_rng(3)
    for _ in range(300):
        goal = (*rng.uniform(-6, 6, 2), rng.uniform(-math.pi, math.pi))
        r = rng.uniform(0.6, 2.0)
        d = math.hypot(goal[0], goal[1])
        th = math.atan2(goal[1], goal[0])
        words = dubins_words(d / r, (-th) % (2 * math.pi), (goal[2] - th) % (2 * math.pi))
        expect = tangent_lengths(goal, r)
        for name in ("LSL", "RSR"):
            assert r * sum(words[name]) == pytest.approx(expect[name], abs=1e-9)


def test_the_shortest_dubins_word_is_no_longer_than_any_other_and_lands():
    rng = np.random.default_rng(4)
    for _ in range(300):
        goal = (*rng.uniform(-4, 4, 2), rng.uniform(-math.pi, math.pi))
        join = dubins_join(goal, 1.0)
        d = math.hypot(goal[0], goal[1])
        th = math.atan2(goal[1], goal[0])
        words = dubins_words(d, (-th) % (2 * math.pi), (goal[2] - th) % (2 * math.pi))
        assert len(words) >= 2 and set(words) <= set(WORDS)
        assert length(join) == pytest.approx(min(sum(w) for w in words.values()), abs=1e-9)
        assert length(join) >= d - 1e-9
        # forward only, curvature at most 1/R
        assert all(g == 1 and abs(k) <= 1.0 + 1e-12 for k, _, g in join)


def test_dubins_closed_forms():
    assert length(dubins_join((5.0, 0.0, 0.0), 1.0)) == pytest.approx(5.0)
    # a semicircle to the left: (0, 2R) facing back
    assert length(dubins_join((0.0, 2.0, math.pi), 1.0)) == pytest.approx(math.pi)
    # a quarter circle then a straight: L(pi/2) S(3)
    assert length(dubins_join((1.0, 4.0, math.pi / 2), 1.0)) == pytest.approx(math.pi / 2 + 3)


def test_reeds_shepp_backs_up_and_is_never_longer_than_dubins():
    back = reeds_shepp_join((-2.0, 0.0, 0.0), 1.0)
    assert length(back) == pytest.approx(2.0) and all(g == -1 for _, _, g in back)
    rng = np.random.default_rng(5)
    for _ in range(50):
        goal = (*rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi))
        assert length(reeds_shepp_join(goal, 1.0)) <= length(dubins_join(goal, 1.0)) + 1e-9


def test_dubins_trajectory_faces_each_waypoints_outgoing_leg():
    path = centres((0, 0), (1, 0), (1, 1), (2, 1), (3, 1))
    t = smooth(path, method="dubins", turning_radius=1.0)
    s = t.samples
    for i, (x, y) in enumerate(path[:-1]):
        hit = np.flatnonzero(np.hypot(s[:, 0] - x, s[:, 1] - y) < 1e-9)
        assert len(hit)
        d = path[i + 1] - path[i]
        want = math.atan2(d[1], d[0])
        assert any(abs(math.remainder(s[h, 2] - want, 2 * math.pi)) < 1e-9 for h in hit)
    assert np.abs(s[:, 3]).max() == pytest.approx(1.0)


# -- spline ---------------------------------------------------------------------------------
def test_spline_keeps_its_curvature_bound_at_every_sample():
    rng = np.random.default_rng(6)
    blocked = rng.random(64) < 0.2
    blocked[0] = False
    run = run_blocked("hilbert", 3, blocked, 0)
    for r in (0.5, 1.0):
        (t, c), = smooth_run(run, method="spline", turning_radius=r)
        assert c.max_curvature <= 1 / r + 1e-9
        assert not [v for v in c.violations if v.kind == "curvature"]
        assert np.all(np.diff(t.samples[:, 4]) <= 0.05 + 1e-12)


# -- certify --------------------------------------------------------------------------------
def test_certify_counts_clearance_coverage_and_time():
    path = centres((0, 0), (1, 0), (1, 1))
    t = smooth(path, turning_radius=0.5)
    c = certify(t, detected_xy=np.array([[0, 1]]), truth_xy=np.array([[0, 1], [2, 2]]),
                free_xy=np.array([[0, 0], [1, 0], [1, 1]]), robot_radius=0.25,
                turning_radius=0.5, speed=2.0, turn_rate=1.0, side=(3, 3))
    # the arc's closest approach to cell (0, 1) is its midpoint, r from the corner (1, 1)
    assert c.min_clearance_detected == pytest.approx(0.5 - 0.0, abs=1e-3)
    assert c.coverage_loss == 0 and c.fallbacks == 0 and not c.violations
    # at 2 cells/s the straights take 0.25 s each; the arc turns pi/2 at 1 rad/s at least
    assert c.time == pytest.approx(0.25 + 0.25 + max(math.pi / 4 / 2, math.pi / 2), rel=1e-6)
    tight = certify(t, detected_xy=np.zeros((0, 2)), truth_xy=np.array([[0, 1]]),
                    free_xy=np.array([[0, 0]]), robot_radius=0.6, turning_radius=1.0)
    kinds = {v.kind for v in tight.violations}
    assert {"curvature", "clearance_truth"} <= kinds
    assert tight.min_clearance_detected == math.inf
    worst = [v for v in tight.violations if v.kind == "curvature"][0]
    assert t.samples[worst.sample, 3] == pytest.approx(2.0)


def test_coverage_loss_counts_corner_cells_a_thin_robot_misses():
    path = centres((0, 0), (1, 0), (1, 1))
    t = smooth(path, turning_radius=0.5)
    free = np.array([[0, 0], [1, 0], [1, 1]])
    # the arc passes sqrt(2)/2 - 1/2 = 0.207 from the corner cell's centre
    lose = certify(t, detected_xy=np.zeros((0, 2)), truth_xy=np.zeros((0, 2)), free_xy=free,
                   robot_radius=0.2, turning_radius=0.5)
    keep = certify(t, detected_xy=np.zeros((0, 2)), truth_xy=np.zeros((0, 2)), free_xy=free,
                   robot_radius=0.21, turning_radius=0.5)
    assert (lose.coverage_loss, keep.coverage_loss) == (1, 0)


def test_a_team_gets_one_trajectory_per_agent():
    from sfc_core.scenario import load_scenario
    from sfc_core.run import run_scenario
    from helpers import ROOT

    sc = load_scenario(ROOT / "static_scenarios" / "example1.json")
    team = run_scenario(sc, agents=3)
    pairs = smooth_run(team)
    assert len(pairs) == 3
    for i, (t, _) in enumerate(pairs):
        start = team.graph.cells[team.planner.path(i)[0]] + 0.5
        assert np.allclose(t.samples[0, :2], start)
