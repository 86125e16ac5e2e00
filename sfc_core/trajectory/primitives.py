"""Pieces of a trajectory (straight lines, circular arcs, turns in place) and their sampling.

A piece starts at (x0, y0) with heading th0 and runs ``length`` along the ground with signed
curvature ``kappa`` in gear ``gear`` (+1 forward, -1 reverse); a turn in place has length 0
and turns by ``turn``.  The heading is kept unwrapped so that a jump is a real jump, not a
wrap past pi."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Pieces:
    x0: np.ndarray
    y0: np.ndarray
    th0: np.ndarray
    kappa: np.ndarray
    length: np.ndarray
    gear: np.ndarray   # int8, +1 / -1
    turn: np.ndarray   # heading change of a turn in place (length 0), else 0
    owner: np.ndarray  # int64: the fallback a piece belongs to, -1 for none

    @staticmethod
    def concat(parts: list[Pieces]) -> Pieces:
        return Pieces(*(np.concatenate([getattr(p, f) for p in parts])
                        for f in ("x0", "y0", "th0", "kappa", "length", "gear", "turn",
                                  "owner")))

    def select(self, keep: np.ndarray) -> Pieces:
        return Pieces(self.x0[keep], self.y0[keep], self.th0[keep], self.kappa[keep],
                      self.length[keep], self.gear[keep], self.turn[keep], self.owner[keep])


def advance(x0, y0, th0, kappa, tau):
    """The pose after signed travel ``tau`` (gear times ground distance) along an arc of
    curvature ``kappa``: the chord has length tau * sinc(kappa tau / 2) and points along the
    mean heading, exact for lines (kappa = 0) and arcs alike."""
    half = 0.5 * kappa * tau
    chord = tau * np.sinc(half / np.pi)
    mid = th0 + half
    return x0 + chord * np.cos(mid), y0 + chord * np.sin(mid), th0 + 2.0 * half


def sample(p: Pieces, spacing: float, end: tuple[float, float, float]
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples (S, 5) x, y, heading, curvature, s at most ``spacing`` apart along s; each piece
    contributes its start and evenly spaced points (a turn in place one sample, at its start
    heading), then ``end`` (the final pose) closes the trajectory.  Returns the samples, each
    sample's gear and each piece's first sample index."""
    moving = p.length > 0
    counts = np.where(moving, np.ceil(p.length / spacing - 1e-9).astype(np.int64), 1)
    counts = np.maximum(counts, 1)
    first = np.concatenate([[0], np.cumsum(counts)])
    total = int(first[-1])
    piece = np.repeat(np.arange(len(counts)), counts)
    j = np.arange(total) - first[:-1][piece]
    step = p.length / counts
    sigma = j * step[piece]
    tau = sigma * p.gear[piece]
    k = p.kappa[piece]
    x, y, th = advance(p.x0[piece], p.y0[piece], p.th0[piece], k, tau)
    s0 = np.concatenate([[0.0], np.cumsum(p.length)])
    out = np.empty((total + 1, 5))
    out[:total, 0], out[:total, 1], out[:total, 2] = x, y, th
    out[:total, 3] = np.where(moving[piece], k, 0.0)
    out[:total, 4] = s0[:-1][piece] + sigma
    out[total] = (end[0], end[1], end[2], out[total - 1, 3] if total else 0.0, s0[-1])
    gear = np.empty(total + 1, np.int8)
    gear[:total] = p.gear[piece]
    gear[total] = gear[total - 1] if total else 1
    return out, gear, first[:-1]


def end_pose(p: Pieces) -> tuple[float, float, float]:
    """Where the last piece ends."""
    i = len(p.length) - 1
    x, y, th = advance(p.x0[i], p.y0[i], p.th0[i], p.kappa[i], p.length[i] * p.gear[i])
    return float(x), float(y), float(th + p.turn[i])
