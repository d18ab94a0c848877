"""Helpers for the fake-vehicle tests: free ports, a vehicle in a background event loop."""

from __future__ import annotations

import asyncio
import os
import socket
import threading

import pytest

os.environ.setdefault("MAVLINK20", "1")


def free_udp_port() -> int:
    """A UDP port on loopback that is free right now."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class VehicleThread:
    """A FakeVehicle running in its own event loop on a daemon thread."""

    def __init__(self, **kw):
        from sitl import FakeVehicle

        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()

        async def make():
            return await FakeVehicle(**kw).start()

        self.vehicle = asyncio.run_coroutine_threadsafe(make(), self.loop).result(10)
        self.core = self.vehicle.core

    def call(self, fn, *a, **k):
        """Run ``fn`` in the vehicle's loop (thread-safe access to the core)."""
        async def run():
            return fn(*a, **k)

        return asyncio.run_coroutine_threadsafe(run(), self.loop).result(10)

    def stop(self):
        asyncio.run_coroutine_threadsafe(self.vehicle.stop(), self.loop).result(10)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(5)


@pytest.fixture
def vehicle_factory():
    made = []

    def make(**kw):
        v = VehicleThread(**kw)
        made.append(v)
        return v

    yield make
    for v in made:
        v.stop()


@pytest.fixture
def udp_port():
    """A free loopback UDP port, chosen at run time."""
    return free_udp_port()


@pytest.fixture
def free_port_factory():
    """Call it for each free loopback UDP port a test needs (no ``import conftest``:
    which conftest that names depends on what else pytest collected)."""
    return free_udp_port
