"""ROS map_server maps: the yaml's keys, the PGM (P2, P5) and PNG images, map_server's
classification, the flip (the image's top row is the largest y), unknown cells, errors that
name the key or the pixel, and the scenario field ``obstacles.ros_map``."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from sfc_core.grid import index_grid
from sfc_core.map.ros import decode_ros, encode_pgm, parse_ros_yaml, read_pgm
from sfc_core.scenario import ScenarioError, load_scenario, parse_scenario, scenario_from_ros

YAML = ("image: floor.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n")
# 4 wide x 3 tall; top row first: occupied, free, free, unknown (205)
PIXELS = [[0, 254, 254, 205], [254, 254, 0, 254], [254, 254, 254, 254]]


def p2(rows) -> bytes:
    h, w = len(rows), len(rows[0])
    body = "\n".join(" ".join(str(v) for v in r) for r in rows)
    return f"P2\n# a comment\n{w} {h}\n255\n{body}\n".encode()


def p5(rows) -> bytes:
    a = np.asarray(rows, dtype=np.uint8)
    return b"P5\n%d %d\n255\n" % (a.shape[1], a.shape[0]) + a.tobytes()


def grid_of(sc) -> np.ndarray:
    return sc.blocked_mask()[index_grid(sc.cells())]


def write_pair(tmp_path, yaml=YAML, image: bytes | None = None, name="floor.pgm"):
    (tmp_path / "floor.yaml").write_text(yaml)
    (tmp_path / name).write_bytes(p2(PIXELS) if image is None else image)
    return tmp_path / "floor.yaml"


@pytest.mark.parametrize("encode", [p2, p5])
def test_pgm_is_flipped_so_the_top_row_is_the_largest_y(encode):
    ros = decode_ros(YAML, encode(PIXELS), "floor.yaml")
    assert ros.cls.tolist() == [[1, 0, 0, -1], [0, 0, 1, 0], [0, 0, 0, 0]]
    sc = scenario_from_ros(YAML, encode(PIXELS), "floor")
    g = grid_of(sc)  # 4 x 4, the top row padded
    assert g.shape == (4, 4)
    assert g[2].tolist() == [True, False, False, True]  # the image's top row, unknown blocked
    assert g[1].tolist() == [False, False, True, False]
    assert g[0].tolist() == [False] * 4
    assert g[3].all()  # padding above the image
    assert any("padded" in w for w in sc.warnings)


def test_unknown_cells_are_blocked_unless_the_scenario_says_free(tmp_path):
    write_pair(tmp_path)
    doc = {"iteration": 2, "obstacles": {"ros_map": "floor.yaml"}}
    blocked = grid_of(parse_scenario(json.dumps(doc), tmp_path))
    doc["obstacles"]["unknown"] = "free"
    free = grid_of(parse_scenario(json.dumps(doc), tmp_path))
    assert blocked[2, 3] and not free[2, 3]
    assert (blocked ^ free).sum() == 1
    doc["obstacles"]["unknown"] = "maybe"
    with pytest.raises(ScenarioError, match=r"^obstacles\.unknown: 'maybe'"):
        parse_scenario(json.dumps(doc), tmp_path)
    with pytest.raises(ScenarioError, match=r"^obstacles\.unknown: .*no ros_map"):
        parse_scenario(json.dumps({"obstacles": {"unknown": "free"}}))


def test_negate_scale_and_raw_modes():
    neg = decode_ros(YAML.replace("negate: 0", "negate: 1"), p2(PIXELS))
    assert neg.cls[0, 0] == 0 and neg.cls[0, 1] == 1  # dark is free when negated
    # raw: the value is the occupancy 0..100, above 100 unknown
    raw = decode_ros(YAML + "mode: raw\n", p2([[0, 100, 255, 50]]))
    assert raw.cls.tolist() == [[0, 1, -1, -1]]
    # scale: between the thresholds is unknown; so is a transparent PNG pixel
    scale = decode_ros(YAML + "mode: scale\n", p2([[128, 0, 254]]))
    assert scale.cls.tolist() == [[-1, 1, 0]]


def test_png_images_read_through_pillow_including_alpha_in_scale_mode():
    from PIL import Image

    rgba = np.zeros((2, 3, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    rgba[0, 0, :3] = 0      # top-left occupied
    rgba[0, 1:, :3] = 254
    rgba[1, :, :3] = 254
    rgba[1, 2, 3] = 0       # transparent
    buf = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buf, format="PNG")
    png = buf.getvalue()
    tri = decode_ros(YAML.replace("floor.pgm", "floor.png"), png)
    assert tri.cls.tolist() == [[1, 0, 0], [0, 0, 0]]
    scale = decode_ros(YAML.replace("floor.pgm", "floor.png") + "mode: scale\n", png)
    assert scale.cls.tolist() == [[1, 0, 0], [0, 0, -1]]
    gray = io.BytesIO()
    Image.fromarray(np.array([[0, 254]], dtype=np.uint8), "L").save(gray, format="PNG")
    assert decode_ros(YAML, gray.getvalue()).cls.tolist() == [[1, 0]]


@pytest.mark.parametrize("yaml, message", [
    (YAML.replace("resolution: 0.05", "resolution: -1"),
     r"floor\.yaml: resolution: must be > 0, got -1"),
    (YAML.replace("resolution: 0.05\n", ""), r"floor\.yaml: resolution: missing"),
    (YAML.replace("[-1.0, 2.0, 0.0]", "[1, 2]"), r"floor\.yaml: origin: "),
    (YAML.replace("image: floor.pgm\n", ""), r"floor\.yaml: image: missing"),
    (YAML + "mode: fancy\n",
     r"floor\.yaml: mode: must be one of trinary, scale, raw, got a string of 5 char"),
    (YAML.replace("negate: 0", "negate: 2"), r"floor\.yaml: negate: must be 0 or 1, got 2"),
    (YAML.replace("free_thresh: 0.196", "free_thresh: 0.9"), r"free_thresh 0\.9 and"),
    (YAML + "colour: red\n", r"floor\.yaml: an unknown key \(a string of 6 characters\)"),
    ("image: [unclosed\n", r"floor\.yaml: not valid YAML"),
])
def test_yaml_errors_name_the_key(yaml, message):
    with pytest.raises(ValueError, match=message):
        parse_ros_yaml(yaml, "floor.yaml")


def test_image_errors_name_the_pixel():
    with pytest.raises(ValueError, match=r"floor\.pgm: pixel \(1, 1\): 300 is over maxval 255"):
        read_pgm(p2([[0, 0], [0, 300]]), "floor.pgm")
    short = p5(PIXELS)[:-3]
    with pytest.raises(ValueError, match=r"floor\.pgm: pixel \(1, 2\): the file ends after 9 "):
        read_pgm(short, "floor.pgm")
    with pytest.raises(ValueError, match=r"floor\.pgm: pixel \(2, 0\): not a whole number"):
        read_pgm(b"P2\n3 1\n255\n0 1 x\n", "floor.pgm")
    with pytest.raises(ValueError, match=r"neither a PGM \(P2, P5\) nor a PNG"):
        decode_ros(YAML, b"GIF89a....")


def test_a_16_bit_pgm_reads_against_its_maxval():
    a = np.array([[0, 65535]], dtype=">u2")
    raw = b"P5\n2 1\n65535\n" + a.tobytes()
    assert decode_ros(YAML, raw).cls.tolist() == [[1, 0]]


def test_scenario_field_and_yaml_as_the_scenario_itself(tmp_path):
    path = write_pair(tmp_path)
    sc = load_scenario(path)  # `--scenario floor.yaml`
    assert sc.obstacles.ros_map == "floor.yaml" and sc.iteration == 2
    assert grid_of(sc)[2].tolist() == [True, False, False, True]
    # the image is missing: the field and the file are named
    (tmp_path / "floor.pgm").unlink()
    with pytest.raises(ScenarioError, match=r"^ros_map: floor\.yaml: image: .*does not exist"):
        load_scenario(path)
    doc = {"iteration": 2, "obstacles": {"ros_map": "floor.yaml"}}
    with pytest.raises(ScenarioError, match=r"^obstacles\.ros_map: floor\.yaml: image: "):
        parse_scenario(json.dumps(doc), tmp_path)


def test_a_relocated_scenario_still_finds_its_ros_map(tmp_path):
    from sfc_core.scenario import save_scenario

    maps = tmp_path / "maps"
    maps.mkdir()
    write_pair(maps)
    sc = parse_scenario(json.dumps({"iteration": 2, "obstacles": {"ros_map": "maps/floor.yaml"}}),
                        tmp_path)
    out = save_scenario(sc, tmp_path / "sub" / "s.json")
    again = load_scenario(out)
    assert again.obstacles.ros_map == "../maps/floor.yaml"
    assert (grid_of(again) == grid_of(sc)).all()


def test_an_uploaded_scenario_may_not_reach_out_through_the_yaml_image(tmp_path):
    root = tmp_path / "static"
    root.mkdir()
    (tmp_path / "secret.pgm").write_bytes(p2(PIXELS))
    (root / "floor.yaml").write_text(YAML.replace("floor.pgm", "../secret.pgm"))
    doc = json.dumps({"iteration": 2, "obstacles": {"ros_map": "floor.yaml"}})
    # the image's name is read from the yaml, so the message does not echo it (issue 25, item 8)
    with pytest.raises(ScenarioError, match=r"^obstacles\.ros_map: floor\.yaml: image: "
                       r"the image it names is outside static/"):
        parse_scenario(doc, root, confine=root)
    with pytest.raises(ScenarioError, match=r"^obstacles\.ros_map: '\.\./x\.yaml' is outside"):
        parse_scenario(doc.replace("floor.yaml", "../x.yaml"), root, confine=root)
    parse_scenario(doc, root)  # trusted: the same file loads


def test_ros_map_on_a_3d_curve_is_refused_by_name(tmp_path):
    write_pair(tmp_path)
    doc = {"curve": "hilbert3d", "iteration": 2, "obstacles": {"ros_map": "floor.yaml"}}
    with pytest.raises(ScenarioError, match=r"^obstacles\.ros_map: .* 2D layer"):
        parse_scenario(json.dumps(doc), tmp_path)


def test_encode_pgm_is_what_map_server_reads_back():
    rng = np.random.default_rng(3)
    grid = rng.random((16, 16)) < 0.3
    ros = decode_ros(YAML, encode_pgm(grid))
    assert (ros.rows()[::-1] == grid).all()  # rows: the top first; the grid: y up
