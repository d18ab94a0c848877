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

Beyond the link (``--target``):

``vehicle``   well-formed frames (valid and absurd, biased to what the fake vehicle
              acts on: commands with known ids, setpoints, PARAM_SET of its own
              parameters, NAMED_VALUE_FLOAT disturbances; target 0 or 1) decoded and
              handed to ``sitl.core.VehicleCore.handle`` of an armed vehicle flying in
              OFFBOARD, with physics steps in between: no exception, no handler slower
              than 1 s, the plant state, motors, tau and disturbances always finite,
              the plant never reset for a non-finite step, every reply encodable;
``node``      the same into the offboard node's receive handlers (HEARTBEAT,
              ATTITUDE(_QUATERNION), LOCAL_POSITION_NED, ODOMETRY, SYSTEM_TIME ...)
              while it flies: every SET_ATTITUDE_TARGET it sends is a finite unit
              quaternion within the tilt limit with thrust in [0, 1];
``udp``       every kind of datagram over UDP into a running FakeVehicle (it must
              answer afterwards) and into a node flying a lockstep fake vehicle (the
              flight must go on and send only finite setpoints).

    python scripts/fuzz_mavlink.py --target vehicle --frames 1000000
    python scripts/fuzz_mavlink.py --target all --frames 1000000

Exit code 0 when every check holds, 1 otherwise.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math

from px4_smc.commands.common import OneLineParser, number  # noqa: E402
import random
import re
import struct
import sys
import time
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import common as mav  # noqa: E402
from pymavlink.generator.mavcrc import x25crc  # noqa: E402

__all__ = ["FrameFuzzer", "expected_framing", "fuzz_connection", "FuzzReport", "KINDS", "frame_v2",
           "fuzz_vehicle_core", "fuzz_node_handlers", "fuzz_vehicle_udp", "fuzz_node_udp", "TargetReport"]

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


# ======================================================================= beyond the link
@dataclass
class TargetReport:
    """What a fuzz of the vehicle or the node found."""

    target: str
    frames: int = 0
    decoded: int = 0
    undecodable: int = 0
    by_type: Counter = field(default_factory=Counter)
    handler_errors: list = field(default_factory=list)
    nonfinite: list = field(default_factory=list)
    unsafe_sent: list = field(default_factory=list)
    encode_errors: list = field(default_factory=list)
    plant_resets: int = 0
    slowest_s: float = 0.0
    sent_checked: int = 0
    extra: dict = field(default_factory=dict)
    seconds: float = 0.0
    context: list = field(default_factory=list)  # the messages before the first failure (newest last)

    def check(self) -> list[str]:
        bad = []
        for name in ("handler_errors", "nonfinite", "unsafe_sent", "encode_errors"):
            v = getattr(self, name)
            if v:
                bad.append(f"{name}: {len(v)}, first {v[0]}")
        if self.plant_resets:
            bad.append(f"the plant was reset {self.plant_resets} times for a non-finite step")
        if self.slowest_s > 1.0:
            bad.append(f"a handler took {self.slowest_s:.2f} s (hang?)")
        if self.extra.get("alive") is False:
            bad.append(f"{self.target} did not answer after the fuzz")
        return bad

    def as_dict(self) -> dict:
        return {"target": self.target, "frames": self.frames, "decoded": self.decoded,
                "undecodable": self.undecodable, "types": len(self.by_type),
                "top_types": dict(self.by_type.most_common(8)), "handler_errors": len(self.handler_errors),
                "nonfinite": len(self.nonfinite), "unsafe_sent": len(self.unsafe_sent),
                "encode_errors": len(self.encode_errors), "plant_resets": self.plant_resets,
                "sent_checked": self.sent_checked, "slowest_handler_ms": round(self.slowest_s * 1e3, 2),
                "seconds": round(self.seconds, 2),
                "frames_per_s": round(self.frames / self.seconds, 1) if self.seconds else 0.0, **self.extra}


