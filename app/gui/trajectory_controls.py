"""The Run tab's Trajectory folder (issue 14): the toggle that draws the smoothed curve over
the grid path, the method, R (turning radius) and a (robot radius), and the certificate shown
under the metrics table.  The smoothing is ``sfc_core.trajectory``'s, through
``app.session.trajectory``; the drawing is ``app.scene.trajectory``'s."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..session import UserError
from ..session.trajectory import FORWARD_ONLY, METHODS, TrajectoryOverlay, TrajectoryResult
from .common import TabContext

if TYPE_CHECKING:
    from viser import GuiCheckboxHandle, GuiDropdownHandle, GuiNumberHandle

# viser 1.1 defines GuiInputHandle.value's setter apart from its getter, so mypy reads the
# property as read-only: each ``handle.value = ...`` here carries ``# type: ignore[misc]``.
METHOD_HINT = ("arc: each corner a circular arc of radius R <= d/2 = 0.5; dubins: a car of "
               "turning radius R > 0.5 (shortest Dubins paths, or Reeds–Shepp reversing); "
               "spline: a curvature-limited smoothing spline")


def _num(v: float, digits: int = 3) -> str:
    if v is None:
        return "–"
    v = float(v)
    if math.isinf(v):
        return "∞ (no obstacle)" if v > 0 else "−∞"
    return f"{v:,.{digits}f}"


def certificate_text(res: TrajectoryResult | None, t: int) -> str:
    """The certificate as a markdown table: every agent's worst (max curvature, min
    clearances), the coverage loss, length and fallbacks summed, the slowest agent's time."""
    if res is None:
        return ""
    s = res.settings
    how = s.method + (", reversing" if s.reverse else "")
    head = f"**Trajectory** ({how}, R = {s.turning_radius:g}, a = {s.robot_radius:g})"
    if res.error:
        return f"{head}: ⚠ {res.error}"
    if not res.agents:
        return f"{head}: {res.note}"
    certs = [a.certificate for a in res.agents]
    when = f"step {res.t:,}" + ("" if res.t == t else " (it follows when the run stops)")
    several = len(res.agents) > 1 or res.agents[0].agent is not None
    who = f" · {len(res.agents)} agents: the worst of them" if several else ""
    kmax = max(c.max_curvature for c in certs)
    klim = certs[0].curvature_limit
    cd = min(c.min_clearance_detected for c in certs)
    ct = min(c.min_clearance_truth for c in certs)
    ce = min(c.min_clearance_boundary for c in certs)
    a = certs[0].robot_radius
    loss = sum(int(c.coverage_loss) for c in certs)
    length = sum(c.length for c in certs)
    grid = sum(c.grid_length for c in certs)
    time_ = max(c.time for c in certs)
    kinds: dict[str, int] = {}
    for ag in res.agents:
        for f in ag.trajectory.fallbacks:
            kinds[f.kind] = kinds.get(f.kind, 0) + 1
    fb = ", ".join(f"{n} {k.replace('_', '-')}" for k, n in sorted(kinds.items()))

    def ok(good: bool) -> str:
        return "✓" if good else "**✗**"

    tol = 1e-9
    change = f"{100.0 * (length - grid) / grid:+.1f} %" if grid > 0 else ""
    rows = [
        ("max curvature", _num(kmax), f"1/R = {_num(klim)} {ok(kmax <= klim + tol)}"),
        ("min clearance to detected O", _num(cd), f"a = {a:g} {ok(cd >= a - tol)}"),
        ("min clearance to ground truth", _num(ct), f"a = {a:g} {ok(ct >= a - tol)}"),
        ("min clearance to the area's edge", _num(ce), f"a = {a:g} {ok(ce >= a - tol)}"),
        ("coverage loss", f"{loss:,} cell{'' if loss == 1 else 's'}", "beyond the footprint"),
        ("length", _num(length, 2), f"grid {_num(grid, 2)} {change}"),
        ("time", _num(time_, 2), "at 1 cell/s"),
        ("fallbacks", f"{res.fallbacks:,}", fb),
        ("violations", f"{res.violations:,}", "marked in red" if res.violations else ""),
    ]
    table = "| certificate | value | limit |\n|---|---:|---:|\n" + "\n".join(
        f"| {k} | {v} | {lim} |" for k, v, lim in rows)
    return (f"{head} at {when}{who} · smoothed in {res.seconds:.3f} s\n\n" + table)


