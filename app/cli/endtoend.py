"""``sfc-viewer bench --end-to-end``: what a user waits for, the whole ``sfc-viewer run``
process on a million cells, against the planner's own time.

Each round runs, as fresh processes with stdout to a file (``> out.json``): Example 1 with
``--json``, the big map with ``--json``, Example 1 without, the big map without.  A round's
figure is (wall of the big run - wall of Example 1 the same way) / the big run's own
``metrics.seconds``: start-up that every command pays is left out, everything else (the
scenario, the graph, numba's machine code, the metrics, the coverage ground truth, the JSON)
counts.  Peak RSS is the child's own VmHWM, which it reports as it exits.  The machine is
shared: the best round is reported, with every round and the load average.
"""

from __future__ import annotations

import json
import mmap
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from app.cli.startup import ENTRY, EXAMPLE1, JIT_SWITCH, ROOT

JSON_BAR = 2.5
PLAIN_BAR = 1.5
RSS_BAR_BYTES = 1.5e9
SHM = "/dev/shm"
PEAK_MARK = "sfc-e2e peak kB:"
# Not os.wait4's ru_maxrss: Linux hands a child its parent's high-water mark at fork+exec,
# so a 1.2 GB pytest worker made a 60 MB `sfc-viewer run` read as 1.23 GB.  VmHWM belongs to
# the memory map that exec made, so the child reports it itself, last, on stderr.
MEASURED_ENTRY = (
    "import atexit, sys\n"
    "def _peak():\n"
    "    with open('/proc/self/status') as f:\n"
    "        kb = next((line.split()[1] for line in f if line.startswith('VmHWM:')), '')\n"
    f"    sys.stderr.write('\\n{PEAK_MARK} ' + kb + '\\n')\n"
    "atexit.register(_peak)\n" + ENTRY)


def _child(argv: list[str], out: Path) -> tuple[float, int]:
    """Wall seconds and peak RSS (bytes) of one process, its stdout to ``out``; ``argv``
    runs ``MEASURED_ENTRY``."""
    env = {k: v for k, v in os.environ.items() if k != JIT_SWITCH}
    with open(out, "wb") as sink:
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=sink, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[3:])} failed ({proc.returncode}): {err.strip()}")
    reported = re.findall(rf"^{PEAK_MARK} (\d+)$", err, re.MULTILINE)
    if not reported:  # no /proc: the inherited mark is still an upper bound
        return seconds, int(usage.ru_maxrss) * 1024
    return seconds, int(reported[-1]) * 1024  # kilobytes


def _planner_seconds(out: Path, as_json: bool) -> float:
    if as_json:  # found from the end, not by parsing 100 MB in this process (whose RSS
        with open(out, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            at = m.rfind(b'"metrics":{')  # the next child would inherit as its peak)
            found = re.match(rb'"metrics":\{[^{}]*"seconds":([-0-9.eE+]+)', m[at:at + 4096])
        if at < 0 or found is None:
            raise RuntimeError("no metrics.seconds in the --json output")
        return float(found.group(1))
    summary = re.search(r"planner ([0-9.]+) ms", out.read_text())
    if summary is None:
        raise RuntimeError(f"no planner time in the summary: {out.read_text()!r}")
    return float(summary.group(1)) / 1e3


def bench_end_to_end(repeat: int = 3, curve: str = "hilbert", iteration: int = 10,
                     fraction: float = 0.3, seed: int = 1, out_dir: str | None = None) -> dict:
    """The table of ``sfc-viewer bench --end-to-end``: one warm-up round (numba's cache and
    the graph cache filled), then ``repeat`` rounds; ``out.json`` in ``out_dir`` (default:
    /dev/shm where it exists, else the system's temporary directory)."""
    # The output goes to memory (tmpfs) where there is one: 100 MB written to this machine's
    # shared disk took anywhere from 0.03 to 0.7 s, the disk's mood rather than the run's.
    where = out_dir if out_dir is not None else SHM if os.path.isdir(SHM) else None
    with tempfile.TemporaryDirectory(prefix="sfc-e2e-", dir=where) as tmp:
        scenario = Path(tmp) / "big.json"
        scenario.write_text(json.dumps({
            "name": f"{curve} {iteration}, {fraction:.0%} random obstacles, seed {seed}",
            "curve": curve, "iteration": iteration,
            "obstacles": {"random": {"fraction": fraction, "seed": seed}}}))
        out = Path(tmp) / "out.json"
        written_to = str(Path(tmp).parent)

        def run(path: Path, as_json: bool) -> tuple[float, int]:
            argv = [sys.executable, "-c", MEASURED_ENTRY, "run", str(path)] + ["--json"] * as_json
            return _child(argv, out)

        run(scenario, True)
        load_before = os.getloadavg()[0]
        rounds = []
        for _ in range(repeat):
            row: dict[str, float] = {}
            for as_json, key in ((True, "json"), (False, "plain")):
                small, _ = run(EXAMPLE1, as_json)
                wall, rss = run(scenario, as_json)
                planner = _planner_seconds(out, as_json)
                row.update({f"{key}_wall": wall, f"{key}_example1_wall": small,
                            f"{key}_planner_seconds": planner, f"{key}_peak_rss_bytes": rss,
                            f"{key}_ratio": (wall - small) / planner})
                if as_json:
                    row["json_bytes"] = out.stat().st_size
            rounds.append({k: round(v, 6) for k, v in row.items()})
    best_json = min(r["json_ratio"] for r in rounds)
    best_plain = min(r["plain_ratio"] for r in rounds)
    peak = max(r["json_peak_rss_bytes"] for r in rounds)
    return {
        "scenario": {"curve": curve, "iteration": iteration,
                     "random": {"fraction": fraction, "seed": seed}},
        "repeat": repeat,
        "rounds": rounds,
        "best_json_ratio": best_json, "json_bar": JSON_BAR,
        "best_plain_ratio": best_plain, "plain_bar": PLAIN_BAR,
        "max_json_peak_rss_bytes": peak, "rss_bar_bytes": RSS_BAR_BYTES,
        "pass": best_json <= JSON_BAR and best_plain <= PLAIN_BAR and peak < RSS_BAR_BYTES,
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "cpus": os.cpu_count(),
        "output_dir": written_to,
    }
