"""viser's property type hints looked up once per props class (a shim for viser 1.1.1).

Why: every viser handle (a scene node, a GUI control) reads ``_prop_hints`` on its first
property assignment, and viser computes it per handle as a ``functools.cached_property``
calling ``typing.get_type_hints`` on the handle's props class.  That is slow (hundreds of
microseconds of ForwardRef evaluation), and in Python 3.11 ``cached_property`` holds one
lock for every instance of every class that uses it, so a class server's 31 tabs drawing
their scenes at once queued on that lock (``py-spy`` of ``benchmarks/bench_class.py``: a
third of the drawing threads' time, mostly building waypoint labels).  The hints depend only
on the props class, so one dict serves every handle; nothing else changes.

The same for the cast every assignment goes through: viser's
``AssignablePropsBase._cast_value_recursive`` compares the hint with ``npt.NDArray[...]``
aliases it builds anew at every call (typing's subscription: 20-80 us an assignment, a tenth
of a class server's interpreter time under ``benchmarks/bench_class.py``).  Here the four
aliases are built once; the cast is viser 1.1.1's, line for line.

How: ``install`` replaces the descriptor and the method on viser's ``AssignablePropsBase``
(idempotent).
"""

from __future__ import annotations

import typing
from typing import Any

import numpy as np
import numpy.typing as npt
from viser import _assignable_props_api as _api  # viser's own module: no public hook

_HINTS: dict[type, dict[str, Any]] = {}


def _prop_hints(self) -> dict[str, Any]:
    cls = type(self._impl.props)
    hints = _HINTS.get(cls)
    if hints is None:  # two threads may both compute it once: the same dict either way
        hints = _HINTS[cls] = typing.get_type_hints(cls)
    return hints


VISER_CAST = _api.AssignablePropsBase._cast_value_recursive  # viser's own (tests compare)
_F16 = npt.NDArray[np.float16]
_F32 = npt.NDArray[np.float32]
_F64 = npt.NDArray[np.float64]
_U8 = npt.NDArray[np.uint8]


def _cast_value_recursive(self, hint: Any, value: Any, prop_name: str) -> Any:
    """viser 1.1.1's cast of an assigned value to its hint, with the aliases built once."""
    if hint == _F16:
        return np.asarray(value).astype(np.float16)
    elif hint == _F32:
        return np.asarray(value).astype(np.float32)
    elif hint == _F64:
        return np.asarray(value).astype(np.float64)
    elif hint == _U8 and "color" in prop_name:
        return _api.colors_to_uint8(value)
    if isinstance(value, np.ndarray):
        return value
    if (
        isinstance(value, tuple)
        and hasattr(hint, "__origin__")
        and hint.__origin__ is tuple
        and hasattr(hint, "__args__")
        and len(hint.__args__) == 2
        and hint.__args__[1] is ...
    ):
        element_type = hint.__args__[0]
        return tuple(_cast_value_recursive(self, element_type, item, prop_name)
                     for item in value)
    return value


def install() -> None:
    """Serve every handle's ``_prop_hints`` from the per-class cache, and cast with the
    aliases built once (idempotent)."""
    cls = _api.AssignablePropsBase
    if installed():
        return
    cls._prop_hints = property(_prop_hints)  # type: ignore[assignment,method-assign]
    cls._cast_value_recursive = _cast_value_recursive  # type: ignore[method-assign]


def installed() -> bool:
    cls = _api.AssignablePropsBase
    return (getattr(cls.__dict__.get("_prop_hints"), "fget", None) is _prop_hints
            and cls.__dict__.get("_cast_value_recursive") is _cast_value_recursive)