class TrajectoryControls:
    """The Trajectory folder's controls (built inside the folder's context)."""

    show: GuiCheckboxHandle
    method: GuiDropdownHandle[str]
    turning_radius: GuiNumberHandle[float]
    robot_radius: GuiNumberHandle[float]
    reverse: GuiCheckboxHandle

    def __init__(self, ctx: TabContext) -> None:
        self.ctx = ctx
        self.overlay: TrajectoryOverlay = ctx.view.trajectory.overlay
        s = self.overlay.settings
        gui = ctx.gui
        self.show = gui.add_checkbox(
            "Show trajectory", self.overlay.enabled,
            hint="Draw the smoothed path a robot can drive over the grid path, its swept "
                 "footprint, violations (red) and fallbacks; the certificate is under the "
                 "metrics")
        self.method = gui.add_dropdown("Method", METHODS, initial_value=s.method,
                                       hint=METHOD_HINT)
        # No min / max on the inputs: a bad value reaches the check, which says what is wrong.
        self.turning_radius = gui.add_number(
            "R (turning radius)", float(s.turning_radius), step=0.05,
            hint="Minimum turning radius, in cells (arc: at most 0.5; dubins: above 0.5)")
        self.robot_radius = gui.add_number(
            "a (robot radius)", float(s.robot_radius), step=0.05,
            hint="The robot's disc, in cells: the clearance it needs and its footprint")
        # Dubins only: why it reverses, and the box that lets it drive forward only.
        self.reverse = gui.add_checkbox(
            "Reverse (Reeds–Shepp)", s.reverse, visible=s.method == "dubins",
            hint="The car may back up: Reeds–Shepp joins instead of forward-only Dubins")
        self.why_md = gui.add_markdown(f"*{FORWARD_ONLY}*", visible=s.method == "dubins")
        on = ctx.on
        on(self.show, "Trajectory", lambda e: self.set_enabled(self.show.value))
        on(self.method, "Trajectory", lambda e: self.apply(e.client, method=self.method.value))
        on(self.turning_radius, "Trajectory",
           lambda e: self.apply(e.client, turning_radius=self.turning_radius.value))
        on(self.robot_radius, "Trajectory",
           lambda e: self.apply(e.client, robot_radius=self.robot_radius.value))
        on(self.reverse, "Trajectory", lambda e: self.apply(e.client, reverse=self.reverse.value))

    def set_enabled(self, on: bool) -> None:
        self.overlay.set_enabled(on)
        self.ctx.request_redraw()

    def apply(self, client=None, **change) -> None:
        """One setting changed; refused (UserError naming the field), every control shows
        the settings in force again."""
        try:
            note = self.overlay.set_settings(**change)
        except UserError:
            self.sync()
            raise
        self.sync()
        if note:
            self.ctx.notify(client, "Trajectory", note, color="yellow", error=False)
        self.ctx.request_redraw()

    def sync(self) -> None:
        """The controls show the overlay's state (shared by every tab)."""
        s = self.overlay.settings
        if self.show.value != self.overlay.enabled:
            self.show.value = self.overlay.enabled  # type: ignore[misc]
        if self.method.value != s.method:
            self.method.value = s.method  # type: ignore[misc]
        if self.turning_radius.value != s.turning_radius:
            self.turning_radius.value = float(s.turning_radius)  # type: ignore[misc]
        if self.robot_radius.value != s.robot_radius:
            self.robot_radius.value = float(s.robot_radius)  # type: ignore[misc]
        dubins = s.method == "dubins"
        if self.reverse.value != s.reverse:
            self.reverse.value = s.reverse  # type: ignore[misc]
        if self.reverse.visible != dubins:
            self.reverse.visible = self.why_md.visible = dubins
