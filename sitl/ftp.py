"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as PX4 serves it (``mavlink_ftp.cpp``), read-only, on the logs.

The payload is PX4's: a 12-byte header (seq u16, session, opcode, size, req_opcode,
burst_complete, padding, offset u32) and up to 239 data bytes; replies carry seq + 1, ACK
(128) or NAK (129) with the error code in data[0]. The file system is virtual: ``/`` holds
``log/`` (the fake vehicle's log directory, if it has one), whose ``.ulg`` files can be
listed, opened, read and burst-read byte for byte. PX4's rules kept: one session (a second
open: kErrNoSessionsAvailable); reading or listing past the end: kErrEOF; a path that does
not exist, e.g. ``@PARAM/param.pck`` (this PX4 has no parameter-file service; a client such as
MAVProxy then falls back to PARAM_REQUEST_LIST): kErrFileNotFound; an unknown opcode:
kErrUnknownCommand; a request resent with the same seq gets the last (small) reply again; a
burst sends the file in 239-byte packets, ``burst_complete`` after about 35 kB, then a NAK
kErrEOF at the end; a session idle for 10 s is closed. Not as PX4: writing, creating,
removing, renaming and CRC32 are refused (kErrFailFileProtected / kErrUnknownCommand), where
PX4 SITL writes into its root file system.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Callable

__all__ = ["FtpServer", "OP", "ERR", "HEADER", "MAX_DATA", "pack_payload", "unpack_payload"]

OP = {"None": 0, "TerminateSession": 1, "ResetSessions": 2, "ListDirectory": 3, "OpenFileRO": 4, "ReadFile": 5,
      "CreateFile": 6, "WriteFile": 7, "RemoveFile": 8, "CreateDirectory": 9, "RemoveDirectory": 10,
      "OpenFileWO": 11, "TruncateFile": 12, "Rename": 13, "CalcFileCRC32": 14, "BurstReadFile": 15,
      "Ack": 128, "Nak": 129}
ERR = {"None": 0, "Fail": 1, "FailErrno": 2, "InvalidDataSize": 3, "InvalidSession": 4, "NoSessionsAvailable": 5,
       "EOF": 6, "UnknownCommand": 7, "FailFileExists": 8, "FailFileProtected": 9, "FileNotFound": 10}
HEADER = struct.Struct("<HBBBBBxI")
PAYLOAD_LEN = 251
MAX_DATA = PAYLOAD_LEN - HEADER.size  # 239
BURST_CHUNK = 35000  # bytes per burst before burst_complete, as PX4
_WRITES = {OP[k] for k in ("CreateFile", "WriteFile", "RemoveFile", "CreateDirectory", "RemoveDirectory",
                           "OpenFileWO", "TruncateFile", "Rename")}


def pack_payload(seq: int, session: int, opcode: int, data: bytes = b"", req_opcode: int = 0,
                 burst_complete: int = 0, offset: int = 0, size: int | None = None) -> list[int]:
    """A FILE_TRANSFER_PROTOCOL payload (list of 251 ints)."""
    n = len(data) if size is None else size
    raw = HEADER.pack(seq & 0xFFFF, session, opcode, n, req_opcode, burst_complete, offset) + bytes(data)
    return list(raw[:PAYLOAD_LEN]) + [0] * (PAYLOAD_LEN - len(raw))


def unpack_payload(payload) -> tuple[int, int, int, int, int, int, int, bytes]:
    """(seq, session, opcode, size, req_opcode, burst_complete, offset, data) of a payload."""
    raw = bytes(payload)
    seq, session, opcode, size, req, burst, offset = HEADER.unpack_from(raw)
    return seq, session, opcode, size, req, burst, offset, raw[HEADER.size:HEADER.size + min(size, MAX_DATA)]


