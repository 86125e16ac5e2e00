"""The waypoint numbers of a 2D grid (iteration <= 4) as one unlit mesh: a quad a number
at its cell's top-left corner, textured from one atlas of 5 x 7 pixel digits on pale boxes
(sampled nearest, so the digits stay sharp).

Why: as viser labels they were 256 scene nodes at iteration 4, and a class server (issue
28) built them per tab: most of an iteration change's time, under viser's scene-node
lock, while the class's clicks waited (``benchmarks/bench_class.py``).  One GLB is one
node, and its bytes depend only on the curve's cells and the size, so they are made once
(``numbers_glb`` is cached) for every tab on that grid.  The numbers never change during a
run, so the mesh being parsed frames after its message (``glb.py``) does not matter.  In
3D the numbers stay labels (``curve.draw_numbers``): each is lifted onto its block's top
as the blocks come and go during a run, which a mesh parsed late could not follow."""

from __future__ import annotations

import functools
import threading

import numpy as np

from .glb import pack_glb, unlit_factor
from .png import encode_rgba_png

# 5 x 7 digits, top row first ("#": ink).
_FONT = {
    "0": (" ### ", "#   #", "#  ##", "# # #", "##  #", "#   #", " ### "),
    "1": ("  #  ", " ##  ", "  #  ", "  #  ", "  #  ", "  #  ", " ### "),
    "2": (" ### ", "#   #", "    #", "   # ", "  #  ", " #   ", "#####"),
    "3": ("#####", "   # ", "  #  ", "   # ", "    #", "#   #", " ### "),
    "4": ("   # ", "  ## ", " # # ", "#  # ", "#####", "   # ", "   # "),
    "5": ("#####", "#    ", "#### ", "    #", "    #", "#   #", " ### "),
    "6": ("  ## ", " #   ", "#    ", "#### ", "#   #", "#   #", " ### "),
    "7": ("#####", "    #", "   # ", "  #  ", " #   ", " #   ", " #   "),
    "8": (" ### ", "#   #", "#   #", " ### ", "#   #", "#   #", " ### "),
    "9": (" ### ", "#   #", "#   #", " ####", "    #", "   # ", " ##  "),
}
INK_RGB = (40, 40, 40)  # as viser's labels: dark text on a pale box
BOX_RGB = (238, 238, 238)
GLYPH_W, GLYPH_H, PAD = 5, 7, 1  # in font pixels; a digit is followed by one blank column
SLOT_W, SLOT_H = 3 * (GLYPH_W + 1) + 2 * PAD, GLYPH_H + 2 * PAD  # a number's atlas slot
COLUMNS = 16  # slots a row of the atlas
_MAKING = threading.Lock()


def label_width(text: str) -> int:
    """A number's box, in font pixels wide (``SLOT_H`` tall)."""
    return len(text) * (GLYPH_W + 1) - 1 + 2 * PAD


@functools.lru_cache(maxsize=8)
def _shade(rgb) -> np.ndarray:
    """The texel (sRGB) the client shows as ``rgb`` after its tone mapping (``glb.py``),
    as near as a texel of at most 255 gets."""
    lin = np.clip(np.asarray(unlit_factor(rgb)[:3]), 0.0, 1.0)
    srgb = np.where(lin <= 0.0031308, lin * 12.92, 1.055 * lin ** (1 / 2.4) - 0.055)
    out = np.round(srgb * 255).astype(np.uint8)
    out.setflags(write=False)  # cached: shared by every call
    return out


