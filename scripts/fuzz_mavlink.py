#!/usr/bin/env python3
"""Fuzz the MAVLink receive path of `px4_smc.link` with random and mutated MAVLink 2 frames.

Frames are built by hand (header, payload, X.25 CRC with the message's
CRC_EXTRA from ``pymavlink.dialects.v20.common``) so that they can be wrong in
exactly the way wanted:

=============  ===============================================================
valid          a known message, in-range field values (possibly with the
               MAVLink 2 trailing-zero truncation): must be delivered
absurd         valid CRC, payload fields NaN / +-Inf / +-3e38 floats, 0 / max
               integers (huge timestamps, out-of-range enums), non-UTF-8 chars
wrong_len      declared payload length differs from the bytes sent
unknown_id     a message id the dialect does not know, CRC computed anyway
bad_crc        a valid frame with its checksum changed
truncated      a valid frame cut short
random         random bytes (half of them starting with a start marker)
bitflip        a valid frame with 1-4 bytes XORed
bad_flags      unknown incompat flags
signed         incompat flag 1 with a random 13-byte signature block
v1             a MAVLink 1 frame (valid or not)
multi          2-4 of the above in one datagram
=============  ===============================================================

Each datagram goes over loopback UDP into a ``udpin`` `MavlinkConnection`.
Afterwards the connection must still deliver valid frames, and every frame
must be accounted for in `LinkStats` (checked against an independent model of
the framing rules, `expected_framing`).

    python scripts/fuzz_mavlink.py --frames 1000000 --seed 1

Exit code 0 when every check holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import random
import re
import struct
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import common as mav  # noqa: E402
from pymavlink.generator.mavcrc import x25crc  # noqa: E402

__all__ = ["FrameFuzzer", "expected_framing", "fuzz_connection", "FuzzReport", "KINDS", "frame_v2"]

_TOKEN = re.compile(r"(\d*)([a-zA-Z?])")
_HDR2 = struct.Struct("<BBBBBBBHB")
_HDR1 = struct.Struct("<BBBBBB")

KINDS = {  # kind -> weight
    "valid": 20, "absurd": 20, "wrong_len": 8, "unknown_id": 8, "bad_crc": 8, "truncated": 8,
    "random": 8, "bitflip": 8, "bad_flags": 4, "signed": 4, "v1": 2, "multi": 2,
}

_SPECIAL_FLOATS = (math.nan, -math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e-45, -0.0, 0.0)
_INT_RANGES = {"b": (-128, 127), "B": (0, 255), "h": (-32768, 32767), "H": (0, 65535),
               "i": (-2**31, 2**31 - 1), "I": (0, 2**32 - 1), "q": (-2**63, 2**63 - 1), "Q": (0, 2**64 - 1)}


def _crc(data: bytes, extra: int) -> int:
    c = x25crc(data)
    c.accumulate(bytes((extra,)))
    return c.crc


def frame_v2(msgid: int, payload: bytes, crc_extra: int, *, seq: int = 0, sysid: int = 1, compid: int = 1,
             incompat: int = 0, compat: int = 0, declared_len: int | None = None, signature: bytes = b"") -> bytes:
    """A MAVLink 2 frame with a correct CRC over what is sent (``declared_len`` may lie)."""
    n = len(payload) if declared_len is None else declared_len
    hdr = _HDR2.pack(0xFD, n & 0xFF, incompat, compat, seq & 0xFF, sysid, compid, msgid & 0xFFFF, msgid >> 16)
    body = hdr + payload
    return body + struct.pack("<H", _crc(body[1:], crc_extra)) + signature


def frame_v1(msgid: int, payload: bytes, crc_extra: int, *, seq: int = 0, sysid: int = 1, compid: int = 1) -> bytes:
    hdr = _HDR1.pack(0xFE, len(payload), seq & 0xFF, sysid, compid, msgid & 0xFF)
    body = hdr + payload
    return body + struct.pack("<H", _crc(body[1:], crc_extra))


@dataclass(frozen=True)
class _MsgSpec:
    msgid: int
    crc_extra: int
    tokens: tuple[tuple[int, str], ...]  # (count, struct code) in wire order
    size: int


def _specs() -> list[_MsgSpec]:
    out = []
    for msgid, cls in sorted(mav.mavlink_map.items()):
        fmt = cls.unpacker.format
        fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
        tokens = tuple((int(n) if n else 1, c) for n, c in _TOKEN.findall(fmt.lstrip("<")))
        out.append(_MsgSpec(msgid, cls.crc_extra, tokens, cls.unpacker.size))
    return out


class FrameFuzzer:
    """A seeded source of (kind, datagram) pairs.

    Parameters
    ----------
    seed : int
    sysid, compid : int
        Source ids of the well-formed frames (``valid`` and ``absurd``).
    kinds : dict, optional
        kind -> weight; default `KINDS`.
    """

    def __init__(self, seed: int = 0, *, sysid: int = 1, compid: int = 1, kinds: dict[str, int] | None = None,
                 msgids: list[int] | None = None) -> None:
        self.rng = random.Random(seed)
        self.sysid, self.compid = sysid, compid
        specs = _specs()
        if msgids is not None:
            specs = [s for s in specs if s.msgid in set(msgids)]
        self.specs = specs
        self.known = frozenset(mav.mavlink_map)
        k = kinds or KINDS
        self._kinds = list(k)
        self._cum = []
        acc = 0
        for name in self._kinds:
            acc += k[name]
            self._cum.append(acc)
        self.seq = 0

    # ------------------------------------------------------------ payloads
    def _payload(self, spec: _MsgSpec, absurd: bool) -> bytes:
        rng = self.rng
        parts = []
        for count, code in spec.tokens:
            if code == "s":
                if absurd:
                    parts.append(bytes(rng.getrandbits(8) for _ in range(count)))
                else:
                    k = rng.randint(0, count)
                    parts.append(bytes(rng.randint(32, 126) for _ in range(k)) + bytes(count - k))
                continue
            for _ in range(count):
                if code in "fd":
                    if absurd and rng.random() < 0.6:
                        v = rng.choice(_SPECIAL_FLOATS)
                    else:
                        v = rng.gauss(0.0, 10.0)
                    parts.append(struct.pack("<" + code, v))
                elif code == "c":
                    parts.append(bytes((rng.getrandbits(8) if absurd else rng.randint(32, 126),)))
                else:
                    lo, hi = _INT_RANGES[code]
                    if absurd:
                        v = rng.choice((lo, hi, 0, rng.randint(lo, hi), hi // 2 + 1))
                    else:
                        v = rng.randint(max(lo, 0), min(hi, 1000))
                    parts.append(struct.pack("<" + code, v))
        return b"".join(parts)

    def _good(self, absurd: bool = False) -> bytes:
        rng = self.rng
        spec = rng.choice(self.specs)
        payload = self._payload(spec, absurd)
        if rng.random() < 0.3:
            payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 trailing-zero truncation
        self.seq += 1
        return frame_v2(spec.msgid, payload, spec.crc_extra, seq=self.seq, sysid=self.sysid, compid=self.compid)

    # ------------------------------------------------------------- kinds
    def make(self, kind: str) -> bytes:
        rng = self.rng
        if kind == "valid":
            return self._good()
        if kind == "absurd":
            return self._good(absurd=True)
        if kind == "wrong_len":
            spec = rng.choice(self.specs)
            payload = self._payload(spec, rng.random() < 0.5)
            lie = rng.choice((0, 255, len(payload) + rng.randint(1, 40), max(0, len(payload) - rng.randint(1, 20))))
            if lie == len(payload):
                lie = (lie + 1) & 0xFF
            return frame_v2(spec.msgid, payload, spec.crc_extra, declared_len=lie)
        if kind == "unknown_id":
            while True:
                msgid = rng.choice((rng.randint(0, 2**24 - 1), rng.randint(0, 400), rng.randint(10000, 20000)))
                if msgid not in self.known:
                    break
            payload = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 255)))
            return frame_v2(msgid, payload, rng.getrandbits(8))
        if kind == "bad_crc":
            f = bytearray(self._good(rng.random() < 0.5))
            i = len(f) - 1 - rng.randint(0, 1)
            f[i] ^= rng.randint(1, 255)
            return bytes(f)
        if kind == "truncated":
            f = self._good(rng.random() < 0.5)
            return f[: rng.randint(1, len(f) - 1)]
        if kind == "random":
            b = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300)))
            if rng.random() < 0.5:
                b = bytes((rng.choice((0xFD, 0xFE)),)) + b
            return b
        if kind == "bitflip":
            f = bytearray(self._good(rng.random() < 0.5))
            for _ in range(rng.randint(1, 4)):
                f[rng.randrange(len(f))] ^= rng.randint(1, 255)
            return bytes(f)
        if kind == "bad_flags":
            spec = rng.choice(self.specs)
            return frame_v2(spec.msgid, self._payload(spec, False), spec.crc_extra, incompat=rng.randint(2, 255))
        if kind == "signed":
            spec = rng.choice(self.specs)
            sig = bytes(rng.getrandbits(8) for _ in range(13))
            return frame_v2(spec.msgid, self._payload(spec, rng.random() < 0.5), spec.crc_extra, incompat=1,
                            signature=sig, sysid=self.sysid, compid=self.compid)
        if kind == "v1":
            spec = rng.choice([s for s in self.specs if s.msgid < 256])
            payload = self._payload(spec, rng.random() < 0.5)
            f = frame_v1(spec.msgid, payload, spec.crc_extra)
            if rng.random() < 0.3:
                f = f[:-1]
            return f
        if kind == "multi":
            inner = [k for k in self._kinds if k != "multi"]
            return b"".join(self.make(rng.choice(inner)) for _ in range(rng.randint(2, 4)))
        raise ValueError(f"unknown kind {kind!r}")

    def next(self) -> tuple[str, bytes]:
        r = self.rng.random() * self._cum[-1]
        for name, c in zip(self._kinds, self._cum):
            if r < c:
                return name, self.make(name)
        return self._kinds[-1], self.make(self._kinds[-1])  # pragma: no cover


def expected_framing(datagram: bytes) -> tuple[int, int, int]:
    """How the MAVLink framing rules split one datagram (independent of the link's code).

    A frame starts at 0xFD (length = payload + 12, + 13 more when incompat
    flag bit 0 is set) or 0xFE (payload + 8); bytes before a start marker are
    garbage; a frame that does not fit in what is left is a truncated tail.

    Returns
    -------
    (frames, garbage_bytes, truncated)
    """
    n = len(datagram)
    i = frames = garbage = 0
    while i < n:
        b = datagram[i]
        if b not in (0xFD, 0xFE):
            garbage += 1
            i += 1
            continue
        if b == 0xFD:
            if n - i < 3:
                return frames, garbage, 1
            flen = datagram[i + 1] + 12 + (13 if datagram[i + 2] & 1 else 0)
        else:
            if n - i < 2:
                return frames, garbage, 1
            flen = datagram[i + 1] + 8
        if n - i < flen:
            return frames, garbage, 1
        frames += 1
        i += flen
    return frames, garbage, 0


FRAME_COUNTERS = ("rx_ok", "rx_bad_frame", "rx_bad_crc", "rx_unknown", "rx_unsigned_rejected", "rx_bad_signature",
                  "rx_replayed", "rx_rejected_source")


@dataclass
class FuzzReport:
    datagrams: int = 0
    bytes_sent: int = 0
    kinds: Counter = field(default_factory=Counter)
    expected_frames: int = 0
    expected_garbage: int = 0
    expected_truncated: int = 0
    valid_sent: int = 0
    delivered: int = 0
    delivered_nonfinite: int = 0
    stats: dict = field(default_factory=dict)
    after_ok: int = 0
    after_sent: int = 0
    seconds: float = 0.0
    errors: list = field(default_factory=list)

    @property
    def frames_per_s(self) -> float:
        return self.datagrams / self.seconds if self.seconds else 0.0

    def check(self) -> list[str]:
        """Every invariant that must hold; returns the broken ones."""
        s, bad = self.stats, list(self.errors)
        if s.get("rx_bytes") != self.bytes_sent:
            bad.append(f"rx_bytes {s.get('rx_bytes')} != bytes sent {self.bytes_sent} (datagrams lost?)")
        framed = sum(s.get(k, 0) for k in FRAME_COUNTERS)
        if framed != self.expected_frames:
            bad.append(f"frame counters sum to {framed}, the framing rules give {self.expected_frames}")
        if s.get("rx_truncated") != self.expected_truncated:
            bad.append(f"rx_truncated {s.get('rx_truncated')} != {self.expected_truncated}")
        if s.get("rx_garbage_bytes") != self.expected_garbage:
            bad.append(f"rx_garbage_bytes {s.get('rx_garbage_bytes')} != {self.expected_garbage}")
        if s.get("rx_ok", 0) < self.valid_sent:
            bad.append(f"rx_ok {s.get('rx_ok')} < valid frames sent {self.valid_sent}")
        if self.delivered != s.get("rx_ok"):
            bad.append(f"listener saw {self.delivered} messages, rx_ok is {s.get('rx_ok')}")
        if s.get("rx_callback_errors"):
            bad.append(f"rx_callback_errors {s.get('rx_callback_errors')}")
        if self.after_ok != self.after_sent:
            bad.append(f"after the fuzz only {self.after_ok}/{self.after_sent} valid frames were delivered")
        return bad

    def as_dict(self) -> dict:
        return {"datagrams": self.datagrams, "bytes_sent": self.bytes_sent, "kinds": dict(self.kinds),
                "expected_frames": self.expected_frames, "expected_garbage": self.expected_garbage,
                "expected_truncated": self.expected_truncated, "valid_sent": self.valid_sent,
                "delivered": self.delivered, "delivered_nonfinite": self.delivered_nonfinite,
                "stats": self.stats, "after": f"{self.after_ok}/{self.after_sent}",
                "seconds": round(self.seconds, 3), "frames_per_s": round(self.frames_per_s, 1)}


class _Sender(asyncio.DatagramProtocol):
    def error_received(self, exc: Exception) -> None:
        pass


async def fuzz_connection(frames: int, seed: int = 0, *, batch: int = 64, progress: float = 0.0,
                          conn_kw: dict | None = None) -> FuzzReport:
    """Send ``frames`` fuzzed datagrams into a fresh udpin MavlinkConnection on loopback and check it."""
    from px4_smc.link import message_is_finite, open_connection

    report = FuzzReport()
    fuzzer = FrameFuzzer(seed)
    kw = {"source_system": 1, "source_component": 1, **(conn_kw or {})}
    conn = await open_connection("udpin://127.0.0.1:0", **kw)
    loop = asyncio.get_running_loop()
    sender, _ = await loop.create_datagram_endpoint(_Sender, local_addr=("127.0.0.1", 0))
    dest = conn.local_address[:2]
    stats = conn.stats

    def on_msg(msg) -> None:
        report.delivered += 1
        if not message_is_finite(msg):
            report.delivered_nonfinite += 1

    conn.add_listener(on_msg)
    t0 = time.perf_counter()
    t_print = t0 + progress if progress else math.inf
    try:
        sent = 0
        while sent < frames:
            n = min(batch, frames - sent)
            for _ in range(n):
                kind, data = fuzzer.next()
                report.kinds[kind] += 1
                f, g, tr = expected_framing(data)
                report.expected_frames += f
                report.expected_garbage += g
                report.expected_truncated += tr
                if kind == "valid":
                    report.valid_sent += 1
                report.bytes_sent += len(data)
                sender.sendto(data, dest)
            sent += n
            report.datagrams = sent
            # asyncio reads one datagram per loop turn: drain before the next batch
            deadline = time.perf_counter() + 5.0
            while stats.rx_bytes < report.bytes_sent:
                await asyncio.sleep(0)
                if time.perf_counter() > deadline:
                    report.errors.append(f"receive stalled at {stats.rx_bytes}/{report.bytes_sent} bytes")
                    break
            if report.errors or conn.closed:
                if conn.closed:
                    report.errors.append("the connection closed itself during the fuzz")
                break
            if time.perf_counter() > t_print:
                el = time.perf_counter() - t0
                print(f"  {sent} frames, {sent / el:.0f}/s, rx_ok {stats.rx_ok}", file=sys.stderr, flush=True)
                t_print += progress
        report.seconds = time.perf_counter() - t0
        # the link must still work: send valid heartbeats, expect every one
        good = FrameFuzzer(seed + 1, kinds={"valid": 1}, msgids=[0])
        ok_before = report.delivered
        report.after_sent = 100
        for _ in range(report.after_sent):
            _, data = good.next()
            report.bytes_sent += len(data)
            report.expected_frames += 1
            sender.sendto(data, dest)
            await asyncio.sleep(0)
        deadline = time.perf_counter() + 2.0
        while stats.rx_bytes < report.bytes_sent and time.perf_counter() < deadline:
            await asyncio.sleep(0.001)
        report.after_ok = report.delivered - ok_before
        report.stats = stats.as_dict()
    finally:
        sender.close()
        await conn.aclose()
    return report


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=1_000_000, help="datagrams to send (default 1e6)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    args = p.parse_args(argv)
    report = asyncio.run(fuzz_connection(args.frames, args.seed, batch=args.batch, progress=10.0))
    bad = report.check()
    d = report.as_dict()
    if args.json:
        print(json.dumps({**d, "failures": bad}, indent=2))
    else:
        print(f"datagrams     {d['datagrams']}  ({d['bytes_sent']} bytes) in {d['seconds']} s: "
              f"{d['frames_per_s']:.0f} frames/s")
        print("kinds         " + ", ".join(f"{k} {v}" for k, v in sorted(d["kinds"].items())))
        print(f"frames        {d['expected_frames']} by the framing rules, {d['valid_sent']} valid sent, "
              f"{d['expected_truncated']} truncated tails, {d['expected_garbage']} garbage bytes")
        print("link stats    " + ", ".join(f"{k} {v}" for k, v in d["stats"].items() if v))
        print(f"delivered     {d['delivered']} ({d['delivered_nonfinite']} with a non-finite float: "
              f"message_is_finite() is False for them)")
        print(f"after fuzz    {d['after']} valid frames delivered")
        print("result        " + ("OK" if not bad else "FAIL: " + "; ".join(bad)))
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
