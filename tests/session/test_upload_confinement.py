"""An uploaded scenario may name maps only inside static_scenarios/ (issue 17, item 1b): the
check runs on the decoded scenario, so a byte-order mark, another encoding, duplicate keys,
``../``, an absolute path or a symlink cannot make the server read any other file; and no
file read anywhere blocks on a FIFO or reads a device."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from helpers import ROOT as REPO

from app.session import Controller, UserError
from sfc_core.scenario import ScenarioError, load_scenario, parse_scenario

SECRET = "TOP-SECRET-LINE"


@pytest.fixture
def setting(tmp_path):
    """A static folder with one good map, a secret file beside it (outside), and a
    controller whose uploads are confined to that folder."""
    static = tmp_path / "static"
    static.mkdir()
    shutil.copy(REPO / "static_scenarios" / "example1.json", static / "example1.json")
    (static / "ok.map").write_text("type octile\nheight 2\nwidth 2\nmap\n..\n.@\n")
    secret = tmp_path / "secret.map"
    secret.write_text(f"type octile\nheight 1\nwidth 1\nmap\n{SECRET}\n")
    (static / "link.map").symlink_to(secret)
    c = Controller(static_dir=static, autosave=False)
    yield c, static, secret
    c.close()


def _doc(ref: str) -> str:
    return ('{"name": "t", "curve": "hilbert", "iteration": 3, "start": 0, '
            f'"obstacles": {{"map": "{ref}"}}}}')


def _refused(c: Controller, content: bytes) -> str:
    before = c.scenario_json()
    with pytest.raises(UserError) as e:
        c.load_upload("x.json", content)
    msg = str(e.value)
    assert SECRET not in msg and "root:" not in msg  # nothing of the file comes back
    assert c.scenario_json() == before  # the map is untouched
    return msg


@pytest.mark.parametrize("encode", [
    lambda d: d.encode(),
    lambda d: b"\xef\xbb\xbf" + d.encode(),  # the byte-order mark that slipped past before
], ids=["plain", "bom"])
@pytest.mark.parametrize("ref", ["../secret.map", "/etc/passwd", "{secret}", "link.map",
                                 "./../static/../secret.map", "sub/../../secret.map"])
def test_no_upload_reads_outside_the_static_folder(setting, encode, ref) -> None:
    c, static, secret = setting
    ref = ref.format(secret=secret)
    msg = _refused(c, encode(_doc(ref)))
    assert msg.startswith("upload x.json: obstacles.map: ")
    assert "outside static/" in msg or "must be a path relative to static/" in msg


def test_utf16_and_other_encodings_are_refused(setting) -> None:
    c, *_ = setting
    assert "not UTF-8 text" in _refused(c, _doc("../secret.map").encode("utf-16"))
    # without a BOM, UTF-16 of ASCII is valid UTF-8 with NULs in it: not JSON
    for content in (_doc("../secret.map").encode("utf-16-le"),
                    _doc("../secret.map").encode("utf-32-le")):
        assert _refused(c, content).startswith("upload x.json: scenario: not valid JSON")


def test_duplicate_keys_are_judged_as_the_loader_reads_them(setting) -> None:
    c, static, secret = setting
    # the last key wins in the decoder, and the check runs on what it decoded
    doc = ('{"name": "t", "iteration": 3, "obstacles": {"map": "ok.map", '
           f'"map": "{secret}"}}}}')
    assert "obstacles.map" in _refused(c, doc.encode())
    ok_last = ('{"name": "t", "iteration": 3, "obstacles": {"map": "../secret.map", '
               '"map": "ok.map"}}')
    c.load_upload("x.json", ok_last.encode())  # ... and a good last key is read
    assert c.snapshot().blocked.sum() > 0


def test_a_region_map_is_confined_too(setting) -> None:
    c, static, secret = setting
    doc = ('{"name": "m", "regions": [{"rect": [0, 0, 1, 1], "iteration": 2, '
           f'"obstacles": {{"map": "{secret}"}}}}]}}')
    msg = _refused(c, b"\xef\xbb\xbf" + doc.encode())
    assert msg.startswith("upload x.json: regions[0].obstacles.map: ")


def test_a_map_inside_the_folder_still_loads(setting) -> None:
    c, *_ = setting
    c.load_upload("x.json", _doc("ok.map").encode())
    assert int(c.snapshot().blocked.sum()) > 0


def test_the_confinement_is_the_loaders_own(tmp_path) -> None:
    (tmp_path / "in").mkdir()
    with pytest.raises(ScenarioError, match=r"^obstacles\.map: '\.\./x\.map' is outside in/"):
        parse_scenario(_doc("../x.map"), tmp_path / "in", confine=tmp_path / "in")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_fifos_devices_and_folders_are_refused_without_reading(tmp_path) -> None:
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)  # opening it for reading would block forever without a writer
    for path, kind in ((fifo, "a FIFO"), (Path("/dev/zero"), "a device"),
                       (tmp_path, "a directory")):
        with pytest.raises(ScenarioError, match=rf"^scenario: .* is {kind}, not a regular"):
            load_scenario(path)
    mapfifo = tmp_path / "m.map"
    os.mkfifo(mapfifo)
    with pytest.raises(ScenarioError, match=r"^obstacles\.map: .* is a FIFO"):
        parse_scenario(_doc(str(mapfifo)), tmp_path)
    with pytest.raises(ScenarioError, match=r"^obstacles\.map: .* is a device"):
        parse_scenario(_doc("/dev/zero"), tmp_path)


def test_an_autosave_that_is_a_fifo_does_not_stop_the_viewer(tmp_path) -> None:
    fifo = tmp_path / "last.json"
    os.mkfifo(fifo)
    c = Controller(autosave_path=fifo)
    assert c.snapshot().scenario_name.startswith("Example 1")
    c.saving.saver = None  # nothing to write into the FIFO on close
    c.close()
