"""The cell base (``cells.py``) drawn opaque and unfiltered in each tab: the one place where
the viewer reaches into the browser's three.js objects to change how a node is drawn.

Why: in Chromium's software GL (SwiftShader) the cell base, one image over the whole grid,
cost about 30 ms of the GPU process a frame at every size (``benchmarks/bench_fps.py``;
docs/performance.md), most of it trilinear filtering through mipmaps and blending.
viser 1.1.1 draws every image as a transparent, mipmapped, linearly filtered texture and
offers no switch.  The base is opaque, and where a cell is at least a pixel wide (a
texture of at most ``NEAREST_MAX_TEXELS`` a side: every grid up to 512 x 512, the small
ones upsampled) the nearest texel is the cell's exact colour, so this sets each base
texture to nearest filtering without mipmaps and its material to opaque: about 22 ms less
a frame, measured.  A 1024 x 1024 base (a cell under a pixel) keeps its mipmaps for
minifying (a pixel shows the average of its cells) and gets nearest filtering only where
it is magnified (zoomed in: crisp cells).  The image's own material already skips tone
mapping, so the colours stay the palette's exactly; a glTF quad with its own texture and
sampler (the other way to an opaque, unfiltered texture) is tone mapped by the client and
cannot show the palette's saturated blues, and measured slower.

The snippet rides on every frame's probe (``viewer.FrameSync``), so a texture is set up
within a frame of its decoding, in every tab, late joiners too; it changes how a texel is
sampled and blended, never which state a frame shows (issue 22 §1)."""

from __future__ import annotations

import json

NEAREST_MAX_TEXELS = 512  # textures up to this wide are sampled nearest-only, no mipmaps
BASE_FRAMES = ("/cells/base", "/compare/cells/base")  # CellLayer roots' base frames
_NEAREST, _LINEAR_MIPMAP_LINEAR = 1003, 1008  # three.js filter constants


def patch_js(frames: tuple[str, ...] = BASE_FRAMES) -> str:
    """JavaScript (a statement) that sets up every decoded base texture under ``frames``
    once: opaque material, nearest filtering (and no mipmaps up to NEAREST_MAX_TEXELS)."""
    return (
        "{ const m = window.__viserMutable; if (m && m.nodeRefFromName) { "
        f"for (const name of {json.dumps(list(frames))}) {{ "
        "const g = m.nodeRefFromName[name]; if (!g) continue; "
        "g.traverse((o) => { const mt = o.material, t = mt && mt.map; "
        "if (!t || !t.image || t.userData.sfcOpaque) return; "
        "const w = t.image.naturalWidth || t.image.width; if (!w) return; "
        f"t.userData.sfcOpaque = true; t.magFilter = {_NEAREST}; "
        f"if (w <= {NEAREST_MAX_TEXELS}) {{ t.minFilter = {_NEAREST}; "
        "t.generateMipmaps = false; } "
        "t.needsUpdate = true; mt.transparent = false; mt.needsUpdate = true; }); } } }")
