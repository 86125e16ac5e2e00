"""Counts and rates in words, as a reader says them: "1 agent", "2 agents", "1 step/s"."""

from __future__ import annotations


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and ``noun``, in the plural unless n is one: count(1, "agent") == "1 agent"."""
    return f"{n:,} {noun if n == 1 else (plural or noun + 's')}"


def rate(steps_per_s: float) -> str:
    """A playing speed: "1 step/s", "30 steps/s", "2.5 steps/s"."""
    return f"{steps_per_s:,g} {'step' if steps_per_s == 1 else 'steps'}/s"