_VEHICLE_MSGS = ("COMMAND_LONG", "COMMAND_INT", "SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED", "TIMESYNC",
                 "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "NAMED_VALUE_FLOAT", "HEARTBEAT")
_NODE_MSGS = ("HEARTBEAT", "ATTITUDE_QUATERNION", "ATTITUDE", "EXTENDED_SYS_STATE", "STATUSTEXT", "SYSTEM_TIME",
              "LOCAL_POSITION_NED", "ODOMETRY", "COMMAND_ACK", "PARAM_VALUE")
_VEHICLE_CMDS = (mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_NAV_TAKEOFF,
                 mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                 mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE,
                 mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES)


def _ids(names) -> list[int]:
    by_name = {cls.msgname: i for i, cls in mav.mavlink_map.items()}
    return [by_name[n] for n in names if n in by_name]


class MessageFuzzer:
    """Decoded well-formed messages (valid or absurd fields), biased to ``names`` (p = ``focus``).

    ``tweak(msg, rng)`` may steer fields after decoding (targets, command ids, parameter names).
    """

    def __init__(self, seed: int, names, *, focus: float = 0.8, absurd: float = 0.5, sysid: int = 1,
                 compid: int = 1, tweak=None) -> None:
        self.rng = random.Random(seed)
        self.focused = FrameFuzzer(seed + 1, sysid=sysid, compid=compid, msgids=_ids(names))
        self.general = FrameFuzzer(seed + 2, sysid=sysid, compid=compid)
        self.focus, self.absurd, self.tweak = focus, absurd, tweak
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True

    def frame(self) -> bytes:
        fz = self.focused if self.rng.random() < self.focus else self.general
        return fz.make("absurd" if self.rng.random() < self.absurd else "valid")

    def next(self):
        """(frame bytes, message or None when pymavlink cannot decode it)."""
        data = self.frame()
        try:
            msg = self.parser.decode(bytearray(data))
        except Exception:  # noqa: BLE001 - e.g. a non-UTF-8 string field: the link drops it too
            return data, None
        if self.tweak is not None:
            self.tweak(msg, self.rng)
        return data, msg


def _finite(*arrays) -> bool:
    import numpy as np

    return all(bool(np.all(np.isfinite(np.asarray(a, dtype=float)))) for a in arrays)


def _vehicle_tweak(param_names):
    names = list(param_names)
    sims = [n[4:] for n in names if n.startswith(("SIM_DIST_", "SIM_WIND_"))]

    def tweak(msg, rng):
        if hasattr(msg, "target_system") and rng.random() < 0.9:
            msg.target_system = rng.choice((0, 1))
        t = msg.get_type()
        if t in ("COMMAND_LONG", "COMMAND_INT") and rng.random() < 0.8:
            msg.command = rng.choice(_VEHICLE_CMDS)
            if msg.command == mav.MAV_CMD_DO_SET_MODE and rng.random() < 0.5:
                msg.param1, msg.param2, msg.param3 = 1.0, float(rng.choice((4, 6, 3, 2))), float(rng.randint(0, 9))
            if msg.command in (mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE) and rng.random() < 0.5:
                msg.param1 = float(rng.choice((31, 32, 331, 30, 105, 148, 0, 2)))
        elif t in ("PARAM_SET", "PARAM_REQUEST_READ") and rng.random() < 0.8:
            msg.param_id = rng.choice(names)
            if t == "PARAM_REQUEST_READ":
                msg.param_index = rng.choice((-1, -1, 0, 5, 10**4, -(2**15)))
        elif t == "NAMED_VALUE_FLOAT" and sims and rng.random() < 0.8:
            msg.name = rng.choice(sims)
        elif t == "SET_ATTITUDE_TARGET" and rng.random() < 0.3:
            msg.type_mask = rng.choice((0, 7, 64, 128, 0x47, 255))
    return tweak


def _airborne_core(seed: int):
    """A VehicleCore armed in OFFBOARD, climbing on attitude setpoints (no sockets)."""
    from sitl.core import VehicleCore

    from px4_smc.config import load_config
    from px4_smc.offboard import px4

    core = VehicleCore(load_config(), inner="px4", seed=seed, links={"onboard": None} if False else None)
    m = mav.MAVLink(None, srcSystem=245, srcComponent=190)

    def sp(ms, thrust=0.6):
        return m.set_attitude_target_encode(ms, 1, 1, px4.ATTITUDE_TYPE_MASK, [1.0, 0, 0, 0], 0, 0, 0, thrust)

    for i in range(30):
        core.handle(sp(core.time_boot_ms))
        core.advance(10)
    core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1.0, *map(float, px4.MODE_OFFBOARD),
                                      0, 0, 0, 0))
    core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0, 0, 0, 0, 0, 0, 0))
    for i in range(100):
        core.handle(sp(core.time_boot_ms))
        core.advance(10)
    return core, sp


