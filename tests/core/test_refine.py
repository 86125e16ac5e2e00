"""Tight spaces (the paper's Fig. "inv"): a pocket sealed at iteration 3 opens at 4."""

from __future__ import annotations

import json

import pytest
from helpers import ROOT, run_cli

from sfc_core.experiments.refine import refine
from sfc_core.run import run_scenario
from sfc_core.scenario import load_scenario

STATIC = ROOT / "static_scenarios"


def test_tight_space_pocket_opens_at_iteration_4():
    sc = load_scenario(STATIC / "tight_space.json")
    assert sc.iteration == 3
    assert run_scenario(sc).metrics.sealed_area == pytest.approx(9 / 64)  # the 3 x 3 pocket
    rows = refine(sc, max_iteration=6)
    assert [r.iteration for r in rows] == [3, 4, 5]  # stops once it stops falling
    assert rows[0].sealed_area == pytest.approx(9 / 64)
    assert rows[1].sealed_area == 0 and rows[2].sealed_area == 0
    assert rows[1].reachable > rows[0].reachable * 4  # the pocket joined the reachable area
    assert all(r.coverage == 100.0 for r in rows)  # Lemma 1 at every iteration


def test_a_true_enclosure_stays_sealed():
    rows = refine(load_scenario(STATIC / "annulus.json"))
    assert len(rows) == 2 and rows[0].sealed_area == rows[1].sealed_area > 0.1


def test_hand_given_cells_are_carried_over_by_area():
    rows = refine(load_scenario(STATIC / "example1.json"), max_iteration=4)
    # 13 blocked cells of 64 become 52 of 256: the same area, so the same map.
    assert rows[1].cells == 256 and rows[1].reachable == 4 * rows[0].reachable


def test_refine_cli_and_its_limits():
    out = run_cli("refine", str(STATIC / "tight_space.json"), "--json")
    assert out.returncode == 0, out.stderr
    table = json.loads(out.stdout)
    assert [r["iteration"] for r in table][:2] == [3, 4] and table[1]["sealed_area"] == 0
    bad = run_cli("refine", str(STATIC / "tight_space.json"), "--max-iteration", "2")
    assert bad.returncode == 2 and "--max-iteration: 2 is outside 3..10" in bad.stderr


def test_a_mosaic_refines_only_the_regions_that_hold_sealed_area():
    """The tight space scaled into the top-right quadrant, so its pocket sits in the
    square's corner as before: raising that quadrant alone opens it, and the other three keep
    their coarse grids (the paper: raise the iteration locally)."""
    import json

    from sfc_core.scenario import parse_scenario

    tight = json.loads((STATIC / "tight_space.json").read_text())["obstacles"]["shapes"]

    def half(p):
        return [0.5 + p[0] / 2, 0.5 + p[1] / 2]

    shapes = [{"type": "polygon", "points": [half(p) for p in tight[0]["points"]]},
              {"type": "rect", "rect": [0.5 + v / 2 for v in tight[1]["rect"]]}]
    quads = [[0, 0, .5, .5], [0, .5, .5, 1], [.5, .5, 1, 1], [.5, 0, 1, .5]]
    sc = parse_scenario(json.dumps({
        "start": 0, "obstacles": {"shapes": shapes},
        "regions": [{"rect": q, "iteration": 3 if i == 2 else 2} for i, q in enumerate(quads)]}))
    rows = refine(sc)
    assert rows[0].iteration == [2, 2, 3, 2]
    assert rows[0].sealed_area == pytest.approx(9 / 64 / 4)  # the pocket, a quarter scale
    assert rows[1].iteration == [2, 2, 4, 2] and rows[1].sealed_area == 0
    assert len(rows) == 2  # nothing sealed is left to refine
    assert rows[1].coverage == 100.0
