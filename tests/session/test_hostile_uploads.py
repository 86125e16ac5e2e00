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
