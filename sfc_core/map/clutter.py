"""Seeded random clutter: the paper's "sparse obstacles", and blobs of them.

Same seed, same mask; drawn in row-major cell order when the curve's cells are given, so one
seed blocks the same cells on every curve and comparisons between curves are paired.  The
same holds for voxels: a 3D curve's cells give row-major (z, y, x) order, and blobs grow over
the 6-neighbour faces.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..grid import index_grid, lattice_graph


def _random_count(n: int, count: int | None, fraction: float | None, field: str,
                  kept: int = 1) -> int:
    if (count is None) == (fraction is None):
        raise ValueError(f"{field}: give exactly one of count or fraction")
    if fraction is not None:
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"{field}.fraction: {fraction:g} must be in [0, 1]")
        return min(round(fraction * n), n - kept)  # the start always stays free
    assert count is not None
    if not 0 <= count <= n - kept:
        raise ValueError(
            f"{field}.count: {count} must be in 0..{n - kept} (every waypoint but the start)"
        )
    return count


def _grow(blocked: np.ndarray, extra: int, rng: np.random.Generator, edges: np.ndarray,
          keep: np.ndarray) -> None:
    """Accrete ``extra`` cells onto the blobs in place: each round blocks a random quarter of
    the free frontier (the free ends of ``edges``), so blobs grow roughly round (an Eden
    process, batched so a large grid needs only logarithmically many rounds)."""
    u, v = edges[:, 0], edges[:, 1]
    while extra > 0:
        front = np.zeros_like(blocked)
        front[v[blocked[u] & ~blocked[v]]] = True
        front[u[blocked[v] & ~blocked[u]]] = True
        front[keep] = False
        cand = np.flatnonzero(front)
        if cand.size == 0:  # every blob is walled in (by the start): plant a new seed
            cand = np.setdiff1d(np.flatnonzero(~blocked), keep)
            take = 1
        else:
            take = min(extra, max(1, cand.size // 4))
        blocked[rng.choice(cand, size=take, replace=False)] = True
        extra -= take


def _draw(n: int, k: int, clustering: float, rng: np.random.Generator, keep: np.ndarray,
          edges: np.ndarray | None) -> np.ndarray:
    """``k`` blocked vertices of an n-vertex graph, none in ``keep``; blobs grow along
    ``edges``."""
    blocked = np.zeros(n, dtype=bool)
    n_seeds = k if clustering == 0 else min(k, max(1, round(k * (1 - clustering))))
    others = np.delete(np.arange(n), keep)
    blocked[rng.choice(others, size=n_seeds, replace=False)] = True
    if n_seeds < k:
        assert edges is not None  # clustering > 0 comes with the lattice's edges
        _grow(blocked, k - n_seeds, rng, edges, keep)
    return blocked


def random_mask(
    n: int,
    *,
    count: int | None = None,
    fraction: float | None = None,
    clustering: float = 0.0,
    seed: int = 0,
    start: int | Sequence[int] = 0,
    cells: np.ndarray | None = None,
    field: str = "random",
) -> np.ndarray:
    """Exactly ``count`` (or ``round(fraction * n)``) blocked waypoints, never ``start`` (one
    waypoint, or several: a sweep keeps every curve's start free to share one map; none, for
    a mosaic's regions without the start).

    ``clustering`` in [0, 1) sets how blobby the clutter is: ``count * (1 - clustering)``
    seeds are drawn uniformly and the remaining cells accrete onto them through the face
    adjacency of ``cells`` (4 neighbours, or 6 for voxels; needed when clustering > 0), so
    the mean blob size is roughly ``1 / (1 - clustering)``.  0 is the paper's "sparse
    obstacles".  Same seed, same mask.

    With ``cells`` the draw is made in row-major cell order, not waypoint order, so one seed
    gives the same cells on every curve: comparisons between curves are paired.
    """
    keep = np.unique(np.atleast_1d(np.asarray(start, dtype=np.int64)))
    k = _random_count(n, count, fraction, field, len(keep))
    if not 0.0 <= clustering < 1.0:
        raise ValueError(f"{field}.clustering: {clustering:g} must be in [0, 1)")
    if seed < 0:
        raise ValueError(f"{field}.seed: {seed} must be >= 0")
    if keep.size and (keep.min() < 0 or keep.max() >= n):
        raise ValueError(f"start: {start} is outside 0..{n - 1}")
    rng = np.random.default_rng(seed)
    if cells is None:
        if clustering > 0:
            raise ValueError(f"{field}.clustering: needs the curve's cells to grow blobs")
        return _draw(n, k, clustering, rng, keep, None)
    grid = index_grid(cells)  # grid[(z,) y, x] = waypoint; its ravel(): row-major -> waypoint
    # The lattice cell at each row-major position, x fastest: (x, y) or (x, y, z).
    row_major = np.stack(np.unravel_index(np.arange(n), grid.shape)[::-1],
                         axis=1).astype(np.int32)
    edges = lattice_graph(row_major).edges if clustering > 0 else None
    position = np.empty(n, dtype=np.int64)  # waypoint -> row-major position
    position[grid.ravel()] = np.arange(n)
    drawn = _draw(n, k, clustering, rng, np.sort(position[keep]), edges)
    blocked = np.zeros(n, dtype=bool)
    blocked[grid.ravel()[drawn]] = True
    return blocked
