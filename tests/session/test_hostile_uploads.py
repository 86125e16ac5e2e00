"""Issue 25 in the viewer's session: hostile uploads are refused in one short line, in a
small multiple of their size of memory, and leave the map as it was."""

from __future__ import annotations

import pytest
from core.test_hostile_files import alias_bomb

from app.session import UserError


def test_an_uploaded_yaml_alias_bomb_is_refused_at_once(ctl) -> None:
    """Uploaded, it froze the viewer for 38 s and peaked at 2.78 GB."""
    before = ctl.snapshot().blocked.copy()
    with pytest.raises(UserError) as e:
        ctl.load_upload("laughs.yaml", alias_bomb(8).encode())
    assert str(e.value).startswith("upload laughs.yaml: not valid YAML (line 3): an alias")
    assert len(str(e.value)) < 200
    assert (ctl.snapshot().blocked == before).all()


@pytest.fixture
def confined(tmp_path):
    """A controller whose uploads may name maps in its own static folder only."""
    from app.session import Controller

    static = tmp_path / "static"
    (static / "maps").mkdir(parents=True)
    c = Controller(static_dir=static, autosave=False)
    yield c, static
    c.close()


def _naming(ref: str) -> bytes:
    return ('{"name": "t", "curve": "hilbert", "iteration": 3, "start": 0, '
            f'"obstacles": {{"ros_map": "{ref}"}}}}').encode()


def test_an_upload_naming_a_yaml_never_gets_its_values_back(confined) -> None:
    """ "resolution: 'SECRETTOKEN123' must be a finite number" (issue 25, item 8)."""
    c, static = confined
    (static / "maps" / "secret.yaml").write_text(
        "image: s.pgm\nresolution: SECRETTOKEN123\norigin: [0, 0, 0]\n")
    with pytest.raises(UserError) as e:
        c.load_upload("x.json", _naming("maps/secret.yaml"))
    msg = str(e.value)
    assert "resolution: must be a finite number, got a string of 14 characters" in msg
    assert "SECRETTOKEN123" not in msg


def test_an_upload_naming_an_image_outside_is_told_so_without_its_name(confined) -> None:
    c, static = confined
    (static / "maps" / "out.yaml").write_text(
        "image: ../../SECRET-NAME.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(UserError) as e:
        c.load_upload("x.json", _naming("maps/out.yaml"))
    assert "image: the image it names is outside static/" in str(e.value)
    assert "SECRET-NAME" not in str(e.value)


@pytest.mark.parametrize("kind", ["a FIFO", "a directory"])
def test_a_fifo_or_a_folder_is_named_without_the_servers_path(confined, kind) -> None:
    import os

    c, static = confined
    target = static / "maps" / "m.yaml"
    if kind == "a FIFO":
        os.mkfifo(target)
    else:
        target.mkdir()
    with pytest.raises(UserError) as e:
        c.load_upload("x.json", _naming("maps/m.yaml"))
    msg = str(e.value)
    assert f"is {kind}" in msg, msg
    assert str(static) not in msg and "/maps/" not in msg.replace("'maps/", ""), msg
    assert "m.yaml" in msg
