"""The Files tab's test cases (issue 30): "Save as test case" (the map on screen with an
``expect`` from its run, the margin editable first), and a gallery of a folder of cases, each a
thumbnail of its map and path, its name and, after "Check all", pass or fail; "Open" loads
it.  What is saved, drawn and checked comes from ``app.session.cases``."""

from __future__ import annotations

import html
import logging
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..session import UserError
from ..session.cases import CaseGallery
from .common import TabContext

if TYPE_CHECKING:
    from viser import GuiButtonHandle, GuiDropdownHandle, GuiMarkdownHandle, GuiTextHandle

log = logging.getLogger("sfc_viewer")

SAVED = "Saved cases"
SHIPPED = "Shipped scenarios"
STATUS_STYLE = {"pass": ("#2b8a3e", "✓ pass"), "fail": ("#c92a2a", "✗ fail"),
                "error": ("#e67700", "! error")}


def card_html(name: str, thumb: str, status: str | None, detail: str, file: str) -> str:
    """One case: its thumbnail beside its name, file and (once checked) result."""
    colour, word = STATUS_STYLE.get(status or "", ("#777", "not checked"))
    return (
        '<div class="sfc-case" style="display:flex;gap:8px;align-items:center;padding:2px 4px">'
        f'<img src="{thumb}" width="64" height="64" alt="{html.escape(name)}" '
        'style="image-rendering:pixelated;border:1px solid #ccc;flex:none">'
        '<div style="min-width:0;font-size:12px;line-height:1.3">'
        f'<b>{html.escape(name)}</b><br><span style="color:#777">{html.escape(file)}</span><br>'
        f'<span class="sfc-case-status" style="color:{colour};font-weight:600">{word}</span>'
        f'<span style="color:#555"> {html.escape(detail[:160])}</span></div></div>')


def describe_bound(bound: Any) -> str:
    """``{"max": 59}`` -> ``≤ 59``, as a person reads it."""
    if isinstance(bound, bool):
        return "true" if bound else "false"
    ((kind, v),) = bound.items()
    if kind == "between":
        return f"in {v[0]:g}..{v[1]:g}"
    return {"max": "≤", "min": "≥", "equals": "="}.get(kind, kind) + f" {v:g}"


def _got(v: Any) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else f"{v:g}"


