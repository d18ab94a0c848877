"""The fault-injection proxy itself, measured with plain UDP sockets on free loopback ports."""

from __future__ import annotations

import asyncio
import math
import statistics
import struct
import subprocess
import sys
import time

import pytest
from rb_helpers import run_async, udp_peer

from sitl.faultproxy import DOWN, UP, Channel, FaultProxy, Impairment

HDR = struct.Struct("<Id")  # index, send time


async def _stream(n, proxy_kw, *, batch=100, payload=b"", pace=0.0):
    """Send n indexed datagrams client -> proxy -> target; return (proxy, arrivals, send_times)."""
    target = await udp_peer()
    client = await udp_peer()
    try:
        async with FaultProxy(listen_port=0, target=("127.0.0.1", target.port), **proxy_kw) as proxy:
            dest = ("127.0.0.1", proxy.listen_port)
            sent_t = []
            for start in range(0, n, batch):
                for i in range(start, min(n, start + batch)):
                    t = time.monotonic()
                    sent_t.append(t)
                    client.sendto(HDR.pack(i, t) + payload, dest)
                    if pace:
                        await asyncio.sleep(pace)
                # asyncio reads one datagram per loop turn: let the proxy and the target drain
                # each batch so no kernel receive buffer overflows (that loss would not be the proxy's)
                t_end = time.monotonic() + 2.0
                while proxy.stats.up.received < len(sent_t) and time.monotonic() < t_end:
                    await asyncio.sleep(0)
                if not proxy.channels[UP].impairment.delay:
                    await target.wait_count(proxy.stats.up.forwarded, timeout=1.0)
            await target.settle(quiet=0.1 + proxy.channels[UP].impairment.delay
                                + proxy.channels[UP].impairment.jitter
                                + proxy.channels[UP].impairment.reorder_delay)
            return proxy, target.received, sent_t
    finally:
        target.close()
        client.close()


def test_loss_rate_within_binomial_bounds():
    n, p = 5000, 0.2
    proxy, got, _ = run_async(_stream(n, {"loss": p, "seed": 7}))
    st = proxy.stats.up
    sigma = math.sqrt(n * p * (1 - p))
    assert st.received == n
    assert abs(st.dropped - n * p) <= 4 * sigma, st
    # every datagram is accounted for: delivered or dropped, and the target got exactly the delivered ones
    assert st.forwarded == n - st.dropped == len(got)
    assert st.duplicated == st.corrupted == st.blackout_dropped == 0
    assert proxy.stats.down.received == 0


def test_delay_mean_and_jitter():
    n, delay, jitter = 400, 0.05, 0.025
    proxy, got, sent_t = run_async(_stream(n, {"delay": delay, "jitter": jitter, "seed": 3}, batch=50))
    assert len(got) == n
    lat = [t_arr - sent_t[HDR.unpack_from(data)[0]] for t_arr, data, _ in got]
    mean = statistics.fmean(lat)
    sd = statistics.pstdev(lat)
    # uniform(+-25 ms): sd = 25/sqrt(3) = 14.4 ms; sd of the mean over 400 = 0.7 ms; event loop adds ~1 ms
    assert abs(mean - delay) < 0.006, mean
    assert 0.010 < sd < 0.019, sd
    assert min(lat) >= delay - jitter - 0.002
    assert max(lat) <= delay + jitter + 0.020
    assert proxy.stats.up.delay_sum / n == pytest.approx(delay, abs=0.004)


def test_duplicates_and_reorders_counted_as_seen_by_the_receiver():
    n = 2000
    kw = {"duplicate": 0.1, "reorder": 0.1, "seed": 11,
          "up": Impairment(duplicate=0.1, reorder=0.1, reorder_delay=0.01)}
    kw.pop("duplicate"), kw.pop("reorder")
    proxy, got, _ = run_async(_stream(n, kw, batch=50))
    st = proxy.stats.up
    sigma = math.sqrt(n * 0.1 * 0.9)
    assert abs(st.duplicated - n * 0.1) <= 4 * sigma
    assert st.forwarded == n + st.duplicated == len(got)
    seen, hi, late = set(), -1, 0
    for _, data, _ in got:
        i = HDR.unpack_from(data)[0]
        if i < hi and i not in seen:
            late += 1
        seen.add(i)
        hi = max(hi, i)
    assert seen == set(range(n))
    assert late > 0
    assert st.reordered == late


def test_corruption_flips_bytes():
    n = 500
    payload = bytes(range(64))
    proxy, got, sent_t = run_async(_stream(n, {"corrupt": 1.0, "seed": 5}, payload=payload))
    assert proxy.stats.up.corrupted == n == len(got)
    originals = {HDR.pack(i, t) + payload for i, t in enumerate(sent_t)}
    assert not any(data in originals for _, data, _ in got)
    assert all(len(data) == HDR.size + len(payload) for _, data, _ in got)
    # exactly 1..corrupt_max_bytes bytes differ (checked on the channel, where the original is known)
    ch = Channel(Impairment(corrupt=1.0, corrupt_max_bytes=3), seed=2)
    hist = [0, 0, 0, 0]
    for _ in range(2000):
        ((_, _, out),) = ch.plan(payload)
        diff = sum(x != y for x, y in zip(out, payload))
        assert 1 <= diff <= 3
        hist[diff] += 1
    assert min(hist[1:]) > 300
    # a rate below 1 corrupts about that fraction
    ch = Channel(Impairment(corrupt=0.3), seed=1)
    for _ in range(5000):
        ch.plan(payload)
    assert abs(ch.stats.corrupted - 1500) <= 4 * math.sqrt(5000 * 0.3 * 0.7)


