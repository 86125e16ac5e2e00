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
