"""MAVSDK (the native ``mavsdk`` 4.x package) flies the fake vehicle unchanged.

MAVSDK native was chosen over mavsdk-grpc: it is one pip wheel with libcmavsdk inside, no
``mavsdk_server`` process to start, find a port for and clean up, so a test owns the whole
client in-process and nothing outlives it.
"""

from __future__ import annotations

import asyncio

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk_helpers import first  # noqa: E402
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.offboard import OffboardAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.offboard import Attitude  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402


def test_mavsdk_offboard_attitude_flight(vehicle_factory, udp_port):
    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{udp_port}"], speed=1.0)
    hover_thrust = fv.core.hover

    async def fly():
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{udp_port}")
            system = await sdk.first_autopilot(timeout_s=10.0)
            assert system is not None
            tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
            pos = await first(tel.subscribe_position())
            assert abs(pos.relative_altitude_m) < 0.05
            att = await first(tel.subscribe_attitude_euler())
            assert abs(att.roll_deg) < 1.0
            assert await first(tel.subscribe_flight_mode()) == FlightMode.HOLD
            await act.arm()
            await off.set_attitude(Attitude(0.0, 0.0, 0.0, hover_thrust + 0.15))
            await off.start()
            await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD)
            high = await first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 1.0, timeout=6.0)
            assert high.relative_altitude_m > 1.0
            await off.set_attitude(Attitude(0.0, 0.0, 0.0, hover_thrust))
            await off.stop()
            mode = await first(tel.subscribe_flight_mode(), lambda m: m != FlightMode.OFFBOARD)
            assert mode in (FlightMode.HOLD, FlightMode.POSCTL)
            return True

    assert asyncio.run(asyncio.wait_for(fly(), 30.0))
