"""px4_smc.link.codec against pymavlink itself: the same bytes out, the same messages in, every message."""

from __future__ import annotations

import random
import struct

import pytest
from pymavlink.dialects.v20 import common as M

from px4_smc.link.codec import Decoder, pack, x25_crc

_INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535), "int16_t": (-32768, 32767),
               "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1), "uint64_t": (0, 2**64 - 1),
               "int64_t": (-(2**63), 2**63 - 1)}


def _value(rng: random.Random, ftype: str, n: int):
    def one():
        if ftype in ("float", "double"):
            # float32-exact values, some zero (MAVLink 2 strips trailing zero bytes of the payload)
            return 0.0 if rng.random() < 0.3 else struct.unpack("<f", struct.pack("<f", rng.uniform(-1e3, 1e3)))[0]
        lo, hi = _INT_RANGES[ftype]
        return 0 if rng.random() < 0.3 else rng.randint(lo, hi)

    if ftype == "char":
        k = rng.randint(0, n or 1)
        return bytes(rng.randint(1, 127) for _ in range(k))
    if n:
        return [one() for _ in range(n)]
    return one()


def _random_args(rng: random.Random, cls) -> list:
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    return [_value(rng, types[f], lengths[f]) for f in cls.fieldnames]


def _fields(msg) -> dict:
    return {f: getattr(msg, f) for f in msg.get_fieldnames()}


def _header(msg) -> tuple:
    h = msg._header
    return h.msgId, h.incompat_flags, h.compat_flags, h.mlen, h.seq, h.srcSystem, h.srcComponent


def test_crc_is_pymavlinks_x25():
    rng = random.Random(1)
    for n in (0, 1, 2, 7, 40, 280):
        data = bytes(rng.randint(0, 255) for _ in range(n))
        assert x25_crc(data) == M.x25crc(data).crc
        # continued from a previous value, as pymavlink's accumulate
        c = M.x25crc(data)
        c.accumulate(b"\x37")
        assert x25_crc(b"\x37", x25_crc(data)) == c.crc
    assert x25_crc(b"123456789") == 0x6F91  # the CRC-16/MCRF4XX check value


@pytest.mark.parametrize("seed", [0, 1])
def test_every_message_packs_and_decodes_as_pymavlink(seed):
    rng = random.Random(seed)
    mav_a = M.MAVLink(None, srcSystem=7, srcComponent=42)
    mav_b = M.MAVLink(None, srcSystem=7, srcComponent=42)
    ref_codec = M.MAVLink(None)
    fast = Decoder(M.MAVLink(None), M)
    classes = sorted(M.mavlink_map.values(), key=lambda c: c.id)
    assert len(classes) > 200
    for cls in classes:
        seq = rng.randint(0, 255)
        mav_a.seq = mav_b.seq = seq
        args = _random_args(rng, cls)
        m1, m2 = cls(*args), cls(*args)
        ref = m1.pack(mav_a)
        got = pack(m2, mav_b)
        assert got == ref, cls.msgname
        assert (m2._payload, m2._msgbuf, m2._crc, _header(m2)) == (m1._payload, m1._msgbuf, m1._crc, _header(m1))
        a, b = ref_codec.decode(bytearray(ref)), fast.decode(bytearray(ref))
        assert type(a) is type(b) and _fields(a) == _fields(b), cls.msgname
        assert (b._payload, b._msgbuf, b._crc, _header(b), b._signed) == (a._payload, a._msgbuf, a._crc, _header(a),
                                                                         a._signed)


def test_rejected_frames_are_pymavlinks():
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = bytearray(mav.local_position_ned_encode(1234, 1.0, 2.0, 3.0, 0.5, 0.0, 0.0).pack(mav))
    fast = Decoder(M.MAVLink(None), M)
    ref = M.MAVLink(None)
    bad_crc = bytearray(frame)
    bad_crc[-1] ^= 0xFF
    short = frame[:-3]
    unknown = bytearray(frame)
    unknown[7] = 0xF0  # message id 0xf0 + ... not in the dialect
    for bad in (bad_crc, short, unknown):
        try:
            want = ("ok", type(ref.decode(bytearray(bad))).__name__)
        except M.MAVError as exc:
            want = ("error", str(exc))
        try:
            have = ("ok", type(fast.decode(bytearray(bad))).__name__)
        except M.MAVError as exc:
            have = ("error", str(exc))
        assert have == want


def test_signed_frames_decode_and_count_as_pymavlink():
    tx = M.MAVLink(None, srcSystem=1, srcComponent=1)
    tx.signing.secret_key = bytes(range(32))
    tx.signing.link_id = 3
    tx.signing.sign_outgoing = True
    tx.signing.timestamp = 10**9
    msg = tx.attitude_quaternion_encode(10, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, [0.0] * 4)
    frame = pack(msg, tx)  # signing: pymavlink's own pack
    assert frame[2] & 1 and len(frame) == msg._header.mlen + 12 + 13
    ref_codec, fast_codec = M.MAVLink(None), M.MAVLink(None)
    a, b = ref_codec.decode(bytearray(frame)), Decoder(fast_codec, M).decode(bytearray(frame))
    assert _fields(a) == _fields(b) and _header(a) == _header(b) and a._payload == b._payload
    assert ref_codec.signing.sig_count == fast_codec.signing.sig_count == 1
