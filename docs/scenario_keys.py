"""The scenario format's keys, for the reference page (docs/scenarios.md).

Each row is a key, what it means and its bounds, written here, and one bad value.  The hook
(docs/hooks.py) adds the key's type and default, read from the msgspec structs, and the error
that the bad value really gets, from ``parse_scenario``; tests/test_docs_scenario_keys.py
holds every field of the structs to a row here, so a new key cannot go undocumented."""

from __future__ import annotations

from typing import Any

# (struct, field, what it is and its bounds, a bad value as a patch of BASE)
KEYS: list[tuple[str, str, str, dict[str, Any]]] = [
    ("ScenarioSpec", "name", "shown in the viewer's title and in `run --json`",
     {"name": 5}),
    ("ScenarioSpec", "description", "free text, shown under About this scenario",
     {"description": ["a", "list"]}),
    ("ScenarioSpec", "curve", "the space-filling curve: hilbert, moore, peano, zorder, "
     "boustrophedon, gilbert (2D), hilbert3d, gilbert3d, boustrophedon3d (3D)",
     {"curve": "spiral"}),
    ("ScenarioSpec", "iteration", "the curve's order: the grid is 2^k a side (3^k for peano); "
     "1..10 in 2D (peano 1..6), 1..7 in 3D", {"iteration": 11}),
    ("ScenarioSpec", "start", "the start waypoint (its index along the curve), 0..N-1; "
     "moved off a blocked cell with a warning", {"start": 64}),
    ("ScenarioSpec", "obstacles", "the obstacle sources below; they combine as a union",
     {"obstacles": [1, 2]}),
    ("ScenarioSpec", "regions", "a mosaic: squares of the unit square, each with its own "
     "curve, iteration and obstacles, visited in the order given", {"regions": [1]}),
    ("ScenarioSpec", "agents", "agents sharing the curve, 1..64", {"agents": 65}),
    ("ScenarioSpec", "starts", "one start per agent at most: a waypoint or a cell [x, y]",
     {"agents": 2, "starts": [[9, 9]]}),
    ("ScenarioSpec", "split", "how the curve is cut among the agents: balanced or equal",
     {"split": "thirds"}),
    ("ScenarioSpec", "dynamic", "obstacles that appear, vanish and move (see below)",
     {"dynamic": {"cells": []}}),
    ("ScenarioSpec", "expect", "what a run must show, so the file is a test case for "
     "`sfc-viewer check`: bounds named after `run --json` metrics, e.g. "
     '`{"coverage": {"min": 100}, "moves": {"max": 60}}`', {"expect": {"moves": {"min": 3}}}),
    ("ScenarioSpec", "patience", "steps to wait on a route cell a mover holds; 0 or more",
     {"patience": -1}),
    ("ScenarioSpec", "retry", "steps before a detected cell of a changing map is tried again; "
     "1 or more", {"retry": 0}),
    ("ScenarioSpec", "retries", "tries of a detected cell at most; 0 or more",
     {"retries": -1}),
    ("Obstacles", "indices", "blocked waypoints, by index along the curve",
     {"obstacles": {"indices": [64]}}),
    ("Obstacles", "cells", "blocked cells [x, y] ([x, y, z] on a 3D curve), x right, y up",
     {"obstacles": {"cells": [[8, 0]]}}),
    ("Obstacles", "shapes", "rect, circle, polygon (2D) or box, sphere, cylinder (3D) in "
     "the unit square; a cell is blocked when its centre is inside",
     {"obstacles": {"shapes": [{"type": "circle", "center": [0.5, 0.5], "radius": -1}]}}),
    ("Obstacles", "random", "seeded clutter: `count` cells or a `fraction`, with "
     "`clustering` in [0, 1) and a `seed`", {"obstacles": {"random": {"fraction": 1.5}}}),
    ("Obstacles", "map", "a MovingAI `.map` file, relative to the scenario, placed at the "
     "bottom left", {"obstacles": {"map": "no-such.map"}}),
    ("Obstacles", "floors", "MovingAI maps stacked as the layers of a 3D curve",
     {"obstacles": {"floors": ["a.map"]}}),
    ("Obstacles", "ros_map", "a ROS map_server `.yaml` and its image",
     {"obstacles": {"ros_map": "no-such.yaml"}}),
    ("Obstacles", "unknown", "how a ros_map's unknown cells count: blocked or free",
     {"obstacles": {"unknown": "free"}}),
    ("Obstacles", "generate", "a seeded maze or floor of rooms (kind, seed, corridor)",
     {"obstacles": {"generate": {"kind": "cave"}}}),
    ("RandomSpec", "count", "exactly this many cells, 0..N-1 (never the start)",
     {"obstacles": {"random": {"count": -1}}}),
    ("RandomSpec", "fraction", "round(fraction × N) cells, in [0, 1]",
     {"obstacles": {"random": {"fraction": 1.5}}}),
    ("RandomSpec", "clustering", "0 scatters the cells, towards 1 they grow in blobs; [0, 1)",
     {"obstacles": {"random": {"fraction": 0.1, "clustering": 2}}}),
    ("RandomSpec", "seed", "the random seed", {"obstacles": {"random": {"seed": "x"}}}),
    ("GenerateSpec", "kind", "maze, rooms or recursive_division",
     {"obstacles": {"generate": {"kind": "cave"}}}),
    ("GenerateSpec", "seed", "the random seed",
     {"obstacles": {"generate": {"kind": "maze", "seed": "x"}}}),
    ("GenerateSpec", "corridor", "a corridor's width in cells, 1..64",
     {"obstacles": {"generate": {"kind": "maze", "corridor": 0}}}),
    ("RegionSpec", "rect", "[x0, y0, x1, y1] inside the unit square",
     {"regions": [{"rect": [0, 0, 2, 1], "iteration": 2}]}),
    ("RegionSpec", "iteration", "the region's own iteration",
     {"regions": [{"rect": [0, 0, 1, 1], "iteration": 0}]}),
    ("RegionSpec", "curve", "the region's own curve (2D)",
     {"regions": [{"rect": [0, 0, 1, 1], "iteration": 2, "curve": "spiral"}]}),
    ("RegionSpec", "obstacles", "the region's own obstacles, on its own lattice",
     {"regions": [{"rect": [0, 0, 1, 1], "iteration": 2, "obstacles": {"indices": [99]}}]}),
    ("DynamicEntry", "cells", "cells blocked while appear <= t < vanish",
     {"dynamic": [{"cells": [[9, 9]], "appear": 0}]}),
    ("DynamicEntry", "indices", "waypoints blocked while appear <= t < vanish",
     {"dynamic": [{"indices": [64], "appear": 0}]}),
    ("DynamicEntry", "appear", "the step the cells appear, 0 or more",
     {"dynamic": [{"cells": [[1, 1]], "appear": -1}]}),
    ("DynamicEntry", "vanish", "the step they vanish (null: never), after appear",
     {"dynamic": [{"cells": [[1, 1]], "appear": 5, "vanish": 2}]}),
    ("DynamicEntry", "mover", "a mover's walk: cells, each next to the one before",
     {"dynamic": [{"mover": [[1, 1], [3, 3]]}]}),
    ("DynamicEntry", "start", "the step the mover sets off, 0 or more",
     {"dynamic": [{"mover": [[1, 1], [1, 2]], "start": -1}]}),
    ("DynamicEntry", "loop", "the walk starts again at its first cell when it ends",
     {"dynamic": [{"mover": [[1, 1], [1, 2]], "loop": 3}]}),
    ("DynamicEntry", "random_movers", "this many movers on seeded random walks, 0 or more",
     {"dynamic": [{"random_movers": -1}]}),
    ("DynamicEntry", "seed", "the random movers' seed",
     {"dynamic": [{"random_movers": 2, "seed": "x"}]}),
    ("DynamicEntry", "from", "the step the random movers set off, 0 or more",
     {"dynamic": [{"random_movers": 2, "from": -1}]}),
]

BASE: dict[str, Any] = {"curve": "hilbert", "iteration": 3}
