"""``sfc-viewer figure`` and ``plot``: valid SVG and PNG files, and clear refusals."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from pathlib import Path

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
    if load_scenario(scenario).cells().shape[1] == 3:
        pytest.skip("a figure is drawn of a 2D run only; `figure` refuses a 3D scenario by "
                    "name (tests/cli/test_cli_3d.py)")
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
    assert ">63<" in text or "63" in text
    bad = run_cli("figure", str(ROOT / "static_scenarios" / "example1.json"), "-o",
                  str(tmp_path / "x.gif"))
    assert bad.returncode == 2 and "-o" in bad.stderr and "Traceback" not in bad.stderr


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
