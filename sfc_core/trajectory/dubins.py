"""``dubins``: a car that turns no tighter than R (R > d/2) drives from waypoint to waypoint,
facing along each waypoint's outgoing leg, on the shortest Dubins path (forward only) or, with
``reverse``, the shortest Reeds-Shepp path (the ``rsplan`` library, MIT).

Almost every pair of consecutive waypoints is one cell apart, straight on or a quarter turn,
so the joins are solved once per distinct relative pose and reused."""

from __future__ import annotations

import math

import numpy as np

from .arc import headings, legs
from .primitives import Pieces, advance

TWO_PI = 2 * math.pi
ENDPOINT_TOL = 1e-6  # how close a candidate must land on the goal pose (cell units, rad)

# A word's letters: the curvature sign of each of its three pieces (S: straight).
WORDS = {"LSL": (1, 0, 1), "RSR": (-1, 0, -1), "LSR": (1, 0, -1), "RSL": (-1, 0, 1),
         "RLR": (-1, 1, -1), "LRL": (1, -1, 1)}


def _mod(a: float) -> float:
    return a % TWO_PI


def dubins_words(d: float, alpha: float, beta: float) -> dict[str, tuple[float, float, float]]:
    """Each Dubins word's (t, p, q) for unit radius, in the normalised frame (start at the
    origin facing ``alpha``, goal at (d, 0) facing ``beta``); lengths are t + p + q (an S
    piece's p is its length, a C piece's its angle).  Words with no solution are left out.
    (Shkel and Lumelsky, "Classification of the Dubins set", 2001.)"""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    c_ab = math.cos(alpha - beta)
    out: dict[str, tuple[float, float, float]] = {}
    p_sq = 2 + d * d - 2 * c_ab + 2 * d * (sa - sb)
    if p_sq >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (_mod(tmp - alpha), math.sqrt(p_sq), _mod(beta - tmp))
    p_sq = 2 + d * d - 2 * c_ab + 2 * d * (sb - sa)
    if p_sq >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (_mod(alpha - tmp), math.sqrt(p_sq), _mod(tmp - beta))
    p_sq = -2 + d * d + 2 * c_ab + 2 * d * (sa + sb)
    if p_sq >= 0:
        p = math.sqrt(p_sq)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2, p)
        out["LSR"] = (_mod(tmp - alpha), p, _mod(tmp - beta))
    p_sq = -2 + d * d + 2 * c_ab - 2 * d * (sa + sb)
    if p_sq >= 0:
        p = math.sqrt(p_sq)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2, p)
        out["RSL"] = (_mod(alpha - tmp), p, _mod(beta - tmp))
    tmp = (6 - d * d + 2 * c_ab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        phi = math.atan2(ca - cb, d - sa + sb)
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(alpha - phi + p / 2)
        out["RLR"] = (t, p, _mod(alpha - beta - t + p))
    tmp = (6 - d * d + 2 * c_ab + 2 * d * (sb - sa)) / 8
    if abs(tmp) <= 1:
        phi = math.atan2(ca - cb, d + sa - sb)
        p = _mod(TWO_PI - math.acos(tmp))
        t = _mod(-alpha - phi + p / 2)
        out["LRL"] = (t, p, _mod(beta - alpha - t + p))
    return out


Join = list[tuple[float, float, int]]  # pieces (curvature, length, gear)


def _miss(join: Join, goal: tuple[float, float, float]) -> np.ndarray:
    """Where the join ends minus the goal (x, y, wrapped heading)."""
    x = y = th = 0.0
    for kappa, length, gear in join:
        x, y, th = (float(v) for v in advance(x, y, th, kappa, gear * length))
    return np.array([x - goal[0], y - goal[1],
                     math.atan2(math.sin(th - goal[2]), math.cos(th - goal[2]))])


def _lands(join: Join, goal: tuple[float, float, float]) -> bool:
    err = _miss(join, goal)
    return math.hypot(err[0], err[1]) < ENDPOINT_TOL and abs(err[2]) < ENDPOINT_TOL


def polish(join: Join, goal: tuple[float, float, float]) -> Join:
    """The join with its lengths corrected by Gauss-Newton so that it ends on the goal to
    rounding: a word whose closed form passes through a square root near zero (a tangent
    just touching) is otherwise 1e-8 off, a kink the curvature check would see."""
    lengths = np.array([ln for _, ln, _ in join], dtype=np.float64)

    def make(ls: np.ndarray) -> Join:
        return [(k, float(max(v, 0.0)), g) for (k, _, g), v in zip(join, ls)]

    for _ in range(3):
        err = _miss(make(lengths), goal)
        if np.abs(err).max() < 1e-13:
            break
        h = 1e-6
        jac = np.empty((3, len(lengths)))
        for m in range(len(lengths)):
            up, down = lengths.copy(), lengths.copy()
            up[m] += h
            down[m] -= h
            jac[:, m] = (_miss(make(up), goal) - _miss(make(down), goal)) / (2 * h)
        step = np.linalg.lstsq(jac, err, rcond=None)[0]
        better = lengths - step
        if np.abs(_miss(make(better), goal)).max() >= np.abs(err).max():
            break
        lengths = better
    return make(lengths)


def dubins_join(goal: tuple[float, float, float], big_r: float) -> Join:
    """The shortest Dubins path from the origin facing +x to ``goal`` (x, y, heading), as
    pieces; each candidate word is integrated and kept only if it lands on the goal."""
    gx, gy, gth = goal
    dist = math.hypot(gx, gy)
    if dist < 1e-12 and abs(math.remainder(gth, TWO_PI)) < 1e-12:
        return []
    theta = math.atan2(gy, gx) if dist > 0 else 0.0
    words = dubins_words(dist / big_r, _mod(-theta), _mod(gth - theta))
    best: Join | None = None
    best_len = math.inf
    for name, (t, p, q) in sorted(words.items(), key=lambda kv: sum(kv[1])):
        signs = WORDS[name]
        join = [(s / big_r, big_r * v, 1) for s, v in zip(signs, (t, p, q)) if v > 1e-12]
        if sum(v for _, v, _ in join) < best_len and _lands(join, goal):
            best, best_len = join, sum(v for _, v, _ in join)
    if best is None:  # cannot happen for a valid pose; fail loudly rather than drift
        raise RuntimeError(f"dubins: no word reaches {goal}")
    return best


def reeds_shepp_join(goal: tuple[float, float, float], big_r: float) -> Join:
    """The shortest Reeds-Shepp path from the origin facing +x to ``goal``, by ``rsplan``."""
    from rsplan import planner

    if math.hypot(goal[0], goal[1]) < 1e-12 and abs(math.remainder(goal[2], TWO_PI)) < 1e-12:
        return []
    path = planner.path((0.0, 0.0, 0.0), goal, big_r, 0.0, 0.05, length_tolerance=0.0)
    join = [({"left": 1.0, "right": -1.0, "straight": 0.0}[seg.type] / big_r,
             abs(seg.length), int(seg.direction)) for seg in path.segments
            if abs(seg.length) > 1e-12]
    if not _lands(join, goal):
        raise RuntimeError(f"reeds-shepp: rsplan's path misses {goal}")
    return join


def dubins_pieces(centres: np.ndarray, big_r: float, reverse: bool
                  ) -> tuple[Pieces, np.ndarray]:
    """The pieces joining each waypoint to the next, and the path's points."""
    pts, u, length, turn = legs(centres)
    n = len(u)
    if not n:
        none = np.zeros(0)
        return Pieces(none, none, none, none, none, np.zeros(0, np.int8), none,
                      np.zeros(0, np.int64)), pts
    phi = headings(u, turn)
    # pose at waypoint i: its outgoing leg's heading (the last one keeps its incoming leg's)
    start_th = phi
    goal_th = np.concatenate([phi[1:], phi[-1:]])
    c, s = np.cos(start_th), np.sin(start_th)
    d = pts[1:] - pts[:-1]
    rel = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                    np.remainder(goal_th - start_th + np.pi, TWO_PI) - np.pi], axis=1)
    key = np.round(rel, 9)
    _, first, which = np.unique(key, axis=0, return_index=True, return_inverse=True)
    which = which.reshape(-1)
    solve = reeds_shepp_join if reverse else dubins_join
    # solve for a member's exact pose, not the rounded key: pi/2 to nine decimals is 2e-10
    # off, which a loop of length 7 turns into a 1e-9 kink at the next waypoint
    goals = [(float(g[0]), float(g[1]), float(g[2])) for g in rel[first]]
    joins = [polish(solve(g, big_r), g) for g in goals]
    width = max(1, max(len(j) for j in joins))
    # each distinct join as fixed-width tables of its pieces and their local start poses
    k_tab = np.zeros((len(joins), width))
    l_tab = np.zeros((len(joins), width))
    g_tab = np.ones((len(joins), width), np.int8)
    pose = np.zeros((len(joins), width, 3))
    turned = np.zeros(len(joins))
    for j, join in enumerate(joins):
        x = y = th = 0.0
        for m, (kappa, piece_len, gear) in enumerate(join):
            k_tab[j, m], l_tab[j, m], g_tab[j, m] = kappa, piece_len, gear
            pose[j, m] = (x, y, th)
            x, y, th = (float(v) for v in advance(x, y, th, kappa, gear * piece_len))
        pose[j, len(join):] = (x, y, th)
        turned[j] = th
    # the unwrapped heading at each waypoint: the start's plus every join's turning so far
    th_start = phi[0] + np.concatenate([[0.0], np.cumsum(turned[which])[:-1]])
    lp = pose[which]  # (n, width, 3)
    cs, sn = np.cos(start_th)[:, None], np.sin(start_th)[:, None]
    x0 = pts[:-1, 0:1] + cs * lp[..., 0] - sn * lp[..., 1]
    y0 = pts[:-1, 1:2] + sn * lp[..., 0] + cs * lp[..., 1]
    th0 = th_start[:, None] + lp[..., 2]
    ln = l_tab[which]
    pieces = Pieces(x0.ravel(), y0.ravel(), th0.ravel(), k_tab[which].ravel(), ln.ravel(),
                    g_tab[which].ravel(), np.zeros(ln.size), np.full(ln.size, -1, np.int64))
    return pieces.select(pieces.length > 1e-12), pts
