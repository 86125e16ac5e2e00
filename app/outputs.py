"""Output files of the CLI (``figure -o``, ``plot -o``, ``sweep -o``): checked before any
work starts, written so that a failure never leaves a file that looks complete.

A bad path (a missing folder, a directory, a device) is bad input: ``ValueError`` naming the
option, exit code 2.  A folder that refuses the write (read-only, full, no permission) is an
I/O failure: ``OutputError``, exit code 1.  Both messages are one line that names the file.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path


class OutputError(OSError):
    """The file could not be written; the message names the option and the file."""


def describe(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def check_output(out: Path, option: str = "-o") -> None:
    """Refuse, before any work, an output that cannot be written: ValueError when the path
    itself is wrong, OutputError when its folder refuses a new file.  The folder is probed
    with a real temporary file, because permission bits say nothing to root and nothing about
    a read-only mount."""
    try:
        st = os.stat(out)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise ValueError(f"{option}: {out}: a part of the folder path is a file, not a "
                         "folder") from None
    except (OSError, ValueError) as e:
        raise ValueError(f"{option}: {out}: not a usable path "
                         f"({describe(e) if isinstance(e, OSError) else e})") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ValueError(f"{option}: {out} is {kind}; give a file name")
    parent = out.parent
    if not parent.exists():
        raise ValueError(f"{option}: folder {parent} does not exist")
    if not parent.is_dir():
        raise ValueError(f"{option}: {parent} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=f".{out.name}.", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"{option}: cannot write in {parent}: {describe(e)}") from None


def write_atomic(out: Path, write: Callable[[Path], None], option: str = "-o") -> None:
    """``write(tmp)`` into a temporary file beside ``out``, then rename it over ``out``: a
    failure (a full disk, say) leaves the old file or none, never half of a new one."""
    try:
        fd, name = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
        os.close(fd)
    except OSError as e:
        raise OutputError(f"{option}: cannot write {out}: {describe(e)}") from None
    tmp = Path(name)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; an output is for sharing
        os.replace(tmp, out)
    except OSError as e:
        raise OutputError(f"{option}: cannot write {out}: {describe(e)}") from None
    finally:
        tmp.unlink(missing_ok=True)
