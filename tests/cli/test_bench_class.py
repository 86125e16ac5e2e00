"""benchmarks/bench_class.py's scripted actions time only the action: no import runs inside
one (issue 28: imported inside the first cell click, the viewer's package loaded in the
tabs' process, 15 threads at once, and every first click read 1-12 s)."""

from __future__ import annotations

import builtins
import importlib.util
import sys

from helpers import ROOT


class _Tab:
    """What the actions use of a scripted tab (``class_client.ClassTab``)."""

    def __init__(self) -> None:
        self.sent: list[dict] = []

    def send(self, msg: dict) -> None:
        self.sent.append(msg)

    def wait_for(self, fn, timeout: float = 60.0):
        return fn()

    def find(self, label: str) -> str:
        return f"uuid-{label}"


def test_the_timed_actions_import_nothing(monkeypatch) -> None:
    spec = importlib.util.spec_from_file_location("bench_class",
                                                  ROOT / "benchmarks" / "bench_class.py")
    assert spec and spec.loader
    bench = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "bench_class", bench)
    spec.loader.exec_module(bench)
    tab = _Tab()
    imported: list[str] = []
    real = builtins.__import__

    def watched(name, *args, **kw):
        imported.append(name)
        return real(name, *args, **kw)

    builtins.__import__ = watched  # not monkeypatch: its own setattr imports
    try:
        bench.click_cell(tab, None, 3, 14)
        bench.gui_set(tab, "Iteration", 4)
    finally:
        builtins.__import__ = real
    assert imported == [], f"a timed action imported {imported}"
    click, update = tab.sent
    assert click["type"] == "ScenePointerMessage" and click["event_type"] == "click"
    assert update == {"type": "GuiUpdateMessage", "uuid": "uuid-Iteration",
                      "updates": {"value": 4}}
