"""One test case run: a scenario's ``expect`` (``sfc_core.expect``) held to the run it asks
for.  ``measure`` runs the scenario as its overrides say (``scenario.target_scenario``) and
gives every metric a bound can name; ``evaluate`` compares each bound with the value got.

Apart from ``expect`` (the bounds and their meaning, which ``scenario`` reads at load time)
so that the import graph has no cycle: this module runs the planner, that one only checks."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import msgspec

from .expect import KINDS, TRAJECTORY_KEYS, Expect, bounds_of, describe, holds
from .scenario import target_scenario

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["CaseResult", "Outcome", "evaluate", "measure"]


def measure(sc: Scenario, keys: list[str] | None = None) -> tuple[dict[str, Any], dict]:
    """Run ``sc`` as its ``expect`` says (overrides applied) and return (every metric the
    bounds can name, the run's settings).  ``keys`` limits the costly ones (a trajectory is
    smoothed only when asked for)."""
    from .metrics import TeamMetrics, never_free_when_sensed
    from .run import run_scenario

    expect = sc.spec.expect or Expect()
    target = target_scenario(sc)
    strategy = expect.strategy or "paper"
    result = run_scenario(target, strategy=strategy)
    m = result.metrics
    p = result.planner
    values: dict[str, Any] = {
        "coverage": float(m.coverage), "moves": int(m.moves), "revisits": int(m.revisits),
        "makespan": int(m.makespan) if isinstance(m, TeamMetrics) else int(m.moves),
        "detected": int(m.detected), "undetected": int(m.undetected),
        "finished": bool(p.finished), "reachable": int(m.reachable),
        "never_free_when_sensed": int(getattr(m, "never_free_when_sensed",
                                              len(never_free_when_sensed(p)))),  # type: ignore[arg-type]
    }
    keys = list(KINDS) if keys is None else keys
    if any(k in keys for k in TRAJECTORY_KEYS):
        from .trajectory import smooth_run

        pairs = smooth_run(result, method=expect.trajectory or "arc")
        values["max_curvature"] = max(float(c.max_curvature) for _, c in pairs)
        values["min_clearance_truth"] = min(float(c.min_clearance_truth) for _, c in pairs)
    run = {"curve": target.curve, "iteration": target.iteration, "agents": target.agents,
           "strategy": strategy}
    if any(k in keys for k in TRAJECTORY_KEYS):
        run["trajectory"] = expect.trajectory or "arc"
    return values, run


@dataclass(frozen=True)
class Outcome:
    """One bound against the value the run gave."""

    key: str
    bound: str  # as ``describe`` writes it
    written: Any  # as in the file: {"max": 56}, or true
    value: Any
    passed: bool

    def as_dict(self) -> dict[str, Any]:
        return {"key": self.key, "bound": self.written, "text": self.bound,
                "value": self.value, "passed": self.passed}


@dataclass(frozen=True)
class CaseResult:
    name: str
    outcomes: tuple[Outcome, ...]
    run: dict = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outcomes)

    @property
    def failures(self) -> list[Outcome]:
        return [o for o in self.outcomes if not o.passed]


def evaluate(sc: Scenario) -> CaseResult:
    """Run the scenario as its ``expect`` says and hold every bound to the value got.
    ValueError if the scenario has no ``expect``."""
    expect = sc.spec.expect
    if expect is None:
        raise ValueError("expect: the scenario has none; nothing to check")
    pairs = bounds_of(expect)
    t0 = time.perf_counter()
    values, run = measure(sc, [k for k, _ in pairs])
    seconds = time.perf_counter() - t0
    written = msgspec.to_builtins(expect)
    outcomes = tuple(Outcome(k, describe(k, b), written[k], values[k], holds(b, values[k]))
                     for k, b in pairs)
    return CaseResult(sc.name, outcomes, run, seconds)
