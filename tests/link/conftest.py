"""Fixtures for the link tests: asyncio without pytest-asyncio, loopback only."""

from __future__ import annotations

import asyncio
import contextlib
import socket

import pytest

from px4_smc.link import open_connection



@pytest.fixture
def run():
    """Run a coroutine in a fresh event loop with a hard timeout."""

    def _run(coro, timeout: float = 5.0):
        async def guarded():
            async with asyncio.timeout(timeout):
                return await coro

        return asyncio.run(guarded())

    return _run


@pytest.fixture
def udp_pair():
    """``async with udp_pair(a_kw, b_kw) as (server, client)``.

    The server is ``udpin`` on a free loopback port, the client ``udpout`` to it.
    The client sends a HEARTBEAT first so the server knows its peer.
    """

    @contextlib.asynccontextmanager
    async def _pair(server_kw=None, client_kw=None, *, introduce=True):
        server_kw = {"source_system": 1, "source_component": 1, **(server_kw or {})}
        client_kw = {"source_system": 245, "source_component": 190, **(client_kw or {})}
        server = await open_connection("udpin://127.0.0.1:0", **server_kw)
        port = server.local_address[1]
        client = await open_connection(f"udpout://127.0.0.1:{port}", **client_kw)
        try:
            if introduce:
                beats = server.subscribe("HEARTBEAT")
                client.send(client.mav.heartbeat_encode(18, 8, 0, 0, 4))
                await asyncio.wait_for(beats.get(), 1.0)
                server.unsubscribe(beats)
            yield server, client
        finally:
            await client.aclose()
            await server.aclose()

    return _pair


@pytest.fixture
def raw_udp():
    """A plain loopback UDP socket for injecting hand-made datagrams."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    yield sock
    sock.close()
