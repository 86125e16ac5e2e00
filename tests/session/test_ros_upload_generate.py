"""The viewer's side of issue 15's maps, headless: a ROS map uploaded as its yaml and its
image (either order), errors that name the key or the pixel, and the Edit tab's generator."""

from __future__ import annotations

import igraph as ig
import numpy as np
import pytest

from app.session import UserError
from sfc_core.grid import index_grid
from sfc_core.map.generate import generate_grid

YAML = b"image: floor.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n"
# 5 x 3; the image's top-left pixel is occupied, everything else free
PGM = b"P2\n5 3\n255\n0 254 254 254 254\n254 254 254 254 254\n254 254 254 254 254\n"


def grid_of(snap) -> np.ndarray:
    return np.asarray(snap.blocked, bool)[index_grid(np.asarray(snap.cells))]


@pytest.mark.parametrize("order", ["yaml first", "image first"])
def test_a_ros_pair_uploads_in_either_order(ctl, order):
    parts = [("floor.yaml", YAML), ("floor.pgm", PGM)]
    if order == "image first":
        parts.reverse()
    first = ctl.load_upload(*parts[0])
    assert ("now upload its image, floor.pgm" in first if order == "yaml first"
            else "now upload the ROS map .yaml" in first)
    assert ctl.snapshot().scenario_name != "floor"  # nothing installed yet
    ctl.load_upload(*parts[1])
    snap = ctl.snapshot()
    assert snap.scenario_name == "floor"
    g = grid_of(snap)  # 8 x 8: the 5 x 3 image at the bottom-left, the rest padded
    assert g.shape == (8, 8)
    assert g[2, 0] and not g[2, 1:5].any()  # the image's top row is y = 2
    assert not g[:2, :5].any()
    assert g[3:].all() and g[:, 5:].all()
    assert any("padded" in w for w in snap.warnings)


def test_upload_errors_name_the_key_or_the_pixel(ctl):
    with pytest.raises(UserError, match=r"floor\.yaml: resolution: must be > 0, got -1"):
        ctl.load_upload("floor.yaml", YAML.replace(b"0.1", b"-1"))
    ctl.load_upload("floor.yaml", YAML)
    with pytest.raises(UserError, match=r"upload floor\.yaml: ros_map: floor\.pgm: pixel "
                       r"\(4, 2\): 999 is over maxval 255"):
        ctl.load_upload("floor.pgm", PGM[:-4] + b"999\n")
    note = ctl.load_upload("other.pgm", PGM)
    assert "names the image 'floor.pgm', not other.pgm" in note


def free_components(grid: np.ndarray) -> int:
    free = np.argwhere(~grid)
    ids = {tuple(c): i for i, c in enumerate(free.tolist())}
    edges = [(i, ids[(y + dy, x + dx)]) for (y, x), i in ids.items()
             for dy, dx in ((0, 1), (1, 0)) if (y + dy, x + dx) in ids]
    return len(ig.Graph(n=len(free), edges=edges).connected_components())


def test_the_generator_lays_a_maze_with_the_start_in_a_room(ctl):
    ctl.set_iteration(5)
    ctl.set_generated("maze", 4, 1)
    g = grid_of(ctl.snapshot())
    assert (g == generate_grid("maze", 32, 4, 1)).all()  # start (0, 0): no shift
    assert free_components(g) == 1
    ctl.set_start(0, 0)
    ctl.set_generated("rooms", 2, 2)
    ctl.clear_obstacles()
    ctl.set_start(4, 7)
    ctl.set_generated("recursive_division", 1, 2)
    snap = ctl.snapshot()
    g = grid_of(snap)
    x, y = (int(v) for v in np.asarray(snap.cells)[snap.start])
    assert (x, y) == (4, 7) and not g[y, x]
    assert free_components(g) == 1  # the shifted lattice keeps every free cell reachable
    ctl.undo()
    assert not grid_of(ctl.snapshot()).any()
    with pytest.raises(UserError, match=r"^generate: kind 'cave' must be one of"):
        ctl.set_generated("cave", 0, 1)
    with pytest.raises(UserError, match=r"generate\.corridor: 40 leaves room"):
        ctl.set_generated("maze", 0, 40)


def test_the_viewer_opens_a_ros_yaml_given_on_the_command_line(tmp_path):
    from app.session import Controller

    (tmp_path / "floor.yaml").write_bytes(YAML)
    (tmp_path / "floor.pgm").write_bytes(PGM)
    c = Controller(tmp_path / "floor.yaml", autosave_path=tmp_path / "autosave.json")
    try:
        snap = c.snapshot()
        assert snap.scenario_name == "floor"
        g = grid_of(snap)
        assert g[2, 0] and not g[2, 1:5].any() and g[3:].all()
    finally:
        c.close()
