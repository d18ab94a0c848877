"""MAVLink 2 message signing: key loading, configuration, incoming verification.

Outgoing frames are signed by pymavlink's codec (``MAVLink.signing``).
Incoming signatures are checked here, not by pymavlink's ``check_signature``,
because that function records a frame's timestamp for replay protection
*before* it compares the signature: one forged frame with a large timestamp
would then make every genuine frame of that stream look replayed.  Here the
timestamp is only trusted after the signature has matched.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import os
import stat
import time
from dataclasses import dataclass, field

__all__ = ["SigningConfig", "load_signing_key", "signing_timestamp_now"]

logger = logging.getLogger(__name__)

#: Seconds from the Unix epoch to 2015-01-01, the epoch of signing timestamps.
_SIGNING_EPOCH = 1420070400
#: A new stream's first timestamp may lag ours by at most one minute (10 us units).
_NEW_STREAM_SLACK = 60 * 100_000


@dataclass(frozen=True, slots=True)
class SigningConfig:
    """MAVLink 2 signing settings of one link.

    Parameters
    ----------
    key : bytes
        The 32-byte secret key.  Load it with `load_signing_key`; it is kept
        out of ``repr``.
    link_id : int
        Link id (0..255) written into our outgoing signatures.
    allow_unsigned : bool
        Accept unsigned incoming frames.  Wrongly signed frames are rejected
        regardless.
    """

    key: bytes = field(repr=False)
    link_id: int = 0
    allow_unsigned: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.key, bytes) or len(self.key) != 32:
            raise ValueError("signing key must be exactly 32 bytes")
        if not 0 <= self.link_id <= 255:
            raise ValueError(f"signing link_id {self.link_id} is not 0..255")


def load_signing_key(path: str | os.PathLike[str]) -> bytes:
    """Read a signing key from a file.

    Parameters
    ----------
    path : str or path-like
        A file holding either exactly 32 raw bytes or 64 hexadecimal
        characters (surrounding whitespace allowed).  A warning is logged if
        the file is readable by group or others.

    Returns
    -------
    bytes
        The 32-byte key.

    Raises
    ------
    ValueError
        If the file holds neither form; the message names the file, never its content.
    """
    with open(path, "rb") as fh:
        mode = os.fstat(fh.fileno()).st_mode
        data = fh.read(1024)
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        logger.warning("signing key file %s is accessible by group/others; chmod 600 it", path)
    if len(data) == 32:
        return data
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise ValueError(f"signing key file {os.fspath(path)!r} must hold 32 raw bytes or 64 hex characters")


def signing_timestamp_now() -> int:
    """Current signing timestamp: 10 us units since 2015-01-01 UTC."""
    return int((time.time() - _SIGNING_EPOCH) * 100_000)


class SignatureVerifier:
    """Check signatures and replay protection of incoming signed frames.

    Parameters
    ----------
    key : bytes
        The 32-byte secret key.
    signing_state : object
        The transmit codec's ``MAVLink.signing``; its ``timestamp`` is raised to
        the newest authentic timestamp seen, as the MAVLink specification asks.
    """

    __slots__ = ("_key", "_state", "_streams")

    def __init__(self, key: bytes, signing_state: object) -> None:
        self._key = key
        self._state = signing_state
        self._streams: dict[tuple[int, int, int], int] = {}

    def check(self, frame: bytearray, sysid: int, compid: int) -> str | None:
        """Verify one signed MAVLink 2 frame.

        Parameters
        ----------
        frame : bytearray
            The complete frame including its 13-byte signature block.
        sysid, compid : int
            Source system and component from the frame header.

        Returns
        -------
        str or None
            None if authentic, ``'bad_signature'`` or ``'replayed'`` otherwise.
        """
        digest = hashlib.sha256(self._key)
        digest.update(memoryview(frame)[:-6])
        if not hmac.compare_digest(digest.digest()[:6], bytes(frame[-6:])):
            return "bad_signature"
        timestamp = int.from_bytes(frame[-12:-6], "little")
        stream = (frame[-13], sysid, compid)
        last = self._streams.get(stream)
        state = self._state
        if last is None:
            if timestamp + _NEW_STREAM_SLACK < state.timestamp:  # type: ignore[attr-defined]
                return "replayed"
        elif timestamp <= last:
            return "replayed"
        self._streams[stream] = timestamp
        if timestamp > state.timestamp:  # type: ignore[attr-defined]
            state.timestamp = timestamp  # type: ignore[attr-defined]
        return None
