"""sfc_core: online obstacle evasion on space-filling curves (Wakode & Sinha), with no UI.

Data flows one way: scenario -> grid and obstacles -> planner events -> metrics.  The names
below load on first use, so ``import sfc_core.curves`` stays cheap (no igraph, no numba)."""

from importlib import import_module

_EXPORTS = {
    "CURVES": "curves", "curve_cells": "curves", "get_curve": "curves",
    "CellGraph": "grid", "lattice_graph": "grid",
    "Metrics": "metrics", "compute_metrics": "metrics",
    "Event": "planner", "EventKind": "planner", "OnlineEvasionPlanner": "planner",
    "plan": "planner",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'sfc_core' has no attribute {name!r}")
