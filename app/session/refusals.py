"""The viewer's refusals of a feature on a kind of map: each line says why and what to do
instead, and docs/guide/map-kinds.md prints each one as it is (tests/test_map_kinds.py)."""

from __future__ import annotations

AGENTS_ON_MOSAIC = (
    "agents: a team shares one clock, a move a step between equal cells, and a mosaic's "
    "cells differ in size; set Agents to 1, or merge the regions back into one curve")
COMPARE_2D_ON_VOXELS = (
    "B's curve {curve} is 2D and the map shown is voxels on {shown}; pick a 3D curve for "
    "B (hilbert3d, gilbert3d, boustrophedon3d) or same as A")
COMPARE_CHANGING_CURVE = (
    "compare: B's curve {curve} would run this changing map static: its schedule is "
    "written on {drawn}'s waypoints; compare agent counts on {drawn} (B's agents), or "
    "save the map without its schedule first")
COMPARE_CHANGING_STRATEGY = (
    "compare: B's strategy {strategy}: a changing map runs the paper's rule only; "
    "compare agent counts instead (B's agents)")
VOXELS_CHANGING = (
    "scenario: {name!r} has obstacles that move, and the viewer draws voxels without a "
    "clock (their movers and spans would not be shown); sfc-viewer run plans it with its "
    "schedule, and the viewer shows it without 'dynamic'")
