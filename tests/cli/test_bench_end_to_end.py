"""``sfc-viewer bench --end-to-end``: the table's figures come from real child processes (a
round's ratio is its own walls and planner seconds), never from a fixed number."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from app.cli.endtoend import MEASURED_ENTRY, _child, bench_end_to_end
from app.cli.startup import EXAMPLE1


@pytest.mark.subprocess
def test_the_table_is_made_of_its_rounds(tmp_path) -> None:
    table = bench_end_to_end(repeat=1, iteration=7, out_dir=str(tmp_path))
    (row,) = table["rounds"]
    for key in ("json", "plain"):
        assert row[f"{key}_wall"] > row[f"{key}_planner_seconds"] > 0
        assert row[f"{key}_example1_wall"] > 0
        assert row[f"{key}_ratio"] == pytest.approx(
            (row[f"{key}_wall"] - row[f"{key}_example1_wall"]) / row[f"{key}_planner_seconds"],
            abs=2e-3, rel=2e-3)
        assert 10e6 < row[f"{key}_peak_rss_bytes"] < 1.5e9
    assert row["json_bytes"] > 100_000  # 16,384 cells' document
    assert table["best_json_ratio"] == row["json_ratio"]
    assert table["output_dir"] == str(tmp_path)
    assert not list(tmp_path.iterdir())  # its temporary files are gone


@pytest.mark.subprocess
def test_a_childs_peak_is_its_own_not_the_bench_processs(tmp_path) -> None:
    # Linux hands a forked child its parent's high-water mark (what ru_maxrss reports), so
    # with the parent holding 600 MB a ~100 MB Example 1 run read as 0.7 GB before the fix.
    held = np.ones(600_000_000 // 8)
    argv = [sys.executable, "-c", MEASURED_ENTRY, "run", str(EXAMPLE1)]
    _, peak = _child(argv, tmp_path / "out.txt")
    assert held.sum() > 0
    assert 10e6 < peak < 400e6
    assert "moves 56" in (tmp_path / "out.txt").read_text()  # the run itself is untouched
