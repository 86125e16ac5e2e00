"""A scenario's ``expect``: the bounds a run of it must meet, so a file is a test case (issue 30).

Each bound is named after a metric of ``sfc-viewer run --json`` and written as one of
``{"max": 80}``, ``{"min": 99.5}``, ``{"equals": 51}`` or ``{"between": [a, b]}``; which of
them a metric takes is fixed (``KINDS``): a coverage is held to a minimum, moves to a
maximum, the detected count to an exact value or a range.  ``finished`` is a plain boolean.
Three optional overrides say which run is meant (``strategy``, ``agents``, ``curve``) and
``trajectory`` names the smoothing behind ``max_curvature`` and ``min_clearance_truth``::

    "expect": {"moves": {"max": 56}, "coverage": {"min": 100}, "detected": {"equals": 9},
               "finished": true, "agents": 2}

Lemma 1 of the paper is what ``coverage`` checks: every free cell reachable from the start is
visited, so ``{"min": 100}`` holds on any map (``reachable`` pins the map's side of it).

msgspec checks the structure (an unknown metric, a bound that is not a number); ``check_expect``
the meaning (a kind the metric does not take, a range the wrong way round), each as ONE line
that starts with the key (``expect.moves: ...``).  ``evaluate`` runs the scenario and compares.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import msgspec

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["Bound", "Expect", "KINDS", "OVERRIDES", "bounds_of", "check_expect", "describe",
           "expect_from_values", "holds"]

Number = int | float


class Bound(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """One bound as written: exactly one of its keys is set."""

    max: Number | None = None
    min: Number | None = None
    equals: Number | None = None
    between: tuple[Number, Number] | None = None

    @property
    def kind(self) -> str | None:
        set_ = [k for k in ("max", "min", "equals", "between") if getattr(self, k) is not None]
        return set_[0] if len(set_) == 1 else None


class Expect(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True,
             kw_only=True):
    """The ``expect`` key as written (structure only; ``check_expect`` checks the meaning)."""

    # Which run the bounds are about (None: the scenario's own, the paper's rule).
    strategy: str | None = None
    agents: int | None = None
    curve: str | None = None
    trajectory: str | None = None  # arc (None), dubins or spline: for the two trajectory keys
    # The bounds, named after run --json's metrics.
    coverage: Bound | None = None
    moves: Bound | None = None
    revisits: Bound | None = None
    makespan: Bound | None = None
    detected: Bound | None = None
    undetected: Bound | None = None
    finished: bool | None = None
    reachable: Bound | None = None
    never_free_when_sensed: Bound | None = None
    max_curvature: Bound | None = None
    min_clearance_truth: Bound | None = None


# The kinds each metric takes, in the order a table shows them; ``finished`` is a boolean.
KINDS: dict[str, tuple[str, ...]] = {
    "coverage": ("min",),
    "moves": ("max",),
    "revisits": ("max",),
    "makespan": ("max",),
    "detected": ("equals", "between"),
    "undetected": ("equals", "between"),
    "finished": (),
    "reachable": ("equals",),
    "never_free_when_sensed": ("max",),
    "max_curvature": ("max",),
    "min_clearance_truth": ("min",),
}
OVERRIDES = ("strategy", "agents", "curve", "trajectory")
COUNTS = {"moves", "revisits", "makespan", "detected", "undetected", "reachable",
          "never_free_when_sensed"}  # whole numbers
TRAJECTORY_KEYS = ("max_curvature", "min_clearance_truth")
_KIND_WORDS = {"min": "a minimum", "max": "a maximum", "equals": "an exact value",
               "between": "a range"}
_EXAMPLE = {"min": '{"min": N}', "max": '{"max": N}', "equals": '{"equals": N}',
            "between": '{"between": [A, B]}'}
MAX_AGENTS = 64  # sfc_core.scenario.MAX_AGENTS


def bounds_of(expect: Expect) -> list[tuple[str, Bound | bool]]:
    """The (metric, bound) pairs that are set, in ``KINDS`` order."""
    return [(k, getattr(expect, k)) for k in KINDS if getattr(expect, k) is not None]


def _number(where: str, v: Number, whole: bool) -> None:
    if not math.isfinite(v):
        raise ValueError(f"{where}: {v} is not a finite number")
    if whole and v != int(v):
        raise ValueError(f"{where}: {v} must be a whole number (the metric counts cells or "
                         "moves)")
    if v < 0:
        raise ValueError(f"{where}: {v} is negative; the metric never is")


def _check_bound(key: str, bound: Bound) -> None:
    kinds = KINDS[key]
    allowed = " or ".join(_EXAMPLE[k] for k in kinds)
    kind = bound.kind
    if kind is None:
        given = [k for k in ("max", "min", "equals", "between") if getattr(bound, k) is not None]
        what = "one bound only, not " + " and ".join(given) if given else "give one bound"
        raise ValueError(f"expect.{key}: {what}, written {allowed}")
    if kind not in kinds:
        words = " or ".join(_KIND_WORDS[k] for k in kinds)
        raise ValueError(f"expect.{key}: takes {words}, written {allowed}; not "
                         f"{_KIND_WORDS[kind]} ({kind!r})")
    whole = key in COUNTS and kind in ("equals", "between")
    value = getattr(bound, kind)
    if kind == "between":
        a, b = value
        _number(f"expect.{key}.between[0]", a, whole)
        _number(f"expect.{key}.between[1]", b, whole)
        if a > b:
            raise ValueError(f"expect.{key}.between: [{a}, {b}] runs the wrong way; write "
                             f"[{b}, {a}]")
    else:
        _number(f"expect.{key}.{kind}", value, whole)
    if key == "coverage" and value > 100:
        raise ValueError(f"expect.coverage.min: {value} is over 100 (a percentage)")


def check_expect(sc: Scenario) -> None:
    """The meaning of ``sc.spec.expect`` (structure was checked by msgspec): ValueError
    ``"expect.<key>: ..."``.  The overrides are applied once, so a scenario they do not fit
    (a curve on another lattice, more agents than free cells) is refused at load time."""
    from .curves import CURVES
    from .map.build import curve_dim
    from .strategies import STRATEGIES
    from .trajectory import METHODS

    expect = sc.spec.expect
    if expect is None:
        return
    pairs = bounds_of(expect)
    if not pairs:
        raise ValueError('expect: give at least one bound, e.g. {"moves": {"max": 80}} '
                         f"(the metrics: {', '.join(KINDS)})")
    for key, bound in pairs:
        if isinstance(bound, Bound):
            _check_bound(key, bound)
    if expect.strategy is not None and expect.strategy not in STRATEGIES:
        raise ValueError(f"expect.strategy: {expect.strategy!r} is not one of "
                         f"{', '.join(STRATEGIES)}")
    if expect.curve is not None and expect.curve not in CURVES:
        raise ValueError(f"expect.curve: {expect.curve!r} is not one of {', '.join(CURVES)}")
    if expect.agents is not None and not 1 <= expect.agents <= MAX_AGENTS:
        raise ValueError(f"expect.agents: {expect.agents} must be within 1..{MAX_AGENTS}")
    if expect.trajectory is not None and expect.trajectory not in METHODS:
        raise ValueError(f"expect.trajectory: {expect.trajectory!r} is not one of "
                         f"{', '.join(METHODS)}")
    wants_trajectory = any(getattr(expect, k) is not None for k in TRAJECTORY_KEYS)
    if expect.trajectory is not None and not wants_trajectory:
        raise ValueError("expect.trajectory: names the smoothing of max_curvature and "
                         "min_clearance_truth; give one of them, or leave it out")
    mosaic = sc.mosaic is not None
    if mosaic and (expect.curve is not None or (expect.agents or 1) > 1):
        key = "curve" if expect.curve is not None else "agents"
        raise ValueError(f"expect.{key}: this scenario is a mosaic of "
                         f"{len(sc.spec.regions or [])} regions, which runs its own curves "
                         "with one agent")
    curve = expect.curve or sc.curve
    if wants_trajectory and (mosaic or curve_dim(curve) == 3):
        key = next(k for k in TRAJECTORY_KEYS if getattr(expect, k) is not None)
        raise ValueError(f"expect.{key}: a trajectory is smoothed in the plane on one lattice;"
                         f" this scenario is {'a mosaic' if mosaic else f'3D ({curve!r})'}")
    if expect.curve is not None and curve_dim(expect.curve) != curve_dim(sc.curve):
        raise ValueError(f"expect.curve: {expect.curve!r} is {curve_dim(expect.curve)}D and "
                         f"the scenario's curve {sc.curve!r} is {curve_dim(sc.curve)}D")
    agents = expect.agents if expect.agents is not None else sc.agents
    strategy = expect.strategy or "paper"
    if strategy != "paper" and (agents > 1 or sc.dynamic):
        why = "several agents" if agents > 1 else "a changing map (dynamic)"
        raise ValueError(f"expect.strategy: {why} run the paper's rule only, not {strategy!r}")


def _fmt(v: Number) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def describe(key: str, bound: Bound | bool) -> str:
    """A bound as a table shows it: ``<= 56``, ``>= 99.5``, ``= 9``, ``3..5``, ``true``."""
    if isinstance(bound, bool):
        return "= true" if bound else "= false"
    kind = bound.kind
    if kind == "max":
        return f"<= {_fmt(bound.max)}"  # type: ignore[arg-type]
    if kind == "min":
        return f">= {_fmt(bound.min)}"  # type: ignore[arg-type]
    if kind == "equals":
        return f"= {_fmt(bound.equals)}"  # type: ignore[arg-type]
    a, b = bound.between  # type: ignore[misc]
    return f"{_fmt(a)}..{_fmt(b)}"


def _close(a: float, b: float) -> bool:
    """Equal but for float rounding (a coverage of 100 * 51 / 51)."""
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def holds(bound: Bound | bool, value: Any) -> bool:
    if isinstance(bound, bool):
        return bool(value) is bound
    kind = bound.kind
    if kind == "max":
        return value <= bound.max or _close(value, bound.max)  # type: ignore[arg-type]
    if kind == "min":
        return value >= bound.min or _close(value, bound.min)  # type: ignore[arg-type]
    if kind == "equals":
        return _close(value, bound.equals)  # type: ignore[arg-type]
    a, b = bound.between  # type: ignore[misc]
    return (a <= value <= b) or _close(value, a) or _close(value, b)


def _round_up(v: float, digits: int = 3) -> float:
    return math.ceil(v * 10**digits - 1e-9) / 10**digits


def _round_down(v: float, digits: int = 3) -> float:
    return math.floor(v * 10**digits + 1e-9) / 10**digits


def expect_from_values(values: dict[str, Any], margin: float = 0.0, *,
                       keys: list[str] | None = None) -> dict[str, Any]:
    """An ``expect`` (plain JSON) that this run's ``values`` (``measure``'s) meet, with a
    relative ``margin`` (0.05: 5 %) of slack: maxima raised, minima lowered, exact counts
    widened to a range (``reachable`` stays exact: it is the map's, not the run's).  ``keys``
    (default: every metric in ``values``)."""
    if not (math.isfinite(margin) and 0 <= margin <= 10):
        raise ValueError(f"margin: {margin} must be within 0..10 (a share: 0.05 is 5 %)")
    out: dict[str, Any] = {}
    for key in keys or [k for k in KINDS if k in values]:
        v = values[key]
        kind = KINDS[key][0] if KINDS[key] else None
        if key == "finished":
            out[key] = bool(v)
        elif kind == "max":
            hi = v * (1 + margin)
            out[key] = {"max": math.ceil(hi - 1e-9) if key in COUNTS else _round_up(hi)}
        elif kind == "min":
            lo = v * (1 - margin)
            if key == "coverage":
                lo = min(lo, 100.0)
            if math.isinf(lo):  # no obstacle in reach: a clearance without end
                continue
            out[key] = {"min": _round_down(lo)}
        elif key == "reachable" or margin == 0:
            out[key] = {"equals": int(v)}
        else:
            lo, hi = math.floor(v * (1 - margin) + 1e-9), math.ceil(v * (1 + margin) - 1e-9)
            out[key] = {"equals": int(v)} if lo == hi else {"between": [lo, hi]}
    return out
