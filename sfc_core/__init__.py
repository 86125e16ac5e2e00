"""sfc_core: online obstacle evasion on space-filling curves (Wakode & Sinha), with no UI.

Data flows one way: scenario -> grid and obstacles -> planner events -> metrics."""

from .curves import CURVES, curve_cells, get_curve
from .grid import CellGraph, lattice_graph
from .metrics import Metrics, compute_metrics
from .planner import Event, EventKind, OnlineEvasionPlanner, plan

__all__ = [
    "CURVES", "CellGraph", "Event", "EventKind", "Metrics", "OnlineEvasionPlanner",
    "compute_metrics", "curve_cells", "get_curve", "lattice_graph", "plan",
]