def test_determinism_for_a_seed():
    imp = Impairment(loss=0.2, delay=0.05, jitter=0.025, duplicate=0.05, reorder=0.05, corrupt=0.05)
    data = [bytes([i % 256]) * 40 for i in range(3000)]

    def plans(seed):
        ch = Channel(imp, seed)
        return [ch.plan(d) for d in data]

    assert plans(42) == plans(42)
    assert plans(42) != plans(43)
    # the proxy seeds its two directions differently, each reproducibly
    a, b = FaultProxy(target=("127.0.0.1", 1), seed=9), FaultProxy(target=("127.0.0.1", 1), seed=9)
    for d in data[:500]:
        assert a.channels[UP].plan(d) == b.channels[UP].plan(d)
        assert a.channels[DOWN].plan(d) == b.channels[DOWN].plan(d)
    # and end to end over sockets: the same datagrams survive
    _, got1, _ = run_async(_stream(1000, {"loss": 0.3, "seed": 21}))
    _, got2, _ = run_async(_stream(1000, {"loss": 0.3, "seed": 21}))
    ids = lambda got: sorted(HDR.unpack_from(d)[0] for _, d, _ in got)  # noqa: E731
    assert ids(got1) == ids(got2)


def test_blackout_drops_everything_in_its_window():
    async def go():
        target = await udp_peer()
        client = await udp_peer()
        async with FaultProxy(listen_port=0, target=("127.0.0.1", target.port), seed=1) as proxy:
            dest = ("127.0.0.1", proxy.listen_port)
            t0 = time.monotonic()
            proxy.blackout(start=0.2, duration=0.2)
            sent = []
            i = 0
            while time.monotonic() - t0 < 0.6:
                t = time.monotonic() - t0
                sent.append(t)
                client.sendto(HDR.pack(i, t), dest)
                i += 1
                await asyncio.sleep(0.004)
            await target.settle()
            target.close(), client.close()
            return proxy, sent, [HDR.unpack_from(d)[0] for _, d, _ in target.received]

    proxy, sent, got = run_async(go())
    got = set(got)
    inside = [i for i, t in enumerate(sent) if 0.2 + 0.003 < t < 0.4 - 0.003]
    outside = [i for i, t in enumerate(sent) if t < 0.2 - 0.003 or t > 0.4 + 0.003]
    assert inside and not (got & set(inside))
    assert set(outside) <= got
    st = proxy.stats.up
    assert st.blackout_dropped + st.forwarded == st.received == len(sent)
    assert len(inside) <= st.blackout_dropped <= len(inside) + 4


def test_both_directions_and_per_direction_rates():
    async def go():
        target = await udp_peer()
        client = await udp_peer()
        async with FaultProxy(listen_port=0, target=("127.0.0.1", target.port),
                              up=Impairment(), down=Impairment(loss=1.0)) as proxy:
            dest = ("127.0.0.1", proxy.listen_port)
            for i in range(50):
                client.sendto(b"ping%d" % i, dest)
            await target.wait_count(50)
            for _, data, addr in list(target.received):
                assert addr == dest  # the target sees the proxy as its peer
                target.sendto(b"pong", addr)
            await client.settle()
            out = (proxy.stats.as_dict(), len(client.received))
            target.close(), client.close()
            return out

    stats, back = run_async(go())
    assert stats["up"]["forwarded"] == 50
    assert stats["down"]["received"] == 50 and stats["down"]["dropped"] == 50 and back == 0


def test_binds_loopback_only():
    with pytest.raises(ValueError, match="loopback"):
        FaultProxy(target=("127.0.0.1", 1), listen_host="0.0.0.0")
    with pytest.raises(ValueError):
        Impairment(loss=1.5)


def test_cli_runs_and_refuses_non_loopback():
    async def target_port():
        peer = await udp_peer()
        port = peer.port
        peer.close()
        return port

    port = run_async(target_port())
    cmd = [sys.executable, "-m", "sitl.faultproxy", "--listen", "0", "--target", f"127.0.0.1:{port}",
           "--loss", "0.2", "--delay", "0.05", "--jitter", "0.025", "--seed", "1", "--duration", "0.3",
           "--stats-interval", "0"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=20)
    assert r.returncode == 0, r.stderr
    assert "faultproxy: 127.0.0.1:" in r.stdout and "'up'" in r.stdout
    r = subprocess.run(cmd[:4] + ["0.0.0.0:0"] + cmd[5:], capture_output=True, text=True, timeout=20)
    assert r.returncode == 2 and "loopback" in r.stderr and "Traceback" not in r.stderr