def _count_resets(core, report: TargetReport) -> None:
    """Count the core's restarts after a non-finite physics step (whichever way it does them)."""
    if hasattr(core, "_reset_nonfinite"):
        orig = core._reset_nonfinite

        def counted(*a, **k):
            report.plant_resets += 1
            return orig(*a, **k)

        core._reset_nonfinite = counted
    else:  # older core: the reset calls sitl.core.initial_state
        import sitl.core as sc

        orig_init = sc.initial_state

        def counted_init(*a, **k):
            report.plant_resets += 1
            return orig_init(*a, **k)

        sc.initial_state = counted_init


def fuzz_vehicle_core(frames: int, seed: int = 0, *, steps_every: int = 8, progress: float = 0.0,
                      stop_at_first: bool = False) -> TargetReport:
    """``frames`` decoded fuzzed messages into ``VehicleCore.handle`` of an airborne vehicle (no sockets)."""
    rep = TargetReport("vehicle core")
    core, sp = _airborne_core(seed)
    airborne = (core.armed, core.mode)
    _count_resets(core, rep)
    fz = MessageFuzzer(seed, _VEHICLE_MSGS, tweak=_vehicle_tweak(core.params.names), sysid=245, compid=190)
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    rng = random.Random(seed + 7)
    recent: deque = deque(maxlen=40)
    t0 = time.perf_counter()
    t_print = t0 + progress if progress else math.inf
    for i in range(frames):
        data, msg = fz.next()
        rep.frames += 1
        if msg is None:
            rep.undecodable += 1
            continue
        rep.decoded += 1
        rep.by_type[msg.get_type()] += 1
        recent.append(f"{i}: {str(msg)[:300]}")
        t1 = time.perf_counter()
        try:
            core.handle(msg, None)
            if i % steps_every == 0:
                core.advance(rng.randint(1, 20))
                if rng.random() < 0.05:  # keep it flying: a genuine setpoint now and then, re-arm if needed
                    core.handle(sp(core.time_boot_ms, rng.random()))
        except Exception as exc:  # noqa: BLE001
            rep.handler_errors.append((msg.get_type(), repr(exc)[:200]))
            if not rep.context:
                rep.context = list(recent) + [f"-> {exc!r}"]
            if len(rep.handler_errors) > 50:
                break
        rep.slowest_s = max(rep.slowest_s, time.perf_counter() - t1)
        if (rep.plant_resets or not _finite(core.state, core.motors)) and not rep.context:
            rep.context = list(recent) + [f"-> state {core.state.tolist()}, resets {rep.plant_resets}"]
        if not _finite(core.state, core.motors, core.tau, core.force_dist, core.torque_dist, core.wind,
                       core.extra_force, core.extra_torque, core.extra_wind):
            rep.nonfinite.append((msg.get_type(), str(msg)[:200]))
            if len(rep.nonfinite) > 20:
                break
            core.close()
            core, sp = _airborne_core(seed + i)  # carry on with a fresh vehicle
            _count_resets(core, rep)
        if stop_at_first and rep.context:
            break
        for out, _link in core.outbox:
            try:
                out.pack(enc)
            except Exception as exc:  # noqa: BLE001 - would raise inside FakeVehicle._flush
                rep.encode_errors.append((out.get_type(), repr(exc)[:200]))
        core.outbox.clear()
        if i % 20000 == 19999 and not core.armed:
            core.close()
            core, sp = _airborne_core(seed + i)
            _count_resets(core, rep)
        if time.perf_counter() > t_print:
            print(f"  vehicle: {i + 1} frames, {(i + 1) / (time.perf_counter() - t0):.0f}/s", file=sys.stderr,
                  flush=True)
            t_print += progress
    rep.seconds = time.perf_counter() - t0
    rep.extra["started"] = f"armed {airborne[0]}, {airborne[1]}"
    rep.extra["commands_acted"] = core.commands_acted
    core.close()
    return rep


