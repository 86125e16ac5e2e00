"""Hostile files (issue 25): a YAML alias bomb, values echoed from files, decompression and
amplification bombs.  Each is refused in one short line, in a small multiple of the file's
size of memory."""

from __future__ import annotations

import pytest

from sfc_core.map.ros import parse_ros_yaml, read_ros_map


def alias_bomb(levels: int, key: str = "origin") -> str:
    """The issue's reproducer, ``origin: [&l7 [&l6 [ ... &l0 [x,x,...], *l0 x9] ...], *l7
    x9]``: each level a list of the one below and nine aliases of it, so 10**(levels + 1)
    leaves from a few hundred bytes."""
    body = "&l0 [x,x,x,x,x,x,x,x,x,x]"
    for i in range(1, levels):
        body = f"&l{i} [{body}" + f", *l{i - 1}" * 9 + "]"
    body = f"[{body}" + f", *l{levels - 1}" * 9 + "]"
    return f"image: floor.pgm\nresolution: 0.05\n{key}: {body}\nnegate: 0\n"


@pytest.mark.parametrize("key", ["origin", "mode", "negate"])
def test_a_yaml_alias_bomb_is_refused_at_its_first_alias(key) -> None:
    text = alias_bomb(8, key)
    assert len(text) < 1200
    with pytest.raises(ValueError) as e:
        parse_ros_yaml(text, "laughs.yaml")
    msg = str(e.value)
    assert msg.startswith("laughs.yaml: not valid YAML (line 3): an alias"), msg
    assert len(msg) < 200 and "\n" not in msg


def test_the_message_of_a_bad_value_is_one_short_line() -> None:
    """A five-level bomb expanded (before aliases were refused) gave a 5.2 MB "one line";
    a huge list without aliases still gives a line of a few dozen characters."""
    text = "image: f.pgm\nresolution: 0.05\norigin: [" + ",".join(["x"] * 10_000) + "]\n"
    with pytest.raises(ValueError) as e:
        parse_ros_yaml(text, "big.yaml")
    msg = str(e.value)
    assert msg == ("big.yaml: origin: must be [x, y, yaw], three finite numbers, got a list "
                   "of 10,000 items")


@pytest.mark.parametrize("line, field", [
    ("resolution: SECRETTOKEN123", "resolution: must be a finite number, got a string of "
                                   "14 characters"),
    ("mode: SECRETTOKEN123", "mode: must be one of trinary, scale, raw, got a string of 14 "
                             "characters"),
    ("negate: SECRETTOKEN123", "negate: must be 0 or 1, got a string of 14 characters"),
    ("origin: SECRETTOKEN123", "origin: must be [x, y, yaw], three finite numbers, got a "
                               "string of 14 characters"),
    ("SECRETTOKEN123: 1", "an unknown key (a string of 14 characters)"),
])
def test_errors_never_echo_a_string_read_from_the_yaml(tmp_path, line, field) -> None:
    base = {"image": "image: s.pgm", "resolution": "resolution: 0.05",
            "origin": "origin: [0, 0, 0]", "mode": "", "negate": ""}
    key = line.split(":")[0]
    base[key] = line
    if key not in base or key == "SECRETTOKEN123":
        base["extra"] = line
    (tmp_path / "secret.yaml").write_text("\n".join(v for v in base.values() if v) + "\n")
    with pytest.raises(ValueError) as e:
        read_ros_map(tmp_path / "secret.yaml")
    msg = str(e.value)
    assert field in msg, msg
    assert "SECRETTOKEN123" not in msg


# --------------------------------------------------------------------------- many shapes


def test_a_shape_painted_over_its_box_equals_the_whole_grid_rasterised() -> None:
    import numpy as np

    from sfc_core.map.raster import paint_shape, rasterize_shape
    from sfc_core.map.shapes import Circle, Rect

    rng = np.random.default_rng(25)
    for _ in range(400):
        h = w = int(rng.choice([1, 2, 7, 16, 64]))
        if rng.random() < 0.5:
            c = rng.uniform(-0.3, 1.3, 2)
            shape = Circle(center=(float(c[0]), float(c[1])),
                           radius=float(rng.choice([1e-4, 0.01, 0.2, 0.9, 3.0])))
        else:
            x = np.sort(rng.uniform(-0.3, 1.3, 2))
            y = np.sort(rng.uniform(-0.3, 1.3, 2))
            if rng.random() < 0.3:  # on cell borders exactly
                x, y = np.round(x * w) / w, np.round(y * h) / h
            shape = Rect(rect=(float(x[0]), float(y[0]), float(x[1]), float(y[1])))
        grid = np.zeros((h, w), dtype=bool)
        paint_shape(grid, shape)
        assert (grid == rasterize_shape(shape, (h, w))).all(), (shape, h)


