"""Autosave: the current scenario is written to a local file after every edit.

Writes are debounced but bounded: the first edit after a save starts a 0.3 s timer and every
edit until it fires rides along, so no edit waits more than ``delay`` seconds for its write
and a killed server never loses an edit older than about a second.  Each write goes to a temp
file in the same folder, is fsynced and then renamed over the old one, so a reader (or the
next start-up) sees the old file or the new one, never half of one.

The payload is produced lazily, on the writer thread, by a callback (the controller takes
its lock only to copy the state), so a flood of edits costs one write, not one per edit.

``SessionSaving`` is the controller's part: what the autosave holds (the map as a plain
scenario, and beside it the session: the exact map state and the Undo and Redo stacks), and
reading it back at start-up.
"""

from __future__ import annotations

import base64
import dataclasses
import hashlib
import logging
import math
import os
import threading
import time
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import msgspec
import numpy as np

from sfc_core.curves import CURVES, check_iteration
from sfc_core.layout import Layout, lattice_layout
from sfc_core.map import MAX_MAP_BYTES, MAX_SCENARIO_BYTES, read_file
from sfc_core.scenario import Scenario, atomic_write, parse_scenario

from .files import DEFAULT_STATIC, scenario_dict, state_from, with_lists
from .inputs import UserError
from .mapstate import (
    AUTOSAVE_FORMAT,
    AUTOSAVE_HISTORY_BYTES,
    Entry,
    History,
    MapState,
    decode_state,
    encode_state,
)
from .regions import mosaic_dict
from .voxels import UNDO_DEPTH, is_3d

if TYPE_CHECKING:
    from .controller import Controller

log = logging.getLogger(__name__)

ENV_VAR = "SFC_VIEWER_AUTOSAVE"  # a path, or "" / "off" to disable autosave


def default_autosave_path() -> Path | None:
    """``$SFC_VIEWER_AUTOSAVE`` if set ("" or "off" disables), else ``~/.sfc-viewer/last.json``."""
    env = os.environ.get(ENV_VAR)
    if env is not None:
        return None if env.strip().lower() in ("", "off", "none", "0") else Path(env)
    return Path.home() / ".sfc-viewer" / "last.json"


class Autosaver:
    """Writes ``produce()`` to ``path`` at most ``delay`` seconds after ``schedule()``.

    ``produce`` returns the bytes to write, or a list of (path, bytes) to write in turn (or
    None to skip).  A failing write is logged and
    kept in ``last_error``; it never raises into the caller of ``schedule``.
    """

    def __init__(self, path: Path,
                 produce: Callable[[], bytes | list[tuple[Path, bytes]] | None],
                 delay: float = 0.3):
        self.path = Path(path)
        self.delay = float(delay)
        self._produce = produce
        self._cond = threading.Condition()
        self._due: float | None = None  # monotonic time of the pending write
        self._closed = False
        self._io_lock = threading.Lock()  # one write at a time (thread or flush())
        self.last_error: str | None = None
        self.on_change: Callable[[], None] | None = None  # last_error changed
        self._thread = threading.Thread(target=self._loop, name="sfc-autosave", daemon=True)
        self._thread.start()

    def schedule(self) -> None:
        with self._cond:
            if self._closed:
                return
            if self._due is None:  # later edits ride along: the first one bounds the wait
                self._due = time.monotonic() + self.delay
                self._cond.notify()

    def flush(self) -> None:
        """Write now if anything is pending (and wait for it)."""
        with self._cond:
            due, self._due = self._due, None
        if due is not None:
            self._write()

    def close(self) -> None:
        self.flush()
        with self._cond:
            self._closed = True
            self._cond.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._closed and self._due is None:
                    self._cond.wait()
                if self._closed:
                    return
                assert self._due is not None  # the wait above ends on a due time or a close
                wait = self._due - time.monotonic()
                if wait > 0:
                    self._cond.wait(wait)
                    continue  # re-check: flushed, closed or still early
                self._due = None
            self._write()

    def _write(self) -> None:
        changed = False
        with self._io_lock:
            try:
                data = self._produce()
                if data is None:
                    return
                # bytes for the file, or (path, bytes) pairs written in turn
                for path, payload in ([(self.path, data)] if isinstance(data, bytes) else data):
                    atomic_write(path, payload)
                changed, self.last_error = self.last_error is not None, None
            except Exception as e:  # a full disk must not take the viewer down
                reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
                msg = (f"autosave: cannot write {str(self.path)!r} ({reason}); your edits "
                       "are not being saved (download the scenario to keep them)")
                changed, self.last_error = msg != self.last_error, msg
                log.warning(self.last_error)
        if changed and self.on_change is not None:  # outside the write lock
            try:
                self.on_change()
            except Exception:
                log.exception("autosave: the change callback failed")


