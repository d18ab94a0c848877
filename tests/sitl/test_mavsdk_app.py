"""The MAVSDK app of issue 19 against the fake vehicle, as against PX4 SITL.

Read the parameters (PX4's names, e.g. NAV_RCL_ACT), take off to 5 m, upload, download and fly
a three-waypoint mission, return to launch, then list the flight's logs and download one: the
bytes must equal the ULog on disk, and the vehicle must land within 3 m of home. MAVSDK's
telemetry, param, action, mission and log_files plugins drive it as they drive PX4, over
loopback UDP on a port chosen at run time, with the vehicle 4x faster than real time.
"""

from __future__ import annotations

import asyncio
import math

import pytest

mavsdk = pytest.importorskip("mavsdk")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.log_files import LogFilesAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission import MissionItem, MissionPlan  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode  # noqa: E402

from px4_smc.model.sensors import geodetic_to_ned, ned_to_geodetic  # noqa: E402

SPEED = 4.0
#: The square's corners (north, east, relative altitude), m from home.
WAYPOINTS = ((15.0, 0.0, 5.0), (15.0, 15.0, 8.0), (0.0, 15.0, 5.0))


async def _first(gen, cond=lambda x: True, timeout=10.0):
    async def run():
        async for x in gen:
            if cond(x):
                return x
    return await asyncio.wait_for(run(), timeout)


def _item(lat, lon, alt):
    return MissionItem(lat, lon, alt, 5.0, False, math.nan, math.nan, MissionItem.CameraAction.NONE, math.nan,
                       math.nan, math.nan, math.nan, math.nan, MissionItem.VehicleAction.NONE)


def test_mavsdk_app_params_takeoff_mission_rtl_logs(vehicle_factory, udp_port, tmp_path):
    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{udp_port}"], speed=SPEED, log_dir=tmp_path / "logs")
    core = fv.core
    h = core.home
    home_ned = core.origin.copy()
    home_lat, home_lon, home_alt = core.geodetic(home_ned)
    plan = [ned_to_geodetic(home_ned[0] + n, home_ned[1] + e, 0.0, h.lat, h.lon, h.alt)[:2] + (a,)
            for n, e, a in WAYPOINTS]
    wall = lambda sim_s: sim_s / SPEED + 5.0  # noqa: E731  (a sim-time budget in wall seconds)

    async def app():
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{udp_port}")
            system = await sdk.first_autopilot(timeout_s=10.0)
            assert system is not None
            tel, act, par = TelemetryAsync(system), ActionAsync(system), ParamAsync(system)
            mis, logs = MissionAsync(system), LogFilesAsync(system)

            # parameters: PX4's full set with PX4's names and types
            everything = await par.get_all_params()
            names = {p.name for p in everything.int_params} | {p.name for p in everything.float_params}
            assert len(names) == len(core.params) >= 901
            assert await par.get_param_int("NAV_RCL_ACT") == 2
            assert await par.get_param_float("NAV_ACC_RAD") == pytest.approx(2.0)
            assert await par.get_param_float("MPC_XY_CRUISE") == pytest.approx(5.0)

            # a GPS lock and a home position, as PX4 SIH reports them
            await _first(tel.subscribe_health(), lambda hl: hl.is_global_position_ok and hl.is_home_position_ok)
            gps = await _first(tel.subscribe_gps_info())
            assert (gps.num_satellites, int(gps.fix_type)) == (10, 3)
            home = await _first(tel.subscribe_home())
            assert home.latitude_deg == pytest.approx(home_lat, abs=1e-7)

            # take off to 5 m
            await act.set_takeoff_altitude(5.0)
            await act.arm()
            await act.takeoff()
            await _first(tel.subscribe_position(), lambda p: p.relative_altitude_m > 4.5, timeout=wall(15))
            await _first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, timeout=wall(10))

            # upload a three-waypoint mission, download it back, fly it
            await mis.upload_mission(MissionPlan([_item(*wp) for wp in plan]))
            back = await mis.download_mission()
            assert len(back.mission_items) == 3
            for got, (lat, lon, alt) in zip(back.mission_items, plan):
                assert (got.latitude_deg, got.longitude_deg) == pytest.approx((lat, lon), abs=1e-7)
                assert got.relative_altitude_m == pytest.approx(alt)
            await mis.start_mission()
            await _first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, timeout=wall(5))
            seen = []
            async for prog in mis.subscribe_mission_progress():
                seen.append((prog.current, prog.total))
                if await mis.is_mission_finished():
                    break
            assert seen[-1][1] == 3 and {c for c, _ in seen} >= {1, 2}
            assert core.navigator.finished

            # return to launch; PX4 lands there and disarms
            await act.return_to_launch()
            await _first(tel.subscribe_armed(), lambda a: not a, timeout=wall(60))
            pos = await _first(tel.subscribe_position())
            n, e, _ = geodetic_to_ned(pos.latitude_deg, pos.longitude_deg, home_alt, h.lat, h.lon, h.alt)
            landed_off = math.hypot(n - home_ned[0], e - home_ned[1])

            # the flight's log: listed and downloaded byte for byte
            entries = await logs.get_entries()
            path = tmp_path / "download.ulg"
            async for _ in logs.download_log_file(entries[-1], str(path)):
                pass
            return landed_off, entries, path

    landed_off, entries, path = asyncio.run(asyncio.wait_for(app(), 150.0))
    assert landed_off < 3.0
    on_disk = fv.call(lambda: list(core.log_paths))
    assert len(entries) == len(on_disk) == 1
    assert entries[-1].size_bytes == on_disk[-1].stat().st_size
    assert path.read_bytes() == on_disk[-1].read_bytes()
    reached = fv.call(lambda: list(core.navigator.reached))
    assert reached[:3] == [0, 1, 2] or reached == sorted(set(reached))
