import asyncio
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.link import LinkClosedError, message_is_finite, open_connection

SETTLE = 0.05  # seconds to let loopback traffic arrive


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def frame(msg, sysid=1, compid=1):
    """Encode ``msg`` with a throw-away codec, as a peer would."""
    return bytearray(msg.pack(mavlink.MAVLink(None, sysid, compid)))


def heartbeat(**kw):
    return mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3, **kw)


def test_heartbeat_and_attitude_target_exact(run, udp_pair):
    q = [0.7071067811865476, 0.0, 0.1, -0.7071067811865476]

    async def main():
        async with udp_pair() as (vehicle, node):
            vehicle.send(vehicle.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 157, 6 << 16, 4))
            hb = await node.recv(timeout=1.0)
            assert hb.get_type() == "HEARTBEAT"
            assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status) == (2, 12, 157, 6 << 16, 4)
            assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)

            targets = vehicle.subscribe("SET_ATTITUDE_TARGET")
            for i in range(3):
                node.send(node.mav.set_attitude_target_encode(1234 + i, 1, 1, 0b00000111, q, 0.1, -0.2, 3.5, 0.6))
            got = [await asyncio.wait_for(targets.get(), 1.0) for _ in range(3)]
            for i, m in enumerate(got):
                assert m.time_boot_ms == 1234 + i
                assert (m.target_system, m.target_component, m.type_mask) == (1, 1, 7)
                assert m.q == [f32(v) for v in q]
                assert (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate, m.thrust) == tuple(
                    f32(v) for v in (0.1, -0.2, 3.5, 0.6)
                )
                assert (m.get_srcSystem(), m.get_srcComponent()) == (245, 190)
            # sequence numbers advance (the introducing heartbeat was seq 0)
            assert [m.get_seq() for m in got] == [1, 2, 3]
            assert got[0]._header.incompat_flags == 0 and got[0]._payload[:1] != b""  # MAVLink 2 frame
            assert vehicle.stats.rx_ok == 4 and node.stats.rx_ok == 1
            assert node.stats.tx == 4 and vehicle.stats.tx == 1

    run(main())


def test_udpin_replies_to_every_peer_seen(run):
    async def main():
        server = await open_connection("udpin://127.0.0.1:0", source_system=1, source_component=1)
        port = server.local_address[1]
        assert server.local_address[0] == "127.0.0.1" and port > 0
        # nobody to talk to yet: dropped and counted, not raised
        assert server.send(server.mav.heartbeat_encode(2, 12, 0, 0, 4)) is False
        assert server.stats.tx_dropped == 1
        clients = [
            await open_connection(f"udpout://127.0.0.1:{port}", source_system=200 + i, source_component=1)
            for i in range(2)
        ]
        for c in clients:
            assert c.local_address[0] == "127.0.0.1"  # loopback remote -> loopback bind
            c.send(c.mav.heartbeat_encode(6, 8, 0, 0, 4))
        await asyncio.sleep(SETTLE)
        assert sorted(server.peers) == sorted(c.local_address for c in clients)
        inboxes = [c.subscribe("HEARTBEAT") for c in clients]
        assert server.send(server.mav.heartbeat_encode(2, 12, 0, 0, 4))
        for box in inboxes:
            msg = await asyncio.wait_for(box.get(), 1.0)
            assert msg.get_srcSystem() == 1
        for c in clients:
            await c.aclose()
        await server.aclose()

    run(main())


def test_udpout_bound_local_port(run):
    async def main():
        server = await open_connection("udpin://127.0.0.1:0", source_system=1, source_component=1)
        probe = await open_connection("udpin://127.0.0.1:0", source_system=9, source_component=9)
        free_port = probe.local_address[1]
        await probe.aclose()
        await asyncio.sleep(0)
        client = await open_connection(
            f"udpout://127.0.0.1:{server.local_address[1]}?bind=127.0.0.1:{free_port}",
            source_system=2,
            source_component=1,
        )
        assert client.local_address == ("127.0.0.1", free_port)
        client.send(client.mav.heartbeat_encode(6, 8, 0, 0, 4))
        await asyncio.sleep(SETTLE)
        assert server.peers == (("127.0.0.1", free_port),)
        await client.aclose()
        await server.aclose()

    run(main())


