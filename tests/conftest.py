from __future__ import annotations

import numpy as np
import pytest

from sfc_core.curves import curve_cells
from sfc_core.grid import lattice_graph

_graphs: dict = {}


def graph_for(curve: str, iteration: int):
    key = (curve, iteration)
    if key not in _graphs:
        _graphs[key] = lattice_graph(curve_cells(curve, iteration))
    return _graphs[key]


def mask(n: int, indices) -> np.ndarray:
    out = np.zeros(n, dtype=bool)
    out[list(indices)] = True
    return out


@pytest.fixture
def hilbert3():
    return graph_for("hilbert", 3)
