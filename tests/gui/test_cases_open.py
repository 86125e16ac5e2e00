"""Files > Test cases > Open (issue 30): a case is loaded with the viewer's strategy and agents
set as its ``expect`` runs it, so the run on screen is the one the case checks."""

from __future__ import annotations

import json

import pytest
from helpers import STATIC

from app.gui.cases_gallery import CasesGallery
from app.session import Controller

BARE = {k: v for k, v in json.loads((STATIC / "example1.json").read_text()).items()
        if k != "expect"}


class _Ctx:
    def __init__(self) -> None:
        self.notes: list[tuple[str, str]] = []

    def stop_run(self) -> None:
        pass

    def notify(self, client, title, body, color="red", error=True) -> None:
        self.notes.append((title, body))


@pytest.fixture
def opener():
    c = Controller(None, autosave=False)
    g = CasesGallery.__new__(CasesGallery)  # its controls are viser's; only Open is tested
    g.controller, g.ctx = c, _Ctx()
    yield g
    c.close()


def test_open_sets_the_run_the_case_checks(opener, tmp_path) -> None:
    c = opener.controller
    path = tmp_path / "ba.json"
    path.write_text(json.dumps({**BARE, "name": "ba", "expect": {"strategy": "ba-star",
                                                                 "moves": {"max": 69}}}))
    opener.open(None, path)
    assert c.strategy == "ba-star" and c.snapshot().scenario_name == "ba"
    assert "strategy ba-star, as the case's expect runs it" in opener.ctx.notes[-1][1]
    team = tmp_path / "team.json"
    team.write_text(json.dumps({**BARE, "name": "team", "expect": {"agents": 3,
                                                                   "moves": {"max": 99}}}))
    opener.open(None, team)  # from ba-star: the paper's rule first, then three agents
    assert (c.strategy, c.agents) == ("paper", 3)
    plain = tmp_path / "plain.json"
    plain.write_text(json.dumps({**BARE, "name": "plain", "expect": {"moves": {"max": 56}}}))
    opener.open(None, plain)
    assert (c.strategy, c.agents) == ("paper", 1)  # the file's own agents: one
