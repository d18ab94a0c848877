"""A MAVSDK app of the usual shape, flown against the fake vehicle or PX4 SITL (issue 19).

    python scripts/mavsdk_app.py                                   # starts the fake vehicle in-process
    python scripts/mavsdk_app.py --speed 1                         # ... in real time
    python scripts/mavsdk_app.py --connect udpin://127.0.0.1:14540 # a running PX4 SITL

It reads the parameters (NAV_RCL_ACT among them), waits for a GPS lock and a home position,
takes off to 5 m, uploads a three-waypoint mission (a 15 m square corner at 5, 8 and 5 m),
downloads it back, flies it, returns to launch, waits for the disarm, lists the logs and
downloads the newest one, and prints what it saw: parameter count, mission time, landing
distance from home, log count and size. With the in-process fake vehicle the downloaded log
is compared byte for byte with the file on disk. tests/sitl/test_mavsdk_app.py runs
:func:`run_app` against the fake vehicle. Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from px4_smc.link.helpers import first_matching  # noqa: E402

#: The square's corners (north, east, relative altitude), m from home.
WAYPOINTS = ((15.0, 0.0, 5.0), (15.0, 15.0, 8.0), (0.0, 15.0, 5.0))


async def _first(gen, cond=lambda x: True, timeout=10.0):
    return await first_matching(gen, cond, timeout)


async def run_app(url: str, out_dir: Path, *, time_scale: float = 1.0, takeoff_alt: float = 5.0) -> dict:
    """Fly the app over ``url`` (MAVSDK form, e.g. ``udpin://127.0.0.1:14540``); returns what it saw.

    ``time_scale``: simulation seconds per wall second (widens the waits' timeouts accordingly).
    """
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.log_files import LogFilesAsync
    from mavsdk.asyncio.plugins.mission import MissionAsync
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.mission import MissionItem, MissionPlan
    from mavsdk.plugins.telemetry import FlightMode

    from px4_smc.model.sensors import geodetic_to_ned, ned_to_geodetic

    wall = lambda sim_s: sim_s / time_scale + 5.0  # noqa: E731
    seen: dict = {}
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as sdk:
        await sdk.add_any_connection(url)
        system = await sdk.first_autopilot(timeout_s=15.0)
        if system is None:
            raise TimeoutError(f"{url}: no autopilot within 15 s")
        tel, act, par = TelemetryAsync(system), ActionAsync(system), ParamAsync(system)
        mis, logs = MissionAsync(system), LogFilesAsync(system)

        allp = await par.get_all_params()
        seen["params"] = {p.name: p.value for p in allp.int_params} | {p.name: p.value for p in allp.float_params}
        seen["NAV_RCL_ACT"] = await par.get_param_int("NAV_RCL_ACT")

        await _first(tel.subscribe_health(), lambda h: h.is_global_position_ok and h.is_home_position_ok, 30.0)
        gps = await _first(tel.subscribe_gps_info())
        seen["gps"] = (gps.num_satellites, int(gps.fix_type))
        home = await _first(tel.subscribe_home())
        seen["home"] = (home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
        plan = [ned_to_geodetic(n, e, 0.0, home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)[:2]
                + (a,) for n, e, a in WAYPOINTS]
        seen["plan"] = plan

        await act.set_takeoff_altitude(takeoff_alt)
        await act.arm()
        t0 = time.monotonic()
        await act.takeoff()
        await _first(tel.subscribe_position(), lambda p: p.relative_altitude_m > takeoff_alt - 0.5, wall(20))
        await _first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, wall(10))
        seen["takeoff_wall_s"] = time.monotonic() - t0

        items = [MissionItem(lat, lon, alt, 5.0, False, math.nan, math.nan, MissionItem.CameraAction.NONE,
                             math.nan, math.nan, math.nan, math.nan, math.nan, MissionItem.VehicleAction.NONE)
                 for lat, lon, alt in plan]
        await mis.upload_mission(MissionPlan(items))
        back = await mis.download_mission()
        seen["downloaded"] = [(i.latitude_deg, i.longitude_deg, i.relative_altitude_m) for i in back.mission_items]
        t0 = time.monotonic()
        await mis.start_mission()
        await _first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, wall(5))
        progress = []

        async def follow():
            async for p in mis.subscribe_mission_progress():
                progress.append((p.current, p.total))
                if await mis.is_mission_finished():
                    return

        await asyncio.wait_for(follow(), wall(120))
        seen["progress"] = progress
        seen["mission_wall_s"] = time.monotonic() - t0

        t0 = time.monotonic()
        await act.return_to_launch()
        await _first(tel.subscribe_armed(), lambda a: not a, wall(120))
        seen["rtl_wall_s"] = time.monotonic() - t0
        pos = await _first(tel.subscribe_position())
        n, e, _ = geodetic_to_ned(pos.latitude_deg, pos.longitude_deg, home.absolute_altitude_m,
                                  home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
        seen["landed_from_home_m"] = math.hypot(n, e)

        await asyncio.sleep(1.0 / time_scale)  # the log is closed at the disarm
        entries = await logs.get_entries()
        seen["log_entries"] = [(en.id, en.size_bytes) for en in entries]
        path = out_dir / "download.ulg"
        t0 = time.monotonic()
        async for _ in logs.download_log_file(entries[-1], str(path)):
            pass
        seen["log_download_wall_s"] = time.monotonic() - t0
        seen["log_path"] = path
    return seen


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--connect", help="a running vehicle's MAVSDK URL (default: start the fake vehicle here)")
    p.add_argument("--speed", type=float, default=4.0, help="the in-process fake vehicle's speed (default 4)")
    args = p.parse_args(argv)
    if not (math.isfinite(args.speed) and args.speed > 0):
        print(f"mavsdk_app: --speed: expected a number > 0, got {args.speed}", file=sys.stderr)
        return 2
    out = Path(tempfile.mkdtemp(prefix="mavsdk_app_"))

    async def go():
        if args.connect:
            return await run_app(args.connect, out), None
        import socket

        from sitl import FakeVehicle

        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        async with FakeVehicle(urls=[f"udpout://127.0.0.1:{port}"], speed=args.speed, log_dir=out / "logs") as fv:
            seen = await run_app(f"udpin://127.0.0.1:{port}", out, time_scale=args.speed)
            return seen, list(fv.core.log_paths)

    try:
        seen, on_disk = asyncio.run(go())
    except (TimeoutError, asyncio.TimeoutError, ValueError, OSError) as exc:
        print(f"mavsdk_app: {exc or type(exc).__name__}", file=sys.stderr)
        return 2
    rows = [("parameters", len(seen["params"])), ("NAV_RCL_ACT", seen["NAV_RCL_ACT"]),
            ("GPS satellites / fix", seen["gps"]), ("mission items downloaded", len(seen["downloaded"])),
            ("mission progress seen", sorted(set(seen["progress"]))),
            ("take-off wall s", f"{seen['takeoff_wall_s']:.1f}"), ("mission wall s", f"{seen['mission_wall_s']:.1f}"),
            ("return + land wall s", f"{seen['rtl_wall_s']:.1f}"),
            ("landed from home m", f"{seen['landed_from_home_m']:.2f}"), ("logs listed", len(seen["log_entries"])),
            ("log bytes", seen["log_entries"][-1][1]), ("log download wall s", f"{seen['log_download_wall_s']:.2f}")]
    if on_disk is not None:
        rows.append(("download == file on disk", seen["log_path"].read_bytes() == on_disk[-1].read_bytes()))
    print("| what | value |\n| --- | --- |")
    for k, v in rows:
        print(f"| {k} | {v} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