@functools.lru_cache(maxsize=8)
def atlas(n: int) -> np.ndarray:
    """Numbers 0 .. n-1 on their boxes, ``COLUMNS`` slots a row (RGB, row 0 on top; a
    slot's right part past its number's box is never shown)."""
    rows = -(-n // COLUMNS)
    img = np.empty((rows * SLOT_H, COLUMNS * SLOT_W, 3), np.uint8)
    img[:] = _shade(BOX_RGB)
    ink = _shade(INK_RGB)
    glyphs = {d: np.array([[ch == "#" for ch in row] for row in rows_])
              for d, rows_ in _FONT.items()}
    for i in range(n):
        y0, x0 = (i // COLUMNS) * SLOT_H + PAD, (i % COLUMNS) * SLOT_W + PAD
        for k, d in enumerate(str(i)):
            gx = x0 + k * (GLYPH_W + 1)
            img[y0:y0 + GLYPH_H, gx:gx + GLYPH_W][glyphs[d]] = ink
    img.setflags(write=False)  # cached: shared by every call
    return img


@functools.lru_cache(maxsize=16)
def _numbers_glb(cells: bytes, n: int, c: float, px: float, z: float) -> bytes:
    xy = np.frombuffer(cells, np.int64).reshape(n, 2).astype(np.float64)
    widths = np.array([label_width(str(i)) for i in range(n)], np.float64)
    # the anchor: the box's top-left corner, where the labels had theirs
    left, top = (xy[:, 0] + 0.06) * c, (xy[:, 1] + 0.94) * c
    right, bottom = left + widths * px, top - SLOT_H * px
    v = np.zeros((n, 4, 3), np.float32)
    v[:, :, 0] = np.c_[left, right, right, left]
    v[:, :, 1] = np.c_[bottom, bottom, top, top]
    v[:, :, 2] = z
    img = atlas(n)
    h, w = img.shape[:2]
    idx = np.arange(n)
    u0 = (idx % COLUMNS) * SLOT_W / w
    u1 = u0 + widths / w
    t0 = (idx // COLUMNS) * SLOT_H / h  # glTF's v runs down the image
    t1 = t0 + SLOT_H / h
    uv = np.zeros((n, 4, 2), np.float32)
    uv[:, :, 0] = np.c_[u0, u1, u1, u0]
    uv[:, :, 1] = np.c_[t1, t1, t0, t0]
    base = (idx * 4)[:, None]
    f = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).astype(np.uint32)
    return textured_glb(v.reshape(-1, 3), uv.reshape(-1, 2), f.reshape(-1),
                        encode_rgba_png(img))


def numbers_glb(cells: np.ndarray, c: float, px: float, z: float) -> bytes:
    """Waypoint i's number at cell ``cells[i]`` (cell side ``c``), a font pixel ``px``
    world units, on the plane ``z``.  Cached: every tab on the same grid gets the same
    bytes."""
    arr = np.ascontiguousarray(cells, np.int64).reshape(-1, 2)
    # One tab makes them, the others wait and take its bytes: a class's fifteen tabs
    # changing iteration at once each missed the cache and made the same mesh.
    with _MAKING:
        return _numbers_glb(arr.tobytes(), len(arr), float(c), float(px), float(z))


def textured_glb(verts: np.ndarray, uv: np.ndarray, faces: np.ndarray, png: bytes) -> bytes:
    """A GLB of one unlit, double-sided mesh textured with ``png``, sampled nearest."""
    chunks: list[bytes] = []
    views: list[dict] = []
    offset = 0

    def add(data: bytes, target: int | None) -> int:
        nonlocal offset
        view: dict = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        views.append(view)
        pad = (-len(data)) % 4
        chunks.append(data + b"\0" * pad)
        offset += len(data) + pad
        return len(views) - 1

    v = np.ascontiguousarray(verts, np.float32)
    t = np.ascontiguousarray(uv, np.float32)
    f = np.ascontiguousarray(faces, np.uint32)
    accessors = [
        {"bufferView": add(v.tobytes(), 34962), "componentType": 5126, "count": len(v),
         "type": "VEC3", "min": v.min(axis=0).tolist(), "max": v.max(axis=0).tolist()},
        {"bufferView": add(t.tobytes(), 34962), "componentType": 5126, "count": len(t),
         "type": "VEC2"},
        {"bufferView": add(f.tobytes(), 34963), "componentType": 5125, "count": len(f),
         "type": "SCALAR"},
    ]
    image_view = add(png, None)
    body = b"".join(chunks)
    near, clamp = 9728, 33071
    doc = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_materials_unlit"],
           "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                       "indices": 2, "material": 0}]}],
           "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                   "metallicFactor": 0.0,
                                                   "roughnessFactor": 1.0},
                          "doubleSided": True,
                          "extensions": {"KHR_materials_unlit": {}}}],
           "textures": [{"sampler": 0, "source": 0}],
           "samplers": [{"magFilter": near, "minFilter": near, "wrapS": clamp,
                         "wrapT": clamp}],
           "images": [{"bufferView": image_view, "mimeType": "image/png"}],
           "accessors": accessors, "bufferViews": views,
           "buffers": [{"byteLength": len(body)}]}
    return pack_glb(doc, body)
