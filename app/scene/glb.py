"""Flat, unlit, opaque triangles or one-pixel GL lines for the scene as a minimal glTF
binary (``add_glb``).

Why: in Chromium's software GL (SwiftShader) a scene node costs what it covers on screen
and how it is shaded.  The static lines of a small grid (the original curve, the grid
lines) cost a whole-grid transparent, mipmapped image or thick line segments before
(``benchmarks/bench_fps.py``, docs/performance.md); as a few thousand unlit opaque
triangles they cover only their own pixels.  SwiftShader also pays for every triangle and
every pixel row a triangle spans, so the 8,190 thin triangles of a 64 x 64 curve cost
about 20 ms a frame and its 260 grid-line triangles (tall, thin) 17 ms; as GL lines
(``faces`` None) about half and three quarters of that.  viser has no unlit mesh of its
own (its meshes are lit, so their colours shift), but its GLB loader honours
``KHR_materials_unlit`` (for lines it copies the colour into a line material).

The client tone-maps a GLB's materials (three.js ACES filmic, exposure 1) and encodes
sRGB; ``unlit_factor`` inverts that, so the colour on screen is the one asked for.
Static geometry only: a GLB is parsed asynchronously, frames after its message, so
nothing that changes during a run may be drawn this way (issue 22 §1)."""

from __future__ import annotations

import json
import struct

import numpy as np

_ACES_IN = np.array([[0.59719, 0.35458, 0.04823],
                     [0.07600, 0.90834, 0.01566],
                     [0.02840, 0.13383, 0.83777]])
_ACES_OUT = np.array([[1.60475, -0.53108, -0.07367],
                      [-0.10208, 1.10813, -0.00605],
                      [-0.00327, -0.07276, 1.07602]])


def _aces(c: np.ndarray) -> np.ndarray:
    """three.js ``ACESFilmicToneMapping`` (linear in, linear out, exposure 1)."""
    v = _ACES_IN @ (c / 0.6)
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return np.clip(_ACES_OUT @ (a / b), 0.0, 1.0)


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def unlit_factor(rgb) -> list[float]:
    """The glTF base colour factor (linear) that the client shows as sRGB ``rgb`` (0-255)
    after its tone mapping: Newton's method on the 3-channel map."""
    want = _srgb_to_linear(np.asarray(rgb, float) / 255.0)
    x = want.copy()
    for _ in range(60):
        f = _aces(x) - want
        if np.abs(f).max() < 1e-7:
            break
        h = 1e-6
        jac = np.stack([(_aces(x + h * e) - _aces(x)) / h for e in np.eye(3)], axis=1)
        # Below zero too: ACES mixes the channels, so a colour with a zero channel (a
        # saturated blue) needs a negative input there; the shader does not clamp it.
        x = np.clip(x - np.linalg.lstsq(jac, f, rcond=None)[0], -64.0, 64.0)
    return [float(v) for v in x] + [1.0]


def unlit_glb(parts: list[tuple[np.ndarray, np.ndarray | None, tuple[int, int, int]]]
              ) -> bytes:
    """A GLB of one mesh with a primitive per part: ``(vertices (n, 3), faces (m, 3),
    rgb)``, each in its own unlit, double-sided colour; ``faces`` None: ``vertices`` are
    the ends of line segments, two a segment, drawn as GL lines one pixel wide."""
    bin_parts: list[bytes] = []
    views, accessors, prims, materials = [], [], [], []
    offset = 0

    def add(data: bytes, target: int) -> int:
        nonlocal offset
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(data),
                      "target": target})
        pad = (-len(data)) % 4
        bin_parts.append(data + b"\0" * pad)
        offset += len(data) + pad
        return len(views) - 1

    for verts, faces, rgb in parts:
        v = np.ascontiguousarray(verts, np.float32).reshape(-1, 3)
        pv = add(v.tobytes(), 34962)
        accessors.append({"bufferView": pv, "componentType": 5126, "count": len(v),
                          "type": "VEC3", "min": v.min(axis=0).tolist(),
                          "max": v.max(axis=0).tolist()})
        prim: dict[str, object] = {"attributes": {"POSITION": len(accessors) - 1}}
        if faces is None:
            prim["mode"] = 1  # LINES
        else:
            f = np.ascontiguousarray(faces, np.uint32).reshape(-1)
            fi = add(f.tobytes(), 34963)
            accessors.append({"bufferView": fi, "componentType": 5125, "count": len(f),
                              "type": "SCALAR"})
            prim["indices"] = len(accessors) - 1
        materials.append({"pbrMetallicRoughness": {"baseColorFactor": unlit_factor(rgb),
                                                   "metallicFactor": 0.0,
                                                   "roughnessFactor": 1.0},
                          "doubleSided": True, "extensions": {"KHR_materials_unlit": {}}})
        prim["material"] = len(materials) - 1
        prims.append(prim)
    body = b"".join(bin_parts)
    doc = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_materials_unlit"],
           "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": prims}], "materials": materials,
           "accessors": accessors, "bufferViews": views,
           "buffers": [{"byteLength": len(body)}]}
    return pack_glb(doc, body)


def pack_glb(doc: dict, body: bytes) -> bytes:
    """A binary glTF file: the header, the JSON chunk (padded to 4 bytes with spaces, as
    the format asks) and the binary chunk ``body`` the document's buffer views index."""
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * ((-len(js)) % 4)
    total = 12 + 8 + len(js) + 8 + len(body)
    return (struct.pack("<III", 0x46546C67, 2, total)
            + struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(body), 0x004E4942) + body)


def segments(a: np.ndarray, b: np.ndarray, z: float) -> np.ndarray:
    """The (2k, 3) ends of segments from each ``a[i]`` to ``b[i]`` ((k, 2) each) on the
    plane ``z``, for a lines part of ``unlit_glb``."""
    v = np.zeros((len(a), 2, 3), np.float32)
    v[:, 0, :2] = a
    v[:, 1, :2] = b
    v[:, :, 2] = z
    return v.reshape(-1, 3)
