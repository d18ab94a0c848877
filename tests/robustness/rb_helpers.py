"""Helpers of the robustness suite (imported as a plain module): asyncio without pytest-asyncio, loopback only."""

from __future__ import annotations

import asyncio
import importlib.util
import sys
import time
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def load_script(stem: str):
    """Import ``scripts/<stem>.py`` once (the scripts are not a package), as module ``<stem>_script``."""
    name = f"{stem}_script"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{stem}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


def run_async(coro, timeout: float = 20.0):
    """Run a coroutine in a fresh event loop with a hard timeout."""

    async def guarded():
        async with asyncio.timeout(timeout):
            return await coro

    return asyncio.run(guarded())


class UdpPeer(asyncio.DatagramProtocol):
    """A plain UDP socket on loopback that records (arrival monotonic time, data, addr)."""

    def __init__(self) -> None:
        self.received: list[tuple[float, bytes, tuple]] = []
        self.transport: asyncio.DatagramTransport | None = None
        self._event = asyncio.Event()

    def connection_made(self, transport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr) -> None:
        self.received.append((time.monotonic(), data, addr))
        self._event.set()

    def error_received(self, exc) -> None:
        pass

    @property
    def port(self) -> int:
        return self.transport.get_extra_info("sockname")[1]

    def sendto(self, data: bytes, addr) -> None:
        self.transport.sendto(data, addr)

    async def wait_count(self, n: int, timeout: float = 2.0) -> bool:
        """Wait until at least n datagrams arrived (False on timeout)."""
        t_end = time.monotonic() + timeout
        while len(self.received) < n:
            left = t_end - time.monotonic()
            if left <= 0:
                return False
            self._event.clear()
            try:
                await asyncio.wait_for(self._event.wait(), left)
            except TimeoutError:
                return False
        return True

    async def settle(self, quiet: float = 0.05, timeout: float = 3.0) -> None:
        """Wait until nothing arrived for ``quiet`` seconds."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            n = len(self.received)
            await asyncio.sleep(quiet)
            if len(self.received) == n:
                return

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


async def udp_peer(host: str = "127.0.0.1", port: int = 0) -> UdpPeer:
    loop = asyncio.get_running_loop()
    peer = UdpPeer()
    await loop.create_datagram_endpoint(lambda: peer, local_addr=(host, port))
    return peer
