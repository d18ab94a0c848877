"""MAVLink 2 frames packed and parsed byte for byte as pymavlink does, without its per-byte Python.

pymavlink's codec computes the frame checksum (CRC-16/MCRF4XX, "X.25") one byte at a time in
Python unless the optional ``fastcrc`` package is installed, and builds a header object and
several buffer copies per frame: 10-17 us a frame, a fifth of a lockstep frame of
``px4-smc fly`` (issue 17). Here the checksum is the C-coded ``binascii.crc_hqx`` (CRC-16/XMODEM,
the same polynomial unreflected) on bit-reversed bytes, bit-reversed back (a reflected CRC is the
mirror image of the unreflected one), and each message class's struct layout is read once.

:func:`pack` returns the bytes ``msg.pack(mav)`` returns and sets the same attributes on
``msg`` (``_header``, ``_payload``, ``_msgbuf``, ``_crc``); with signing it is ``msg.pack(mav)``.
:class:`Decoder` returns what ``MAVLink.decode`` returns for a well-formed unsigned or signed
MAVLink 2 frame of a known message with a good checksum; every other frame (MAVLink 1, unknown
id, wrong length or checksum) goes to pymavlink's own ``decode``, so errors, ``MAVLink_unknown``
and their messages are pymavlink's. ``tests/link/test_codec.py`` holds both to pymavlink on every
message of the dialect.
"""

from __future__ import annotations

import binascii
import functools
import keyword
import struct
import sys
from binascii import crc_hqx
from types import ModuleType
from typing import Any

__all__ = ["x25_crc", "pack", "Decoder"]

_REV = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))
_HEADER_V2 = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_STX_V2 = 0xFD
_IFLAG_SIGNED = 0x01
_SIGNATURE_LEN = 13