class CasesGallery:
    """The controls (built inside the Files tab) and the cards, rebuilt when the folder or the
    results change."""

    name: GuiTextHandle
    margin: Any
    btn_save: GuiButtonHandle
    source: GuiDropdownHandle[str]
    btn_check: GuiButtonHandle
    summary: GuiMarkdownHandle
    preview_md: GuiMarkdownHandle

    def __init__(self, ctx: TabContext, gallery: CaseGallery | None = None) -> None:
        self.ctx = ctx
        self.controller = ctx.controller
        self.gallery = gallery or CaseGallery()
        self.cards: list[Any] = []
        self.ui_lock = threading.Lock()
        self.thread: threading.Thread | None = None
        gui = ctx.gui
        with gui.add_folder("Test cases"):
            gui.add_markdown(f"Cases are saved in `{self.gallery.folder}`; "
                             "`sfc-viewer check` runs them from the command line.")
            self.name = gui.add_text("Case name", initial_value="",
                                     hint="The case's name and file name (default: the "
                                     "scenario's name)")
            self.margin = gui.add_number(
                "Margin %", initial_value=5.0, min=0.0, max=100.0, step=0.5,
                hint="Slack on each bound made from this run: moves and revisits may be this "
                "much higher, coverage this much lower; 0 pins this run exactly")
            self.preview_md = gui.add_markdown("", visible=False)
            self.btn_save = gui.add_button(
                "Save as test case", hint="The map as a scenario file with an `expect` made "
                "from its run (the whole run, as sfc-viewer check makes it)")
            self.source = gui.add_dropdown("Gallery", (SAVED, SHIPPED), initial_value=SAVED)
            self.btn_check = gui.add_button("Check all", hint="Run every case shown and hold "
                                            "it to its expect")
            self.summary = gui.add_markdown("")
            self.box = gui.add_folder("Cases")
        on = ctx.on
        on(self.btn_save, "Save as test case", lambda e: self.save(e.client), button=True)
        on(self.margin, "Margin %", lambda e: self.preview())
        on(self.source, "Gallery", lambda e: self.refresh_later())
        on(self.btn_check, "Check all", lambda e: self.check_all(e.client), button=True)
        if self.gallery.has_cases(self.folder()):
            self.refresh_later()
        else:  # nothing to run: drawn now, so the panel is whole once it is built
            self.refresh()

    # ------------------------------------------------------------------ the folder shown
    def folder(self) -> Path:
        return self.controller.static_dir if self.source.value == SHIPPED else \
            self.gallery.folder

    def refresh_later(self) -> None:
        """Rebuild the cards in the background: each new case is run once for its
        thumbnail, which must not hold up the tab."""
        threading.Thread(target=self._refresh_logged, daemon=True,
                         name="sfc-cases-refresh").start()

    def _refresh_logged(self) -> None:
        try:
            self.refresh()
        except Exception:  # the server goes on
            log.exception("refreshing the test cases failed")

    def refresh(self) -> None:
        folder = self.folder()
        cases, total = self.gallery.cases(folder)
        with self.ui_lock:
            for h in self.cards:
                h.remove()
            self.cards = []
            with self.box:
                if not cases:
                    self.cards.append(self.ctx.gui.add_markdown(
                        "*No cases here yet: “Save as test case” writes one.*"
                        if folder == self.gallery.folder else "*No cases here.*"))
                for case in cases:
                    self.cards.append(self.ctx.gui.add_html(card_html(
                        case.name, case.thumb, case.status, case.detail, case.path.name)))
                    btn = self.ctx.gui.add_button(f"Open {case.name[:48]}",
                                                  hint=f"Load {case.path.name}")
                    self.ctx.on(btn, "Open case",
                                lambda e, p=case.path: self.open(e.client, p), button=True)
                    self.cards.append(btn)
                if total > len(cases):
                    self.cards.append(self.ctx.gui.add_markdown(
                        f"*… and {total - len(cases)} more (sfc-viewer check runs them "
                        "all)*"))
            checked = [c.status for c in cases if c.status]
            if checked and self.thread is None:
                self.summary.content = (f"**{checked.count('pass')} passed, "
                                        f"{checked.count('fail')} failed, "
                                        f"{checked.count('error')} errors** of {total}")

    # ------------------------------------------------------------------ actions
    def preview(self) -> None:
        """What a save would write with this margin, beside what this map's run gives."""
        values, expect = self.gallery.preview(self.controller, float(self.margin.value) / 100)
        self.preview_md.content = "**Would save** " + ", ".join(
            f"{k} {describe_bound(v)} ({_got(values.get(k))})" for k, v in expect.items()
            if k in values) + "  \n*(this run's values in brackets)*"
        self.preview_md.visible = True

    def save(self, client) -> None:
        name = self.name.value.strip() or self.controller.snapshot().scenario_name or "case"
        margin = float(self.margin.value) / 100.0
        path, expect = self.gallery.save_current(self.controller, name, margin)
        shown = ", ".join(f"{k} {v}" for k, v in expect.items())
        self.ctx.notify(client, "Save as test case", f"saved {path.name}: {shown}",
                        color="green", error=False)
        if self.source.value != SAVED:
            self.source.value = SAVED  # type: ignore[misc]  # viser's setter (files_tab.py)
        self.refresh_later()

    def open(self, client, path: Path) -> None:
        self.ctx.stop_run()
        c = self.controller
        if path.parent == c.static_dir:
            note = c.load_static(path.stem)
        else:
            try:
                content = path.read_bytes()
            except OSError as e:
                raise UserError(f"open case: cannot read {path.name}: {e.strerror}") from None
            note = c.load_upload(path.name, content)
        notes = [note] if note else []
        notes += self._run_as_checked(path)
        self.ctx.notify(client, "Open case", "; ".join(notes) or f"loaded {path.name}",
                        color="yellow" if note else "green", error=False)

    def _run_as_checked(self, path: Path) -> list[str]:
        """The viewer's strategy and agents set as the case's ``expect`` runs them, so the
        run on screen is the one the case checks (a curve override is told, not applied: it
        would redraw the map on another lattice)."""
        from sfc_core.scenario import ScenarioError, load_scenario

        try:
            expect = load_scenario(path).spec.expect
        except ScenarioError:
            return []
        if expect is None:
            return []
        c, out = self.controller, []
        strategy = expect.strategy or "paper"

        def agents() -> None:
            if expect.agents is not None and expect.agents != c.agents:
                c.set_agents(expect.agents)
                out.append(f"agents {expect.agents}, as the case's expect runs it")

        def rule() -> None:
            if strategy != c.strategy:
                c.set_strategy(strategy)
                out.append(f"strategy {strategy}, as the case's expect runs it")

        # several agents run the paper's rule only: the paper's first, another rule last
        for step in ((rule, agents) if strategy == "paper" else (agents, rule)):
            step()
        if expect.curve is not None:
            out.append(f"the case's expect runs it on {expect.curve}; choose that curve on "
                       "the Edit tab to see that run")
        return out

    @property
    def busy(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def check_all(self, client) -> None:
        if self.busy:
            raise UserError("check all: a check is already running")
        folder = self.folder()
        self.btn_check.disabled = True
        self.summary.content = "*Checking…*"
        done: list[str] = []

        def on_row(row: dict) -> None:
            done.append(row["status"])
            self.summary.content = f"*Checking… {len(done)} done, {done.count('fail')} failed*"

        def work() -> None:
            try:
                rows = self.gallery.check(folder, on_row)
                status = [r["status"] for r in rows]
                text = (f"{status.count('pass')} passed, {status.count('fail')} failed, "
                        f"{status.count('error')} errors")
                self.summary.content = f"**{text}** of {len(rows)}"
                self.ctx.notify(client, "Check all", text,
                                color="green" if status.count("pass") == len(rows) else "red",
                                error=False)
            except Exception as exc:  # the server goes on; the user is told
                log.exception("check all failed")
                self.ctx.notify(client, "Check all", f"check failed: {exc}")
            finally:
                self.thread = None
                self.btn_check.disabled = False
                self._refresh_logged()

        self.thread = threading.Thread(target=work, daemon=True, name="sfc-check-all")
        self.thread.start()