def keep_backup(path: Path) -> str:
    """Copy a damaged autosave aside before the next edit overwrites it; says where (or
    why not), for the warning."""
    path = Path(path)
    backup = path.with_name(path.name + time.strftime(".corrupt-%Y%m%d-%H%M%S"))
    try:
        data = read_file(path, "autosave", OSError)
        atomic_write(backup, data)
    except OSError as e:
        return f"it could not be kept as a backup ({e})"
    return f"kept it as {str(backup)!r}"


def voxel_stack(entries: list[tuple[np.ndarray, int, str]]) -> list[dict]:
    """A 3D map's Undo (or Redo) stack for the session file: each step's voxel mask packed
    8 to a byte in base64, its start and its label; the newest steps first within
    AUTOSAVE_HISTORY_BYTES."""
    budget = AUTOSAVE_HISTORY_BYTES
    out = []
    for mask, start, label in reversed(entries):
        raw = base64.b64encode(np.packbits(np.asarray(mask, bool)).tobytes()).decode()
        budget -= len(raw)
        if budget < 0:
            break
        out.append({"mask": raw, "start": int(start), "label": str(label)})
    return out[::-1]


def unpack_voxel_stack(items: Any, n: int) -> list[tuple[np.ndarray, int, str]]:
    """``voxel_stack`` read back for a map of ``n`` voxels; ValueError on a damaged entry."""
    if not isinstance(items, list):
        raise ValueError("a 3D Undo stack is not a list")
    out = []
    for e in items:
        bits = np.frombuffer(base64.b64decode(e["mask"], validate=True), np.uint8)
        if len(bits) != (n + 7) // 8:
            raise ValueError(f"a 3D Undo step holds {len(bits) * 8} voxels, not {n}")
        start = e["start"]
        if not isinstance(start, int) or not 0 <= start < n:
            raise ValueError(f"a 3D Undo step's start {start!r} is not a voxel")
        out.append((np.unpackbits(bits)[:n].astype(bool), start, str(e["label"])))
    return out[-UNDO_DEPTH:]


def session_path(path: Path) -> Path:
    """The file beside the autosave that holds its session (the Undo history), so the
    autosave itself stays a plain scenario that ``sfc-viewer run`` reads."""
    path = Path(path)
    return path.with_name(path.stem + ".session" + (path.suffix or ".json"))


def read_autosave(path: Path) -> bytes | None:
    """The autosave file's bytes, or None if there is none (or it cannot be read)."""
    if not Path(path).exists():
        return None
    try:  # a regular file only: a FIFO there must not stop the server from starting
        return read_file(Path(path), "autosave", OSError)
    except OSError as e:
        log.warning("%s", e)
        return None


def _layout_of(curve: str, k: int) -> Layout:
    if curve not in CURVES:
        raise ValueError(f"unknown curve {curve!r}")
    check_iteration(curve, k)
    return lattice_layout(curve, k)


