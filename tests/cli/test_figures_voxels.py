"""``sfc-viewer figure`` on voxels (issue 26): small multiples of the z layers, read back.

The counts are taken from ``sfc-viewer run --json`` of the same scenario, not from the
figure's code: per layer the visited and detected voxels (each panel's title), the path's
moves within the layer (one stroke each), and where the path leaves a layer upwards or
downwards and arrives from another (one marker each, in the group the SVG names)."""

from __future__ import annotations

import io
import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from helpers import ROOT, run_cli

pytest.importorskip("matplotlib")

SVG = "{http://www.w3.org/2000/svg}"


def run_json(name: str) -> dict:
    r = run_cli("run", str(ROOT / "static_scenarios" / f"{name}.json"), "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def cells_of(group, frame, side: int) -> list[tuple[int, int]]:
    """The cells (x, y) under the markers of an SVG group, placed by the panel's frame (the
    axes' background, a rectangle path)."""
    if group is None:
        return []
    nums = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", frame.get("d"))]
    xs, ys = nums[0::2], nums[1::2]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    out = []
    for u in group.iter(f"{SVG}use"):
        x = (float(u.get("x")) - x0) / (x1 - x0) * side
        y = (y1 - float(u.get("y"))) / (y1 - y0) * side  # SVG's y runs down
        out.append((int(np.floor(x)), int(np.floor(y))))
    return sorted(out)


def expected(doc: dict) -> list[dict]:
    cells = np.asarray(doc["cells"])
    path = np.asarray(doc["path"])
    z = cells[path, 2]
    out = []
    for k in range(int(cells[:, 2].max()) + 1):
        up = (z[:-1] == k) & (z[1:] > k)
        down = (z[:-1] == k) & (z[1:] < k)
        out.append({
            "visited": len({int(v) for v in path if cells[v, 2] == k}),
            "detected": sum(1 for v in doc["detected"] if cells[v, 2] == k),
            "within": int(np.count_nonzero((z[:-1] == k) & (z[1:] == k))),
            "up": int(up.sum()), "down": int(down.sum()),
            "arrive": int(np.count_nonzero((z[1:] == k) & (z[:-1] != k))),
            "at": {"up": sorted(map(tuple, cells[path[:-1][up], :2].tolist())),
                   "down": sorted(map(tuple, cells[path[:-1][down], :2].tolist())),
                   "arrive": sorted(map(tuple, cells[path[1:][(z[1:] == k) & (z[:-1] != k)],
                                                     :2].tolist()))}})
    return out


@pytest.mark.parametrize("name", ["two_floors_3d", "warehouse_3d"])
def test_each_layer_shows_its_visits_detections_moves_and_crossings(name, tmp_path) -> None:
    doc = run_json(name)
    svg, png = tmp_path / f"{name}.svg", tmp_path / f"{name}.png"
    for out in (svg, png):
        r = run_cli("figure", str(ROOT / "static_scenarios" / f"{name}.json"), "-o", str(out))
        assert r.returncode == 0 and r.stderr == f"wrote {out}\n", r.stderr
    text = svg.read_text()
    root = ET.fromstring(text)
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g") if g.get("id")}
    layers = expected(doc)
    assert len(layers) == 16
    for k, want in enumerate(layers):
        # The title: matplotlib writes each text into the SVG as a comment beside its glyphs.
        title = (f"z = {k}: V {want['visited']}, O {want['detected']}, up {want['up']}, "
                 f"down {want['down']}")
        assert f"<!-- {title} -->" in text, title
        for what in ("up", "down", "arrive"):
            g = groups.get(f"crossing-{what}-a0-z{k}")
            marks = 0 if g is None else len(list(g.iter(f"{SVG}use")))
            assert marks == want[what], (k, what)
            frame = next(groups[f"panel-z{k}"].iter(f"{SVG}path"))
            assert cells_of(g, frame, 16) == want["at"][what], (k, what)
        g = groups.get(f"path-a0-z{k}")
        strokes = 0 if g is None else sum(p.get("d", "").count("M")
                                          for p in g.iter(f"{SVG}path"))
        assert strokes == want["within"], k
    # Every move is drawn: within a layer, or as a crossing marked at both ends.
    assert sum(w["within"] + w["up"] + w["down"] for w in layers) == len(doc["path"]) - 1
    assert sum(w["up"] + w["down"] for w in layers) == sum(w["arrive"] for w in layers) > 0
    assert sum(w["visited"] for w in layers) == doc["metrics"]["unique"]
    assert re.search(rf"{doc['metrics']['moves']} moves, {doc['metrics']['unique']} voxels",
                     text)
    # The PNG holds the same drawing: O's colour, the path's and V's (one visit).
    from matplotlib.image import imread

    from app.scene.palette import DETECTED, PALETTE, PATH_RGB, VISIT0

    img = (imread(io.BytesIO(png.read_bytes()), format="png")[..., :3] * 255).round()
    assert img.shape[0] > 800 and img.shape[1] > 800
    for rgb in (PALETTE[DETECTED], PATH_RGB, PALETTE[VISIT0]):
        assert np.all(np.abs(img - np.asarray(rgb, float)) <= 2, axis=-1).sum() > 200, rgb


def test_a_team_on_voxels_draws_each_agent(tmp_path) -> None:
    doc = json.loads((ROOT / "static_scenarios" / "warehouse_3d.json").read_text())
    doc["agents"] = 3
    src = tmp_path / "team.json"
    src.write_text(json.dumps(doc))
    out = tmp_path / "team.svg"
    r = run_cli("figure", str(src), "-o", str(out))
    assert r.returncode == 0, r.stderr
    ids = {g.get("id") for g in ET.parse(out).getroot().iter(f"{SVG}g")}
    assert {"end-a0", "end-a1", "end-a2", "start-a0", "start-a1", "start-a2"} <= ids
    assert "3 agents: makespan" in out.read_text()


def test_a_trajectory_on_voxels_is_refused_in_one_line(tmp_path) -> None:
    out = tmp_path / "w.svg"
    r = run_cli("figure", str(ROOT / "static_scenarios" / "warehouse_3d.json"), "-o",
                str(out), "--trajectory")
    assert r.returncode == 2 and not out.exists()
    # The flag is named, and what to do instead (smooth on voxels is `smooth`'s, issue 26).
    assert r.stderr.startswith("sfc-viewer: error: --trajectory: a trajectory is smoothed in "
                               "the plane; this run is on 3D voxels (leave --trajectory out)")
    assert r.stderr.count("\n") == 1


@pytest.mark.screenshots
def test_the_docs_figure_of_the_warehouse(tmp_path) -> None:
    """docs/guide/voxels.md's picture, made here: into docs/screenshots with
    ``SFC_DOCS_SHOTS=1`` (``make screenshots``), else into a temporary folder."""
    import os

    from PIL import Image

    out = (ROOT / "docs" / "screenshots" if os.environ.get("SFC_DOCS_SHOTS") == "1"
           else tmp_path) / "figure_warehouse_3d.png"
    r = run_cli("figure", str(ROOT / "static_scenarios" / "warehouse_3d.json"), "-o", str(out))
    assert r.returncode == 0, r.stderr
    im = Image.open(out).convert("RGB")
    im = im.resize((900, round(im.height * 900 / im.width)), Image.LANCZOS)
    im.quantize(colors=256, method=Image.Quantize.FASTOCTREE).save(out, optimize=True)
    assert 50_000 < out.stat().st_size < 1_000_000
