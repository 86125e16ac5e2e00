"""The compiled one-pass metrics (``length_and_turns``) give exactly the numpy forms'
values: the same float for the length (numpy's own pairwise sum of the same hypots), the
same turn count, in 2D and 3D, on planner paths with revisits and reversals."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sfc_core.grid import graph_for
from sfc_core.metrics import COMPILED_FROM, count_turns, length_and_turns, measure_path, \
    path_length
from sfc_core.planner import plan


def _numpy_length(centres: np.ndarray, path: np.ndarray) -> float:
    steps = np.diff(centres[path], axis=0)
    return float(functools.reduce(np.hypot, steps.T).sum())


def _numpy_turns(centres: np.ndarray, path: np.ndarray) -> int:
    steps = np.diff(centres[path], axis=0)
    with np.errstate(invalid="ignore"):  # a zero step: NaN, no turn, as in count_turns
        unit = steps / np.linalg.norm(steps, axis=1, keepdims=True)
    return int((np.abs(unit[1:] - unit[:-1]).sum(axis=1) > 1e-9).sum())


@pytest.mark.parametrize("curve,iteration,fraction", [
    ("hilbert", 7, 0.3), ("zorder", 6, 0.2), ("peano", 5, 0.25), ("hilbert3d", 4, 0.3),
    ("boustrophedon", 6, 0.0)])
def test_compiled_metrics_equal_the_numpy_forms(curve, iteration, fraction) -> None:
    g = graph_for(curve, iteration)
    blocked = np.random.default_rng(3).random(g.n) < fraction
    blocked[[0, *g.neighbours(0)]] = False  # the start is never walled in
    path = plan(g, blocked, 0).path
    assert len(path) >= COMPILED_FROM  # the long path goes through the compiled pass
    want = (_numpy_length(g.centres, path), _numpy_turns(g.centres, path))
    assert length_and_turns(g.centres, path) == want  # exactly, not approximately
    assert measure_path(g.centres, path) == want
    assert (path_length(g.centres, path), count_turns(g.centres, path)) == want
    short = path[:200]
    assert measure_path(g.centres, short) == length_and_turns(g.centres, short)


def test_a_wait_and_a_reversal() -> None:
    centres = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    path = np.array([0, 1, 1, 2, 1, 0], np.int32)  # a zero step (NaN: no turn), a reversal
    assert length_and_turns(centres, path) == (_numpy_length(centres, path),
                                               _numpy_turns(centres, path))
    assert length_and_turns(centres, np.array([0], np.int32)) == (0.0, 0)
