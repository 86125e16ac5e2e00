"""viser's per-assignment cast with its aliases built once (``app.prop_hints``, issue 28):
the same values as viser 1.1.1's own, for every hint of every props class, without
building a typing alias per assignment."""

from __future__ import annotations

import sys
import typing

import numpy as np
from viser import _assignable_props_api as api
from viser import _messages

from app import prop_hints

SAMPLES = [np.zeros((3, 3), np.float64), np.ones(4, np.int64), (1.0, 2.0, 3.0),
           (np.zeros(2), np.ones(2)), "text", 3, 2.5, True, None, ((1, 2), (3, 4))]


def _hints() -> list[tuple[str, object]]:
    out = []
    for cls in vars(_messages).values():
        if isinstance(cls, type) and cls.__name__.endswith("Props"):
            out += list(typing.get_type_hints(cls).items())
    return out


def test_the_cast_is_vipers_own_value_for_every_hint() -> None:
    prop_hints.install()
    handle = object.__new__(api.AssignablePropsBase)
    hints = _hints()
    assert len(hints) > 100
    for name, hint in hints + [("colors", hint) for _, hint in hints[:40]]:
        for value in SAMPLES:
            try:
                want = prop_hints.VISER_CAST(handle, hint, value, name)
            except Exception as e:  # the same error, or none
                want = type(e)
            try:
                got = api.AssignablePropsBase._cast_value_recursive(handle, hint, value, name)
            except Exception as e:
                got = type(e)
            if isinstance(want, np.ndarray):
                assert isinstance(got, np.ndarray) and got.dtype == want.dtype
                np.testing.assert_array_equal(got, want)
            elif isinstance(want, tuple):
                assert type(got) is tuple and len(got) == len(want)
                for g, w in zip(got, want):
                    np.testing.assert_array_equal(g, w)
                    assert type(g) is type(w) and getattr(g, "dtype", None) == getattr(
                        w, "dtype", None)
            else:
                assert got is want or got == want, (name, hint, value)


def _typing_calls(cast, handle, hint) -> int:
    calls = [0]

    def count(frame, event, arg):
        if event == "call" and frame.f_code.co_filename.endswith("typing.py"):
            calls[0] += 1

    sys.setprofile(count)
    try:
        for _ in range(20):
            cast(handle, hint, "a label", "label")
    finally:
        sys.setprofile(None)
    return calls[0]


def test_an_assignment_builds_no_typing_alias() -> None:
    prop_hints.install()
    assert prop_hints.installed()
    handle = object.__new__(api.AssignablePropsBase)
    assert _typing_calls(prop_hints.VISER_CAST, handle, str) > 0  # viser's builds them
    assert _typing_calls(api.AssignablePropsBase._cast_value_recursive, handle, str) == 0
