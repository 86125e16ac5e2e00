"""viser's property type hints looked up once per props class (a shim for viser 1.1.1).

Why: every viser handle (a scene node, a GUI control) reads ``_prop_hints`` on its first
property assignment, and viser computes it per handle as a ``functools.cached_property``
calling ``typing.get_type_hints`` on the handle's props class.  That is slow (hundreds of
microseconds of ForwardRef evaluation), and in Python 3.11 ``cached_property`` holds one
lock for every instance of every class that uses it, so a class server's 31 tabs drawing
their scenes at once queued on that lock (``py-spy`` of ``benchmarks/bench_class.py``: a
third of the drawing threads' time, mostly building waypoint labels).  The hints depend only
on the props class, so one dict serves every handle; nothing else changes.

How: ``install`` replaces the descriptor on viser's ``AssignablePropsBase`` (idempotent).
"""

from __future__ import annotations

import typing
from typing import Any

from viser import _assignable_props_api as _api  # viser's own module: no public hook

_HINTS: dict[type, dict[str, Any]] = {}


def _prop_hints(self) -> dict[str, Any]:
    cls = type(self._impl.props)
    hints = _HINTS.get(cls)
    if hints is None:  # two threads may both compute it once: the same dict either way
        hints = _HINTS[cls] = typing.get_type_hints(cls)
    return hints


def install() -> None:
    """Serve every handle's ``_prop_hints`` from the per-class cache (idempotent)."""
    cls = _api.AssignablePropsBase
    if getattr(cls.__dict__.get("_prop_hints"), "fget", None) is _prop_hints:
        return
    cls._prop_hints = property(_prop_hints)  # type: ignore[assignment,method-assign]


def installed() -> bool:
    return getattr(_api.AssignablePropsBase.__dict__.get("_prop_hints"), "fget",
                   None) is _prop_hints
