"""3D view: the obstacles as extruded boxes, one batched mesh of up to ``MAX_BLOCKS``."""

from __future__ import annotations

import zlib

import numpy as np

from .append import Traffic
from .palette import BLOCK_DETECTED_RGB, BLOCK_TRUTH_RGB

MAX_BLOCKS = 20_000  # 3D boxes drawn up to this many obstacles


class Blocks3D:
    """The batched mesh of boxes (None when not drawn) and why blocks are not drawn."""

    def __init__(self, scene, traffic: Traffic) -> None:
        self.scene = scene
        self.traffic = traffic
        self.node = None
        self.notice: str | None = None  # e.g. "3D blocks are drawn up to ..."
        self._key: tuple | None = None
        self.shown: np.ndarray | None = None  # (n,) bool: the cells drawn as blocks

    def invalidate(self) -> None:
        """Draw the blocks again on the next update (truth shown, mode, grid changed)."""
        self._key = None

    def update(self, snap, *, mode_3d: bool, show_truth: bool, fast: bool, image_key,
               grid_key, centres: np.ndarray, cell: float, block: np.ndarray | None) -> None:
        if not mode_3d:
            self.shown = None
            if self.node is not None:
                self.node.remove()
                self.node = None
                self._key = None
            return
        blocked = np.asarray(snap.blocked, bool)
        det = np.asarray(snap.detected, bool)
        show = (blocked | det) if show_truth else det
        # Played fast, the blocks follow the (throttled) image.  At teaching speeds the
        # image changes every step, the blocks only when O (or the map) does: key on those.
        key = (grid_key, show_truth) + (
            (image_key,) if fast else
            (zlib.crc32(np.packbits(show).tobytes()), zlib.crc32(np.packbits(det).tobytes())))
        if key == self._key:
            return
        self._key = key
        idx = np.flatnonzero(show)
        self.shown = show if len(idx) <= MAX_BLOCKS else None
        if len(idx) > MAX_BLOCKS:
            self.notice = (f"3D: {len(idx):,} obstacles is more than the "
                           f"{MAX_BLOCKS:,} drawn as blocks; they are shown flat")
            if self.node is not None:
                self.node.remove()
                self.node = None
            return
        self.notice = None
        if len(idx) == 0:
            if self.node is not None:
                self.node.remove()
                self.node = None
            return
        h = cell * 0.8  # the view's block height
        c = cell * 0.96
        verts = np.array([[x, y, z] for z in (0, h) for y in (-c / 2, c / 2)
                          for x in (-c / 2, c / 2)], np.float32)
        faces = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                          [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]],
                         np.uint32)
        pos = centres[idx].copy()
        cols = np.where(det[idx, None], np.array(BLOCK_DETECTED_RGB, np.uint8),
                        np.array(BLOCK_TRUTH_RGB, np.uint8)).astype(np.uint8)
        wxyz = np.tile(np.array([1, 0, 0, 0], np.float32), (len(idx), 1))
        scales = None
        if block is not None:  # a mosaic: each block as wide as its cell
            scales = np.ones((len(idx), 3), np.float32)
            scales[:, :2] = block[idx, None]
        if scales is None and self.node is not None \
                and len(self.node.batched_positions) == len(idx):
            self.node.batched_positions = pos
            self.node.batched_colors = cols
            self.traffic.add("blocks", pos.nbytes + cols.nbytes, messages=2)
            return
        if self.node is not None:
            self.node.remove()
        self.node = self.scene.add_batched_meshes_simple(
            "/blocks", verts, faces, batched_wxyzs=wxyz, batched_positions=pos,
            batched_colors=cols, flat_shading=True, cast_shadow=False, receive_shadow=False,
            lod="off", **({} if scales is None else {"batched_scales": scales}))
        self.traffic.add("blocks", verts.nbytes + faces.nbytes + pos.nbytes + cols.nbytes
                         + wxyz.nbytes)

