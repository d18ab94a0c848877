"""Against a real PX4 SITL (opt-in): the step scenario with issue 13's targets.

Skipped unless ``PX4_SITL_URL`` names a running PX4 (e.g. ``udpin://127.0.0.1:14540``), fresh-booted
by you (this project never builds or starts PX4; docs/px4-sitl.md). ``PX4_SITL_PROFILE`` is the
node's vehicle profile: ``px4_sih_quadx`` (default; Ts in a 5 % band, SIH's IMU noise is about 10x
Table 1's) or ``jmavsim_iris`` (lockstep jMAVSim; 2 % band). The flight is ``px4-smc fly --connect``
with every default (tuned gains for the profile, delay compensation, the SMC yaw reference);
``PX4_SITL_CONTROLLER`` the law (``smc``, default, or ``asmc``: its ``asmc_px4_<airframe>.yaml``).
``scripts/px4_sitl_campaign.py`` flies the same N times and prints the medians.
"""

from __future__ import annotations

import asyncio
import os

import pytest
from campaign_script import load_campaign_script

URL = os.environ.get("PX4_SITL_URL")
pytestmark = pytest.mark.skipif(not URL, reason="set PX4_SITL_URL (e.g. udpin://127.0.0.1:14540) to a PX4 SITL")


def _campaign():
    return load_campaign_script()


def test_px4_sitl_step_meets_the_targets(tmp_path):
    from px4_smc.commands.fly import register  # noqa: F401  (the CLI's defaults are what is flown)
    from px4_smc.cli import main

    profile = os.environ.get("PX4_SITL_PROFILE", "px4_sih_quadx")
    band = 0.05 if "sih" in profile else 0.02
    controller = os.environ.get("PX4_SITL_CONTROLLER", "smc")
    rc = main(["fly", "--connect", URL, "--vehicle", profile, "--controller", controller, "--scenario", "step",
               "--json", "--out", str(tmp_path)])
    logs = sorted(tmp_path.glob("*node*.ulg"))
    assert logs, "the node wrote no log"
    camp = _campaign()
    m = camp.rescore(logs[-1], band)
    print(m)
    assert rc == 0, "the flight did not complete (flip, disarm, failsafe or link): see the node's log"
    assert m.get("clipped_share", 0.0) <= 0.01, m
    for ax, (mp_max, ts_max) in camp.TARGETS.items():
        assert m[ax]["overshoot_pct"] is not None and m[ax]["overshoot_pct"] <= mp_max, (ax, m[ax])
        assert m[ax]["settling_time_s"] is not None and m[ax]["settling_time_s"] <= ts_max, (ax, m[ax])
