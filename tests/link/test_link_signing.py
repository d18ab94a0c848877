import asyncio
import os

import pytest
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.link import SigningConfig, load_signing_key, open_connection
from px4_smc.link.signing import signing_timestamp_now

SETTLE = 0.05
KEY_A = bytes(range(32))
KEY_B = bytes(range(1, 33))


def test_load_signing_key(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY_A)
    hexed = tmp_path / "hex.key"
    hexed.write_text(KEY_A.hex().upper() + "\n")
    os.chmod(raw, 0o600)
    os.chmod(hexed, 0o600)
    assert load_signing_key(raw) == KEY_A
    assert load_signing_key(str(hexed)) == KEY_A
    for bad in (b"short", b"zz" * 32, KEY_A + b"x", KEY_A.hex().encode()[:-1]):
        path = tmp_path / "bad.key"
        path.write_bytes(bad)
        with pytest.raises(ValueError, match="32 raw bytes or 64 hex") as info:
            load_signing_key(path)
        assert KEY_A.hex() not in str(info.value)


def test_signing_config_validates_and_hides_key():
    with pytest.raises(ValueError):
        SigningConfig(b"\x00" * 31)
    with pytest.raises(ValueError):
        SigningConfig(KEY_A, link_id=256)
    cfg = SigningConfig(KEY_A, link_id=3)
    assert "key" not in repr(cfg) and KEY_A.hex() not in repr(cfg)
    with pytest.raises(AttributeError):
        cfg.link_id = 4  # frozen


async def _exchange(server_signing, client_signing, count=3):
    """Client sends ``count`` heartbeats to a udpin server; return the server and what it got."""
    server = await open_connection("udpin://127.0.0.1:0", source_system=1, source_component=1, signing=server_signing)
    port = server.local_address[1]
    client = await open_connection(
        f"udpout://127.0.0.1:{port}", source_system=245, source_component=190, signing=client_signing
    )
    got = server.subscribe("HEARTBEAT")
    for _ in range(count):
        client.send(client.mav.heartbeat_encode(6, 8, 0, 0, 4))
    await asyncio.sleep(SETTLE)
    msgs = [got.get_nowait() for _ in range(got.qsize())]
    return server, client, msgs


def test_same_key_talks_both_ways(run):
    async def main():
        server, client, msgs = await _exchange(SigningConfig(KEY_A, link_id=1), SigningConfig(KEY_A, link_id=2))
        assert len(msgs) == 3
        assert all(m._signed and m._link_id == 2 for m in msgs)
        assert all(m._header.incompat_flags == 1 for m in msgs)
        # and back: the server replies signed, the client verifies
        server.send(server.mav.command_ack_encode(400, 0))
        ack = await client.recv(timeout=1.0)
        assert ack._signed and ack._link_id == 1
        for conn in (server, client):
            s = conn.stats
            assert s.rx_bad_signature == s.rx_unsigned_rejected == s.rx_replayed == 0
        await client.aclose()
        await server.aclose()

    run(main())


@pytest.mark.parametrize(
    ("server_cfg", "client_cfg", "counter"),
    [
        (SigningConfig(KEY_A), SigningConfig(KEY_B), "rx_bad_signature"),
        (SigningConfig(KEY_A), None, "rx_unsigned_rejected"),
        # allowing unsigned frames does not let wrongly signed ones in
        (SigningConfig(KEY_A, allow_unsigned=True), SigningConfig(KEY_B), "rx_bad_signature"),
    ],
)
def test_receiver_rejects_and_counts(run, server_cfg, client_cfg, counter):
    async def main():
        server, client, msgs = await _exchange(server_cfg, client_cfg)
        assert msgs == []
        assert getattr(server.stats, counter) == 3
        assert server.stats.rx_ok == 0
        assert server.peers == ()  # an unauthenticated sender does not become a peer
        await client.aclose()
        await server.aclose()

    run(main())


def test_allow_unsigned_accepts_unsigned(run):
    async def main():
        server, client, msgs = await _exchange(SigningConfig(KEY_A, allow_unsigned=True), None)
        assert len(msgs) == 3 and not any(m._signed for m in msgs)
        await client.aclose()
        await server.aclose()

    run(main())


def _signed_frame(key, timestamp, link_id=0, sysid=7, compid=1):
    codec = mavlink.MAVLink(None, sysid, compid)
    codec.signing.secret_key = key
    codec.signing.link_id = link_id
    codec.signing.sign_outgoing = True
    codec.signing.timestamp = timestamp
    return mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(codec)


def test_replay_and_forged_timestamp(run, raw_udp):
    async def main():
        server = await open_connection(
            "udpin://127.0.0.1:0", source_system=1, source_component=1, signing=SigningConfig(KEY_A)
        )
        addr = server.local_address
        now = signing_timestamp_now()
        got = server.subscribe("HEARTBEAT")
        # a forged frame (wrong key) with a far-future timestamp must not poison the stream
        raw_udp.sendto(_signed_frame(KEY_B, now + 10**12), addr)
        first = _signed_frame(KEY_A, now + 1)
        raw_udp.sendto(first, addr)
        raw_udp.sendto(first, addr)  # replayed
        raw_udp.sendto(_signed_frame(KEY_A, now), addr)  # older than the last one seen
        raw_udp.sendto(_signed_frame(KEY_A, now - 100_000 * 3600, sysid=8), addr)  # new stream, an hour stale
        raw_udp.sendto(_signed_frame(KEY_A, now + 2), addr)
        await asyncio.sleep(SETTLE)
        assert got.qsize() == 2
        s = server.stats
        assert (s.rx_ok, s.rx_bad_signature, s.rx_replayed) == (2, 1, 3)
        await server.aclose()

    run(main())
