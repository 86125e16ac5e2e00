"""ROS ``map_server`` maps: the ``.yaml`` and its PGM or PNG image, read and written.

A map_server map is an image and a yaml that says how to read it::

    image: floor.pgm          # relative to the yaml's folder
    resolution: 0.05          # metres per pixel
    origin: [-10.0, -10.0, 0.0]  # the bottom-left pixel's corner (x, y, yaw)
    occupied_thresh: 0.65
    free_thresh: 0.196
    negate: 0
    mode: trinary             # trinary | scale | raw

The image's top row is the largest y, so it is flipped on load (``rows`` keep the file's
order, row 0 = top, as a MovingAI map's do, and ``place_map`` puts them on the grid).  Each
pixel is classified as map_server does: with ``p = (255 - v) / 255`` (``v / 255`` when
``negate``), p above ``occupied_thresh`` is occupied, below ``free_thresh`` free, else
unknown; ``raw`` reads the value itself as occupancy 0..100 (above 100: unknown).  In
``scale`` mode the values between the thresholds and a transparent pixel are unknown as
well.  Unknown cells are blocked unless the scenario says ``"unknown": "free"``.

Every error is a ValueError naming the yaml key or the pixel (``floor.yaml: resolution: ...``,
``floor.pgm: pixel (3, 0) ...``).
"""

from __future__ import annotations

import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np

from ..describe import describe, got
from .files import read_file, read_text
from .movingai import MAX_MAP_BYTES, MAX_MAP_CELLS

MODES = ("trinary", "scale", "raw")
UNKNOWN_POLICIES = ("blocked", "free")
YAML_KEYS = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate",
             "mode")
MAX_YAML_BYTES = 1 << 20

# What map_saver writes: occupied dark, free light, unknown the grey between.
PGM_OCCUPIED, PGM_FREE, PGM_UNKNOWN = 0, 254, 205
OCCUPIED, FREE, UNKNOWN = 1, 0, -1


@dataclass(frozen=True)
class RosMeta:
    """The yaml, checked: where the image is and how to read it."""

    image: str
    resolution: float
    origin: tuple[float, float, float]
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    negate: bool = False
    mode: str = "trinary"


@dataclass(frozen=True)
class RosMap:
    """A read map: ``cls`` is (H, W) int8, 1 occupied / 0 free / -1 unknown, row 0 = the
    image's top row (the largest y)."""

    meta: RosMeta
    cls: np.ndarray

    def rows(self, unknown: str = "blocked") -> np.ndarray:
        """(H, W) bool, True = blocked, row 0 = top (``place_map``'s input)."""
        if unknown == "blocked":  # one pass, no second full-size mask
            return self.cls != FREE
        return self.cls == OCCUPIED


def _number(doc: dict, key: str, where: str, default: float | None = None) -> float:
    value = doc.get(key, default)
    if value is None:
        raise ValueError(f"{where}: {key}: missing (map_server needs it)")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: {key}: must be a finite number, got {got(value)}")
    return float(value)


