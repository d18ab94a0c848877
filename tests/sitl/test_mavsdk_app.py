"""The MAVSDK app of issue 19 (scripts/mavsdk_app.py) against the fake vehicle, as against PX4 SITL.

Read the parameters (PX4's names, e.g. NAV_RCL_ACT), take off to 5 m, upload, download and fly
a three-waypoint mission, return to launch, then list the flight's logs and download one: the
bytes must equal the ULog on disk, and the vehicle must land within 3 m of home. MAVSDK's
telemetry, param, action, mission and log_files plugins drive it as they drive PX4, over
loopback UDP on a port chosen at run time, with the vehicle 4x faster than real time.
"""

from __future__ import annotations

import asyncio
import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("mavsdk")

SPEED = 4.0
SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "mavsdk_app.py"


def _app():
    spec = importlib.util.spec_from_file_location("mavsdk_app_script", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_mavsdk_app_params_takeoff_mission_rtl_logs(vehicle_factory, udp_port, tmp_path):
    app = _app()
    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{udp_port}"], speed=SPEED, log_dir=tmp_path / "logs")
    core = fv.core
    seen = asyncio.run(asyncio.wait_for(app.run_app(f"udpin://127.0.0.1:{udp_port}", tmp_path, time_scale=SPEED),
                                        150.0))
    # parameters: every one the vehicle has (PX4 SIH's 901 and the fake's SIM_*), PX4's values
    assert len(seen["params"]) == len(core.params) >= 901
    assert seen["NAV_RCL_ACT"] == 2 and seen["params"]["NAV_ACC_RAD"] == pytest.approx(2.0)
    # a 3D fix with SIH's 10 satellites, and the home the vehicle reports
    assert seen["gps"] == (10, 3)
    assert seen["home"][:2] == pytest.approx(core.geodetic(core.origin)[:2], abs=1e-7)
    # the mission as uploaded, and flown item by item to the end
    assert len(seen["downloaded"]) == 3
    for got, want in zip(seen["downloaded"], seen["plan"]):
        assert got == pytest.approx(want, abs=1e-7)
    assert {c for c, _ in seen["progress"]} >= {1, 2} and {t for _, t in seen["progress"]} == {3}
    assert fv.call(lambda: list(core.navigator.reached))[:3] == [0, 1, 2]
    # back home and on the ground
    assert seen["landed_from_home_m"] < 3.0
    # the flight's log listed and downloaded byte for byte
    on_disk = fv.call(lambda: list(core.log_paths))
    assert len(seen["log_entries"]) == len(on_disk) == 1
    assert seen["log_entries"][-1][1] == on_disk[-1].stat().st_size
    assert seen["log_path"].read_bytes() == on_disk[-1].read_bytes()
