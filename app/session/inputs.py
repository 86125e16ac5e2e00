"""The session's input checks and guards: every bad value becomes a ``UserError`` whose
message starts with the action or field it is about, and no other exception escapes a
public method (a bug must not take a callback thread, or the server, down)."""

from __future__ import annotations

import functools
import logging
import math
from typing import Any

import numpy as np

from sfc_core.scenario import ScenarioError
from sfc_core.sensing import positive

log = logging.getLogger("app.session")


class UserError(ValueError):
    """Bad input from a user; the message starts with the action or field it is about."""


def number(value: Any, what: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise UserError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise UserError(f"{what} must be a finite number, got {value!r}")
    return v


def integer(value: Any, what: str) -> int:
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        return int(value)
    v = number(value, what)
    if v != int(v):
        raise UserError(f"{what} must be a whole number, got {value!r}")
    return int(v)


def coord(value: Any, what: str) -> int:
    """A cell coordinate: a whole number, or a float inside the cell (floored)."""
    return int(math.floor(number(value, what)))


def random_inputs(fraction: Any, clustering: Any, seed: Any) -> tuple[float, float, int]:
    """The Edit tab's random clutter (fraction, clustering, seed), checked, each message
    naming its field."""
    f = number(fraction, "random: fraction")
    c = number(clustering, "random: clustering")
    s = integer(seed, "random: seed")
    if not 0.0 <= f <= 1.0:
        raise UserError(f"random: fraction {f:g} must be in [0, 1]")
    if not 0.0 <= c < 1.0:
        raise UserError(f"random: clustering {c:g} must be in [0, 1)")
    if not 0 <= s < 2**63:
        raise UserError(f"random: seed {s} must be in 0..2^63-1")
    return f, c, s


def positive_number(value: Any, what: str) -> float:
    """A positive, finite number (the sensing inputs); UserError naming ``what``."""
    try:
        return positive(what, value.item() if isinstance(value, np.generic) else value)
    except ValueError as e:
        raise UserError(str(e)) from None


def guarded(action: str):
    """For methods that take the lock themselves: unexpected exceptions -> UserError."""

    def deco(fn):
        @functools.wraps(fn)
        def wrapper(self, *args, **kwargs):
            try:
                return fn(self, *args, **kwargs)
            except UserError:
                raise
            except ScenarioError as e:
                raise UserError(f"{action}: {e}") from None
            except Exception as e:  # a bug must not take the callback thread down
                log.exception("%s failed", action)
                # Cut short: an exception's text may quote what it was given.
                raise UserError(f"{action}: internal error ({type(e).__name__}: "
                                f"{str(e)[:80]})") from e

        return wrapper

    return deco


def public(action: str):
    """Take ``self.lock``, turn unexpected exceptions into UserError, and call
    ``self.notify()`` when ``self.version`` moved."""

    def deco(fn):
        guarded_fn = guarded(action)(fn)

        @functools.wraps(fn)
        def wrapper(self, *args, **kwargs):
            before = self.version
            try:
                with self.lock:
                    return guarded_fn(self, *args, **kwargs)
            finally:
                if self.version != before:
                    self.notify()

        return wrapper

    return deco
