"""Shared test helpers (a plain module, so it never clashes with a conftest.py)."""

from __future__ import annotations

import contextlib
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.cli import main
from sfc_core.grid import graph_for  # noqa: F401  (re-exported for the tests)

ROOT = Path(__file__).resolve().parent.parent
STATIC = ROOT / "static_scenarios"


def mask(n: int, indices) -> np.ndarray:
    out = np.zeros(n, dtype=bool)
    out[list(indices)] = True
    return out


@dataclass(frozen=True)
class Ran:
    """What a command left behind, as subprocess.CompletedProcess names it."""

    returncode: int
    stdout: str
    stderr: str


def run_cli(*args: str) -> Ran:
    """``sfc-viewer ARGS`` in this process, from the project's root (relative paths in the
    tests mean that folder): what a user sees (stdout, stderr, exit code) at no process
    start.  An argparse refusal's SystemExit becomes its exit code, as in the program."""
    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(list(args))
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else 1
    finally:
        os.chdir(here)
    return Ran(code, out.getvalue(), err.getvalue())


CLAIMS_ENV = "SFC_README_CLAIMS"


def claim(count: int) -> None:
    """The running test ran ``count`` random cases: the figure the docs give for it.  When
    $SFC_README_CLAIMS names a file (tests/test_readme_claims.py sets it and runs the tests
    the docs name), a line {"test": node id, "count": count} is appended to it; otherwise
    nothing happens."""
    out = os.environ.get(CLAIMS_ENV)
    if not out:
        return
    node = os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" (", 1)[0]
    with open(out, "a", encoding="utf-8") as f:
        f.write(json.dumps({"test": node, "count": int(count)}) + "\n")


def read_glb(glb: bytes):
    """A textured GLB's positions, texture coordinates, faces and its image (grey), as a
    tab would read them (``app.scene.numbers``'s meshes); its sampler must be nearest."""
    import struct

    from PIL import Image

    _, _, total = struct.unpack("<III", glb[:12])
    assert total == len(glb)
    jlen, _ = struct.unpack("<II", glb[12:20])
    doc = json.loads(glb[20:20 + jlen])
    blen, _ = struct.unpack("<II", glb[20 + jlen:28 + jlen])
    body = glb[28 + jlen:28 + jlen + blen]

    def view(i):
        v = doc["bufferViews"][i]
        return body[v["byteOffset"]:v["byteOffset"] + v["byteLength"]]

    acc = doc["accessors"]
    prim = doc["meshes"][0]["primitives"][0]
    pos = np.frombuffer(view(acc[prim["attributes"]["POSITION"]]["bufferView"]),
                        np.float32).reshape(-1, 3)
    uv = np.frombuffer(view(acc[prim["attributes"]["TEXCOORD_0"]]["bufferView"]),
                       np.float32).reshape(-1, 2)
    faces = np.frombuffer(view(acc[prim["indices"]]["bufferView"]), np.uint32).reshape(-1, 3)
    img = np.asarray(Image.open(io.BytesIO(view(doc["images"][0]["bufferView"]))).convert("L"))
    assert doc["samplers"][0]["magFilter"] == 9728  # nearest: the pixel font stays sharp
    return pos, uv, faces, img