def test_tcp_round_trip_and_stream_reassembly(run):
    async def main():
        server = await open_connection("tcpin://127.0.0.1:0", source_system=1, source_component=1)
        host, port = server.local_address[:2]
        client = await open_connection(f"tcpout://{host}:{port}", source_system=245, source_component=190)
        await asyncio.sleep(SETTLE)
        assert len(server.peers) == 1

        got = server.subscribe("HEARTBEAT")
        client.send(client.mav.heartbeat_encode(6, 8, 0, 0, 4))
        assert (await asyncio.wait_for(got.get(), 1.0)).get_srcSystem() == 245
        server.send(server.mav.command_ack_encode(400, 0))
        ack = await client.recv(timeout=1.0)
        assert (ack.get_type(), ack.command, ack.result) == ("COMMAND_ACK", 400, 0)

        # a raw TCP peer writing frames byte by byte, with garbage between them
        reader, writer = await asyncio.open_connection(host, port)
        data = b"junk" + frame(heartbeat(), 7, 1) + b"\x00\x11" + frame(heartbeat(), 7, 2)
        for b in data:
            writer.write(bytes([b]))
            await writer.drain()
        m1 = await asyncio.wait_for(got.get(), 1.0)
        m2 = await asyncio.wait_for(got.get(), 1.0)
        assert [(m.get_srcSystem(), m.get_srcComponent()) for m in (m1, m2)] == [(7, 1), (7, 2)]
        assert server.stats.rx_garbage_bytes == 6
        writer.close()
        await writer.wait_closed()

        await server.aclose()
        await asyncio.sleep(SETTLE)
        assert client.closed  # the server went away
        with pytest.raises(LinkClosedError):
            await client.recv(timeout=1.0)

    run(main())


def test_bad_bytes_are_counted_not_raised(run, raw_udp):
    async def main():
        conn = await open_connection("udpin://127.0.0.1:0", source_system=1, source_component=1)
        addr = conn.local_address
        good = frame(heartbeat(), 42, 1)

        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0xFF
        unknown = bytearray(good)
        unknown[7:10] = (60000).to_bytes(3, "little")  # no such message id
        bad_flags = bytearray(good)
        bad_flags[2] = 0x04
        truncated = good[:-3]
        attitude = frame(mavlink.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0, 0, 0), 42, 1)

        garbage = b"\x00\x01\x02 not mavlink at all \x10"
        datagrams = [
            garbage,
            bytes(bad_crc),
            bytes(unknown),
            bytes(bad_flags),
            bytes(truncated),
            b"\xfd",  # a lone start marker
            bytes(good + attitude),  # PX4 packs several frames into one datagram
        ]
        hearts = conn.subscribe("HEARTBEAT")
        attitudes = conn.subscribe("ATTITUDE")
        for d in datagrams:
            raw_udp.sendto(d, addr)
        await asyncio.wait_for(hearts.get(), 1.0)
        await asyncio.wait_for(attitudes.get(), 1.0)
        s = conn.stats
        assert (s.rx_garbage_bytes, s.rx_bad_crc, s.rx_unknown, s.rx_bad_frame, s.rx_truncated, s.rx_ok) == (
            len(garbage), 1, 1, 1, 2, 2,
        )
        assert s.rx_bytes == sum(map(len, datagrams))
        # only the peer that sent good frames is a peer
        assert conn.peers == (raw_udp.getsockname(),)
        await conn.aclose()

    run(main())


def test_source_filter(run):
    async def main():
        server = await open_connection(
            "udpin://127.0.0.1:0", source_system=245, source_component=190, accept_from=(1, 1)
        )
        port = server.local_address[1]
        senders = [
            await open_connection(f"udpout://127.0.0.1:{port}", source_system=s, source_component=c)
            for s, c in ((1, 1), (2, 1), (1, 2))
        ]
        box = server.subscribe(None)
        for s in senders:
            s.send(s.mav.heartbeat_encode(2, 12, 0, 0, 4))
        msg = await asyncio.wait_for(box.get(), 1.0)
        await asyncio.sleep(SETTLE)
        assert (msg.get_srcSystem(), msg.get_srcComponent()) == (1, 1)
        assert box.empty()
        assert server.stats.rx_ok == 1 and server.stats.rx_rejected_source == 2
        for s in senders:
            await s.aclose()
        await server.aclose()

    run(main())


def test_nan_is_delivered_and_flagged(run, udp_pair):
    async def main():
        async with udp_pair() as (vehicle, node):
            got = vehicle.subscribe("SET_ATTITUDE_TARGET")
            node.send(node.mav.set_attitude_target_encode(1, 1, 1, 0, [1.0, 0, 0, 0], 0, 0, 0, 0.5))
            node.send(node.mav.set_attitude_target_encode(2, 1, 1, 0, [1.0, 0, math.inf, 0], 0, 0, 0, 0.5))
            node.send(node.mav.set_attitude_target_encode(3, 1, 1, 0, [1.0, 0, 0, 0], 0, 0, 0, math.nan))
            msgs = [await asyncio.wait_for(got.get(), 1.0) for _ in range(3)]
            assert [message_is_finite(m) for m in msgs] == [True, False, False]
            assert math.isnan(msgs[2].thrust)

    run(main())


