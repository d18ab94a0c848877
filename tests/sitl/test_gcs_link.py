"""A ground-station link on any port (``gcs_urls`` / ``fake-vehicle --gcs``): PX4's GCS streams, among
them VFR_HUD (MAVProxy's "GPS lock at N meters" reads its altitude) and HOME_POSITION."""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from px4_smc.cli import main as cli_main


def _types(m, seconds):
    seen = {}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        msg = m.recv_match(blocking=True, timeout=0.2)
        if msg is not None:
            seen.setdefault(msg.get_type(), msg)
    return seen


def test_gcs_link_gets_vfr_hud_and_home(vehicle_factory, free_port_factory):
    gcs_port, api_port = free_port_factory(), free_port_factory()
    gcs, api = f"udpout://127.0.0.1:{gcs_port}", f"udpout://127.0.0.1:{api_port}"
    fv = vehicle_factory(urls=[api], gcs_urls=[gcs], speed=1.0)
    home_alt = fv.core.geodetic(fv.core.origin)[2]
    m_gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255)
    m_api = mavutil.mavlink_connection(f"udpin:127.0.0.1:{api_port}", source_system=254)
    try:
        on_gcs, on_api = _types(m_gcs, 3.0), _types(m_api, 1.0)
    finally:
        m_gcs.close()
        m_api.close()
    assert {"VFR_HUD", "HOME_POSITION", "GPS_RAW_INT", "MISSION_CURRENT"} <= set(on_gcs)
    assert "VFR_HUD" not in on_api and "HIGHRES_IMU" in on_api  # the onboard link keeps PX4's onboard set
    assert on_gcs["VFR_HUD"].alt == pytest.approx(home_alt, abs=0.5)
    assert on_gcs["HOME_POSITION"].altitude == round(home_alt * 1000)
    assert on_gcs["MISSION_CURRENT"].total == 65535  # no mission


def test_gcs_url_beyond_loopback_refused(capsys):
    assert cli_main(["fake-vehicle", "--gcs", "udpin://0.0.0.0:0", "--duration", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
