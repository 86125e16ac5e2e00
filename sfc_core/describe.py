"""Values from files, put into error messages safely.

An error names the field and what is wrong with it.  A value read from a file the user did
not write here (a ROS yaml named by a scenario, an uploaded map) is never echoed: it may be a
secret, and it may be megabytes long (issue 25, items 1 and 8).  ``describe`` says what kind
of value it is and how big; ``clip`` shows a value the user typed, cut to a few dozen
characters.
"""

from __future__ import annotations

import math

CLIP_CHARS = 40  # the most characters of any one value an error message shows


def _count(n: int, one: str, many: str | None = None) -> str:
    return f"{n:,} {one if n == 1 else (many or one + 's')}"


def describe(value: object) -> str:
    """What ``value`` is, without its content: "a string of 14 characters", "a list of 3
    items", "a mapping of 2 keys", "true", "nothing (null)", "a number", "infinity"."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and math.isnan(value):
            return "NaN"
        if isinstance(value, float) and math.isinf(value):
            return "infinity" if value > 0 else "minus infinity"
        return "a number"
    if isinstance(value, str):
        return f"a string of {_count(len(value), 'character')}"
    if isinstance(value, (bytes, bytearray)):
        return f"{_count(len(value), 'byte')} of binary data"
    if isinstance(value, dict):
        return f"a mapping of {_count(len(value), 'key')}"
    if isinstance(value, (list, tuple)):
        return f"a list of {_count(len(value), 'item')}"
    return f"a {type(value).__name__}"


def clip(value: object, limit: int = CLIP_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters (an ellipsis and the full length after a
    cut), for values the user gave in this very input."""
    if not isinstance(value, (str, int, float, bool)) and value is not None:
        return describe(value)  # never build the repr of a container: it may be huge
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 64:
        return f"a whole number of {len(hex(value)) - 2} hex digits"  # str() would be slow
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}… ({len(text):,} characters)"


def got(value: object) -> str:
    """What an error says it got: a short number as itself (``2``, ``-1.5``), anything else
    as ``describe`` says it (a string's content is never shown)."""
    if (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and abs(value) < 1e15):
        return f"{value:g}" if isinstance(value, float) else str(value)
    return describe(value)
