"""Reading a user's file safely: one size cap, regular files only, one clear message.

Scenarios, MovingAI maps, uploads and the autosave all come through ``read_file``.
"""

from __future__ import annotations

import os
from pathlib import Path

MAX_SCENARIO_BYTES = 64 << 20  # a scenario file (and an upload) is refused past this


def read_file(path: Path, field: str, error: type[Exception] = ValueError,
              max_bytes: int = MAX_SCENARIO_BYTES) -> bytes:
    """A regular file's bytes, at most ``max_bytes`` of them, or ``error`` with one line
    naming ``field`` and the file.  A FIFO, a device or a directory is refused before a
    byte is read (opened non-blocking, so a FIFO with no writer cannot hang the caller)."""
    import stat

    shown = repr(str(path))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{field}: {shown} does not exist") from None
    except (ValueError, TypeError):  # an embedded NUL, or no path at all
        raise error(f"{field}: {shown} is not a usable file name") from None
    except OSError as e:
        raise error(f"{field}: cannot read {shown}: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                    "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                    "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise error(f"{field}: {shown} is {kind}, not a regular file")
        if st.st_size > max_bytes:
            raise error(f"{field}: {shown} is {st.st_size:,} bytes, over the "
                        f"{max_bytes >> 20} MB limit")
        # One read of the whole file (no list of chunks joined into a second copy), then
        # small ones: the size may grow while we read; never take more than the cap.
        first = os.read(fd, min(st.st_size, max_bytes) + 1)
        chunks, total = [first], len(first)
        if total > max_bytes:
            raise error(f"{field}: {shown} is over the {max_bytes >> 20} MB limit")
        while first:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > max_bytes:
                raise error(f"{field}: {shown} is over the {max_bytes >> 20} MB limit")
        return chunks[0] if len(chunks) == 1 else b"".join(chunks)
    except OSError as e:
        raise error(f"{field}: cannot read {shown}: {e.strerror}") from None
    finally:
        os.close(fd)


def read_text(path: Path, field: str, max_bytes: int) -> str:
    """``read_file``'s bytes as UTF-8 text (a byte-order mark dropped), or a ValueError
    naming ``field``, the file and the first bad byte."""
    raw = read_file(path, field, max_bytes=max_bytes)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{field}: {path.name} is not UTF-8 text (byte {e.start})") from None
