"""Output files are written atomically: a temporary file in the same folder, then rename.

A crash or a full disk leaves either the old file or the new one, never a torn one.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text", "progress_line"]


def _umask() -> int:
    mask = os.umask(0)  # the only way to read it; set straight back
    os.umask(mask)
    return mask


#: Mode of a new output file, as open() would give it (mkstemp's own is 0600, private).
_NEW_FILE_MODE = 0o666 & ~_umask()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and ``os.replace``.

    Raises
    ------
    OSError
        If the folder is not writable or the disk is full; ``path`` is untouched.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            try:
                mode = os.stat(p).st_mode & 0o7777  # replacing a file keeps its permissions
            except OSError:
                mode = _NEW_FILE_MODE
            os.fchmod(f.fileno(), mode)
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.filename is None:  # e.g. ENOSPC / EFBIG from write(): name the file
            raise OSError(exc.errno, exc.strerror or str(exc), str(p)) from exc
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8)."""
    atomic_write_bytes(path, text.encode("utf-8"))


#: ANSI escape sequences (CSI ... final byte, or a two-byte escape), as PX4 colours its console messages.
_ANSI = re.compile(r"\x1b\[[0-?]*[ -/]*[@-~]|\x1b[@-Z\\-_]")


def clean_text(text: str | bytes) -> str:
    """A logged or STATUSTEXT string without NULs, ANSI colour codes and surrounding whitespace.

    PX4 colours some events for its console (``\x1b[32mReady for takeoff!\x1b[0m``)
    and ends others with a tab; neither belongs in a report or in JSON.
    """
    if not isinstance(text, str):
        text = bytes(text).decode(errors="replace")
    return _ANSI.sub("", text.replace("\x00", "")).strip()


def progress_line(stream, done: int, total: int, what: str, elapsed: float, eta: float, width: int = 30) -> None:
    """Redraw a one-line progress bar in place: ``[###...] done/total WHAT  elapsed  eta`` (s).

    ``eta`` NaN prints ``-``; a newline ends the line once ``done >= total``.
    """
    fill = int(width * done / total) if total else width
    eta_s = f"{eta:5.0f}s" if eta == eta else "    -"
    stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {done}/{total} {what} {elapsed:6.1f}s eta {eta_s}")
    if done >= total:
        stream.write("\n")
    stream.flush()
