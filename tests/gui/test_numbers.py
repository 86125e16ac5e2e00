"""The waypoint numbers drawn as one mesh (app.scene.numbers, issue 28): every waypoint's
quad sits at its cell's top-left corner and shows its own number, read back from the GLB
(positions, texture coordinates and the atlas PNG it carries) as a tab would sample it."""

from __future__ import annotations

import numpy as np
from helpers import read_glb

from app.scene.numbers import _FONT, GLYPH_H, GLYPH_W, PAD, numbers_glb
from sfc_core.curves.hilbert import hilbert_cells


def _expected(text: str) -> np.ndarray:
    """The ink (True) of ``text`` in the 5 x 7 font, boxed by PAD on each side."""
    w = len(text) * (GLYPH_W + 1) - 1 + 2 * PAD
    out = np.zeros((GLYPH_H + 2 * PAD, w), bool)
    for k, d in enumerate(text):
        g = np.array([[ch == "#" for ch in row] for row in _FONT[d]])
        x = PAD + k * (GLYPH_W + 1)
        out[PAD:PAD + GLYPH_H, x:x + GLYPH_W] = g
    return out


def test_each_waypoint_shows_its_own_number_in_its_own_cell() -> None:
    side = 16
    cells = np.asarray(hilbert_cells(4))
    c, px, z = 10.0 / side, 0.016, 0.14
    pos, uv, faces, img = read_glb(numbers_glb(cells, c, px, z))
    n = len(cells)
    assert len(pos) == 4 * n and len(faces) == 2 * n
    h, w = img.shape
    dark = img < 128
    for i, (x, y) in enumerate(cells.tolist()):
        q = pos[4 * i:4 * i + 4]
        # inside its own cell, from the top-left corner (where the labels had their anchor)
        assert q[:, 0].min() >= x * c and q[:, 0].max() <= (x + 1) * c, i
        assert q[:, 1].min() >= y * c and q[:, 1].max() <= (y + 1) * c, i
        assert abs(q[:, 0].min() - (x + 0.06) * c) < 1e-5
        assert abs(q[:, 1].max() - (y + 0.94) * c) < 1e-5
        np.testing.assert_allclose(q[:, 2], z)
        # the texels it maps: exactly the number's glyphs (a pixel a font pixel)
        t = uv[4 * i:4 * i + 4]
        u0, u1 = round(t[:, 0].min() * w), round(t[:, 0].max() * w)
        v0, v1 = round(t[:, 1].min() * h), round(t[:, 1].max() * h)
        want = _expected(str(i))
        # upright and not mirrored: the quad's top edge takes the image's top rows (glTF's
        # v runs down the image), its left edge the slot's left columns
        top = q[:, 1] == q[:, 1].max()
        assert np.allclose(t[top, 1], t[:, 1].min()) and np.allclose(t[~top, 1], t[:, 1].max())
        left = q[:, 0] == q[:, 0].min()
        assert np.allclose(t[left, 0], t[:, 0].min()), i
        assert (v1 - v0, u1 - u0) == want.shape, i
        np.testing.assert_array_equal(dark[v0:v1, u0:u1], want, err_msg=f"waypoint {i}")
        # the quad's size is the box's in font pixels, texels not stretched
        assert abs((q[:, 0].max() - q[:, 0].min()) / px - want.shape[1]) < 1e-3
        assert abs((q[:, 1].max() - q[:, 1].min()) / px - want.shape[0]) < 1e-3
    # the faces cover each quad whole, and only its own corners
    assert all(len(set((f // 4).tolist())) == 1 for f in faces)