def _node_tweak(msg, rng):
    if msg.get_type() == "HEARTBEAT" and rng.random() < 0.9:
        msg.autopilot = mav.MAV_AUTOPILOT_PX4
        if rng.random() < 0.9:
            msg.custom_mode = 6 << 16  # OFFBOARD: keeps the node flying
            msg.base_mode = 128 | 1


def _unsafe_setpoint(msg, tilt_max_deg: float) -> str | None:
    q = msg.q
    thrust = msg.thrust
    if not all(math.isfinite(c) for c in (*q, thrust)):
        return "non-finite"
    n = math.sqrt(sum(c * c for c in q))
    if abs(n - 1.0) > 1e-5:
        return f"|q| = {n}"
    if not 0.0 <= thrust <= 1.0:
        return f"thrust {thrust}"
    w, x, y, z = (c / n for c in q)
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)
    if cos_tilt < math.cos(math.radians(tilt_max_deg)) - 1e-6:
        return f"tilt {math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt)))):.1f} deg"
    return None


class _SinkConn:
    def __init__(self):
        self.mav = mav.MAVLink(None, srcSystem=245, srcComponent=190)
        self.sent = []

    def send(self, msg):
        self.sent.append(msg)
        return True


def _flying_node(seed: int):
    import dataclasses

    from px4_smc.config import load_config
    from px4_smc.gains import gain_path, load_gains
    from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile
    from px4_smc.offboard.node import FLYING
    from px4_smc.scenarios import load_scenario

    cfg, prof = load_config(), load_profile("paper")
    law = build_position_law("smc", load_gains(gain_path("smc", "paper")), cfg, prof)
    sc = dataclasses.replace(load_scenario("step"), duration=1e9)
    node = OffboardNode(NodeConfig(url="udpout://127.0.0.1:9", lockstep_answer=True), sc, prof, SafetyLimits(), law)
    node._conn = _SinkConn()
    node._spawn = lambda coro: coro.close()  # the failsafe's retried command needs a real link
    node.phase = FLYING
    return node, FLYING


