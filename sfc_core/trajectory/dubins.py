"""``dubins``: placeholder until the Dubins / Reeds-Shepp joins land (next commit)."""

from __future__ import annotations

import numpy as np

from .primitives import Pieces


def dubins_pieces(centres: np.ndarray, big_r: float, reverse: bool
                  ) -> tuple[Pieces, np.ndarray]:
    raise NotImplementedError("method: dubins is not built yet")
