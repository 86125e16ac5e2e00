"""The viewer process's free heap handed back to the system (glibc; a no-op elsewhere).

Why: in the 10-minute soak (issue 25) the server's RSS grew 17 % (394 -> 461 MB) while
tracemalloc, which sees Python's and numpy's allocations, found 3 MB more live memory than
after the first minute.  The rest is glibc keeping freed memory: each thread that allocates
under contention gets an arena of its own (viser runs callbacks in a 32-thread pool, and we
add the drawing loop, runs to end, uploads), and an arena's free pages are kept, not
returned.  So the viewer caps the arenas at ``ARENAS`` and trims the free heap every
``TRIM_EVERY_S`` seconds from its loop.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

ARENAS = 2  # glibc's default is 8 per core
TRIM_EVERY_S = 30.0
_M_ARENA_MAX = -8  # mallopt's parameter number (glibc's malloc.h)


def _libc():
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return libc if hasattr(libc, "malloc_trim") and hasattr(libc, "mallopt") else None
    except OSError:
        return None


def limit_arenas(n: int = ARENAS) -> bool:
    """Cap glibc's malloc arenas at ``n`` for the threads that start from now on."""
    libc = _libc()
    return bool(libc is not None and libc.mallopt(_M_ARENA_MAX, int(n)))


def trim() -> bool:
    """Hand the heap's free pages back to the system; True if any were."""
    libc = _libc()
    return bool(libc is not None and libc.malloc_trim(0))
