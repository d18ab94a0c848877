"""What the ULog mutation tests share."""

from __future__ import annotations

import struct


def boundaries(raw: bytes) -> tuple[set[int], int]:
    """Message start offsets of a clean log, and the end of its definitions section."""
    out, off, defs_end = {16}, 16, None
    while off < len(raw):
        size, typ = struct.unpack_from("<HB", raw, off)
        if defs_end is None and chr(typ) in "ALC":
            defs_end = off
        off += 3 + size
        out.add(off)
    return out, defs_end
