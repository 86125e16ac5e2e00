"""JUnit XML of a check: the format CI systems read (Jenkins, GitLab, GitHub's test reporters).

The element and attribute names are the common schema's (Jenkins' junit-10.xsd):
``testsuites`` > ``testsuite`` (name, tests, failures, errors, skipped, time, timestamp) >
``testcase`` (name, classname, file, time) with a ``failure`` (message, type) when a bound
fails, an ``error`` when the file does not load or the run raised, and ``system-out`` with
every bound and the value got."""

from __future__ import annotations

import datetime
import socket
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from app.outputs import write_atomic

SUITE = "sfc-viewer check"


def _classname(label: str) -> str:
    """``static_scenarios/example1.json`` (a case's path from the folder given, with it) ->
    ``static_scenarios.example1``: test reporters group cases by the part before the last
    dot."""
    p = Path(label)
    parts = [*p.parent.parts, p.stem]
    return ".".join(x.replace(".", "_") for x in parts if x not in ("", ".", "..", "/")) or "case"


def _v(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return "none" if v is None else str(v)


def junit_tree(rows: list[dict[str, Any]], seconds: float) -> ET.ElementTree:
    status = [r["status"] for r in rows]
    counts = {"tests": str(len(rows)), "failures": str(status.count("fail")),
              "errors": str(status.count("error")), "skipped": "0", "time": f"{seconds:.3f}"}
    top = ET.Element("testsuites", {"name": SUITE, **counts})
    suite = ET.SubElement(top, "testsuite", {
        "name": SUITE, **counts,
        "timestamp": datetime.datetime.now().replace(microsecond=0).isoformat(),
        "hostname": socket.gethostname()})
    for r in rows:
        case = ET.SubElement(suite, "testcase", {
            "name": r["name"], "classname": _classname(r.get("label") or r["file"]),
            "file": r["file"],
            "time": f"{r.get('seconds', 0.0):.3f}"})
        if r["status"] == "error":
            ET.SubElement(case, "error", {"message": r["error"] or "error",
                                          "type": "bad input" if r.get("bad_input")
                                          else "run"}).text = r["error"]
        elif r["status"] == "fail":
            bad = [b for b in r["bounds"] if not b["passed"]]
            message = "; ".join(f"{b['key']}: got {_v(b['value'])}, expected {b['text']}"
                                for b in bad)
            ET.SubElement(case, "failure", {"message": message, "type": "bound"}).text = (
                "\n".join(f"expect.{b['key']} {b['text']}: got {_v(b['value'])}" for b in bad))
        if r["bounds"]:
            run = ", ".join(f"{k} {v}" for k, v in r.get("run", {}).items())
            ET.SubElement(case, "system-out").text = (
                f"run: {run}\n" + "\n".join(
                    f"{'pass' if b['passed'] else 'FAIL'} {b['key']} {b['text']}: got "
                    f"{_v(b['value'])}" for b in r["bounds"]) + "\n")
    ET.indent(top)
    return ET.ElementTree(top)


def write_junit(rows: list[dict[str, Any]], out: Path, seconds: float) -> None:
    """The XML, written atomically (OutputError naming ``--junit`` when it cannot be)."""
    tree = junit_tree(rows, seconds)

    def write(tmp: Path) -> None:
        tree.write(tmp, encoding="utf-8", xml_declaration=True)

    write_atomic(out, write, "--junit")
