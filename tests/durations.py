"""The seconds each test file took in a measured run of the whole suite, for the order in
which ``make test``'s workers take the files (tests/conftest.py): longest first, so that no
worker starts a long file when the others are nearly done.

    .venv/bin/python -m pytest -n 4 --dist loadfile --no-loadscope-reorder --junitxml=/tmp/suite.xml
    .venv/bin/python tests/durations.py /tmp/suite.xml     # rewrites tests/durations.json
"""

from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

TABLE = Path(__file__).with_name("durations.json")


def file_seconds(junit_xml: Path) -> dict[str, float]:
    """Seconds per test file ("tests/browser/test_x.py") summed over its test cases."""
    seconds: Counter[str] = Counter()
    for case in ET.parse(junit_xml).getroot().iter("testcase"):
        path = case.get("classname", "").replace(".", "/") + ".py"
        seconds[path] += float(case.get("time") or 0.0)
    return {k: round(v, 1) for k, v in seconds.most_common()}


def load() -> dict[str, float]:
    return json.loads(TABLE.read_text(encoding="utf-8")) if TABLE.is_file() else {}


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: tests/durations.py JUNIT_XML", file=sys.stderr)
        return 2
    table = file_seconds(Path(argv[0]))
    TABLE.write_text(json.dumps(table, indent=1) + "\n", encoding="utf-8")
    print(f"{len(table)} files, {sum(table.values()):.0f} s in all -> {TABLE}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
