"""End to end (issue 16): the whole ``sfc-viewer run`` process on a million cells against
the planner's own time, with and without ``--json``, and the peak RSS.

    .venv/bin/python benchmarks/bench_end_to_end.py [--repeat 3] [--json out.json]

The same table as ``sfc-viewer bench --end-to-end`` (``app.cli.endtoend``): Hilbert
iteration 10, 30 % random obstacles, seed 1; a round's figure is (wall of the run - wall of
the same command on Example 1) / the run's ``metrics.seconds``; bars 2.5x with ``--json``,
1.5x without, peak RSS under 1.5 GB.  Best round of ``--repeat`` (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.cli.endtoend import bench_end_to_end  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--iteration", type=int, default=10)
    ap.add_argument("--json", help="also write the table here")
    ap.add_argument("--out-dir", help="where out.json goes (default /dev/shm, else /tmp)")
    args = ap.parse_args()
    table = bench_end_to_end(args.repeat, iteration=args.iteration, out_dir=args.out_dir)
    text = json.dumps(table, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0 if table["pass"] else 1


if __name__ == "__main__":
    sys.exit(main())