def _safe_yaml(text: str):
    """``yaml.safe_load`` without aliases: a map_server yaml needs none, and a nest of
    anchors 476 bytes long expands to gigabytes (issue 25, item 1).  The refusal comes
    at the first ``*alias``, before anything is expanded."""
    import yaml

    class NoAliases(yaml.SafeLoader):
        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                event = self.peek_event()
                raise yaml.composer.ComposerError(
                    None, None, "an alias (*name): a map_server yaml needs none, refused",
                    event.start_mark)
            return super().compose_node(parent, index)

    loader = NoAliases(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def parse_ros_yaml(text: str, where: str = "map.yaml") -> RosMeta:
    """The yaml's keys, checked; ValueError ``"<where>: <key>: ..."``.  No value read from
    the file is echoed (it may be another user's secret, or megabytes): the message says
    what kind of value it is (``sfc_core.describe``)."""
    import yaml

    try:
        doc = _safe_yaml(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(e, "problem", None) or ""
        why = f": {problem[:80]}" if problem.startswith("an alias") else ""
        raise ValueError(f"{where}: not valid YAML{at}{why}") from None
    except RecursionError:
        raise ValueError(f"{where}: not valid YAML: nested too deep") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{where}: expected a mapping of keys (image, resolution, origin, ...)")
    unknown = [k for k in doc if k not in YAML_KEYS]
    if unknown:
        raise ValueError(f"{where}: an unknown key ({describe(unknown[0])}); map_server's "
                         f"keys are {', '.join(YAML_KEYS)}")
    image = doc.get("image")
    if not isinstance(image, str) or not image.strip():
        raise ValueError(f"{where}: image: missing, or not a file name")
    if len(image) > 4096 or "\0" in image:
        raise ValueError(f"{where}: image: not a usable file name ({describe(image)})")
    resolution = _number(doc, "resolution", where)
    if resolution <= 0:
        raise ValueError(f"{where}: resolution: must be > 0, got {resolution:g}")
    origin = doc.get("origin")
    if (not isinstance(origin, (list, tuple)) or len(origin) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                   for v in origin)):
        raise ValueError(f"{where}: origin: must be [x, y, yaw], three finite numbers, got "
                         f"{describe(origin)}")
    occ = _number(doc, "occupied_thresh", where, 0.65)
    free = _number(doc, "free_thresh", where, 0.196)
    if not 0 <= free <= occ <= 1:
        raise ValueError(f"{where}: free_thresh {free:g} and occupied_thresh {occ:g} need "
                         "0 <= free_thresh <= occupied_thresh <= 1")
    negate = doc.get("negate", 0)
    if not isinstance(negate, (bool, int)) or negate not in (0, 1):
        raise ValueError(f"{where}: negate: must be 0 or 1, got {got(negate)}")
    mode = doc.get("mode", "trinary")
    if not isinstance(mode, str) or mode not in MODES:
        raise ValueError(f"{where}: mode: must be one of {', '.join(MODES)}, got "
                         f"{describe(mode)}")
    return RosMeta(image.strip(), resolution, tuple(float(v) for v in origin),  # type: ignore[arg-type]
                   occ, free, bool(negate), str(mode))


def _pgm_tokens(raw: bytes, count: int, pos: int, name: str) -> tuple[list[int], int]:
    """``count`` header integers from ``pos`` (comments skipped) and the position after."""
    out: list[int] = []
    n = len(raw)
    while len(out) < count:
        while pos < n and raw[pos:pos + 1].isspace():
            pos += 1
        if pos < n and raw[pos:pos + 1] == b"#":
            while pos < n and raw[pos:pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < n and raw[pos:pos + 1].isdigit():
            pos += 1
        if start == pos:
            raise ValueError(f"{name}: header: expected width, height and maxval")
        out.append(int(raw[start:pos]))
    return out, pos


MAX_DECODED_BYTES = 32 << 20  # an image's pixels once decoded: 4096 x 4096 gray (8 or 16
#                               bits), 2896 x 2896 RGB or RGBA (map_saver writes gray)
STRIP_ROWS = 32  # rows classified at a time: the float copies are a strip's, not the image's


def _pgm_header(raw: bytes, name: str) -> tuple[bytes, int, int, int, int]:
    """(magic, width, height, maxval, position of the first pixel byte), checked before any
    pixel is read."""
    magic = raw[:2]
    if magic not in (b"P2", b"P5"):
        raise ValueError(f"{name}: not a PGM (expected P2 or P5 at the start)")
    (width, height, maxval), pos = _pgm_tokens(raw, 3, 2, name)
    if width == 0 or height == 0:
        raise ValueError(f"{name}: header: {width} x {height} pixels; need at least 1 x 1")
    if width * height > MAX_MAP_CELLS:
        raise ValueError(f"{name}: header: {width:,} x {height:,} pixels is over the limit of "
                         f"{MAX_MAP_CELLS:,} (4096 x 4096)")
    if not 0 < maxval < 65536:
        raise ValueError(f"{name}: header: maxval must be within 1..65535, got {maxval}")
    return magic, width, height, maxval, pos


def _pgm_values(raw: bytes, name: str) -> tuple[np.ndarray, int]:
    """The (H, W) pixel values of a P2 or P5 PGM (uint8, uint16 or int32; a P5's a view of
    ``raw``, no copy) and maxval.  A P2 is parsed by numpy, never split into a list of
    words (a 64 MB P2 took 1 GB so)."""
    magic, width, height, maxval, pos = _pgm_header(raw, name)
    count = width * height
    if magic == b"P5":
        pos += 1  # the one whitespace byte after maxval
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        need = count * dtype.itemsize
        view = memoryview(raw)[pos:pos + need]
        if len(view) < need:
            got = len(view) // dtype.itemsize
            raise ValueError(f"{name}: pixel ({got % width}, {got // width}): the file ends "
                             f"after {got:,} of {count:,} pixels")
        values: np.ndarray = np.frombuffer(view, dtype=dtype).reshape(height, width)
    else:
        body = raw[pos:]
        bad = body.translate(None, b"0123456789 \t\r\n\x0b\x0c")
        if bad:
            at = body.index(bad[:1])
            i = len(body[:at].split())
            raise ValueError(f"{name}: pixel ({i % width}, {i // width}): "
                             "not a whole number")
        long = re.search(rb"\d{6}", body)
        if long is not None:  # past any maxval; and int32 holds what is left
            i = len(body[:long.start()].split())
            raise ValueError(f"{name}: pixel ({i % width}, {i // width}): over maxval "
                             f"{maxval}")
        flat = np.fromstring(body, dtype=np.int32, sep=" ") if body.strip() else \
            np.zeros(0, np.int32)
        if len(flat) < count:
            got = len(flat)
            raise ValueError(f"{name}: pixel ({got % width}, {got // width}): the file ends "
                             f"after {got:,} of {count:,} pixels")
        values = flat[:count].reshape(height, width)
    if int(values.max()) > maxval:
        r, c = divmod(int(np.argmax(values.ravel() > maxval)), width)
        raise ValueError(f"{name}: pixel ({c}, {r}): {int(values[r, c])} is over maxval "
                         f"{maxval}")
    return values, maxval


def read_pgm(raw: bytes, name: str = "map.pgm") -> np.ndarray:
    """(H, W) float array in 0..1 (the value over maxval) of a P2 or P5 PGM."""
    values, maxval = _pgm_values(raw, name)
    return values / maxval


def _open_png(raw: bytes, name: str):
    """The PNG, decoded after its size is checked against MAX_MAP_CELLS pixels and
    MAX_DECODED_BYTES decoded (75 KB of PNG can hold 4096 x 4096 RGBA)."""
    try:
        from PIL import Image
    except ImportError:
        raise ValueError(f"{name}: reading a PNG needs Pillow (pip install "
                         "'sfc-viewer[figures]'); or save the image as PGM") from None
    try:
        img = Image.open(io.BytesIO(raw))
        if img.format != "PNG":
            raise ValueError
        w, h = img.size
        if w * h > MAX_MAP_CELLS:
            raise ValueError(f"{name}: {w:,} x {h:,} pixels is over the limit of "
                             f"{MAX_MAP_CELLS:,} (4096 x 4096)")
        # What Pillow holds a pixel in: a byte for gray or a palette, two for 16-bit gray,
        # four for anything else (gray with alpha and RGB too).
        per_pixel = (1 if img.mode in ("1", "L", "P") else
                     2 if img.mode.startswith("I;16") else 4)
        if w * h * per_pixel > MAX_DECODED_BYTES:
            raise ValueError(f"{name}: {w:,} x {h:,} pixels of {img.mode} decode to "
                             f"{w * h * per_pixel:,} bytes, over the limit of "
                             f"{MAX_DECODED_BYTES >> 20} MB (save it as grayscale)")
        img.load()
    except ValueError as e:
        raise ValueError(str(e) or f"{name}: not a PNG image") from None
    except Exception:  # Pillow's many decode errors (and its own bomb check): one message
        raise ValueError(f"{name}: not a readable PNG image") from None
    return img


def _png_strip(img, r0: int, r1: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Rows r0..r1 - 1 of a decoded PNG as map_server reads them: lightness 0..1 (channels
    averaged) and alpha 0..1 (None without one)."""
    part = img.crop((0, r0, img.size[0], r1))
    if img.mode in ("I", "I;16", "I;16B"):
        a = np.asarray(part, dtype=np.float64)
        return a / (65535.0 if img.info.get("_sfc_wide") else 255.0), None
    if "A" in img.getbands() or (img.mode == "P" and "transparency" in img.info):
        rgba = np.asarray(part.convert("RGBA"), dtype=np.float64) / 255.0
        return rgba[..., :3].mean(axis=2), rgba[..., 3]
    rgb = np.asarray(part.convert("RGB"), dtype=np.float64) / 255.0
    return rgb.mean(axis=2), None


def read_png(raw: bytes, name: str = "map.png") -> tuple[np.ndarray, np.ndarray | None]:
    """(H, W) float 0..1 lightness (channels averaged, as map_server does) and the alpha in
    0..1 (None without one) of a PNG, read with Pillow."""
    img = _open_png(raw, name)
    _mark_wide(img)
    return _png_strip(img, 0, img.size[1])


def _mark_wide(img) -> None:
    """A 16-bit image's scale, from its largest value (as before: over 255 is 16-bit)."""
    if img.mode in ("I", "I;16", "I;16B"):
        lo, hi = img.getextrema()
        img.info["_sfc_wide"] = hi > 255


def classify(value: np.ndarray, alpha: np.ndarray | None, meta: RosMeta) -> np.ndarray:
    """Each pixel as map_server reads it: 1 occupied, 0 free, -1 unknown (int8)."""
    out = np.full(value.shape, UNKNOWN, dtype=np.int8)
    if meta.mode == "raw":
        v = np.rint(value * 255.0)
        out[v <= 100] = UNKNOWN
        known = v <= 100
        out[known & (v > meta.occupied_thresh * 100)] = OCCUPIED
        out[known & (v < meta.free_thresh * 100)] = FREE
        return out
    p = value if meta.negate else 1.0 - value
    out[p > meta.occupied_thresh] = OCCUPIED
    out[p < meta.free_thresh] = FREE
    if meta.mode == "scale" and alpha is not None:
        out[alpha < 1.0] = UNKNOWN
    return out


def image_path(yaml_path: Path, meta: RosMeta) -> Path:
    """Where the yaml's image is: relative to the yaml's folder unless absolute."""
    p = Path(meta.image)
    return p if p.is_absolute() else yaml_path.parent / p


def decode_ros(yaml_text: str, image: bytes, yaml_name: str = "map.yaml") -> RosMap:
    """A map from the yaml's text and the image's bytes (PGM or PNG, told by its bytes)."""
    meta = parse_ros_yaml(yaml_text, yaml_name)
    img_name = (PurePosixPath(meta.image.replace("\\", "/")).name or meta.image)[:60]
    # Classified a strip of rows at a time: the float copies (8 bytes a channel) are a
    # strip's; the whole image stays in its file's own bytes (issue 25, item 3).
    if image[:8] == b"\x89PNG\r\n\x1a\n":
        img = _open_png(image, img_name)
        _mark_wide(img)
        width, height = img.size

        def strip(r0: int, r1: int) -> tuple[np.ndarray, np.ndarray | None]:
            return _png_strip(img, r0, r1)
    elif image[:2] in (b"P2", b"P5"):
        values, maxval = _pgm_values(image, img_name)
        height, width = values.shape

        def strip(r0: int, r1: int) -> tuple[np.ndarray, np.ndarray | None]:
            return values[r0:r1] / maxval, None
    else:
        raise ValueError(f"{img_name}: neither a PGM (P2, P5) nor a PNG image")
    cls = np.empty((height, width), dtype=np.int8)
    for r0 in range(0, height, STRIP_ROWS):
        r1 = min(height, r0 + STRIP_ROWS)
        value, alpha = strip(r0, r1)
        cls[r0:r1] = classify(value, alpha, meta)
    return RosMap(meta, cls)


def read_ros_map(yaml_path: Path, *, field: str = "ros_map") -> RosMap:
    """Read a yaml and its image; every failure a ValueError naming ``field`` and the file."""
    text = read_text(yaml_path, field, MAX_YAML_BYTES)
    try:
        meta = parse_ros_yaml(text, yaml_path.name)
    except ValueError as e:
        raise ValueError(f"{field}: {e}") from None
    img = image_path(yaml_path, meta)
    image = read_file(img, f"{field}: {yaml_path.name}: image", max_bytes=MAX_MAP_BYTES)
    try:
        return decode_ros(text, image, yaml_path.name)
    except ValueError as e:
        raise ValueError(f"{field}: {e}") from None


def check_unknown(value: str | None, field: str = "obstacles.unknown") -> str:
    """The ``unknown`` policy (default blocked); ValueError naming the field."""
    if value is None:
        return "blocked"
    if value not in UNKNOWN_POLICIES:
        raise ValueError(f"{field}: {value!r} must be 'blocked' or 'free'")
    return value


# --------------------------------------------------------------------------- writing


def encode_pgm(grid: np.ndarray) -> bytes:
    """P5 PGM of a ``[y, x]`` blocked grid (y up): occupied 0, free 254, one pixel per
    cell, the top row the largest y."""
    g = np.asarray(grid, dtype=bool)[::-1]
    pixels = np.where(g, PGM_OCCUPIED, PGM_FREE).astype(np.uint8)
    h, w = pixels.shape
    return b"P5\n# sfc-viewer\n%d %d\n255\n" % (w, h) + pixels.tobytes()


def ros_yaml_text(image: str, resolution: float = 1.0,
                  origin: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    """The yaml map_saver would write for an image written by ``encode_pgm``."""
    ox, oy, yaw = (float(v) for v in origin)
    return (f"image: {json.dumps(image)}\n"
            f"resolution: {float(resolution)!r}\n"
            f"origin: [{ox!r}, {oy!r}, {yaw!r}]\n"
            "negate: 0\n"
            "occupied_thresh: 0.65\n"
            "free_thresh: 0.25\n"
            "mode: trinary\n")