def x25_crc(data: bytes | bytearray, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of ``data`` from ``crc`` (pymavlink's ``x25crc(data).crc``).

    Parameters
    ----------
    data : bytes or bytearray
    crc : int
        Start value (0xFFFF for a new checksum; a previous result to continue one).

    Returns
    -------
    int
        The 16-bit checksum.
    """
    c = binascii.crc_hqx(bytes(data).translate(_REV), (_REV[crc & 0xFF] << 8) | _REV[crc >> 8])
    return (_REV[c & 0xFF] << 8) | _REV[c >> 8]


class _Layout:
    """One message class's wire layout, read from its pymavlink attributes once.

    ``values(msg)`` is the argument tuple of the class's own ``pack`` (wire order, arrays
    element by element, a char field's raw bytes); ``args(t)`` turns the unpacked payload
    tuple into the constructor's arguments as ``MAVLink.decode`` does (field order, arrays as
    lists, strings cut at their first trailing NUL). Both are generated once per class as
    straight-line expressions, the way pymavlink's generated code reads them, since a loop
    over the fields costs several microseconds a message.
    """

    __slots__ = ("values", "args", "st", "crc_extra", "extra_byte", "msg_id", "csize", "header_cls")

    def __init__(self, cls: type, header_cls: type) -> None:
        self.header_cls = header_cls
        self.st = cls.unpacker
        self.csize = cls.unpacker.size
        self.crc_extra = cls.crc_extra
        self.extra_byte = bytes((cls.crc_extra,))
        self.msg_id = cls.id
        types = dict(zip(cls.fieldnames, cls.fieldtypes))
        names = list(cls.ordered_fieldnames)
        if not all(n.isidentifier() and not keyword.iskeyword(n) for n in names):
            raise ValueError(f"{cls.msgname}: field names that are not identifiers")
        items = []
        for name, n in zip(names, cls.array_lengths):
            if types[name] == "char":
                items.append(f"m._{name}_raw")
            elif n:
                items.extend(f"m.{name}[{k}]" for k in range(n))
            else:
                items.append(f"m.{name}")
        self.values = eval(f"lambda m: ({', '.join(items)},)")  # noqa: S307 - dialect identifiers only
        lengths, orders = list(cls.lengths), list(cls.orders)
        fmt_bytes = {i for i, code in enumerate(_struct_items(cls.unpacker.format)) if code == "s"}
        exprs = []
        for order in orders:
            n = lengths[order]
            tip = sum(lengths[:order])
            if tip in fmt_bytes:
                exprs.append(f"t[{tip}].rstrip(b'\\x00')")
            elif n == 1:
                exprs.append(f"t[{tip}]")
            else:
                exprs.append(f"[{', '.join(f't[{tip + k}]' for k in range(n))}]")
        self.args = eval(f"lambda t: ({', '.join(exprs)},)")  # noqa: S307 - indices only


def _struct_items(fmt: str) -> list[str]:
    """The type code of each item a struct format unpacks to ('4f' -> 4 x 'f', '50s' -> one 's')."""
    out: list[str] = []
    count = ""
    for ch in fmt.lstrip("<>=!@"):
        if ch.isdigit():
            count += ch
            continue
        n = int(count) if count else 1
        out.extend([ch] if ch == "s" else [ch] * n)
        count = ""
    return out


@functools.cache
def _layout(cls: type) -> _Layout:
    """The layout of a message class (built on first use; the class's own module is its dialect)."""
    return _Layout(cls, sys.modules[cls.__module__].MAVLink_header)


def pack(msg: Any, mav: Any) -> bytes:
    """``msg.pack(mav)`` (a MAVLink 2 frame from codec ``mav``'s ids and sequence number), faster.

    Parameters
    ----------
    msg : pymavlink MAVLink_message
    mav : pymavlink MAVLink
        Its ``seq``, ``srcSystem``, ``srcComponent``; with ``signing.sign_outgoing`` the frame is
        pymavlink's own (signed).

    Returns
    -------
    bytes
        The frame, identical to ``msg.pack(mav)``.
    """
    if mav.signing.sign_outgoing:
        return msg.pack(mav)
    lay = _layout(type(msg))
    payload = lay.st.pack(*lay.values(msg))
    # MAVLink 2 drops the payload's trailing zero bytes (at least one byte stays)
    if payload[-1] == 0:
        payload = payload.rstrip(b"\x00") or payload[:1]
    plen = len(payload)
    msg_id = lay.msg_id
    seq, src, comp = mav.seq, mav.srcSystem, mav.srcComponent
    body = _HEADER_V2.pack(_STX_V2, plen, 0, 0, seq, src, comp, msg_id & 0xFFFF, msg_id >> 16) + payload
    c = crc_hqx((body[1:] + lay.extra_byte).translate(_REV), 0xFFFF)
    crc = (_REV[c & 0xFF] << 8) | _REV[c >> 8]
    frame = body + _CRC.pack(crc)
    # what pymavlink's _pack leaves on the message
    msg._payload = payload
    msg._header = lay.header_cls(msg_id, 0, 0, plen, seq, src, comp)
    msg._msgbuf = bytearray(frame)
    msg._crc = crc
    return frame


class Decoder:
    """``MAVLink.decode`` of a codec, with a fast path for well-formed MAVLink 2 frames.

    Parameters
    ----------
    codec : pymavlink MAVLink
        The codec whose ``decode`` takes every frame the fast path does not (and whose
        ``signing`` counters the fast path keeps, as its ``decode`` does). Its own signature
        check must be off (``signing.secret_key`` None): signatures are the caller's.
    dialect : module
        The codec's pymavlink dialect.
    """

    def __init__(self, codec: Any, dialect: ModuleType) -> None:
        self._codec = codec
        self._slow = codec.decode
        self._signing = codec.signing
        self._map = dialect.mavlink_map
        self._header_cls = dialect.MAVLink_header
        self._ignore_crc = bool(getattr(dialect, "MAVLINK_IGNORE_CRC", 0))

    def decode(self, frame: bytearray) -> Any:
        """The message in ``frame`` (one whole frame, as ``MAVLink.decode`` takes it).

        Raises
        ------
        pymavlink MAVError
            As ``MAVLink.decode``, for the frames it rejects.
        """
        n = len(frame)
        if n < 12 or frame[0] != _STX_V2 or self._ignore_crc or self._signing.secret_key is not None:
            return self._slow(frame)
        mlen, flags = frame[1], frame[2]
        sig_len = _SIGNATURE_LEN if flags & _IFLAG_SIGNED else 0
        cls = self._map.get(frame[7] | (frame[8] << 8) | (frame[9] << 16))
        if cls is None or mlen != n - 12 - sig_len:
            return self._slow(frame)
        lay = _layout(cls)
        end = n - sig_len - 2
        c = crc_hqx((frame[1:end] + lay.extra_byte).translate(_REV), 0xFFFF)
        crc = frame[end] | (frame[end + 1] << 8)
        if crc != ((_REV[c & 0xFF] << 8) | _REV[c >> 8]):
            return self._slow(frame)  # pymavlink's error for it
        if sig_len:
            self._signing.sig_count += 1
        csize = lay.csize
        mbuf = frame[10:end]
        if mlen < csize:
            mbuf += bytes(csize - mlen)
        elif mlen > csize:
            del mbuf[csize:]
        try:
            m = cls(*lay.args(lay.st.unpack(mbuf)))
        except Exception:  # noqa: BLE001 - pymavlink's MAVError for it
            return self._slow(frame)
        m._signed = False
        m._msgbuf = frame
        m._payload = frame[6:end]  # sic: pymavlink's slice (from the v1 header length)
        m._crc = crc
        m._header = self._header_cls(cls.id, flags, frame[3], mlen, frame[4], frame[5], frame[6])
        return m