def fuzz_node_handlers(frames: int, seed: int = 0, *, progress: float = 0.0) -> TargetReport:
    """``frames`` decoded fuzzed messages into the node's receive handlers while it flies (no sockets)."""
    import asyncio as _asyncio

    rep = TargetReport("node handlers")
    loop = _asyncio.new_event_loop()
    node, flying = _flying_node(seed)
    node._loop = loop
    handlers = {"HEARTBEAT": node._on_heartbeat, "ATTITUDE_QUATERNION": node._on_attitude_quaternion,
                "ATTITUDE": node._on_attitude, "EXTENDED_SYS_STATE": node._on_ext_state,
                "STATUSTEXT": node._on_statustext, "SYSTEM_TIME": node._on_system_time,
                "LOCAL_POSITION_NED": node._on_local_position, "ODOMETRY": node._on_odometry}
    fz = MessageFuzzer(seed, _NODE_MSGS, focus=0.9, tweak=_node_tweak)
    good = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    tilt = node.limits.tilt_max_deg
    t0 = time.perf_counter()
    t_print = t0 + progress if progress else math.inf
    ms = 0
    try:
        for i in range(frames):
            data, msg = fz.next()
            rep.frames += 1
            if i % 4 == 0:  # genuine telemetry in between, so that the law keeps stepping
                ms += 10
                for m in (good.attitude_quaternion_encode(ms, 1.0, 0, 0, 0, 0, 0, 0, [0.0] * 4),
                          good.local_position_ned_encode(ms, 0.0, 0.0, -5.0, 0.0, 0.0, 0.0)):
                    handlers[m.get_type()](m)
            if msg is None:
                rep.undecodable += 1
                continue
            rep.decoded += 1
            t = msg.get_type()
            rep.by_type[t] += 1
            fn = handlers.get(t)
            if fn is None:
                continue
            t1 = time.perf_counter()
            try:
                fn(msg)
            except Exception as exc:  # noqa: BLE001
                rep.handler_errors.append((t, repr(exc)[:200]))
                if len(rep.handler_errors) > 50:
                    break
            rep.slowest_s = max(rep.slowest_s, time.perf_counter() - t1)
            if node._t_last is not None and node._t_last * 1e3 >= ms:
                # a fuzzed timestamp from the future: the node now drops everything older (as it must);
                # the genuine stream jumps past it, or, beyond what a uint32 of ms holds, starts over
                ms = int(node._t_last * 1e3) + 1
                if ms > 2**32 - 10**4:
                    node._t_last, node._att, ms = None, None, 0
            for out in node._conn.sent:
                rep.sent_checked += 1
                if out.get_type() == "SET_ATTITUDE_TARGET":
                    why = _unsafe_setpoint(out, tilt)
                    if why:
                        rep.unsafe_sent.append((t, why))
                try:
                    out.pack(node._conn.mav)
                except Exception as exc:  # noqa: BLE001
                    rep.encode_errors.append((out.get_type(), repr(exc)[:200]))
            node._conn.sent.clear()
            if node.phase != flying:  # a failsafe (geofence, heartbeat out of OFFBOARD): back to flying
                rep.extra["failsafes"] = rep.extra.get("failsafes", 0) + 1
                node.phase, node.reason, node._failsafe_at = flying, "", None
                node._finished.clear()
            if time.perf_counter() > t_print:
                print(f"  node: {i + 1} frames, {(i + 1) / (time.perf_counter() - t0):.0f}/s", file=sys.stderr,
                      flush=True)
                t_print += progress
    finally:
        loop.close()
    rep.extra["steps"] = node.stats["steps"]
    rep.extra["telemetry_dropped"] = node.stats["telemetry_dropped"]
    rep.extra["supervisor_flags"] = node.stats["supervisor_flags"]
    rep.seconds = time.perf_counter() - t0
    return rep


async def fuzz_vehicle_udp(frames: int, seed: int = 0, *, batch: int = 64) -> TargetReport:
    """Every kind of fuzzed datagram over UDP into a running real-time FakeVehicle; then it must answer."""
    from sitl import FakeVehicle

    from px4_smc.link import open_connection

    rep = TargetReport("vehicle over UDP")
    v = await FakeVehicle(urls=["udpin://127.0.0.1:0"], speed=1.0, seed=seed).start()
    _count_resets(v.core, rep)
    loop = asyncio.get_running_loop()
    sender, _ = await loop.create_datagram_endpoint(_Sender, local_addr=("127.0.0.1", 0))
    dest = v.local_addresses[0][:2]
    fz = FrameFuzzer(seed, sysid=245, compid=190)
    conn = next(iter(v.conns.values()))
    t0 = time.perf_counter()
    try:
        nbytes = 0
        for i in range(0, frames, batch):
            for _ in range(min(batch, frames - i)):
                _, data = fz.next()
                nbytes += len(data)
                sender.sendto(data, dest)
                rep.frames += 1
            deadline = time.perf_counter() + 5.0
            while conn.stats.rx_bytes < nbytes and time.perf_counter() < deadline:
                await asyncio.sleep(0)
            if v._task is None or v._task.done():
                rep.handler_errors.append(("clock task", repr(v._task.exception()) if v._task else "gone"))
                break
            if not _finite(v.core.state, v.core.motors):
                rep.nonfinite.append(("state", str(v.core.state)))
                break
        rep.seconds = time.perf_counter() - t0
        rep.extra["link"] = {k: n for k, n in conn.stats.as_dict().items() if n and k.startswith("rx_")}
        rep.handler_errors += [("callback", "rx_callback_errors")] * conn.stats.rx_callback_errors
        # it must still answer a parameter read
        c = await open_connection(f"udpout://127.0.0.1:{dest[1]}", source_system=245, source_component=191)
        q = c.subscribe("PARAM_VALUE")
        c.send(c.mav.param_request_read_encode(1, 1, b"COM_OF_LOSS_T", -1))
        try:
            await asyncio.wait_for(q.get(), 2.0)
            rep.extra["alive"] = True
        except (TimeoutError, asyncio.TimeoutError):
            rep.extra["alive"] = False
        c.close()
    finally:
        sender.close()
        await v.stop()
    return rep


