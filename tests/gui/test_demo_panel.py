"""Issue 22 §2-3: the demo is in view.  Server-level checks of the panel's top block (the
transport, the narration, the key metrics and a legend of what is drawn), the one speed
control, busy feedback and the theme; the browser tests check the same at 1280x800."""

from __future__ import annotations


def test_the_theme_is_configured_once_with_the_panels_width(tmp_path, monkeypatch) -> None:
    # Two configure_theme calls (viewer.py's, then the panel's) raced in the browser: the
    # panel was 387 px or 323 px wide from one load to the next.
    import viser

    from app.viewer import build_app

    calls: list[dict] = []
    real = viser.GuiApi.configure_theme

    def spy(self, *args, **kwargs):
        calls.append(dict(kwargs))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(viser.GuiApi, "configure_theme", spy)
    a = build_app("127.0.0.1", 0, None, tmp_path / "last.json", start_loop=False)
    try:
        assert len(calls) == 1, calls
        assert calls[0]["show_share_button"] is False
        assert calls[0]["control_width"] == "large"
    finally:
        a.stop()
