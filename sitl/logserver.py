"""Log download over MAVLink as PX4 serves it (``mavlink_log_handler.cpp``): the fake vehicle's ULogs.

LOG_REQUEST_LIST lists the ``.ulg`` files of the log directory (oldest first; ids 0..n-1;
``last_log_num`` is the request's ``end``, or the number of logs for ``end`` 0xFFFF, as
PX4 fills it; ``time_utc`` the file's modification time); LOG_REQUEST_DATA sends LOG_DATA
(90 bytes each, the file's bytes) from ``ofs`` for ``count`` bytes or to the end;
LOG_REQUEST_END stops; LOG_ERASE deletes the listed logs (not the one being written).
As on PX4: a data request before a list, for an unknown id or from past the end is ignored
(no answer); with no logs the list gets no answer. LOG_DATA goes out at most
``per_pump`` messages each time :meth:`LogServer.pump` is called (the vehicle calls it every
clock tick; 256 by default, 23 kB, two of MAVSDK's 11 520-byte requests), as PX4 sends a burst per
MAVLink cycle (up to 256 kB), so a large file does not overflow a client's socket.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

__all__ = ["LogServer", "LOG_DATA_LEN"]

LOG_DATA_LEN = 90  # LOG_DATA.data


class LogServer:
    """Serves the ULogs under ``log_dir`` (None: no logs, every request unanswered).

    Parameters
    ----------
    mav : pymavlink MAVLink
    send : callable
        ``send(msg, link)``.
    log_dir : path-like or None
    busy : callable
        ``busy() -> Path | None``: the log being written now (not erased).
    per_pump : int
        LOG_DATA messages per :meth:`pump`.
    """

    def __init__(self, mav, send: Callable, log_dir, busy: Callable = lambda: None, per_pump: int = 256):
        self.mav, self._send, self._busy = mav, send, busy
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.per_pump = int(per_pump)
        self.entries: list[Path] | None = None
        self._job = None  # (id, file, offset, end, link)
        self.sent_bytes = 0

    def _list(self) -> list[Path]:
        if self.log_dir is None or not self.log_dir.is_dir():
            return []
        files = [p for p in self.log_dir.iterdir() if p.suffix == ".ulg" and p.is_file()]
        return sorted(files, key=lambda p: (p.stat().st_mtime_ns, p.name))

    def handle(self, msg, link) -> bool:
        """Act on a LOG_* request; False if ``msg`` is not one."""
        t = msg.get_type()
        if t == "LOG_REQUEST_LIST":
            if self.log_dir is None or not self.log_dir.is_dir():
                return True
            self.entries = self._list()
            n = len(self.entries)
            last = n if msg.end == 0xFFFF else int(msg.end)
            for i, p in enumerate(self.entries):
                if i < msg.start or i > last:
                    continue
                st = p.stat()
                self._send(self.mav.log_entry_encode(i, n, last, int(st.st_mtime), st.st_size), link)
            return True
        if t == "LOG_REQUEST_DATA":
            if self.entries is None or msg.id >= len(self.entries):
                return True
            path = self.entries[msg.id]
            try:
                size = path.stat().st_size
            except OSError:
                return True
            if msg.ofs >= size:
                return True
            end = min(size, int(msg.ofs) + int(msg.count))
            self._job = (int(msg.id), path, int(msg.ofs), end, link)
            return True
        if t == "LOG_REQUEST_END":
            self._job = None
            return True
        if t == "LOG_ERASE":
            self._job = None
            busy = self._busy()
            for p in self._list():
                if busy is None or p.resolve() != Path(busy).resolve():
                    p.unlink(missing_ok=True)
            self.entries = None
            return True
        return False

    def pump(self) -> None:
        """Send the next LOG_DATA messages of the request in progress."""
        if self._job is None:
            return
        lid, path, ofs, end, link = self._job
        try:
            with open(path, "rb") as f:
                f.seek(ofs)
                for _ in range(self.per_pump):
                    if ofs >= end:
                        break
                    chunk = f.read(min(LOG_DATA_LEN, end - ofs))
                    if not chunk:
                        end = ofs
                        break
                    self._send(self.mav.log_data_encode(lid, ofs, len(chunk),
                                                        list(chunk) + [0] * (LOG_DATA_LEN - len(chunk))), link)
                    ofs += len(chunk)
                    self.sent_bytes += len(chunk)
        except OSError:
            self._job = None
            return
        self._job = None if ofs >= end else (lid, path, ofs, end, link)
