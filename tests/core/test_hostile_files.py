"""Hostile files (issue 25): a YAML alias bomb, values echoed from files, decompression and
amplification bombs.  Each is refused in one short line, in a small multiple of the file's
size of memory."""

from __future__ import annotations

import pytest

from sfc_core.map.ros import parse_ros_yaml, read_ros_map


def alias_bomb(levels: int, key: str = "origin") -> str:
    """The issue's reproducer, ``origin: [&l7 [&l6 [ ... &l0 [x,x,...], *l0 x9] ...], *l7
    x9]``: each level a list of the one below and nine aliases of it, so 10**(levels + 1)
    leaves from a few hundred bytes."""
    body = "&l0 [x,x,x,x,x,x,x,x,x,x]"
    for i in range(1, levels):
        body = f"&l{i} [{body}" + f", *l{i - 1}" * 9 + "]"
    body = f"[{body}" + f", *l{levels - 1}" * 9 + "]"
    return f"image: floor.pgm\nresolution: 0.05\n{key}: {body}\nnegate: 0\n"


@pytest.mark.parametrize("key", ["origin", "mode", "negate"])
def test_a_yaml_alias_bomb_is_refused_at_its_first_alias(key) -> None:
    text = alias_bomb(8, key)
    assert len(text) < 1200
    with pytest.raises(ValueError) as e:
        parse_ros_yaml(text, "laughs.yaml")
    msg = str(e.value)
    assert msg.startswith("laughs.yaml: not valid YAML (line 3): an alias"), msg
    assert len(msg) < 200 and "\n" not in msg


def test_the_message_of_a_bad_value_is_one_short_line() -> None:
    """A five-level bomb expanded (before aliases were refused) gave a 5.2 MB "one line";
    a huge list without aliases still gives a line of a few dozen characters."""
    text = "image: f.pgm\nresolution: 0.05\norigin: [" + ",".join(["x"] * 100_000) + "]\n"
    with pytest.raises(ValueError) as e:
        parse_ros_yaml(text, "big.yaml")
    msg = str(e.value)
    assert msg == ("big.yaml: origin: must be [x, y, yaw], three finite numbers, got a list "
                   "of 100,000 items")


@pytest.mark.parametrize("line, field", [
    ("resolution: SECRETTOKEN123", "resolution: must be a finite number, got a string of "
                                   "14 characters"),
    ("mode: SECRETTOKEN123", "mode: must be one of trinary, scale, raw, got a string of 14 "
                             "characters"),
    ("negate: SECRETTOKEN123", "negate: must be 0 or 1, got a string of 14 characters"),
    ("origin: SECRETTOKEN123", "origin: must be [x, y, yaw], three finite numbers, got a "
                               "string of 14 characters"),
    ("SECRETTOKEN123: 1", "an unknown key (a string of 14 characters)"),
])
def test_errors_never_echo_a_string_read_from_the_yaml(tmp_path, line, field) -> None:
    base = {"image": "image: s.pgm", "resolution": "resolution: 0.05",
            "origin": "origin: [0, 0, 0]", "mode": "", "negate": ""}
    key = line.split(":")[0]
    base[key] = line
    if key not in base or key == "SECRETTOKEN123":
        base["extra"] = line
    (tmp_path / "secret.yaml").write_text("\n".join(v for v in base.values() if v) + "\n")
    with pytest.raises(ValueError) as e:
        read_ros_map(tmp_path / "secret.yaml")
    msg = str(e.value)
    assert field in msg, msg
    assert "SECRETTOKEN123" not in msg
