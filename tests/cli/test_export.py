"""``sfc-viewer export``: ROS yaml + PGM and MovingAI round trips, the row order against the
repository's real map, and the MCAP file read back with mcap's own reader and ROS 2 decoder
(an independent implementation of the CDR encoding), compared pose by pose."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from helpers import ROOT, STATIC
from helpers import run_cli as cli

from sfc_core.grid import index_grid
from sfc_core.map import parse_movingai
from sfc_core.run import run_scenario
from sfc_core.scenario import load_scenario, parse_scenario

EXAMPLE1 = STATIC / "example1.json"
DEMO = STATIC / "movingai_demo.json"


def grid_of(sc) -> np.ndarray:
    return sc.blocked_mask()[index_grid(sc.cells())]


@pytest.mark.parametrize("scenario", ["example1.json", "movingai_demo.json", "door.json",
                                      "sparse_300.json"])
def test_ros_round_trip_gives_the_same_mask(tmp_path, scenario):
    src = load_scenario(STATIC / scenario)
    out = tmp_path / "out.yaml"
    r = cli("export", str(STATIC / scenario), "--ros", str(out))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out.pgm").read_bytes().startswith(b"P5")
    text = out.read_text()
    assert 'image: "out.pgm"' in text and "resolution: 1.0" in text
    back = load_scenario(out)
    assert back.iteration == src.iteration
    assert (grid_of(back) == grid_of(src)).all()


def test_the_pgm_has_occupied_dark_one_pixel_per_cell_top_row_largest_y(tmp_path):
    src = load_scenario(EXAMPLE1)
    cli("export", str(EXAMPLE1), "--ros", str(tmp_path / "e.yaml"))
    raw = (tmp_path / "e.pgm").read_bytes()
    header, pixels = raw.rsplit(b"255\n", 1)
    assert header.split()[-2:] == [b"8", b"8"]
    img = np.frombuffer(pixels, np.uint8).reshape(8, 8)
    g = grid_of(src)
    assert (img[0] == np.where(g[7], 0, 254)).all()  # the image's top row is y = 7
    assert (img[::-1] == np.where(g, 0, 254)).all()


def test_ros_yaml_keeps_the_resolution_and_origin(tmp_path):
    (tmp_path / "f.pgm").write_bytes(b"P2\n2 2\n255\n0 254\n254 254\n")
    (tmp_path / "f.yaml").write_text("image: f.pgm\nresolution: 0.05\n"
                                     "origin: [-3.5, 1.25, 0.0]\n")
    r = cli("export", str(tmp_path / "f.yaml"), "--ros", str(tmp_path / "g.yaml"))
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "g.yaml").read_text()
    assert "resolution: 0.05" in text and "origin: [-3.5, 1.25, 0.0]" in text


@pytest.mark.parametrize("scenario", ["example1.json", "movingai_demo.json", "annulus.json"])
def test_movingai_round_trip(tmp_path, scenario):
    src = load_scenario(STATIC / scenario)
    out = tmp_path / "out.map"
    assert cli("export", str(STATIC / scenario), "--movingai", str(out)).returncode == 0
    back = parse_scenario(json.dumps({"iteration": src.iteration, "obstacles":
                                      {"map": "out.map"}}), tmp_path)
    assert (grid_of(back) == grid_of(src)).all()


def test_movingai_row_order_matches_the_benchmark_layout(tmp_path):
    """static_scenarios/maps/demo.map is laid out as the MovingAI benchmarks are: its first
    row is the top of the grid.  Exported again, every row comes back in the same place."""
    demo = (STATIC / "maps" / "demo.map").read_text()
    rows = parse_movingai(demo)  # row 0 = the file's first row
    out = tmp_path / "demo_again.map"
    assert cli("export", str(DEMO), "--movingai", str(out)).returncode == 0
    again = parse_movingai(out.read_text())
    assert (again == rows).all()
    # and the top row of the file is the grid's largest y
    g = grid_of(load_scenario(DEMO))
    assert (g[-1] == rows[0]).all() and (g[0] == rows[-1]).all()
    assert out.read_text().splitlines()[4] == "".join("@" if v else "." for v in g[-1])


def _read_mcap(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(ch.topic, schema.name, msg)
                for schema, ch, _, msg in reader.iter_decoded_messages()]


def _check_poses(poses, xy, res, ox, oy):
    assert len(poses) == len(xy)
    prev_yaw = None
    for i, (pose, (x, y)) in enumerate(zip(poses, xy)):
        p, q = pose.pose.position, pose.pose.orientation
        assert pose.header.frame_id == "map"
        assert p.x == pytest.approx(ox + (x + 0.5) * res)
        assert p.y == pytest.approx(oy + (y + 0.5) * res)
        assert q.x == 0 and q.y == 0
        assert q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
        yaw = 2 * math.atan2(q.z, q.w)
        if i > 0 and (x, y) != tuple(xy[i - 1]):
            dx, dy = x - xy[i - 1][0], y - xy[i - 1][1]
            assert math.cos(yaw) == pytest.approx(dx, abs=1e-9)  # unit moves
            assert math.sin(yaw) == pytest.approx(dy, abs=1e-9)
        elif prev_yaw is not None:
            assert yaw == pytest.approx(prev_yaw)
        prev_yaw = yaw


def test_mcap_path_and_grids_read_back_with_an_independent_reader(tmp_path):
    pytest.importorskip("mcap_ros2")
    (tmp_path / "f.pgm").write_bytes(
        b"P2\n8 8\n255\n" + b"\n".join(b" ".join(b"254" for _ in range(8)) for _ in range(7))
        + b"\n0 254 254 254 254 254 254 205\n")
    (tmp_path / "f.yaml").write_text("image: f.pgm\nresolution: 0.25\n"
                                     "origin: [-2.0, 3.0, 0.0]\n")
    out = tmp_path / "run.mcap"
    r = cli("export", str(tmp_path / "f.yaml"), "--mcap", str(out))
    assert r.returncode == 0, r.stderr
    sc = load_scenario(tmp_path / "f.yaml")
    result = run_scenario(sc)
    xy = sc.cells()[result.planner.path]
    msgs = _read_mcap(out)
    topics = {t: (s, m) for t, s, m in msgs}
    assert set(topics) == {"/sfc/path", "/sfc/trajectory", "/sfc/map", "/sfc/detected_map"}
    schema, path = topics["/sfc/path"]
    assert schema == "nav_msgs/msg/Path"
    _check_poses(path.poses, xy.tolist(), 0.25, -2.0, 3.0)
    schema, grid = topics["/sfc/map"]
    assert schema == "nav_msgs/msg/OccupancyGrid"
    assert (grid.info.width, grid.info.height) == (8, 8)
    assert grid.info.resolution == pytest.approx(0.25)
    assert (grid.info.origin.position.x, grid.info.origin.position.y) == (-2.0, 3.0)
    truth = np.array(grid.data, dtype=np.int8).reshape(8, 8)
    assert (truth == np.where(grid_of(sc), 100, 0)).all()
    assert truth[0, 0] == 100 and truth[0, 7] == 100  # the image's bottom row: y = 0
    _, det = topics["/sfc/detected_map"]
    known = np.array(det.data, dtype=np.int8).reshape(8, 8)
    g = index_grid(sc.cells())
    assert (known[result.planner.detected[g]] == 100).all()
    assert (known[result.planner.visited[g]] == 0).all()
    assert (known == -1).sum() == (~result.planner.detected[g] & ~result.planner.visited[g]).sum()


def test_mcap_writes_each_agents_path(tmp_path):
    pytest.importorskip("mcap_ros2")
    doc = json.loads(EXAMPLE1.read_text())
    doc["agents"] = 3
    src = tmp_path / "team.json"
    src.write_text(json.dumps(doc))
    out = tmp_path / "team.mcap"
    r = cli("export", str(src), "--mcap", str(out))
    assert r.returncode == 0, r.stderr
    sc = load_scenario(src)
    planner = run_scenario(sc).planner
    topics = {t: m for t, _, m in _read_mcap(out)}
    for i in range(3):
        xy = sc.cells()[planner.path(i)].tolist()
        _check_poses(topics[f"/sfc/agent{i}/path"].poses, xy, 1.0, 0.0, 0.0)


def test_export_refuses_what_it_cannot_write(tmp_path):
    r = cli("export", str(EXAMPLE1))
    assert r.returncode == 2 and "give at least one of --ros" in r.stderr
    r = cli("export", str(STATIC / "warehouse_3d.json"), "--movingai", str(tmp_path / "x.map"))
    assert r.returncode == 2 and "curve: 'hilbert3d' is 3D" in r.stderr
    r = cli("export", str(STATIC / "nonuniform_mosaic.json"), "--ros", str(tmp_path / "x.yaml"))
    assert r.returncode == 2 and r.stderr.startswith("sfc-viewer: error: regions:")
    r = cli("export", str(EXAMPLE1), "--ros", str(tmp_path / "nope" / "x.yaml"))
    assert r.returncode == 2 and "--ros" in r.stderr and "Traceback" not in r.stderr
    assert not list(tmp_path.iterdir())
    assert ROOT.exists()


@pytest.mark.parametrize("xy", [[(3, 4)], [(0, 0), (0, 0)], [(0, 0), (1, 0), (1, 0), (1, 1),
                                                            (0, 1), (0, 0)]])
def test_short_paths_and_waits_decode(tmp_path, xy):
    pytest.importorskip("mcap_ros2")
    from sfc_core.map.export import write_mcap

    g = np.zeros((8, 8), bool)
    write_mcap(tmp_path / "p.mcap", [np.array(xy)], g, g, g, 0.5, (1.0, -1.0, 0.3))
    topics = {t: m for t, _, m in _read_mcap(tmp_path / "p.mcap")}
    _check_poses(topics["/sfc/path"].poses, xy, 0.5, 1.0, -1.0)
    stamps = [p.header.stamp.sec + p.header.stamp.nanosec / 1e9 for p in topics["/sfc/path"].poses]
    assert stamps == pytest.approx([0.1 * i for i in range(len(xy))])
    q = topics["/sfc/map"].info.origin.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(0.3)


def test_mcap_holds_the_smoothed_trajectory_as_a_second_topic(tmp_path):
    """Issue 15: the trajectory (issue 14) goes into the same file, a Path per agent whose
    poses are its samples (position, heading, stamp by arc length); --trajectory none drops
    it."""
    pytest.importorskip("mcap_ros2")
    from sfc_core.trajectory import smooth_run

    out = tmp_path / "run.mcap"
    r = cli("export", str(EXAMPLE1), "--mcap", str(out), "--trajectory", "arc")
    assert r.returncode == 0, r.stderr
    [(traj, _)] = smooth_run(run_scenario(load_scenario(EXAMPLE1)), method="arc")
    topics = {t: (s, m) for t, s, m in _read_mcap(out)}
    schema, msg = topics["/sfc/trajectory"]
    assert schema == "nav_msgs/msg/Path" and len(msg.poses) == len(traj.samples)
    got = np.array([[p.pose.position.x, p.pose.position.y,
                     2 * math.atan2(p.pose.orientation.z, p.pose.orientation.w),
                     p.header.stamp.sec + p.header.stamp.nanosec * 1e-9] for p in msg.poses])
    np.testing.assert_allclose(got[:, :2], traj.samples[:, :2], atol=1e-9)
    np.testing.assert_allclose(np.cos(got[:, 2]), np.cos(traj.samples[:, 2]), atol=1e-9)
    np.testing.assert_allclose(np.sin(got[:, 2]), np.sin(traj.samples[:, 2]), atol=1e-9)
    np.testing.assert_allclose(got[:, 3], traj.samples[:, 4], atol=1e-8)
    r = cli("export", str(EXAMPLE1), "--mcap", str(out), "--trajectory", "none")
    assert r.returncode == 0 and "/sfc/trajectory" not in {t for t, _, _ in _read_mcap(out)}


def test_mcap_on_voxels_holds_the_paths_with_z(tmp_path):
    """Issue 26: on voxels --mcap writes the grid path and the drone's trajectory as
    nav_msgs/Path with z, each pose facing its tangent (yaw and pitch), and no
    OccupancyGrid (2D)."""
    pytest.importorskip("mcap_ros2")
    from sfc_core.trajectory import smooth_run

    scn = STATIC / "two_floors_3d.json"
    out = tmp_path / "drone.mcap"
    r = cli("export", str(scn), "--mcap", str(out))
    assert r.returncode == 0, r.stderr
    result = run_scenario(load_scenario(scn))
    [(traj, _)] = smooth_run(result)
    topics = {t: (s, m) for t, s, m in _read_mcap(out)}
    assert set(topics) == {"/sfc/path", "/sfc/trajectory"}
    _, path = topics["/sfc/path"]
    cells = result.graph.cells[result.planner.path]
    got = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in path.poses])
    np.testing.assert_allclose(got, cells + 0.5)
    schema, msg = topics["/sfc/trajectory"]
    assert schema == "nav_msgs/msg/Path" and len(msg.poses) == len(traj.samples)
    pos = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                    for p in msg.poses])
    np.testing.assert_allclose(pos, traj.samples[:, :3], atol=1e-9)
    assert np.ptp(pos[:, 2]) > 1
    # the pose's x axis, rotated by its quaternion, is the sample's tangent
    q = np.array([[p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                   p.pose.orientation.w] for p in msg.poses])
    x, y, z, w = q.T
    axis = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)], 1)
    np.testing.assert_allclose(axis, traj.samples[:, 3:6], atol=1e-9)
    stamps = [p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in msg.poses]
    np.testing.assert_allclose(stamps, traj.samples[:, 7], atol=1e-8)


def test_a_real_benchmark_maps_rows_are_placed_top_first(tmp_path):
    """static_scenarios/maps/arena.map is the MovingAI benchmark's DAO 'arena' (Sturtevant
    2012), 49 x 49, whose second row from the top and second from the bottom differ: the
    file's first row is the grid's largest y (48, the map placed bottom-left on 64 x 64), and
    exported again every row comes back in its place."""
    arena = STATIC / "movingai_arena.json"
    rows = parse_movingai((STATIC / "maps" / "arena.map").read_text())
    assert rows.shape == (49, 49) and not (rows[1] == rows[-2]).all()
    g = grid_of(load_scenario(arena))
    assert (g[48, :49] == rows[0]).all() and (g[47, :49] == rows[1]).all()
    assert (g[1, :49] == rows[-2]).all() and (g[0, :49] == rows[-1]).all()
    assert g[49:].all() and g[:, 49:].all()  # the margin is blocked
    out = tmp_path / "arena_again.map"
    assert cli("export", str(arena), "--movingai", str(out)).returncode == 0
    again = parse_movingai(out.read_text())
    assert (again[-49:, :49] == rows).all()