async def fuzz_node_udp(frames: int, seed: int = 0, *, batch: int = 32) -> TargetReport:
    """Fuzzed datagrams (from the vehicle's ids) at the node's port while it flies a lockstep fake vehicle."""
    import dataclasses

    import numpy as np

    from px4_smc.config import load_config
    from px4_smc.gains import gain_path, load_gains
    from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile
    from px4_smc.offboard.node import FLYING
    from px4_smc.scenarios import load_scenario
    from sitl import FakeVehicle

    rep = TargetReport("node over UDP")
    cfg, prof = load_config(), load_profile("paper")
    v = await FakeVehicle(cfg, urls=["udpin://127.0.0.1:0"], speed="lockstep", lockstep_period=0.01).start()
    law = build_position_law("smc", load_gains(gain_path("smc", "paper")), cfg, prof)
    sc = dataclasses.replace(load_scenario("step"), duration=1e6)
    node = OffboardNode(NodeConfig(url=f"udpout://127.0.0.1:{v.local_addresses[0][1]}", land=False,
                                   lockstep_answer=True, connect_timeout_s=5.0), sc, prof, SafetyLimits(), law)
    loop = asyncio.get_running_loop()
    sender, _ = await loop.create_datagram_endpoint(_Sender, local_addr=("127.0.0.1", 0))
    task = asyncio.create_task(node.run())
    t0 = time.perf_counter()
    try:
        while node.phase != FLYING:
            if task.done():
                break
            await asyncio.sleep(0.01)
        dest = node._conn.local_address[:2]
        # the autopilot's ids (past the source filter); no HEARTBEAT: a forged one out of OFFBOARD ends the
        # flight at once, by design (the node then stops and leaves the vehicle to its failsafe)
        fz = FrameFuzzer(seed, sysid=1, compid=1, msgids=[i for i in mav.mavlink_map if i != 0])
        for i in range(0, frames, batch):
            for _ in range(min(batch, frames - i)):
                _, data = fz.next()
                sender.sendto(data, dest)
                rep.frames += 1
            await asyncio.sleep(0.001)
            if task.done():
                break
        rep.seconds = time.perf_counter() - t0
        rep.extra["flying_after"] = node.phase == FLYING
        rep.extra["reason"] = node.reason
        node.stop("fuzz done")
        r = await asyncio.wait_for(task, 30)
        a = r.record.arrays()
        rep.sent_checked = len(a["t"])
        sent = a["sent"]
        # rows the node streamed as position setpoints to PX4's controller (the thin-telemetry fall-back,
        # which forged stamps can trip): no attitude, no thrust, the reference's yaw
        pos = np.isnan(sent[:, 0]) & np.isnan(sent[:, 1]) & np.isnan(sent[:, 3])
        if not np.all(np.isfinite(sent[pos, 2])):
            rep.unsafe_sent.append(("SET_POSITION_TARGET_LOCAL_NED", "non-finite yaw"))
        rep.extra["position_setpoints"] = int(pos.sum())
        rep.extra["fallbacks"] = r.stats.get("fallbacks", 0)
        sent = sent[~pos]
        if not np.all(np.isfinite(sent[:, 3])) or not np.all((sent[:, 3] >= 0) & (sent[:, 3] <= 1)):
            rep.unsafe_sent.append(("SET_ATTITUDE_TARGET", "thrust outside [0, 1] or non-finite"))
        tilt = np.degrees(np.arccos(np.clip(np.cos(sent[:, 0]) * np.cos(sent[:, 1]), -1, 1)))
        if len(tilt) and tilt.max() > node.limits.tilt_max_deg + 1e-6:
            rep.unsafe_sent.append(("SET_ATTITUDE_TARGET", f"tilt {tilt.max():.1f} deg"))
        rep.extra["steps"] = len(a["t"])
        rep.extra["node_link"] = {k: n for k, n in r.stats["link"].items() if n and k.startswith("rx_")}
        rep.handler_errors += [("callback", "rx_callback_errors")] * r.stats["link"].get("rx_callback_errors", 0)
        # alive: still flying, or ended by a failsafe of its own (a forged HEARTBEAT out of OFFBOARD or a
        # forged position outside the geofence from the autopilot's ids: unsigned, they are believed)
        rep.extra["alive"] = r.reason == "fuzz done" or r.reason.startswith(
            ("vehicle left OFFBOARD", "geofence", "telemetry silent"))
        rep.extra["vehicle_state_finite"] = _finite(v.core.state)
    finally:
        sender.close()
        if not task.done():
            task.cancel()
        await v.stop()
    return rep


