"""The notebook API ``from app import share`` (issue 23): ``replay`` returns the share
pipeline's page, shown inline as an iframe whose ``srcdoc`` is the whole page, and saved as
the same file ``sfc-viewer share`` writes.  (The browser test plays the notebook's iframes.)"""

from __future__ import annotations

import html
import re

import pytest

from app import share
from app.pipeline.replay import label_texts, recording


def test_repr_html_is_an_iframe_holding_the_whole_page(tmp_path):
    run = share.replay("example1", fps=20)
    out = run._repr_html_()
    m = re.fullmatch(r'<iframe srcdoc="([^"]*)" title="([^"]*)" width="100%" '
                     r'height="(\d+)" style="[^"]*"></iframe>', out)
    assert m, out[:300]
    assert html.unescape(m.group(1)) == run.html  # nothing fetched: the page itself
    assert html.unescape(m.group(2)) == "Example 1: normal obstacles: sfc-viewer replay"
    assert run.frames == 67 and "67 frames of 66 steps" in repr(run)
    doc = recording(run.html)
    assert [t for t, _ in label_texts(doc, "/replay/head")][-1] == pytest.approx(66 / 20)
    saved = run.save(tmp_path / "e1.html")
    assert saved.read_text(encoding="utf-8") == run.html


def test_bad_input_names_the_option():
    with pytest.raises(ValueError, match=r"^--fps: 0 must be within"):
        share.replay("example1", fps=0)
    with pytest.raises(ValueError, match=r"^scenario: .*nope"):
        share.replay("nope")
