"""Shared test helpers (a plain module, so it never clashes with a conftest.py)."""

from __future__ import annotations

import numpy as np

from sfc_core.grid import graph_for  # noqa: F401  (re-exported for the tests)


def mask(n: int, indices) -> np.ndarray:
    out = np.zeros(n, dtype=bool)
    out[list(indices)] = True
    return out