def test_listeners_queues_and_close(run, udp_pair):
    async def main():
        async with udp_pair(server_kw={"queue_size": 2}) as (vehicle, node):
            seen = []
            remove = vehicle.add_listener(lambda m: seen.append(m.get_seq()), "HEARTBEAT")

            def broken(_msg):
                raise RuntimeError("listener bug")

            vehicle.add_listener(broken, mavlink.MAVLINK_MSG_ID_HEARTBEAT)
            small = vehicle.subscribe(mavlink.MAVLink_heartbeat_message)
            for _ in range(5):
                node.send(node.mav.heartbeat_encode(6, 8, 0, 0, 4))
            await asyncio.sleep(SETTLE)
            assert seen == [1, 2, 3, 4, 5]
            assert vehicle.stats.rx_callback_errors == 5
            assert vehicle.stats.rx_queue_overflow == 3  # queue of 2 keeps the newest
            assert [small.get_nowait().get_seq() for _ in range(2)] == [4, 5]
            remove()
            vehicle.unsubscribe(small)
            node.send(node.mav.heartbeat_encode(6, 8, 0, 0, 4))
            await asyncio.sleep(SETTLE)
            assert seen == [1, 2, 3, 4, 5] and small.empty()
            with pytest.raises(ValueError):
                vehicle.subscribe("HEARTBEET")

            async def drain():
                return [m async for m in vehicle]

            task = asyncio.create_task(drain())
            await asyncio.sleep(0)
            node.send(node.mav.heartbeat_encode(6, 8, 0, 0, 4))
            await asyncio.sleep(SETTLE)
            vehicle.close()
            assert [m.get_type() for m in await task] == ["HEARTBEAT"]
            assert vehicle.send(vehicle.mav.heartbeat_encode(2, 12, 0, 0, 4)) is False

    run(main())


def test_serial_without_pyserial_is_a_clear_error(run):
    try:
        import serial  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("pyserial is installed")

    async def main():
        with pytest.raises(RuntimeError, match="pyserial"):
            await open_connection("serial:///dev/ttyUSB9:57600", source_system=1, source_component=1)

    run(main())


def test_serial_over_pty(run):
    pytest.importorskip("serial")
    import os

    async def main():
        master, slave = os.openpty()
        conn = await open_connection(f"serial://{os.ttyname(slave)}:115200", source_system=1, source_component=1)
        os.set_blocking(master, False)
        os.write(master, bytes(frame(heartbeat(), 3, 1)))
        msg = await conn.recv(timeout=1.0)
        assert msg.get_srcSystem() == 3
        conn.send(conn.mav.command_ack_encode(400, 0))
        await asyncio.sleep(SETTLE)
        out = os.read(master, 1024)
        assert out[0] == 0xFD and len(out) == 14
        await conn.aclose()
        os.close(master)
        os.close(slave)

    run(main())


def _bare_connection():
    from px4_smc.link import MavlinkConnection, parse_url

    conn = MavlinkConnection(parse_url("udpin://127.0.0.1:0"), source_system=1, source_component=1)
    got = []
    conn.add_listener(got.append)
    return conn, got


@settings(max_examples=300, deadline=None)
@given(junk=st.binary(max_size=600))
def test_fuzz_datagrams_never_raise(junk):
    conn, got = _bare_connection()
    good = bytes(frame(heartbeat(), 5, 1))
    conn._feed(junk, True)
    conn._feed(good, True)  # the next datagram is parsed afresh
    assert got and got[-1].get_srcSystem() == 5
    s = conn.stats
    assert s.rx_ok >= 1


@settings(max_examples=200, deadline=None)
@given(
    junk=st.lists(st.binary(max_size=40).map(lambda b: b.replace(b"\xfd", b"").replace(b"\xfe", b"")), max_size=5),
    cuts=st.lists(st.integers(min_value=1, max_value=30), max_size=40),
)
def test_fuzz_stream_reassembly(junk, cuts):
    conn, got = _bare_connection()
    frames = [bytes(frame(mavlink.MAVLink_attitude_message(i, 0.5, -0.5, 1.0, 0, 0, 0), 9, 1)) for i in range(4)]
    data = b"".join(j + f for j, f in zip(junk + [b""] * 4, frames))
    buf = bytearray()
    pos = 0
    for size in cuts + [len(data)]:
        buf += data[pos : pos + size]
        pos += size
        consumed, _ = conn._feed(buf, False)
        del buf[:consumed]
    assert [m.time_boot_ms for m in got] == [0, 1, 2, 3]
    assert conn.stats.rx_garbage_bytes == sum(map(len, junk[:4]))


def test_accept_only_narrows_and_widens_the_source_filter():
    import asyncio

    from px4_smc.link import open_connection

    async def main():
        rx = await open_connection("udpin://127.0.0.1:0", source_system=255, source_component=190)
        port = rx.local_address[1]
        a = await open_connection(f"udpout://127.0.0.1:{port}", source_system=1, source_component=1)
        b = await open_connection(f"udpout://127.0.0.1:{port}", source_system=2, source_component=1)
        q = rx.subscribe("HEARTBEAT")

        async def beat(c):
            c.send(c.mav.heartbeat_encode(2, 12, 0, 0, 4))
            return await asyncio.wait_for(q.get(), 1.0)

        rx.accept_only((1, 1))
        b.send(b.mav.heartbeat_encode(2, 12, 0, 0, 4))
        got = await beat(a)
        assert got.get_srcSystem() == 1
        await asyncio.sleep(0.05)
        assert q.empty() and rx.stats.rx_rejected_source == 1
        rx.accept_only(None)
        got = await beat(b)
        assert got.get_srcSystem() == 2
        for c in (a, b, rx):
            c.close()

    asyncio.run(main())
