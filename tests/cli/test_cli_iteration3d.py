"""``sfc-viewer iteration --dim 3``: Eq. (1) for voxels."""

from __future__ import annotations

from helpers import run_cli as cli


def test_dim_3_gives_the_voxels_least_iteration_and_flags_the_sqrt3_form():
    out = cli("iteration", "--side", "12", "--radius", "1", "--dim", "3")
    assert out.returncode == 0, out.stderr
    assert "least iteration: 4 (voxel half-diagonal 0.649519 <= radius 1)" in out.stdout
    assert "L / (2^k sqrt 3) <= s: 3; too coarse" in out.stdout
    assert "as printed" not in out.stdout  # the paper's printed form is for squares


def test_a_3d_curve_implies_dim_3_and_its_limit_is_noted():
    out = cli("iteration", "--side", "100", "--radius", "0.1", "--curve", "gilbert3d")
    assert out.returncode == 0, out.stderr
    assert "least iteration: 10 (voxel" in out.stdout
    assert "gilbert3d supports iterations up to 7" in out.stdout


def test_dim_2_is_the_default_and_unchanged():
    a = cli("iteration", "--side", "10", "--radius", "1")
    b = cli("iteration", "--side", "10", "--radius", "1", "--dim", "2", "--curve", "hilbert")
    assert a.stdout == b.stdout and "least iteration: 3 (cell" in a.stdout


def test_a_dim_that_contradicts_the_curve_is_one_clear_error():
    bad = cli("iteration", "--side", "10", "--radius", "1", "--dim", "3", "--curve", "moore")
    assert bad.returncode == 2 and "--dim: 3, but curve 'moore' is 2D" in bad.stderr
    assert "Traceback" not in bad.stderr
    bad = cli("iteration", "--side", "10", "--radius", "1", "--dim", "4")
    assert bad.returncode == 2 and "--dim" in bad.stderr and "Traceback" not in bad.stderr
    bad = cli("iteration", "--side", "10", "--radius", "0", "--dim", "3")
    assert bad.returncode == 2 and "--radius" in bad.stderr


def test_json_carries_the_corner_rule_and_the_sqrt3_form():
    import json

    out = cli("iteration", "--side", "12", "--radius", "1", "--dim", "3", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert (doc["curve"], doc["dim"], doc["iteration"]) == ("hilbert3d", 3, 4)
    assert abs(doc["half_diagonal"] - 0.649519) < 1e-6
    assert doc["sqrt3_form"]["iteration"] == 3 and doc["sqrt3_form"]["too_coarse"]
    assert doc["sqrt3_form"]["half_diagonal"] > 1.0  # its voxel's corner is out of reach
    two = json.loads(cli("iteration", "--side", "10", "--radius", "1", "--json").stdout)
    assert two["dim"] == 2 and two["iteration"] == 3 and "sqrt3_form" not in two
    assert set(two["paper_printed"]) == {"iteration", "too_coarse"}
