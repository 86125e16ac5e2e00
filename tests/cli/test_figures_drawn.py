"""Issue 22 §6, what the CLI draws: ``figure``'s numbers clear of the path, its colours the
viewer's (the recording's too) with obstacle swatches in the legend; ``plot`` a grid of
panels with one legend outside them and series a reader tells apart."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from helpers import ROOT

pytest.importorskip("matplotlib")

from app.cli.figures import run_figure, sweep_figure  # noqa: E402
from app.scene.colour_vision import closest_pair  # noqa: E402
from app.scene.palette import (AGENT_COLOURS, AGENT_RGB, DETECTED, PALETTE,  # noqa: E402
                               PATH_RGB, START_RGB, TRUTH)
from sfc_core.run import run_agents, run_scenario  # noqa: E402
from sfc_core.scenario import load_scenario  # noqa: E402

EX1 = ROOT / "static_scenarios" / "example1.json"


def _rgb(colour) -> tuple[int, int, int]:
    from matplotlib.colors import to_rgb

    return tuple(int(round(255 * c)) for c in to_rgb(colour))


def _close(fig) -> None:
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_figure_numbers_are_clear_of_the_path() -> None:
    """No point of the drawn path (its line's width included) falls in any number's box."""
    fig = run_figure(run_scenario(load_scenario(EX1)), numbers=True)
    try:
        fig.canvas.draw()
        ax = fig.axes[0]
        renderer = fig.canvas.get_renderer()
        path_line = next(ln for ln in ax.lines if ln.get_label() == "modified path")
        xy = np.asarray(path_line.get_xydata(), float)
        dense = np.concatenate([np.linspace(a, b, 40) for a, b in zip(xy[:-1], xy[1:])])
        pts = ax.transData.transform(dense)
        half = path_line.get_linewidth() * fig.dpi / 72 / 2
        numbers = [t for t in ax.texts if t.get_text().isdigit()]
        assert len(numbers) == 64
        struck = []
        for t in numbers:
            box = t.get_window_extent(renderer)
            inside = ((pts[:, 0] > box.x0 - half) & (pts[:, 0] < box.x1 + half)
                      & (pts[:, 1] > box.y0 - half) & (pts[:, 1] < box.y1 + half))
            if inside.any():
                struck.append(t.get_text())
        assert struck == [], f"the path strikes through {struck}"
    finally:
        _close(fig)


def test_figure_has_the_viewers_colours_and_obstacle_swatches() -> None:
    from matplotlib.patches import Rectangle

    result = run_scenario(load_scenario(EX1))
    fig = run_figure(result, numbers=False)
    try:
        ax = fig.axes[0]
        lines = {ln.get_label(): ln for ln in ax.lines}
        assert _rgb(lines["modified path"].get_color()) == PATH_RGB
        assert _rgb(lines["start"].get_color()) == START_RGB
        cells = {_rgb(p.get_facecolor()) for p in ax.patches if isinstance(p, Rectangle)}
        assert tuple(PALETTE[DETECTED]) in cells and tuple(PALETTE[TRUTH]) in cells
        legend = ax.get_legend()
        texts = [t.get_text() for t in legend.get_texts()]
        assert "detected obstacle (O)" in texts and "blocked, never sensed" in texts
        swatch = legend.legend_handles[texts.index("detected obstacle (O)")]
        assert _rgb(swatch.get_facecolor()) == tuple(PALETTE[DETECTED])
        end = legend.legend_handles[texts.index("agent at the end")]
        assert _rgb(end.get_color()) == AGENT_RGB
    finally:
        _close(fig)
    # several agents: each in the viewer's colour for it
    team = run_agents(load_scenario(EX1), agents=3)
    fig = run_figure(team, numbers=False)
    try:
        lines = {ln.get_label(): ln for ln in fig.axes[0].lines}
        for i in range(3):
            assert _rgb(lines[f"agent {i}"].get_color()) == AGENT_COLOURS[i]
    finally:
        _close(fig)


def test_the_recording_draws_in_the_viewers_palette() -> None:
    from app.pipeline.record import AGENT_I, PATH_I, REC_PALETTE, START_I

    assert tuple(REC_PALETTE[PATH_I]) == PATH_RGB
    assert tuple(REC_PALETTE[AGENT_I]) == AGENT_RGB
    assert tuple(REC_PALETTE[START_I]) == START_RGB
    assert (REC_PALETTE[: len(PALETTE)] == PALETTE).all()


def _sweep_rows() -> list[dict]:
    """A sweep's rows: five curves x three strategies on two sizes x two clusterings (four
    panels of 15 series), made up (the figure is what is tested, not the planner)."""
    rows = []
    rng = np.random.default_rng(0)
    for side in (8, 16):
        for clus in (0.0, 0.5):
            for curve in ("hilbert", "moore", "peano", "zorder", "boustrophedon"):
                for strategy in ("paper", "nearest", "ba-star"):
                    for frac in (0.0, 0.1, 0.2):
                        for _ in range(2):
                            rows.append({"side": side, "iteration": 3 if side == 8 else 4,
                                         "clustering": clus, "curve": curve,
                                         "strategy": strategy, "blocked_fraction": frac,
                                         "cells": side * side, "error": "",
                                         "revisits": float(rng.integers(0, 50))})
    return rows


def test_plot_is_a_grid_of_panels_with_one_legend_outside() -> None:
    fig = sweep_figure(_sweep_rows(), "revisits", "fraction")
    try:
        fig.canvas.draw()
        shown = [ax for ax in fig.axes if ax.get_visible()]
        assert len(shown) == 4
        rows = {round(ax.get_position().y0, 3) for ax in shown}
        assert len(rows) >= 2, "the panels are one strip"
        assert all(ax.get_legend() is None for ax in shown), "a legend inside a panel"
        assert len(fig.legends) == 1
        renderer = fig.canvas.get_renderer()
        legend_box = fig.legends[0].get_window_extent(renderer)
        for ax in shown:
            assert not legend_box.overlaps(ax.get_window_extent(renderer))
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert len(labels) == len(set(labels)) == 15
        # the curves' colours apart (CIE76 >= 20), each strategy its own line and marker
        lines = fig.legends[0].legend_handles
        colours = sorted({_rgb(h.get_color()) for h in lines})
        assert len(colours) == 5 and closest_pair(colours)[0] >= 20
        looks = {(_rgb(h.get_color()), h.get_linestyle(), h.get_marker()) for h in lines}
        assert len(looks) == 15
        assert len({(h.get_linestyle(), h.get_marker()) for h in lines}) == 3
    finally:
        _close(fig)


def test_plot_cli_writes_the_grid(tmp_path) -> None:
    from helpers import run_cli

    path = tmp_path / "r.csv"
    rows = _sweep_rows()
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    done = run_cli("plot", str(path), "-o", str(tmp_path / "p.png"), "--metric", "revisits")
    assert done.returncode == 0, done.stderr
    from PIL import Image

    w, h = Image.open(tmp_path / "p.png").size
    assert h > 0.45 * w, f"{w} x {h}: a strip"  # a 2 x 2 grid with its legend, not 2200 x 420


@pytest.mark.screenshots
def test_the_readmes_figure_and_plot(tmp_path) -> None:
    """The README's pictures of ``figure`` and ``plot``, made here: into docs/screenshots
    with ``SFC_DOCS_SHOTS=1`` (``make screenshots``), else into a temporary folder."""
    import os

    from app.cli.figures import draw_run

    out = (ROOT / "docs" / "screenshots" if os.environ.get("SFC_DOCS_SHOTS") == "1"
           else tmp_path)
    out.mkdir(parents=True, exist_ok=True)
    from sfc_core.experiments.sweep import COLUMNS, SweepSpec, run_sweep

    fig = draw_run(run_scenario(load_scenario(EX1)), out / "figure_example1.png", numbers=True)
    # a real sweep: four curves, three strategies, two sizes, two clusterings
    rows = run_sweep(SweepSpec(curves=("hilbert", "moore", "zorder", "boustrophedon"),
                               strategies=("paper", "nearest", "ba-star"), iterations=(3, 4),
                               blocked=(0.0, 0.1, 0.2), clusterings=(0.0, 0.6), runs=3,
                               seed=1), workers=1)
    path = tmp_path / "r.csv"
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    from app.cli.figures import plot_sweep

    plot = plot_sweep(path, out / "plot_grid.png", metric="revisits")
    from PIL import Image

    for png, width in ((fig, 520), (plot, 900)):  # small for the README (under 1 MB in all)
        im = Image.open(png).convert("RGB")
        im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
        im.quantize(colors=256, method=Image.Quantize.FASTOCTREE).save(png, optimize=True)
    assert fig.stat().st_size > 10_000 and plot.stat().st_size > 10_000
