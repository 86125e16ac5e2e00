"""The on-disk cache of big curves and graphs: keyed by the code that builds them (a changed
key misses and builds again), kept in the user's cache directory, and giving exactly the
arrays a fresh build gives."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sfc_core import diskcache
from sfc_core.diskcache import CACHE_FROM, cache_root, cached_arrays, version_of
from sfc_core.grid import graph_for, lattice_graph


@pytest.fixture
def cache_home(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.delenv("SFC_VIEWER_CACHE", raising=False)
    return tmp_path / "sfc-viewer"


def test_a_changed_key_misses(cache_home) -> None:
    builds = []

    def build() -> dict[str, np.ndarray]:
        builds.append(1)
        return {"a": np.arange(5, dtype=np.int32), "b": np.ones((2, 3))}

    first = cached_arrays("graph", "hilbert", 9, CACHE_FROM, build, version="v1")
    again = cached_arrays("graph", "hilbert", 9, CACHE_FROM, build, version="v1")
    assert len(builds) == 1  # the second came from the disk
    assert again.keys() == first.keys() and all(
        np.array_equal(again[k], first[k]) and again[k].dtype == first[k].dtype for k in first)
    cached_arrays("graph", "hilbert", 9, CACHE_FROM, build, version="v2")
    assert len(builds) == 2  # another code version never reads v1's entry
    cached_arrays("graph", "hilbert", 8, CACHE_FROM, build, version="v2")
    assert len(builds) == 3  # nor another iteration
    cached_arrays("graph", "hilbert", 9, CACHE_FROM - 1, build, version="v2")
    assert len(builds) == 4  # a small grid is never cached
    assert {p.name for p in cache_home.iterdir()} == {
        "graph-hilbert-9-v1", "graph-hilbert-9-v2", "graph-hilbert-8-v2"}


def test_the_key_follows_the_source(tmp_path) -> None:
    src = tmp_path / "grid.py"
    src.write_text("x = 1\n")
    before = version_of([src])
    assert version_of([src]) == before
    src.write_text("x = 2\n")
    assert version_of([src]) != before
    assert Path(diskcache.__file__) in diskcache.source_files()
    assert any(p.name == "grid.py" for p in diskcache.source_files())
    assert any(p.parent.name == "curves" for p in diskcache.source_files())


def test_a_torn_entry_is_rebuilt(cache_home) -> None:
    entry = cache_home / "curve-hilbert-9-v1"
    entry.mkdir(parents=True)
    (entry / "names").write_text("cells")
    (entry / "cells.npy").write_bytes(b"not numpy")
    got = cached_arrays("curve", "hilbert", 9, CACHE_FROM,
                        lambda: {"cells": np.zeros((3, 2), np.int32)}, version="v1")
    assert np.array_equal(got["cells"], np.zeros((3, 2), np.int32))


def test_the_cache_dir(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_root() == tmp_path / "sfc-viewer"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/dir")  # not absolute: ignored, per XDG
    assert cache_root() == Path.home() / ".cache" / "sfc-viewer"
    monkeypatch.setenv("SFC_VIEWER_CACHE", "off")
    assert cache_root() is None


def test_a_cached_graph_equals_a_fresh_build(cache_home) -> None:
    from sfc_core.curves import _cached, curve_cells

    graph_for.cache_clear()
    _cached.cache_clear()
    try:
        fresh = lattice_graph(curve_cells("moore", 8))
        for _ in range(2):  # written, then read
            graph_for.cache_clear()
            _cached.cache_clear()
            g = graph_for("moore", 8)
            for name in ("nbr_ptr", "nbr_idx", "cells", "centres"):
                a, b = getattr(g, name), getattr(fresh, name)
                assert a.dtype == b.dtype and np.array_equal(a, b), name
            assert g.areas is None
        assert {p.name.split("-")[0] for p in cache_home.iterdir()} == {"curve", "graph"}
    finally:
        graph_for.cache_clear()
        _cached.cache_clear()


def test_old_versions_are_pruned(cache_home) -> None:
    import os
    import time

    def build() -> dict[str, np.ndarray]:
        return {"a": np.zeros(2)}

    for i in range(diskcache.KEEP + 2):
        cached_arrays("graph", "moore", 9, CACHE_FROM, build, version=f"v{i}")
        entry = cache_home / f"graph-moore-9-v{i}"
        old = time.time() - 100 + i  # mtimes in the order written
        os.utime(entry, (old, old))
    cached_arrays("graph", "moore", 10, CACHE_FROM, build, version="v0")  # another grid
    names = {p.name for p in cache_home.iterdir()}
    assert names == {f"graph-moore-9-v{i}" for i in range(2, diskcache.KEEP + 2)} | {
        "graph-moore-10-v0"}