def _print_target(rep: TargetReport, bad: list[str]) -> None:
    d = rep.as_dict()
    print(f"{d['target']:18s} {d['frames']} frames in {d['seconds']} s ({d['frames_per_s']:.0f}/s): " +
          ", ".join(f"{k} {v}" for k, v in d.items() if k not in ("target", "frames", "seconds", "frames_per_s")))
    print("result             " + ("OK" if not bad else "FAIL: " + "; ".join(bad)), flush=True)


def main(argv: list[str] | None = None) -> int:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=number(int, ge=1), default=1_000_000, help="datagrams to send (default 1e6)")
    p.add_argument("--seed", type=number(int, ge=0), default=1)
    p.add_argument("--batch", type=number(int, ge=1), default=64)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--target", choices=("link", "vehicle", "node", "udp", "all"), default="link",
                   help="what to fuzz (default link; all = link, vehicle, node and udp, each --frames)")
    args = p.parse_args(argv)
    if args.target != "link":
        failed = False
        order = ("link", "vehicle", "node", "udp") if args.target == "all" else (args.target,)
        results = {}
        for tgt in order:
            if tgt == "link":
                report = asyncio.run(fuzz_connection(args.frames, args.seed, batch=args.batch, progress=10.0))
                bad = report.check()
                results["link"] = {**report.as_dict(), "failures": bad}
                print(f"link               {report.datagrams} datagrams, {report.frames_per_s:.0f}/s: "
                      + ("OK" if not bad else "FAIL: " + "; ".join(bad)), flush=True)
                failed |= bool(bad)
                continue
            if tgt == "vehicle":
                reps = [fuzz_vehicle_core(args.frames, args.seed, progress=10.0)]
            elif tgt == "node":
                reps = [fuzz_node_handlers(args.frames, args.seed, progress=10.0)]
            else:
                n = max(1000, args.frames // 10)
                reps = [asyncio.run(fuzz_vehicle_udp(n, args.seed)), asyncio.run(fuzz_node_udp(n, args.seed))]
            for rep in reps:
                bad = rep.check()
                results[rep.target] = {**rep.as_dict(), "failures": bad}
                failed |= bool(bad)
                if not args.json:
                    _print_target(rep, bad)
        if args.json:
            print(json.dumps(results, indent=2, default=str))
        return 1 if failed else 0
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
