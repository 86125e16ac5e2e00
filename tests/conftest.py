"""Fixtures shared by the controller and server-level tests: a Controller with its autosave
in the test's own folder, and the whole viewer (controller, view, panel) on 127.0.0.1 with
no render loop, driven by ``app.refresh()``."""

from __future__ import annotations

import pytest


@pytest.fixture
def ctl(tmp_path):
    from app.session import Controller

    c = Controller(autosave_path=tmp_path / "autosave.json")
    yield c
    c.close()


@pytest.fixture
def app(tmp_path):
    from app.viewer import build_app

    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    yield a
    a.stop()


def pytest_collection_modifyitems(session, config, items):
    # `--dist loadfile` hands the files out in this order: the long files first (browser, then
    # those starting other programs), so that both workers finish together on the many short
    # ones instead of one waiting for the other's last long file (a clean CI was 39 % idle).
    heavy = {item.path for item in items if item.get_closest_marker("subprocess")}
    items.sort(key=lambda item: 0 if "/browser/" in str(item.path) else
               1 if item.path in heavy else 2)