class FtpServer:
    """PX4's FTP server on a virtual read-only tree (``/log`` -> ``log_dir``).

    Parameters
    ----------
    mav : pymavlink MAVLink
    send : callable
        ``send(msg, link)``.
    log_dir : path-like or None
    per_pump : int
        Burst packets per :meth:`pump`.
    """

    def __init__(self, mav, send: Callable, log_dir, per_pump: int = 32):
        self.mav, self._send = mav, send
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self.per_pump = int(per_pump)
        self._file: Path | None = None
        self._size = 0
        self._last_reply = None  # (seq, message) of the last small reply
        self._burst = None  # dict: offset, seq, sent, target, link
        self._last_use_us = 0
        self.t_us = 0

    # ------------------------------------------------------------- tree
    def _resolve(self, path: str):
        """``("dir", entries)`` / ``("file", Path)`` / None for a virtual path."""
        parts = [p for p in path.strip().split("/") if p not in ("", ".")]
        if ".." in parts:
            return None
        if not parts:
            return ("dir", [("D", "log", 0)] if self.log_dir is not None and self.log_dir.is_dir() else [])
        if parts[0] != "log" or self.log_dir is None or not self.log_dir.is_dir():
            return None
        if len(parts) == 1:
            files = sorted(p for p in self.log_dir.iterdir() if p.is_file())
            return ("dir", [("F", p.name, p.stat().st_size) for p in files])
        if len(parts) == 2:
            p = self.log_dir / parts[1]
            if p.is_file():
                return ("file", p)
        return None

    # --------------------------------------------------------- messages
    def handle(self, msg, link, t_us: int) -> None:
        """Answer one FILE_TRANSFER_PROTOCOL request."""
        self.t_us = self._last_use_us = t_us
        if msg.target_component not in (0, 1):
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        seq, session, opcode, size, _req, _b, offset, data = unpack_payload(msg.payload)
        if self._last_reply is not None and seq + 1 == self._last_reply[0]:
            self._send(self._last_reply[1], link)  # our answer was lost: the same answer again
            return
        if size > MAX_DATA:
            err, out, out_session = ERR["InvalidDataSize"], b"", session
        else:
            err, out, out_session = self._work(opcode, session, size, offset, data, seq, src, link)
        if err is None:
            return  # burst: the packets go out from pump()
        if err == ERR["None"]:
            reply = pack_payload(seq + 1, out_session, OP["Ack"], out, req_opcode=opcode, offset=offset)
            n = len(out)
        else:
            reply = pack_payload(seq + 1, out_session, OP["Nak"], bytes([err]), req_opcode=opcode, offset=offset)
            n = 1
        m = self.mav.file_transfer_protocol_encode(0, src[0], src[1], reply)
        self._last_reply = (seq + 1, m) if n <= 4 and err != ERR["NoSessionsAvailable"] else None
        self._send(m, link)

    def _work(self, opcode, session, size, offset, data, seq, src, link):
        text = data.split(b"\0", 1)[0].decode("utf-8", "replace")
        if opcode == OP["None"]:
            return ERR["None"], b"", session
        if opcode == OP["TerminateSession"]:
            if session != 0 or self._file is None:
                return ERR["InvalidSession"], b"", session
            self._file, self._burst = None, None
            return ERR["None"], b"", session
        if opcode == OP["ResetSessions"]:
            self._file, self._burst = None, None
            return ERR["None"], b"", session
        if opcode == OP["ListDirectory"]:
            node = self._resolve(text)
            if node is None or node[0] != "dir":
                return ERR["FileNotFound"], b"", session
            out = b""
            entries = node[1][offset:]
            if not entries:
                return ERR["EOF"], b"", session
            for kind, name, fsize in entries:
                e = (f"{kind}{name}\t{fsize}" if kind == "F" else f"{kind}{name}").encode() + b"\0"
                if len(out) + len(e) > MAX_DATA:
                    break
                out += e
            return ERR["None"], out, session
        if opcode == OP["OpenFileRO"]:
            if self._file is not None:
                return ERR["NoSessionsAvailable"], b"", session
            node = self._resolve(text)
            if node is None or node[0] != "file":
                return ERR["FileNotFound"], b"", session
            self._file, self._size = node[1], node[1].stat().st_size
            return ERR["None"], struct.pack("<I", self._size), 0
        if opcode == OP["ReadFile"]:
            if session != 0 or self._file is None:
                return ERR["InvalidSession"], b"", session
            if offset >= self._size:
                return ERR["EOF"], b"", session
            with open(self._file, "rb") as f:
                f.seek(offset)
                return ERR["None"], f.read(min(size if size else MAX_DATA, MAX_DATA)), session
        if opcode == OP["BurstReadFile"]:
            if session != 0 and self._file is None:
                return ERR["InvalidSession"], b"", session
            if self._file is None:
                return ERR["InvalidSession"], b"", session
            self._burst = {"offset": offset, "seq": seq + 1, "sent": 0, "target": src, "link": link}
            return None, b"", session
        if opcode in _WRITES:
            return ERR["FailFileProtected"], b"", session
        return ERR["UnknownCommand"], b"", session

    def pump(self, t_us: int | None = None) -> None:
        """Send the next burst packets; close a session idle for 10 s."""
        if t_us is not None:
            self.t_us = t_us
            if self._file is not None and self._burst is None and t_us - self._last_use_us > 10_000_000:
                self._file = None
        b = self._burst
        if b is None or self._file is None:
            return
        with open(self._file, "rb") as f:
            for _ in range(self.per_pump):
                if b["offset"] >= self._size:
                    payload = pack_payload(b["seq"], 0, OP["Nak"], bytes([ERR["EOF"]]),
                                           req_opcode=OP["BurstReadFile"], offset=b["offset"])
                    self._burst = None
                else:
                    f.seek(b["offset"])
                    chunk = f.read(MAX_DATA)
                    off = b["offset"]
                    b["offset"] += len(chunk)
                    b["sent"] += len(chunk)
                    complete = 1 if b["sent"] > BURST_CHUNK else 0
                    payload = pack_payload(b["seq"], 0, OP["Ack"], chunk, req_opcode=OP["BurstReadFile"],
                                           burst_complete=complete, offset=off)
                    if complete:
                        self._burst = None
                b["seq"] += 1
                self._send(self.mav.file_transfer_protocol_encode(0, b["target"][0], b["target"][1], payload),
                           b["link"])
                self._last_use_us = self.t_us
                if self._burst is None:
                    return