def _circles(n: int, iteration: int = 10, radius: float = 0.0004) -> dict:
    return {"name": "c", "iteration": iteration, "obstacles": {"shapes": [
        {"type": "circle", "center": [(i % 1000 + 0.5) / 1000, (i // 1000 + 0.5) / 1000],
         "radius": radius} for i in range(1, n + 1)]}}


def test_more_shapes_than_the_cap_are_refused_before_any_is_rasterised() -> None:
    """100,000 circles at iteration 10 took 125 s of CPU; each cost the whole grid."""
    import msgspec

    from sfc_core.map.raster import MAX_SHAPES
    from sfc_core.scenario import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError, match=r"obstacles\.shapes: 100,000 shapes, over the "
                       rf"limit of {MAX_SHAPES:,}"):
        parse_scenario(msgspec.json.encode(_circles(100_000)))


def test_shapes_whose_boxes_cover_too_many_cells_are_refused() -> None:
    import msgspec

    from sfc_core.map.raster import MAX_SHAPE_CELLS
    from sfc_core.scenario import ScenarioError, parse_scenario

    big = _circles(1000, radius=0.5)  # each circle's box is the whole 1024 x 1024 grid
    with pytest.raises(ScenarioError, match=rf"over the limit of {MAX_SHAPE_CELLS:,}"):
        parse_scenario(msgspec.json.encode(big))


def test_ten_thousand_small_circles_load_and_block_their_cells() -> None:
    """At the cap, small shapes cost their boxes: 10,000 circles at iteration 10 (they took
    about 37 s each 10,000 before, a whole grid per shape)."""
    import msgspec
    import numpy as np

    from sfc_core.map.raster import MAX_SHAPES
    from sfc_core.scenario import parse_scenario

    sc = parse_scenario(msgspec.json.encode(_circles(MAX_SHAPES)))
    blocked = sc.blocked_mask()
    assert 0 < int(np.count_nonzero(blocked)) <= 4 * MAX_SHAPES


# --------------------------------------------------------------------------- image bombs

PEAK_CHILD = r"""
import sys, resource
from pathlib import Path
from sfc_core.scenario import ScenarioError, parse_scenario, scenario_from_ros

def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
# Warm up on an iteration-10 map (its curve's cells are cached), so the peak after is the
# upload's own.
parse_scenario(b'{"iteration": 10, "obstacles": {"indices": [5]}}')
image = Path(sys.argv[2]).read_bytes()
yaml = Path(sys.argv[1]).read_text()
before = hwm()
try:
    scenario_from_ros(yaml, image, "bomb")
    out = "loaded"
except ScenarioError as e:
    out = str(e)
print(hwm() - before, len(image) + len(yaml))
print(out)
"""


def _peak(tmp_path, image: bytes, name: str) -> tuple[int, int, str]:
    import subprocess
    import sys

    from helpers import ROOT

    (tmp_path / "b.yaml").write_text(f"image: {name}\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (tmp_path / name).write_bytes(image)
    done = subprocess.run([sys.executable, "-c", PEAK_CHILD, str(tmp_path / "b.yaml"),
                           str(tmp_path / name)], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    grew, size, out = done.stdout.split("\n")[0].split() + [done.stdout.split("\n")[1]]
    return int(grew), int(size), out


def _png(mode: str, side: int, value: int) -> bytes:
    import io

    import numpy as np
    from PIL import Image

    bands = len(mode)
    img = np.full((side, side, bands) if bands > 1 else (side, side), value, np.uint8)
    if bands > 1:
        img[..., -1] = 255
    img[-1, 0] = 254  # the start's corner free
    buf = io.BytesIO()
    Image.fromarray(img, mode).save(buf, format="PNG", optimize=True)
    return buf.getvalue()


BAR = 64 << 20  # the fixed part: an upload costs at most 4x its size plus this


@pytest.mark.subprocess
@pytest.mark.parametrize("mode, value", [("RGBA", 255), ("LA", 255), ("L", 255), ("L", 0)])
def test_a_small_png_of_many_pixels_costs_a_small_multiple_of_its_size(tmp_path, mode,
                                                                       value) -> None:
    """75 KB of 4096 x 4096 RGBA took the server from 233 MB to 1.04 GB.  Gray loads, all
    blocked but a corner too (a million blocked cells on iteration 10); RGBA and gray with
    alpha (four bytes a pixel in Pillow) are refused by their decoded size, undecoded."""
    grew, size, out = _peak(tmp_path, _png(mode, 4096, value), "b.png")
    assert size < 200_000
    assert grew <= 4 * size + BAR, (grew >> 20, out)
    if mode in ("RGBA", "LA"):
        assert f"pixels of {mode} decode to 67,108,864 bytes, over the limit of 32 MB" in out
    else:
        assert out == "loaded"


@pytest.mark.subprocess
def test_a_64_mb_p2_pgm_costs_a_small_multiple_of_its_size(tmp_path) -> None:
    """It peaked at 1.09 GB: a list of 16.7 million words."""
    head = b"P2\n4096 4096\n255\n"
    body = b"254 " * (4096 * 4096)
    grew, size, out = _peak(tmp_path, head + body, "b.pgm")
    assert size > 64 << 20
    assert grew <= 4 * size + BAR, (grew >> 20, out)
    assert out == "loaded"
