"""Share a run from Python or a notebook (issue 23): the notebook's front end of the replay
pipeline (``app.pipeline.replay``), beside the command line's ``sfc-viewer share`` and the
viewer's Share as HTML button.

    >>> from app import share
    >>> run = share.replay("example1")          # a static scenario's name, a file or a Scenario
    >>> run                                     # in Jupyter: the replay plays inline
    >>> run.save("example1.html")               # the same file as `sfc-viewer share`

``replay`` plans the run to its end and draws it as the viewer does; the object it returns
shows itself in a notebook as an iframe whose ``srcdoc`` is the whole page (nothing is
served, nothing is fetched), and ``save`` writes that page.  Bad input raises ``ValueError``
whose message names the option or field, as the command line's one line does.
"""

from __future__ import annotations

import html as html_lib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from app.pipeline.replay import DEFAULT_FPS, DEFAULT_MAX_MB, Replay, ShareOptions, build_replay

if TYPE_CHECKING:
    from sfc_core.scenario import Scenario

__all__ = ["SharedRun", "replay"]

DEFAULT_HEIGHT = 560  # px: the grid, the legend and the player's bar in a notebook cell


@dataclass
class SharedRun:
    """A run's replay page: ``_repr_html_`` for notebooks, ``save`` for a file."""

    page: Replay
    height: int = DEFAULT_HEIGHT

    @property
    def html(self) -> str:
        """The self-contained page (viser's player with the run inlined)."""
        return self.page.html

    @property
    def frames(self) -> int:
        return self.page.frames

    @property
    def steps_per_frame(self) -> int:
        return self.page.steps_per_frame

    @property
    def notes(self) -> list[str]:
        """What the page says of itself (frames thinned to stay under the cap)."""
        return list(self.page.notes)

    def save(self, path: str | Path) -> Path:
        """Write the page (through a temporary file: a full disk leaves no half file)."""
        return self.page.save(path)

    def iframe(self, height: int | None = None) -> str:
        """The page inline: an iframe with the page in ``srcdoc``."""
        h = self.height if height is None else int(height)
        doc = html_lib.escape(self.page.html, quote=True)
        title = html_lib.escape(f"{self.page.name}: sfc-viewer replay", quote=True)
        return (f'<iframe srcdoc="{doc}" title="{title}" width="100%" height="{h}" '
                'style="border:1px solid #ddd"></iframe>')

    def _repr_html_(self) -> str:
        return self.iframe()

    def __repr__(self) -> str:
        return (f"<SharedRun {self.page.name!r}: {self.page.frames} frames of "
                f"{self.page.total:,} steps, {self.page.bytes / 1e6:.2f} MB>")


def replay(scenario: Scenario | str | Path, *, strategy: str | None = None,
           agents: int | None = None, split: str | None = None,
           trajectory: str | None = None, steps_per_frame: int | None = None,
           fps: int = DEFAULT_FPS, max_mb: float = DEFAULT_MAX_MB,
           height: int = DEFAULT_HEIGHT) -> SharedRun:
    """The replay of ``scenario``'s run (a static scenario's name such as "example1" or
    "crossing_movers", a scenario file, or a ``Scenario``), with the options of
    ``sfc-viewer share``."""
    options = ShareOptions(strategy=strategy, agents=agents, split=split,
                           trajectory=trajectory, steps_per_frame=steps_per_frame, fps=fps,
                           max_mb=max_mb)
    return SharedRun(build_replay(scenario, options), height=int(height))
