"""Tight spaces and the sensing radius in the viewer: the controller's refine (the table of
``sfc_core.experiments.refine.refine``, then the iteration where the sealed area first reached its
minimum), Eq. (1)'s suggestions, and the panel's Refine folder, Sensing folder and sensing
disc, driven through the real viser server (view + panel, no browser)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.session import Controller, UserError, refined_iteration
from sfc_core.experiments.refine import refine
from sfc_core.scenario import load_scenario, parse_scenario
from sfc_core.sensing import half_diagonal, min_iteration, paper_iteration
from app.scene.markers import point_of

# --------------------------------------------------------------------------- refine


def test_refine_tight_space_opens_the_pocket_at_iteration_4(ctl: Controller) -> None:
    ctl.load_static("tight_space")
    assert ctl.snapshot().metrics["sealed_area"] == pytest.approx(9 / 64)
    rows = ctl.refine(6)
    assert [r["iteration"] for r in rows] == [3, 4, 5]
    assert [r["sealed_area"] for r in rows] == [pytest.approx(9 / 64), 0.0, 0.0]
    assert set(rows[0]) == {"iteration", "cells", "sealed_area", "moves", "coverage",
                            "reachable"}
    # exactly sfc_core.experiments.refine.refine on the file
    ref = refine(load_scenario(ctl.static_dir / "tight_space.json"), 6)
    assert rows == [r.as_dict() for r in ref]
    s = ctl.snapshot()
    assert (s.iteration, s.side, s.t) == (4, 16, 0)
    assert s.metrics["sealed_area"] == 0.0
    # the shapes came along: the map at 4 is the scenario rasterised at 4
    sc = parse_scenario(ctl.scenario_json())
    assert sc.iteration == 4 and len(sc.obstacles.shapes) == 2


def test_refine_annulus_stops_after_two_rows(ctl: Controller) -> None:
    ctl.load_static("annulus")
    rows = ctl.refine(7)
    assert [r["iteration"] for r in rows] == [4, 5]
    assert rows[0]["sealed_area"] == pytest.approx(rows[1]["sealed_area"])
    assert rows[0]["sealed_area"] > 0
    assert ctl.snapshot().iteration == 4  # the minimum was there from the first row


def test_refine_up_to_the_current_iteration_is_one_row_and_no_switch(ctl: Controller) -> None:
    ctl.load_static("tight_space")
    rows = ctl.refine(3)
    assert [r["iteration"] for r in rows] == [3]
    assert ctl.snapshot().iteration == 3


def test_refine_carries_hand_cells_and_uses_the_strategy(ctl: Controller) -> None:
    ctl.load_static("tight_space")
    ctl.toggle_cell(1, 6)  # a hand cell: carried to its four children at iteration 4
    ctl.set_strategy("ba-star")
    before = parse_scenario(ctl.scenario_json())
    rows = ctl.refine(4)
    assert rows == [r.as_dict() for r in refine(before, 4, "ba-star")]
    s = ctl.snapshot()
    assert s.iteration == 4 and s.strategy == "ba-star"
    order = ctl.maps.layout.order  # the hand cell (1, 6) at 3 is cells (2..3, 12..13) at 4
    assert all(s.blocked[order[y, x]] for x in (2, 3) for y in (12, 13))


@pytest.mark.parametrize("bad", [2, 11, 3.5, "5", None, True, float("nan")])
def test_bad_max_iteration_is_a_user_error_naming_refine(ctl: Controller, bad) -> None:
    ctl.load_static("tight_space")
    with pytest.raises(UserError, match=r"^refine: max_iteration"):
        ctl.refine(bad)
    assert ctl.snapshot().iteration == 3


def test_refined_iteration_takes_the_first_minimum() -> None:
    rows = [{"iteration": k, "sealed_area": a} for k, a in [(3, 0.2), (4, 0.1), (5, 0.1)]]
    assert refined_iteration(rows) == 4
    with pytest.raises(UserError, match="^refine"):
        refined_iteration([])


# --------------------------------------------------------------------------- Eq. (1)


@pytest.mark.parametrize("side,radius", [(10, 1), (1, 0.05), (5 * math.sqrt(2), 1.0),
                                         (1, 1), (100, 0.3), (3.0, 0.001)])
def test_sensing_suggestion_is_min_iteration(ctl: Controller, side, radius) -> None:
    info = ctl.suggest_iteration(side, radius)
    assert info["least"] == min_iteration(side, radius)
    assert info["paper"] == paper_iteration(side, radius)
    assert info["half_diagonal"] == pytest.approx(half_diagonal(side, info["least"]))
    assert info["iteration"] == min(max(info["least"], 1), 10)
    assert info["clamped"] == (info["iteration"] != info["least"])


def test_sensing_suggestion_on_peano_uses_base_3(ctl: Controller) -> None:
    ctl.set_curve("peano")
    info = ctl.suggest_iteration(1.0, 0.02)
    assert info["base"] == 3 and info["least"] == min_iteration(1.0, 0.02, base=3) == 4
    assert info["paper"] == paper_iteration(1.0, 0.02)


def test_use_suggested_iteration_switches_and_clamps(ctl: Controller) -> None:
    info = ctl.use_suggested_iteration(1, 0.05)
    assert not info["clamped"] and ctl.snapshot().iteration == min_iteration(1, 0.05) == 4
    info = ctl.use_suggested_iteration(1, 1)  # least 0: one cell suffices
    assert info["clamped"] and (info["least"], info["iteration"]) == (0, 1)
    assert ctl.snapshot().iteration == 1
    info = ctl.use_suggested_iteration(1e6, 1e-3)
    assert info["clamped"] and info["iteration"] == 10 and info["least"] > 10


@pytest.mark.parametrize("side,radius,field", [
    (0, 1, "region side L"), (-2, 1, "region side L"), (float("nan"), 1, "region side L"),
    (float("inf"), 1, "region side L"), ("x", 1, "region side L"), (1, 0, "sensing radius s"),
    (1, -0.5, "sensing radius s"), (1, float("inf"), "sensing radius s"),
    (1e300, 1e-300, "sensing radius s")])
def test_bad_sensing_inputs_are_user_errors_naming_the_field(ctl, side, radius, field) -> None:
    with pytest.raises(UserError, match=f"^{field}"):
        ctl.suggest_iteration(side, radius)
    with pytest.raises(UserError, match=f"^{field}"):
        ctl.use_suggested_iteration(side, radius)


# --------------------------------------------------------------------------- server level


def test_panel_refine_shows_the_table_and_switches(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("tight_space")
    app.refresh()
    assert panel.refine_max.value == 6  # min(current + 3, 10)
    assert "| sealed area¹ | 14.1 % of the region |" in panel.metrics_md.content
    panel.refine_max.value = 5
    rows = panel.edit.refine()  # what the button's callback does
    app.refresh()
    assert [r["iteration"] for r in rows] == [3, 4, 5]
    md = panel.refine_md.content
    assert "| iteration | sealed area | moves | coverage |" in md
    assert "| 3 | 14.06 % | 57 | 100.0 % |" in md and "| **4** | 0 % | 273 | 100.0 % |" in md
    assert "iteration 4" in md and "no sealed area left" in md
    assert c.snapshot().iteration == 4 and panel.iteration.value == 4
    assert "hilbert iteration 4 (16×16)" in panel.status.content
    assert "| sealed area¹ | 0 % of the region |" in panel.metrics_md.content
    assert panel.refine_max.value == 7 and panel.refine_max.min == 4  # follows the iteration
    assert not panel.btn_refine.disabled


def test_panel_refine_bad_input_is_a_notification(app) -> None:
    c, panel = app.controller, app.panel
    c.load_static("tight_space")
    app.refresh()
    panel.refine_max.value = 99
    panel.guard("Refine", panel.edit.refine, None)
    assert panel.errors[-1].startswith("Refine: refine: max_iteration 99 is outside 3..10")
    assert c.snapshot().iteration == 3 and panel.refine_md.content == ""
    assert not panel.btn_refine.disabled


def test_panel_sensing_suggestion_and_use(app) -> None:
    c, panel = app.controller, app.panel
    app.refresh()
    assert "Suggested least iteration: **3**" in panel.sense_md.content  # L = 10, s = 1
    panel.sense_side.value = 5 * math.sqrt(2)
    panel.sense_radius.value = 1.0
    info = panel.edit.apply_sensing()
    assert info["least"] == 3 and info["paper"] == 2
    md = panel.sense_md.content
    assert "Suggested least iteration: **3**" in md and "as printed (L for A): **2**" in md
    assert "They differ" in md and "too coarse" in md
    panel.sense_side.value, panel.sense_radius.value = 1.0, 0.05
    panel.edit.use_suggested(None)
    app.refresh()
    assert c.snapshot().iteration == 4 and panel.iteration.value == 4
    # clamped: a notification (not an error), the iteration at the curve's end
    panel.sense_side.value, panel.sense_radius.value = 1.0, 2.0
    panel.guard("Use suggested iteration", lambda: panel.edit.use_suggested(None), None)
    assert c.snapshot().iteration == 1 and not panel.errors
    assert "takes 1" in panel.sense_md.content
    # the curve's base: peano's text follows a curve change
    c.set_curve("peano")
    panel.sense_side.value, panel.sense_radius.value = 1.0, 0.02
    panel.edit.apply_sensing()
    assert "Suggested least iteration: **4** (cells 3^4" in panel.sense_md.content


@pytest.mark.parametrize("field,value,name", [("sense_side", 0.0, "region side L"),
                                              ("sense_side", -3.0, "region side L"),
                                              ("sense_radius", float("nan"), "sensing radius s"),
                                              ("sense_radius", float("inf"), "sensing radius s"),
                                              ("sense_radius", -1.0, "sensing radius s")])
def test_panel_bad_sensing_input_is_a_notification_naming_the_field(app, field, value,
                                                                    name) -> None:
    panel = app.panel
    getattr(panel, field).value = value
    panel.guard("Sensing radius", panel.edit.apply_sensing, None)
    assert panel.errors[-1].startswith(f"Sensing radius: {name}")
    panel.guard("Use suggested iteration", lambda: panel.edit.use_suggested(None), None)
    assert panel.errors[-1].startswith(f"Use suggested iteration: {name}")
    assert app.controller.snapshot().iteration == 3


def test_sensing_disc_follows_the_agent(app) -> None:
    from app.scene.geometry import WORLD

    c, view, panel = app.controller, app.view, app.panel
    c.load_static("example1")
    app.refresh()
    assert view.sensing_disc is None or not view.sensing_disc.visible
    panel.sense_side.value, panel.sense_radius.value = 10.0, 1.0
    panel.sense_disc.value = True
    panel.edit.apply_sensing()  # what the checkbox's callback does
    app.refresh()
    disc = view.sensing_disc
    assert disc is not None and disc.visible
    # radius s in scene units: the region of side L is the grid, WORLD scene units a side
    pts = np.asarray(disc.points, float).reshape(-1, 3)
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 1.0 / 10.0 * WORLD, atol=1e-4)
    assert view.sensing_radius == pytest.approx(WORLD / 10)

    def agent_xy():
        s = c.snapshot()
        x, y = s.cells[s.current]
        return ((x + 0.5) * WORLD / s.side, (y + 0.5) * WORLD / s.side)

    np.testing.assert_allclose(disc.position[:2], agent_xy(), atol=1e-6)
    np.testing.assert_allclose(disc.position[:2], point_of(view.agent)[:2], atol=1e-6)
    before = tuple(disc.position)
    c.step(1)
    app.refresh()
    assert c.snapshot().current != 0
    assert tuple(disc.position) != before
    np.testing.assert_allclose(disc.position[:2], agent_xy(), atol=1e-6)
    # moving costs a pose update, not the circle again
    view.traffic.reset()
    c.step(3)
    app.refresh()
    assert view.traffic.bytes.get("sensing", 0) < 200
    np.testing.assert_allclose(disc.position[:2], agent_xy(), atol=1e-6)
    # a new radius re-sends the circle; a new grid keeps it on the agent
    panel.sense_radius.value = 2.5
    panel.edit.apply_sensing()
    c.set_iteration(5)
    app.refresh()
    pts = np.asarray(disc.points, float).reshape(-1, 3)
    assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.25 * WORLD, atol=1e-4)
    np.testing.assert_allclose(disc.position[:2], agent_xy(), atol=1e-6)
    # off: hidden
    panel.sense_disc.value = False
    panel.edit.apply_sensing()
    app.refresh()
    assert not disc.visible
