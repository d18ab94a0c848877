"""MAVSDK's ftp plugin on the fake vehicle: list /log and download a flight's ULog, burst and plain
reads, byte for byte; the parameter file PX4 does not serve is refused at once."""

from __future__ import annotations

import asyncio

import pytest

pytest.importorskip("mavsdk")
from mavsdk_helpers import first  # noqa: E402
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.ftp import FtpAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.ftp import FtpError  # noqa: E402


def test_mavsdk_ftp_lists_and_downloads_the_log(vehicle_factory, udp_port, tmp_path):
    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{udp_port}"], speed=4.0, log_dir=tmp_path / "logs")

    async def app():
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{udp_port}")
            system = await sdk.first_autopilot(timeout_s=10.0)
            tel, act, par, ftp = TelemetryAsync(system), ActionAsync(system), ParamAsync(system), FtpAsync(system)
            # a short "flight": armed on the ground, disarmed by PX4's preflight timeout (one ULog)
            await par.set_param_float("COM_DISARM_PRFLT", 1.0)
            await act.arm()
            await first(tel.subscribe_armed(), lambda a: not a, timeout=10.0)
            await asyncio.sleep(0.5)
            listing = await ftp.list_directory("/log")
            out = {}
            for burst in (True, False):
                d = tmp_path / ("burst" if burst else "plain")
                d.mkdir()
                async for _ in ftp.download(f"/log/{listing.entries[0].name}", str(d), burst):
                    pass
                out[burst] = (d / listing.entries[0].name).read_bytes()
            with pytest.raises(FtpError):
                async for _ in ftp.download("@PARAM/param.pck", str(tmp_path), False):
                    pass
            return listing, out

    listing, out = asyncio.run(asyncio.wait_for(app(), 90.0))
    paths = fv.call(lambda: list(fv.core.log_paths))
    assert [(e.name, e.size_bytes) for e in listing.entries] == [(p.name, p.stat().st_size) for p in paths]
    assert out[True] == out[False] == paths[0].read_bytes()