class SessionSaving:
    """The controller's autosave: the file pair it writes, the restored session's time, and
    start-up from a scenario, the autosave or the default scenario."""

    def __init__(self, ctl: Controller, path: Path | None) -> None:
        self.ctl = ctl
        self.path = path
        self.saver: Autosaver | None = None  # started once the first map is in place
        self.restored_at: float | None = None  # the autosave's time, when it was restored
        self._saved_at: float | None = None
        self._encoded: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def start(self, scenario: Scenario | str | Path | None) -> None:
        """The first map: ``scenario`` (a Scenario or a file), else the autosave, else the
        default scenario; any damage in the autosave is a start-up warning, never a
        failure to start."""
        ctl, files = self.ctl, self.ctl.files
        sc: Scenario | None = None
        session: dict | None = None
        from_autosave = False
        origin = None
        if scenario is not None:
            if isinstance(scenario, Scenario):
                sc = scenario
            else:
                path = Path(scenario)
                content = read_file(path, "scenario", UserError,
                                    MAX_MAP_BYTES if path.suffix.lower() == ".map"
                                    else MAX_SCENARIO_BYTES)
                sc = files.parse_file(path.name, content, path.parent, "scenario", trusted=True)
        elif self.path is not None:
            where = self.path
            data = read_autosave(where)
            if data is not None:
                try:
                    sc, session = self._read(data)
                    from_autosave = True
                except Exception as e:  # any damage at all: warn and start afresh
                    kept = keep_backup(where)
                    msg = (f"autosave: ignored the corrupt file {str(where)!r} "
                           f"({e}); {kept}")
                    log.warning(msg)
                    ctl.startup_warnings.append(msg)
        if sc is None:
            sc = files.default_scenario()
            origin = DEFAULT_STATIC
        try:
            if is_3d(sc.curve):
                # The 2D map kept under the voxels comes first: its session, else the
                # default scenario (Files.install puts that in when there is no map yet).
                if session is not None:
                    files.install(files.default_scenario(), DEFAULT_STATIC)
                    self._restore_session(session)
                files.install(sc, origin)
                self._restore_voxels(session)
            else:
                files.install(sc, origin)
                if session is not None:
                    self._restore_session(session)
        except UserError as e:
            if not from_autosave or self.path is None:
                raise
            # A map this version will not draw (say, written before a limit came in): the
            # viewer must start all the same; the file stays as it is until the next edit.
            msg = (f"autosave: ignored {str(self.path)!r}, which the viewer cannot "
                   f"show ({e}); {keep_backup(self.path)}")
            log.warning(msg)
            ctl.startup_warnings.append(msg)
            ctl.maps.history = History()
            files.install(files.default_scenario(), DEFAULT_STATIC)
            from_autosave = False
        if from_autosave:
            self.restored_at = self._saved_at if self._saved_at is not None else time.time()
        ctl.maps.warnings = tuple(ctl.startup_warnings) + ctl.maps.warnings
        self.saver = Autosaver(self.path, self._bytes) if self.path else None
        if self.saver is not None:
            self.saver.on_change = self._saver_changed

    def schedule(self) -> None:
        if self.saver is not None:
            self.saver.schedule()

    def _encode(self, state: MapState) -> msgspec.Raw:
        raw = self._encoded.get(state)  # states never change: encode each once
        if raw is None:
            raw = msgspec.Raw(msgspec.json.encode(encode_state(state, mosaic_dict)))
            self._encoded[state] = raw
        return raw

    def _bytes(self) -> list[tuple[Path, bytes]]:
        """The autosave: the current map as a plain scenario, and beside it the session
        (``session_path``): the exact map state, with its drawn map and derived views, and
        the Undo and Redo stacks, the newest steps first within ``AUTOSAVE_HISTORY_BYTES``.
        The session names the scenario's digest, so a pair that did not get written
        together is never mixed up."""
        path = self.path
        assert path is not None  # the saver exists only with a path
        with self.ctl.lock:
            maps, voxels = self.ctl.maps, self.ctl.voxels
            current = maps.capture()
            # The map shown is the scenario; a 3D one keeps the 2D map in the session.
            if voxels.active:
                d = voxels.scenario_dict(lists=False)
                shown3d: dict | None = {"origin": voxels.origin, "edited": voxels.edited,
                                        "n": len(voxels.mask),
                                        "undo": voxel_stack(voxels.undo),
                                        "redo": voxel_stack(voxels.redo)}
            else:
                d = scenario_dict(current, lists=False, agents=self.ctl.agents,
                                  split=self.ctl.split)
                shown3d = None
            undo, redo = list(maps.history.undo), list(maps.history.redo)
        budget = AUTOSAVE_HISTORY_BYTES

        def stack(entries: list[Entry]) -> list[dict]:
            nonlocal budget
            out = []
            for e in reversed(entries):  # the newest first: they are the likeliest undone
                raw = self._encode(e.state)
                budget -= len(raw)
                if budget < 0:
                    break
                out.append({"label": e.label, "state": raw})
            return out[::-1]

        scenario = msgspec.json.encode(with_lists(d))
        session = msgspec.json.encode({
            AUTOSAVE_FORMAT: 1, "saved_at": time.time(),
            "scenario_sha256": hashlib.sha256(scenario).hexdigest(),
            "current": self._encode(current), "undo": stack(undo), "redo": stack(redo),
            **({"voxels": shown3d} if shown3d is not None else {})})
        return [(path, scenario), (session_path(path), session)]

    def _read(self, data: bytes) -> tuple[Scenario, dict | None]:
        """The autosave's scenario, and its session when the file beside it was written
        with it (None otherwise: an older version's autosave, or a torn pair)."""
        path = self.path
        assert path is not None  # read only when there is an autosave
        self._saved_at = None
        sc = parse_scenario(data, path.parent)
        try:
            self._saved_at = path.stat().st_mtime
        except OSError:
            pass
        raw = read_autosave(session_path(path))
        if raw is None:
            return sc, None
        where = str(session_path(path))
        try:
            obj = msgspec.json.decode(raw)
        except msgspec.DecodeError as e:
            self.ctl.startup_warnings.append(f"autosave: ignored the damaged Undo history "
                                             f"{where!r} ({e})")
            return sc, None
        if (not isinstance(obj, dict) or obj.get(AUTOSAVE_FORMAT) != 1
                or obj.get("scenario_sha256") != hashlib.sha256(data).hexdigest()):
            return sc, None  # not this autosave's: the map alone is restored
        at = obj.get("saved_at")
        if isinstance(at, (int, float)) and not isinstance(at, bool) and math.isfinite(at):
            self._saved_at = float(at)
        return sc, obj

    def _decode(self, d: Any) -> MapState:
        if not isinstance(d, dict):
            raise ValueError("a state is not an object")

        def mosaic_state(doc: dict, meta: dict) -> MapState:
            st = state_from(parse_scenario(msgspec.json.encode(doc)))
            return dataclasses.replace(st, edited=meta["edited"], origin=meta["origin"])

        return decode_state(d, _layout_of, self.ctl.maps.derive, mosaic_state)

    def _restore_session(self, session: dict) -> None:
        """The autosaved session over the scenario just installed from the same file: the
        exact state, and the Undo and Redo stacks.  A damaged session leaves the map as the
        scenario gave it, with a warning."""
        try:
            current = self._decode(session["current"])
            stacks = []
            for key in ("undo", "redo"):
                items = session.get(key, [])
                if not isinstance(items, list):
                    raise ValueError(f"{key} is not a list")
                stacks.append([Entry(self._decode(e["state"]), str(e["label"])) for e in items])
        except Exception as e:
            msg = (f"autosave: kept the map but not the Undo history of "
                   f"{str(self.path)!r} ({type(e).__name__}: {e})")
            log.warning(msg)
            self.ctl.startup_warnings.append(msg)
            return
        if current.drawn is None and not current.layout.is_mosaic:
            return
        maps = self.ctl.maps
        maps.apply_state(current)
        maps.history.undo = stacks[0][-maps.history.depth:]
        maps.history.redo = stacks[1][-maps.history.depth:]

    def _restore_voxels(self, session: dict | None) -> None:
        """The restored 3D map's provenance (the static scenario it came from, edited or
        not), which the plain scenario file does not hold."""
        meta = session.get("voxels") if isinstance(session, dict) else None
        if not isinstance(meta, dict):
            return
        voxels = self.ctl.voxels
        origin = meta.get("origin")
        voxels.origin = origin if isinstance(origin, str) else None
        voxels.edited = bool(meta.get("edited", True))
        try:  # the 3D map's Undo and Redo, when they belong to the voxels just loaded
            n = len(voxels.mask)
            if meta.get("n") == n:
                voxels.undo = unpack_voxel_stack(meta.get("undo", []), n)
                voxels.redo = unpack_voxel_stack(meta.get("redo", []), n)
        except (ValueError, TypeError, KeyError) as e:
            voxels.undo, voxels.redo = [], []
            msg = (f"autosave: kept the 3D map but not its Undo history of "
                   f"{str(self.path)!r} ({type(e).__name__}: {e})")
            log.warning(msg)
            self.ctl.startup_warnings.append(msg)

    def _saver_changed(self) -> None:
        """The autosave started failing, or works again: the panel says so."""
        with self.ctl.lock:
            self.ctl.changed()
        self.ctl.notify()

    def flush(self) -> None:
        """Write a pending autosave now (tests, shutdown)."""
        if self.saver is not None:
            self.saver.flush()

    def close(self) -> None:
        if self.saver is not None:
            self.saver.close()
