"""Where the panel's legend, and the transport below it, end on the page (issue 22 §2): the
scene draws the legend beside the grid by default, and the panel then leaves it out, when a
tab's window is too short for the panel to show the legend and the transport (down to the
Timeline) without scrolling (a projector at 1024 x 768, a browser zoomed to 150 %, Compare's
two rows of numbers and two lines of narration at 1280 x 800, presentation mode's larger
type).

The server never sees the page's layout, only each tab's canvas size (the camera's
``image_height``: the window's height, the panel being docked beside the canvas), so the
legend's bottom edge is worked out from the panel's own layout: the rows above it (viser's
title bar, the title, the status lines, the metrics) and the legend's rows, each as tall as
its longest entry wraps to.  The constants were measured in Chromium at 1280 x 800
(``tests/browser/test_demo_view_browser.py`` holds the estimate to the page's own boxes);
the widths in characters lean short, so a borderline case gets the legend in the scene too.
"""

from __future__ import annotations

import math
import re

TOP_PX = 97  # viser's title bar and the panel's title, down to the status's first line
STATUS_LINE_PX = 19  # one line of the status (14 px type)
STATUS_CHARS = 57  # characters a status line holds (the panel's width at 14 px)
METRICS_PX = 37  # a row of the four numbers, with its margin
METRICS_BIG_PX = 54.5
LEGEND_LINE_PX = 14.1  # a legend entry's line (11 px type, line-height 1.25, the gap)
LEGEND_CHARS = 30  # characters a legend line holds in one of its two columns
LEGEND_BIG_ROW_PX = 18.8  # presentation mode: one column, 18 px swatches, 14 px type
LEGEND_BIG_CHARS = 56
MARGIN_PX = 2  # the block's padding under the legend


def _lines(text: str, chars: int) -> int:
    return max(1, math.ceil(len(text) / chars))


def status_lines(markdown: str) -> int:
    """The lines the status markdown takes (its ``  \\n`` breaks, each wrapped)."""
    plain = re.sub(r"[*_]", "", markdown)
    return sum(_lines(part, STATUS_CHARS) for part in plain.split("  \n"))


def legend_bottom_px(status_markdown: str, metric_rows: int, texts: list[str],
                     big: bool = False) -> float:
    """The legend's bottom edge in CSS px from the top of the page, for the panel showing
    ``status_markdown``, ``metric_rows`` rows of numbers (two with Compare) and legend
    entries of these ``texts``; ``big``: presentation mode's type."""
    y = float(TOP_PX + STATUS_LINE_PX * status_lines(status_markdown))
    y += (METRICS_BIG_PX if big else METRICS_PX) * max(1, metric_rows)
    if big:
        return y + sum(LEGEND_BIG_ROW_PX * _lines(t, LEGEND_BIG_CHARS) for t in texts) \
            + MARGIN_PX
    for i in range(0, len(texts), 2):  # two columns: a row is as tall as its taller entry
        y += LEGEND_LINE_PX * max(_lines(t, LEGEND_CHARS) for t in texts[i:i + 2])
    return y + MARGIN_PX


# Below the legend, as measured in Chromium at 1280 x 800 (Example 1, Compare with agents,
# presentation mode: the same within 2 px): the narration's box, each Undo / Redo button
# shown, the About row, the tabs and the Run tab down to the Timeline's bottom.
NARRATION_GAP_PX = 4
NARRATION_LINE_PX = 16.2  # 12 px type, line-height 1.35
NARRATION_BIG_LINE_PX = 21.6
NARRATION_PAD_PX = 7
BUTTON_ROW_PX = 32  # an Undo or Redo button and its gap
TO_TABS_PX = 40  # the last button's (or the narration's) bottom to the tabs' top: the About row
TABS_TO_TIMELINE_PX = 305  # the tabs' top to the Timeline row's bottom (Run tab)


def narration_lines(compare: bool, lesson: bool) -> int:
    """The narration's lines the estimate allows for: two a run (most of its lines), none
    while a lesson shows its own text.  Not the current line's own count: that changes
    from step to step, and the legend must not come and go (the camera with it) while a
    run plays."""
    return 0 if lesson else (4 if compare else 2)


def transport_bottom_px(legend_bottom: float, lines: int, buttons: int,
                        big: bool = False) -> float:
    """The Timeline's bottom edge (the transport's last row) in CSS px from the top of the
    page, with the legend ending at ``legend_bottom``, ``lines`` lines of narration
    (``narration_lines``) and ``buttons`` Undo / Redo buttons shown; ``big``: presentation
    mode's type."""
    y = legend_bottom + NARRATION_GAP_PX
    if lines:
        y += NARRATION_PAD_PX + lines * (NARRATION_BIG_LINE_PX if big else NARRATION_LINE_PX)
    return y + BUTTON_ROW_PX * buttons + TO_TABS_PX + TABS_TO_TIMELINE_PX
