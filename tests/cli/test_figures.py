"""``sfc-viewer figure`` and ``plot``: valid SVG and PNG files, and clear refusals."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, run_cli

pytest.importorskip("matplotlib")

from app.cli.figures import draw_run, plot_sweep  # noqa: E402
from sfc_core.experiments.sweep import SweepSpec  # noqa: E402
from sfc_core.run import run_scenario  # noqa: E402
from sfc_core.scenario import load_scenario  # noqa: E402

STATIC = sorted((ROOT / "static_scenarios").glob("*.json"))


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def svg_root(path: Path):
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    return root


@pytest.mark.parametrize("scenario", STATIC, ids=[p.stem for p in STATIC])
def test_figure_of_every_static_scenario(scenario, tmp_path):
    result = run_scenario(load_scenario(scenario))
    svg = draw_run(result, tmp_path / "f.svg")
    png = draw_run(result, tmp_path / "f.png")
    root = svg_root(svg)
    # The path and the curve are drawn as SVG paths; the title names the run.
    assert len(root.findall(".//{http://www.w3.org/2000/svg}path")) > 3
    assert result.name.split(":")[0] in svg.read_text()
    w, h = png_size(png)
    assert w >= 400 and h >= 400


def test_figure_cli_with_strategy_and_numbers(tmp_path):
    out = tmp_path / "ex1.svg"
    done = run_cli("figure", str(ROOT / "static_scenarios" / "example1.json"), "-o", str(out),
                   "--strategy", "ba-star", "--numbers")
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert "ba-star: 69 moves" in text  # the title carries the run's own figures
    bad = run_cli("figure", str(ROOT / "static_scenarios" / "example1.json"), "-o",
                  str(tmp_path / "x.gif"))
    assert bad.returncode == 2 and "-o" in bad.stderr and "Traceback" not in bad.stderr


def _number_labels(svg: Path) -> dict[int, tuple[float, float]]:
    """The SVG's text elements that are a bare whole number, with their anchors in px."""
    out: dict[int, tuple[float, float]] = {}
    for el in svg_root(svg).iter("{http://www.w3.org/2000/svg}text"):
        if el.text and el.text.isdigit():
            assert int(el.text) not in out, f"waypoint {el.text} is labelled twice"
            out[int(el.text)] = (float(el.get("x")), float(el.get("y")))
    return out


def test_numbers_label_each_waypoint_in_its_own_cell(tmp_path):
    """matplotlib draws text as glyph paths by default, so the SVG's bytes cannot say which
    numbers are drawn (the digits of the coordinates are there either way); with
    ``svg.fonttype: none`` each label is a <text> element whose string and anchor can be read."""
    import matplotlib

    scenario = str(ROOT / "static_scenarios" / "example1.json")
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        done = run_cli("figure", scenario, "-o", str(tmp_path / "on.svg"), "--numbers")
        plain = run_cli("figure", scenario, "-o", str(tmp_path / "off.svg"), "--no-numbers")
    assert done.returncode == 0 and plain.returncode == 0, done.stderr + plain.stderr
    assert _number_labels(tmp_path / "off.svg") == {}
    labels = _number_labels(tmp_path / "on.svg")
    graph = run_scenario(load_scenario(ROOT / "static_scenarios" / "example1.json")).graph
    assert sorted(labels) == list(range(graph.n))  # 0..63, each once
    # Each label i sits in cell i: one map made of the axes' scale and offset (x to the
    # right, y flipped: SVG's y runs down; no turn, no mirror) takes every cell's centre to
    # its label's anchor, to a fraction of a pixel.  (Hilbert's curve is its own mirror
    # image, so labels drawn in reverse order would fit a mirrored map.)
    centres = graph.centres.astype(float)
    src = np.column_stack([centres, np.ones(graph.n)])
    dst = np.array([labels[i] for i in range(graph.n)])
    fit, *_ = np.linalg.lstsq(src, dst, rcond=None)
    cell_px = fit[0, 0] / np.sqrt(graph.n)
    assert cell_px > 20 and abs(fit[1, 1] + fit[0, 0]) < 0.01 * fit[0, 0]
    assert abs(fit[1, 0]) < 1e-6 * fit[0, 0] and abs(fit[0, 1]) < 1e-6 * fit[0, 0]
    assert np.abs(src @ fit - dst).max() < 0.05 * cell_px


def test_plot_of_a_sweep(tmp_path):
    import csv

    from sfc_core.experiments.sweep import COLUMNS, run_sweep

    rows = run_sweep(SweepSpec(curves=("hilbert", "boustrophedon"), strategies=("paper",),
                               iterations=(3,), blocked=(0.0, 0.1, 0.2), runs=3, seed=2),
                     workers=1)
    results = tmp_path / "r.csv"
    with open(results, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    png = plot_sweep(results, tmp_path / "p.png", metric="revisits")
    assert png_size(png)[0] > 300
    svg_root(plot_sweep(results, tmp_path / "p.svg"))
    with pytest.raises(ValueError, match="--metric: 'nope'"):
        plot_sweep(results, tmp_path / "q.png", metric="nope")
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="results: .* is not a sweep CSV"):
        plot_sweep(tmp_path / "junk.csv", tmp_path / "q.png")
