"""An on-disk cache of the arrays that are slow to build at a million cells and the same in
every process: a curve's cells and its lattice graph G, per (curve, iteration).

Each entry is keyed by the code that builds it (a SHA-256 of the source files of
``sfc_core.curves`` and ``sfc_core.grid``, of this module, and numpy's version), so an entry
written by other code is never read: a changed key simply misses and the arrays are built
and written again.  Entries live in the user's cache directory
(``$XDG_CACHE_HOME/sfc-viewer``, else ``~/.cache/sfc-viewer``), never in the repository;
``SFC_VIEWER_CACHE=off`` turns the cache off.  A cache that cannot be read or written is
no error: the arrays are built as if it were not there.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import numpy as np

# Smaller grids build in milliseconds: not worth a file (nor a directory per iteration).
CACHE_FROM = 1 << 16
KEEP = 3  # versions kept per (kind, curve, iteration): a few checkouts side by side
FORMAT = b"1"  # bump when the layout of an entry changes
_HERE = Path(__file__).resolve().parent


def cache_root() -> Path | None:
    """Where entries live, or None when the cache is off."""
    if os.environ.get("SFC_VIEWER_CACHE", "").lower() in ("off", "0", "no"):
        return None
    base = os.environ.get("XDG_CACHE_HOME") or ""
    root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"  # XDG: absolute only
    return root / "sfc-viewer"


def source_files() -> list[Path]:
    """The files whose code decides what a cached curve or graph holds."""
    return [*sorted((_HERE / "curves").glob("*.py")), _HERE / "grid.py", Path(__file__)]


@lru_cache(maxsize=1)
def code_version() -> str:
    """The key of this code: a hash of ``source_files()`` and numpy's version."""
    return version_of(source_files())


def version_of(files: list[Path]) -> str:
    h = hashlib.sha256(FORMAT + np.__version__.encode())
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:20]


def cached_arrays(kind: str, curve: str, iteration: int, n: int,
                  build: Callable[[], dict[str, np.ndarray]],
                  version: str | None = None) -> dict[str, np.ndarray]:
    """The arrays ``build()`` gives for (``kind``, curve, iteration), read from the cache
    when an entry of this code ``version`` (default ``code_version()``) is there, else built
    and written.  ``n`` (the cells) decides whether the grid is worth caching."""
    root = cache_root()
    if root is None or n < CACHE_FROM:
        return build()
    entry = root / f"{kind}-{curve}-{iteration}-{version or code_version()}"
    try:
        names = (entry / "names").read_text().split()
        return {name: np.load(entry / f"{name}.npy", allow_pickle=False) for name in names}
    except (OSError, ValueError):
        pass  # a miss (or a torn or foreign entry): build it
    arrays = build()
    _write(entry, arrays)
    return arrays


def _write(entry: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write the entry whole or not at all: into a fresh directory, renamed into place (a
    second process writing the same entry loses the race harmlessly)."""
    tmp: str | None = None
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = tempfile.mkdtemp(prefix=".tmp-", dir=entry.parent)
        for name, a in arrays.items():
            np.save(Path(tmp) / f"{name}.npy", np.ascontiguousarray(a), allow_pickle=False)
        (Path(tmp) / "names").write_text(" ".join(arrays))
        os.rename(tmp, entry)
        tmp = None
        _prune(entry)
    except OSError:
        pass  # read-only or full: the next process builds it again
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _prune(entry: Path) -> None:
    """Drop the oldest entries of other code versions for the same grid beyond ``KEEP``."""
    prefix = entry.name.rsplit("-", 1)[0] + "-"
    others = sorted((p for p in entry.parent.iterdir() if p.name.startswith(prefix)),
                    key=lambda p: p.stat().st_mtime, reverse=True)
    for old in others[KEEP:]:
        if old != entry:
            shutil.rmtree(old, ignore_errors=True)
