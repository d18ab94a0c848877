"""~20k fuzzed MAVLink frames over loopback UDP into the link's receive path (the full 1e6: scripts/fuzz_mavlink.py)."""

from __future__ import annotations

import struct

import pytest
from rb_helpers import load_script, run_async

from px4_smc.link import LinkStats

fz = load_script("fuzz_mavlink")


def test_20k_fuzzed_frames_all_accounted_for_and_link_survives():
    report = run_async(fz.fuzz_connection(20_000, seed=20240601), timeout=40.0)
    failures = report.check()
    assert not failures, (failures, report.as_dict())
    # every kind was exercised, and the absurd-but-valid-CRC frames did reach the listener
    assert set(report.kinds) == set(fz.KINDS)
    assert report.delivered_nonfinite > 0
    assert report.stats["rx_unknown"] > 0 and report.stats["rx_bad_crc"] > 0
    assert report.stats["rx_truncated"] > 0 and report.stats["rx_bad_frame"] > 0


def test_every_frame_counter_is_covered_by_the_accounting():
    """A new LinkStats frame counter must be added to the fuzzer's accounting (or this fails)."""
    byte_or_other = {"rx_bytes", "rx_garbage_bytes", "rx_truncated", "rx_queue_overflow", "rx_callback_errors",
                     "tx", "tx_bytes", "tx_dropped", "io_errors"}
    assert set(LinkStats().as_dict()) - byte_or_other == set(fz.FRAME_COUNTERS)


def test_generator_is_seeded_and_framing_model_matches_by_hand():
    a, b = fz.FrameFuzzer(5), fz.FrameFuzzer(5)
    assert [a.next() for _ in range(300)] == [b.next() for _ in range(300)]
    hb = fz.FrameFuzzer(0, kinds={"valid": 1}, msgids=[0]).next()[1]
    assert fz.expected_framing(hb) == (1, 0, 0)
    assert fz.expected_framing(b"\x00\x01" + hb + hb[:5]) == (1, 2, 1)
    assert fz.expected_framing(b"\xfd") == (0, 0, 1)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_valid_crc_nonfinite_attitude_is_delivered_but_flagged(value):
    """The link's contract: it delivers well-formed frames and message_is_finite() tells NaN/Inf apart."""
    from pymavlink.dialects.v20 import common as mav

    from px4_smc.link import message_is_finite, open_connection

    cls = mav.MAVLink_attitude_message
    payload = struct.pack("<Iffffff", 2**32 - 1, value, 0.0, 0.0, 0.0, 0.0, value)
    frame = fz.frame_v2(cls.id if hasattr(cls, "id") else 30, payload, cls.crc_extra)

    async def go():
        import asyncio

        conn = await open_connection("udpin://127.0.0.1:0", source_system=1, source_component=1)
        q = conn.subscribe("ATTITUDE")
        loop = asyncio.get_running_loop()
        tx, _ = await loop.create_datagram_endpoint(asyncio.DatagramProtocol, local_addr=("127.0.0.1", 0))
        tx.sendto(frame, conn.local_address[:2])
        msg = await asyncio.wait_for(q.get(), 2.0)
        tx.close()
        await conn.aclose()
        return msg

    msg = run_async(go())
    assert msg.time_boot_ms == 2**32 - 1
    assert not message_is_finite(msg)
