"""The click ray's voxel traversal (Amanatides-Woo) against a brute-force march."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.scene.raycast import first_solid, plane_cell, traverse


def _march(o, d, shape, cell, steps=20000):
    """Voxels met by sampling the ray densely (the oracle; may miss corner grazes)."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    diag = cell * math.sqrt(sum(s * s for s in shape))
    far = np.linalg.norm(np.asarray(o, float)) + 2 * diag
    t = np.linspace(0.0, far, steps)[:, None]
    v = np.floor((np.asarray(o, float) + t * d) / cell).astype(int)
    v = v[np.all((v >= 0) & (v < np.asarray(shape)), axis=1)]
    out = []
    for row in map(tuple, v.tolist()):
        if not out or out[-1] != row:
            out.append(row)
    return out


def test_axis_ray_walks_a_column():
    got = list(traverse((0.5, 0.5, -3.0), (0, 0, 1), (2, 2, 4)))
    assert got == [(0, 0, 0), (0, 0, 1), (0, 0, 2), (0, 0, 3)]


def test_ray_from_inside_starts_at_its_voxel():
    got = list(traverse((1.5, 0.5, 0.5), (-1, 0, 0), (3, 1, 1)))
    assert got == [(1, 0, 0), (0, 0, 0)]


def test_miss_and_bad_rays_give_nothing():
    assert list(traverse((5, 5, 5), (1, 0, 0), (2, 2, 2))) == []
    assert list(traverse((0, 0, 0), (0, 0, 0), (2, 2, 2))) == []
    assert list(traverse((np.nan, 0, 0), (1, 0, 0), (2, 2, 2))) == []


def test_first_solid_is_the_nearest_box_on_the_ray():
    solid = np.zeros((4, 4, 4), bool)  # [z, y, x]
    solid[2, 1, 3] = True
    solid[0, 1, 3] = True
    # From above, looking straight down the column x=3, y=1: the upper box is met first.
    assert first_solid((3.5 * 0.5, 1.5 * 0.5, 10.0), (0, 0, -1), solid, cell=0.5) == (3, 1, 2)
    # From below, the lower one.
    assert first_solid((1.75, 0.75, -10.0), (0, 0, 1), solid, cell=0.5) == (3, 1, 0)
    assert first_solid((0.1, 0.1, 10.0), (0, 0, -1), solid, cell=0.5) is None


def test_plane_cell():
    assert plane_cell((1.2, 3.7, 5.0), (0, 0, -1), 1.0, cell=0.5) == (2, 7)
    assert plane_cell((0, 0, 5.0), (0, 0, 1), 1.0) is None


@settings(max_examples=300, deadline=None)
@given(st.tuples(*[st.floats(-6, 14).map(lambda c: round(c, 3)) for _ in range(3)]),
       st.tuples(*[st.floats(-1, 1).map(lambda c: round(c, 3)) for _ in range(3)]),
       st.tuples(*[st.integers(1, 6) for _ in range(3)]))
def test_traversal_matches_a_dense_march(o, d, shape):
    if np.linalg.norm(d) < 1e-3:
        return
    cell = 1.3
    got = list(traverse(o, d, shape, cell))
    want = _march(o, d, shape, cell)
    # Consecutive voxels are face neighbours and every one is in the grid.
    for a, b in zip(got, got[1:]):
        assert sum(abs(p - q) for p, q in zip(a, b)) == 1
    assert all(0 <= v[i] < shape[i] for v in got for i in range(3))
    # Every voxel the march saw is on the traversal, in the same order (the march can
    # skip a voxel the ray only grazes, never the other way round).
    pos = [got.index(v) for v in want]
    assert pos == sorted(pos)
